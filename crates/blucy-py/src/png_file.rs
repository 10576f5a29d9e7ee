//! PNG encoding of a rendered figure: matplotlib's RGBA canvas written as the PNG `savefig` writes (the
//! same pixels, resolution and `Software` text) by the `png` crate, with its fast deflate and the
//! filter chosen per row, with the GIL released. Pillow's encoder, which `savefig` uses, spends about
//! 35 ms on a 1440 x 960 figure at zlib level 1, most of it choosing its row filters; this takes about
//! 7 ms, and the files are about a fifth larger.

use numpy::{PyReadonlyArray3, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use crate::errors::parameter_error;

/// Metres per inch: the PNG `pHYs` chunk counts pixels per metre.
const METRES_PER_INCH: f64 = 0.0254;

/// Encodes `rgba` (a `(height, width, 4)` uint8 array, row 0 at the top) as PNG: 8-bit RGBA, `dpi`
/// recorded as pixels per metre (rounded, as Pillow rounds it), `software` as the `Software` text
/// chunk. Returns the file's bytes.
#[pyfunction]
#[pyo3(signature = (rgba, dpi, software))]
#[allow(clippy::needless_pass_by_value)] // PyO3 hands the arguments over by value
pub(crate) fn encode_png(py: Python<'_>, rgba: Bound<'_, PyAny>, dpi: f64, software: &str) -> PyResult<Py<PyBytes>> {
    const EXPECTED: &str = "expected a uint8 array of shape (height, width, 4)";
    let Ok(rgba) = rgba.extract::<PyReadonlyArray3<'_, u8>>() else {
        let message = match rgba.cast::<PyUntypedArray>() {
            Ok(arr) => format!("{EXPECTED}, got dtype {} and shape {:?}", arr.dtype(), arr.shape()),
            Err(_) => EXPECTED.to_owned(),
        };
        return Err(parameter_error(py, "rgba", &message));
    };
    let &[height, width, channels] = rgba.shape() else {
        return Err(parameter_error(py, "rgba", EXPECTED));
    };
    if channels != 4 || height == 0 || width == 0 {
        let shape = rgba.shape();
        return Err(parameter_error(py, "rgba", &format!("{EXPECTED}, got shape {shape:?}")));
    }
    let (Ok(w), Ok(h)) = (u32::try_from(width), u32::try_from(height)) else {
        return Err(parameter_error(py, "rgba", "the image is too large for PNG"));
    };
    if !(dpi.is_finite() && dpi > 0.0 && dpi < 1e6) {
        return Err(parameter_error(py, "dpi", &format!("expected a positive resolution, got {dpi}")));
    }
    // A canvas is contiguous; any other layout is copied into row-major order first. The pixels are
    // copied out under the GIL either way (about a millisecond), so that no Python thread can change
    // them while they are encoded without it.
    // (`as_slice` also accepts a Fortran-ordered array, whose memory is not in row-major order.)
    let pixels: Vec<u8> = match rgba.as_slice() {
        Ok(slice) if rgba.is_c_contiguous() => slice.to_vec(),
        _ => rgba.as_array().iter().copied().collect(),
    };
    let ppm = (dpi / METRES_PER_INCH).round() as u32;
    let software = software.to_owned();
    let bytes = py.detach(move || encode(&pixels, w, h, ppm, &software));
    match bytes {
        Ok(bytes) => Ok(PyBytes::new(py, &bytes).unbind()),
        Err(e) => Err(parameter_error(py, "rgba", &format!("PNG encoding failed: {e}"))),
    }
}

/// The PNG of `pixels` (`h` rows of `w` RGBA pixels), `ppm` pixels per metre, `software` as text.
fn encode(pixels: &[u8], w: u32, h: u32, ppm: u32, software: &str) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::with_capacity(pixels.len() / 8);
    {
        let mut encoder = png::Encoder::new(&mut out, w, h);
        encoder.set_color(png::ColorType::Rgba);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_compression(png::Compression::Fast);
        encoder.set_filter(png::Filter::Adaptive);
        encoder.set_pixel_dims(Some(png::PixelDimensions { xppu: ppm, yppu: ppm, unit: png::Unit::Meter }));
        encoder.add_text_chunk("Software".to_owned(), software.to_owned())?;
        let mut writer = encoder.write_header()?;
        writer.write_image_data(pixels)?;
        writer.finish()?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The encoded image decodes to the same pixels, size and resolution (odd sizes, a gradient and
    /// noise, so that every row filter is chosen somewhere).
    #[test]
    fn encoded_images_decode_to_their_pixels() {
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        for (w, h) in [(1, 1), (3, 7), (64, 1), (129, 33)] {
            let pixels: Vec<u8> = (0..w * h * 4)
                .map(|i| {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    if i % 3 == 0 {
                        (i % 251) as u8
                    } else {
                        (state >> 56) as u8
                    }
                })
                .collect();
            let bytes = encode(&pixels, w, h, 4724, "blucy test").unwrap();
            let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
            let mut reader = decoder.read_info().unwrap();
            let mut buf = vec![0; reader.output_buffer_size().unwrap()];
            let frame = reader.next_frame(&mut buf).unwrap();
            assert_eq!((frame.width, frame.height), (w, h));
            assert_eq!(frame.color_type, png::ColorType::Rgba);
            assert_eq!(&buf[..frame.buffer_size()], &pixels[..]);
            let info = reader.info();
            let dims = info.pixel_dims.unwrap();
            assert_eq!((dims.xppu, dims.yppu, dims.unit), (4724, 4724, png::Unit::Meter));
            assert!(info.uncompressed_latin1_text.iter().any(|t| t.keyword == "Software" && t.text == "blucy test"));
        }
    }
}

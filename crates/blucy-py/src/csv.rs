//! `blucy._core.write_csv`: a log table written as CSV text with the GIL released.
//!
//! Each value is printed as C's and Python's `"%.10g"` prints it (ten significant digits, correctly
//! rounded, trailing zeros dropped, exponent form below `1e-4` and from `1e10` with at least two exponent
//! digits, `nan`, `inf`, `-inf`, `-0`), so the file is byte for byte what `numpy.savetxt(fmt="%.10g")`
//! writes, in a fraction of its time.

use std::borrow::Cow;
use std::fmt::Write as _;
use std::fs::File;
use std::io::Write;
use std::path::PathBuf;

use numpy::{PyReadonlyArrayDyn, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors::parameter_error;

/// Significant digits of every value (`%.10g`).
pub(crate) const SIGNIFICANT: usize = 10;

/// [`SIGNIFICANT`] as an exponent: from `1e10` on, `%.10g` prints the exponent form.
const SIGNIFICANT_EXPONENT: i32 = 10;

/// Rows formatted before the buffer is handed to the file.
const ROWS_PER_CHUNK: usize = 1024;

/// The decimal digits of `x` (finite, nonzero, sign dropped) and the exponent `X` of the first of them:
/// `x = 0.d1 d2 ... * 10^(X + 1)`, i.e. `d1.d2... * 10^X`; trailing zeros removed.
struct Decimal {
    digits: [u8; 24],
    len: usize,
    exponent: i32,
}

impl Decimal {
    /// Reads the digits and exponent of a number printed as `[-]ddd[.ddd][e[+-]XX]`, in one pass.
    fn parse(text: &str) -> Self {
        let mut out = Self { digits: [b'0'; 24], len: 0, exponent: 0 };
        let mut before_point: i32 = 0;
        let mut seen_point = false;
        let mut leading_zeros: i32 = 0;
        let mut e: i32 = 0;
        let mut bytes = text.as_bytes().iter();
        while let Some(&c) = bytes.next() {
            match c {
                b'0'..=b'9' => {
                    if !seen_point {
                        before_point += 1;
                    }
                    if out.len == 0 && c == b'0' {
                        leading_zeros += 1;
                    } else if let Some(d) = out.digits.get_mut(out.len) {
                        *d = c;
                        out.len += 1;
                    }
                }
                b'.' => seen_point = true,
                b'e' | b'E' => {
                    let mut negative = false;
                    for &c in bytes.by_ref() {
                        match c {
                            b'-' => negative = true,
                            b'0'..=b'9' => e = 10 * e + i32::from(c - b'0'),
                            _ => {}
                        }
                    }
                    if negative {
                        e = -e;
                    }
                }
                _ => {}
            }
        }
        while out.len > 1 && out.digits.get(out.len - 1) == Some(&b'0') {
            out.len -= 1;
        }
        out.exponent = before_point - 1 - leading_zeros + e;
        out
    }

    /// The digits, rounded half up to at most `SIGNIFICANT` of them (the caller makes sure that half up and
    /// the exact value's rounding agree), trailing zeros removed.
    fn round(mut self) -> Self {
        if self.len <= SIGNIFICANT {
            return self;
        }
        let up = self.digits.get(SIGNIFICANT).is_some_and(|&d| d >= b'5');
        self.len = SIGNIFICANT;
        if up {
            let mut k = SIGNIFICANT;
            loop {
                if k == 0 {
                    // 9.99...9 rounded up: 1 followed by zeros, one decade higher.
                    self.digits = [b'0'; 24];
                    if let Some(d) = self.digits.first_mut() {
                        *d = b'1';
                    }
                    self.len = 1;
                    self.exponent += 1;
                    break;
                }
                k -= 1;
                match self.digits.get_mut(k) {
                    Some(d) if *d == b'9' => *d = b'0',
                    Some(d) => {
                        *d += 1;
                        break;
                    }
                    None => break,
                }
            }
        }
        while self.len > 1 && self.digits.get(self.len - 1) == Some(&b'0') {
            self.len -= 1;
        }
        self
    }

    fn digits(&self) -> &[u8] {
        self.digits.get(..self.len).unwrap_or_default()
    }
}

/// Formatting state reused between values: the shortest-digits buffer and a scratch string.
pub(crate) struct Formatter {
    shortest: zmij::Buffer,
    scratch: String,
}

impl Formatter {
    /// A formatter with empty buffers.
    pub(crate) fn new() -> Self {
        Self { shortest: zmij::Buffer::new(), scratch: String::with_capacity(32) }
    }

    /// Appends `x` to `out` as `printf("%.10g", x)` prints it (C11 7.21.6.1, the `g` conversion).
    ///
    /// The ten significant digits are those of the exact binary value, correctly rounded. Mostly they come
    /// from one scaling by an exact power of ten ([`scaled_g10`]); near a rounding midpoint, and for
    /// magnitudes beyond `1e-13 ..= 1e31`, they come from
    /// the shortest digits that read back as `x` (Żmij): when those are at most ten, they are the answer;
    /// when they are twelve or more, no decimal of eleven digits lies in `x`'s rounding interval, so no
    /// rounding midpoint does either and rounding the shortest digits gives the same ten digits as
    /// rounding the exact value; with exactly eleven, and for a subnormal `x` (whose shortest digits may be
    /// far from its exact value), Rust's exact `{:.9e}` decides. `%g` then prints the
    /// fixed form when the exponent `X` is `-4 <= X < 10` and the exponent form otherwise (at least two
    /// exponent digits), trailing zeros and a trailing decimal point removed.
    pub(crate) fn push_g10(&mut self, out: &mut Vec<u8>, x: f64) {
        if x.is_nan() {
            out.extend_from_slice(b"nan");
            return;
        }
        if x.is_infinite() {
            out.extend_from_slice(if x > 0.0 { b"inf" } else { b"-inf" });
            return;
        }
        if x.is_sign_negative() {
            out.push(b'-');
        }
        if x == 0.0 {
            out.push(b'0');
            return;
        }
        if let Some((n, exponent)) = scaled_g10(x.abs()) {
            push_ten_digits(out, n, exponent);
            return;
        }
        let decimal = {
            let shortest = Decimal::parse(self.shortest.format_finite(x.abs()));
            if shortest.len == SIGNIFICANT + 1 || x.abs() < f64::MIN_POSITIVE {
                self.scratch.clear();
                // Writing to a String cannot fail.
                let _ = write!(self.scratch, "{:.*e}", SIGNIFICANT - 1, x.abs());
                Decimal::parse(&self.scratch)
            } else {
                shortest.round()
            }
        };
        push_decimal(out, &decimal, &mut self.scratch);
    }
}

/// Powers of ten exact in `f64`: `1e0` to `1e22`.
const EXACT_POWERS_OF_TEN: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20,
    1e21, 1e22,
];

/// How far from a rounding midpoint the scaled value must lie for its rounding to be the exact value's:
/// the one rounding of the scaling moves it by at most half an ulp of a number below `1e10`, `2^-20`.
const MIDPOINT_MARGIN: f64 = 1e-5;

/// The ten significant digits of `a` (finite, positive, normal) by one exact-power-of-ten scaling, when
/// that gives the correctly rounded digits, else `None` (then the shortest-digits path decides).
///
/// `a` is scaled by `10^k` into `[1e9, 1e10)` with `10^k` exact (`|k| <= 22`), i.e. with a single
/// rounding of at most half an ulp (below `2^-20` there); unless the scaled value lies within
/// [`MIDPOINT_MARGIN`] of a midpoint `n + 1/2`, rounding it to the nearest integer gives the same integer
/// as rounding the exact `a * 10^k`, so its digits are `%.10g`'s.
fn scaled_g10(a: f64) -> Option<(u64, i32)> {
    const LOW: f64 = 1e9;
    const HIGH: f64 = 1e10;
    // An estimate of the decimal exponent from the binary one, corrected below by at most one step.
    let binary = ((a.to_bits() >> 52) & 0x7ff) as i32 - 1023;
    // floor(binary * log10(2)) as 78913 / 2^18 gives it for |binary| < 1650 (the shift floors negatives too),
    // without a call to `floor`, which x86-64's baseline instruction set lacks.
    let mut exponent = (binary * 78_913) >> 18;
    let mut scaled = 0.0;
    for _ in 0..3 {
        let k = (SIGNIFICANT_EXPONENT - 1) - exponent;
        let power = EXACT_POWERS_OF_TEN.get(k.unsigned_abs() as usize)?;
        scaled = if k >= 0 { a * power } else { a / power };
        if scaled < LOW {
            exponent -= 1;
        } else if scaled >= HIGH {
            exponent += 1;
        } else {
            break;
        }
    }
    if !(LOW..HIGH).contains(&scaled) {
        return None;
    }
    // In [1e9, 1e10) the conversion truncates, i.e. floors, and the difference is exact. Through i64, which
    // the instruction set converts in one instruction each way (u64 needs a test of the sign bit).
    let whole = scaled as i64;
    let fraction = scaled - whole as f64;
    let whole = whole.unsigned_abs();
    if (fraction - 0.5).abs() < MIDPOINT_MARGIN {
        return None;
    }
    let mut n = whole + u64::from(fraction > 0.5);
    if n >= 10_000_000_000 {
        // 9999999999.5 and above: one decade up.
        n /= 10;
        exponent += 1;
    }
    Some((n, exponent))
}

/// `"00"` to `"99"`: two decimal digits per lookup.
const DIGIT_PAIRS: [[u8; 2]; 100] = {
    let mut pairs = [[b'0'; 2]; 100];
    let mut k = 0;
    while k < 100 {
        pairs[k] = [b'0' + (k / 10) as u8, b'0' + (k % 10) as u8];
        k += 1;
    }
    pairs
};

/// The five decimal digits of `x < 100_000`, leading zeros included.
fn five_digits(x: u32) -> [u8; 5] {
    let [a, b] = DIGIT_PAIRS[(x / 1000) as usize % 100];
    let [c, d] = DIGIT_PAIRS[(x / 10 % 100) as usize];
    [a, b, c, d, b'0' + (x % 10) as u8]
}

/// Appends `%g`'s text of the ten significant digits `n` (`1e9 <= n < 1e10`) with the exponent `X` of the
/// first: the fixed form when `-4 <= X < 10`, the exponent form with at least two exponent digits otherwise
/// (C11 7.21.6.1), trailing zeros and a trailing decimal point removed.
///
/// What [`push_decimal`] does digit by digit, with copies of a fixed length: the digits are moved in
/// 16-byte blocks into a buffer on the stack (what lies beyond the text is overwritten or cut off), and the
/// buffer is appended whole and cut back to the text, so that no copy of a variable length (a call to
/// `memcpy`) is made per value.
fn push_ten_digits(out: &mut Vec<u8>, n: u64, exponent: i32) {
    /// Moves `BLOCK` bytes of `from` starting at `at_from` to `to` starting at `at_to` (in range by the
    /// buffers' sizes).
    fn block(to: &mut [u8; TEXT], at_to: usize, from: &[u8; TEXT], at_from: usize) {
        if let (Some(to), Some(from)) = (to.get_mut(at_to..at_to + BLOCK), from.get(at_from..at_from + BLOCK)) {
            to.copy_from_slice(from);
        }
    }
    const BLOCK: usize = 16;
    const TEXT: usize = 32;
    // n < 1e10, so both halves are below 1e5.
    let [d0, d1, d2, d3, d4] = five_digits((n / 100_000) as u32);
    let [d5, d6, d7, d8, d9] = five_digits((n % 100_000) as u32);
    let mut digits = [b'0'; TEXT];
    if let Some(first) = digits.first_chunk_mut::<10>() {
        *first = [d0, d1, d2, d3, d4, d5, d6, d7, d8, d9];
    }
    let trailing_zeros =
        digits.iter().take(SIGNIFICANT).rev().take(SIGNIFICANT - 1).take_while(|&&d| d == b'0').count();
    let len = SIGNIFICANT - trailing_zeros;
    let mut text = [b'0'; TEXT];
    let end = if !(-4..SIGNIFICANT_EXPONENT).contains(&exponent) {
        text[0] = d0;
        let mut end = 1;
        if len > 1 {
            text[1] = b'.';
            block(&mut text, 2, &digits, 1);
            end = len + 1;
        }
        let magnitude = exponent.unsigned_abs() as usize;
        let [tens, units] = DIGIT_PAIRS[magnitude % 100];
        let sign = if exponent < 0 { b'-' } else { b'+' };
        // "e+XX", or "e+XXX" from 1e100 (at most 308).
        let suffix = if magnitude >= 100 {
            [b'e', sign, b'0' + (magnitude / 100) as u8, tens, units]
        } else {
            [b'e', sign, tens, units, 0]
        };
        if let Some(slot) = text.get_mut(end..end + 5) {
            slot.copy_from_slice(&suffix);
        }
        end + if magnitude >= 100 { 5 } else { 4 }
    } else if exponent >= 0 {
        let whole = exponent as usize + 1;
        block(&mut text, 0, &digits, 0);
        if len > whole {
            text[whole] = b'.';
            block(&mut text, whole + 1, &digits, whole);
            len + 1
        } else {
            whole
        }
    } else {
        // "0." and -X - 1 zeros (the buffer holds zeros), then the digits.
        let zeros = (-exponent - 1) as usize;
        text[1] = b'.';
        block(&mut text, 2 + zeros, &digits, 0);
        2 + zeros + len
    };
    let start = out.len();
    out.extend_from_slice(&text);
    out.truncate(start + end);
}

/// Appends `decimal` (trailing zeros removed) as `%g` lays it out: the fixed form when its exponent `X` is
/// `-4 <= X < 10`, the exponent form with at least two exponent digits otherwise (C11 7.21.6.1).
fn push_decimal(out: &mut Vec<u8>, decimal: &Decimal, scratch: &mut String) {
    let digits = decimal.digits();
    let exponent = decimal.exponent;
    if !(-4..SIGNIFICANT_EXPONENT).contains(&exponent) {
        let (first, rest) = digits.split_at(1);
        out.extend_from_slice(first);
        if !rest.is_empty() {
            out.push(b'.');
            out.extend_from_slice(rest);
        }
        out.push(b'e');
        out.push(if exponent < 0 { b'-' } else { b'+' });
        let magnitude = exponent.unsigned_abs();
        if magnitude < 10 {
            out.push(b'0');
        }
        scratch.clear();
        // Writing to a String cannot fail.
        let _ = write!(scratch, "{magnitude}");
        out.extend_from_slice(scratch.as_bytes());
    } else if exponent >= 0 {
        let whole = exponent as usize + 1;
        for k in 0..whole {
            out.push(digits.get(k).copied().unwrap_or(b'0'));
        }
        if let Some(fraction) = digits.get(whole..).filter(|f| !f.is_empty()) {
            out.push(b'.');
            out.extend_from_slice(fraction);
        }
    } else {
        out.extend_from_slice(b"0.");
        for _ in 0..(-exponent - 1) {
            out.push(b'0');
        }
        out.extend_from_slice(digits);
    }
}

/// One block of columns of the table: `width` values per row, row-major (the numpy array's own memory when
/// it is C-contiguous, a copy otherwise).
struct Block<'a> {
    width: usize,
    values: Cow<'a, [f64]>,
}

/// Writes `header` and one line per row of the blocks to `path`, each value as `%.10g` (flushed to the
/// operating system, not forced to disk: see the Python package's `_io`).
///
/// The lines are formatted a chunk of [`ROWS_PER_CHUNK`] rows at a time into one buffer, handed to the file
/// as it fills (no second buffer in between).
fn write_table(path: &PathBuf, header: &str, rows: usize, blocks: &[Block<'_>]) -> std::io::Result<()> {
    let mut file = File::create(path)?;
    let width: usize = blocks.iter().map(|b| b.width).sum();
    let mut line = Vec::with_capacity(header.len() + 1 + ROWS_PER_CHUNK * width * 12);
    line.extend_from_slice(header.as_bytes());
    line.push(b'\n');
    let mut format = Formatter::new();
    for start in (0..rows).step_by(ROWS_PER_CHUNK) {
        for row in start..rows.min(start + ROWS_PER_CHUNK) {
            let mut first = true;
            for block in blocks {
                let values = block.values.get(row * block.width..(row + 1) * block.width).unwrap_or_default();
                for &x in values {
                    if !first {
                        line.push(b',');
                    }
                    first = false;
                    format.push_g10(&mut line, x);
                }
            }
            line.push(b'\n');
        }
        file.write_all(&line)?;
        line.clear();
    }
    file.write_all(&line)?;
    file.flush()
}

/// Writes a table as CSV to `path`: the line `header`, then one line per row, the values of `columns`
/// (float64 arrays of shape `(n,)` or `(n, k)`, side by side in order) as `%.10g` separated by commas,
/// each line ended by `\n`. The text is formatted and written with the GIL released.
#[pyfunction]
#[allow(clippy::needless_pass_by_value)] // PyO3 hands the arguments over by value
pub(crate) fn write_csv(py: Python<'_>, path: PathBuf, header: &str, columns: Vec<Bound<'_, PyAny>>) -> PyResult<()> {
    let mut arrays = Vec::with_capacity(columns.len());
    for (i, column) in columns.iter().enumerate() {
        let Ok(arr) = column.extract::<PyReadonlyArrayDyn<'_, f64>>() else {
            let name = format!("columns[{i}]");
            if let Ok(arr) = column.cast::<PyUntypedArray>() {
                let dtype = arr.dtype();
                return Err(parameter_error(py, &name, &format!("expected a float64 array, got dtype {dtype}")));
            }
            return Err(parameter_error(py, &name, "expected a float64 array of shape (n,) or (n, k)"));
        };
        arrays.push(arr);
    }
    let mut rows: Option<usize> = None;
    let mut blocks = Vec::with_capacity(arrays.len());
    for (i, arr) in arrays.iter().enumerate() {
        let name = format!("columns[{i}]");
        let view = arr.as_array();
        let (n, width) = match view.shape() {
            &[n] => (n, 1),
            &[n, k] => (n, k),
            shape => return Err(parameter_error(py, &name, &format!("expected shape (n,) or (n, k), got {shape:?}"))),
        };
        if let Some(expected) = rows.filter(|&r| r != n) {
            return Err(parameter_error(py, &name, &format!("has {n} rows, the first column {expected}")));
        }
        rows = Some(n);
        // A C-contiguous array (every log column) is read where it lies, borrowed read-only (`arrays` holds
        // the borrows until the file is written); another layout is copied by `iter`, in logical (row-major)
        // order whatever its memory layout (element by element, slower).
        let values = view.to_slice().map_or_else(|| Cow::Owned(view.iter().copied().collect()), Cow::Borrowed);
        blocks.push(Block { width, values });
    }
    let rows = rows.unwrap_or(0);
    py.detach(|| write_table(&path, header, rows, &blocks)).map_err(PyErr::from)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g(x: f64) -> String {
        let mut out = Vec::new();
        Formatter::new().push_g10(&mut out, x);
        String::from_utf8(out).unwrap_or_default()
    }

    /// The ten digits and exponent of `x`'s exact value, correctly rounded (Rust's exact `{:.9e}`).
    fn exact(x: f64) -> (Vec<u8>, i32) {
        let d = Decimal::parse(&format!("{:.*e}", SIGNIFICANT - 1, x));
        (d.digits().to_vec(), d.exponent)
    }

    #[test]
    fn the_scaled_digits_are_the_exact_values_digits() {
        // Values spread over every decade the scaling covers (a linear congruential walk over the bits), and
        // values one ulp either side of ten-digit rounding midpoints, where the scaling must decline.
        let mut state: u64 = 0x2545_f491_4f6c_dd1d;
        let (mut scaled, mut declined) = (0, 0);
        let mut check = |x: f64| {
            if let Some((n, exponent)) = scaled_g10(x) {
                let mut digits = n.to_string().into_bytes();
                while digits.len() > 1 && digits.last() == Some(&b'0') {
                    digits.pop();
                }
                assert_eq!((digits, exponent), exact(x), "{x:e}");
                scaled += 1;
            } else {
                declined += 1;
            }
        };
        for _ in 0..200_000 {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            let mantissa = 1.0 + (state >> 11) as f64 / (1u64 << 53) as f64;
            let decade = ((state >> 3) % 46) as i32 - 14;
            check(mantissa * 10f64.powi(decade));
        }
        for k in 0..2000_u32 {
            let midpoint = (1.0 + f64::from(k) * 4.5e-4 + 5e-10) * 10f64.powi(i32::try_from(k % 20).unwrap_or(0) - 6);
            for x in [midpoint, f64::from_bits(midpoint.to_bits() + 1), f64::from_bits(midpoint.to_bits() - 1)] {
                check(x);
            }
        }
        assert!(scaled > 190_000, "the scaling should decide almost every value ({scaled} did)");
        assert!(declined > 0, "values at midpoints must be left to the exact path");
    }

    #[test]
    fn the_stack_layout_prints_what_the_digit_by_digit_layout_prints() {
        // Every exponent from -320 to 320 and digit strings with 1 to 10 significant digits (trailing zeros
        // of `n`), laid out by `push_ten_digits` and by `push_decimal` from the same digits.
        let mut scratch = String::new();
        let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
        for exponent in -320..=320 {
            for zeros in 0..SIGNIFICANT as u32 {
                state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
                let unit = 10_u64.pow(zeros);
                let n = (1_000_000_000 + (state >> 20) % 9_000_000_000) / unit * unit;
                let (mut fast, mut slow) = (Vec::new(), Vec::new());
                push_ten_digits(&mut fast, n, exponent);
                let mut decimal = Decimal::parse(&n.to_string());
                decimal.exponent = exponent;
                push_decimal(&mut slow, &decimal, &mut scratch);
                assert_eq!(String::from_utf8_lossy(&fast), String::from_utf8_lossy(&slow), "{n} e{exponent}");
            }
        }
    }

    #[test]
    fn prints_as_printf_g10() {
        // The expected strings are C's printf("%.10g") of each value.
        let cases = [
            (0.0, "0"),
            (-0.0, "-0"),
            (1.0, "1"),
            (0.1, "0.1"),
            (1.0 / 3.0, "0.3333333333"),
            (2.0 / 3.0, "0.6666666667"),
            (123_456_789.0, "123456789"),
            (1_234_567_890.0, "1234567890"),
            (12_345_678_901.0, "1.23456789e+10"),
            (1e10, "1e+10"),
            (9_999_999_999.5, "1e+10"),
            (1e-4, "0.0001"),
            (1.5e-5, "1.5e-05"),
            (6.5625e-05, "6.5625e-05"),
            (-2.5e-300, "-2.5e-300"),
            (1e100, "1e+100"),
            (f64::NAN, "nan"),
            (f64::INFINITY, "inf"),
            (f64::NEG_INFINITY, "-inf"),
            (195.25619157, "195.2561916"),
            // Eleven shortest digits: the exact value decides (it lies below the midpoint here).
            (123_456_789.05, "123456789"),
            (1.000_000_000_05, "1"),
            (9.999_999_999_5, "9.999999999"),
            (99_999_999_995.0, "1e+11"),
            (0.000_123_456_789_05, "0.0001234567891"),
            (0.1 + 0.2, "0.3"),
            (5e-324, "4.940656458e-324"),
            (f64::MAX, "1.797693135e+308"),
        ];
        for (x, want) in cases {
            assert_eq!(g(x), want, "{x:e}");
        }
    }
}

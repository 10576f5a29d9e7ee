//! Helpers the unit tests of the numerical kernels share (compiled for tests only).

/// The distance in units in the last place between two doubles: 0 for equal values (`+0` and `-0`
/// included) and for two NaNs, otherwise the number of doubles between them in the order of the reals.
pub(crate) fn ulps(a: f64, b: f64) -> u64 {
    if a == b || (a.is_nan() && b.is_nan()) {
        return 0;
    }
    // The bits as an order-preserving unsigned key (negatives reversed below the positives).
    let key = |x: f64| {
        let bits = x.to_bits();
        if bits >> 63 == 1 {
            !bits
        } else {
            bits | (1 << 63)
        }
    };
    key(a).abs_diff(key(b))
}

/// A deterministic xorshift64 generator of test inputs from `seed` (non-zero).
pub(crate) fn xorshift(mut state: u64) -> impl FnMut() -> u64 {
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    }
}

/// The top 53 bits of `u` as a double in `[0, 1)`.
pub(crate) fn unit(u: u64) -> f64 {
    (u >> 11) as f64 / (1u64 << 53) as f64
}

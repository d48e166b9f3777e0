//! ULP distances between f32 values through the order-preserving integer mapping of their bits.

/// Map an f32 to an integer whose order matches the float order (`-0.0` and `+0.0` map to 0).
#[inline]
pub fn ordered_bits(x: f32) -> i64 {
    let b = x.to_bits() as i32;
    if b < 0 {
        -((b & 0x7fff_ffff) as i64)
    } else {
        b as i64
    }
}

/// Number of representable f32 values between `a` and `b` (0 when equal, `u64::MAX` if either is NaN).
#[inline]
pub fn ulp_distance(a: f32, b: f32) -> u64 {
    if a.is_nan() || b.is_nan() {
        return u64::MAX;
    }
    (ordered_bits(a) - ordered_bits(b)).unsigned_abs()
}

/// The next f32 above `x` (`+0.0` and `-0.0` both go to the smallest positive denormal; NaN and
/// `+inf` stay).
pub fn next_up(x: f32) -> f32 {
    if x.is_nan() || x == f32::INFINITY {
        x
    } else if x == 0.0 {
        f32::from_bits(1)
    } else if x > 0.0 {
        f32::from_bits(x.to_bits() + 1)
    } else {
        f32::from_bits(x.to_bits() - 1)
    }
}

/// The next f32 below `x` (`±0.0` go to the largest negative denormal; NaN and `-inf` stay).
pub fn next_down(x: f32) -> f32 {
    -next_up(-x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adjacent_floats_are_one_apart() {
        let x = 1.0f32;
        assert_eq!(ulp_distance(x, f32::from_bits(x.to_bits() + 1)), 1);
        assert_eq!(ulp_distance(x, x), 0);
        assert_eq!(ulp_distance(0.0, -0.0), 0);
        // Across zero: smallest positive and smallest negative subnormal are two apart.
        assert_eq!(ulp_distance(f32::from_bits(1), -f32::from_bits(1)), 2);
        assert_eq!(ulp_distance(1.0, f32::NAN), u64::MAX);
        assert_eq!(ulp_distance(0.99999994, 1.0), 1);
        assert_eq!(ulp_distance(f32::MAX, f32::INFINITY), 1);
    }

    #[test]
    fn neighbours() {
        assert_eq!(next_up(1.0), f32::from_bits(1.0f32.to_bits() + 1));
        assert_eq!(next_down(1.0), 0.99999994);
        assert_eq!(next_up(-0.0), f32::from_bits(1));
        assert!(next_down(0.0) < 0.0);
        assert_eq!(next_up(f32::MAX), f32::INFINITY);
        assert_eq!(next_up(f32::INFINITY), f32::INFINITY);
        assert_eq!(next_down(f32::NEG_INFINITY), f32::NEG_INFINITY);
        assert_eq!(next_up(-f32::MIN_POSITIVE), -f32::from_bits(0x007f_ffff));
        assert!(next_up(f32::NAN).is_nan());
    }

    #[test]
    fn order_preserving() {
        let xs = [
            -f32::INFINITY,
            -1e30,
            -1.0,
            -1e-40,
            -0.0,
            1e-40,
            1.0,
            2.0,
            1e30,
            f32::INFINITY,
        ];
        for w in xs.windows(2) {
            assert!(
                ordered_bits(w[0]) <= ordered_bits(w[1]),
                "{} {}",
                w[0],
                w[1]
            );
        }
    }
}

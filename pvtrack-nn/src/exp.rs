//! `exp` without a branch on the value, so a loop of it vectorises.
//!
//! `libm::expf` is exact to an ulp but scalar and branchy: it was 11 % of a tracker update in
//! the profile. Here `e^x = 2^n · e^r` with `n = round(x / ln 2)` and `|r| ≤ ln 2 / 2`, `e^r`
//! from its Taylor series to `r^7` (truncation below 6·10⁻⁹ relative), `2^n` written straight
//! into the exponent bits. Only IEEE multiplies, adds, compares and conversions in a fixed
//! order (never a fused multiply-add), so every target computes the same bits.

/// Below this `e^x` is under the smallest normal float: the answer is 0.
const LOWEST: f32 = -87.0;
/// Above this `e^x` overflows: the answer is +∞.
const HIGHEST: f32 = 88.0;
/// `ln 2` split so that `n · LN2_HIGH` is exact for `|n| < 2^15` (it has 9 significant bits).
const LN2_HIGH: f32 = 0.693_359_4;
/// `ln 2 − LN2_HIGH`.
const LN2_LOW: f32 = -2.121_944_4e-4;
/// Adding and subtracting `1.5 · 2^23` rounds a float below `2^22` to the nearest integer.
const ROUND: f32 = 12_582_912.0;

/// `e^x`, within 2·10⁻⁷ relative of the true value for `x ∈ [-87, 88]`; 0 below, +∞ above,
/// NaN for NaN.
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    let clamped = x.clamp(LOWEST, HIGHEST);
    let shifted = clamped * core::f32::consts::LOG2_E + ROUND;
    let n = shifted - ROUND;
    let r = (clamped - n * LN2_HIGH) - n * LN2_LOW;
    // e^r = 1 + r + r²/2! + … + r⁷/7!, by Horner.
    let mut p = 1.0 / 5040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    // n ∈ [-126, 127]: a normal power of two. `shifted` holds n + 1.5·2²³ exactly, so n is
    // the difference of its bits from ROUND's: integer arithmetic only (a float-to-int
    // conversion, which Rust saturates, kept the loops from vectorising).
    let n_int = shifted.to_bits().wrapping_sub(ROUND.to_bits());
    let scale = f32::from_bits(n_int.wrapping_add(127) << 23);
    let y = p * scale;
    if x.is_nan() {
        x
    } else if x < LOWEST {
        0.0
    } else if x > HIGHEST {
        f32::INFINITY
    } else {
        y
    }
}

/// `x = e^x` over a slice.
pub fn exp_in_place(x: &mut [f32]) {
    for v in x {
        *v = exp(*v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agrees_with_libm_over_the_whole_range() {
        let mut worst = 0.0f64;
        let mut x = LOWEST;
        while x <= HIGHEST {
            let (ours, theirs) = (exp(x) as f64, libm::exp(x as f64));
            worst = worst.max(((ours - theirs) / theirs).abs());
            x += 0.000_37;
        }
        assert!(worst < 2e-7, "worst relative error {worst:e}");
    }

    #[test]
    fn small_arguments_are_accurate_to_an_ulp() {
        for i in -2000..=2000 {
            let x = i as f32 * 1e-3;
            let (ours, theirs) = (exp(x), libm::expf(x));
            let ulps = (ours.to_bits() as i64 - theirs.to_bits() as i64).abs();
            assert!(ulps <= 1, "exp({x}) = {ours}, libm {theirs}");
        }
        assert_eq!(exp(0.0), 1.0);
    }

    #[test]
    fn the_edges() {
        assert_eq!(exp(-1000.0), 0.0);
        assert_eq!(exp(f32::NEG_INFINITY), 0.0);
        assert_eq!(exp(1000.0), f32::INFINITY);
        assert_eq!(exp(f32::INFINITY), f32::INFINITY);
        assert!(exp(f32::NAN).is_nan());
        assert!(exp(LOWEST) > 0.0 && exp(LOWEST).is_normal());
        assert!(exp(HIGHEST).is_finite());
        // Monotone across a reduction boundary (n changes at x = ln 2 / 2).
        let edge = core::f32::consts::LN_2 / 2.0;
        let (below, above) = (exp(edge - 1e-6), exp(edge + 1e-6));
        assert!(below <= above);
    }
}

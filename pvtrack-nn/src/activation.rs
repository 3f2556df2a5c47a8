//! Element-wise activations and the row softmax, all in place.

use crate::config::LANES;
use crate::exp::exp;
use crate::linear::fold;

/// `x = max(x, 0)`.
pub fn relu(x: &mut [f32]) {
    for v in x.iter_mut() {
        *v = v.max(0.0);
    }
}

/// GELU in its erf form, `0.5·x·(1 + erf(x/√2))` (torch's default, candle's `gelu_erf`), not
/// the tanh approximation; `erf` is [`erf`], within 6·10⁻⁷ of the true value.
pub fn gelu(x: &mut [f32]) {
    gelu_avx(x);
}

crate::cpu::with_avx!(fn gelu_avx(x: &mut [f32]) = gelu_loop, avx512);

#[inline(always)]
fn gelu_loop(x: &mut [f32]) {
    for v in x.iter_mut() {
        *v = 0.5 * *v * (1.0 + erf(*v * core::f32::consts::FRAC_1_SQRT_2));
    }
}

/// `erf(x)` by Abramowitz & Stegun 7.1.26, `1 − t·(a₁ + a₂t + … + a₅t⁴)·e^(−x²)` with
/// `t = 1 / (1 + p|x|)` (absolute error below 1.5·10⁻⁷ in exact arithmetic), odd in `x`.
/// Branch-free over [`exp`], so a loop of it vectorises; `libm::erff` was 5 % of an update.
#[inline(always)]
pub fn erf(x: f32) -> f32 {
    const P: f32 = 0.327_591_1;
    const A: [f32; 5] = [
        0.254_829_6,
        -0.284_496_74,
        1.421_413_7,
        -1.453_152_1,
        1.061_405_4,
    ];
    let z = x.abs();
    let t = 1.0 / (1.0 + P * z);
    let mut poly = A[4];
    poly = poly * t + A[3];
    poly = poly * t + A[2];
    poly = poly * t + A[1];
    poly = poly * t + A[0];
    let magnitude = 1.0 - poly * t * exp(-z * z);
    if x < 0.0 {
        -magnitude
    } else {
        magnitude
    }
}

/// Softmax over each row of `width` elements, stable: the row's maximum is subtracted before
/// `exp`, so no term overflows. A trailing partial row is left as it is.
pub fn softmax_rows(x: &mut [f32], width: usize) {
    if width == 0 {
        return;
    }
    softmax_avx(x, width);
}

crate::cpu::with_avx!(fn softmax_avx(x: &mut [f32], width: usize) = softmax_loop, avx512);

#[inline(always)]
fn softmax_loop(x: &mut [f32], width: usize) {
    for row in x.chunks_exact_mut(width) {
        let max = row_max(row);
        // Whole chunks of [`LANES`]: LLVM's own vector loops start at 32 elements and ran the
        // rows of 16 (the template's tokens) scalar.
        each_in_chunks(row, |v| exp(v - max));
        let inv = 1.0 / sum(row);
        each_in_chunks(row, |v| v * inv);
    }
}

/// `*v = f(*v)` for every element, a fixed-size chunk of [`LANES`] at a time (the chunk's
/// loop unrolls into vector code), then the tail.
#[inline(always)]
fn each_in_chunks(x: &mut [f32], f: impl Fn(f32) -> f32) {
    let (chunks, tail) = x.as_chunks_mut::<LANES>();
    for c in chunks {
        for v in c.iter_mut() {
            *v = f(*v);
        }
    }
    for v in tail {
        *v = f(*v);
    }
}

/// The largest of `x` (NaN ignored, as `f32::max` does), over [`LANES`] running maxima so
/// that it vectorises; −∞ for an empty row. The order cannot change the value: only a
/// −0 against a +0 could differ, and `exp(v − max)` is the same for both.
#[inline(always)]
fn row_max(x: &[f32]) -> f32 {
    let (chunks, tail) = x.as_chunks::<LANES>();
    let mut acc = [f32::NEG_INFINITY; LANES];
    for c in chunks {
        for j in 0..LANES {
            acc[j] = acc[j].max(c[j]);
        }
    }
    // Halving, so the lanes fold in four vector steps rather than a chain of sixteen (for a
    // row of sixteen, the chain cost more than the row's exponentials).
    let mut width = LANES;
    while width > 1 {
        width /= 2;
        for j in 0..width {
            acc[j] = acc[j].max(acc[j + width]);
        }
    }
    tail.iter().fold(acc[0], |m, &v| m.max(v))
}

/// `Σ x` over [`LANES`] accumulators, in the same fixed order as the dot products.
#[inline(always)]
pub(crate) fn sum(x: &[f32]) -> f32 {
    let mut acc = [0.0f32; LANES];
    let chunks = x.chunks_exact(LANES);
    let mut tail = 0.0;
    for v in chunks.remainder() {
        tail += v;
    }
    for c in chunks {
        for j in 0..LANES {
            acc[j] += c[j];
        }
    }
    fold(acc) + tail
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn softmax_is_stable_and_normalised() {
        let mut x = [1000.0, 1001.0, 999.0, 0.0, 0.0, 0.0];
        softmax_rows(&mut x, 3);
        assert!(x.iter().all(|v| v.is_finite()));
        assert!((x[0] + x[1] + x[2] - 1.0).abs() < 1e-6);
        assert!(x[1] > x[0] && x[0] > x[2]);
        assert!((x[3] - 1.0 / 3.0).abs() < 1e-6);
    }

    /// The vector paths (AVX-512 or AVX here, whichever the CPU has) give the bits of the
    /// kernels written one element at a time, as the Cortex-M7 runs them.
    #[test]
    fn dispatched_paths_give_the_scalar_bits() {
        let mut x = [0.0f32; 16 * 37 + 5];
        for (i, v) in x.iter_mut().enumerate() {
            *v = ((i * 7919) % 1000) as f32 * 0.02 - 10.0;
        }
        x[3] = f32::NAN;
        x[40] = f32::INFINITY;
        x[41] = f32::NEG_INFINITY;
        x[42] = -0.0;
        let scalar = |f: &dyn Fn(&mut [f32])| {
            let mut y = x;
            f(&mut y);
            // Every NaN as one: which NaN an invalid operation yields is not part of the
            // result (x86 vector and scalar code differ in its sign).
            y.map(|v| {
                if v.is_nan() {
                    f32::NAN.to_bits()
                } else {
                    v.to_bits()
                }
            })
        };
        for width in [4, 16, 37, 64] {
            let ours = scalar(&|y| softmax_rows(y, width));
            let one_by_one = scalar(&|y| {
                for row in y.chunks_exact_mut(width) {
                    let max = row.iter().fold(f32::NEG_INFINITY, |m, &v| m.max(v));
                    row.iter_mut().for_each(|v| *v = exp(*v - max));
                    let inv = 1.0 / sum(row);
                    row.iter_mut().for_each(|v| *v *= inv);
                }
            });
            assert_eq!(ours, one_by_one, "softmax rows of {width}");
        }
        let one_by_one = scalar(&|y| {
            y.iter_mut().for_each(|v| {
                *v = 0.5 * *v * (1.0 + erf(*v * core::f32::consts::FRAC_1_SQRT_2));
            })
        });
        assert_eq!(scalar(&|y| gelu(y)), one_by_one, "gelu");
    }

    #[test]
    fn erf_agrees_with_libm() {
        let mut worst = 0.0f32;
        for i in -6000..=6000 {
            let x = i as f32 * 1e-3;
            worst = worst.max((erf(x) - libm::erff(x)).abs());
        }
        // The formula's 1.5·10⁻⁷ plus the rounding of `1 − …` in f32.
        assert!(worst < 6e-7, "worst absolute error {worst:e}");
        assert!(erf(0.0).abs() < 2e-7);
        assert_eq!(erf(f32::INFINITY), 1.0);
        assert_eq!(erf(f32::NEG_INFINITY), -1.0);
        assert!(erf(f32::NAN).is_nan());
    }

    #[test]
    fn gelu_matches_known_values() {
        let mut x = [0.0, 1.0, -1.0];
        gelu(&mut x);
        assert_eq!(x[0], 0.0);
        assert!((x[1] - 0.841_344_7).abs() < 1e-6);
        assert!((x[2] + 0.158_655_3).abs() < 1e-6);
    }
}

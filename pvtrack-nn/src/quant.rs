//! Int8 weights with one scale per row: `w ≈ q · scale[row]`, `q` in `-127..=127`.
//!
//! The scheme is symmetric (zero stays exactly zero, and `-128` is never written, so negating a
//! row never overflows) and per row, which for a `Linear` weight `[out, in]` is per output
//! channel: one row's large weights do not coarsen another row's. Kernels never compute in
//! int8; they turn a row back into `f32` with [`dequantize`] as they pack it (see
//! `crate::gemm`), so an int8 layer gives exactly the bits of the `f32` layer whose weights
//! are the dequantized values, on every target.

use crate::error::NnError;
use crate::tensor::{dims_of, Shape};

/// Largest magnitude of a quantized value.
pub const QUANT_MAX: i8 = 127;

/// The `f32` a quantized value stands for. The one formula every path uses.
#[inline(always)]
pub fn dequantize(q: i8, scale: f32) -> f32 {
    f32::from(q) * scale
}

/// Quantizes `row` into `out` (same length) and answers the row's scale,
/// `max |w| / 127`: every value is then within `scale / 2` of [`dequantize`] of its code.
/// An all-zero row gets scale 0 and codes 0. Fails on a non-finite weight or a length mismatch.
pub fn quantize_row(row: &[f32], out: &mut [i8]) -> Result<f32, NnError> {
    if row.len() != out.len() {
        return Err(NnError::LengthMismatch {
            expected: row.len(),
            found: out.len(),
        });
    }
    if row.iter().any(|w| !w.is_finite()) {
        return Err(NnError::InvalidParameter {
            what: "weight to quantize is not finite",
        });
    }
    let max = row.iter().fold(0.0f32, |m, w| m.max(libm::fabsf(*w)));
    let scale = max / f32::from(QUANT_MAX);
    if scale == 0.0 {
        // All zero, or so small that the scale underflows: zero is the best code for each.
        out.fill(0);
        return Ok(0.0);
    }
    let limit = f32::from(QUANT_MAX);
    for (q, w) in out.iter_mut().zip(row) {
        // |w / scale| ≤ 127 up to rounding; the clamp keeps a rounding overshoot in range.
        *q = libm::roundf(w / scale).clamp(-limit, limit) as i8;
    }
    Ok(scale)
}

/// A `[rows, cols]` int8 matrix with one scale per row, borrowed (e.g. read in place from a
/// weights container).
#[derive(Clone, Copy, Debug)]
pub struct QuantizedMatrix<'a> {
    values: &'a [i8],
    scales: &'a [f32],
    rows: usize,
    cols: usize,
}

impl<'a> QuantizedMatrix<'a> {
    /// Checks `shape` is `[rows, cols]`, `values` holds `rows · cols` codes and `scales` one
    /// finite, non-negative scale per row.
    pub fn new(values: &'a [i8], scales: &'a [f32], shape: Shape) -> Result<Self, NnError> {
        let [rows, cols] = dims_of::<2>("quantized matrix", &shape)?;
        let len = rows.checked_mul(cols).ok_or(NnError::ShapeOverflow)?;
        if values.len() != len {
            return Err(NnError::LengthMismatch {
                expected: len,
                found: values.len(),
            });
        }
        if scales.len() != rows {
            return Err(NnError::LengthMismatch {
                expected: rows,
                found: scales.len(),
            });
        }
        if scales.iter().any(|s| !(s.is_finite() && *s >= 0.0)) {
            return Err(NnError::InvalidParameter {
                what: "quantization scale is negative or not finite",
            });
        }
        Ok(Self {
            values,
            scales,
            rows,
            cols,
        })
    }

    /// The shape `[rows, cols]`.
    pub fn shape(&self) -> Shape {
        Shape::of([self.rows, self.cols])
    }

    /// The codes, row-major.
    pub fn values(&self) -> &'a [i8] {
        self.values
    }

    /// One scale per row.
    pub fn scales(&self) -> &'a [f32] {
        self.scales
    }

    /// Row `r` dequantized into `out` (at least `cols` long; only its front is written).
    /// Does nothing if `r` is out of range.
    pub fn dequantize_row(&self, r: usize, out: &mut [f32]) {
        let (Some(&scale), Some(codes)) = (
            self.scales.get(r),
            self.values.get(r * self.cols..(r + 1) * self.cols),
        ) else {
            return;
        };
        for (w, &q) in out.iter_mut().zip(codes) {
            *w = dequantize(q, scale);
        }
    }
}

/// The weights of a dense product, `[out, in]` row-major: `f32` or int8 with a scale per row.
#[derive(Clone, Copy, Debug)]
pub enum WeightRows<'a> {
    /// Plain floats.
    F32(&'a [f32]),
    /// Codes and one scale per row (the caller checked the lengths, as [`QuantizedMatrix`] does).
    I8 {
        /// The codes, row-major.
        values: &'a [i8],
        /// One scale per row.
        scales: &'a [f32],
    },
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Any finite row: codes in ±127 with the largest magnitude at 127, every weight within
        /// half a step of its code (up to the float rounding of `w / scale`), signs kept, and
        /// quantizing the dequantized row gives the same codes.
        #[test]
        fn quantizing_rounds_to_the_nearest_step(
            row in proptest::collection::vec(-1e6f32..1e6, 1..96),
            magnitude in -30i32..30,
        ) {
            let row: Vec<f32> = row.iter().map(|w| w * libm::powf(2.0, magnitude as f32)).collect();
            let mut codes = vec![0i8; row.len()];
            let scale = quantize_row(&row, &mut codes).unwrap();
            let max = row.iter().fold(0.0f32, |m, w| m.max(w.abs()));
            prop_assert!(scale >= 0.0 && scale.is_finite());
            if scale == 0.0 {
                prop_assert!(codes.iter().all(|&q| q == 0));
                return Ok(());
            }
            prop_assert!(codes.iter().all(|&q| q != i8::MIN));
            prop_assert_eq!(codes.iter().map(|q| q.unsigned_abs()).max(), Some(127));
            for (&w, &q) in row.iter().zip(&codes) {
                let error = (w - dequantize(q, scale)).abs();
                prop_assert!(error <= 0.5 * scale + 1e-6 * max, "{} {} {}", w, q, scale);
                prop_assert!(q == 0 || (q > 0) == (w > 0.0));
            }
            let again: Vec<f32> = codes.iter().map(|&q| dequantize(q, scale)).collect();
            let mut codes_again = vec![0i8; row.len()];
            quantize_row(&again, &mut codes_again).unwrap();
            prop_assert_eq!(codes_again, codes);
        }
    }

    #[test]
    fn every_value_is_within_half_a_step_of_its_code() {
        let row = [0.5f32, -1.27, 0.0, 0.003, 1.0, -0.25];
        let mut q = [0i8; 6];
        let scale = quantize_row(&row, &mut q).unwrap();
        assert_eq!(scale, 1.27 / 127.0);
        assert_eq!(q[1], -127);
        assert_eq!(q[2], 0);
        for (w, &c) in row.iter().zip(&q) {
            assert!(
                (w - dequantize(c, scale)).abs() <= scale / 2.0 * 1.0001,
                "{w} {c}"
            );
        }
    }

    #[test]
    fn a_zero_row_has_scale_zero_and_bad_rows_are_refused() {
        let mut q = [5i8; 3];
        assert_eq!(quantize_row(&[0.0; 3], &mut q), Ok(0.0));
        assert_eq!(q, [0; 3]);
        assert!(quantize_row(&[1.0, f32::NAN, 0.0], &mut q).is_err());
        assert!(quantize_row(&[1.0, f32::INFINITY, 0.0], &mut q).is_err());
        assert!(quantize_row(&[1.0, 2.0], &mut q).is_err());
    }

    #[test]
    fn a_matrix_checks_its_lengths_and_scales() {
        let values = [1i8, 2, 3, 4, 5, 6];
        let shape = Shape::of([2, 3]);
        let m = QuantizedMatrix::new(&values, &[0.5, 2.0], shape).unwrap();
        let mut row = [0.0f32; 3];
        m.dequantize_row(1, &mut row);
        assert_eq!(row, [8.0, 10.0, 12.0]);
        assert!(QuantizedMatrix::new(&values[..5], &[0.5, 2.0], shape).is_err());
        assert!(QuantizedMatrix::new(&values, &[0.5], shape).is_err());
        assert!(QuantizedMatrix::new(&values, &[0.5, f32::NAN], shape).is_err());
        assert!(QuantizedMatrix::new(&values, &[0.5, -1.0], shape).is_err());
        assert!(QuantizedMatrix::new(&values, &[0.5, 2.0], Shape::of([6])).is_err());
    }
}

//! Bilinear resizing of a feature map and bilinear sampling at sub-pixel points (HWC maps).

use crate::error::{expect_dim, NnError};
use crate::tensor::{dims_of, Tensor, TensorMut};

/// The two source taps and the weight of the second, for output index `o` of `out_len` over an
/// axis of `in_len`, with half-pixel centres (torch's `align_corners=False`).
#[inline(always)]
fn half_pixel_taps(o: usize, in_len: usize, out_len: usize) -> (usize, usize, f32) {
    let scale = in_len as f32 / out_len as f32;
    let src = ((o as f32 + 0.5) * scale - 0.5).max(0.0);
    let i0 = (src as usize).min(in_len - 1);
    let i1 = (i0 + 1).min(in_len - 1);
    (i0, i1, src - i0 as f32)
}

/// Blends four pixels of `map` (`w` wide, `c` channels) into `out_px`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn blend(
    map: &[f32],
    w: usize,
    c: usize,
    (y0, y1, fy): (usize, usize, f32),
    (x0, x1, fx): (usize, usize, f32),
    out_px: &mut [f32],
) {
    let px = |y: usize, x: usize| &map[(y * w + x) * c..][..c];
    let (p00, p01, p10, p11) = (px(y0, x0), px(y0, x1), px(y1, x0), px(y1, x1));
    let (w00, w01) = ((1.0 - fy) * (1.0 - fx), (1.0 - fy) * fx);
    let (w10, w11) = (fy * (1.0 - fx), fy * fx);
    for (k, o) in out_px.iter_mut().enumerate() {
        *o = w00 * p00[k] + w01 * p01[k] + w10 * p10[k] + w11 * p11[k];
    }
}

/// Resizes `input[h, w, c]` to `out[ho, wo, c]` bilinearly, as torch's
/// `interpolate(mode="bilinear", align_corners=False)` (and candle's `upsample_bilinear2d`).
pub fn resize_bilinear(input: Tensor<'_>, out: &mut TensorMut<'_>) -> Result<(), NnError> {
    let [h, w, c] = dims_of::<3>("resize input", input.shape())?;
    let [ho, wo, oc] = dims_of::<3>("resize output", out.shape())?;
    expect_dim("resize channels", c, oc)?;
    if h == 0 || w == 0 {
        return Err(NnError::InvalidParameter {
            what: "resize input must not be empty",
        });
    }
    if c == 0 || ho == 0 || wo == 0 {
        return Ok(());
    }
    let map = input.data();
    for (p, out_px) in out.data_mut().chunks_exact_mut(c).enumerate() {
        let (oy, ox) = (p / wo, p % wo);
        let ty = half_pixel_taps(oy, h, ho);
        let tx = half_pixel_taps(ox, w, wo);
        blend(map, w, c, ty, tx, out_px);
    }
    Ok(())
}

/// The two taps and the weight of the second at coordinate `v`, clamped into `[0, len - 1]`.
/// A NaN coordinate gives tap 0 and a NaN weight (so a NaN result), never an out-of-bounds read.
#[inline(always)]
fn clamped_taps(v: f32, len: usize) -> (usize, usize, f32) {
    let v = v.max(0.0).min((len - 1) as f32);
    let i0 = (v as usize).min(len - 1);
    let i1 = (i0 + 1).min(len - 1);
    (i0, i1, v - i0 as f32)
}

/// Samples `map[h, w, c]` at `points[p, 2]` given as `(x, y)` in pixels, integer coordinates
/// being pixel centres; points outside are clamped to the border. Writes `out[p, c]`.
pub fn sample_bilinear(
    map: Tensor<'_>,
    points: Tensor<'_>,
    out: &mut TensorMut<'_>,
) -> Result<(), NnError> {
    let [h, w, c] = dims_of::<3>("sample map", map.shape())?;
    let [p, two] = dims_of::<2>("sample points", points.shape())?;
    let [op, oc] = dims_of::<2>("sample output", out.shape())?;
    expect_dim("sample point coordinates", 2, two)?;
    expect_dim("sample output points", p, op)?;
    expect_dim("sample output channels", c, oc)?;
    if h == 0 || w == 0 {
        return Err(NnError::InvalidParameter {
            what: "sampled map must not be empty",
        });
    }
    if c == 0 {
        return Ok(());
    }
    let data = map.data();
    for (xy, out_px) in points
        .data()
        .chunks_exact(2)
        .zip(out.data_mut().chunks_exact_mut(c))
    {
        let tx = clamped_taps(xy[0], w);
        let ty = clamped_taps(xy[1], h);
        blend(data, w, c, ty, tx, out_px);
    }
    Ok(())
}

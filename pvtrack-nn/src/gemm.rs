//! The register-tiled core of `Linear` and `matmul_transposed`:
//! `out[r][o] = bias[o] + Σ_i x[r][i]·w[o][i]`, with `w` row-major `[out, in]` as torch stores it.
//!
//! Weights are packed, [`TILE_COLS`] outputs × up to [`PANEL_DEPTH`] inputs at a time, into a
//! small stack panel laid out input-major, so the inner loop broadcasts one input value and
//! multiplies it into a contiguous row of weights: [`TILE_ROWS`]·[`TILE_COLS`] independent
//! accumulators, no horizontal sums. Every output is summed in input order (bias first), the
//! same order on every target; ragged edges read a clamped row or a zero weight and drop the
//! result, so no branch depends on the data.

/// Input rows per tile.
const TILE_ROWS: usize = 4;
/// Outputs per tile (two SSE registers per row).
const TILE_COLS: usize = 8;
/// Inputs per packed panel (the panel is `TILE_COLS · PANEL_DEPTH` floats, 2 KiB, on the stack).
const PANEL_DEPTH: usize = 64;

type Tile = [[f32; TILE_COLS]; TILE_ROWS];

/// `acc[t][j] += x[t][i]·panel[i][j]` for `i < depth`.
#[inline(always)]
fn tile_kernel(acc: &mut Tile, x: [&[f32]; TILE_ROWS], panel: &[f32], depth: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use core::arch::x86_64::{
            __m128, _mm_add_ps, _mm_loadu_ps, _mm_mul_ps, _mm_set1_ps, _mm_storeu_ps,
        };
        let panel = &panel[..depth * TILE_COLS];
        let x = x.map(|row| &row[..depth]);
        // SAFETY: SSE2 is always present on x86-64. Each load/store covers 4 floats starting
        // at index 0 or 4 of an 8-float row of `acc`, or at `i * 8` and `i * 8 + 4` of `panel`
        // with `i < depth` and `panel.len() == depth * 8`: all in bounds.
        unsafe {
            let mut lo: [__m128; TILE_ROWS] = [_mm_set1_ps(0.0); TILE_ROWS];
            let mut hi: [__m128; TILE_ROWS] = [_mm_set1_ps(0.0); TILE_ROWS];
            for t in 0..TILE_ROWS {
                lo[t] = _mm_loadu_ps(acc[t].as_ptr());
                hi[t] = _mm_loadu_ps(acc[t].as_ptr().add(4));
            }
            for i in 0..depth {
                let w_lo = _mm_loadu_ps(panel.as_ptr().add(i * TILE_COLS));
                let w_hi = _mm_loadu_ps(panel.as_ptr().add(i * TILE_COLS + 4));
                for t in 0..TILE_ROWS {
                    let xv = _mm_set1_ps(*x[t].get_unchecked(i));
                    lo[t] = _mm_add_ps(lo[t], _mm_mul_ps(xv, w_lo));
                    hi[t] = _mm_add_ps(hi[t], _mm_mul_ps(xv, w_hi));
                }
            }
            for t in 0..TILE_ROWS {
                _mm_storeu_ps(acc[t].as_mut_ptr(), lo[t]);
                _mm_storeu_ps(acc[t].as_mut_ptr().add(4), hi[t]);
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    for (i, w) in panel.chunks_exact(TILE_COLS).take(depth).enumerate() {
        for t in 0..TILE_ROWS {
            let xv = x[t][i];
            for j in 0..TILE_COLS {
                acc[t][j] += xv * w[j];
            }
        }
    }
}

/// See the module doc; the caller guarantees `in_f > 0`, `out_f > 0`, `weight.len() ==
/// out_f * in_f`, `bias` (if any) has `out_f` values, and `input`/`output` hold the same
/// number of rows.
pub(crate) fn linear_tiled(
    weight: &[f32],
    bias: Option<&[f32]>,
    input: &[f32],
    in_f: usize,
    output: &mut [f32],
    out_f: usize,
) {
    let rows = (input.len() / in_f).min(output.len() / out_f);
    if rows == 0 {
        return;
    }
    let mut panel = [0.0f32; TILE_COLS * PANEL_DEPTH];
    for o0 in (0..out_f).step_by(TILE_COLS) {
        let cols = TILE_COLS.min(out_f - o0);
        for k0 in (0..in_f).step_by(PANEL_DEPTH) {
            let depth = PANEL_DEPTH.min(in_f - k0);
            for (i, packed) in panel.chunks_exact_mut(TILE_COLS).take(depth).enumerate() {
                for (j, p) in packed.iter_mut().enumerate() {
                    // Columns past `out_f` get zero weights; their sums are never stored.
                    let o = (o0 + j).min(out_f - 1);
                    let keep = if j < cols { 1.0 } else { 0.0 };
                    *p = weight[o * in_f + k0 + i] * keep;
                }
            }
            for r0 in (0..rows).step_by(TILE_ROWS) {
                let live = TILE_ROWS.min(rows - r0);
                // Rows past the end repeat the last row; their sums are never stored.
                let row = |t: usize| (r0 + t).min(rows - 1);
                let mut acc: Tile = [[0.0; TILE_COLS]; TILE_ROWS];
                for (t, acc_row) in acc.iter_mut().enumerate() {
                    let out_row = &output[row(t) * out_f..][..out_f];
                    for (j, a) in acc_row.iter_mut().enumerate().take(cols) {
                        *a = match (k0, bias) {
                            (0, Some(bias)) => bias[o0 + j],
                            (0, None) => 0.0,
                            // A later panel continues the partial sums already stored.
                            _ => out_row[o0 + j],
                        };
                    }
                }
                let x = core::array::from_fn(|t| &input[row(t) * in_f + k0..][..depth]);
                tile_kernel(&mut acc, x, &panel, depth);
                for (t, acc_row) in acc.iter().enumerate().take(live) {
                    let out_row = &mut output[(r0 + t) * out_f..][..out_f];
                    out_row[o0..o0 + cols].copy_from_slice(&acc_row[..cols]);
                }
            }
        }
    }
}

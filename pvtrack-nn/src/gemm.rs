//! The register-tiled core of `Linear` and `matmul_transposed`:
//! `out[r][o] = bias[o] + Σ_i x[r][i]·w[o][i]`, with `w` row-major `[out, in]` as torch stores it.
//!
//! Weights are packed, [`TILE_COLS`] outputs × up to [`PANEL_DEPTH`] inputs at a time, into a
//! small stack panel laid out input-major, so the inner loop broadcasts one input value and
//! multiplies it into a contiguous row of weights: [`TILE_ROWS`]·[`TILE_COLS`] independent
//! accumulators, no horizontal sums. Every output is summed in input order (bias first), the
//! same order on every target; ragged edges read a clamped row or a zero weight and drop the
//! result, so no branch depends on the data.
//!
//! On x86-64 with AVX (detected at run time, once) the tile is 8 rows × one 8-float register,
//! eight accumulators, and a tile with no ragged edge loads its sums from the output (or bias)
//! and stores them back with one vector move a row (callgrind: 35.0 → 28.8 M instructions per
//! network forward); with AVX-512 as well, two such tiles side by side are one 512-bit register
//! a row (`pvtrack bench`: network 1.81–1.85 → 1.72–1.77 ms in alternating runs); without AVX,
//! 4 rows × two SSE registers. All multiply then add (never a fused multiply-add), so every sum
//! is bit-identical on every path and to the Cortex-M7's.
//!
//! Int8 weights ([`WeightRows::I8`]) are dequantized as they are packed, so the tile kernels
//! only ever see `f32` and an int8 layer costs one conversion per weight per call.

#[cfg(target_arch = "x86_64")]
use crate::pack::pack_panel_avx;
use crate::pack::{pack_panel, PackPanel};
use crate::quant::WeightRows;

/// Input rows per tile on the SSE and scalar paths.
const TILE_ROWS: usize = 4;
/// Input rows per tile on the AVX path.
#[cfg(target_arch = "x86_64")]
const AVX_TILE_ROWS: usize = 8;
/// Outputs per tile (two SSE registers or one AVX register per row).
pub(crate) const TILE_COLS: usize = 8;
/// Inputs per packed panel (the panel is `TILE_COLS · PANEL_DEPTH` floats, 2 KiB, on the stack).
pub(crate) const PANEL_DEPTH: usize = 64;

type Tile<const R: usize> = [[f32; TILE_COLS]; R];

/// [`tile_kernel`] with AVX: one 8-float register per row.
///
/// # Safety
/// The CPU must support AVX; `panel.len() >= depth * TILE_COLS` and every `x[t].len() >= depth`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn tile_kernel_avx(
    acc: &mut Tile<AVX_TILE_ROWS>,
    x: [&[f32]; AVX_TILE_ROWS],
    panel: &[f32],
    depth: usize,
) {
    use core::arch::x86_64::{
        __m256, _mm256_add_ps, _mm256_broadcast_ss, _mm256_loadu_ps, _mm256_mul_ps,
        _mm256_storeu_ps,
    };
    let panel = &panel[..depth * TILE_COLS];
    let x = x.map(|row| &row[..depth]);
    // SAFETY: AVX is present (the caller's promise). Each load/store covers the 8 floats of a
    // row of `acc`, or of `panel` at `i * 8` with `i < depth` and `panel.len() == depth * 8`;
    // `x[t][i]` has `i < depth == x[t].len()`: all in bounds.
    unsafe {
        let mut a: [__m256; AVX_TILE_ROWS] =
            core::array::from_fn(|t| _mm256_loadu_ps(acc[t].as_ptr()));
        for i in 0..depth {
            let w = _mm256_loadu_ps(panel.as_ptr().add(i * TILE_COLS));
            for t in 0..AVX_TILE_ROWS {
                let xv = _mm256_broadcast_ss(x[t].get_unchecked(i));
                a[t] = _mm256_add_ps(a[t], _mm256_mul_ps(xv, w));
            }
        }
        for t in 0..AVX_TILE_ROWS {
            _mm256_storeu_ps(acc[t].as_mut_ptr(), a[t]);
        }
    }
}

/// [`linear_tiled`]'s loops compiled with AVX around [`tile_kernel_avx`].
///
/// # Safety
/// The CPU must support AVX; the arguments as [`linear_tiled`]'s.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn linear_avx(
    weight: WeightRows<'_>,
    bias: Option<&[f32]>,
    input: &[f32],
    in_f: usize,
    output: &mut [f32],
    out_f: usize,
) {
    // SAFETY: AVX is present (this function's contract); the arguments are passed on.
    unsafe { with_avx_kernels(weight, bias, input, in_f, output, out_f, NO_WIDE) }
}

/// [`linear_avx`] with AVX-512: tiles with no ragged edge are done two at a time, sixteen
/// columns in one 512-bit register a row ([`wide_tile_avx512`]).
///
/// # Safety
/// The CPU must support AVX-512 F and DQ (and so AVX); the arguments as [`linear_tiled`]'s.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx512f,avx512dq")]
unsafe fn linear_avx512(
    weight: WeightRows<'_>,
    bias: Option<&[f32]>,
    input: &[f32],
    in_f: usize,
    output: &mut [f32],
    out_f: usize,
) {
    let wide = |spot: FullTile<'_>, high: &[f32], output: &mut [f32]| {
        // SAFETY: AVX-512 is present (this function's contract); `linear_with` hands over only
        // pairs of tiles whose 8 rows and 16 columns all lie inside `input`, `output` and
        // `bias`, with both panels packed to the same depth.
        unsafe { wide_tile_avx512(spot, high, output) }
    };
    // SAFETY: AVX is present (this function's contract); the arguments are passed on.
    unsafe { with_avx_kernels(weight, bias, input, in_f, output, out_f, Some(wide)) }
}

/// [`linear_with`] around the AVX kernels, and `wide` for pairs of full tiles when given.
///
/// # Safety
/// The CPU must support AVX (and what `wide` needs); the arguments as [`linear_tiled`]'s.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn with_avx_kernels(
    weight: WeightRows<'_>,
    bias: Option<&[f32]>,
    input: &[f32],
    in_f: usize,
    output: &mut [f32],
    out_f: usize,
    wide: Option<impl FnMut(FullTile<'_>, &[f32], &mut [f32])>,
) {
    let kernel = |acc: &mut Tile<AVX_TILE_ROWS>, x: [&[f32]; AVX_TILE_ROWS], p: &[f32], d| {
        // SAFETY: AVX is present (this function's contract); `linear_with` passes a panel of
        // `d` packed rows and input rows of `d` values.
        unsafe { tile_kernel_avx(acc, x, p, d) }
    };
    let full = |spot: FullTile<'_>, output: &mut [f32]| {
        // SAFETY: AVX is present (this function's contract); `linear_with` hands over only
        // tiles whose 8 rows and 8 columns all lie inside `input`, `output` and `bias`.
        unsafe { full_tile_avx(spot, output) }
    };
    let kernels = (kernel, Some(full), wide, pack_panel_avx as PackPanel);
    linear_with::<AVX_TILE_ROWS>(weight, bias, input, in_f, output, out_f, kernels);
}

/// Two [`FullTile`]s side by side with AVX-512: columns `o0..o0 + 16`, the first eight packed
/// in `spot.panel`, the next eight in `high`. Each sum is the same values in the same order
/// as [`full_tile_avx`] on each half (multiply, then add), so the same bits.
///
/// # Safety
/// The CPU must support AVX-512 F and DQ; the tile's rows, its 16 columns and its inputs lie
/// inside `input`, `output`, `bias` (when given), `spot.panel` and `high`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx512f,avx512dq")]
unsafe fn wide_tile_avx512(spot: FullTile<'_>, high: &[f32], output: &mut [f32]) {
    use core::arch::x86_64::{
        __m512, _mm256_loadu_ps, _mm512_add_ps, _mm512_castps256_ps512, _mm512_insertf32x8,
        _mm512_loadu_ps, _mm512_mul_ps, _mm512_set1_ps, _mm512_setzero_ps, _mm512_storeu_ps,
    };
    let FullTile {
        input,
        in_f,
        out_f,
        bias,
        panel,
        r0,
        o0,
        k0,
        depth,
    } = spot;
    let out_at = |t: usize| (r0 + t) * out_f + o0;
    let x_at = |t: usize| (r0 + t) * in_f + k0;
    // SAFETY: as in `full_tile_avx`, with o0 + 16 <= out_f and `high` as long as `panel`.
    unsafe {
        let mut a: [__m512; AVX_TILE_ROWS] = core::array::from_fn(|t| match (k0, bias) {
            (0, Some(bias)) => _mm512_loadu_ps(bias.as_ptr().add(o0)),
            (0, None) => _mm512_setzero_ps(),
            // A later panel continues the partial sums already stored.
            _ => _mm512_loadu_ps(output.as_ptr().add(out_at(t))),
        });
        // Row pointers as `full_tile_avx` makes them: there, offsets taken from an array
        // instead had LLVM rebuild every row's address in each step of the loop (+7 %
        // instructions per forward, callgrind).
        let x: [*const f32; AVX_TILE_ROWS] = core::array::from_fn(|t| input.as_ptr().add(x_at(t)));
        for i in 0..depth {
            let low = _mm256_loadu_ps(panel.as_ptr().add(i * TILE_COLS));
            let w = _mm512_insertf32x8::<1>(
                _mm512_castps256_ps512(low),
                _mm256_loadu_ps(high.as_ptr().add(i * TILE_COLS)),
            );
            for t in 0..AVX_TILE_ROWS {
                let xv = _mm512_set1_ps(*x[t].add(i));
                a[t] = _mm512_add_ps(a[t], _mm512_mul_ps(xv, w));
            }
        }
        for (t, v) in a.iter().enumerate() {
            _mm512_storeu_ps(output.as_mut_ptr().add(out_at(t)), *v);
        }
    }
}

/// A tile whose rows and [`TILE_COLS`] columns are all real: rows `r0..r0 + R` of the input
/// and output, outputs `o0..o0 + TILE_COLS`, inputs `k0..k0 + depth` (packed in `panel`).
#[derive(Clone, Copy)]
struct FullTile<'a> {
    input: &'a [f32],
    in_f: usize,
    out_f: usize,
    bias: Option<&'a [f32]>,
    panel: &'a [f32],
    r0: usize,
    o0: usize,
    k0: usize,
    depth: usize,
}

impl<'a> FullTile<'a> {
    /// This tile's shared parts (input, sizes, bias) at another position, with `panel`.
    fn at(&self, panel: &'a [f32], r0: usize, o0: usize, k0: usize, depth: usize) -> Self {
        Self {
            panel,
            r0,
            o0,
            k0,
            depth,
            ..*self
        }
    }
}

/// A [`FullTile`] with AVX, its sums started from and stored to `output` directly (a vector
/// load and store a row, instead of the element-wise copies the ragged tiles need): the same
/// values in the same order as [`tile_kernel_avx`] on the copied tile, so the same bits.
///
/// # Safety
/// The CPU must support AVX; the tile's rows, columns and inputs lie inside `input`, `output`,
/// `bias` (when given) and `panel`, as [`FullTile`] says.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn full_tile_avx(spot: FullTile<'_>, output: &mut [f32]) {
    use core::arch::x86_64::{
        __m256, _mm256_add_ps, _mm256_broadcast_ss, _mm256_loadu_ps, _mm256_mul_ps,
        _mm256_setzero_ps, _mm256_storeu_ps,
    };
    let FullTile {
        input,
        in_f,
        out_f,
        bias,
        panel,
        r0,
        o0,
        k0,
        depth,
    } = spot;
    let out_at = |t: usize| (r0 + t) * out_f + o0;
    let x_at = |t: usize| (r0 + t) * in_f + k0;
    // SAFETY: by the caller's promise every row r0 + t < rows, o0 + 8 <= out_f, k0 + depth
    // <= in_f, `bias` has out_f values and `panel` at least depth · 8: all loads and stores
    // below are in bounds.
    unsafe {
        let mut a: [__m256; AVX_TILE_ROWS] = core::array::from_fn(|t| match (k0, bias) {
            (0, Some(bias)) => _mm256_loadu_ps(bias.as_ptr().add(o0)),
            (0, None) => _mm256_setzero_ps(),
            // A later panel continues the partial sums already stored.
            _ => _mm256_loadu_ps(output.as_ptr().add(out_at(t))),
        });
        let x: [*const f32; AVX_TILE_ROWS] = core::array::from_fn(|t| input.as_ptr().add(x_at(t)));
        for i in 0..depth {
            let w = _mm256_loadu_ps(panel.as_ptr().add(i * TILE_COLS));
            for t in 0..AVX_TILE_ROWS {
                let xv = _mm256_broadcast_ss(&*x[t].add(i));
                a[t] = _mm256_add_ps(a[t], _mm256_mul_ps(xv, w));
            }
        }
        for (t, v) in a.iter().enumerate() {
            _mm256_storeu_ps(output.as_mut_ptr().add(out_at(t)), *v);
        }
    }
}

/// `acc[t][j] += x[t][i]·panel[i][j]` for `i < depth`.
#[inline(always)]
fn tile_kernel(acc: &mut Tile<TILE_ROWS>, x: [&[f32]; TILE_ROWS], panel: &[f32], depth: usize) {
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

/// See the module doc; the caller guarantees `in_f > 0`, `out_f > 0`, `weight` holds
/// `out_f * in_f` values (and, int8, `out_f` scales), `bias` (if any) has `out_f` values, and
/// `input`/`output` hold the same number of rows.
pub(crate) fn linear_tiled(
    weight: WeightRows<'_>,
    bias: Option<&[f32]>,
    input: &[f32],
    in_f: usize,
    output: &mut [f32],
    out_f: usize,
) {
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::has_avx512() {
        // SAFETY: the CPU supports AVX-512 F and DQ (just checked); the arguments are passed
        // on unchanged.
        unsafe { linear_avx512(weight, bias, input, in_f, output, out_f) };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::has_avx() {
        // SAFETY: the CPU supports AVX (just checked); the arguments are passed on unchanged.
        unsafe { linear_avx(weight, bias, input, in_f, output, out_f) };
        return;
    }
    linear_with::<TILE_ROWS>(
        weight,
        bias,
        input,
        in_f,
        output,
        out_f,
        (tile_kernel, NO_FULL, NO_WIDE, pack_panel as PackPanel),
    );
}

/// No separate full-tile kernel: every tile goes through the copied accumulators.
const NO_FULL: Option<fn(FullTile<'_>, &mut [f32])> = None;
/// A kernel for two full tiles side by side: the first tile, the second's panel, the output.
type WideKernel = fn(FullTile<'_>, &[f32], &mut [f32]);
/// No kernel for two full tiles side by side.
const NO_WIDE: Option<WideKernel> = None;

/// The packing and tiling loops around `kernel`, `R` rows a tile.
#[inline(always)]
fn linear_with<const R: usize>(
    weight: WeightRows<'_>,
    bias: Option<&[f32]>,
    input: &[f32],
    in_f: usize,
    output: &mut [f32],
    out_f: usize,
    // The tile kernel, the kernel for tiles with no ragged edge (if there is one), the kernel
    // for two such tiles side by side (if there is one) and the panel packer.
    (mut kernel, mut full, mut wide, pack): (
        impl FnMut(&mut Tile<R>, [&[f32]; R], &[f32], usize),
        Option<impl FnMut(FullTile<'_>, &mut [f32])>,
        Option<impl FnMut(FullTile<'_>, &[f32], &mut [f32])>,
        PackPanel,
    ),
) {
    let rows = (input.len() / in_f).min(output.len() / out_f);
    if rows == 0 {
        return;
    }
    // What every tile shares; each takes its own panel and position.
    let shared = FullTile {
        input,
        in_f,
        out_f,
        bias,
        panel: &[],
        r0: 0,
        o0: 0,
        k0: 0,
        depth: 0,
    };
    let mut panel = [0.0f32; TILE_COLS * PANEL_DEPTH];
    // The second panel of a pair of tiles (only with a `wide` kernel).
    let mut high = [0.0f32; TILE_COLS * PANEL_DEPTH];
    let mut o0 = 0;
    while o0 < out_f {
        if let (Some(wide), true) = (wide.as_mut(), o0 + 2 * TILE_COLS <= out_f) {
            // Two panels' worth of columns at once.
            for k0 in (0..in_f).step_by(PANEL_DEPTH) {
                let depth = PANEL_DEPTH.min(in_f - k0);
                let o1 = o0 + TILE_COLS;
                // SAFETY: as below.
                unsafe { pack(&mut panel, weight, in_f, o0, TILE_COLS, k0, depth) };
                // SAFETY: as below.
                unsafe { pack(&mut high, weight, in_f, o1, TILE_COLS, k0, depth) };
                let (low, high) = (&panel[..depth * TILE_COLS], &high[..depth * TILE_COLS]);
                for r0 in (0..rows).step_by(R) {
                    if r0 + R <= rows {
                        wide(shared.at(low, r0, o0, k0, depth), high, output);
                    } else {
                        for (panel, o0) in [(low, o0), (high, o1)] {
                            let spot = shared.at(panel, r0, o0, k0, depth);
                            ragged_tile(spot, rows, TILE_COLS, &mut kernel, output);
                        }
                    }
                }
            }
            o0 += 2 * TILE_COLS;
            continue;
        }
        let cols = TILE_COLS.min(out_f - o0);
        for k0 in (0..in_f).step_by(PANEL_DEPTH) {
            let depth = PANEL_DEPTH.min(in_f - k0);
            // SAFETY: the packer suits this CPU: `linear_avx` and `linear_avx512`, which run
            // only where AVX is present, are the only callers passing the AVX one.
            unsafe { pack(&mut panel, weight, in_f, o0, cols, k0, depth) };
            for r0 in (0..rows).step_by(R) {
                if let (Some(full), TILE_COLS, true) = (full.as_mut(), cols, r0 + R <= rows) {
                    full(
                        shared.at(&panel[..depth * TILE_COLS], r0, o0, k0, depth),
                        output,
                    );
                    continue;
                }
                // The whole panel array, not its packed part: sliced, the Cortex-M7 build
                // runs 17 % more instructions per update (125.3 M against 107.3 M).
                let spot = shared.at(&panel, r0, o0, k0, depth);
                ragged_tile(spot, rows, cols, &mut kernel, output);
            }
        }
        o0 += TILE_COLS;
    }
}

/// One tile through the copied accumulators, `cols` of its columns real: rows past `rows`
/// repeat the last row, and their sums (and columns past `cols`) are never stored. `spot`
/// says where, as for a [`FullTile`].
#[inline(always)]
fn ragged_tile<const R: usize>(
    spot: FullTile<'_>,
    rows: usize,
    cols: usize,
    kernel: &mut impl FnMut(&mut Tile<R>, [&[f32]; R], &[f32], usize),
    output: &mut [f32],
) {
    let FullTile {
        input,
        in_f,
        out_f,
        bias,
        panel,
        r0,
        o0,
        k0,
        depth,
    } = spot;
    let live = R.min(rows - r0);
    let row = |t: usize| (r0 + t).min(rows - 1);
    let mut acc: Tile<R> = [[0.0; TILE_COLS]; R];
    for (t, acc_row) in acc.iter_mut().enumerate() {
        let out_row = &output[row(t) * out_f..][..out_f];
        // Element by element from the source (a slice copy or skipping the zero case stops
        // LLVM keeping the Cortex-M7 accumulators in registers: 20 % more instructions there).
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
    kernel(&mut acc, x, panel, depth);
    for (t, acc_row) in acc.iter().enumerate().take(live) {
        let out_row = &mut output[(r0 + t) * out_f..][..out_f];
        out_row[o0..o0 + cols].copy_from_slice(&acc_row[..cols]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fixed pseudo-random fill (xorshift), values in [-1, 1).
    fn fill(n: usize, seed: u32) -> [f32; 4096] {
        let mut s = seed | 1;
        let mut out = [0.0; 4096];
        for v in out.iter_mut().take(n) {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            *v = (s >> 8) as f32 / (1u32 << 23) as f32 - 1.0;
        }
        out
    }

    /// Every path sums in the same order: the AVX-512 and AVX tiles equal the SSE/scalar tiles
    /// bit for bit (ragged rows and columns, more than one panel, with and without bias), and
    /// int8 weights give the bits of their dequantized floats.
    #[test]
    fn every_path_gives_the_same_bits() {
        for &(rows, in_f, out_f) in &[
            (1, 3, 5),
            (13, 70, 9),
            (64, 48, 48),
            (17, 130, 24),
            (16, 40, 40),
            (9, 64, 32),
        ] {
            let weight = fill(out_f * in_f, 7);
            let bias = fill(out_f, 11);
            let input = fill(rows * in_f, 3);
            let (w, b, x) = (
                &weight[..out_f * in_f],
                &bias[..out_f],
                &input[..rows * in_f],
            );
            let mut codes = [0i8; 4096];
            let mut scales = [0.0f32; 64];
            let mut dequantized = [0.0f32; 4096];
            for (o, scale) in scales.iter_mut().enumerate().take(out_f) {
                let row = o * in_f..(o + 1) * in_f;
                *scale =
                    crate::quant::quantize_row(&w[row.clone()], &mut codes[row.clone()]).unwrap();
                for i in row {
                    dequantized[i] = crate::quant::dequantize(codes[i], *scale);
                }
            }
            let int8 = WeightRows::I8 {
                values: &codes[..out_f * in_f],
                scales: &scales[..out_f],
            };
            for (weights, w) in [
                (WeightRows::F32(w), w),
                (int8, &dequantized[..out_f * in_f]),
            ] {
                for bias in [Some(b), None] {
                    check_paths(weights, w, bias, x, rows, in_f, out_f);
                }
            }
        }
    }

    /// Every path over `weights` against a plain loop over `w` (their float values).
    fn check_paths(
        weights: WeightRows<'_>,
        w: &[f32],
        bias: Option<&[f32]>,
        x: &[f32],
        rows: usize,
        in_f: usize,
        out_f: usize,
    ) {
        let mut reference = [0.0f32; 4096];
        let mut scalar = [0.0f32; 4096];
        let n = rows * out_f;
        linear_with::<TILE_ROWS>(
            weights,
            bias,
            x,
            in_f,
            &mut scalar[..n],
            out_f,
            (tile_kernel, NO_FULL, NO_WIDE, pack_panel as PackPanel),
        );
        linear_tiled(weights, bias, x, in_f, &mut reference[..n], out_f);
        // The AVX path by itself too, where the dispatch above took AVX-512.
        #[cfg(target_arch = "x86_64")]
        let mut avx = [0.0f32; 4096];
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::has_avx() {
            // SAFETY: the CPU supports AVX (just checked).
            unsafe { linear_avx(weights, bias, x, in_f, &mut avx[..n], out_f) };
            assert_eq!(avx[..n], reference[..n]);
        }
        for r in 0..rows {
            for o in 0..out_f {
                let mut sum = bias.map_or(0.0, |b| b[o]);
                for i in 0..in_f {
                    sum += x[r * in_f + i] * w[o * in_f + i];
                }
                assert_eq!(sum.to_bits(), reference[r * out_f + o].to_bits());
                assert_eq!(sum.to_bits(), scalar[r * out_f + o].to_bits());
            }
        }
    }
}

//! Packing weight panels for [`crate::gemm`]: `TILE_COLS` output rows × up to `PANEL_DEPTH`
//! inputs, laid out input-major, f32 as they are or int8 dequantized on the way
//! ([`crate::quant::dequantize`]). Every packer writes the same panel, bit for bit.

use crate::gemm::{PANEL_DEPTH, TILE_COLS};
use crate::quant::{dequantize, WeightRows};

/// Packs `weight[o0 + j][k0 + i]` into `panel[i][j]` for `i < depth`, `j < TILE_COLS`;
/// columns past `cols` (past `out_f`) get zero weights, their sums are never stored.
#[inline(always)]
pub(crate) fn pack_panel(
    panel: &mut [f32; TILE_COLS * PANEL_DEPTH],
    weight: WeightRows<'_>,
    in_f: usize,
    o0: usize,
    cols: usize,
    k0: usize,
    depth: usize,
) {
    match weight {
        WeightRows::F32(weight) => {
            pack_rows(panel, weight, in_f, o0, cols, k0, depth, |w, _| w);
        }
        WeightRows::I8 { values, scales } => {
            pack_panel_i8(panel, values, scales, in_f, o0, cols, k0, depth);
        }
    }
}

/// [`pack_panel`] over rows of any element type: `value(element, j)` is the `f32` the kernels
/// see for an element of tile column `j`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn pack_rows<T: Copy>(
    panel: &mut [f32; TILE_COLS * PANEL_DEPTH],
    weight: &[T],
    in_f: usize,
    o0: usize,
    cols: usize,
    k0: usize,
    depth: usize,
    value: impl Fn(T, usize) -> f32,
) {
    let panel = &mut panel[..depth * TILE_COLS];
    if cols == TILE_COLS {
        // A full tile: eight weight rows read side by side, no clamp or mask per element.
        let rows: [&[T]; TILE_COLS] =
            core::array::from_fn(|j| &weight[(o0 + j) * in_f + k0..][..depth]);
        for (i, packed) in panel.chunks_exact_mut(TILE_COLS).enumerate() {
            for (j, (p, row)) in packed.iter_mut().zip(&rows).enumerate() {
                *p = value(row[i], j);
            }
        }
        return;
    }
    for (i, packed) in panel.chunks_exact_mut(TILE_COLS).enumerate() {
        for (j, p) in packed.iter_mut().enumerate() {
            *p = if j < cols {
                value(weight[(o0 + j) * in_f + k0 + i], j)
            } else {
                0.0
            };
        }
    }
}

/// A panel packer: [`pack_panel`] or, with AVX, [`pack_panel_avx`] (unsafe: it needs AVX).
pub(crate) type PackPanel = unsafe fn(
    &mut [f32; TILE_COLS * PANEL_DEPTH],
    WeightRows<'_>,
    usize,
    usize,
    usize,
    usize,
    usize,
);

/// [`pack_panel`] for AVX: full tiles are packed eight inputs at a time by an 8×8 register
/// transpose (eight row loads, 24 shuffles, eight stores) instead of 64 scalar moves; the
/// packing was 5 % of a network forward. Int8 rows are widened and scaled eight codes at a
/// time before the same transpose (callgrind: 21.99 → 21.57 M instructions per forward with the
/// int8 model). The same panel as [`pack_panel`], bit for bit.
///
/// # Safety
/// The CPU must support AVX; the arguments as [`pack_panel`]'s.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
pub(crate) unsafe fn pack_panel_avx(
    panel: &mut [f32; TILE_COLS * PANEL_DEPTH],
    weight: WeightRows<'_>,
    in_f: usize,
    o0: usize,
    cols: usize,
    k0: usize,
    depth: usize,
) {
    use core::arch::x86_64::{
        __m256, _mm256_castsi128_si256, _mm256_cvtepi32_ps, _mm256_insertf128_si256,
        _mm256_loadu_ps, _mm256_mul_ps, _mm256_set1_ps, _mm_cvtepi8_epi32, _mm_loadl_epi64,
        _mm_srli_si128,
    };
    if cols != TILE_COLS {
        // Ragged tiles clamp per element: the scalar packer.
        pack_panel(panel, weight, in_f, o0, cols, k0, depth);
        return;
    }
    let blocks = depth / 8;
    match weight {
        WeightRows::F32(weight) => {
            let rows: [&[f32]; TILE_COLS] =
                core::array::from_fn(|j| &weight[(o0 + j) * in_f + k0..][..depth]);
            for b in 0..blocks {
                let i = b * 8;
                // SAFETY: i + 8 <= depth = every row's length, and the panel holds depth · 8
                // floats, so rows (i..i+8) and panel rows (i..i+8) are in bounds; AVX is present.
                unsafe {
                    let r: [__m256; 8] =
                        core::array::from_fn(|j| _mm256_loadu_ps(rows[j].as_ptr().add(i)));
                    store_transposed(panel, i, r);
                }
            }
            for i in blocks * 8..depth {
                for (j, row) in rows.iter().enumerate() {
                    panel[i * TILE_COLS + j] = row[i];
                }
            }
        }
        WeightRows::I8 { values, scales } => {
            let rows: [&[i8]; TILE_COLS] =
                core::array::from_fn(|j| &values[(o0 + j) * in_f + k0..][..depth]);
            let row_scales: [f32; TILE_COLS] = core::array::from_fn(|j| scales[o0 + j]);
            for b in 0..blocks {
                let i = b * 8;
                // SAFETY: i + 8 <= depth = every row's length, so each 8-byte load of codes
                // (i..i+8) is in bounds, and so are panel rows (i..i+8); AVX (and the SSE4.1 it
                // implies) is present. Each code becomes the exact f32 of its value, multiplied
                // by its row's scale: `dequantize`, lane by lane.
                unsafe {
                    let r: [__m256; 8] = core::array::from_fn(|j| {
                        let codes = _mm_loadl_epi64(rows[j].as_ptr().add(i).cast());
                        let low = _mm_cvtepi8_epi32(codes);
                        let high = _mm_cvtepi8_epi32(_mm_srli_si128::<4>(codes));
                        let wide = _mm256_insertf128_si256::<1>(_mm256_castsi128_si256(low), high);
                        _mm256_mul_ps(_mm256_cvtepi32_ps(wide), _mm256_set1_ps(row_scales[j]))
                    });
                    store_transposed(panel, i, r);
                }
            }
            for i in blocks * 8..depth {
                for (j, row) in rows.iter().enumerate() {
                    panel[i * TILE_COLS + j] = dequantize(row[i], row_scales[j]);
                }
            }
        }
    }
}

/// Stores the 8×8 block `r` (row `j` = inputs `i..i + 8` of output `j`) transposed into panel
/// rows `i..i + 8`.
///
/// # Safety
/// The CPU must support AVX; `(i + 8) · TILE_COLS <= panel.len()`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[inline]
unsafe fn store_transposed(
    panel: &mut [f32; TILE_COLS * PANEL_DEPTH],
    i: usize,
    r: [core::arch::x86_64::__m256; 8],
) {
    use core::arch::x86_64::{
        _mm256_permute2f128_ps, _mm256_shuffle_ps, _mm256_storeu_ps, _mm256_unpackhi_ps,
        _mm256_unpacklo_ps,
    };
    let t0 = _mm256_unpacklo_ps(r[0], r[1]);
    let t1 = _mm256_unpackhi_ps(r[0], r[1]);
    let t2 = _mm256_unpacklo_ps(r[2], r[3]);
    let t3 = _mm256_unpackhi_ps(r[2], r[3]);
    let t4 = _mm256_unpacklo_ps(r[4], r[5]);
    let t5 = _mm256_unpackhi_ps(r[4], r[5]);
    let t6 = _mm256_unpacklo_ps(r[6], r[7]);
    let t7 = _mm256_unpackhi_ps(r[6], r[7]);
    let u0 = _mm256_shuffle_ps::<0x44>(t0, t2);
    let u1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
    let u2 = _mm256_shuffle_ps::<0x44>(t1, t3);
    let u3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
    let u4 = _mm256_shuffle_ps::<0x44>(t4, t6);
    let u5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
    let u6 = _mm256_shuffle_ps::<0x44>(t5, t7);
    let u7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
    let columns = [
        _mm256_permute2f128_ps::<0x20>(u0, u4),
        _mm256_permute2f128_ps::<0x20>(u1, u5),
        _mm256_permute2f128_ps::<0x20>(u2, u6),
        _mm256_permute2f128_ps::<0x20>(u3, u7),
        _mm256_permute2f128_ps::<0x31>(u0, u4),
        _mm256_permute2f128_ps::<0x31>(u1, u5),
        _mm256_permute2f128_ps::<0x31>(u2, u6),
        _mm256_permute2f128_ps::<0x31>(u3, u7),
    ];
    for (c, v) in columns.iter().enumerate() {
        // SAFETY: the caller's promise: panel rows i..i + 8 are in bounds.
        unsafe { _mm256_storeu_ps(panel.as_mut_ptr().add((i + c) * TILE_COLS), *v) };
    }
}

/// [`pack_panel`] for int8 rows, each code dequantized with its row's scale; the caller
/// guarantees `values` holds the `[out, in_f]` codes and `scales` one scale per row. Not
/// inlined, so the f32 packing loop that the Cortex-M7 runs stays as small as it was.
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn pack_panel_i8(
    panel: &mut [f32; TILE_COLS * PANEL_DEPTH],
    values: &[i8],
    scales: &[f32],
    in_f: usize,
    o0: usize,
    cols: usize,
    k0: usize,
    depth: usize,
) {
    // Columns past `cols` have no row (and no scale); they are packed as zeros anyway.
    let row_scales: [f32; TILE_COLS] =
        core::array::from_fn(|j| scales.get(o0 + j).copied().unwrap_or(0.0));
    let dequantized = |q, j: usize| dequantize(q, row_scales[j]);
    pack_rows(panel, values, in_f, o0, cols, k0, depth, dequantized);
}

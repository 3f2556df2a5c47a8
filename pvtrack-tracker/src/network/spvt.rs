//! The Siamese Point-Video Transformer (paper eq. 3–6), L = [`SPVT_LAYERS`].
//!
//! ```text
//! for l in 0..L:
//!     S = spvt.l.sa(S, S);  T = spvt.l.sa(T, T)     (one set of weights for both: Siamese)
//!     S = spvt.l.ca(S, T)                             (search queries the template)
//! A_st = the last CA's attention map, averaged over heads  [M_s, M_t]
//! ```
//! With the SPVT switched off the tokens pass through unchanged and A_st is the softmax of the
//! cosine similarities (same temperature), so the HPN still pairs each search token.

use pvtrack_nn::{
    l2_normalize_rows, matmul_transposed, softmax_rows, AttentionBlock, Bump, Shape, Tensor,
    TensorMut,
};

use super::layers::Loader;
use super::NetworkError;
use crate::config::{
    ATTENTION_TEMPERATURE, SEARCH_TOKENS, SPVT_LAYERS, TEMPLATE_TOKENS, TOKEN_CHANNELS,
};

/// The SA and CA block of every layer.
pub(crate) struct Spvt<'w> {
    layers: [[AttentionBlock<'w>; 2]; SPVT_LAYERS],
}

const NAMES: [[&str; 2]; 3] = [
    ["spvt.0.sa", "spvt.0.ca"],
    ["spvt.1.sa", "spvt.1.ca"],
    ["spvt.2.sa", "spvt.2.ca"],
];
const _: () = assert!(NAMES.len() == SPVT_LAYERS, "one name pair per SPVT layer");

impl<'w> Spvt<'w> {
    // Not inlined (nor the other branches' `load`): inlined, `Network::load` held every
    // branch's temporaries at once, 8 KiB of the firmware's stack.
    #[inline(never)]
    pub(crate) fn load<C>(l: &Loader<'_, 'w, C>) -> Result<Self, NetworkError> {
        let first = [l.block(NAMES[0][0])?, l.block(NAMES[0][1])?];
        let mut layers = [first; SPVT_LAYERS];
        for (slot, names) in layers.iter_mut().zip(NAMES).skip(1) {
            *slot = [l.block(names[0])?, l.block(names[1])?];
        }
        Ok(Self { layers })
    }

    /// Refines `search [M_s, C]` and `template [M_t, C]` in place and writes `map [M_s, M_t]`.
    pub(crate) fn forward(
        &self,
        search: &mut [f32],
        template: &mut [f32],
        map: &mut [f32],
        scratch: &mut [f32],
    ) -> Result<(), NetworkError> {
        let (ms, mt, c) = (SEARCH_TOKENS, TEMPLATE_TOKENS, TOKEN_CHANNELS);
        let mut bump = Bump::new(scratch);
        let next_search = bump.take(ms * c)?;
        let next_template = bump.take(mt * c)?;
        let rest = bump.take(bump.remaining())?;
        let mut map = TensorMut::new(map, Shape::of([ms, mt]))?;
        for (l, [sa, ca]) in self.layers.iter().enumerate() {
            let s = Tensor::new(&*search, Shape::of([ms, c]))?;
            let mut s_out = TensorMut::new(&mut *next_search, Shape::of([ms, c]))?;
            sa.forward(s, s, &mut s_out, None, rest)?;
            let t = Tensor::new(&*template, Shape::of([mt, c]))?;
            let mut t_out = TensorMut::new(&mut *next_template, Shape::of([mt, c]))?;
            sa.forward(t, t, &mut t_out, None, rest)?;
            template.copy_from_slice(t_out.data());
            let last = l + 1 == SPVT_LAYERS;
            let mut s_final = TensorMut::new(&mut *search, Shape::of([ms, c]))?;
            let t = Tensor::new(&*template, Shape::of([mt, c]))?;
            ca.forward(
                s_out.view(),
                t,
                &mut s_final,
                if last { Some(&mut map) } else { None },
                rest,
            )?;
        }
        Ok(())
    }
}

/// `map = softmax(cos(search_i, template_j) / temperature)` row by row.
pub(crate) fn cosine_map(
    search: &[f32],
    template: &[f32],
    map: &mut [f32],
    scratch: &mut [f32],
) -> Result<(), NetworkError> {
    let (ms, mt, c) = (SEARCH_TOKENS, TEMPLATE_TOKENS, TOKEN_CHANNELS);
    let mut bump = Bump::new(scratch);
    let s = bump.take(ms * c)?;
    let t = bump.take(mt * c)?;
    s.copy_from_slice(search);
    t.copy_from_slice(template);
    l2_normalize_rows(s, c);
    l2_normalize_rows(t, c);
    let mut out = TensorMut::new(map, Shape::of([ms, mt]))?;
    matmul_transposed(
        Tensor::new(s, Shape::of([ms, c]))?,
        Tensor::new(t, Shape::of([mt, c]))?,
        &mut out,
    )?;
    for v in out.data_mut() {
        *v /= ATTENTION_TEMPERATURE;
    }
    softmax_rows(out.data_mut(), mt);
    Ok(())
}

//! Video branch (a light Mobile-Former), shared by the search crop (64×64) and the template crop
//! (32×32). Maps are HWC.
//!
//! ```text
//! image [S, S, 3] ─video.stem (3×3 s2) → ReLU → [S/2, S/2, 16]
//! ─video.block1.depthwise (s2) → ReLU → video.block1.pointwise → ReLU → [S/4, S/4, 32]
//! ─video.block2.depthwise (s2) → ReLU → video.block2.pointwise → ReLU → F [S/8·S/8, C2]
//! tokens' = video.tokens + video.mobile_to_former(query tokens, key/value F)
//! F^v     = F + video.former_to_mobile(query F, key/value tokens')
//! ```

use pvtrack_nn::{
    conv3x3_output_len, pointwise, relu, Bump, Conv3x3, Depthwise3x3, Linear, OffsetAttention,
    Shape, Tensor, TensorMut,
};

use super::layers::Loader;
use super::NetworkError;
use crate::config::{BLOCK_CHANNELS, GLOBAL_TOKENS, STEM_CHANNELS, VIDEO_CHANNELS};

/// The branch's layers.
pub(crate) struct VideoBranch<'w> {
    stem: Conv3x3<'w>,
    depthwise: [Depthwise3x3<'w>; 2],
    pointwise: [Linear<'w>; 2],
    tokens: &'w [f32],
    mobile_to_former: OffsetAttention<'w>,
    former_to_mobile: OffsetAttention<'w>,
}

impl<'w> VideoBranch<'w> {
    // Not inlined (nor the other branches' `load`): inlined, `Network::load` held every
    // branch's temporaries at once, 8 KiB of the firmware's stack.
    #[inline(never)]
    pub(crate) fn load<C>(l: &Loader<'_, 'w, C>) -> Result<Self, NetworkError> {
        Ok(Self {
            stem: l.conv("video.stem")?,
            depthwise: [
                l.depthwise("video.block1.depthwise")?,
                l.depthwise("video.block2.depthwise")?,
            ],
            pointwise: [
                l.linear("video.block1.pointwise")?,
                l.linear("video.block2.pointwise")?,
            ],
            tokens: l.embedding("video.tokens")?,
            mobile_to_former: l.attention("video.mobile_to_former")?,
            former_to_mobile: l.attention("video.former_to_mobile")?,
        })
    }

    /// `image [side, side, 3]` → `out [(side/8)², C2]`.
    pub(crate) fn forward(
        &self,
        image: &[f32],
        side: usize,
        out: &mut [f32],
        scratch: &mut [f32],
    ) -> Result<(), NetworkError> {
        let mut bump = Bump::new(scratch);
        let s1 = conv3x3_output_len(side, 2);
        let s2 = conv3x3_output_len(s1, 2);
        let s3 = conv3x3_output_len(s2, 2);
        let image = Tensor::new(image, Shape::of([side, side, 3]))?;

        let mut stem = bump.tensor(Shape::of([s1, s1, STEM_CHANNELS]))?;
        self.stem.forward(image, &mut stem)?;
        relu(stem.data_mut());

        let mut dw1 = bump.tensor(Shape::of([s2, s2, STEM_CHANNELS]))?;
        self.depthwise[0].forward(stem.view(), &mut dw1)?;
        relu(dw1.data_mut());
        let mut pw1 = bump.tensor(Shape::of([s2, s2, BLOCK_CHANNELS]))?;
        pointwise(&self.pointwise[0], dw1.view(), &mut pw1)?;
        relu(pw1.data_mut());

        let mut dw2 = bump.tensor(Shape::of([s3, s3, BLOCK_CHANNELS]))?;
        self.depthwise[1].forward(pw1.view(), &mut dw2)?;
        relu(dw2.data_mut());
        let mut map = bump.tensor(Shape::of([s3, s3, VIDEO_CHANNELS]))?;
        pointwise(&self.pointwise[1], dw2.view(), &mut map)?;
        relu(map.data_mut());

        // Mobile → Former: the global tokens read the map.
        let cells = s3 * s3;
        let map = map.reshape(Shape::of([cells, VIDEO_CHANNELS]))?;
        let tokens = Tensor::new(self.tokens, Shape::of([GLOBAL_TOKENS, VIDEO_CHANNELS]))?;
        let mut read = bump.tensor(Shape::of([GLOBAL_TOKENS, VIDEO_CHANNELS]))?;
        let attention_len = self
            .mobile_to_former
            .scratch_len(GLOBAL_TOKENS, cells)
            .max(self.former_to_mobile.scratch_len(cells, GLOBAL_TOKENS));
        let attention_scratch = bump.take(attention_len)?;
        self.mobile_to_former.forward(
            tokens,
            map.view(),
            map.view(),
            &mut read,
            attention_scratch,
        )?;
        for (r, t) in read.data_mut().iter_mut().zip(self.tokens) {
            *r += t;
        }

        // Former → Mobile: every cell reads the tokens; residual onto the map.
        let mut out = TensorMut::new(out, Shape::of([cells, VIDEO_CHANNELS]))?;
        self.former_to_mobile.forward(
            map.view(),
            read.view(),
            read.view(),
            &mut out,
            attention_scratch,
        )?;
        for (o, m) in out.data_mut().iter_mut().zip(map.data()) {
            *o += m;
        }
        Ok(())
    }
}

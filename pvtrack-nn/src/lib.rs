//! Allocation-free tensor kernels and the weights container for PVTrack.
//!
//! Tensors are views over caller-owned slices ([`Tensor`], [`TensorMut`]), row-major; feature
//! maps are HWC (see [`conv`]). A model's activations come out of one [`Arena`] sized at compile
//! time. Every kernel checks shapes and answers an [`NnError`] instead of panicking; transcendental
//! functions come from `libm` or from [`exp`] (plain IEEE arithmetic), so firmware and Linux
//! compute the same bits.
#![cfg_attr(not(test), no_std)]

pub mod activation;
pub mod arena;
pub mod attention;
pub mod config;
pub mod conv;
mod cpu;
pub mod crc32;
pub mod error;
pub mod exp;
mod gemm;
pub mod linear;
pub mod norm;
mod pack;
pub mod pointnet;
pub mod quant;
pub mod resample;
pub mod rng;
pub mod tensor;
pub mod weights;

pub use activation::{gelu, relu, softmax_rows};
pub use arena::{Arena, Bump};
pub use attention::{AttentionBlock, OffsetAttention};
pub use conv::{conv3x3_output_len, pointwise, pool2d, Conv3x3, Depthwise3x3, PoolKind};
pub use error::NnError;
pub use linear::{dot, matmul, matmul_transposed, Linear};
pub use norm::{l2_normalize_rows, LayerNorm};
pub use pointnet::MiniPointNet;
pub use quant::{QuantizedMatrix, WeightRows};
pub use resample::{resize_bilinear, sample_bilinear};
pub use tensor::{Shape, Tensor, TensorMut};
pub use weights::{Weights, WeightsError};

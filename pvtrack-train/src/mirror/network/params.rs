//! The network's parameters as candle `Var`s, read by name from (and written back to) the same
//! weights container the no_std `Network` loads.

use candle_core::{Device, Tensor, Var};
use pvtrack_nn::Weights;
use pvtrack_tracker::config::ATTENTION_TEMPERATURE;
use pvtrack_tracker::network::layers::{LayerKind, LAYERS};
use pvtrack_tracker::network::{
    container_len, for_each_tensor, write_container, ModelConfig, Network, NetworkError,
};

use super::MirrorError;
use crate::mirror::{AttentionParams, BlockParams, LayerNormParams, LinearParams};
use crate::weights_file::AlignedBytes;

/// Every tensor of the model, in `for_each_tensor` order, as a trainable `Var`.
#[derive(Debug, Clone)]
pub struct Parameters {
    vars: Vec<(String, Var)>,
}

impl Parameters {
    /// Reads a weights container, f32 or int8. It passes exactly the checks of `Network::load`
    /// (magic, CRC, this build's `ModelConfig`, every name and shape, no extra tensor), so a file
    /// that loads here loads into the firmware too.
    pub fn from_container(bytes: &[u8]) -> Result<Self, MirrorError> {
        let aligned = AlignedBytes::new(bytes);
        let weights: Weights<'_, ModelConfig> =
            Weights::open(aligned.as_bytes()).map_err(NetworkError::from)?;
        Network::load(&weights)?;
        // Int8 weights come out dequantized: the values the no_std kernels compute with.
        Self::build(|name, shape| {
            let mut values = vec![0.0; shape.checked_len().unwrap_or(0)];
            weights
                .copy_tensor(name, shape, &mut values)
                .map_err(NetworkError::from)?;
            Ok(values)
        })
    }

    /// The deterministic initialisation `pvtrack_tracker::network::random_init(seed)`.
    pub fn random(seed: u64) -> Result<Self, MirrorError> {
        let mut value = pvtrack_tracker::network::random_init(seed);
        Self::build(|name, shape| {
            let len = shape.checked_len().unwrap_or(0);
            Ok((0..len).map(|i| value(name, &shape, i)).collect())
        })
    }

    fn build(
        mut read: impl FnMut(&str, pvtrack_nn::Shape) -> Result<Vec<f32>, MirrorError>,
    ) -> Result<Self, MirrorError> {
        let mut vars = Vec::new();
        let mut failure = None;
        for_each_tensor(|name, shape| {
            if failure.is_some() {
                return;
            }
            let made = read(name, shape).and_then(|data| {
                let t = Tensor::from_vec(data, shape.dims(), &Device::Cpu)?;
                Ok(Var::from_tensor(&t)?)
            });
            match made {
                Ok(var) => vars.push((name.to_owned(), var)),
                Err(e) => failure = Some(e),
            }
        });
        match failure {
            Some(e) => Err(e),
            None => Ok(Self { vars }),
        }
    }

    /// The trainable variables, in container order (for an optimiser).
    pub fn vars(&self) -> Vec<Var> {
        self.vars.iter().map(|(_, v)| v.clone()).collect()
    }

    /// `(name, var)` pairs in container order.
    pub fn named(&self) -> &[(String, Var)] {
        &self.vars
    }

    /// The tensor `name` (sharing the `Var`'s storage, so gradients reach it).
    pub fn get(&self, name: &str) -> Result<Tensor, MirrorError> {
        self.vars
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_tensor().clone())
            .ok_or(MirrorError::Weights(NetworkError::UnknownLayer))
    }

    /// The current values as a weights container the no_std `Network` loads.
    pub fn to_container(&self) -> Result<Vec<u8>, MirrorError> {
        let mut values = Vec::with_capacity(self.vars.len());
        for (_, var) in &self.vars {
            values.push(var.as_tensor().flatten_all()?.to_vec1::<f32>()?);
        }
        let mut index = 0;
        let mut last_name = String::new();
        let mut out = vec![0u8; container_len()];
        // `write_container` asks tensor by tensor in `for_each_tensor` order, element by element.
        let len = write_container(&mut out, |name, _, i| {
            if name != last_name {
                if !last_name.is_empty() {
                    index += 1;
                }
                last_name = name.to_owned();
            }
            values
                .get(index)
                .and_then(|v| v.get(i))
                .copied()
                .unwrap_or(f32::NAN)
        })?;
        out.truncate(len);
        Ok(out)
    }

    pub(crate) fn linear(&self, prefix: &str) -> Result<LinearParams, MirrorError> {
        Ok(LinearParams {
            weight: self.get(&format!("{prefix}.weight"))?,
            bias: self.get(&format!("{prefix}.bias"))?,
        })
    }

    fn norm(&self, prefix: &str) -> Result<LayerNormParams, MirrorError> {
        Ok(LayerNormParams {
            gamma: self.get(&format!("{prefix}.gamma"))?,
            beta: self.get(&format!("{prefix}.beta"))?,
        })
    }

    fn attention_parts(&self, prefix: &str, heads: usize) -> Result<AttentionParams, MirrorError> {
        Ok(AttentionParams {
            query: self.linear(&format!("{prefix}.query"))?,
            key: self.linear(&format!("{prefix}.key"))?,
            value: self.linear(&format!("{prefix}.value"))?,
            output: self.linear(&format!("{prefix}.output"))?,
            heads,
            temperature: ATTENTION_TEMPERATURE,
        })
    }

    /// The `Attention` row `name` of `LAYERS`.
    pub(crate) fn attention(&self, name: &str) -> Result<AttentionParams, MirrorError> {
        match layer_kind(name)? {
            LayerKind::Attention { heads, .. } => self.attention_parts(name, heads),
            _ => Err(NetworkError::UnknownLayer.into()),
        }
    }

    /// The `Block` row `name` of `LAYERS`.
    pub(crate) fn block(&self, name: &str) -> Result<BlockParams, MirrorError> {
        let LayerKind::Block { heads, .. } = layer_kind(name)? else {
            return Err(NetworkError::UnknownLayer.into());
        };
        Ok(BlockParams {
            attention: self.attention_parts(name, heads)?,
            norm_attention: self.norm(&format!("{name}.norm_attention"))?,
            ffn_in: self.linear(&format!("{name}.ffn_in"))?,
            ffn_out: self.linear(&format!("{name}.ffn_out"))?,
            norm_ffn: self.norm(&format!("{name}.norm_ffn"))?,
        })
    }

    /// The `Embedding` row `name`, `[rows, cols]`.
    pub(crate) fn embedding(&self, name: &str) -> Result<Tensor, MirrorError> {
        self.get(&format!("{name}.weight"))
    }
}

fn layer_kind(name: &str) -> Result<LayerKind, MirrorError> {
    LAYERS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, kind)| *kind)
        .ok_or(NetworkError::UnknownLayer.into())
}

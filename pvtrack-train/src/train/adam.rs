//! Adam (no weight decay, as the paper) with its moments in the open, so a checkpoint can
//! carry them and a resumed run continues exactly where it stopped.

use candle_core::backprop::GradStore;
use candle_core::{Tensor, Var};
use serde::{Deserialize, Serialize};

use super::TrainError;
use crate::network::Parameters;

const BETA1: f64 = 0.9;
const BETA2: f64 = 0.999;
const EPSILON: f64 = 1e-8;

/// The optimiser over every parameter of a [`Parameters`].
#[derive(Debug)]
pub struct Adam {
    vars: Vec<(String, Var, Tensor, Tensor)>,
    steps: u64,
    /// Per parameter (in `vars`' order), whether a step moves it.
    moves: Vec<bool>,
}

/// What a checkpoint stores of the optimiser: per parameter name, both moments.
#[derive(Debug, Serialize, Deserialize, PartialEq)]
pub struct AdamState {
    /// Steps taken.
    pub steps: u64,
    /// `(name, first moment, second moment)`, flattened.
    pub moments: Vec<(String, Vec<f32>, Vec<f32>)>,
}

impl Adam {
    /// Zero moments over `parameters`.
    pub fn new(parameters: &Parameters) -> Result<Self, TrainError> {
        let vars = parameters
            .named()
            .iter()
            .map(|(name, var)| {
                let zeros = var.as_tensor().zeros_like()?;
                Ok((name.clone(), var.clone(), zeros.clone(), zeros))
            })
            .collect::<Result<_, candle_core::Error>>()?;
        let moves = vec![true; parameters.named().len()];
        Ok(Self {
            vars,
            steps: 0,
            moves,
        })
    }

    /// Moves only the parameters whose names start with one of `prefixes` (a fine-tune of part
    /// of the network); the others keep their values. Empty: every parameter moves.
    pub fn train_only(mut self, prefixes: &[String]) -> Self {
        for ((name, ..), moves) in self.vars.iter().zip(&mut self.moves) {
            *moves = prefixes.is_empty() || prefixes.iter().any(|p| name.starts_with(p.as_str()));
        }
        self
    }

    /// One step of size `lr` along `grads` (parameters without a gradient stay put).
    pub fn step(&mut self, grads: &GradStore, lr: f64) -> Result<(), TrainError> {
        self.steps += 1;
        let t = self.steps as i32;
        let (scale_m, scale_v) = (1.0 / (1.0 - BETA1.powi(t)), 1.0 / (1.0 - BETA2.powi(t)));
        for ((_, var, m, v), &moves) in self.vars.iter_mut().zip(&self.moves) {
            let Some(g) = grads.get(var.as_tensor()).filter(|_| moves) else {
                continue;
            };
            *m = ((&*m * BETA1)? + (g * (1.0 - BETA1))?)?;
            *v = ((&*v * BETA2)? + (g.sqr()? * (1.0 - BETA2))?)?;
            let update = ((&*m * scale_m)? / ((&*v * scale_v)?.sqrt()? + EPSILON)?)?;
            var.set(&(var.as_tensor() - (update * lr)?)?)?;
        }
        Ok(())
    }

    /// The moments, for a checkpoint.
    pub fn state(&self) -> Result<AdamState, TrainError> {
        let moments = self
            .vars
            .iter()
            .map(|(name, _, m, v)| {
                Ok((
                    name.clone(),
                    m.flatten_all()?.to_vec1::<f32>()?,
                    v.flatten_all()?.to_vec1::<f32>()?,
                ))
            })
            .collect::<Result<_, candle_core::Error>>()?;
        Ok(AdamState {
            steps: self.steps,
            moments,
        })
    }

    /// Restores the moments of a checkpoint (names and sizes must match).
    pub fn restore(&mut self, state: AdamState) -> Result<(), TrainError> {
        if state.moments.len() != self.vars.len() {
            return Err(TrainError::Checkpoint(format!(
                "{} moments for {} parameters",
                state.moments.len(),
                self.vars.len()
            )));
        }
        for ((name, var, m, v), (saved, sm, sv)) in self.vars.iter_mut().zip(state.moments) {
            let shape = var.as_tensor().shape().clone();
            if *name != saved || sm.len() != shape.elem_count() || sv.len() != sm.len() {
                return Err(TrainError::Checkpoint(format!(
                    "moment {saved} does not fit parameter {name}"
                )));
            }
            *m = Tensor::from_vec(sm, &shape, var.device())?;
            *v = Tensor::from_vec(sv, &shape, var.device())?;
        }
        self.steps = state.steps;
        Ok(())
    }
}

//! The parameters of the model: per-layer LSTM weights, the head, and the input/output
//! normalisation.

use serde::{Deserialize, Serialize};

/// Number of model inputs per vehicle and step: (v, Δv, Δx).
pub const INPUTS: usize = 3;

/// The hidden sizes of the paper's model (Lin et al.): three stacked layers of 10, 10 and 5 units.
pub const PAPER_HIDDEN: [usize; 3] = [10, 10, 5];

/// One fused LSTM layer: `gates = w_x · x + w_h · h + b`, gate rows ordered i, f, g, o.
///
/// All matrices are row-major `f32`; row `r` of `w_x` is `w_x[r * input .. (r + 1) * input]` and
/// produces gate pre-activation `r` (rows `0..H` are the input gate i, `H..2H` the forget gate f,
/// `2H..3H` the cell candidate g, `3H..4H` the output gate o). A framework with two biases
/// (PyTorch's `b_ih` and `b_hh`) stores their sum in `b`; a framework that stores `Linear`
/// weights as `[in, out]` (burn) must transpose them.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerWeights {
    /// Input size D of this layer (3 for the first layer, the previous layer's H otherwise).
    pub input: usize,
    /// Hidden size H of this layer.
    pub hidden: usize,
    /// Input weights, `[4H, D]` row-major.
    pub w_x: Vec<f32>,
    /// Recurrent weights, `[4H, H]` row-major.
    pub w_h: Vec<f32>,
    /// Bias, `[4H]`.
    pub b: Vec<f32>,
}

/// The weights of the whole model: the LSTM stack and the linear head on the last layer's h.
#[derive(Clone, Debug, PartialEq)]
pub struct LstmWeights {
    /// The stacked layers, first (fed with the normalised inputs) to last.
    pub layers: Vec<LayerWeights>,
    /// Head weights, `[H_L]`: the normalised acceleration is `head_w · h_L + head_b`.
    pub head_w: Vec<f32>,
    /// Head bias.
    pub head_b: f32,
}

/// Input and output normalisation, fitted on the training data.
///
/// Inputs are normalised as `z_k = (input_k − mean[k]) / std[k]` for k = (v, Δv, Δx); the head's
/// output y is turned into an acceleration as `accel_mean + accel_std · y`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Normalizer {
    /// Means of (v m/s, Δv m/s, Δx m).
    pub mean: [f32; 3],
    /// Standard deviations of (v, Δv, Δx); each must be finite and > 0.
    pub std: [f32; 3],
    /// Mean of the acceleration, m/s².
    pub accel_mean: f32,
    /// Standard deviation of the acceleration, m/s²; finite and > 0.
    pub accel_std: f32,
}

impl Normalizer {
    /// The identity normalisation (mean 0, std 1 everywhere).
    pub const IDENTITY: Self = Self {
        mean: [0.0; 3],
        std: [1.0; 3],
        accel_mean: 0.0,
        accel_std: 1.0,
    };

    /// Checks that every statistic is finite and every standard deviation positive.
    pub fn validate(&self) -> Result<(), WeightsError> {
        let names = ["v", "delta_v", "spacing"];
        for ((name, mean), std) in names.iter().zip(self.mean).zip(self.std) {
            if !mean.is_finite() {
                return Err(WeightsError::Normalizer(format!(
                    "mean of {name} is {mean}"
                )));
            }
            if !(std.is_finite() && std > 0.0) {
                return Err(WeightsError::Normalizer(format!(
                    "std of {name} is {std}; it must be finite and > 0"
                )));
            }
        }
        if !self.accel_mean.is_finite() {
            return Err(WeightsError::Normalizer(format!(
                "accel_mean is {}",
                self.accel_mean
            )));
        }
        if !(self.accel_std.is_finite() && self.accel_std > 0.0) {
            return Err(WeightsError::Normalizer(format!(
                "accel_std is {}; it must be finite and > 0",
                self.accel_std
            )));
        }
        Ok(())
    }

    /// The normalised inputs (z_v, z_Δv, z_Δx) of raw (v, Δv, Δx), in `f32` as
    /// `(input − mean) / std`.
    #[inline]
    pub fn normalize(&self, raw: [f32; 3]) -> [f32; 3] {
        [
            (raw[0] - self.mean[0]) / self.std[0],
            (raw[1] - self.mean[1]) / self.std[1],
            (raw[2] - self.mean[2]) / self.std[2],
        ]
    }
}

/// A shape or value that makes a set of weights unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WeightsError {
    /// The model has no layer.
    #[error("the model has no LSTM layer")]
    NoLayers,
    /// A layer's declared sizes disagree with its position in the stack.
    #[error("layer {layer}: {message}")]
    Layer {
        /// Index of the layer.
        layer: usize,
        /// What is wrong.
        message: String,
    },
    /// A tensor has the wrong number of elements.
    #[error("{tensor} has {actual} values but its shape {shape:?} needs {expected}")]
    Shape {
        /// Tensor name as in the checkpoint (`layers.0.w_x`, `head.w`, …).
        tensor: String,
        /// The expected shape.
        shape: Vec<usize>,
        /// Elements the shape needs.
        expected: usize,
        /// Elements present.
        actual: usize,
    },
    /// A tensor holds NaN or an infinity.
    #[error("{tensor}[{index}] is {value}; weights must be finite")]
    NonFinite {
        /// Tensor name.
        tensor: String,
        /// Flat index of the first bad value.
        index: usize,
        /// The value.
        value: f32,
    },
    /// A bad normalisation statistic.
    #[error("normalizer: {0}")]
    Normalizer(String),
}

impl LayerWeights {
    /// An all-zero layer of the given sizes.
    pub fn zeros(input: usize, hidden: usize) -> Self {
        Self {
            input,
            hidden,
            w_x: vec![0.0; 4 * hidden * input],
            w_h: vec![0.0; 4 * hidden * hidden],
            b: vec![0.0; 4 * hidden],
        }
    }
}

impl LstmWeights {
    /// Hidden sizes of the layers, first to last.
    pub fn hidden(&self) -> Vec<usize> {
        self.layers.iter().map(|l| l.hidden).collect()
    }

    /// Number of `f32` of carried state per vehicle: `2 · ΣH` (h and c of every layer).
    pub fn state_len(&self) -> usize {
        2 * self.layers.iter().map(|l| l.hidden).sum::<usize>()
    }

    /// Number of parameters (1726 for the paper's 3 → 10 → 10 → 5 → 1).
    pub fn parameter_count(&self) -> usize {
        self.layers
            .iter()
            .map(|l| l.w_x.len() + l.w_h.len() + l.b.len())
            .sum::<usize>()
            + self.head_w.len()
            + 1
    }

    /// Multiply-add floating-point operations of one vehicle-step, counted as 2 per weight:
    /// `Σ_l 2·4H_l·(D_l + H_l) + 2·H_L` (3250 for the paper's sizes). Biases, normalisation and the
    /// σ/tanh evaluations are not counted.
    pub fn flops_per_step(&self) -> usize {
        self.layers
            .iter()
            .map(|l| 2 * 4 * l.hidden * (l.input + l.hidden))
            .sum::<usize>()
            + 2 * self.head_w.len()
    }

    /// Checks every shape (named as in the checkpoint) and that every value is finite.
    pub fn validate(&self) -> Result<(), WeightsError> {
        if self.layers.is_empty() {
            return Err(WeightsError::NoLayers);
        }
        let mut input = INPUTS;
        for (li, l) in self.layers.iter().enumerate() {
            if l.hidden == 0 {
                return Err(WeightsError::Layer {
                    layer: li,
                    message: "hidden size is 0".into(),
                });
            }
            if l.input != input {
                return Err(WeightsError::Layer {
                    layer: li,
                    message: format!(
                        "input size is {} but the {} has {input} values",
                        l.input,
                        if li == 0 {
                            "model input (v, Δv, Δx)".to_string()
                        } else {
                            format!("hidden state of layer {}", li - 1)
                        }
                    ),
                });
            }
            let h4 = 4 * l.hidden;
            check(&format!("layers.{li}.w_x"), &[h4, l.input], &l.w_x)?;
            check(&format!("layers.{li}.w_h"), &[h4, l.hidden], &l.w_h)?;
            check(&format!("layers.{li}.b"), &[h4], &l.b)?;
            input = l.hidden;
        }
        check("head.w", &[input], &self.head_w)?;
        if !self.head_b.is_finite() {
            return Err(WeightsError::NonFinite {
                tensor: "head.b".into(),
                index: 0,
                value: self.head_b,
            });
        }
        Ok(())
    }

    /// Random weights for tests and benchmarks, deterministic in `seed`: every value uniform in
    /// `±1/√H` of its layer (PyTorch's LSTM initialisation), the head in `±1/√H_L`.
    pub fn random(hidden: &[usize], seed: u64) -> Self {
        let mut rng = SplitMix64::new(seed);
        let mut input = INPUTS;
        let mut layers = Vec::with_capacity(hidden.len());
        for &h in hidden {
            let a = 1.0 / (h.max(1) as f32).sqrt();
            let mut l = LayerWeights::zeros(input, h);
            for w in l.w_x.iter_mut().chain(&mut l.w_h).chain(&mut l.b) {
                *w = rng.uniform(a);
            }
            layers.push(l);
            input = h;
        }
        let a = 1.0 / (input.max(1) as f32).sqrt();
        let head_w = (0..input).map(|_| rng.uniform(a)).collect();
        let head_b = rng.uniform(a);
        Self {
            layers,
            head_w,
            head_b,
        }
    }
}

fn check(tensor: &str, shape: &[usize], data: &[f32]) -> Result<(), WeightsError> {
    let expected: usize = shape.iter().product();
    if data.len() != expected {
        return Err(WeightsError::Shape {
            tensor: tensor.into(),
            shape: shape.to_vec(),
            expected,
            actual: data.len(),
        });
    }
    if let Some((index, &value)) = data.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(WeightsError::NonFinite {
            tensor: tensor.into(),
            index,
            value,
        });
    }
    Ok(())
}

pub use platoon_core::rng::SplitMix64;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_sizes() {
        let w = LstmWeights::random(&PAPER_HIDDEN, 1);
        w.validate().unwrap();
        assert_eq!(w.parameter_count(), 1726);
        assert_eq!(w.state_len(), 50);
        assert_eq!(w.flops_per_step(), 3250);
        assert_eq!(w.hidden(), vec![10, 10, 5]);
    }

    #[test]
    fn validate_names_the_tensor() {
        let mut w = LstmWeights::random(&PAPER_HIDDEN, 1);
        w.layers[1].w_x.pop();
        assert_eq!(
            w.validate().unwrap_err().to_string(),
            "layers.1.w_x has 399 values but its shape [40, 10] needs 400"
        );
        let mut w = LstmWeights::random(&PAPER_HIDDEN, 1);
        w.layers[2].input = 7;
        assert_eq!(
            w.validate().unwrap_err().to_string(),
            "layer 2: input size is 7 but the hidden state of layer 1 has 10 values"
        );
        let mut w = LstmWeights::random(&PAPER_HIDDEN, 1);
        w.head_w.push(0.0);
        assert!(w.validate().unwrap_err().to_string().starts_with("head.w"));
        let mut w = LstmWeights::random(&PAPER_HIDDEN, 1);
        w.layers[0].b[3] = f32::NAN;
        assert_eq!(
            w.validate().unwrap_err().to_string(),
            "layers.0.b[3] is NaN; weights must be finite"
        );
        let w = LstmWeights {
            layers: vec![],
            head_w: vec![],
            head_b: 0.0,
        };
        assert_eq!(w.validate(), Err(WeightsError::NoLayers));
    }

    #[test]
    fn normalizer_checks() {
        Normalizer::IDENTITY.validate().unwrap();
        let mut n = Normalizer::IDENTITY;
        n.std[2] = 0.0;
        assert!(n.validate().unwrap_err().to_string().contains("spacing"));
        let mut n = Normalizer::IDENTITY;
        n.accel_std = f32::INFINITY;
        assert!(n.validate().is_err());
        let n = Normalizer {
            mean: [10.0, 0.0, 20.0],
            std: [2.0, 1.0, 4.0],
            accel_mean: 0.0,
            accel_std: 1.0,
        };
        assert_eq!(n.normalize([12.0, -1.0, 16.0]), [1.0, -1.0, -1.0]);
    }
}

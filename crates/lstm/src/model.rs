//! [`LstmModel`]: the weights ready for fast batched inference, behind
//! [`platoon_core::CarFollowingModel`].

use crate::activation::sigmoid_exact;
use crate::fast::Fast;
use crate::weights::{LstmWeights, Normalizer, WeightsError};
use platoon_core::{CarFollowingModel, FollowerInput, MetresPerSecondSquared, Seconds};

/// Why a model cannot be built or used as asked.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// The weights or the normaliser are unusable.
    #[error(transparent)]
    Weights(#[from] WeightsError),
    /// The decision interval is not a positive finite number of seconds.
    #[error("dt must be a positive finite number of seconds, got {0}")]
    BadDt(f64),
    /// The model was trained at another dt than the one asked for.
    #[error(
        "model {name} was trained at dt = {trained} s and cannot be stepped at dt = {requested} s"
    )]
    DtMismatch {
        /// The model's name.
        name: String,
        /// The dt it was trained at, seconds.
        trained: f64,
        /// The dt asked for, seconds.
        requested: f64,
    },
}

/// Two dts closer than this (seconds) are the same dt.
pub const DT_TOLERANCE_S: f64 = 1e-9;

/// The LSTM car-following model, ready to step batches of vehicles.
///
/// Holds the weights as given ([`LstmModel::weights`], used by [`LstmModel::step_reference`])
/// and a re-packed copy for the fast path ([`LstmModel::step_raw`] and
/// [`CarFollowingModel::step`]). See the crate documentation for the definition. Cheap to share:
/// stepping takes `&self` and allocates only a few small scratch buffers per call.
#[derive(Clone, Debug)]
pub struct LstmModel {
    name: String,
    dt: Seconds,
    normalizer: Normalizer,
    weights: LstmWeights,
    fast: Fast,
    state_len: usize,
    content_hash: Option<String>,
    training: serde_json::Value,
    domain: Option<platoon_core::OperatingDomain>,
}

impl LstmModel {
    /// Builds a model from validated weights; `dt` is the interval it was trained at.
    pub fn new(
        name: impl Into<String>,
        dt: Seconds,
        normalizer: Normalizer,
        weights: LstmWeights,
    ) -> Result<Self, ModelError> {
        if !(dt.get().is_finite() && dt.get() > 0.0) {
            return Err(ModelError::BadDt(dt.get()));
        }
        weights.validate()?;
        normalizer.validate()?;
        Ok(Self {
            name: name.into(),
            dt,
            normalizer,
            state_len: weights.state_len(),
            fast: Fast::new(&weights, normalizer),
            weights,
            content_hash: None,
            training: serde_json::Value::Null,
            domain: None,
        })
    }

    /// Attaches provenance: the checkpoint's content hash and its training record.
    pub(crate) fn with_provenance(
        mut self,
        content_hash: Option<String>,
        training: serde_json::Value,
    ) -> Self {
        self.content_hash = content_hash;
        self.training = training;
        self
    }

    /// The weights as given (unpacked).
    pub fn weights(&self) -> &LstmWeights {
        &self.weights
    }

    /// The input/output normalisation.
    pub fn normalizer(&self) -> &Normalizer {
        &self.normalizer
    }

    /// Hidden sizes, first layer to last.
    pub fn hidden(&self) -> Vec<usize> {
        self.weights.hidden()
    }

    /// The dt the model was trained at.
    pub fn trained_dt(&self) -> Seconds {
        self.dt
    }

    /// The content hash of the checkpoint it was loaded from (`None` when built in memory).
    pub fn content_hash(&self) -> Option<&str> {
        self.content_hash.as_deref()
    }

    /// Records the region of inputs the training data covers (see `platoon_core::drive`).
    pub fn with_domain(mut self, domain: Option<platoon_core::OperatingDomain>) -> Self {
        self.domain = domain;
        self
    }

    /// The region of inputs the training data covers, when the checkpoint records it.
    pub fn domain(&self) -> Option<&platoon_core::OperatingDomain> {
        self.domain.as_ref()
    }

    /// The checkpoint's training record (`null` when built in memory).
    pub fn training(&self) -> &serde_json::Value {
        &self.training
    }

    /// `Ok` when `dt` is the dt the model was trained at (within [`DT_TOLERANCE_S`]).
    pub fn check_dt(&self, dt: Seconds) -> Result<(), ModelError> {
        if (dt.get() - self.dt.get()).abs() <= DT_TOLERANCE_S {
            Ok(())
        } else {
            Err(ModelError::DtMismatch {
                name: self.name.clone(),
                trained: self.dt.get(),
                requested: dt.get(),
            })
        }
    }

    /// The fast step on raw `f32` inputs: `inputs[n] = (v m/s, Δv m/s, Δx m)`, not normalised;
    /// `state` is `[n · state_len]`, read and overwritten; `accel[n]` receives m/s².
    ///
    /// # Panics
    /// When the slice lengths disagree.
    pub fn step_raw(&self, inputs: &[[f32; 3]], state: &mut [f32], accel: &mut [f32]) {
        self.check_lengths(inputs.len(), state.len(), accel.len());
        self.fast
            .run(inputs.len(), |i| inputs[i], state, |i, a| accel[i] = a);
    }

    /// The reference step: the definition written as plain loops over the unpacked weights,
    /// with the standard library's `exp` and `tanh`. Same contract as [`CarFollowingModel::step`].
    ///
    /// # Panics
    /// When the slice lengths disagree.
    pub fn step_reference(
        &self,
        inputs: &[FollowerInput],
        state: &mut [f32],
        accel: &mut [MetresPerSecondSquared],
    ) {
        self.check_lengths(inputs.len(), state.len(), accel.len());
        for (n, inp) in inputs.iter().enumerate() {
            let st = &mut state[n * self.state_len..(n + 1) * self.state_len];
            accel[n] = MetresPerSecondSquared(f64::from(self.reference_one(raw_inputs(inp), st)));
        }
    }

    /// [`LstmModel::step_reference`] on raw `f32` inputs, as [`LstmModel::step_raw`].
    ///
    /// # Panics
    /// When the slice lengths disagree.
    pub fn step_reference_raw(&self, inputs: &[[f32; 3]], state: &mut [f32], accel: &mut [f32]) {
        self.check_lengths(inputs.len(), state.len(), accel.len());
        for (n, inp) in inputs.iter().enumerate() {
            let st = &mut state[n * self.state_len..(n + 1) * self.state_len];
            accel[n] = self.reference_one(*inp, st);
        }
    }

    fn check_lengths(&self, n: usize, state: usize, accel: usize) {
        assert_eq!(
            state,
            n * self.state_len,
            "state must hold {} f32 per vehicle ({} vehicles)",
            self.state_len,
            n
        );
        assert_eq!(accel, n, "one acceleration per vehicle");
    }

    // Index loops on purpose: this is the definition, written as plainly as possible.
    #[allow(clippy::needless_range_loop)]
    fn reference_one(&self, raw: [f32; 3], st: &mut [f32]) -> f32 {
        let mut x: Vec<f32> = self.normalizer.normalize(raw).to_vec();
        let mut off = 0;
        for l in &self.weights.layers {
            let (d, h) = (l.input, l.hidden);
            let (hs, rest) = st[off..off + 2 * h].split_at_mut(h);
            let cs = rest;
            let mut gates = vec![0.0f32; 4 * h];
            for (r, g) in gates.iter_mut().enumerate() {
                let mut acc = l.b[r];
                for k in 0..d {
                    acc += l.w_x[r * d + k] * x[k];
                }
                for k in 0..h {
                    acc += l.w_h[r * h + k] * hs[k];
                }
                *g = acc;
            }
            for j in 0..h {
                let i = sigmoid_exact(gates[j]);
                let f = sigmoid_exact(gates[h + j]);
                let g = gates[2 * h + j].tanh();
                let o = sigmoid_exact(gates[3 * h + j]);
                cs[j] = f * cs[j] + i * g;
                hs[j] = o * cs[j].tanh();
            }
            x = hs.to_vec();
            off += 2 * h;
        }
        let mut y = self.weights.head_b;
        for (w, h) in self.weights.head_w.iter().zip(&x) {
            y += w * h;
        }
        self.normalizer.accel_mean + self.normalizer.accel_std * y
    }
}

/// The raw `f32` model inputs (v, Δv, Δx) of a follower; `leader_length` is not used.
#[inline]
pub fn raw_inputs(inp: &FollowerInput) -> [f32; 3] {
    [
        inp.speed.get() as f32,
        inp.delta_v().get() as f32,
        inp.spacing.get() as f32,
    ]
}

impl CarFollowingModel for LstmModel {
    fn name(&self) -> &str {
        &self.name
    }

    fn dt(&self) -> Option<Seconds> {
        Some(self.dt)
    }

    fn state_len(&self) -> usize {
        self.state_len
    }

    fn step(
        &self,
        inputs: &[FollowerInput],
        state: &mut [f32],
        accel: &mut [MetresPerSecondSquared],
    ) {
        self.check_lengths(inputs.len(), state.len(), accel.len());
        self.fast.run(
            inputs.len(),
            |i| raw_inputs(&inputs[i]),
            state,
            |i, a| accel[i] = MetresPerSecondSquared(f64::from(a)),
        );
    }
}

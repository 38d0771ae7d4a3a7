//! The training forward pass: a platoon rollout with scheduled sampling, batched over windows
//! and followers, differentiable end to end (unrolled BPTT through every step).
//!
//! For window b, follower i ∈ 1..I (0 is the prescribed leader) and step t:
//!
//! ```text
//! fed_i(t)   = actual_i(t)      with probability ε (mask = 1),  else generated_i(t)
//! leader_i(t) = actual_{i−1}(t)             pair training (Algorithm 1: each follower behind its recorded leader)
//!             = fed_{i−1}(t), actual for i=1  platoon training (Algorithm 2: the platoon interconnected)
//! a_i(t)     = LSTM(v_fed, v_leader − v_fed, x_leader − x_fed; h_i)
//!              [→ B·tanh(a/B)  for a residual bounded to ±B m/s²]
//!              [+ IDM_base(v_fed, v_leader, x_leader − x_fed − length_leader)  for a residual model]
//! v_i(t+1)   = max(0, v_fed + a·dt),   x_i(t+1) = x_fed + v_i(t+1)·dt   = generated_i(t+1)
//! ```
//!
//! The fed state is also the one the Euler update integrates from, so a mask of ones is one-step
//! teacher forcing and a mask of zeros is free-running generation — with platoon training,
//! exactly the offline generation of `platoon_core::generate`.

use crate::net::LstmNet;
use burn::tensor::activation::tanh;
use burn::tensor::{Device, Tensor, TensorData};
use platoon_core::drive::DEFAULT_LEADER_LENGTH;
use platoon_core::{IdmParams, PlatoonWindow};
use platoon_model::Normalizer;

/// Recorded windows as tensors.
#[derive(Clone, Debug)]
pub struct RolloutBatch {
    /// Positions `[B, I, T]`, metres, each window shifted so that its last vehicle starts at 0
    /// (f32 keeps 0.1 mm resolution near the origin; spacings are unchanged).
    pub x: Tensor<3>,
    /// Speeds `[B, I, T]`, m/s.
    pub v: Tensor<3>,
    /// The length of each follower's leader `[B, I−1]`, m (vehicle i−1 for follower i; the
    /// record's, else [`DEFAULT_LEADER_LENGTH`], as in offline generation): the base IDM of a
    /// residual model needs the bumper gap.
    pub leader_length: Tensor<2>,
}

impl RolloutBatch {
    /// Stacks windows of one shape.
    ///
    /// # Panics
    /// When `windows` is empty or the shapes differ (callers group by shape).
    pub fn new(windows: &[&PlatoonWindow], device: &Device) -> Self {
        let (b, i, t) = (windows.len(), windows[0].vehicles(), windows[0].samples());
        let mut x = Vec::with_capacity(b * i * t);
        let mut v = Vec::with_capacity(b * i * t);
        let mut lengths = Vec::with_capacity(b * (i - 1));
        for w in windows {
            assert!(
                w.vehicles() == i && w.samples() == t,
                "window {} has another shape",
                w.id
            );
            let origin = w.x[i - 1][0].get();
            for k in 0..i {
                x.extend(w.x[k].iter().map(|m| (m.get() - origin) as f32));
                v.extend(w.v[k].iter().map(|s| s.get() as f32));
            }
            lengths.extend(
                w.lengths[..i - 1]
                    .iter()
                    .map(|l| l.unwrap_or(DEFAULT_LEADER_LENGTH).get() as f32),
            );
        }
        Self {
            x: Tensor::from_data(TensorData::new(x, [b, i, t]), device),
            v: Tensor::from_data(TensorData::new(v, [b, i, t]), device),
            leader_length: Tensor::from_data(TensorData::new(lengths, [b, i - 1]), device),
        }
    }

    /// `[B, I, T]`.
    pub fn dims(&self) -> [usize; 3] {
        self.x.dims()
    }
}

/// Rolls the network through a batch. `mask` `[B, I−1, T−1]` holds 1 where the actual state is
/// fed and 0 where the generated one is; with `base`, the network is a residual on that IDM,
/// and with `bound` (m/s², > 0) that residual is `bound · tanh(network / bound)`
/// ([`platoon_model::LstmModel::with_residual_bound`]).
/// Returns the generated follower positions `[B, I−1, T]` (sample 0 = the record).
#[allow(clippy::too_many_arguments)]
pub fn rollout(
    net: &LstmNet,
    batch: &RolloutBatch,
    mask: Tensor<3>,
    platoon: bool,
    norm: &Normalizer,
    dt: f32,
    base: Option<&IdmParams>,
    bound: Option<f32>,
) -> Tensor<3> {
    let [b, i, t] = batch.dims();
    let f = i - 1;
    let device = batch.x.device();
    let mean = Tensor::<2>::from_data(TensorData::new(norm.mean.to_vec(), [1, 3]), &device);
    let inv_std = Tensor::<2>::from_data(
        TensorData::new(
            norm.std.iter().map(|s| 1.0 / s).collect::<Vec<f32>>(),
            [1, 3],
        ),
        &device,
    );
    let at = |m: &Tensor<3>, k: usize| m.clone().narrow(2, k, 1).reshape([b, i]);
    let x0 = at(&batch.x, 0).narrow(1, 1, f);
    let mut x_gen = x0.clone();
    let mut v_gen = at(&batch.v, 0).narrow(1, 1, f);
    let mut state = net.zero_state(b * f, &device);
    let mut xs = Vec::with_capacity(t);
    xs.push(x0);
    for k in 0..t - 1 {
        let (xa, va) = (at(&batch.x, k), at(&batch.v, k));
        let m = mask.clone().narrow(2, k, 1).reshape([b, f]);
        let keep = m.clone().neg().add_scalar(1.0);
        let x_fed = m.clone() * xa.clone().narrow(1, 1, f) + keep.clone() * x_gen;
        let v_fed = m * va.clone().narrow(1, 1, f) + keep * v_gen;
        let (x_lead, v_lead) = if platoon {
            (
                Tensor::cat(
                    vec![xa.narrow(1, 0, 1), x_fed.clone().narrow(1, 0, f - 1)],
                    1,
                ),
                Tensor::cat(
                    vec![va.narrow(1, 0, 1), v_fed.clone().narrow(1, 0, f - 1)],
                    1,
                ),
            )
        } else {
            (xa.narrow(1, 0, f), va.narrow(1, 0, f))
        };
        let base_accel = base.map(|p| {
            idm_accel(
                p,
                v_fed.clone(),
                v_lead.clone(),
                x_lead.clone() - x_fed.clone() - batch.leader_length.clone(),
            )
        });
        // [B, F, 3] → [B·F, 3], normalised
        let inp = Tensor::stack::<3>(
            vec![
                v_fed.clone(),
                v_lead - v_fed.clone(),
                x_lead - x_fed.clone(),
            ],
            2,
        )
        .reshape([b * f, 3]);
        let inp = (inp - mean.clone()) * inv_std.clone();
        let (a, next) = net.step(inp, state);
        state = next;
        let a = a
            .reshape([b, f])
            .mul_scalar(norm.accel_std)
            .add_scalar(norm.accel_mean);
        let a = match bound {
            Some(b) => tanh(a.div_scalar(b)).mul_scalar(b),
            None => a,
        };
        let a = match base_accel {
            Some(idm) => a + idm,
            None => a,
        };
        v_gen = (v_fed + a.mul_scalar(dt)).clamp_min(0.0);
        x_gen = x_fed + v_gen.clone().mul_scalar(dt);
        xs.push(x_gen.clone());
    }
    Tensor::stack(xs, 2)
}

/// IDM's acceleration `[B, F]` (`platoon_core::IdmParams::acceleration`, in tensors): own speed
/// `v`, the leader's speed, and the bumper `gap` (floored at `platoon_core::idm::MIN_GAP`).
pub fn idm_accel(p: &IdmParams, v: Tensor<2>, v_leader: Tensor<2>, gap: Tensor<2>) -> Tensor<2> {
    let a = p.accel.get() as f32;
    let sqrt_ab = (p.accel.get() * p.decel.get()).sqrt() as f32;
    let approach = v.clone() - v_leader;
    let s_star = (v.clone().mul_scalar(p.time_headway.get() as f32)
        + (v.clone() * approach).div_scalar(2.0 * sqrt_ab))
    .clamp_min(0.0)
    .add_scalar(p.min_gap.get() as f32);
    let s = gap.clamp_min(platoon_core::idm::MIN_GAP.get() as f32);
    let ratio = v.div_scalar(p.desired_speed.get() as f32);
    // δ = 4 (every IDM here) as two squarings: exact, and no `powf` of a speed that rounding
    // left a hair below zero.
    let free = if p.delta == 4.0 {
        let r2 = ratio.clone() * ratio;
        r2.clone() * r2
    } else {
        ratio.powf_scalar(p.delta as f32)
    };
    let interaction = (s_star / s).powi_scalar(2);
    (free + interaction).neg().add_scalar(1.0).mul_scalar(a)
}

/// The platoon-level position MSE (Algorithm 2, line 12) over followers and steps 2..T.
pub fn position_mse(x_gen: Tensor<3>, batch: &RolloutBatch) -> Tensor<1> {
    let [_, i, t] = batch.dims();
    let target = batch.x.clone().narrow(1, 1, i - 1).narrow(2, 1, t - 1);
    (x_gen.narrow(2, 1, t - 1) - target).powi_scalar(2).mean()
}

/// A mask `[B, F, T−1]` of independent Bernoulli(ε) draws (1 = actual), from `rng`.
pub fn bernoulli_mask(
    dims: [usize; 3],
    epsilon: f64,
    rng: &mut platoon_core::rng::SplitMix64,
    device: &Device,
) -> Tensor<3> {
    let n = dims.iter().product();
    let v: Vec<f32> = (0..n)
        .map(|_| {
            // u ∈ [0, 1): ε = 1 gives all ones and ε = 0 all zeros, exactly.
            let u = rng.next_f64();
            if u < epsilon { 1.0 } else { 0.0 }
        })
        .collect();
    Tensor::from_data(TensorData::new(v, dims), device)
}

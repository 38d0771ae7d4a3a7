//! [`LstmModel`]: the weights ready for fast batched inference, behind
//! [`platoon_core::CarFollowingModel`].

use crate::activation::sigmoid_exact;
use crate::fast::{self, Fast, LANES};
use crate::weights::{LstmWeights, Normalizer, WeightsError};
use platoon_core::{CarFollowingModel, FollowerInput, IdmParams, MetresPerSecondSquared, Seconds};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock, PoisonError};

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

/// Two dts closer than this (seconds) are the same dt: core's one definition.
pub use platoon_core::drive::DT_TOLERANCE_S;

/// Which compiled version of the fast step runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// As compiled for the crate's target, whatever the CPU: SSE2 on x86-64 without
    /// `RUSTFLAGS` (two 4-lane registers per block quantity).
    Baseline,
    /// The best version for the CPU it runs on, chosen at run time: AVX2 (one 8-lane register
    /// per block quantity) where the CPU has AVX2 and FMA, else [`Kernel::Baseline`]. What
    /// [`CarFollowingModel::step`] and [`LstmModel::step_raw`] use. The same IEEE operations in
    /// the same order as the baseline, so the answers are bit-identical (tested).
    Dispatched,
}

impl Kernel {
    /// The target [`Kernel::Dispatched`] runs on this CPU: `x86_64+avx2+fma`, or `baseline`.
    pub fn dispatched_target() -> &'static str {
        fast::dispatched_target()
    }
}

/// The fewest vehicles each thread of a split step gets: [`CarFollowingModel::step`] uses
/// `min(threads, n / PARALLEL_MIN_CHUNK)` threads, so a batch is split only from
/// `2 · PARALLEL_MIN_CHUNK` = 1024 vehicles.
///
/// Why 512: measured on this project's 2-vCPU AMD EPYC VM (`platoon bench inference --ns
/// 256,512,1000,4096,10000`: helper threads from one pool, 8 chunks per thread), two threads
/// gave 0.93× at 256, 1.07–1.12× at 512, 1.44–1.50× at 1000,
/// 1.5–1.55× at 4096 and 1.57–1.66× at 10 000 vehicles, one thread's time over two's. Less than
/// 2× because the VM's two vCPUs share one core's vector units: a pure in-L1 FMA loop ran 0.77×
/// as fast on two threads as on one, and two single-thread `bench inference` processes side by
/// side each slowed by 25–50 %. On machines with two real cores it should pay from fewer
/// vehicles (not measured here); set [`THREADS_ENV`] to 1 where it does not.
pub const PARALLEL_MIN_CHUNK: usize = 512;

/// The chunks per thread a split step cuts its batch into (see [`LstmModel::threads`]): more
/// than one, so that a thread that starts late or runs slowly takes fewer of them. Measured
/// (10 000 vehicles, 2 threads, as [`PARALLEL_MIN_CHUNK`]): 1 chunk per thread 1.10×, 4 chunks
/// 1.57×, 8 chunks 1.64–1.66×.
const CHUNKS_PER_THREAD: usize = 8;

/// The default cap on [`LstmModel::threads`] when [`THREADS_ENV`] is not set.
pub const MAX_DEFAULT_THREADS: usize = 8;

/// Environment variable that sets the threads of the split step ([`LstmModel::threads`]) of
/// every model built afterwards: a positive integer. Unset, empty or not a positive integer:
/// the CPUs available ([`std::thread::available_parallelism`]), at most
/// [`MAX_DEFAULT_THREADS`]. (Not `PLATOON_THREADS`: that is the server's async worker threads.)
pub const THREADS_ENV: &str = "PLATOON_INFERENCE_THREADS";

/// The LSTM car-following model, ready to step batches of vehicles.
///
/// Holds the weights as given ([`LstmModel::weights`], used by [`LstmModel::step_reference`])
/// and a re-packed copy for the fast path ([`LstmModel::step_raw`] and
/// [`CarFollowingModel::step`]). See the crate documentation for the definition. Cheap to share:
/// stepping takes `&self` and allocates only a few small scratch buffers per call (and, for a
/// batch split across threads, starts and joins the threads: see [`LstmModel::threads`]).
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
    base: Option<IdmParams>,
    residual_bound: Option<f64>,
    vehicle_base: bool,
    threads: usize,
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
            base: None,
            residual_bound: None,
            vehicle_base: false,
            threads: default_threads(),
        })
    }

    /// Sets the most threads [`CarFollowingModel::step`] splits a batch across (at least 1).
    pub fn with_threads(mut self, threads: usize) -> Self {
        self.threads = threads.max(1);
        self
    }

    /// The most threads [`CarFollowingModel::step`] splits a batch across: from [`THREADS_ENV`]
    /// when set, else the CPUs available, at most [`MAX_DEFAULT_THREADS`]; see
    /// [`LstmModel::with_threads`]. A batch of n vehicles uses
    /// `min(threads, n / PARALLEL_MIN_CHUNK)` of them (one below 1024 vehicles). The answers do
    /// not depend on it: each vehicle's arithmetic is its own, the same whichever thread does it.
    pub fn threads(&self) -> usize {
        self.threads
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

    /// Makes the network a residual on IDM with `base` (`None`: the network alone): the
    /// model's acceleration is then `IDM_base(v, Δv, gap) + network(v, Δv, Δx)`, the network
    /// trained on what IDM leaves unexplained (`platoon train --residual-on`).
    pub fn with_base(mut self, base: Option<IdmParams>) -> Self {
        self.base = base;
        self
    }

    /// The IDM the network is a residual on, when it is one ([`LstmModel::with_base`]).
    pub fn base(&self) -> Option<&IdmParams> {
        self.base.as_ref()
    }

    /// Bounds the residual to ±`bound` m/s² (`None`: unbounded): the network's answer `r`
    /// enters as `bound · tanh(r / bound)`, so that the model never strays more than `bound`
    /// from its base IDM, however far outside its data it is asked (`platoon train
    /// --residual-bound`). Only a residual ([`LstmModel::with_base`]) has a bound.
    pub fn with_residual_bound(mut self, bound: Option<f64>) -> Self {
        self.residual_bound = bound;
        self
    }

    /// The bound of the residual, m/s² ([`LstmModel::with_residual_bound`]).
    pub fn residual_bound(&self) -> Option<f64> {
        self.residual_bound
    }

    /// In a drop-in session ([`CarFollowingModel::step_vehicles`]) the residual is added to
    /// *each vehicle's own IDM* instead of the base it was trained on: the vType's accel, decel,
    /// minGap and tau, with the trained base's desired speed and δ. The desired speed stays the
    /// trained one because the residual learned its corrections against that base's free-road
    /// pull (with the allowed speed as v0, a base trained at v0 40 m/s left the residual braking
    /// cars below a 27.8 m/s limit: the suite's lane drop ran 17 % below SUMO's free-flow
    /// speed); the allowed speed binds as the limit it is, in the drop-in frame. The trained
    /// base still drives offline generation and [`CarFollowingModel::step`], where no vehicle
    /// type is known. Only a residual ([`LstmModel::with_base`]) can.
    pub fn with_vehicle_base(mut self, vehicle_base: bool) -> Self {
        self.vehicle_base = vehicle_base;
        self
    }

    /// Whether a drop-in session adds the residual to the vehicle's own IDM
    /// ([`LstmModel::with_vehicle_base`]).
    pub fn vehicle_base(&self) -> bool {
        self.vehicle_base && self.base.is_some()
    }

    /// The network's answers made the model's: bounded ([`LstmModel::with_residual_bound`]) and
    /// added to the base IDM, when the model is a residual.
    fn add_base(&self, inputs: &[FollowerInput], accel: &mut [MetresPerSecondSquared]) {
        if let Some(p) = &self.base {
            for (a, inp) in accel.iter_mut().zip(inputs) {
                *a = MetresPerSecondSquared(self.bounded(a.get()) + p.acceleration(inp).get());
            }
        }
    }

    /// `bound · tanh(r / bound)`, or `r` without a bound.
    fn bounded(&self, r: f64) -> f64 {
        match self.residual_bound {
            Some(b) if self.base.is_some() => b * (r / b).tanh(),
            _ => r,
        }
    }

    /// The checkpoint's training record (`null` when built in memory).
    pub fn training(&self) -> &serde_json::Value {
        &self.training
    }

    /// `Ok` when `dt` is the dt the model was trained at (within [`DT_TOLERANCE_S`]).
    pub fn check_dt(&self, dt: Seconds) -> Result<(), ModelError> {
        if platoon_core::same_dt(dt, self.dt) {
            Ok(())
        } else {
            Err(ModelError::DtMismatch {
                name: self.name.clone(),
                trained: self.dt.get(),
                requested: dt.get(),
            })
        }
    }

    /// The fast step on raw `f32` inputs, one thread, [`Kernel::Dispatched`]:
    /// `inputs[n] = (v m/s, Δv m/s, Δx m)`, not normalised; `state` is `[n · state_len]`, read
    /// and overwritten; `accel[n]` receives m/s². The network alone: for a residual model
    /// ([`LstmModel::with_base`]) this is the residual as the network gives it, unbounded and
    /// without the base IDM (which needs the leader's length).
    ///
    /// # Panics
    /// When the slice lengths disagree.
    pub fn step_raw(&self, inputs: &[[f32; 3]], state: &mut [f32], accel: &mut [f32]) {
        self.step_raw_with(Kernel::Dispatched, 1, inputs, state, accel);
    }

    /// [`LstmModel::step_raw`] with the given kernel, split across `threads` threads (0 counts
    /// as 1) whatever the batch size: contiguous runs of whole blocks of 8 vehicles, so every
    /// vehicle goes through the same block shape as in one thread and the answers are
    /// bit-identical to it.
    ///
    /// # Panics
    /// When the slice lengths disagree.
    pub fn step_raw_with(
        &self,
        kernel: Kernel,
        threads: usize,
        inputs: &[[f32; 3]],
        state: &mut [f32],
        accel: &mut [f32],
    ) {
        self.check_lengths(inputs.len(), state.len(), accel.len());
        let dispatched = kernel == Kernel::Dispatched;
        self.split(threads, inputs, state, accel, |i, s, a| {
            fast::run_raw(&self.fast, dispatched, i, s, a);
        });
    }

    /// [`CarFollowingModel::step`] with the given kernel, split across `threads` threads (0
    /// counts as 1) whatever the batch size, as [`LstmModel::step_raw_with`].
    ///
    /// # Panics
    /// When the slice lengths disagree.
    pub fn step_with(
        &self,
        kernel: Kernel,
        threads: usize,
        inputs: &[FollowerInput],
        state: &mut [f32],
        accel: &mut [MetresPerSecondSquared],
    ) {
        self.check_lengths(inputs.len(), state.len(), accel.len());
        let dispatched = kernel == Kernel::Dispatched;
        self.split(threads, inputs, state, accel, |i, s, a| {
            fast::run_followers(&self.fast, dispatched, i, s, a);
            self.add_base(i, a);
        });
    }

    /// The threads [`CarFollowingModel::step`] uses for `n` vehicles.
    fn threads_for(&self, n: usize) -> usize {
        self.threads.min(n / PARALLEL_MIN_CHUNK).max(1)
    }

    /// Runs `f` on contiguous chunks of whole [`LANES`]-blocks, [`CHUNKS_PER_THREAD`] per
    /// thread, taken in turn by the calling thread and `threads − 1` tasks on the [`helpers`]
    /// pool. Lengths already checked.
    fn split<I: Sync, A: Send>(
        &self,
        threads: usize,
        inputs: &[I],
        state: &mut [f32],
        accel: &mut [A],
        f: impl Fn(&[I], &mut [f32], &mut [A]) + Sync,
    ) {
        let n = inputs.len();
        let threads = threads.max(1);
        // Whole blocks per chunk: the one-thread step cuts the batch into blocks of LANES from
        // vehicle 0 and the remainder at the end; chunks that start on a multiple of LANES cut
        // it at the same places, the remainder still last.
        let chunk = n
            .div_ceil(threads * CHUNKS_PER_THREAD)
            .next_multiple_of(LANES);
        // (Without a helper pool, none could be started: this thread steps the whole batch.)
        let pool = match helpers() {
            Some(pool) if threads > 1 && chunk < n => pool,
            _ => {
                f(inputs, state, accel);
                return;
            }
        };
        let s = self.state_len;
        // The chunks as work items that whichever thread is free takes next: a helper that
        // starts late (a vCPU waking up) leaves more of them to this thread.
        type Item<'a, I, A> = Mutex<Option<(&'a [I], &'a mut [f32], &'a mut [A])>>;
        let items: Vec<Item<'_, I, A>> = inputs
            .chunks(chunk)
            .zip(state.chunks_mut(chunk * s))
            .zip(accel.chunks_mut(chunk))
            .map(|((i, st), a)| Mutex::new(Some((i, st, a))))
            .collect();
        let next = AtomicUsize::new(0);
        let work = || {
            while let Some(item) = items.get(next.fetch_add(1, Ordering::Relaxed)) {
                let taken = item.lock().unwrap_or_else(PoisonError::into_inner).take();
                if let Some((i, st, a)) = taken {
                    f(i, st, a);
                }
            }
        };
        pool.in_place_scope(|scope| {
            for _ in 1..threads.min(items.len()) {
                scope.spawn(|_| work());
            }
            work();
        });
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
        self.add_base(inputs, accel);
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

    fn card(&self) -> platoon_core::ModelCard {
        platoon_core::ModelCard {
            kind: platoon_core::ModelKind::Lstm,
            name: self.name.clone(),
            content_hash: self
                .content_hash
                .as_ref()
                .map_or_else(|| "unhashed".to_string(), |h| format!("sha256:{h}")),
            dt: Some(self.dt),
            inputs: platoon_core::card::LSTM_INPUTS,
            state_floats: self.state_len,
            domain: self.domain.clone(),
            record: self.training.clone(),
            residual: self.base.map(|b| platoon_core::ResidualCard {
                on_vehicle_idm: self.vehicle_base(),
                bound_mps2: self.residual_bound,
                scaled_below_accel_mps2: self.vehicle_base().then_some(b.accel.get()),
            }),
        }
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
        self.step_with(
            Kernel::Dispatched,
            self.threads_for(inputs.len()),
            inputs,
            state,
            accel,
        );
    }

    /// With a vehicle base ([`LstmModel::with_vehicle_base`]): the bounded residual, scaled by
    /// [`residual_scale`] (a vehicle less able than the trained base), plus each
    /// vehicle's own IDM (its limits' accel, decel, minGap and tau, the trained base's desired
    /// speed and δ; the leader as `inputs` shows it). Otherwise [`CarFollowingModel::step`].
    fn step_vehicles(
        &self,
        inputs: &[FollowerInput],
        limits: &[platoon_core::drive::VehicleLimits],
        state: &mut [f32],
        accel: &mut [MetresPerSecondSquared],
    ) {
        assert_eq!(limits.len(), inputs.len(), "one limits per vehicle");
        if !self.vehicle_base() {
            return self.step(inputs, state, accel);
        }
        self.check_lengths(inputs.len(), state.len(), accel.len());
        let threads = self.threads_for(inputs.len());
        self.split(threads, inputs, state, accel, |i, s, a| {
            fast::run_followers(&self.fast, true, i, s, a);
        });
        let trained = self.base.expect("a vehicle base is a residual's");
        for ((a, inp), lim) in accel.iter_mut().zip(inputs).zip(limits) {
            let base = IdmParams {
                accel: lim.accel,
                decel: lim.decel,
                min_gap: lim.min_gap,
                time_headway: lim.time_headway,
                ..trained
            };
            let scale = residual_scale(lim.accel, trained.accel);
            *a = MetresPerSecondSquared(
                scale * self.bounded(a.get()) + base.acceleration(inp).get(),
            );
        }
    }
}

/// The factor on a residual served on a vehicle's own IDM ([`LstmModel::with_vehicle_base`]):
/// `min(1, vehicle accel / trained base accel)`, and 0 for a vehicle that cannot accelerate.
///
/// Why: the residual is a correction in m/s² that drivers of the trained base's accel made
/// (1.4 m/s² for the shipped drop-in models, cars). IDM's answer is proportional to the
/// vehicle's max acceleration, so on a less able vehicle the same correction weighs more: on a
/// truck's 0.8 m/s², behind a leader at its own speed at 10 m/s and 30–40 m, the unscaled
/// residual answered −0.36 / −0.51 m/s² where the truck's IDM answers +0.40 / +0.58, and the
/// learned trucks crawled (README, "Known limits"). Scaled by the ratio, the correction
/// keeps the proportion IDM keeps. Never above 1: no recorded driver showed what a more able
/// vehicle's correction would be, and amplifying one would extrapolate it.
pub fn residual_scale(vehicle: MetresPerSecondSquared, trained: MetresPerSecondSquared) -> f64 {
    if trained.get() > 0.0 {
        (vehicle.get() / trained.get()).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// The helper threads of every split step in this process: a rayon pool of
/// `default_threads() − 1` threads (at least one), started by the first split step; `None` when
/// it could not be started (the split step then runs its chunks on the calling thread).
///
/// Why a pool and not threads started per step: a helper that is already running picks up its
/// chunk within microseconds, where starting and joining a thread each step cost 26–65 µs and,
/// on the 2-vCPU VM this project is measured on, a fresh thread ran slowly for its first
/// milliseconds (10 000 vehicles: 0.93–1.08× with a thread per step, see `platoon bench
/// inference`). rayon keeps the pool's `unsafe` (handing borrowed chunks to threads that outlive
/// the call) out of this crate.
///
/// The pool is shared by every model and server session of the process: a step whose helper
/// task is queued behind another session's chunk steps its own chunks on the calling thread
/// meanwhile, and waits at most for that one chunk (1/16 of the other batch with 2 threads).
fn helpers() -> Option<&'static rayon::ThreadPool> {
    static POOL: OnceLock<Option<rayon::ThreadPool>> = OnceLock::new();
    POOL.get_or_init(|| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(default_threads().saturating_sub(1).max(1))
            .thread_name(|k| format!("platoon-model-{k}"))
            .build()
            .ok()
    })
    .as_ref()
}

/// [`LstmModel::threads`] when a model is built: [`THREADS_ENV`], else the CPUs available.
fn default_threads() -> usize {
    let available = std::thread::available_parallelism().map_or(1, |n| n.get());
    parse_threads(std::env::var(THREADS_ENV).ok().as_deref(), available)
}

/// A positive integer `value`, else `available` capped at [`MAX_DEFAULT_THREADS`].
fn parse_threads(value: Option<&str>, available: usize) -> usize {
    value
        .and_then(|v| v.trim().parse::<usize>().ok())
        .filter(|&t| t > 0)
        .unwrap_or_else(|| available.clamp(1, MAX_DEFAULT_THREADS))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threads_from_the_environment() {
        assert_eq!(parse_threads(None, 2), 2);
        assert_eq!(parse_threads(None, 64), MAX_DEFAULT_THREADS);
        assert_eq!(parse_threads(None, 0), 1);
        assert_eq!(parse_threads(Some("3"), 2), 3);
        assert_eq!(parse_threads(Some(" 16 "), 2), 16);
        assert_eq!(parse_threads(Some("0"), 2), 2);
        assert_eq!(parse_threads(Some(""), 2), 2);
        assert_eq!(parse_threads(Some("two"), 2), 2);
    }
}

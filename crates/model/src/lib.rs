//! # platoon-model
//!
//! The LSTM car-following model of Lin et al., "Platoon trajectories generation: a
//! unidirectional interconnected LSTM-based car-following model", without an ML framework: its
//! weights ([`LstmWeights`]), input normalisation ([`Normalizer`]), checkpoints on disk
//! ([`checkpoint`]) and fast batched inference ([`LstmModel`], a
//! [`platoon_core::CarFollowingModel`]). The trainer converts its trained module into
//! [`LstmWeights`] and saves it with [`save`]; the CLI, offline generation and the server load it
//! with [`load`] / [`load_model`] / [`load_for_dt`].
//!
//! ## The model
//!
//! Per vehicle and step the inputs are `(v, Δv, Δx)`: own speed (m/s), leader speed − own speed
//! (m/s), front-to-front spacing (m), taken from a [`platoon_core::FollowerInput`] (its
//! `leader_length` is not used) and converted to `f32`. They are normalised,
//! `z_k = (input_k − mean_k) / std_k`, and fed to a stack of L LSTM layers with hidden sizes
//! `H_1 … H_L` (the paper's are [`PAPER_HIDDEN`] = [10, 10, 5]). Layer l has input size `D_l`
//! (3 for the first layer, `H_{l−1}` after) and computes, with `x` its input and `(h, c)` its
//! carried state:
//!
//! ```text
//! gates = W_x · x + W_h · h + b          W_x: [4H, D]   W_h: [4H, H]   b: [4H]   (row-major f32)
//! i = σ(gates[0..H])     f = σ(gates[H..2H])     g = tanh(gates[2H..3H])     o = σ(gates[3H..4H])
//! c' = f ⊙ c + i ⊙ g
//! h' = o ⊙ tanh(c')                      (h' is the next layer's input x)
//! ```
//!
//! The head turns the last layer's `h'_L` into the acceleration (m/s²) to apply over the next dt:
//!
//! ```text
//! a = accel_mean + accel_std · (w_head · h'_L + b_head)      w_head: [H_L]   b_head: scalar
//! ```
//!
//! The state carried per vehicle is a flat `f32` row `[h_1, c_1, h_2, c_2, …, h_L, c_L]` of
//! `2·ΣH` values (50 for the paper's sizes), all zeros for a vehicle seen for the first time
//! (h(0) = c(0) = 0); the caller owns it ([`platoon_core::CarFollowingModel`]).
//!
//! ## Two implementations
//!
//! [`LstmModel::step_reference`] is the definition above as plain loops with the standard
//! library's `exp` and `tanh`. [`CarFollowingModel::step`](platoon_core::CarFollowingModel::step)
//! and [`LstmModel::step_raw`] are the fast path: vehicles go in blocks of 8 in
//! structure-of-arrays form (one SIMD lane per vehicle, so every operation of the cell is a
//! lane-wise operation whatever the hidden sizes), the gate matrix-vector products keep four
//! rows of accumulators in registers with pre-broadcast weights, and σ and tanh are the
//! branch-free rational approximation of [`activation`] (absolute error < 1e-6). All of it
//! auto-vectorises with the default target (no `RUSTFLAGS`, no `unsafe`), and is compiled a
//! second time for AVX2+FMA, which [`Kernel::Dispatched`] picks at run time where the CPU has
//! it (1.6× the SSE2 [`Kernel::Baseline`] at 1000 vehicles, `platoon bench inference`); both kernels run the same IEEE
//! operations in the same order, so their answers are bit-identical. A batch of at least
//! 2 × [`PARALLEL_MIN_CHUNK`] vehicles is split across [`LstmModel::threads`] threads (set by
//! [`THREADS_ENV`]), whole blocks of 8 per thread, with answers bit-identical to one thread's.
//! The sums run in the same order in the fast and the reference path, so they differ only by
//! the approximation: about 1e-7 in the acceleration (tested ≤ 1e-5). [`bench`](mod@bench)
//! times them.
//!
//! ## Example
//!
//! ```
//! use platoon_core::{CarFollowingModel, FollowerInput, Metres, MetresPerSecond, MetresPerSecondSquared, Seconds};
//! use platoon_model::{Checkpoint, LstmWeights, Normalizer, PAPER_HIDDEN, load_for_dt, save};
//!
//! let weights = LstmWeights::random(&PAPER_HIDDEN, 1); // a trainer would convert its module
//! let norm = Normalizer { mean: [10.0, 0.0, 20.0], std: [5.0, 1.5, 10.0], accel_mean: 0.0, accel_std: 1.0 };
//! let ckpt = Checkpoint::new("int-lstm", Seconds(0.5), norm, weights, serde_json::json!({"epochs": 0}));
//!
//! let dir = tempfile::tempdir().unwrap();
//! let hash = save(dir.path(), &ckpt).unwrap();
//! let model = load_for_dt(dir.path(), Seconds(0.5)).unwrap();
//! assert_eq!(model.content_hash(), Some(hash.as_str()));
//! assert!(load_for_dt(dir.path(), Seconds(0.1)).is_err()); // trained at 0.5 s
//!
//! let inputs = [FollowerInput {
//!     speed: MetresPerSecond(10.0),
//!     leader_speed: MetresPerSecond(9.0),
//!     spacing: Metres(20.0),
//!     leader_length: Metres(4.5),
//! }; 2];
//! let mut state = vec![0.0f32; inputs.len() * model.state_len()]; // new vehicles: zeros
//! let mut accel = [MetresPerSecondSquared::ZERO; 2];
//! model.step(&inputs, &mut state, &mut accel);
//! assert_eq!(model.state_len(), 50);
//! assert_eq!(accel[0], accel[1]);
//! assert!(state.iter().any(|&s| s != 0.0)); // (h, c) carried to the next step
//! ```

pub mod activation;
pub mod bench;
pub mod checkpoint;
mod fast;
pub mod idm_file;
pub mod model;
pub mod weights;

pub use checkpoint::{
    Checkpoint, CheckpointError, DropInBase, FORMAT_VERSION, INPUT_NAMES, META_FILE, OUTPUT_NAME,
    WEIGHTS_FILE, load, load_for_dt, load_model, save,
};
pub use model::{
    DT_TOLERANCE_S, Kernel, LstmModel, MAX_DEFAULT_THREADS, ModelError, PARALLEL_MIN_CHUNK,
    THREADS_ENV, residual_scale,
};
pub use weights::{
    INPUTS, LayerWeights, LstmWeights, Normalizer, PAPER_HIDDEN, SplitMix64, WeightsError,
};

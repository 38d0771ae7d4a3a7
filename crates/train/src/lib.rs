//! # platoon-train
//!
//! The LSTM car-following model of Lin et al. in burn: the network ([`net::LstmNet`]), the
//! training forward pass with scheduled sampling ([`rollout`]), the decay schedules
//! ([`schedule::Schedule`]) and the training loop of Algorithms 1 and 2 ([`train::train`]).
//!
//! Trained weights leave this crate as `platoon_model::LstmWeights`: checkpoints and every
//! inference path (offline generation, the server) use that framework-free form, so burn is
//! needed to train, never to serve.
//!
//! Backends are chosen at run time ([`train::Backend`]): burn's `flex` and `ndarray` CPU backends.

pub mod net;
pub mod rollout;
pub mod schedule;
pub mod train;

/// Number of model inputs: (v, Δv, Δx).
pub const INPUTS: usize = 3;

pub use net::LstmNet;
pub use schedule::{ALL_SCHEDULES, Schedule};
pub use train::{
    ALL_VARIANTS, Backend, EpochLog, TrainConfig, TrainError, Trained, Variant, normalizer, train,
};

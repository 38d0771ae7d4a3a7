//! # platoon-core
//!
//! The definitions every part of `platoon` shares, with no ML framework, no network and no file
//! format:
//!
//! - [`units`]: [`Metres`], [`MetresPerSecond`], [`MetresPerSecondSquared`], [`Seconds`];
//! - [`kinematics`]: the Euler update `v(t+1) = max(0, v + a·dt)`, `x(t+1) = x + v(t+1)·dt`;
//! - [`model`]: [`CarFollowingModel`], the one batched step interface, and its [`FollowerInput`];
//! - [`idm`]: [`Idm`] with the paper's Table III parameters;
//! - [`calibrate`]: IDM's parameters fitted to recorded platoons (Nelder–Mead, seeded restarts);
//! - [`drive`]: drop-in driving in a simulator: operating domain, free-road fallback, the
//!   vehicle's and the road's limits, safe speed;
//! - [`platoon`]: [`PlatoonWindow`] (a recorded platoon) and [`PlatoonTrajectory`] (a generated one);
//! - [`generate`](mod@generate): offline platoon generation, leader prescribed, followers from generated states;
//! - [`metrics`]: the paper's MAE, MMaAE, AE and PMaAE;
//! - [`score`]: offline generation scored against the record, and the window to plot;
//! - [`card`]: [`ModelCard`], what every model says about itself;
//! - [`safety`]: [`Safety`], simple limits on a model's answer (the server's raw sessions);
//! - [`ensemble`]: [`Ensemble`], the mean of several models.
//!
//! ## Terminology
//!
//! - **spacing** Δx: front bumper of the leader − front bumper of the follower;
//! - **gap**: bumper to bumper, spacing − leader length;
//! - **Δv**: leader speed − follower speed;
//! - **window**: a platoon over a fixed number of samples (the paper's 20 s = 41 samples at 0.5 s).
//!
//! ```
//! use platoon_core::{CarFollowingModel, FollowerInput, Idm, Metres, MetresPerSecond, MetresPerSecondSquared};
//! let idm = Idm::paper();
//! let mut a = [MetresPerSecondSquared::ZERO];
//! idm.step(
//!     &[FollowerInput {
//!         speed: MetresPerSecond(10.0),
//!         leader_speed: MetresPerSecond(8.0),
//!         spacing: Metres(25.0),
//!         leader_length: Metres(5.0),
//!     }],
//!     &mut [],
//!     &mut a,
//! );
//! assert!(a[0].get() < 0.0); // closing in on a slower leader: brake
//! ```

pub mod calibrate;
pub mod card;
pub mod drive;
pub mod ensemble;
pub mod generate;
pub mod idm;
pub mod kinematics;
pub mod metrics;
pub mod model;
pub mod platoon;
pub mod rng;
pub mod safety;
pub mod score;
pub mod sumo_idm;
pub mod units;

pub use card::{InputDefinition, ModelCard, ModelKind, ResidualCard};
pub use drive::{
    Change, DEFAULT_LEADER_LENGTH, Decision, FREE_ROAD_SPACING, Frame, OperatingDomain, PassPoint,
    Situation, VehicleLimits, same_dt,
};
pub use ensemble::{Ensemble, EnsembleError};
pub use generate::{GenerateError, GenerationOptions, generate};
pub use idm::{Idm, IdmParams};
pub use kinematics::{VehicleState, euler_step};
pub use metrics::{Metrics, Quantiles, WindowErrors};
pub use model::{CarFollowingModel, FollowerInput};
pub use platoon::{PlatoonTrajectory, PlatoonWindow, WindowId};
pub use safety::Safety;
pub use sumo_idm::SumoIdm;
pub use units::{Metres, MetresPerSecond, MetresPerSecondSquared, Seconds};

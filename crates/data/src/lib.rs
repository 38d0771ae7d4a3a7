//! # platoon-data
//!
//! Files in, platoon windows out:
//!
//! - [`tidy`]: the tidy platoon CSV(.gz) of `../shared/data/platoons/` (reader and writer);
//! - [`ngsim`]: raw NGSIM trajectories (the 18-column per-period files and the data portal's
//!   combined export with `Location`), streamed into compact per-vehicle series;
//! - [`extract`]: platoon extraction from raw NGSIM (chains of N vehicles in one lane);
//! - [`prepare`]: resampling to the model's dt with position-consistent speeds, and windows;
//! - [`split`]: named train/evaluation splits such as `i80-lane2`.
//!
//! Errors ([`DataError`]) name the file, line, column and field.

mod csvio;
pub mod error;
pub mod extract;
pub mod ngsim;
pub mod prepare;
pub mod span;
pub mod split;
pub mod tidy;

pub use error::{DataError, Result};
pub use span::{Span, SpanVehicle};

use std::path::PathBuf;

/// The data folder: `$PLATOON_DATA_DIR`, or `../shared/data` relative to the working directory.
pub fn default_data_dir() -> PathBuf {
    std::env::var_os("PLATOON_DATA_DIR")
        .map_or_else(|| PathBuf::from("../shared/data"), PathBuf::from)
}

//! Helpers shared by the integration tests: where the real data live.

#![allow(dead_code)] // each test binary uses a different subset

use std::path::PathBuf;

#[path = "../../../../tests/support/shared_data.rs"]
mod shared_data;
pub use shared_data::data_dir;

/// A file under the data folder, which must exist.
pub fn data_file(rel: &str) -> PathBuf {
    let path = data_dir().join(rel);
    assert!(path.is_file(), "missing data file {}", path.display());
    path
}

/// The raw NGSIM camera-6 file of Coifman & Li (2017).
pub fn raw_coifman() -> PathBuf {
    data_file("ngsim_raw/i80_camera6_coifman_li_2017.csv.gz")
}

/// The tidy spans extracted by the data set's publisher from the same recording.
pub fn tidy_coifman() -> PathBuf {
    data_file("platoons/ngsim_i80_coifman_li2017.csv.gz")
}

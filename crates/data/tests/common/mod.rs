//! Helpers shared by the integration tests: where the real data live.

#![allow(dead_code)] // each test binary uses a different subset

use std::path::PathBuf;

/// The shared data folder: `$PLATOON_DATA_DIR`, or `../shared/data` next to the repository.
///
/// Panics with a clear message when the folder is absent: these tests exist to run on the real
/// files, so a missing folder is a failure, never a silent skip.
pub fn data_dir() -> PathBuf {
    let dir = std::env::var_os("PLATOON_DATA_DIR").map_or_else(
        || PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data")),
        PathBuf::from,
    );
    assert!(
        dir.is_dir(),
        "the real-data tests need the shared data folder, not found at {} \
         (set PLATOON_DATA_DIR to the folder that holds ngsim_raw/ and platoons/)",
        dir.display()
    );
    dir
}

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

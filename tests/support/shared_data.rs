//! The recorded data the whole-system tests read: `$PLATOON_DATA_DIR`, else `../shared/data`
//! beside the repository (every crate sits two levels below the root). Missing data is a
//! failure, never a skip: CI must not pass without running the tests. Included by path
//! (`#[path = …] mod shared_data;`) into each test crate that needs it.

use std::path::PathBuf;

/// The data folder (holding `platoons/` and `ngsim_raw/`).
pub fn data_dir() -> PathBuf {
    let dir = std::env::var_os("PLATOON_DATA_DIR").map_or_else(
        || PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data")),
        PathBuf::from,
    );
    assert!(
        dir.is_dir(),
        "the tests need the shared data folder, not found at {} (set PLATOON_DATA_DIR)",
        dir.display()
    );
    dir
}

#!/usr/bin/env bash
# The project's test command (README.md): every Rust test of the workspace, unit and whole-system,
# on the real shared data (../shared/data or $PLATOON_DATA_DIR).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-/var/tmp/platoon-target}"
export PLATOON_DATA_DIR="${PLATOON_DATA_DIR:-$(cd .. && pwd)/shared/data}"
cargo test --workspace --locked

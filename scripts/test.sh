#!/usr/bin/env bash
# The project's test command (README.md): every test, on the real shared data (../shared/data or
# $PLATOON_DATA_DIR):
#   1. every Rust test of the workspace, unit and whole-system (the server on loopback);
#   2. the SUMO bridge's tests: real Debian SUMO and a real `platoon serve` (scripts/sumo_tests.sh
#      installs the Debian packages it needs when they are missing);
#   3. the bridge as an installed package (scripts/package_tests.sh): `pip install ./sumo_scenarios`
#      in a fresh venv with Debian's SUMO and in one with PyPI's, replay + exactness proof in each;
#   4. the containers (docker/check.sh): both images built with podman (installed when missing)
#      and run: the server's token refusal and health, the compose demo, kube play of the
#      Deployment and of Job indices, each compared with the same run without containers.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-/var/tmp/platoon-target}"
export PLATOON_DATA_DIR="${PLATOON_DATA_DIR:-$(cd .. && pwd)/shared/data}"
cargo test --workspace --locked --features platoon-cli/train
# The binary `cargo test` just built (debug): the bridge tests must exercise this very code, not
# an older release build that may sit in the same target folder.
export PLATOON_BIN="$CARGO_TARGET_DIR/debug/platoon"
bash scripts/sumo_tests.sh
bash scripts/package_tests.sh
bash docker/check.sh

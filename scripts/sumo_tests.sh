#!/usr/bin/env bash
# The SUMO bridge's tests (sumo_scenarios/, tests/sumo/): real Debian SUMO 1.15 and a real
# `platoon serve` on loopback. Idempotent; exits non-zero on any failure.
#
#   1. installs the Debian packages the bridge needs, only those missing (scripts/install_deps.sh);
#   2. regenerates the Python gRPC stubs from proto/ into sumo_scenarios/platoon_bridge/_stubs/
#      (git-ignored; regenerated whenever the .proto's SHA-256 changes);
#   3. finds the `platoon` binary ($PLATOON_BIN, $CARGO_TARGET_DIR/{release,debug}/platoon),
#      building `cargo build --locked --release --bin platoon` if there is none;
#   4. runs the tests with Debian's /usr/bin/python3 (libsumo imports only there).
#
# Environment: CARGO_TARGET_DIR (default /var/tmp/platoon-target), PLATOON_DATA_DIR (default
# ../shared/data), PLATOON_BIN. Arguments, if any, name the tests to run (e.g. test_faults).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-/var/tmp/platoon-target}"
export PLATOON_DATA_DIR="${PLATOON_DATA_DIR:-$(cd .. && pwd)/shared/data}"
PY=/usr/bin/python3

bash scripts/install_deps.sh

export PYTHONPATH="$PWD/sumo_scenarios${PYTHONPATH:+:$PYTHONPATH}"
$PY -m platoon_bridge stubs

if ! $PY -c 'from platoon_bridge.server import find_binary; print("sumo_tests: server binary", find_binary())'; then
    echo "sumo_tests: building the server binary"
    cargo build --locked --release --bin platoon
fi

if (($#)); then
    cd tests/sumo && exec $PY -m unittest -v "$@"   # e.g. test_replay_exact.ReplayMatchesOfflineGeneration
fi
$PY -m unittest discover -s tests/sumo -t tests/sumo -v

#!/usr/bin/env bash
# The main job in one command, on a fresh Debian machine as root (README.md):
#
#   bash scripts/demo.sh [OUT]          (default OUT = out/demo)
#
#   1. installs what is missing: Debian's SUMO and Python gRPC packages (scripts/install_deps.sh);
#   2. builds the `platoon` binary (release, without training support: about 3 min cold on 2 cores);
#   3. generates the bridge's gRPC stubs from proto/;
#   4. with recorded NGSIM data at hand ($PLATOON_DATA_DIR, else ../shared/data): replays every
#      i80-lane2 evaluation platoon in SUMO with the shipped Int-LSTM served over gRPC (leader
#      prescribed, followers from the server) and SUMO's own IDM beside it, and prints the
#      learned-vs-IDM table; without data (recorded data cannot ship with the project): says so;
#   5. runs the shipped scenario suite (ring road at 0.1, 0.5 and 1.0 s steps, on-ramp, off-ramp, lane drop
#      with trucks, urban arterial with traffic lights, unsignalised crossing, speed zone), each with the drop-in model
#      (drop-in-bounded: trained on every source, a bounded residual on each vehicle's own IDM) and
#      with SUMO's own model: a table of traffic measures, time-space diagrams, summaries.
#
# Each run of the bridge starts its own `platoon serve` on a free loopback port and stops it.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-out/demo}"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-/var/tmp/platoon-target}"
export PLATOON_DATA_DIR="${PLATOON_DATA_DIR:-$(cd .. && pwd)/shared/data}"
export PYTHONPATH="$PWD/sumo_scenarios${PYTHONPATH:+:$PYTHONPATH}"
PY=/usr/bin/python3
start=$(date +%s)
step() { echo; echo "== [$1/5] $2 ($(($(date +%s) - start)) s so far)"; }

step 1 "Debian packages: SUMO and Python gRPC"
bash scripts/install_deps.sh

step 2 "building platoon (release)"
command -v cargo >/dev/null || { echo "cargo is required: install the Rust toolchain (rustup)"; exit 1; }
cargo build --release --locked --bin platoon
export PLATOON_BIN="$CARGO_TARGET_DIR/release/platoon"

step 3 "gRPC stubs for the bridge"
$PY -m platoon_bridge stubs

mkdir -p "$OUT"
if [ -d "$PLATOON_DATA_DIR/platoons" ]; then
    step 4 "i80-lane2 replay in SUMO: Int-LSTM (served) vs SUMO's IDM, data from $PLATOON_DATA_DIR"
    $PY -m platoon_bridge replay --spawn-server int-lstm --out "$OUT/replay"
    replayed=yes
else
    step 4 "no recorded data at $PLATOON_DATA_DIR (set PLATOON_DATA_DIR): the replay is skipped, the scenarios run"
    replayed=no
fi

step 5 "shipped scenario suite: learned (drop-in) vs SUMO's own model"
$PY -m platoon_bridge suite --spawn-server drop-in-bounded --out "$OUT/suite"

echo
echo "== done in $(($(date +%s) - start)) s. Open:"
if [ "$replayed" = yes ]; then
    echo "   $OUT/replay/metrics.json        learned vs SUMO-IDM MAE/MMaAE, per window"
    echo "   $OUT/replay/trajectories.svg    recorded vs generated positions of one platoon"
fi
echo "   $OUT/suite/suite.md                 learned vs SUMO: speeds, flow, collisions, violations, gaps"
echo "   $OUT/suite/ring-learned/timespace.png stop-and-go waves on the ring, learned model"
echo "   $OUT/suite/ring-sumo/timespace.png    the same ring under SUMO's IDM"
echo "   $OUT/suite/<scenario>-<driver>/       each run's summary.json and time-space diagram"

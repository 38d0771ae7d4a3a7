#!/usr/bin/env bash
# What a per-vehicle observer costs in compiled code against the same in Python (issue 18's
# cost targets): a user's .sumocfg run R rounds, interleaved, five ways, each a fresh process:
#   the `sumo` program alone; libsumo's C++ API (libsumocpp, in Debian's sumo package) stepping
#   alone, and stepping with the five reads per vehicle that `scenario --sumo-only` needs
#   (speed, leader within 250 m, allowed speed, lane, lane position); libsumo from Python, the
#   same two. Prints one markdown row per round (wall seconds, loading included).
#
#   bash scripts/bench_compiled_reading.sh CFG [END [ROUNDS]]    (defaults: END 1200, ROUNDS 3)
#
# Needs Debian's sumo (libsumocpp.so, /usr/include/libsumo) and g++. A benchmark: compare the
# columns within a round; on a shared VM whole rounds move by a half.
set -euo pipefail
(($# >= 1)) || { echo "usage: bench_compiled_reading.sh CFG [END [ROUNDS]]" >&2; exit 2; }
CFG=$(realpath "$1"); END=${2:-1200}; ROUNDS=${3:-3}
[ -f "$CFG" ] || { echo "bench_compiled_reading.sh: $CFG: no such file" >&2; exit 2; }
[ -f /usr/include/libsumo/libsumo.h ] || { echo "bench_compiled_reading.sh: no libsumo C++ headers (Debian's sumo package)" >&2; exit 2; }
TMP=$(mktemp -d /tmp/platoon-compiled-reading.XXXXXX)
trap 'rm -rf "$TMP"' EXIT
cat > "$TMP/reads.cpp" <<'CPP'
#include <libsumo/libsumo.h>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>
// argv: CFG END MODE (step | read). Prints the wall seconds, loading included.
int main(int argc, char** argv) {
    const double end = std::stod(argv[2]);
    const bool read = std::string(argv[3]) == "read";
    auto t0 = std::chrono::steady_clock::now();
    libsumo::Simulation::start({"sumo", "-c", argv[1], "--seed", "1", "--end", argv[2],
                                "--no-step-log", "--no-warnings"});
    double sink = 0;  // every value read is used, so that no read is optimised away
    while (libsumo::Simulation::getMinExpectedNumber() > 0 &&
           libsumo::Simulation::getTime() < end - 1e-9) {
        libsumo::Simulation::step();
        if (!read) continue;
        for (const std::string& id : libsumo::Vehicle::getIDList()) {
            sink += libsumo::Vehicle::getSpeed(id) + libsumo::Vehicle::getLeader(id, 250.0).second +
                    libsumo::Vehicle::getAllowedSpeed(id) + libsumo::Vehicle::getLaneID(id).size() +
                    libsumo::Vehicle::getLanePosition(id);
        }
    }
    libsumo::Simulation::close();
    std::printf("%.2f %g\n", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), sink);
}
CPP
cat > "$TMP/reads.py" <<'PY'
import sys, time
import libsumo as L
cfg, end, read = sys.argv[1], float(sys.argv[2]), sys.argv[3] == "read"
t0 = time.perf_counter()
L.start(["sumo", "-c", cfg, "--seed", "1", "--end", sys.argv[2], "--no-step-log", "--no-warnings"])
V, S = L.vehicle, L.simulation
while S.getMinExpectedNumber() > 0 and S.getTime() < end - 1e-9:
    L.simulationStep()
    if read:
        for vid in V.getIDList():
            (V.getSpeed(vid), V.getLeader(vid, 250.0), V.getAllowedSpeed(vid), V.getLaneID(vid),
             V.getLanePosition(vid))
L.close()
print(f"{time.perf_counter() - t0:.2f}")
PY
g++ -O2 -std=c++17 "$TMP/reads.cpp" -o "$TMP/reads" -lsumocpp
export SUMO_HOME="${SUMO_HOME:-/usr/share/sumo}"
echo "| round | sumo program s | C++ step only | C++ + 5 reads | Python step only | Python + 5 reads |"
echo "|---|---|---|---|---|---|"
for r in $(seq 1 "$ROUNDS"); do
    t0=$EPOCHREALTIME
    sumo -c "$CFG" --seed 1 --end "$END" --no-step-log --no-warnings > /dev/null 2>&1
    alone=$(awk -v a="$t0" -v b="$EPOCHREALTIME" 'BEGIN { print b - a }')
    cs=$("$TMP/reads" "$CFG" "$END" step 2>/dev/null | cut -d' ' -f1)
    cr=$("$TMP/reads" "$CFG" "$END" read 2>/dev/null | cut -d' ' -f1)
    ps=$(/usr/bin/python3 "$TMP/reads.py" "$CFG" "$END" step 2>/dev/null)
    pr=$(/usr/bin/python3 "$TMP/reads.py" "$CFG" "$END" read 2>/dev/null)
    printf "| %d | %.2f | %s | %s | %s | %s |\n" "$r" "$alone" "$cs" "$cr" "$ps" "$pr"
done

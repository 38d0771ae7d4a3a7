#!/usr/bin/env bash
# The drop-in on networks nobody tuned for: netgenerate's spider, random and grid networks and a
# hand-written 3->2 lane-drop freeway, randomTrips' traffic (fixed seeds) of Krauss cars (decel
# 7.5), IDM cars, 16.5 m trucks and buses, all driven, at step lengths 0.1-1.0 s. Each scenario
# runs twice, learned (drop-in, a local `platoon serve`) and SUMO's own model, and one table of
# the traffic engineer's measures is printed (collisions, speed-limit and red-light violations,
# min bumper gap, brakings beyond decel, mean and free-flow speed, max flow, arrivals).
#
#   bash scripts/sweep_generated.sh [OUT]      (default OUT: /tmp/platoon-sweep; ~70 s)
#
# As a Kubernetes Indexed Job, options after OUT (OUT is then needed; a shared OUT folder):
#   bash scripts/sweep_generated.sh OUT --of N [--index K]   run only the units at positions K mod
#       N (K defaults to $JOB_COMPLETION_INDEX). The 10 units are name x mode in the order of the
#       loops below: spider_tls learned, spider_tls sumo, rand_prio learned, ..., freeway_drop
#       sumo (index 0..9; --of 10 runs one unit per index). A shard generates the networks of its
#       own units (deterministically) into OUT/shard-K/NAME, writes OUT/out/NAME.MODE as the plain
#       run does and prints the units it ran, no table.
#   bash scripts/sweep_generated.sh OUT --merge    runs nothing: the table from OUT/out (every
#       unit's summary.json must be there).
#   bash scripts/sweep_generated.sh OUT --list     runs nothing: the units with their indices and
#       their number (a Job's completions for one unit per index).
# PLATOON_SWEEP_MODEL=MODEL: the model of the learned runs' local server (default the drop-in
# model drop-in-bounded; e.g. int-lstm, drop-in-lstm or a checkpoint folder). PLATOON_SERVER=HOST:PORT: the learned runs use that server
# instead of a local `--spawn-server`, with or without the options above (its token, if any:
# $PLATOON_TOKEN, read by the bridge).
#
# Needs Debian's sumo and sumo-tools (scripts/install_deps.sh) and a built `platoon` binary
# ($PLATOON_BIN, else $CARGO_TARGET_DIR or /var/tmp/platoon-target {release,debug}/platoon).
set -euo pipefail
cd "$(dirname "$0")/.."
case "${1:-}" in --*) echo "sweep_generated.sh: OUT comes first: sweep_generated.sh OUT $*" >&2; exit 2 ;; esac
OUT="${1:-/tmp/platoon-sweep}"
(($#)) && shift
INDEX="" OF="" MERGE="" LIST=""
usage() { echo "sweep_generated.sh: $1 (usage: sweep_generated.sh [OUT [--of N [--index K] | --merge | --list]])" >&2; exit 2; }
while (($#)); do
    case "$1" in
        --index) (($# >= 2)) || usage "--index needs K"; INDEX=$2; shift 2 ;;
        --of) (($# >= 2)) || usage "--of needs N"; OF=$2; shift 2 ;;
        --merge) MERGE=1; shift ;;
        --list) LIST=1; shift ;;
        *) usage "unknown argument '$1'" ;;
    esac
done
if [ -n "$MERGE$LIST" ] && [ -n "$INDEX$OF" ]; then usage "--merge and --list run nothing: no --index/--of"; fi
if [ -n "$INDEX" ] && [ -z "$OF" ]; then usage "--index K needs --of N"; fi
if [ -n "$OF" ]; then
    [[ "$OF" =~ ^[0-9]+$ ]] && ((10#$OF >= 1)) || usage "--of $OF: the number of shards must be an integer >= 1"
    OF=$((10#$OF))
    if [ -z "$INDEX" ]; then
        [ -n "${JOB_COMPLETION_INDEX:-}" ] || usage "--of $OF needs --index K or \$JOB_COMPLETION_INDEX"
        INDEX=$JOB_COMPLETION_INDEX
    fi
    [[ "$INDEX" =~ ^[0-9]+$ ]] && ((10#$INDEX < OF)) \
        || usage "shard index $INDEX out of range for --of $OF: it must be in 0..$((OF - 1))"
    INDEX=$((10#$INDEX))
fi
TOOLS="${SUMO_HOME:-/usr/share/sumo}/tools"
PY=/usr/bin/python3
export PYTHONPATH="$PWD/sumo_scenarios${PYTHONPATH:+:$PYTHONPATH}"
NAMES="spider_tls rand_prio grid_rbl grid3_tls freeway_drop"
GEN="$OUT"                                   # where the networks are generated
[ -n "$OF" ] && GEN="$OUT/shard-$INDEX"      # a shard's own: shards may share OUT and run at once
mine() {  # NAME: does this run (or shard) run one of NAME's two units?
    [ -z "$OF" ] && return 0
    local i=0 n
    for n in $NAMES; do
        if [ "$n" = "$1" ]; then (( i % OF == INDEX || (i + 1) % OF == INDEX )); return; fi
        i=$((i + 2))
    done
    return 1
}
table() {  # the table of OUT/out
    $PY - "$OUT" $NAMES <<'X'
import json, sys, pathlib
out, names = pathlib.Path(sys.argv[1]), sys.argv[2:]
missing = [str(out / "out" / f"{n}.{m}" / "summary.json") for n in names for m in ("learned", "sumo")
           if not (out / "out" / f"{n}.{m}" / "summary.json").is_file()]
if missing:
    sys.exit(f"sweep: {len(missing)} of {2 * len(names)} units missing: {', '.join(missing)}")
keys = [("mean_speed_mps", "mean v m/s"), ("free_flow_speed_mps", "free v m/s"),
        ("max_flow_veh_per_h", "max flow veh/h"), ("arrived", "arrived"), ("collisions", "collisions"),
        ("teleports", "teleports"), ("speed_limit_violations", "v > limit"),
        ("red_light_violations", "red"), ("min_bumper_gap_m", "min gap m"),
        ("emergency_brakings", "brakings > decel")]
print("| scenario | run | " + " | ".join(k[1] for k in keys) + " |")
print("|---|---|" + "---|" * len(keys))
for name in names:
    for mode in ("learned", "sumo"):
        s = json.loads((out / "out" / f"{name}.{mode}" / "summary.json").read_text())
        vals = [f"{s[k]:.2f}" if isinstance(s[k], float) else str(s[k]) for k, _ in keys]
        print(f"| {name} | {mode} | " + " | ".join(vals) + " |")
X
}
if [ -n "$MERGE" ]; then table; exit; fi
if [ -n "$LIST" ]; then
    i=0
    for name in $NAMES; do for mode in learned sumo; do echo "$i $name $mode"; i=$((i + 1)); done; done
    echo "$i units (one unit per index: --of $i, the Job's completions)"
    exit 0
fi
mkdir -p "$OUT"

types() {
    cat > "$1/types.add.xml" <<'X'
<additional>
  <vType id="car" length="4.3" minGap="2.5" accel="2.9" decel="7.5" emergencyDecel="9" sigma="0.5" speedFactor="1.1" speedDev="0.1" maxSpeed="55"><param key="platoon.driven" value="true"/></vType>
  <vType id="idmcar" carFollowModel="IDM" length="4.8" minGap="2.0" accel="1.5" decel="3.0" tau="1.2" maxSpeed="40"><param key="platoon.driven" value="true"/></vType>
  <vType id="truck" vClass="truck" length="16.5" minGap="3.0" accel="0.8" decel="3.5" maxSpeed="25" speedFactor="0.95" speedDev="0.05"><param key="platoon.driven" value="true"/></vType>
  <vType id="bus" vClass="bus" length="12" minGap="3" accel="1.2" decel="4" maxSpeed="20"><param key="platoon.driven" value="true"/></vType>
  <vTypeDistribution id="mix" vTypes="car idmcar truck bus" probabilities="0.55 0.25 0.15 0.05"/>
</additional>
X
}

config() {  # dir routes step end
    cat > "$1/run.sumocfg" <<X
<configuration>
  <input><net-file value="net.net.xml"/><route-files value="$2"/><additional-files value="types.add.xml"/></input>
  <time><begin value="0"/><end value="$4"/><step-length value="$3"/></time>
  <processing><collision.check-junctions value="true"/><time-to-teleport value="300"/></processing>
</configuration>
X
}

generated() {  # name step end period netgenerate-args...
    local name=$1 step=$2 end=$3 period=$4; shift 4
    local d="$GEN/$name"
    mine "$name" || return 0
    rm -rf "$d"; mkdir -p "$d"
    netgenerate "$@" --no-turnarounds -o "$d/net.net.xml" --no-warnings >/dev/null
    types "$d"
    $PY "$TOOLS/randomTrips.py" -n "$d/net.net.xml" -o "$d/trips.xml" -p "$period" -e $((end - 100)) \
        --seed 11 --fringe-factor 5 --additional-file "$d/types.add.xml" \
        --trip-attributes 'type="mix" departLane="best" departSpeed="max"' >/dev/null 2>&1
    config "$d" trips.xml "$step" "$end"
}

generated spider_tls 0.2 500 1.5 --spider --spider.arm-number 5 --spider.circle-number 3 \
    --spider.space-radius 120 --default.lanenumber 2 --default-junction-type traffic_light
generated rand_prio 1.0 600 1.0 --rand --rand.iterations 60 --seed 5 --default.lanenumber 1 \
    --default.speed 16.67 --default-junction-type priority
generated grid_rbl 0.1 300 1.5 --grid --grid.number 3 --grid.length 200 --default.lanenumber 1 \
    --default-junction-type right_before_left --default.speed 13.9
generated grid3_tls 0.25 600 0.8 --grid --grid.number 5 --grid.length 250 --default.lanenumber 3 \
    --default-junction-type traffic_light

# A 3-lane freeway narrowing to 2 lanes at 1500 m, an 80 km/h zone from 2500 m; 3600 veh/h.
if mine freeway_drop; then
d="$GEN/freeway_drop"; rm -rf "$d"; mkdir -p "$d"
cat > "$d/n.nod.xml" <<'X'
<nodes><node id="a" x="0" y="0"/><node id="b" x="1500" y="0"/><node id="c" x="2500" y="0"/><node id="e" x="3500" y="0"/></nodes>
X
cat > "$d/n.edg.xml" <<'X'
<edges><edge id="ab" from="a" to="b" numLanes="3" speed="33.3"/><edge id="bc" from="b" to="c" numLanes="2" speed="33.3"/><edge id="ce" from="c" to="e" numLanes="2" speed="22.2"/></edges>
X
(cd "$d" && netconvert -n n.nod.xml -e n.edg.xml -o net.net.xml --no-warnings >/dev/null)
types "$d"
cat > "$d/r.rou.xml" <<'X'
<routes><route id="r" edges="ab bc ce"/><flow id="f" type="mix" route="r" begin="0" end="500" vehsPerHour="3600" departLane="random" departSpeed="max"/></routes>
X
config "$d" r.rou.xml 0.3 600
fi

learned=(--spawn-server "${PLATOON_SWEEP_MODEL:-drop-in-bounded}")   # the model of the learned runs
if [ -n "${PLATOON_SERVER:-}" ]; then
    learned=(--server "$PLATOON_SERVER")    # the bridge reads $PLATOON_TOKEN itself
fi
i=-1 ran=""
for name in $NAMES; do
    for mode in learned sumo; do
        i=$((i + 1)); [ -n "$OF" ] && ((i % OF != INDEX)) && continue
        extra=("${learned[@]}"); [ "$mode" = sumo ] && extra=(--sumo-only)
        echo "sweep: $name ($mode)"
        $PY -m platoon_bridge scenario --config "$GEN/$name/run.sumocfg" "${extra[@]}" \
            --out "$OUT/out/$name.$mode" > "$OUT/out.$name.$mode.log" 2>&1 \
            || { echo "sweep: $name ($mode) failed, see $OUT/out.$name.$mode.log"; exit 1; }
        ran+="${ran:+, }$i $name.$mode"
    done
done
if [ -n "$OF" ]; then
    echo "sweep: shard $INDEX of $OF ran ${ran:-no unit} (of the units 0..$i; into $OUT/out, --merge prints the table)"
    exit 0
fi

table

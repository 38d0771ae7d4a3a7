"""``null``: the bridge's null test. SUMO's own IDM served as the model (``sumo-idm``: each
vehicle's vType parameters, allowed speed and SUMO's sub-steps), at full weight, driving every
vType of a network whose vTypes are all on IDM — through the bridge it must give the traffic SUMO
alone gives. Judged by SUMO's own ``statistic-output`` and ``tripinfo-output``: SUMO alone over
``--seeds`` seeds (its own spread) against the bridge with the first seed, side by side, for any
``.sumocfg``.

Every vType is switched to IDM with SUMO's ``--default.carfollowmodel IDM`` (vTypes that name
another model explicitly are reported, and the test is then not a null test for them). A measure
passes when the bridge's value is within SUMO alone's spread (max − min over the seeds) or 3 %
of its mean, whichever is larger, of SUMO alone's mean; route length and depart delay are shown,
not judged.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

from . import scenario
from .errors import EXIT_OK, EXIT_REGRESSION
from .output import write_atomically

# (label, statistic-output element, attribute): every measure SUMO 1.15 writes there.
STATISTICS = (
    ("inserted", "vehicles", "inserted"),
    ("still running at the end", "vehicles", "running"),
    ("waiting to be inserted at the end", "vehicles", "waiting"),
    ("trips (arrived)", "vehicleTripStatistics", "count"),
    ("mean route length m", "vehicleTripStatistics", "routeLength"),
    ("mean trip speed m/s", "vehicleTripStatistics", "speed"),
    ("mean trip duration s", "vehicleTripStatistics", "duration"),
    ("mean time loss s", "vehicleTripStatistics", "timeLoss"),
    ("mean waiting time s", "vehicleTripStatistics", "waitingTime"),
    ("mean depart delay s", "vehicleTripStatistics", "departDelay"),
    ("collisions", "safety", "collisions"),
    ("emergency stops", "safety", "emergencyStops"),
    ("teleports", "teleports", "total"),
    ("teleports: jam", "teleports", "jam"),
    ("teleports: yield", "teleports", "yield"),
    ("teleports: wrong lane", "teleports", "wrongLane"),
)
# The null test's measures, of those.
MEASURES = tuple(m for m in STATISTICS if m[0] in (
    "inserted", "trips (arrived)", "mean trip speed m/s", "mean trip duration s",
    "mean time loss s", "mean waiting time s", "collisions", "teleports"))
REL_TOL = 0.03
# Shown beside the judged measures, not judged: the routes driven and the insertion delay (a
# fraction of a second, where 3 % is a few milliseconds).
INFORMATIVE = ("tripinfo rows", "mean route length m", "mean depart delay s")


def read_statistics(path: Path, measures=MEASURES) -> dict[str, float]:
    """``measures`` ((label, element, attribute) triples) of one ``statistic-output`` file (0
    where SUMO wrote none)."""
    root = ET.parse(path).getroot()
    out = {}
    for label, el, attr in measures:
        e = root.find(el)
        out[label] = float(e.get(attr)) if e is not None and e.get(attr) is not None else 0.0
    return out


def read_tripinfo(path: Path) -> dict[str, float]:
    """Mean route length and departure delay from tripinfo-output (every arrived vehicle)."""
    n, length, delay = 0, 0.0, 0.0
    for _, el in ET.iterparse(path):
        if el.tag == "tripinfo":
            n += 1
            length += float(el.get("routeLength", 0.0))
            delay += float(el.get("departDelay", 0.0))
            el.clear()
    return {"tripinfo rows": float(n), "mean route length m": length / n if n else 0.0,
            "mean depart delay s": delay / n if n else 0.0}


def _outputs(out: Path, tag: str) -> tuple[list[str], Path, Path]:
    stat, trip = out / f"{tag}.statistics.xml", out / f"{tag}.tripinfo.xml"
    return (["--default.carfollowmodel", "IDM", "--statistic-output", str(stat),
             "--tripinfo-output", str(trip)], stat, trip)


def verdict(alone: list[dict], bridge: dict) -> list[dict]:
    """Per measure: SUMO alone's mean, min, max; the bridge's value; the tolerance; passed."""
    rows = []
    for k in alone[0]:
        vals = [a[k] for a in alone]
        mean = sum(vals) / len(vals)
        tol = max(max(vals) - min(vals), REL_TOL * abs(mean))
        b = bridge[k]
        rows.append({"measure": k, "alone_mean": mean, "alone_min": min(vals),
                     "alone_max": max(vals), "bridge": b, "tolerance": tol,
                     "judged": k not in INFORMATIVE,
                     "passed": k in INFORMATIVE or abs(b - mean) <= tol + 1e-9})
    return rows


def run(a, open_session) -> int:
    cfg = scenario.resolve_config(a.config)
    a.out.mkdir(parents=True, exist_ok=True)
    alone = []
    for seed in range(a.seed, a.seed + a.seeds):
        args, stat, trip = _outputs(a.out, f"alone-{seed}")
        print(f"null: SUMO alone, seed {seed} …", flush=True)
        scenario.run(cfg, None, [], a.end, seed=seed, record=False, sumo_args=args)
        alone.append({**read_statistics(stat), **read_tripinfo(trip)})
    args, stat, trip = _outputs(a.out, "bridge")
    print(f"null: through the bridge, seed {a.seed} …", flush=True)
    with open_session(a, f"platoon_bridge null {cfg.name}", scenario.step_length(cfg),
                      drop_in=True) as sess:
        if sess.model.kind != "sumo-idm":
            print(f"null: warning: the server serves {sess.model.name} ({sess.model.kind}), "
                  "not sumo-idm: this is not a null test", flush=True)
        res = scenario.run(cfg, sess, ["*"], a.end, seed=a.seed, record=False,
                           sumo_args=args, twin=a.twin, log=lambda m: None)
    bridge = {**read_statistics(stat), **read_tripinfo(trip)}
    s = scenario.summary(res)
    rows = verdict(alone, bridge)
    head = (f"Null test of {cfg.name}: SUMO's own IDM alone ({a.seeds} seeds "
            f"from {a.seed}) and served through the bridge (seed {a.seed}, model "
            f"{s['model']}); tolerance = max(SUMO's spread, {REL_TOL:.0%} of its mean). Wall "
            f"time through the bridge {res.wall_s:.1f} s.\n\n"
            "| measure | SUMO alone mean | min | max | through the bridge | tolerance | |\n"
            "|---|---|---|---|---|---|---|\n")
    md = head + "\n".join(
        f"| {r['measure']} | {r['alone_mean']:.2f} | {r['alone_min']:.2f} | {r['alone_max']:.2f} "
        f"| {r['bridge']:.2f} | {r['tolerance']:.2f} | "
        f"{('ok' if r['passed'] else 'OFF') if r['judged'] else '(shown)'} |"
        for r in rows) + "\n"
    write_atomically(a.out / "null.md", lambda f: f.write(md))
    write_atomically(a.out / "null.json", lambda f: f.write(json.dumps(
        {"config": str(cfg), "seeds": a.seeds, "rows": rows,
         "bridge_summary": s}, indent=2) + "\n"))
    print(md)
    print(f"  {scenario.shares_line(s)}")
    failed = [r["measure"] for r in rows if not r["passed"]]
    if failed:
        print(f"platoon_bridge null: OFF: {', '.join(failed)}", flush=True)
    return EXIT_REGRESSION if failed else EXIT_OK

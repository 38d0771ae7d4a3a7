"""``compare``: a served model against SUMO alone, the way a traffic engineer judges it — SUMO's
own ``statistic-output`` and ``tripinfo-output``, side by side, over the same seeds, for any
``.sumocfg``.

SUMO alone is the ``sumo`` program itself on the unchanged configuration (no bridge, no libsumo:
what a user runs without this project), once per seed; the served model drives the chosen vTypes
through the bridge (``scenario``'s design: SUMO keeps its rules) with the same seeds. Each measure
is shown as the mean over the seeds with its range, and the model's mean difference in % of SUMO
alone's mean; *within* says whether that difference is inside SUMO alone's own spread over the
seeds (max − min) or 3 % of its mean, whichever is larger — the null test's tolerance
(:mod:`platoon_bridge.nulltest`), here shown, not enforced: a learned model is not expected to
be SUMO's model. The trip measures are repeated per driven vType (mixed traffic: the learned cars
among trucks on SUMO's model), and the wall time of either run is shown beside them.
"""

from __future__ import annotations

import json
import subprocess
import time
import xml.etree.ElementTree as ET
from pathlib import Path

from . import scenario
from .errors import EXIT_OK, SumoError, UsageError
from .nulltest import REL_TOL, STATISTICS, read_statistics
from .output import write_atomically
from .sim import NEUTRAL_FLAGS, sumo_binary
from .sumo_rules import driven_vtypes_arg

# Per vType, from tripinfo-output (arrived vehicles).
TRIP_MEASURES = ("trips", "mean trip speed m/s", "mean time loss s", "mean waiting time s")


def read_trips_by_vtype(path: Path) -> dict[str, dict[str, float]]:
    """Per vType of the arrived vehicles of one ``tripinfo-output`` file: trips, mean trip speed
    (route length over duration, per trip, averaged as SUMO's statistic-output does), mean time
    loss and waiting time."""
    acc: dict[str, list[float]] = {}
    for _, el in ET.iterparse(path):
        if el.tag == "tripinfo":
            a = acc.setdefault(el.get("vType", "?"), [0.0, 0.0, 0.0, 0.0])
            duration = float(el.get("duration", 0.0))
            a[0] += 1
            a[1] += float(el.get("routeLength", 0.0)) / duration if duration > 0 else 0.0
            a[2] += float(el.get("timeLoss", 0.0))
            a[3] += float(el.get("waitingTime", 0.0))
            el.clear()
    return {t: dict(zip(TRIP_MEASURES, (a[0], a[1] / a[0], a[2] / a[0], a[3] / a[0])))
            for t, a in sorted(acc.items())}


def _outputs(out: Path, tag: str) -> tuple[list[str], Path, Path]:
    stat, trip = out / f"{tag}.statistics.xml", out / f"{tag}.tripinfo.xml"
    return ["--statistic-output", str(stat), "--tripinfo-output", str(trip)], stat, trip


def sumo_alone(cfg: Path, seed: int, end: float, out: Path) -> tuple[Path, Path, float]:
    """Runs the ``sumo`` program on ``cfg`` (seed, end, the two outputs; nothing else changed).
    Returns the two output files and the wall time in seconds."""
    args, stat, trip = _outputs(out, f"alone-{seed}")
    cmd = [sumo_binary("sumo"), "-c", str(cfg), "--seed", str(seed), "--end", repr(end),
           *NEUTRAL_FLAGS, *args]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise SumoError(f"sumo alone on {cfg.name} (seed {seed}) failed: "
                        f"{(p.stderr or p.stdout).strip()[-2000:]}")
    return stat, trip, wall


def side_by_side(alone: list[dict], model: list[dict]) -> list[dict]:
    """Per measure: SUMO alone's and the model's mean, min and max over the seeds, the model's
    difference in % of SUMO alone's mean, the tolerance (max(SUMO's spread, REL_TOL of its
    mean)) and whether the difference is within it."""
    rows = []
    for k in alone[0]:
        a = [r[k] for r in alone]
        m = [r[k] for r in model]
        am, mm = sum(a) / len(a), sum(m) / len(m)
        tol = max(max(a) - min(a), REL_TOL * abs(am))
        rows.append({"measure": k, "alone_mean": am, "alone_min": min(a), "alone_max": max(a),
                     "model_mean": mm, "model_min": min(m), "model_max": max(m),
                     "difference_pct": 100.0 * (mm - am) / am if am else None,
                     "tolerance": tol, "within": abs(mm - am) <= tol + 1e-9})
    return rows


def _table(rows: list[dict], model_name: str) -> str:
    def cell(mean, lo, hi):
        return f"{mean:.2f}" if lo == hi else f"{mean:.2f} ({lo:.2f}–{hi:.2f})"
    out = [f"| measure | SUMO alone: mean (range) | {model_name}: mean (range) | difference | "
           "within SUMO's spread or 3 % |", "|---|---|---|---|---|"]
    for r in rows:
        d = "-" if r["difference_pct"] is None else f"{r['difference_pct']:+.1f} %"
        out.append(f"| {r['measure']} | {cell(r['alone_mean'], r['alone_min'], r['alone_max'])} "
                   f"| {cell(r['model_mean'], r['model_min'], r['model_max'])} | {d} | "
                   f"{'yes' if r['within'] else 'no'} |")
    return "\n".join(out) + "\n"


def _by_vtype(alone: list[dict], model: list[dict], vtypes: list[str]) -> dict[str, list[dict]]:
    """:func:`side_by_side` of the trip measures of each driven vType that arrived in every run
    of both."""
    out = {}
    for t in vtypes:
        if all(t in r for r in alone) and all(t in r for r in model):
            out[t] = side_by_side([r[t] for r in alone], [r[t] for r in model])
    return out


def run(a, open_session) -> int:
    cfg = scenario.resolve_config(a.config)
    if a.seeds < 1:
        raise UsageError(f"--seeds {a.seeds}: at least one seed")
    a.out.mkdir(parents=True, exist_ok=True)
    end = scenario.run_end(cfg, a.end)
    vtypes = driven_vtypes_arg(cfg, a.vtypes)
    seeds = list(range(a.seed, a.seed + a.seeds))
    alone, alone_types, alone_wall = [], [], []
    for seed in seeds:
        print(f"compare: SUMO alone, seed {seed} …", flush=True)
        stat, trip, wall = sumo_alone(cfg, seed, end, a.out)
        alone.append(read_statistics(stat, STATISTICS))
        alone_types.append(read_trips_by_vtype(trip))
        alone_wall.append(wall)
    model, model_types, model_wall, summaries = [], [], [], []
    with open_session(a, f"platoon_bridge compare {cfg.name}", scenario.step_length(cfg),
                      drop_in=True) as sess:
        name = sess.model.name
        for seed in seeds:
            print(f"compare: {name} through the bridge, seed {seed} …", flush=True)
            args, stat, trip = _outputs(a.out, f"model-{seed}")
            t0 = time.perf_counter()
            res = scenario.run(cfg, sess, vtypes, end, seed=seed, record=False, sumo_args=args,
                               twin=a.twin, use_traci=a.traci, log=lambda m: None)
            model_wall.append(time.perf_counter() - t0)
            if res.driven_vehicles == 0:
                raise UsageError(
                    f"{cfg.name}: the server drove no vehicle (driven vTypes: "
                    f"{', '.join(res.driven_types) or 'none'}; mark a vType with <param "
                    f"key=\"platoon.driven\" value=\"true\"/>, or pass --vtypes A,B or '*')")
            model.append(read_statistics(stat, STATISTICS))
            model_types.append(read_trips_by_vtype(trip))
            summaries.append(scenario.summary(res))
    # The driven vTypes that had vehicles (SUMO's built-in default types are always defined).
    driven = sorted(set().union(*(s["shares_by_vtype"] for s in summaries)))
    rows = side_by_side(alone, model)
    per_type = _by_vtype(alone_types, model_types, driven)
    wall_a, wall_m = sum(alone_wall) / len(seeds), sum(model_wall) / len(seeds)
    md = (f"{cfg.name}: {name} driving {', '.join(driven)} through the bridge against SUMO "
          f"alone (the `sumo` program, the vTypes' own models), seeds {seeds[0]}–{seeds[-1]}, "
          f"{end:g} s; SUMO's statistic-output. *within*: the difference is inside SUMO alone's "
          f"spread over these seeds or {REL_TOL:.0%} of its mean, whichever is larger.\n\n"
          + _table(rows, name))
    for t, r in per_type.items():
        md += f"\nvType `{t}` (tripinfo-output, arrived vehicles):\n\n" + _table(r, name)
    md += (f"\nWall time per run: SUMO alone {wall_a:.1f} s, through the bridge {wall_m:.1f} s "
           f"({wall_m / wall_a:.1f}×; one run each per seed, this machine).\n")
    for seed, s in zip(seeds, summaries):
        md += f"\nSeed {seed}: {scenario.shares_line(s)}.\n"
    write_atomically(a.out / "compare.md", lambda f: f.write(md))
    write_atomically(a.out / "compare.json", lambda f: f.write(json.dumps(
        {"config": str(cfg), "model": name, "driven_vtypes": driven, "seeds": seeds,
         "end_s": end, "rows": rows, "by_vtype": per_type,
         "per_seed": {"alone": alone, "model": model},
         "wall_s": {"alone": alone_wall, "model": model_wall},
         "model_summaries": summaries}, indent=2) + "\n"))
    print(md)
    return EXIT_OK

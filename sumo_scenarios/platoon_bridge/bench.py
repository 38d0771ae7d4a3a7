"""``bench``: per-step wall time of ``scenario`` with N server-driven (drop-in) vehicles against
the same scenario run by SUMO alone (its own IDM, ``simulationStep`` and nothing else — what a
user compares with), measured in one run, with the breakdown of the co-simulated step: SUMO's
step, reading SUMO, the gRPC call, applying the speeds (the ratio is what to compare).

Beside them, the *floor*: the same scenario driven by the thinnest loop the two APIs allow (per
vehicle ``getSpeed``, ``getLeader``, ``getAllowedSpeed`` and ``setSpeed``, one ``Step``; none of
the bridge's checks or measurements), so that the bridge's own share is told apart from what any
Python co-simulation through libsumo and gRPC pays on this machine. (On libsumo the bridge's loop
is compiled, ``observe.cpp``: it can cost less than this Python floor.)

``--config CFG`` (:func:`run_config`) measures a user's scenario instead, whole: the ``sumo``
program, SUMO stepping alone in Python, the same with the five reads per vehicle that
``--sumo-only`` needs and nothing else, ``--sumo-only`` and the server driving, one run each.

The scenario: N cars (the paper's IDM as vType) spread over the 6 lanes of a straight road (12 km,
longer for more than 2000 cars),
all inserted at t = 0 at 20 m/s with 30 m spacing; ``--steps`` steps of ``STEP_S`` (0.5 s) after ``--warmup``.
"""

from __future__ import annotations

import subprocess
import tempfile
from pathlib import Path

import time

from . import scenario
from .sim import NEUTRAL_FLAGS, Sumo

LANES = 6
# The bench vType (the paper's IDM car; emergencyDecel SUMO's default), written by ``build`` and
# sent by the floor loop as every vehicle's limits.
_VTYPE = {"length": 4.7, "min_gap": 2.0, "accel": 1.4, "decel": 2.0, "emergency_decel": 9.0,
          "tau": 1.5}
STEP_S = 0.5  # the bench scenario's step length (the shipped model's dt: one decision per step)
COUNTED_STEPS = 20  # steps of the run whose calls into SUMO are counted
COUNTED_STEPS_CONFIG = 300  # the same, for a user's scenario (``--config``)


def build(tmp: Path, n: int, steps: int) -> Path:
    per_lane = (n + LANES - 1) // LANES
    # 12 km, or longer where the cars need more than 10 km of it at 30 m spacing (5000 cars:
    # 25 km), so that every car is inserted where it is asked to be.
    length = max(12000, per_lane * 30 + 2000)
    (tmp / "b.nod.xml").write_text(f'<nodes><node id="a" x="0" y="0"/><node id="b" x="{length}" y="0"/></nodes>')
    (tmp / "b.edg.xml").write_text(f'<edges><edge id="road" from="a" to="b" numLanes="{LANES}" speed="30"/></edges>')
    subprocess.run(["netconvert", "--no-turnarounds", "--xml-validation", "never", "-n", "b.nod.xml",
                    "-e", "b.edg.xml", "-o", "b.net.xml", "--no-warnings"], cwd=tmp, check=True,
                   capture_output=True)
    t = _VTYPE
    lines = ['<routes>',
             f'<vType id="car" length="{t["length"]}" minGap="{t["min_gap"]}" carFollowModel="IDM" '
             f'accel="{t["accel"]}" decel="{t["decel"]}" emergencyDecel="{t["emergency_decel"]}" '
             f'tau="{t["tau"]}" delta="4" stepping="{STEP_S}" speedDev="0" maxSpeed="30"/>',
             '<route id="r" edges="road"/>']
    for k in range(n):
        lane, slot = k % LANES, k // LANES
        pos = 10.0 + (per_lane - 1 - slot) * 30.0
        lines.append(f'<vehicle id="c{k}" type="car" route="r" depart="0" departLane="{lane}" '
                     f'departPos="{pos:.1f}" departSpeed="20" insertionChecks="none"/>')
    lines.append('</routes>')
    (tmp / "b.rou.xml").write_text("\n".join(lines))
    (tmp / "b.sumocfg").write_text(
        '<configuration><input><net-file value="b.net.xml"/><route-files value="b.rou.xml"/>'
        f'</input><time><end value="{(steps + 10) * STEP_S}"/><step-length value="{STEP_S}"/></time>'
        '</configuration>')
    return tmp / "b.sumocfg"


def sumo_alone(cfg: Path, steps: int, use_traci: bool) -> list[float]:
    """Per-step wall time of SUMO running ``cfg`` by itself: ``simulationStep`` only."""
    sumo = Sumo(["-c", str(cfg)], use_traci=use_traci, base_flags=NEUTRAL_FLAGS)
    out = []
    try:
        for _ in range(steps):
            t0 = time.perf_counter()
            sumo.step()
            out.append(time.perf_counter() - t0)
    finally:
        sumo.close()
    return out


def floor(cfg: Path, steps: int, session, use_traci: bool) -> list[float]:
    """Per-step wall time of the thinnest drop-in loop on ``cfg`` (see the module doc): SUMO's
    step, three getters per vehicle, one ``Step`` of ``session``, ``setSpeed`` per vehicle."""
    sumo = Sumo(["-c", str(cfg)], use_traci=use_traci, base_flags=NEUTRAL_FLAGS)
    V = sumo.t.vehicle
    num: dict[str, int] = {}
    out = []
    length, gap = _VTYPE["length"], _VTYPE["min_gap"]
    inf = float("inf")
    try:
        for _ in range(steps):
            t0 = time.perf_counter()
            sumo.step()
            ids = V.getIDList()
            for vid in ids:
                if vid not in num:
                    num[vid] = len(num) + 1
                    V.setSpeedMode(vid, 0)
            n = len(ids)
            v = [V.getSpeed(x) for x in ids]
            lead = [V.getLeader(x, scenario.LOOKAHEAD) for x in ids]
            allowed = [V.getAllowedSpeed(x) for x in ids]
            speed_of = dict(zip(ids, v))
            has = [bool(ld and ld[0]) for ld in lead]
            # (Overlaps sent as 0, as the bridge does.)
            spacing = [max(0.0, ld[1] + gap + length) if h else 0.0 for ld, h in zip(lead, has)]
            lv = [speed_of.get(ld[0], vv) if h else vv for ld, h, vv in zip(lead, has, v)]
            r = session.step([num[x] for x in ids], v, lv, spacing, [length] * n, has, drop_in={
                "allowed_speed_mps": allowed, "max_accel_mps2": [_VTYPE["accel"]] * n,
                "decel_mps2": [_VTYPE["decel"]] * n,
                "emergency_decel_mps2": [_VTYPE["emergency_decel"]] * n,
                "min_gap_m": [gap] * n, "time_headway_s": [_VTYPE["tau"]] * n,
                "leader_decel_mps2": [_VTYPE["decel"]] * n, "stop_distance_m": [inf] * n,
                "pass_distance_m": [inf] * n, "pass_time_s": [inf] * n})
            for x, vv, a in zip(ids, v, r.acceleration):
                V.setSpeed(x, max(0.0, vv + a * STEP_S))
            out.append(time.perf_counter() - t0)
    finally:
        sumo.close()
    return out


def _median(x: list[float]) -> float:
    x = sorted(x)
    return x[len(x) // 2] if x else 0.0


def run(sizes: list[int], steps: int, session_factory, use_traci: bool = False, warmup: int = 10):
    rows = []
    for n in sizes:
        with tempfile.TemporaryDirectory(prefix="platoon-bench.") as tmp:
            cfg = build(Path(tmp), n, steps + warmup)
            end = (steps + warmup) * STEP_S
            alone = sumo_alone(cfg, steps + warmup, use_traci)[warmup:]
            with session_factory() as s:
                drv = scenario.run(cfg, s, ["car"], end, use_traci=use_traci, record=False)
            with session_factory() as s:
                thin = floor(cfg, steps + warmup, s, use_traci)[warmup:]
            # A short counted run (counting costs time: kept out of the timed one).
            with session_factory() as s:
                counted = scenario.run(cfg, s, ["car"], (warmup + COUNTED_STEPS) * STEP_S,
                                       use_traci=use_traci, record=False, count_calls=True)
        d = drv.step_wall_s[warmup:]
        phases = drv.phase_s[warmup:]
        med_a, med_d, med_f = _median(alone), _median(d), _median(thin)
        rows.append({"vehicles": n, "steps": len(d), "sumo_alone_step_ms": med_a * 1e3,
                     "driven_step_ms": med_d * 1e3, "ratio": med_d / med_a if med_a else None,
                     "floor_step_ms": med_f * 1e3,
                     "floor_ratio": med_f / med_a if med_a else None,
                     "sumo_step_ms": _median([p[0] for p in phases]) * 1e3,
                     "read_ms": _median([p[1] for p in phases]) * 1e3,
                     "grpc_ms": _median([p[2] for p in phases]) * 1e3,
                     "apply_ms": _median([p[3] for p in phases]) * 1e3,
                     "sumo_calls_per_vehicle_step": (counted.sumo_calls / counted.vehicle_steps
                                                     if counted.vehicle_steps else None),
                     "collisions": len(drv.collisions), "backend": drv.backend})
    return rows


def libsumo_alone(cfg: Path, end: float, seed: int, use_traci: bool,
                  read: bool = False) -> tuple[float, float]:
    """SUMO running ``cfg`` in this process through the bridge's API (libsumo, or TraCI), with
    nothing but ``simulationStep`` until ``end`` or the last vehicle left: (wall s with the
    network's loading, wall s of the steps). With ``read``, each step also reads every vehicle
    the way ``scenario --sumo-only`` must for its measures (speed, leader, allowed speed, lane,
    lane position) and does nothing with it: the floor of any per-vehicle observer. The module
    is imported first: loading the library is a cost of the process, not of a run."""
    import importlib
    importlib.import_module("traci" if use_traci else "libsumo")
    t0 = time.perf_counter()
    sumo = Sumo(["-c", str(cfg), "--seed", str(seed), "--end", repr(end)], use_traci=use_traci,
                base_flags=NEUTRAL_FLAGS)
    steps = 0.0
    try:
        S, V = sumo.t.simulation, sumo.t.vehicle
        while S.getMinExpectedNumber() > 0 and S.getTime() < end - 1e-9:
            t1 = time.perf_counter()
            sumo.step()
            steps += time.perf_counter() - t1
            if read:
                for vid in V.getIDList():
                    (V.getSpeed(vid), V.getLeader(vid, scenario.LOOKAHEAD),
                     V.getAllowedSpeed(vid), V.getLaneID(vid), V.getLanePosition(vid))
    finally:
        sumo.close()
    return time.perf_counter() - t0, steps


def _config_once(cfg: Path, end: float, vtypes: list[str], seed: int, session_factory,
                 use_traci: bool) -> list[dict]:
    """One round of :func:`run_config`'s five ways."""
    from . import compare
    rows = []
    with tempfile.TemporaryDirectory(prefix="platoon-bench.") as tmp:
        _, _, wall = compare.sumo_alone(cfg, seed, end, Path(tmp))
    rows.append({"run": "sumo program alone", "wall_s": wall})
    wall, steps = libsumo_alone(cfg, end, seed, use_traci)
    rows.append({"run": "SUMO alone in Python (simulationStep only)", "wall_s": wall,
                 "sumo_step_s": steps})
    wall, steps = libsumo_alone(cfg, end, seed, use_traci, read=True)
    rows.append({"run": "the same + 5 getters per vehicle (reads only)", "wall_s": wall,
                 "sumo_step_s": steps, "read_s": wall - steps})
    for name, factory in (("scenario --sumo-only", None),
                          ("scenario, server driving", session_factory)):
        t0 = time.perf_counter()
        if factory is None:
            res = scenario.run(cfg, None, vtypes, end, use_traci=use_traci, seed=seed,
                               record=False, log=lambda m: None)
        else:
            with factory() as s:
                t0 = time.perf_counter()   # the server's start is not the run's
                res = scenario.run(cfg, s, vtypes, end, use_traci=use_traci, seed=seed,
                                   record=False, log=lambda m: None)
        wall = time.perf_counter() - t0
        ph = [sum(p[i] for p in res.phase_s) for i in range(4)]
        rows.append({"run": name, "wall_s": wall, "sumo_step_s": ph[0], "read_s": ph[1],
                     "grpc_s": ph[2], "apply_s": ph[3], "vehicle_steps": res.vehicle_steps,
                     "driven_vehicle_steps": res.driven_vehicle_steps,
                     "departed": res.departed, "backend": res.backend,
                     "observer": res.observer})
    return rows


def run_config(cfg: Path, end: float, vtypes: list[str], seed: int, session_factory,
               use_traci: bool = False, repeat: int = 1) -> list[dict]:
    """A user's scenario, five ways, each with the same seed: the ``sumo`` program alone, SUMO
    in this process stepping alone (and with the reads ``--sumo-only`` needs, see
    :func:`libsumo_alone`), ``scenario --sumo-only`` and ``scenario`` with the server driving
    ``vtypes``. Per way: the wall time with the network's loading (what a user waits for) and,
    for the two bridge runs, its split into SUMO's steps, reading SUMO and the bridge's own
    work, the gRPC call and applying the speeds. ``repeat`` rounds of the five, one after the
    other (so that a slow phase of a shared machine falls on every way alike): each way's row is
    its round of median wall time (for an even count the upper middle one), each ratio that of
    those wall times; every round's wall time is kept too."""
    rounds = [_config_once(cfg, end, vtypes, seed, session_factory, use_traci)
              for _ in range(max(1, repeat))]
    rows = []
    for k in range(len(rounds[0])):
        # The round of median wall time, whole: its split adds up to its wall time.
        by_wall = sorted((r[k] for r in rounds), key=lambda row: row["wall_s"])
        row = dict(by_wall[len(by_wall) // 2])
        row["rounds"] = len(rounds)
        row["wall_s_rounds"] = [r[k]["wall_s"] for r in rounds]
        rows.append(row)
    base, inproc = rows[0]["wall_s"], rows[1]["wall_s"]
    for r in rows:
        r["x_sumo_program"] = r["wall_s"] / base if base else None
        r["x_sumo_in_python"] = r["wall_s"] / inproc if inproc else None
    # Python calls into SUMO per vehicle-step of the two bridge runs, each counted in a short
    # run of its own (counting costs time: kept out of the timed ones). The compiled observer's
    # calls are C++ calls, not Python's: a --sumo-only run it measures makes a few per step.
    short = min(end, COUNTED_STEPS_CONFIG * scenario.step_length(cfg))
    for row, factory in ((rows[3], None), (rows[-1], session_factory)):
        if factory is None:
            counted = scenario.run(cfg, None, vtypes, short, use_traci=use_traci, seed=seed,
                                   record=False, log=lambda m: None, count_calls=True)
        else:
            with factory() as s:
                counted = scenario.run(cfg, s, vtypes, short, use_traci=use_traci, seed=seed,
                                       record=False, log=lambda m: None, count_calls=True)
        row["sumo_calls_per_vehicle_step"] = (counted.sumo_calls / counted.vehicle_steps
                                              if counted.vehicle_steps else None)
    return rows

"""``replay``: recorded platoons in SUMO, leader prescribed, followers driven by the server.

Every evaluation window is replayed twice in the same simulation, on two parallel unconnected
6-lane roads of ``networks/i80.net.xml`` (lane index 4 = NGSIM lane 2):

- on ``hw`` the followers are driven by the server: each step the bridge reads every follower's
  speed and the state of the vehicle ahead, sends them as one batched ``Step``, and applies
  ``setSpeed(max(0, v + a·dt))`` with speed mode 0 and lane changes off (FACTS.md's exact recipe);
- on ``hw_idm`` the followers are left to SUMO's own IDM with the paper's parameters
  (a 1.4, b 2.0, v0 30 = lane speed, s0 = minGap 2, T = tau 1.5, delta 4, ``stepping`` = step
  length, ``speedDev`` 0): the simulator-native baseline.

On both roads the leader is prescribed exactly: after each ``simulationStep`` it is moved to the
recorded position with ``moveTo`` and given the recorded speed with ``setPreviousSpeed``; before
the step it gets ``setSpeed(v[k+1])`` so that the position SUMO's collision check sees is already
the recorded one (speeds are backward differences, so x[k] + v[k+1]·dt = x[k+1]).

Vehicles are inserted from a generated route file with ``insertionChecks="none"`` (recorded
NGSIM gaps are often tighter than SUMO's insertion rules allow) at their recorded initial
position and speed. Windows run one after another; positions are shifted per window by a
constant (reported back in the original frame).

Spacing that would be negative (a follower overlapping the vehicle ahead, which the server
refuses) is sent as 0 and counted as an overlap for that window.
"""

from __future__ import annotations

import json
import math
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from .client import IdMap, Session
from .controller import ServerDriver
from .data import Window
from .errors import SumoError
from .output import write_atomically
from .resources import shipped
from .sim import Sumo

NETWORK = shipped("networks") / "i80.net.xml"
LANE_INDEX = 4  # NGSIM lane 2 on a 6-lane edge (lane 1 = leftmost = index 5)
START_POS = 30.0  # where the last follower starts, m
IDM = dict(accel=1.4, decel=2.0, tau=1.5, minGap=2.0, delta=4)


@dataclass
class WindowRun:
    """What one window produced: positions/speeds ``[vehicle][sample]`` in the data's frame."""

    window: Window
    offset: float
    x: list[list[float]] = field(default_factory=list)
    v: list[list[float]] = field(default_factory=list)
    x_idm: list[list[float]] = field(default_factory=list)
    v_idm: list[list[float]] = field(default_factory=list)
    overlaps: int = 0
    collisions: int = 0
    driven_by_sumo: bool = False  # the server was lost and SUMO's IDM took over


@dataclass
class ReplayResult:
    runs: list[WindowRun]
    model: dict
    backend: str
    sumo_version: str
    wall_s: float
    steps: int
    server_calls: int
    server_s: float
    server_lost: dict | None = None


def _vtype_id(length: float) -> str:
    return "p" + repr(float(length)).replace(".", "_").replace("-", "m")


def write_routes(path: Path, windows: list[Window], period: float, idm: bool) -> dict:
    """The route file; returns {sumo id: (window index, vehicle index, copy)}."""
    lengths = sorted({w.length(i) for w in windows for i in range(w.vehicles)})
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', "<routes>"]
    for L in lengths:
        lines.append(
            f'    <vType id="{_vtype_id(L)}" length="{L!r}" carFollowModel="IDM" '
            f'accel="{IDM["accel"]}" decel="{IDM["decel"]}" tau="{IDM["tau"]}" '
            f'minGap="{IDM["minGap"]}" delta="{IDM["delta"]}" stepping="{{dt}}" speedFactor="1" '
            f'speedDev="0" maxSpeed="60" sigma="0"/>')
    lines.append('    <route id="r_hw" edges="hw"/>')
    lines.append('    <route id="r_idm" edges="hw_idm"/>')
    ids = {}
    for j, w in enumerate(windows):
        off = math.floor(w.x[-1][0]) - START_POS
        for copy, route in (("s", "r_hw"), ("i", "r_idm")) if idm else (("s", "r_hw"),):
            for i in range(w.vehicles):
                vid = f"w{j}.{i + 1}{'' if copy == 's' else '.idm'}"
                ids[vid] = (j, i, copy)
                lines.append(
                    f'    <vehicle id="{vid}" type="{_vtype_id(w.length(i))}" route="{route}" '
                    f'depart="{j * period!r}" departLane="{LANE_INDEX}" '
                    f'departPos="{w.x[i][0] - off!r}" departSpeed="{w.v[i][0]!r}" '
                    f'insertionChecks="none"/>')
    lines.append("</routes>")
    path.write_text("\n".join(lines).replace("{dt}", repr(windows[0].dt)) + "\n")
    return ids


def replay(windows: list[Window], session: Session | None, use_traci: bool = False,
           idm: bool = True, on_server_loss: str = "fail", log=print) -> ReplayResult:
    """Replays ``windows`` (all of one dt and shape). ``session=None`` drives the followers
    with SUMO's IDM on both roads (used when the server was lost before the start)."""
    if not windows:
        raise ValueError("no windows to replay")
    dt = windows[0].dt
    n_samp = windows[0].samples
    period = dt * (n_samp + 1)
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="platoon-replay.") as tmp:
        rou = Path(tmp) / "replay.rou.xml"
        ids = write_routes(rou, windows, period, idm)
        args = ["-n", str(NETWORK), "-r", str(rou), "--step-length", repr(dt),
                "--end", repr(period * (len(windows) + 1)), "--seed", "42"]
        sumo = Sumo(args, use_traci=use_traci)
        try:
            return _run(sumo, windows, ids, session, dt, n_samp, idm, on_server_loss, log, t_start)
        finally:
            sumo.close()


def _run(sumo: Sumo, windows, ids, session, dt, n_samp, idm, on_server_loss, log, t_start):
    V, S = sumo.t.vehicle, sumo.t.simulation
    runs = [WindowRun(w, math.floor(w.x[-1][0]) - START_POS) for w in windows]
    arrived = {j: 0 for j in range(len(windows))}
    per_window = windows[0].vehicles * (2 if idm else 1)
    active: dict[int, int] = {}  # window -> current sample k
    done = 0
    idmap = IdMap()
    removed: set[str] = set()
    ended: list[int] = []
    driver = ServerDriver(sumo, session, dt, on_server_loss, log,
                          "SUMO's IDM drives these and all later followers")
    steps = 0
    lane = {"s": f"hw_{LANE_INDEX}", "i": f"hw_idm_{LANE_INDEX}"}
    while done < len(windows):
        sumo.step()
        steps += 1
        with sumo.guard("reading the simulation"):
            for vid in S.getDepartedIDList():
                j, i, copy = ids[vid]
                if i > 0 and copy == "s" and driver.driving:
                    V.setSpeedMode(vid, 0)
                V.setLaneChangeMode(vid, 0)
                if i == 0:
                    V.setSpeedMode(vid, 0)
                arrived[j] += 1
                if arrived[j] == per_window:
                    active[j] = 0
            collisions = S.getCollidingVehiclesIDList()
            for vid in S.getArrivedIDList():
                if vid in ids and vid not in removed:
                    raise SumoError(f"replayed vehicle {vid} left the network before its window "
                                    "ended (the network is too short for this data)")
        req_ids, req_names, req_v, req_lv, req_s, req_ll = [], [], [], [], [], []
        finished = []
        for j, k in sorted(active.items()):
            w, r = windows[j], runs[j]
            for c in set(collisions):
                if c in ids and ids[c][0] == j:
                    r.collisions += 1
            copies = ("s", "i") if idm else ("s",)
            with sumo.guard(f"window {w.id} sample {k}"):
                for copy in copies:
                    lid = f"w{j}.1" + ("" if copy == "s" else ".idm")
                    if k >= 1:
                        V.moveTo(lid, lane[copy], w.x[0][k] - r.offset)
                        V.setPreviousSpeed(lid, w.v[0][k])
                    xs = r.x if copy == "s" else r.x_idm
                    vs = r.v if copy == "s" else r.v_idm
                    if k == 0:
                        xs.extend([] for _ in range(w.vehicles))
                        vs.extend([] for _ in range(w.vehicles))
                    for i in range(w.vehicles):
                        vid = f"w{j}.{i + 1}" + ("" if copy == "s" else ".idm")
                        xs[i].append(V.getLanePosition(vid) + r.offset)
                        vs[i].append(V.getSpeed(vid))
                if k == n_samp - 1:
                    for copy in copies:
                        for i in range(w.vehicles):
                            vid = f"w{j}.{i + 1}" + ("" if copy == "s" else ".idm")
                            removed.add(vid)
                            V.remove(vid)
                            if copy == "s" and i > 0:
                                n = idmap.end(vid)
                                if n is not None:
                                    ended.append(n)
                    finished.append(j)
                    continue
                for copy in copies:
                    lid = f"w{j}.1" + ("" if copy == "s" else ".idm")
                    V.setSpeed(lid, max(0.0, w.v[0][k + 1]))
            if not driver.driving:
                r.driven_by_sumo = True
                continue
            for i in range(1, w.vehicles):
                vid = f"w{j}.{i + 1}"
                spacing = (r.x[i - 1][k] - r.offset) - (r.x[i][k] - r.offset)
                if spacing < 0.0:
                    r.overlaps += 1
                    spacing = 0.0
                req_ids.append(idmap.get(vid))
                req_names.append(vid)
                req_v.append(r.v[i][k])
                req_lv.append(r.v[i - 1][k])
                req_s.append(spacing)
                req_ll.append(w.length(i - 1))
        for j in list(active):
            active[j] += 1
        for j in finished:
            del active[j]
            done += 1
        if not driver.driving or not (req_ids or ended):
            continue
        if driver.drive(req_names, req_ids, req_v, req_lv, req_s, req_ll, ended=ended):
            ended = []
        else:
            for j in active:
                runs[j].driven_by_sumo = True
    wall = time.perf_counter() - t_start
    model = {}
    if session is not None:
        m = session.model
        model = {"name": m.name, "content_hash": m.content_hash, "kind": m.kind, "dt_s": m.dt_s}
    return ReplayResult(runs, model, sumo.backend, sumo.version, wall, steps,
                        session.calls if session else 0, session.call_s if session else 0.0,
                        driver.lost)



def _write_trajectories(f, result: ReplayResult) -> None:
    """trajectories.csv: one row per window, vehicle and sample (recorded, server-driven in
    SUMO, SUMO's IDM) and the window's artefact flags; ``platoon score`` reads it."""
    f.write("window,position_in_platoon,vehicle_id,t_s,x_recorded_m,x_sumo_m,v_recorded_mps,"
            "v_sumo_mps,x_sumo_idm_m,v_sumo_idm_mps,flags\n")
    for r in result.runs:
        w = r.window
        flags = ";".join(w.flags)
        for i in range(w.vehicles):
            for k in range(w.samples):
                xi = f"{r.x_idm[i][k]:.9f}" if r.x_idm else ""
                vi = f"{r.v_idm[i][k]:.9f}" if r.v_idm else ""
                f.write(f"{w.id},{i + 1},{w.vehicle_ids[i]},{w.t0 + w.dt * k:.1f},"
                        f"{w.x[i][k]:.9f},{r.x[i][k]:.9f},{w.v[i][k]:.9f},{r.v[i][k]:.9f},"
                        f"{xi},{vi},{flags}\n")


def _platoon_score(result: ReplayResult, columns: list[str], binary: Path | None,
                   trajectories: Path | None) -> dict:
    """``platoon score`` on this replay's trajectories (the file ``trajectories`` when it is
    already written, else a temporary one): the paper's metrics exist once, in
    ``crates/core/src/metrics.rs``. Returns its JSON: ``scores`` (``{column: metrics}``) and
    ``oscillation_window`` (the index of the window to plot)."""
    from .errors import UsageError
    from .server import find_binary
    exe = Path(binary) if binary else find_binary()
    with tempfile.TemporaryDirectory(prefix="platoon-score.") as d:
        path = trajectories
        if path is None:
            path = Path(d) / "trajectories.csv"
            with open(path, "w") as f:
                _write_trajectories(f, result)
        cmd = [str(exe), "score", "--trajectories", str(path)]
        for c in columns:
            cmd += ["--generated", c]
        p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise UsageError(f"`platoon score` failed ({p.returncode}): {p.stderr.strip()[-2000:]}")
    out = json.loads(p.stdout)
    if out["windows"] != [r.window.id for r in result.runs]:
        raise UsageError("`platoon score` scored other windows than the replay's")
    return out


def score(result: ReplayResult, split: str, binary: Path | None = None,
          trajectories: Path | None = None) -> dict:
    """metrics.json: the server-driven followers (``mae_m``/``mmaae_m``) and SUMO's IDM, scored by
    ``platoon score`` (``binary``: default :func:`platoon_bridge.server.find_binary`) on
    ``trajectories`` (this result's, from :func:`write_trajectories`) or on a temporary copy."""
    runs = result.runs
    has_idm = bool(runs and runs[0].x_idm)
    scored = _platoon_score(result, ["x_sumo_m"] + (["x_sumo_idm_m"] if has_idm else []), binary,
                            trajectories)
    scores = scored["scores"]
    agg = scores["x_sumo_m"]
    out = {
        "model": result.model.get("name", "sumo-idm (server lost)"),
        "model_content_hash": result.model.get("content_hash"),
        "split": split,
        "windows": len(runs),
        "mae_m": agg["mae_m"],
        "mmaae_m": agg["mmaae_m"],
        "unflagged": agg["unflagged"],
        "follower_mae_m": agg["follower_mae_m"],
        # The window trajectories.svg shows (chosen as `platoon eval` chooses).
        "plot_window": runs[scored["oscillation_window"] or 0].window.id if runs else None,
    }
    idm = scores.get("x_sumo_idm_m")
    if idm is not None:
        out["sumo_idm"] = {"windows": idm["windows"], "mae_m": idm["mae_m"],
                           "mmaae_m": idm["mmaae_m"], "follower_mae_m": idm["follower_mae_m"],
                           "unflagged": idm["unflagged"],
                           "params": {**IDM, "v0": 30.0, "stepping_s": runs[0].window.dt,
                                      "speedDev": 0, "emergencyDecel": "SUMO default (9)"}}
    out["leader_max_abs_error_m"] = max(
        (abs(a - b) for r in runs for a, b in zip(r.window.x[0], r.x[0])), default=0.0)
    out["complete"] = result.server_lost is None
    out["server_lost"] = result.server_lost
    out["backend"] = result.backend
    out["sumo_version"] = result.sumo_version
    out["dt_s"] = runs[0].window.dt if runs else None
    out["timing"] = {"wall_s": result.wall_s, "sim_steps": result.steps,
                     "server_calls": result.server_calls, "server_s": result.server_s}
    out["per_window"] = [{
        "window": r.window.id, "flags": r.window.flags,
        "mae_m": agg["window_mae_m"][n], "pmaae_m": agg["pmaae_m"][n],
        **({"sumo_idm_mae_m": idm["window_mae_m"][n], "sumo_idm_pmaae_m": idm["pmaae_m"][n]}
           if idm else {}),
        "overlaps": r.overlaps, "collisions": r.collisions, "driven_by_sumo": r.driven_by_sumo,
    } for n, r in enumerate(runs)]
    return out


def write_trajectories(out_dir: Path, result: ReplayResult) -> Path:
    """``OUT/trajectories.csv`` (written whole or not at all); returns its path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "trajectories.csv"
    write_atomically(path, lambda f: _write_trajectories(f, result))
    return path


def write_outputs(out_dir: Path, result: ReplayResult, m: dict) -> None:
    """``trajectories.svg`` and ``metrics.json`` beside the trajectories (see
    :func:`write_trajectories`, written first so that ``platoon score`` reads that very file)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    from . import plots
    pick = next((r for r in result.runs if r.window.id == m.get("plot_window")), result.runs[0])
    write_atomically(out_dir / "trajectories.svg", lambda f: f.write(plots.window_svg(pick)))
    write_atomically(out_dir / "metrics.json", lambda f: f.write(json.dumps(m, indent=2) + "\n"))

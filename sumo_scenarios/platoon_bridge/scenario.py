"""``scenario``: any .sumocfg, the vehicles of chosen vTypes driven by the server.

Each simulation step, for every driven vehicle, the bridge reads its speed and its leader from
``vehicle.getLeader(id, LOOKAHEAD)``. SUMO's gap is bumper to bumper *minus the follower's
minGap* (FACTS.md), so the front-to-front spacing sent to the server is
``gap + minGap(follower) + length(leader)``, with the leader's length as ``leader_length_m``.
Without a leader within LOOKAHEAD metres the vehicle is sent with ``has_leader = false`` (the
server then uses its documented free-road input: spacing ``free_road_spacing_m``, 120 m, and
leader speed = own speed). ``--leader-length-as M`` sends every leader as M metres long (spacing =
gap + minGap + M, leader length M): the true bumper gap as a model trained on cars expects to see
it behind a 12 m truck. A spacing below zero (vehicles overlapping after a collision) is sent
as 0.

Driven vehicles get speed mode 0 (no SUMO safety checks, so that the model alone decides) and
``setSpeed(max(0, v + a·dt))``; SUMO keeps their lane changing. Departures give a vehicle a fresh
id (zero model state); arrivals and teleports end it (``ended_ids``); a vehicle that reappears
after a teleport starts again from zero state.
"""

from __future__ import annotations

import json
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from .client import IdMap, Session
from .errors import ServerLost, UsageError
from .output import write_atomically, write_bytes_atomically
from .sim import Sumo

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
SHIPPED = {"ring": SCENARIOS / "ring" / "ring.sumocfg",
           "onramp": SCENARIOS / "onramp" / "onramp.sumocfg"}
LOOKAHEAD = 250.0
STOP_BELOW = 0.1   # m/s: a vehicle counts as stopped below this speed …
MOVING_ABOVE = 1.0  # … after having moved faster than this since its last stop


def resolve_config(name: str) -> Path:
    p = SHIPPED.get(name, Path(name))
    if not p.is_file():
        raise UsageError(f"{name}: no such scenario (shipped: {', '.join(SHIPPED)}) or .sumocfg file")
    return p.resolve()


def _cfg_value(cfg: Path, key: str) -> str | None:
    try:
        root = ET.parse(cfg).getroot()
    except ET.ParseError as e:
        raise UsageError(f"{cfg}: {e}") from None
    for el in root.iter(key):
        return el.get("value")
    return None


def step_length(cfg: Path) -> float:
    v = _cfg_value(cfg, "step-length")
    return float(v) if v else 1.0


@dataclass
class ScenarioResult:
    config: Path
    backend: str
    driven_types: list[str]
    dt: float
    end: float
    model: dict
    samples: list[tuple[float, float, float]] = field(default_factory=list)  # (t, x, v)
    x_len: float = 0.0
    vehicle_steps: int = 0
    driven_vehicle_steps: int = 0
    speed_sum: float = 0.0
    driven_speed_sum: float = 0.0
    stops: int = 0
    collisions: list[dict] = field(default_factory=list)
    teleports: int = 0
    departed: int = 0
    arrived: int = 0
    driven_vehicles: int = 0
    overlaps: int = 0
    max_driven: int = 0
    steps: int = 0
    wall_s: float = 0.0
    step_wall_s: list[float] = field(default_factory=list)
    server_calls: int = 0
    server_s: float = 0.0
    server_lost: dict | None = None
    safety_limited: int = 0
    safety: dict | None = None


def run(cfg: Path, session: Session | None, vtypes: list[str], end: float | None = None,
        use_traci: bool = False, seed: int = 42, on_server_loss: str = "fail", log=print,
        record: bool = True, leader_length_as: float | None = None) -> ScenarioResult:
    """Runs ``cfg``; ``session=None`` leaves every vehicle to SUMO (the baseline)."""
    dt = step_length(cfg)
    cfg_end = _cfg_value(cfg, "end")
    end = end if end is not None else (float(cfg_end) if cfg_end else 3600.0)
    args = ["-c", str(cfg), "--seed", str(seed), "--end", repr(end), "--step-length", repr(dt)]
    sumo = Sumo(args, use_traci=use_traci)
    try:
        return _run(sumo, cfg, session, vtypes, end, dt, on_server_loss, log, record,
                    leader_length_as)
    finally:
        sumo.close()


def _run(sumo, cfg, session, vtypes, end, dt, on_server_loss, log, record, leader_length_as):
    V, S, T = sumo.t.vehicle, sumo.t.simulation, sumo.t.vehicletype
    ring = "ring" in cfg.name
    with sumo.guard("reading vTypes"):
        types = list(T.getIDList())
        if not vtypes:
            vtypes = [t for t in types if T.getParameter(t, "platoon.driven").lower() == "true"]
    unknown = [t for t in vtypes if t not in types]
    if unknown:
        raise UsageError(f"vType(s) {', '.join(unknown)} not in {cfg.name} (it has {', '.join(types)})")
    driven_types = set(vtypes) if session is not None else set()
    model = {}
    if session is not None:
        m = session.model
        model = {"name": m.name, "content_hash": m.content_hash, "kind": m.kind}
    res = ScenarioResult(cfg, sumo.backend, sorted(driven_types), dt, end, model)
    idmap = IdMap()
    ctrl: list[str] = []       # driven vehicles now in the network
    ctrl_set: set[str] = set()
    ended: list[int] = []
    min_gap: dict[str, float] = {}
    length: dict[str, float] = {}
    moved: dict[str, bool] = {}
    start_x: dict[str, float] = {}
    seen_collisions: set[tuple[str, str]] = set()
    sumo_driven = session is None
    t0 = time.perf_counter()
    C = 0.0
    if ring:
        with sumo.guard("network"):
            C = sum(sumo.t.lane.getLength(l) for l in sumo.t.lane.getIDList())
        res.x_len = C
    while True:
        ts = time.perf_counter()
        with sumo.guard("simulation"):
            if S.getMinExpectedNumber() <= 0 or S.getTime() >= end - 1e-9:
                break
        sumo.step()
        res.steps += 1
        with sumo.guard("reading the simulation"):
            now = S.getTime()
            for vid in S.getDepartedIDList():
                res.departed += 1
                moved[vid] = False
                length[vid] = V.getLength(vid)
                min_gap[vid] = V.getMinGap(vid)
                if ring:
                    lane = V.getLaneID(vid)
                    start_x[vid] = V.getLanePosition(vid) + (0.0 if lane.startswith("south") else C / 2)
                if not sumo_driven and V.getTypeID(vid) in driven_types:
                    V.setSpeedMode(vid, 0)
                    ctrl.append(vid)
                    ctrl_set.add(vid)
                    res.driven_vehicles += 1
            gone = list(S.getArrivedIDList()) + list(S.getStartingTeleportIDList())
            res.arrived += S.getArrivedNumber()
            res.teleports += S.getStartingTeleportNumber()
            for vid in S.getEndingTeleportIDList():
                if not sumo_driven and V.getTypeID(vid) in driven_types and vid not in ctrl_set:
                    ctrl.append(vid)
                    ctrl_set.add(vid)
            for vid in gone:
                if vid in ctrl_set:
                    ctrl_set.discard(vid)
                    n = idmap.end(vid)
                    if n is not None:
                        ended.append(n)
            if len(ctrl) != len(ctrl_set):
                ctrl = [v for v in ctrl if v in ctrl_set]
            for c in S.getCollisions():
                key = (c.collider, c.victim)
                if key not in seen_collisions:
                    seen_collisions.add(key)
                    res.collisions.append({"t_s": now, "collider": c.collider, "victim": c.victim,
                                           "type": c.type, "lane": c.lane, "pos_m": c.pos})
            ids = V.getIDList()
            speeds = {}
            for vid in ids:
                v = speeds[vid] = V.getSpeed(vid)
                res.vehicle_steps += 1
                res.speed_sum += v
                if v > MOVING_ABOVE:
                    moved[vid] = True
                elif v < STOP_BELOW and moved.get(vid):
                    moved[vid] = False
                    res.stops += 1
                if record:
                    if ring:
                        x = (start_x.get(vid, 0.0) + V.getDistance(vid)) % C
                    else:
                        x = V.getPosition(vid)[0]
                    res.samples.append((now, x, v))
            # The server step for every driven vehicle.
            if ctrl and not sumo_driven:
                req_ids, req_v, req_lv, req_s, req_ll, req_has = [], [], [], [], [], []
                for vid in ctrl:
                    v = speeds[vid] if vid in speeds else V.getSpeed(vid)
                    lead = V.getLeader(vid, LOOKAHEAD)
                    req_ids.append(idmap.get(vid))
                    req_v.append(v)
                    if lead and lead[0]:
                        lid, gap = lead
                        ll = length.get(lid) or V.getLength(lid)
                        if leader_length_as is not None:
                            ll = leader_length_as
                        s = gap + min_gap[vid] + ll
                        if s < 0.0:
                            res.overlaps += 1
                            s = 0.0
                        ls = speeds.get(lid)
                        req_lv.append(ls if ls is not None else V.getSpeed(lid))
                        req_s.append(s)
                        req_ll.append(ll)
                        req_has.append(True)
                    else:
                        req_lv.append(v)
                        req_s.append(0.0)
                        req_ll.append(4.7)
                        req_has.append(False)
                    res.driven_vehicle_steps += 1
                    res.driven_speed_sum += v
                res.max_driven = max(res.max_driven, len(ctrl))
        if ctrl and not sumo_driven:
            try:
                r = session.step(req_ids, req_v, req_lv, req_s, req_ll, req_has, ended, names=ctrl)
            except ServerLost as e:
                if on_server_loss != "sumo":
                    raise
                res.server_lost = {"step": e.step, "sim_time_s": now, "vehicles": e.vehicles,
                                   "detail": e.detail}
                log(f"warning: {e}; SUMO's own model drives them from now on")
                sumo_driven = True
                with sumo.guard("handing vehicles back to SUMO"):
                    for vid in ctrl:
                        V.setSpeed(vid, -1)
                        V.setSpeedMode(vid, 31)
                ctrl, ctrl_set = [], set()
                continue
            ended = []
            with sumo.guard("applying accelerations"):
                for vid, v, a in zip(ctrl, req_v, r.acceleration):
                    V.setSpeed(vid, max(0.0, v + a * dt))
        res.step_wall_s.append(time.perf_counter() - ts)
    res.wall_s = time.perf_counter() - t0
    if session is not None:
        res.server_calls, res.server_s = session.calls, session.call_s
        res.safety_limited = session.limited
        res.safety = session.safety
    if not ring and res.samples:
        res.x_len = max(x for _, x, _ in res.samples)
    return res


def summary(res: ScenarioResult) -> dict:
    steps = sorted(res.step_wall_s)
    med = steps[len(steps) // 2] if steps else 0.0
    return {
        "config": str(res.config), "backend": res.backend,
        "model": res.model.get("name", "sumo (no server)"),
        "model_content_hash": res.model.get("content_hash"),
        "driven_vtypes": res.driven_types, "dt_s": res.dt, "end_s": res.end,
        "steps": res.steps, "departed": res.departed, "arrived": res.arrived,
        "driven_vehicles": res.driven_vehicles, "max_driven_at_once": res.max_driven,
        "mean_speed_mps": res.speed_sum / res.vehicle_steps if res.vehicle_steps else 0.0,
        "driven_mean_speed_mps": (res.driven_speed_sum / res.driven_vehicle_steps
                                  if res.driven_vehicle_steps else None),
        "stops": res.stops, "collisions": len(res.collisions),
        "collision_events": res.collisions[:100], "teleports": res.teleports,
        "overlaps_sent_as_zero": res.overlaps,
        "safety": res.safety, "safety_limited_vehicle_steps": res.safety_limited,
        "complete": res.server_lost is None, "server_lost": res.server_lost,
        "timing": {"wall_s": res.wall_s, "step_median_ms": med * 1e3,
                   "step_mean_ms": (sum(steps) / len(steps) * 1e3) if steps else 0.0,
                   "server_calls": res.server_calls, "server_s": res.server_s},
    }


def write_outputs(out: Path, res: ScenarioResult) -> dict:
    from . import plots
    out.mkdir(parents=True, exist_ok=True)
    s = summary(res)
    if res.samples:
        vmax = max(v for _, _, v in res.samples) or 1.0
        ring = "ring" in res.config.name
        ylabel = "position along the ring (m)" if ring else "network x coordinate (m)"
        title = (f"{res.config.name}: time-space diagram, {s.get('model', '?')} "
                 f"(mean speed {s.get('mean_speed_mps', float('nan')):.2f} m/s, "
                 f"{s.get('collisions', 0)} collisions)")
        write_bytes_atomically(out / "timespace.png",
                               plots.time_space_png(res.samples, res.end, res.x_len or 1.0, vmax,
                                                    title=title, ylabel=ylabel))
        s["timespace"] = {"file": "timespace.png", "x": "time 0..%g s" % res.end,
                          "y": ("position along the ring 0..%.1f m" % res.x_len
                                if "ring" in res.config.name else
                                "network x coordinate 0..%.0f m" % res.x_len),
                          "colour": f"speed, red 0 m/s to green {vmax:.1f} m/s"}
    write_atomically(out / "summary.json", lambda f: f.write(json.dumps(s, indent=2) + "\n"))
    return s


def print_summary(s: dict) -> None:
    print(f"{Path(s['config']).name}: model {s['model']} driving {s['driven_vtypes'] or 'nothing'} "
          f"({s['backend']})")
    print(f"  steps {s['steps']}, departed {s['departed']}, arrived {s['arrived']}, "
          f"driven {s['driven_vehicles']}")
    print(f"  mean speed {s['mean_speed_mps']:.2f} m/s, stops {s['stops']}, collisions "
          f"{s['collisions']}, teleports {s['teleports']}")
    if not s["complete"]:
        print(f"  INCOMPLETE: server lost at step {s['server_lost']['step']}; SUMO drove the rest")

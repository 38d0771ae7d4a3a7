"""``scenario``: any .sumocfg, the vehicles of chosen vTypes driven by the server — what both kinds of
run share: the configuration's reading, the result and its measures, the summary and its outputs.

The run itself is :mod:`platoon_bridge.sumo_rules`: SUMO keeps every rule it has (junctions,
signals, stops, lane changing, its safe speed with the vType's own model) and the model sets the
speed behind a leader. (Until 2026-12 a second design, ``--design bridge``, set speed mode 0 and
re-implemented SUMO's rules in Python here; its null test was off on 5 of the 7 shipped scenarios
and on both generated networks, and on real cities it deadlocked: issue 18. It is in git history.)

Every run measures, for the vehicles of the driven vTypes (also in a ``--sumo-only`` run, where SUMO
drives them, so that the two compare): collisions, speed-limit violations, red-light violations,
the minimum bumper gap, decelerations beyond the vType's decel (emergency brakings), the
free-flow speed (speed samples without a leader within FREE_GAP m, no red light or lane end to
stop at, and no junction within FREE_GAP m that the vehicle must yield at), the
flow per edge, the mean speed, and who drove each driven vehicle-step (``summary``).
"""

from __future__ import annotations

import bisect
import json
import math
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from .client import Session
from .errors import UsageError
from .output import write_atomically, write_bytes_atomically
from .resources import shipped

SCENARIOS = shipped("scenarios")
SHIPPED = {p.parent.name: p for p in sorted(SCENARIOS.glob("*/*.sumocfg"))}
LOOKAHEAD = 250.0
FREE_GAP = 150.0    # m: a vehicle without a leader this close drives freely (free-flow speed)
STOP_BELOW = 0.1    # m/s: a vehicle counts as stopped below this speed …
MOVING_ABOVE = 1.0  # … after having moved faster than this since its last stop
LOGGED_EVENTS = 10  # emergency brakings written to stderr per run (all are counted)
SPEED_TOLERANCE = 1e-3  # m/s above the allowed speed before a step counts as a violation
MINOR_LINKS = set("ms=")  # SUMO link states that must yield: minor, stop sign, all-way stop
RED = set("rRu")    # SUMO's signal states that forbid passing (u = red-yellow)
FAIL_ON = ("collision", "speed-limit", "red-light", "emergency-braking", "teleport", "min-gap")
# Who drove a driven vehicle-step (summary's share accounting): the learned model at full
# weight, blended with the fallback, the fallback alone behind a leader (outside the model's
# domain), a free road (no leader within the model's interaction range), and SUMO's own model
# approaching a junction or a stop, behind a junction's foe, making room for a lane change, or
# in a merge.
SHARES = ("learned", "blended", "out_of_domain", "free_road", "approach")
# The share counts' key for the free-road steps whose leader was beyond the model's interaction
# range at the vehicle's speed but within its farthest reach at any speed.
FAR_LEADER = "free_road:far_leader"
# The share counts' key for the commands that the server limited and SUMO changed as well.
BOTH_CHANGED = "server_and_sumo"
# How much SUMO changed a commanded speed, m/s (|resulting − commanded|), the bins' upper bounds:
# under 0.01 m/s is rounding and SUMO's own integration, 0.01–0.1 a nudge, 0.1–1 a bound that
# matters, beyond 1 m/s SUMO overruled the model.
CHANGE_SIZES_MPS = (0.01, 0.1, 1.0)


def change_size_bin(diff: float) -> str:
    """The ``safety_changed_by_size`` key of a change of ``diff`` m/s."""
    lo = 0.0
    for hi in CHANGE_SIZES_MPS:
        if diff < hi:
            return f"{lo:g}-{hi:g}_mps"
        lo = hi
    return f"over_{lo:g}_mps"
# The model's inputs, as the server's domain names them: which one left the domain most (the
# lowest of the three per-input weights) is counted for each blended and outside-the-domain step.
DOMAIN_INPUTS = ("speed", "delta_v", "spacing")


def domain_ranges(card) -> dict | None:
    """``{input: (low, high, margin)}`` of a model card's operating domain (``GetModel``), or
    ``None`` when the model records none; with the spacing's speed bands, where recorded, under
    ``"spacing_by_speed"``: ``[(band speed m/s, (low, high, margin)), …]``, ascending."""
    if card is None or not card.HasField("domain"):
        return None
    out = {r.name: (r.low, r.high, r.margin) for r in card.domain.inputs}
    bands = [(b.speed, (b.spacing.low, b.spacing.high, b.spacing.margin))
             for b in card.domain.spacing_by_speed]
    if bands:
        out["spacing_by_speed"] = bands
        out["spacing_speeds"] = [c for c, _ in bands]   # for bisect (key= needs Python 3.10)
    return out


def interaction_range(ranges: dict) -> float:
    """The model's interaction range (m): the farthest spacing at which its domain gives it any
    weight, at any speed (the server's ``OperatingDomain::interaction_range_m``)."""
    reach = [ranges["spacing"]] + [r for _, r in ranges.get("spacing_by_speed", ())]
    return max(high + margin for _, high, margin in reach)


def interaction_range_at(ranges: dict, v: float) -> float:
    """The model's interaction range at speed ``v`` (m): the farthest spacing at which its domain
    gives it any weight at that speed, whatever Δv (the server's
    ``OperatingDomain::interaction_range_at_m``); at most ``interaction_range``."""
    _, high, margin = spacing_range_at(ranges, v)
    return high + margin


def spacing_range_at(ranges: dict, v: float) -> tuple[float, float, float]:
    """The spacing range that holds at speed ``v``: the band's, interpolated between band centres
    (the server's ``OperatingDomain::spacing_at``); the marginal range without bands."""
    bands = ranges.get("spacing_by_speed")
    if not bands:
        return ranges["spacing"]
    if v <= bands[0][0]:
        return bands[0][1]
    if v >= bands[-1][0]:
        return bands[-1][1]
    speeds = ranges.get("spacing_speeds") or [c for c, _ in bands]
    k = bisect.bisect_right(speeds, v)
    (ca, a), (cb, b) = bands[k - 1], bands[k]
    t = (v - ca) / (cb - ca)
    return tuple(x + t * (y - x) for x, y in zip(a, b))


def limiting_input(ranges: dict, v: float, lv: float, s: float) -> str:
    """The input that left the domain most: the one with the lowest weight (1 inside its range,
    falling linearly to 0 at ``margin`` beyond it: the server's ``InputRange::weight``, the
    spacing's range that at the speed ``v``); ties go to the first of speed, Δv, spacing."""
    best, best_w = DOMAIN_INPUTS[0], 2.0
    for name, x in zip(DOMAIN_INPUTS, (v, lv - v, s)):
        low, high, margin = ranges[name] if name != "spacing" else spacing_range_at(ranges, v)
        out = low - x if x < low else x - high if x > high else 0.0
        w = 1.0 if out <= 0.0 else (max(0.0, 1.0 - out / margin) if margin > 0.0 else 0.0)
        if w < best_w:
            best, best_w = name, w
    return best


def resolve_config(name: str) -> Path:
    p = SHIPPED.get(name, Path(name))
    if not p.is_file():
        raise UsageError(f"{name}: no such scenario (shipped: {', '.join(SHIPPED)}) or .sumocfg file")
    try:
        root = ET.parse(p).getroot()
    except ET.ParseError as e:
        raise UsageError(f"{p}: not a SUMO configuration: {e}") from None
    if root.tag not in ("configuration", "sumoConfiguration"):
        raise UsageError(f"{p}: not a SUMO configuration (.sumocfg): its root element is <{root.tag}>"
                         f"; pass the .sumocfg that names the network and the routes")
    return p.resolve()


def _cfg_value(cfg: Path, key: str) -> str | None:
    try:
        root = ET.parse(cfg).getroot()
    except ET.ParseError as e:
        raise UsageError(f"{cfg}: {e}") from None
    for el in root.iter(key):
        return el.get("value")
    return None


def vtype_steppings(cfg: Path) -> dict[str, float]:
    """Each vType's SUMO IDM ``stepping`` (s) as its files set it (``stepping="…"`` or a
    ``<carFollowing-IDM stepping="…"/>`` child), read from the configuration's route and
    additional files: TraCI does not report it, and the served ``sumo-idm`` model must sub-step
    as SUMO does. vTypes that do not set it are absent (SUMO's default, 0.25 s)."""
    out = {}
    for key in ("additional-files", "route-files"):
        for f in (_cfg_value(cfg, key) or "").split(","):
            if not f.strip():
                continue
            try:
                root = ET.parse((cfg.parent / f.strip()).resolve()).getroot()
            except (OSError, ET.ParseError):
                continue   # SUMO reports a broken file itself
            for el in root.iter("vType"):
                v = el.get("stepping")
                for c in el:
                    if c.tag.startswith("carFollowing-") and c.get("stepping"):
                        v = c.get("stepping")
                if v:
                    try:
                        out[el.get("id")] = float(v)
                    except ValueError:
                        pass   # SUMO refuses the file itself
    return out


def step_length(cfg: Path) -> float:
    v = _cfg_value(cfg, "step-length")
    return float(v) if v else 1.0


def run_end(cfg: Path, end: float | None = None) -> float:
    """The simulated end of a run: ``end`` if given, else the configuration's, else 3600 s (a
    configuration without one would otherwise run until its last vehicle left)."""
    if end is not None:
        return end
    v = _cfg_value(cfg, "end")
    return float(v) if v else 3600.0


@dataclass
class ScenarioResult:
    config: Path
    backend: str
    sumo_version: str
    driven_types: list[str]
    dt: float
    end: float
    model: dict
    observed_types: list[str] = field(default_factory=list)
    # (t, x, v) per observed vehicle-step: a list of tuples, or an (N, 3) numpy array from the
    # compiled observer (column_max reads either).
    samples: list[tuple[float, float, float]] = field(default_factory=list)
    x_len: float = 0.0
    # Whether the network is one closed loop (a ring road): positions are then along the loop.
    loop: bool = False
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
    # Per step: SUMO's simulationStep, reading SUMO, the gRPC call, applying the speeds (s).
    phase_s: list[tuple[float, float, float, float]] = field(default_factory=list)
    server_calls: int = 0
    server_s: float = 0.0
    server_lost: dict | None = None
    safety_limited: int = 0
    out_of_domain: int = 0
    server_emergency: int = 0
    safety: dict | None = None
    # Traffic-engineering measures over the vehicles of the observed vTypes.
    observed_steps: int = 0
    speed_violations: int = 0
    max_over_allowed: float = 0.0
    red_light_violations: list[dict] = field(default_factory=list)
    min_gap: float = math.inf
    max_decel: float = 0.0
    emergency_brakings: int = 0
    free_speed_sum: float = 0.0
    free_steps: int = 0
    speed_std_sum: float = 0.0
    speed_std_steps: int = 0
    edge_entries: dict = field(default_factory=dict)
    # Share accounting: driven vType → who drove its vehicle-steps (SHARES → count).
    shares: dict = field(default_factory=dict)
    # Commanded steps, and those whose resulting speed SUMO changed (slower / faster), in all
    # and per driven vType.
    commanded_steps: int = 0
    sumo_changed: dict = field(default_factory=dict)
    sumo_changed_by_vtype: dict = field(default_factory=dict)
    # Commands SUMO changed (slower or faster), by how much the resulting speed differs: the
    # bounds of CHANGE_SIZES_MPS, m/s.
    sumo_changed_by_size: dict = field(default_factory=dict)
    # Answers the server's frame changed (its limits: accel, decel, the allowed speed).
    server_limited: int = 0
    # Vehicle-steps above the allowed speed that ended a step the model commanded (the others
    # ended a step SUMO's own model drove).
    commanded_speed_violations: int = 0
    # Brakings beyond the vType's decel that ended a step the model commanded (the others ended
    # a step SUMO's own model drove: its junction approaches, stops, merges, free roads).
    commanded_brakings: int = 0
    design: str = "sumo"   # kept in summary.json: the suite's shards must agree on it
    # Which loop ran it: "compiled" (observe.cpp: libsumo) or "python" (TraCI, --observer
    # python, or no compiler; the reference).
    observer: str = "python"
    sumo_calls: int = 0   # Python calls into SUMO (counted runs only: bench)
    # vType → vClass of the vTypes ``*`` left to SUMO (no road vehicles: rail, water, foot).
    left_to_sumo: dict = field(default_factory=dict)


def run(cfg: Path, session: Session | None, vtypes: list[str], end: float | None = None,
        use_traci: bool = False, seed: int = 42, on_server_loss: str = "fail", log=None,
        record: bool = True, leader_length_as: float | None = None,
        sumo_args: list[str] | None = None, twin: bool = False,
        count_calls: bool = False, observer: str = "auto") -> ScenarioResult:
    """Runs ``cfg``; ``session=None`` leaves every vehicle to SUMO (the baseline), measured alike;
    with a session the vehicles of ``vtypes`` (``[]``: the marked ones, ``["*"]``: all) are
    driven by the server while SUMO keeps its rules (:mod:`platoon_bridge.sumo_rules`; ``twin``:
    its bounding twins). ``sumo_args``: more SUMO options (outputs, …). ``observer``: ``auto``
    measures a libsumo run without a server in compiled code where it can be built
    (:mod:`platoon_bridge.observe`), ``python`` always in Python, ``compiled`` or an error."""
    from . import sumo_rules
    return sumo_rules.run(cfg, session, vtypes, end, use_traci, seed, on_server_loss, log,
                          record, leader_length_as, sumo_args, twin, count_calls, observer)


class _Types:
    """vType parameters, read once per vType (they do not change during a run)."""

    def __init__(self, T):
        self.T = T
        self.cache: dict[str, tuple] = {}

    def get(self, tid: str) -> tuple:
        p = self.cache.get(tid)
        if p is None:
            T = self.T
            decel = T.getDecel(tid)
            p = self.cache[tid] = (T.getAccel(tid), decel, max(T.getEmergencyDecel(tid), decel),
                                   T.getMinGap(tid), max(T.getTau(tid), 1e-3), T.getLength(tid))
        return p


def _loop_offsets(E, L) -> tuple[dict[str, float], float] | None:
    """Where each edge starts along the network, and the loop's length, when the network's edges
    form one closed loop (a ring road: each edge leads to exactly one edge, and following them
    visits every edge once before coming back); None for any other network. Read from the
    network's links, not from its file name."""
    edges = [e for e in E.getIDList() if not e.startswith(":")]
    if not edges:
        return None
    succ: dict[str, str] = {}
    for e in edges:
        nxt = {link[0].rsplit("_", 1)[0] for i in range(E.getLaneNumber(e))
               for link in L.getLinks(f"{e}_{i}")}
        if len(nxt) != 1:
            return None
        succ[e] = nxt.pop()
    order = [edges[0]]
    e = succ[edges[0]]
    while e != edges[0]:
        if e in order or e not in succ:
            return None
        order.append(e)
        e = succ[e]
    if len(order) != len(edges):
        return None
    offsets, x = {}, 0.0
    for e in order:
        offsets[e] = x
        x += L.getLength(f"{e}_0")
    return offsets, x


def column_max(samples, k: int) -> float:
    """The largest value of column ``k`` of ``ScenarioResult.samples`` (either form)."""
    if hasattr(samples, "shape"):
        return float(samples[:, k].max())
    return max(s[k] for s in samples)


def measure_step(res: ScenarioResult, vid: str, v: float, prev_v: float | None, allowed: float,
                 decel: float, lane: str, now: float, dt: float, teleported: bool, log) -> bool:
    """The per-step measures of an observed vehicle, alike in either kind of run: a speed above the allowed one (not in the step a teleport put it back: SUMO sets
    that speed, the lane's limit, whatever the vehicle's speed factor), the deceleration and a
    braking beyond the vType's decel. Returns whether the speed was above the allowed one."""
    res.observed_steps += 1
    over = v - allowed
    above = over > SPEED_TOLERANCE and not teleported
    if above:
        res.speed_violations += 1
        if over > res.max_over_allowed + 0.5 or res.speed_violations == 1:
            log(f"speed above the allowed speed at t={now:g} s: {vid} {v:.2f} m/s > "
                f"{allowed:.2f} m/s on {lane}")
        res.max_over_allowed = max(res.max_over_allowed, over)
    if prev_v is not None and prev_v > v:
        d = (prev_v - v) / dt
        if d > res.max_decel:
            res.max_decel = d
        if d > decel + 1e-6:
            res.emergency_brakings += 1
            if res.emergency_brakings <= LOGGED_EVENTS:
                log(f"emergency braking at t={now:g} s: {vid} {d:.2f} m/s² > decel "
                    f"{decel:g} m/s² on {lane}"
                    + (" (further ones are counted in summary.json)"
                       if res.emergency_brakings == LOGGED_EVENTS else ""))
    return above


def summary(res: ScenarioResult) -> dict:
    steps = sorted(res.step_wall_s)
    med = steps[len(steps) // 2] if steps else 0.0
    hours = max(res.steps * res.dt, 1e-9) / 3600.0
    flows = {e: n / hours for e, n in sorted(res.edge_entries.items())}
    return {
        "config": str(res.config), "backend": res.backend, "sumo_version": res.sumo_version,
        "model": res.model.get("name", "sumo (no server)"),
        "model_content_hash": res.model.get("content_hash"),
        "driven_vtypes": res.driven_types, "observed_vtypes": res.observed_types,
        "vtypes_left_to_sumo": res.left_to_sumo,
        "dt_s": res.dt, "end_s": res.end, "closed_loop": res.loop,
        "steps": res.steps, "departed": res.departed, "arrived": res.arrived,
        "driven_vehicles": res.driven_vehicles, "max_driven_at_once": res.max_driven,
        "mean_speed_mps": res.speed_sum / res.vehicle_steps if res.vehicle_steps else 0.0,
        "driven_mean_speed_mps": (res.driven_speed_sum / res.driven_vehicle_steps
                                  if res.driven_vehicle_steps else None),
        "free_flow_speed_mps": (res.free_speed_sum / res.free_steps if res.free_steps else None),
        "free_flow_vehicle_steps": res.free_steps,
        "speed_std_mps": (res.speed_std_sum / res.speed_std_steps if res.speed_std_steps else 0.0),
        "flow_veh_per_h": flows,
        "max_flow_veh_per_h": max(flows.values()) if flows else 0.0,
        "stops": res.stops, "collisions": len(res.collisions),
        "collision_events": res.collisions[:100], "teleports": res.teleports,
        "observed_vehicle_steps": res.observed_steps,
        "speed_limit_violations": res.speed_violations,
        "speed_limit_violations_commanded": res.commanded_speed_violations,
        "max_over_allowed_mps": max(res.max_over_allowed, 0.0),
        "red_light_violations": len(res.red_light_violations),
        "red_light_events": res.red_light_violations[:100],
        "min_bumper_gap_m": res.min_gap if res.min_gap != math.inf else None,
        "max_decel_mps2": res.max_decel,
        "emergency_brakings": res.emergency_brakings,
        "emergency_brakings_commanded": res.commanded_brakings,
        "overlaps_sent_as_zero": res.overlaps,
        "safety": res.safety,
        "design": res.design,
        "observer": res.observer,
        **_share_summary(res),
        "complete": res.server_lost is None, "server_lost": res.server_lost,
        "timing": {"wall_s": res.wall_s, "step_median_ms": med * 1e3,
                   "step_mean_ms": (sum(steps) / len(steps) * 1e3) if steps else 0.0,
                   "server_calls": res.server_calls, "server_s": res.server_s},
    }


def _share_summary(res: ScenarioResult) -> dict:
    """Who drove the driven vehicle-steps (those the server answered), partitioned: the learned
    model at full weight, blended with the fallback, the fallback alone with a leader (outside
    the model's domain), a free road (no leader within the model's interaction range at the
    vehicle's speed: SUMO's own model without one within 250 m, else the server's free-road law;
    ``free_road_far_leader_vehicle_steps`` of them had a leader within the range at some other
    speed, the farthest band's: outside the domain by the accounting before 2026-12-24), SUMO's
    own model
    approaching a junction
    or a stop or in a merge;
    and how often the safety layer changed a commanded speed — SUMO (its safe speed, limits
    ahead, lane-change cooperation; commanded against resulting speed) or the server's frame
    before sending it (its vehicle limits). In all, and per driven vType."""
    total = {k: sum(c.get(k, 0) for c in res.shares.values()) for k in SHARES}
    by_input = {share: {i: sum(c.get(f"{share}:{i}", 0) for c in res.shares.values())
                        for i in DOMAIN_INPUTS} for share in ("blended", "out_of_domain")}
    # A command the server limited and SUMO changed too is one changed command.
    both = sum(c.get(BOTH_CHANGED, 0) for c in res.shares.values())
    changed = sum(res.sumo_changed.values()) + res.server_limited - both
    commanded = res.commanded_steps
    by_type = {}
    for tid, c in sorted(res.shares.items()):
        ch = res.sumo_changed_by_vtype.get(tid, {})
        by_type[tid] = {**{f"{k}_vehicle_steps": c.get(k, 0) for k in SHARES},
                        "free_road_far_leader_vehicle_steps": c.get(FAR_LEADER, 0),
                        "safety_changed_vehicle_steps": (sum(ch.values())
                                                         + c.get("server_limited", 0)
                                                         - c.get(BOTH_CHANGED, 0)),
                        "server_limited_vehicle_steps": c.get("server_limited", 0),
                        **{f"{share}_by_input": {i: c.get(f"{share}:{i}", 0)
                                                 for i in DOMAIN_INPUTS}
                           for share in ("blended", "out_of_domain")}}
    return {
        "driven_vehicle_steps": sum(total.values()),
        **{f"{k}_vehicle_steps": total[k] for k in SHARES},
        "free_road_far_leader_vehicle_steps": sum(c.get(FAR_LEADER, 0)
                                                  for c in res.shares.values()),
        # Which input left the domain most, for the blended and the outside-the-domain steps.
        "blended_by_input": by_input["blended"],
        "out_of_domain_by_input": by_input["out_of_domain"],
        "commanded_vehicle_steps": commanded,
        "safety_changed_vehicle_steps": changed,
        "safety_changed_by_cause": {
            "sumo_slower": res.sumo_changed.get("slower", 0),
            "sumo_faster": res.sumo_changed.get("faster", 0),
            "sumo_lane_change_or_rule": res.sumo_changed.get("yield", 0),
            # sumo_slower + sumo_faster by |resulting − commanded speed|.
            "sumo_by_size": {change_size_bin(b): res.sumo_changed_by_size.get(change_size_bin(b), 0)
                             for b in (0.0, *CHANGE_SIZES_MPS)},
            "server_vehicle_limits": res.server_limited,
            # Of those, commands SUMO changed too (each cause counts them; the total once).
            "server_and_sumo": both,
        },
        "shares_by_vtype": by_type,
    }


def left_by(s: dict) -> str:
    """Of summary ``s``'s blended and outside-the-domain steps, the % whose speed / Δv / spacing
    left the domain most, as "a/b/c" ("" when there are none, or the summary predates the
    count)."""
    by = [sum((s.get(f"{k}_by_input") or {}).get(i, 0) for k in ("blended", "out_of_domain"))
          for i in DOMAIN_INPUTS]
    total = sum(by)
    return "/".join(f"{100.0 * c / total:.0f}" for c in by) if total else ""


def learned_of_in_range(s: dict) -> str:
    """Of summary ``s``'s vehicle-steps the server drove behind a leader within the model's
    interaction range (learned + blended + outside the domain), the % at full weight, as "83"
    ("" when there are none)."""
    n = sum(s.get(f"{k}_vehicle_steps") or 0 for k in ("learned", "blended", "out_of_domain"))
    return f"{100.0 * s['learned_vehicle_steps'] / n:.0f}" if n else ""


def changed_by_at_least(s: dict, mps: float) -> int | None:
    """Of summary ``s``'s commands, how many SUMO changed by ``mps`` or more: the bins of
    ``change_size_bin`` whose lower bound is at least ``mps`` (one of CHANGE_SIZES_MPS); None
    where the summary has no bins (no command)."""
    by_size = (s.get("safety_changed_by_cause") or {}).get("sumo_by_size") or {}
    if not by_size:
        return None
    return sum(n for k, n in by_size.items()
               if float(k.removeprefix("over_").split("-")[0].removesuffix("_mps")) >= mps)


def shares_line(s: dict) -> str:
    """The share accounting of summary ``s`` in one line (percent of the driven vehicle-steps)."""
    n = s.get("driven_vehicle_steps") or 0
    if not n:
        return "no driven vehicle-steps"
    pct = {k: 100.0 * s[f"{k}_vehicle_steps"] / n for k in SHARES}
    cmd = s.get("commanded_vehicle_steps") or 0
    changed = 100.0 * s["safety_changed_vehicle_steps"] / cmd if cmd else 0.0
    big = changed_by_at_least(s, 0.1)
    big = f" ({100.0 * big / cmd:.1f} % by 0.1 m/s or more)" if cmd and big is not None else ""
    left = left_by(s)
    left = f" (left by v/Δv/s: {left} %)" if left else ""
    in_range = learned_of_in_range(s)
    in_range = f" ({in_range} % of those with a leader in its range)" if in_range else ""
    return (f"learned {pct['learned']:.1f} %{in_range}, blended {pct['blended']:.1f} %, outside "
            f"the domain {pct['out_of_domain']:.1f} %{left}, free road {pct['free_road']:.1f} %, "
            f"approach (SUMO) {pct['approach']:.1f} % of {n} driven vehicle-steps; the safety layer "
            f"changed {changed:.1f} % of {cmd} commands{big}")


def failures(s: dict, fail_on: list[str], min_gap: float = 0.5) -> list[str]:
    """What in summary ``s`` breaks the ``--fail-on`` checks (empty: passed)."""
    out = []
    checks = {
        "collision": (s["collisions"], "collisions"),
        "speed-limit": (s["speed_limit_violations"], "vehicle-steps above the allowed speed"),
        "red-light": (s["red_light_violations"], "red-light violations"),
        "emergency-braking": (s["emergency_brakings"], "vehicle-steps braking beyond decel"),
        "teleport": (s["teleports"], "teleports"),
    }
    for name in fail_on:
        if name == "min-gap":
            g = s["min_bumper_gap_m"]
            if g is not None and g < min_gap:
                out.append(f"minimum bumper gap {g:.2f} m < {min_gap} m")
        elif checks[name][0]:
            out.append(f"{checks[name][0]} {checks[name][1]}")
    return out


def write_outputs(out: Path, res: ScenarioResult) -> dict:
    from . import plots
    out.mkdir(parents=True, exist_ok=True)
    s = summary(res)
    if len(res.samples) and not plots.have_matplotlib():
        s["timespace"] = {"skipped": "matplotlib is not installed (apt-get install "
                                     "python3-matplotlib, or pip install 'platoon-bridge[plots]')"}
        print(f"platoon_bridge: no timespace.png: {s['timespace']['skipped']}", file=sys.stderr)
    elif len(res.samples):
        vmax = column_max(res.samples, 2) or 1.0
        ring = res.loop
        ylabel = "position along the ring (m)" if ring else "network x coordinate (m)"
        title = (f"{res.config.name}: time-space diagram, {s.get('model', '?')} "
                 f"(mean speed {s.get('mean_speed_mps', float('nan')):.2f} m/s, "
                 f"{s.get('collisions', 0)} collisions)")
        write_bytes_atomically(out / "timespace.png",
                               plots.time_space_png(res.samples, res.end, res.x_len or 1.0, vmax,
                                                    title=title, ylabel=ylabel))
        s["timespace"] = {"file": "timespace.png", "x": "time 0..%g s" % res.end,
                          "y": ("position along the ring 0..%.1f m" % res.x_len
                                if res.loop else
                                "network x coordinate 0..%.0f m" % res.x_len),
                          "colour": f"speed, red 0 m/s to green {vmax:.1f} m/s"}
    write_atomically(out / "summary.json", lambda f: f.write(json.dumps(s, indent=2) + "\n"))
    return s


def print_summary(s: dict) -> None:
    print(f"{Path(s['config']).name}: model {s['model']} driving {s['driven_vtypes'] or 'nothing'} "
          f"({s['backend']}, {s['sumo_version']}, step {s['dt_s']:g} s)")
    print(f"  steps {s['steps']}, departed {s['departed']}, arrived {s['arrived']}, "
          f"driven {s['driven_vehicles']}")
    ff = s["free_flow_speed_mps"]
    gap = s["min_bumper_gap_m"]
    print(f"  mean speed {s['mean_speed_mps']:.2f} m/s, free-flow speed "
          f"{'-' if ff is None else f'{ff:.2f}'} m/s, speed sd {s['speed_std_mps']:.2f} m/s, "
          f"max flow {s['max_flow_veh_per_h']:.0f} veh/h, stops {s['stops']}")
    print(f"  collisions {s['collisions']}, teleports {s['teleports']}, speed-limit violations "
          f"{s['speed_limit_violations']}, red-light violations {s['red_light_violations']}, "
          f"min bumper gap {'-' if gap is None else f'{gap:.2f}'} m, max decel "
          f"{s['max_decel_mps2']:.2f} m/s², emergency brakings {s['emergency_brakings']}"
          + (f" ({s['emergency_brakings_commanded']} ending a commanded step)"
             if s["driven_vehicles"] else ""))
    if s["driven_vehicles"]:
        print(f"  {shares_line(s)}")
    if not s["complete"]:
        print(f"  INCOMPLETE: server lost at step {s['server_lost']['step']}; SUMO drove the rest")

"""``scenario``: any .sumocfg, the vehicles of chosen vTypes driven by the server.

The server's *drop-in* driving does what SUMO's own car-following models do (see
``crates/core/src/drive.rs``): the learned model drives inside its operating domain, IDM with the
vehicle's own parameters outside it (free road included), the answer respects the vType's accel,
decel and emergencyDecel and the allowed speed, and a safe-speed cap keeps every vehicle able to
stop behind its leader or a stop point. Each simulation step, for every driven vehicle, the bridge
reads and sends:

- its speed, ``vehicle.getAllowedSpeed`` (min(vType maxSpeed, lane limit × speedFactor)), its
  vType's accel, decel, emergencyDecel, minGap and tau (read once per vType);
- its leader from ``vehicle.getLeader(id, LOOKAHEAD)``: SUMO's gap is bumper to bumper *minus the
  follower's minGap* (FACTS.md), so spacing = gap + minGap + leader length, with the leader's true
  length and decel (the server shows a model trained on cars every leader at its true gap);
- a *stop point*: the stop line of the next traffic light when it is red (or yellow, where the
  vehicle can still stop at its decel), and the end of its lane when the lane ends before its route
  can continue (a lane drop: it must change lanes first); the server treats it as a standing
  obstacle.

Driven vehicles get speed mode 0, because SUMO's safe-speed check *is* the vType's own
car-following model (with an IDM vType, speed mode 31 caps every answer at IDM's): the server's
layer takes its place, with right of way at junctions (``_RightOfWay``), the limits ahead
(``_LimitsAhead``) and the vehicles' stops (``_Stops``). SUMO keeps their lane changing, and the
speed advice of its lane-change model reaches them as a lower allowed speed: no overtaking on the
right above 60 km/h (``_NoOvertakingRight``), making room for a vehicle that must merge and
slowing an urgent merger (``_Merging``). The user's configuration stands: the step length (any:
the model decides at its own dt), the collision action, teleports, warnings.

Every run measures, for the vehicles of the driven vTypes (also in a ``--sumo-only`` run, where SUMO
drives them, so that the two compare): collisions, speed-limit violations, red-light violations,
the minimum bumper gap, decelerations beyond the vType's decel (emergency brakings), the
free-flow speed (speed samples without a leader within FREE_GAP m, no red light or lane end to
stop at, and no junction within FREE_GAP m that the vehicle must yield at), the
flow per edge and the mean speed.
"""

from __future__ import annotations

import bisect
import json
import math
import re
import sys
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from .client import IdMap, Session
from .controller import ServerDriver
from .errors import UsageError
from .output import write_atomically, write_bytes_atomically
from .resources import shipped
from .sim import NEUTRAL_FLAGS, Sumo

SCENARIOS = shipped("scenarios")
SHIPPED = {p.parent.name: p for p in sorted(SCENARIOS.glob("*/*.sumocfg"))}
LOOKAHEAD = 250.0
FREE_GAP = 150.0    # m: a vehicle without a leader this close drives freely (free-flow speed)
STOP_BELOW = 0.1    # m/s: a vehicle counts as stopped below this speed …
MOVING_ABOVE = 1.0  # … after having moved faster than this since its last stop
LOGGED_EVENTS = 10  # emergency brakings written to stderr per run (all are counted)
SPEED_TOLERANCE = 1e-3  # m/s above the allowed speed before a step counts as a violation
MINOR_LINKS = set("ms=")  # SUMO link states that must yield: minor, stop sign, all-way stop
IMPATIENCE_S = 180.0  # s of waiting after which a yielding vehicle is fully impatient (SUMO's
                      # --time-to-impatience default)
PRIORITY_LINKS = set("M")  # ... and the one that has priority over them (unsignalised major link)
FOE_VISIBILITY_M = 4.5  # m before a minor link's stop line from which its foes are seen (SUMO's
                        # default connection visibility for unprioritised links)
HALT_LINKS = set("s=")  # link states that need a halt before entering: stop sign, all-way stop
PERSON_MARGIN_M = 2.0   # m of a crossing either side of a vehicle's path kept free of persons
_CROSSING = re.compile(r"^:.+_c\d+_\d+$")   # SUMO's ids of pedestrian crossing lanes
YIELD_GAP_S = 1.0     # s kept between a driven vehicle on a minor link and a priority foe (SUMO's
                      # jmTimegapMinor default)
SIGNAL_GREEN_MINOR = set("go")  # a permissive green, a blinking (off) light: yield
SIGNAL_GREEN_MAJOR = set("GO")  # a protected green, a light switched off with priority
RED = set("rRu")    # SUMO's signal states that forbid passing (u = red-yellow)
YELLOW = set("yY")
FAIL_ON = ("collision", "speed-limit", "red-light", "emergency-braking", "teleport", "min-gap")
# Who drove a driven vehicle-step (summary's share accounting): the learned model at full
# weight, blended with the fallback, the fallback alone behind a leader or stop point (outside
# the model's domain), the free-road law (no leader, no stop point), and — in the ``sumo``
# design only — SUMO's own model approaching a junction or a stop, or in a merge.
SHARES = ("learned", "blended", "out_of_domain", "free_road", "approach")
DESIGNS = ("bridge", "sumo")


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


def _lefthand(cfg: Path) -> bool:
    """Whether the configuration's network drives on the left (``<net lefthand="true">``);
    False when the network cannot be read here (SUMO reports that itself)."""
    net = _cfg_value(cfg, "net-file")
    if not net:
        return False
    try:
        for _, el in ET.iterparse(cfg.parent / net, events=("start",)):
            return el.get("lefthand", "false").lower() == "true"
    except (OSError, ET.ParseError):
        return False
    return False


def step_length(cfg: Path) -> float:
    v = _cfg_value(cfg, "step-length")
    return float(v) if v else 1.0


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
    samples: list[tuple[float, float, float]] = field(default_factory=list)  # (t, x, v)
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
    # and per driven vType (the ``sumo`` design; the ``bridge`` design sets speed mode 0).
    commanded_steps: int = 0
    sumo_changed: dict = field(default_factory=dict)
    sumo_changed_by_vtype: dict = field(default_factory=dict)
    # Answers the server's frame changed (its limits; in the bridge design also its safe speed).
    server_limited: int = 0
    # Vehicle-steps above the allowed speed that ended a step the model commanded (sumo design;
    # the others ended a step SUMO's own model drove).
    commanded_speed_violations: int = 0
    design: str = "bridge"
    sumo_calls: int = 0   # Python calls into SUMO (counted runs only: bench)


def run(cfg: Path, session: Session | None, vtypes: list[str], end: float | None = None,
        use_traci: bool = False, seed: int = 42, on_server_loss: str = "fail", log=None,
        record: bool = True, leader_length_as: float | None = None,
        sumo_args: list[str] | None = None, design: str = "sumo",
        twin: bool = False, count_calls: bool = False) -> ScenarioResult:
    """Runs ``cfg``; ``session=None`` leaves every vehicle to SUMO (the baseline), measured alike.
    ``design``: ``bridge`` (speed mode 0, the bridge's rules) or ``sumo`` (SUMO keeps its rules,
    :mod:`platoon_bridge.sumo_rules`; ``twin``: its bounding twins). ``sumo_args``: more SUMO
    options (outputs, …)."""
    if design == "sumo":
        from . import sumo_rules
        return sumo_rules.run(cfg, session, vtypes, end, use_traci, seed, on_server_loss, log,
                              record, leader_length_as, sumo_args, twin, count_calls)
    if design != "bridge":
        raise UsageError(f"--design {design}: one of {', '.join(DESIGNS)}")
    cfg_end = _cfg_value(cfg, "end")
    end = end if end is not None else (float(cfg_end) if cfg_end else 3600.0)
    args = ["-c", str(cfg), "--seed", str(seed), "--end", repr(end), *(sumo_args or [])]
    sumo = Sumo(args, use_traci=use_traci, base_flags=NEUTRAL_FLAGS, count_calls=count_calls)
    log = log or (lambda msg: print(msg, file=sys.stderr))
    try:
        res = _run(sumo, cfg, session, vtypes, end, on_server_loss, log, record, leader_length_as)
        res.sumo_calls = sumo.calls
        return res
    finally:
        sumo.close()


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


def _can_stop(v: float, dist: float, decel: float, min_gap: float, dt: float) -> bool:
    """Whether braking at ``decel`` stops the vehicle ``min_gap`` before a line ``dist`` ahead:
    the server's safe speed (crates/core drive.rs) for a standing obstacle asks for no more."""
    room = dist - min_gap
    if room <= 0.0:
        return v <= 0.0
    v_safe = (-decel * dt + math.sqrt((decel * dt) ** 2 + 8.0 * decel * room)) / 2.0
    return v_safe >= v - decel * dt - 1e-9


class _Route:
    """What ``getBestLanes`` says of a driven or observed vehicle's way on its lane, read once per
    vehicle and lane (it changes with the lane; a reroute is seen from the next lane on): the
    next lane of its route, how far it can drive from this lane's start without changing lanes,
    and how far the best lane reaches. Shared by the lane-end stop point, the right of way and
    the limits ahead, so that each vehicle costs one call per lane it drives on."""

    def __init__(self, V):
        self.V = V
        self.cache: dict[tuple[str, str], tuple[str | None, float | None, float]] = {}
        self.best: dict[tuple[str, str], tuple[str, str | None] | None] = {}
        self.lanes: dict[str, list[str]] = {}

    def on(self, vid: str, lane: str) -> tuple[str | None, float | None, float]:
        key = (vid, lane)
        got = self.cache.get(key)
        if got is None:
            nxt, here, reach = None, None, 0.0
            best = None
            for b in self.V.getBestLanes(vid):
                reach = max(reach, b[1])
                if b[0] == lane:
                    here = b[1]
                    if len(b[5]) > 1:
                        nxt = b[5][1]
                if b[3] == 0 and best is None:   # bestLaneOffset 0: a lane the route goes on
                    best = (b[0], b[5][1] if len(b[5]) > 1 else None)
            got = self.cache[key] = (nxt, here, reach)
            self.best[key] = best
            self.lanes.setdefault(vid, []).append(lane)
        return got

    def best_lane(self, vid: str, lane: str) -> tuple[str, str | None] | None:
        """A lane of this edge on which the route continues, and its next lane (read with
        :meth:`on`)."""
        self.on(vid, lane)
        return self.best.get((vid, lane))

    def forget(self, vid: str) -> None:
        for lane in self.lanes.pop(vid, ()):
            self.cache.pop((vid, lane), None)
            self.best.pop((vid, lane), None)


def _stop_distance(V, vid: str, v: float, lim: tuple, lane: str, pos: float, lane_len: float,
                   committed: set, dt: float, has_tls: bool = True, now: float = 0.0,
                   next_switch=None, upcoming=None,
                   route: _Route | None = None) -> tuple[float, tuple | None, float, float]:
    """The nearest point ahead the vehicle must stop before (inf if none), the next traffic
    light as (tls id, link index, distance, state) for the red-light check, and the line the
    vehicle is committed to cross with the time left before red (inf, inf if none).

    A red light is a stop point; so is a yellow one, unless the vehicle could not stop before its
    line at its decel when it first saw it yellow: then, as in SUMO, it is committed to pass
    (``committed`` holds (vehicle, tls, link)) and the server makes it cross before the light's
    next switch (``next_switch(tls)``, the red) — until the light turns red while it can still
    stop at its emergency decel (SUMO's "brake hard to avoid passing a red light")."""
    _, decel, edecel, mingap, _, _ = lim
    stop = math.inf
    pass_d = pass_t = math.inf
    tls = V.getNextTLS(vid) if has_tls else ()
    nxt = tuple(tls[0]) if tls else None
    if nxt is not None and nxt[2] < LOOKAHEAD:
        dist, state = nxt[2], nxt[3]
        if upcoming is not None:
            # SUMO switches a light at the start of the step it is due in: a switch due now
            # already governs the coming step, which is the one being decided.
            state = upcoming(nxt[0], nxt[1], state)
        key = (vid, nxt[0], nxt[1])
        if state in YELLOW and key not in committed and not _can_stop(v, dist, decel, mingap, dt):
            committed.add(key)
        if state in RED and key in committed and _can_stop(v, dist, edecel, 0.0, dt):
            committed.discard(key)
        if (state in RED or state in YELLOW) and key not in committed:
            stop = max(0.0, dist)
        elif state in YELLOW and next_switch is not None and dist >= 0.0:
            # SUMO switches lights at the start of a step: a switch due at `now` already acts
            # on the coming step, so the time left may be 0 (no step left to cross in).
            pass_d, pass_t = dist, max(next_switch(nxt[0]) - now, 1e-3)
    if lane_len - pos < LOOKAHEAD and not lane.startswith(":"):
        _, here, reach = (route or _Route(V)).on(vid, lane)
        if here is not None and here < reach - 1e-6:   # this lane ends before the best one does
            stop = min(stop, max(0.0, here - pos))
    return stop, nxt, pass_d, pass_t


def _time_to(s: float, v: float, a: float, vmax: float) -> float:
    """Seconds to cover ``s`` m from speed ``v``, accelerating at ``a`` up to ``vmax``."""
    if s <= 0.0:
        return 0.0
    vmax = max(vmax, v, 0.1)
    if a <= 0.0:
        return s / max(v, 0.1)
    t_up = (vmax - v) / a
    s_up = v * t_up + 0.5 * a * t_up * t_up
    if s <= s_up:
        return (-v + math.sqrt(v * v + 2.0 * a * s)) / a
    return t_up + (s - s_up) / vmax


class _Lanes:
    """What does not change about a lane during a run, read from SUMO once: its length, its
    speed limit, the lanes its links lead to. Shared by the loop and the junction helpers."""

    def __init__(self, L):
        self.L = L
        self.lengths: dict[str, float] = {}
        self.limits: dict[str, float] = {}
        self.next: dict[str, tuple[str, ...]] = {}

    def length(self, lane: str) -> float:
        n = self.lengths.get(lane)
        if n is None:
            n = self.lengths[lane] = self.L.getLength(lane)
        return n

    def max_speed(self, lane: str) -> float:
        x = self.limits.get(lane)
        if x is None:
            x = self.limits[lane] = self.L.getMaxSpeed(lane)
        return x

    def successors(self, lane: str) -> tuple[str, ...]:
        got = self.next.get(lane)
        if got is None:
            got = self.next[lane] = tuple(link[0] for link in self.L.getLinks(lane))
        return got


def _crossing(a, b) -> tuple[float, float] | None:
    """The first point where polyline ``a`` crosses polyline ``b`` (lists of (x, y)), as the
    distances along ``a`` and along ``b``; None if they do not cross (a common end, as in a merge
    into one lane, or a common start, as in a diverge, does not count)."""
    sa = 0.0
    for i in range(len(a) - 1):
        (ax, ay), (bx, by) = a[i], a[i + 1]
        dax, day = bx - ax, by - ay
        la = math.hypot(dax, day)
        sb = 0.0
        for j in range(len(b) - 1):
            (cx, cy), (ex, ey) = b[j], b[j + 1]
            dbx, dby = ex - cx, ey - cy
            lb = math.hypot(dbx, dby)
            den = dax * dby - day * dbx
            if abs(den) > 1e-9:
                u = ((cx - ax) * dby - (cy - ay) * dbx) / den
                w = ((cx - ax) * day - (cy - ay) * dax) / den
                eps = 1e-6
                ends = (i == len(a) - 2 and u > 1 - eps) and (j == len(b) - 2 and w > 1 - eps)
                starts = (i == 0 and u < eps) and (j == 0 and w < eps)
                if -eps <= u <= 1 + eps and -eps <= w <= 1 + eps and not ends and not starts:
                    return sa + max(0.0, min(1.0, u)) * la, sb + max(0.0, min(1.0, w)) * lb
            sb += lb
        sa += la
    return None


class _RightOfWay:
    """Right of way at junctions, for driven vehicles.

    SUMO's own check is off for them (speed mode 0), so the bridge does what SUMO's junction
    model does, judging gaps at the conflict point of the two paths (``_conflict``): no driven
    vehicle enters while a vehicle on a conflicting internal lane has not cleared the conflict
    area YIELD_GAP_S before it gets there, or while a person on a crossing in its way is within
    PERSON_MARGIN_M of its path. One on a link that must yield — unsignalised minor links
    (``m``; stop signs ``s`` and all-way stops ``=`` after a halt) and permissive greens (``g``,
    the light's state read each step) — approaches slowly enough to stop until FOE_VISIBILITY_M
    from the line (not at lights), and enters only if each foe with priority on its own route
    leaves the conflict area before it arrives or arrives YIELD_GAP_S after it has left, with
    SUMO's impatience after waiting; a turn across the opposite stream enters when its first
    part is free and yields at SUMO's waiting point inside the junction. Otherwise the entry (or
    the waiting point) is a stop point. Arrival and crossing times assume the vehicle
    accelerates at its accel up to its allowed speed and the foes keep their speed. Only lanes
    with such links cost anything."""

    def __init__(self, E, L, edges, route: _Route, lanes: _Lanes, TL=None, P=None):
        self.L, self.route, self.lanes, self.TL = L, route, lanes, TL
        self.E, self.P = E, P
        self.walkers: dict[str, list[float]] = {}   # crossing lane → persons' positions, this step
        self.walkers_step = None
        # Links controlled by a traffic light: via lane → (light, link index). Their state is
        # the light's, read each step; a permissive green ("g") must yield like "m".
        self.signal: dict[str, tuple[str, int]] = {}
        if TL is not None:
            for tls in TL.getIDList():
                for k, group in enumerate(TL.getControlledLinks(tls)):
                    for (_in, _out, via) in group:
                        if via:
                            self.signal[via] = (tls, k)
        self.links: dict[str, dict[str, tuple[str, str, float]]] = {}
        for e in edges:
            for i in range(E.getLaneNumber(e)):
                lane = f"{e}_{i}"
                m = {to: (via, state, length)
                     for (to, _prio, _open, _foe, via, state, _dir, length) in L.getLinks(lane)}
                if any(state in MINOR_LINKS or state in PRIORITY_LINKS or via in self.signal
                       for (via, state, _) in m.values()):
                    self.links[lane] = m
        self.states: dict[str, str] = {}   # light → its state this step
        self.states_step = None
        self.foes: dict[tuple[str, str], tuple[tuple[str, ...], tuple[str, ...]]] = {}
        self.seen: dict[str, list[tuple[str, float, float, float, float]]] = {}
        self.accels: dict[str, float] = {}
        self.vias: dict[str, dict[str, str]] = {}
        self.statics: dict[str, dict[str, str]] = {}
        self.seconds: dict[str, tuple[str, str, float, str] | None] = {}
        self.conflicts: dict[tuple[str, str], tuple[tuple[float, float], tuple[float, float]]] = {}
        self.wait: dict[str, float] = {}
        self.halted: dict[str, str] = {}  # vehicle → the lane at whose end it last halted
        self.step = None

    def _vehicles(self, V, lane: str, now: float) -> list[tuple[str, float, float, float, float]]:
        """(id, distance to the lane's end, speed, decel, length) of the vehicles on ``lane``,
        read once a step."""
        if self.step != now:
            self.seen.clear()
            self.step = now
        got = self.seen.get(lane)
        if got is None:
            n = self.lanes.length(lane)
            got = self.seen[lane] = [(f, n - V.getLanePosition(f), V.getSpeed(f), V.getDecel(f),
                                      V.getLength(f))
                                     for f in self.L.getLastStepVehicleIDs(lane)]
        return got

    def stop(self, V, vid: str, lane: str, pos: float, lane_len: float, v: float,
             allowed: float, lim: tuple, now: float, dt: float) -> float:
        """The distance to the junction's entry (or to the waiting point inside it) if the
        vehicle must wait there, else inf."""
        inner = lane.startswith(":")
        links = None if inner else self.links.get(lane)
        second = self._second(lane) if inner else None
        if links is None and second is None:
            return math.inf
        # Waiting time as SUMO counts it: time spent below 0.1 m/s, reset when it moves.
        self.wait[vid] = self.wait.get(vid, 0.0) + dt if v < 0.1 else 0.0
        accel, decel, _, mingap, _, length = lim
        d = lane_len - pos
        if d > v * v / (2.0 * decel) + 3.0 * v + mingap + 20.0:
            return math.inf   # not yet within reach of its braking distance
        turn = None
        signalised = lane in self.signal   # (on the first part of a turn)
        if second is not None:
            # On the first part of a turn that crosses the opposite stream (SUMO's internal
            # junction): its end is the waiting point, the second part yields as a minor link.
            via, state, link_len, nxt = second
            state = state if state in MINOR_LINKS else "m"
            foes = self._turn_foes(lane, via)
        else:
            nxt = self.route.on(vid, lane)[0]
            link = links.get(nxt) if nxt else None
            if link is None:
                return math.inf
            via, state, link_len = link
            signalised = via in self.signal
            state = self._state(via, state, now)
            if state in SIGNAL_GREEN_MINOR:
                state = "m"      # a permissive green yields as an unsignalised minor link does
            elif state in SIGNAL_GREEN_MAJOR:
                state = "M"
            if state not in MINOR_LINKS and state not in PRIORITY_LINKS:
                return math.inf  # red, yellow: the light's stop point (or no junction rule)
            turn = self._second(via) if state in MINOR_LINKS and via else None
            fk = (lane, nxt)
            foes = self.foes.get(fk)
            if foes is None:
                inside = set(self.L.getInternalFoes(via)) if via else set()
                # The foe lanes with a way through a conflicting internal lane; whether that way
                # has priority over this one is decided when a foe comes (a light's state
                # changes).
                approach = tuple(sorted(
                    f for f in set(self.L.getFoes(lane, nxt))
                    if any(v_f in inside for (_t, _p, _o, _h, v_f, _st, _d, _l)
                           in self.L.getLinks(f))))
                foes = self.foes[fk] = (approach, tuple(sorted(inside)))
        approach, inside = foes
        if second is None and turn is not None:
            # A turn across the opposite stream: it yields at the waiting point inside the
            # junction, not at the line. Entering needs the first part's way free; then the
            # second part decides, its foes judged from the waiting point.
            first = self._decide(V, vid, lane, d, v, allowed, lim, now, dt, via, "M", link_len,
                                 approach, inside)
            if first != math.inf:
                return first
            via2, state2, len2, _to = turn
            foes2 = self._turn_foes(via, via2)
            return self._decide(V, vid, lane, d + self.lanes.length(via), v, allowed, lim, now, dt,
                                via2, state2 if state2 in MINOR_LINKS else "m", len2, *foes2,
                                crawl=not signalised)
        if not via:
            return math.inf
        return self._decide(V, vid, lane, d, v, allowed, lim, now, dt, via, state, link_len,
                            approach, inside, crawl=not signalised)

    def _turn_foes(self, via: str, via2: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """Approach lanes and internal lanes in conflict with the second part ``via2`` of a turn."""
        fk = (via, via2)
        foes = self.foes.get(fk)
        if foes is None:
            inside = set(self.L.getInternalFoes(via2))
            approach = tuple(sorted(f for f, m in self.links.items()
                                    if any(w in inside for (w, _st, _l) in m.values())))
            foes = self.foes[fk] = (approach, tuple(sorted(inside)))
        return foes

    def _decide(self, V, vid: str, lane: str, d: float, v: float, allowed: float, lim: tuple,
                now: float, dt: float, via: str, state: str, link_len: float,
                approach: tuple[str, ...], inside: tuple[str, ...], crawl: bool = True) -> float:
        """The stop distance ``d`` if the vehicle must wait before the path ``via`` (link state
        ``state``, length ``link_len``) with these foes, else inf. ``crawl``: approach slowly
        until the foes are in view (unsignalised minor links; not at a permissive green, whose
        foes a driver sees across the junction)."""
        nxt = self._target(via)
        accel, decel, _, mingap, _, length = lim
        # A vehicle that can no longer stop before the junction at its decel keeps going unless
        # it would meet a foe in the conflict area outright: the safety gaps are for the choice
        # to enter, not a reason to brake harder than decel (SUMO's drivers commit likewise).
        gap = 0.0 if not _can_stop(v, d, decel, mingap, dt) else YIELD_GAP_S

        def window(s_in: float, s_out: float) -> tuple[float, float]:
            # When this vehicle's front reaches s_in and its back leaves s_out (metres into the
            # junction), accelerating at accel up to the allowed speed.
            return (_time_to(d + s_in, v, accel, allowed),
                    _time_to(d + s_out + length, v, accel, allowed))

        # Never into a junction while a conflicting path in it is taken (priority or not: SUMO's
        # vehicles do not drive into a foe inside the junction either): a vehicle on a
        # conflicting internal lane blocks this one until its back has left the conflict area,
        # YIELD_GAP_S before this vehicle's front gets there. One standing short of the conflict
        # area (waiting itself) does not.
        for f in inside:
            if self.P is not None and _CROSSING.match(f):
                # A pedestrian crossing in this vehicle's way: no entry while a person is on it
                # within PERSON_MARGIN_M of this path (only in the path itself for a vehicle that
                # can no longer stop at decel). Driven cars ran into 26 persons where SUMO's own
                # ran into 9 on a generated grid with sidewalks and crossings.
                (s_e, w_e), (s_f, w_f) = self._conflict(via, link_len, f)
                margin = PERSON_MARGIN_M if gap > 0.0 else 0.0
                if any(abs(p - s_f) < w_f + margin for p in self._walkers(f, now)):
                    return max(0.0, d)
                continue
            if self.L.getLastStepVehicleNumber(f) == 0:
                continue
            (s_e, w_e), (s_f, w_f) = self._conflict(via, link_len, f)
            t_in, _ = window(s_e - w_e, s_e + w_e)
            n = self.lanes.length(f)
            vmax_f = self.lanes.max_speed(f)
            for fid, df, vf, _bf, lf in self._vehicles(V, f, now):
                front = n - df
                if front - lf > s_f + w_f:
                    continue        # its back is past the conflict area
                if vf < 0.1 and front < s_f - w_f:
                    continue        # waiting before it
                # It clears at its accel (it has entered: nothing in the junction holds it).
                t_clear = _time_to(s_f + w_f + lf - front, vf, self._accel(V, fid), vmax_f)
                if t_clear + gap > t_in:
                    return max(0.0, d)
        if state in PRIORITY_LINKS:
            return math.inf
        # SUMO's approach to a link that must yield: slow enough to stop at the line until the
        # foe lanes are in view (FOE_VISIBILITY_M before it), then go if the gaps allow; at a
        # stop sign or all-way stop, only after a halt there.
        if crawl and d > FOE_VISIBILITY_M and gap > 0.0:
            return max(0.0, d)
        if v < 0.1:
            self.halted[vid] = lane
        if state in HALT_LINKS and self.halted.get(vid) != lane:
            return max(0.0, d)
        # SUMO's impatience: the longer a vehicle has waited, the more it counts on a priority
        # foe that can still stop braking for it (up to the foe's full decel after
        # IMPATIENCE_S of waiting), so that a dense major stream does not block it forever.
        w = self.wait.get(vid, 0.0)
        impatience = min(1.0, w / IMPATIENCE_S)
        for f in approach:
            for fid, df, vf, bf, lf in self._vehicles(V, f, now):
                if vf < 0.1:
                    continue   # standing: it will not be at the junction before it moves
                if impatience > 0.0 and vf * vf / (2.0 * impatience * bf) < df - 1.0:
                    continue   # it can stop before the junction, braking at impatience × decel
                # The foe's own way through the junction (its route), if it conflicts.
                f_nxt = self.route.on(fid, f)[0]
                f_via = self._via(f, f_nxt)
                if f_via is not None and f_via not in inside:
                    continue
                if not self._has_priority(f, f_via, inside, now):
                    continue   # its way must yield (or is red) itself
                if f_via is None:   # route unknown here: the whole junction, on either side
                    (s_e, w_e), (s_f, w_f) = (link_len / 2, link_len / 2), (link_len / 2,
                                                                              link_len / 2 + 5.0)
                    merge = False
                else:
                    (s_e, w_e), (s_f, w_f) = self._conflict(via, link_len, f_via)
                    merge = self._target(f_via) == nxt
                t_in, t_out = window(s_e - w_e, s_e + w_e)
                tf_in = (df + s_f - w_f) / vf
                tf_out = (df + s_f + w_f + lf) / vf
                # SUMO's MSLink::blockedByFoe: the foe must arrive YIELD_GAP_S after this vehicle
                # has left, or have left before it arrives (by YIELD_GAP_S too where both go to
                # the same lane: the one behind must not run into the other).
                behind = gap if merge else 0.0
                if tf_in < t_out + gap and tf_out + behind > t_in:
                    return max(0.0, d)
        return math.inf

    def _walkers(self, crossing: str, now: float) -> list[float]:
        """Positions along ``crossing`` (a crossing lane) of the persons on it, once a step."""
        if self.walkers_step != now:
            self.walkers.clear()
            self.walkers_step = now
        got = self.walkers.get(crossing)
        if got is None:
            P = self.P
            got = self.walkers[crossing] = [
                P.getLanePosition(pid) for pid in self.E.getLastStepPersonIDs(
                    crossing.rpartition("_")[0])]
        return got

    def _second(self, via: str) -> tuple[str, str, float, str] | None:
        """For an internal lane that ends at an internal junction (a turn across the opposite
        stream): the second internal lane, its link's state, its length and the lane it leads
        to; None otherwise."""
        got = self.seconds.get(via, False)
        if got is False:
            got = None
            for (to, _p, _o, _h, v2, st, _d, _l) in self.L.getLinks(via):
                if v2:
                    got = (v2, st, self.lanes.length(v2), to)
            self.seconds[via] = got
        return got

    def _state(self, via: str | None, static: str, now: float) -> str:
        """A link's state now: its light's for a signalised link, else ``static``."""
        sig = self.signal.get(via) if via else None
        if sig is None:
            return static
        if self.states_step != now:
            self.states.clear()
            self.states_step = now
        st = self.states.get(sig[0])
        if st is None:
            st = self.states[sig[0]] = self.TL.getRedYellowGreenState(sig[0])
        return st[sig[1]] if 0 <= sig[1] < len(st) else static

    def _accel(self, V, vid: str) -> float:
        x = self.accels.get(vid)
        if x is None:
            x = self.accels[vid] = V.getAccel(vid)
        return x

    def _has_priority(self, f: str, f_via: str | None, inside: tuple[str, ...],
                      now: float) -> bool:
        """Whether the foe on lane ``f`` going through ``f_via`` has priority now (a major link,
        a major green); with its way unknown, whether any of its conflicting ways has."""
        ways = self.statics.get(f)
        if ways is None:
            ways = self.statics[f] = {via: st for (_t, _p, _o, _h, via, st, _d, _l)
                                      in self.L.getLinks(f) if via}
        vias = (f_via,) if f_via is not None else tuple(v for v in ways if v in inside)
        for v in vias:
            st = self._state(v, ways.get(v, ""), now)
            if st in PRIORITY_LINKS or st in SIGNAL_GREEN_MAJOR:
                return True
        return False

    def _via(self, lane: str, nxt: str | None) -> str | None:
        """The internal lane from ``lane`` to ``nxt`` (None if unknown)."""
        if not nxt:
            return None
        m = self.vias.get(lane)
        if m is None:
            m = self.vias[lane] = {to: via for (to, _p, _o, _h, via, _s, _d, _l)
                                   in self.L.getLinks(lane)}
        return m.get(nxt) or None

    def _target(self, via: str) -> str | None:
        nxt = self.lanes.successors(via)
        return nxt[0] if nxt else None

    def _conflict(self, via: str, link_len: float, foe_via: str
                  ) -> tuple[tuple[float, float], tuple[float, float]]:
        """Where the paths of internal lanes ``via`` and ``foe_via`` cross, as (centre, half
        length) of the conflict area along each, in metres from each internal lane's start:
        the first crossing of their centre lines, half a foe lane's width (plus 0.5 m) either
        side. Where the lines do not cross (a merge into the same lane, or a path that goes on
        through a second internal lane), the whole of each path."""
        key = (via, foe_via)
        got = self.conflicts.get(key)
        if got is None:
            hit = _crossing(self.L.getShape(via), self.L.getShape(foe_via))
            n_f = self.lanes.length(foe_via)
            if hit is None:
                got = ((link_len / 2, link_len / 2), (n_f / 2, n_f / 2))
            else:
                half_f = self.L.getWidth(foe_via) / 2 + 0.5
                half_e = self.L.getWidth(via) / 2 + 0.5
                got = ((hit[0], half_f), (hit[1], half_e))
            self.conflicts[key] = got
        return got

    def minor_ahead(self, vid: str, lane: str, d: float) -> bool:
        """Whether the vehicle's route crosses a junction on a link that must yield (``ms=``)
        at the end of ``lane``, ``d`` m ahead, within FREE_GAP: such a vehicle is not in free
        flow (it may slow for foes), whoever drives it."""
        links = self.links.get(lane)
        if links is None or d > FREE_GAP:
            return False
        nxt = self.route.on(vid, lane)[0]
        link = links.get(nxt) if nxt else None
        return link is not None and link[1] in MINOR_LINKS

    def forget(self, vid: str) -> None:
        self.wait.pop(vid, None)
        self.accels.pop(vid, None)
        self.halted.pop(vid, None)


class _LimitsAhead:
    """The speed limits of the lanes just ahead, for driven vehicles: SUMO's own vehicles slow
    down *before* a lower limit (a speed-limit sign, a turn's internal lane), while
    `getAllowedSpeed` tells only the current lane's. For each lane ahead on the route within
    braking reach (the junction's internal lanes from any lane of this edge onto the route's next
    edge, then the next edge's lanes they lead to), the speed from which the
    vehicle can still slow at its decel to that lane's allowed speed (limit × speedFactor,
    ≤ maxSpeed) by the time it gets there; the server receives the lowest as the allowed speed."""

    def __init__(self, V, L, E, route: _Route, lanes: _Lanes):
        self.V, self.L, self.E, self.route, self.lanes = V, L, E, route, lanes
        self.ahead: dict[tuple[str, str | None], list[tuple[float, str]]] = {}
        self.vehicle: dict[str, tuple[float, float]] = {}

    def cap(self, vid: str, lane: str, pos: float, lane_len: float, v: float, decel: float,
            dt: float, allowed: float) -> float:
        d = lane_len - pos
        if d > v * v / (2.0 * decel) + 3.0 * v * dt + 10.0:
            return allowed
        # Inside a junction its internal lane leads to exactly one lane; elsewhere the route says
        # which edge comes next, and every way from this edge onto it counts: SUMO's lane-change
        # model may take the vehicle to another lane at the last moment, onto a slower way (a
        # truck changed lanes 1.7 m before a 3.6 m/s turn, the way from its lane was 5.7 m/s).
        if lane.startswith(":"):
            key = (lane, None)
        else:
            nxt, here, reach = self.route.on(vid, lane)
            if here is not None and here < reach - 1e-6:
                best = self.route.best_lane(vid, lane)   # this lane does not go on: that one does
                nxt = best[1] if best is not None else None
            if not nxt:
                return allowed
            key = (lane.rpartition("_")[0], nxt.rpartition("_")[0])
        ahead = self.ahead.get(key)
        if ahead is None:
            ahead = []
            if lane.startswith(":"):
                links = self.L.getLinks(lane)
                ahead = [(0.0, links[0][0])] if links else []
            else:
                edge, nedge = key
                for i in range(self.E.getLaneNumber(edge)):
                    for (to, _p, _o, _h, via, _s, _d, length) in self.L.getLinks(f"{edge}_{i}"):
                        if to.rpartition("_")[0] == nedge:
                            ahead += [(0.0, via), (length, to)] if via else [(0.0, to)]
            self.ahead[key] = ahead
        if not ahead:
            return allowed
        f = self.vehicle.get(vid)
        if f is None:
            f = self.vehicle[vid] = (self.V.getSpeedFactor(vid), self.V.getMaxSpeed(vid))
        factor, vmax = f
        cap = allowed
        for extra, ln in ahead:
            lim = min(vmax, self.lanes.max_speed(ln) * factor)
            if lim < cap:
                # Two steps of margin: the server slows to the allowed speed at ≤ decel per step.
                room = max(0.0, d + extra - 2.0 * v * dt)
                c = math.sqrt(lim * lim + 2.0 * decel * room)
                if c * dt >= d + extra:
                    # At that speed it would be on that lane within the step: its limit now (at
                    # 1 s steps a car 3 m before a 3.5 m/s turn entered it at 3.7 m/s).
                    c = lim
                cap = min(cap, c)
        return cap

    def forget(self, vid: str) -> None:
        self.vehicle.pop(vid, None)


class _NoOvertakingRight:
    """SUMO's rule against overtaking on the right, for driven vehicles.

    SUMO's lane-change models (LC2013, SL2015) keep a vehicle that is not in congested traffic
    (speed ≥ 60 km/h) from passing a slower vehicle on the lane to its left: its lane-change
    model asks for ``vSafe`` = the vType's follow speed behind that neighbour (``vehicle.
    getFollowSpeed``), or, where that would brake harder than decel, no less than
    ``max(v - decel·dt, v_neighbour - 10 km/h)``; never below the neighbour's speed. Speed mode 0
    and ``setSpeed`` override that advice, so the bridge sends it to the server as a lower allowed
    speed (binding, reached at ≤ decel). Without it learned cars overtake on the right, which
    SUMO's own cars do not: in the shipped lane drop they ran 2–4 m/s faster than SUMO's cars on
    the right lanes. Not applied to vTypes that allow it (``lcOvertakeRight`` > 0), to emergency
    vehicles, or on left-hand networks (where the rule mirrors; not modelled)."""

    CONGESTED = 60.0 / 3.6   # m/s: SUMO's MSVehicle::congested() threshold
    HELP_OVERTAKE = 10.0 / 3.6
    NEAR_END_M = 100.0       # m: closer to the lane's end, ask SUMO (the leader may be beyond)

    def __init__(self, V, T, L, E):
        self.V, self.T, self.L, self.E = V, T, L, E
        self.rows: dict[str, list[tuple[float, str]]] = {}   # lane → (back, id), this step
        self.step = None
        self.exempt: dict[str, bool] = {}
        self.has_left: dict[str, bool] = {}

    def _exempt(self, tid: str) -> bool:
        x = self.exempt.get(tid)
        if x is None:
            p = self.T.getParameter(tid, "laneChangeModel.lcOvertakeRight")
            try:
                allowed = float(p) > 0.0 if p else False
            except ValueError:
                allowed = False
            x = self.exempt[tid] = allowed or self.T.getVehicleClass(tid) == "emergency"
        return x

    def _has_left(self, lane: str) -> bool:
        x = self.has_left.get(lane)
        if x is None:
            edge, _, idx = lane.rpartition("_")
            try:
                x = int(idx) + 1 < self.E.getLaneNumber(edge)
            except (ValueError, Exception):
                x = False
            self.has_left[lane] = x
        return x

    def _left_leaders(self, vid: str, lane: str, pos: float, lane_len: float, lim: tuple,
                      now: float, positions: dict, types: "_Types",
                      type_of: dict) -> list[tuple[str, float]]:
        """The leader on the lane to the left, as ``getLeftLeaders`` gives it (the first vehicle
        whose back is not behind this one's back; gap = its back − this front − minGap), read
        from the lane's sorted vehicles once a step: ``getLeftLeaders`` costs 4.8 µs a call,
        five times a plain getter, and is used only near the lane's end, where the leader may
        be on the next edge. ``positions``: lane positions already read this step (vehicle →
        m); those read here are added."""
        if self.step != now:
            self.step = now
            self.rows.clear()
        edge, _, idx = lane.rpartition("_")
        left = f"{edge}_{int(idx) + 1}"
        row = self.rows.get(left)
        if row is None:
            ids = self.L.getLastStepVehicleIDs(left)   # back to front
            row = self.rows[left] = []
            for nid in ids:
                tid = type_of.get(nid) or self.V.getTypeID(nid)
                p = positions.get(nid)
                if p is None:
                    p = positions[nid] = self.V.getLanePosition(nid)
                row.append((p - types.get(tid)[5], nid))
        length, mingap = lim[5], lim[3]
        k = bisect.bisect_left(row, (pos - length - 1e-9, ""))
        if k < len(row):
            back, nid = row[k]
            return [(nid, back - pos - mingap)]
        if lane_len - pos < self.NEAR_END_M:
            return list(self.V.getLeftLeaders(vid))
        return []

    def cap(self, vid: str, tid: str, lane: str, pos: float, lane_len: float, v: float,
            lim: tuple, dt: float, now: float, speeds: dict, positions: dict,
            types: "_Types", type_of: dict) -> float:
        decel = lim[1]
        if v < self.CONGESTED or lane.startswith(":") or not self._has_left(lane) \
                or self._exempt(tid):
            return math.inf
        cap = math.inf
        for nid, gap in self._left_leaders(vid, lane, pos, lane_len, lim, now, positions,
                                           types, type_of):
            nv = speeds.get(nid)
            if nv is None:
                nv = self.V.getSpeed(nid)
            if nv >= v:
                continue
            ndecel = types.get(type_of.get(nid) or self.V.getTypeID(nid))[1]
            follow = self.V.getFollowSpeed(vid, v, gap, nv, ndecel, nid)
            floor = v - decel * dt
            safe = follow if follow >= floor else max(floor, nv - self.HELP_OVERTAKE)
            cap = min(cap, max(safe, nv))
        return cap


class _Merging:
    """SUMO's lane-change cooperation, for driven vehicles that a merging vehicle needs.

    A vehicle that must change lanes to follow its route (a lane drop, an on-ramp, a turn lane;
    SUMO's ``LCA_STRATEGIC``, shown by its blinker) asks the follower on the target lane to make
    room (LC2013's ``informFollower``): SUMO slows that follower so that the merger fits in ahead of
    it. ``setSpeed`` overrides that advice, so for each driven vehicle that is such a follower this
    step the bridge sends SUMO's own planned speed (``getSpeedWithoutTraCI``: the vType's
    car-following model with the lane-change advice applied) as a lower allowed speed, reached at
    ≤ decel. A driven merger itself gets the same cap only once its change is urgent
    (``LCA_URGENT``: its lane ends for its route within reach); capping it for any strategic wish
    made merging worse (in the shipped speed zone 396 stops against 77 without cooperation and 0
    for SUMO's cars). Measured on the shipped lane drop: mean speed of all vehicles 20.0 m/s
    without the followers' cooperation, 25.2 m/s with it (SUMO's own cars: 25.7 m/s); on a 3-lane
    off-ramp with 30 % of the cars exiting, 21.7 m/s with it, 27.5 m/s with the urgent merger's
    cap too (SUMO: 28.5).

    Cost: one ``getSignals`` per vehicle and step, plus, for each blinking vehicle, one
    ``getLaneChangeState`` and one ``getNeighbors``."""

    LCA_STRATEGIC = 8  # libsumo.constants.LCA_STRATEGIC
    LCA_URGENT = 256   # libsumo.constants.LCA_URGENT
    # A follower kept standing this long by the advice drives on its own for as long again: on
    # the shipped on-ramp a car held at 0 m/s beside a merger that could not move either stood
    # 300 s until SUMO teleported it.
    MAX_HOLD_S = 20.0

    def __init__(self, V):
        self.V = V
        self.held: dict[str, float] = {}   # vehicle → seconds held standing (negative: released)

    def holds(self, vid: str, v: float, dt: float) -> bool:
        """Whether the advice still applies to helper ``vid`` (speed ``v``) this step."""
        h = self.held.get(vid, 0.0)
        if h < 0.0:                      # released: count back to 0
            self.held[vid] = min(0.0, h + dt)
            return False
        h = h + dt if v < 0.1 else 0.0
        self.held[vid] = -self.MAX_HOLD_S if h >= self.MAX_HOLD_S else h
        return h < self.MAX_HOLD_S

    def forget(self, vid: str) -> None:
        self.held.pop(vid, None)

    def see(self, vid: str, sig: int, driven: set[str], helpers: dict[str, bool]) -> None:
        """Adds to ``helpers`` the driven vehicles that vehicle ``vid`` (any vType, blinking:
        ``sig`` = its ``getSignals() & 3``, bit 0 right, bit 1 left) needs as a merging vehicle
        this step (True), and ``vid`` itself if driven and its change is urgent (False)."""
        right = bool(sig & 1)
        state = self.V.getLaneChangeState(vid, -1 if right else 1)[0]
        if not state & self.LCA_STRATEGIC:
            return
        if vid in driven and state & self.LCA_URGENT:
            # It must change now (its lane ends for its route within reach): SUMO slows it to
            # fit a gap, and so must the driven one (an off-ramp with 30 % exiting cars jammed
            # to 21.7 m/s against SUMO's 28.5 without this).
            helpers.setdefault(vid, False)
        # getNeighbors mode: bit 0 = right side, bit 1 = leaders (0: followers).
        for fid, _gap in self.V.getNeighbors(vid, 1 if right else 0):
            if fid in driven:
                helpers[fid] = True


class _Stops:
    """The stops of driven vehicles' routes (``<stop>``: bus stops, parking, plain lane stops).

    SUMO makes its own vehicles stop there; ``setSpeed`` would drive a driven one past its stop,
    and SUMO then halts it abruptly at the end of the lane (decelerations of 33 m/s² seen, the
    stop recorded at the wrong place). So the bridge sends the next stop's end as a stop point
    and, once the vehicle is on the stop's lane within braking reach of it, hands it to SUMO's
    own model (``setSpeed(-1)``) for the final approach and the stop itself — SUMO alone knows
    where in a stopping place a vehicle must halt for the stop to count (a driven car that came
    to rest 0.4 m short of a lane stop waited there for ever) — and takes it back when the stop
    is over, reading the next one. Costs nothing for vehicles without stops: one ``getStops`` at
    departure."""

    def __init__(self, V):
        self.V = V
        self.next: dict[str, tuple[str, float] | None] = {}   # vehicle → (lane, endPos)
        self.released: set[str] = set()

    def _read(self, vid: str) -> None:
        st = self.V.getStops(vid, 1)
        self.next[vid] = (st[0].lane, st[0].endPos) if st else None

    def depart(self, vid: str) -> None:
        self._read(vid)

    def distance(self, vid: str, lane: str, pos: float, v: float, decel: float,
                 mingap: float) -> float | None:
        """The stop distance to send for the vehicle's next stop (inf if it has none; the
        server keeps ``mingap`` before a stop point, added back here), or None while SUMO's own
        model drives it into and through the stop."""
        nxt = self.next.get(vid)
        if nxt is None:
            return math.inf
        if vid in self.released:
            if self.V.isStopped(vid):
                return None              # stopped: SUMO holds it for the stop's duration
            st = self.V.getStops(vid, 1)
            if st and (st[0].lane, st[0].endPos) == nxt:
                return None              # still approaching it
            self.released.discard(vid)   # the stop is over: the next one
            self.next[vid] = nxt = (st[0].lane, st[0].endPos) if st else None
            if nxt is None:
                return math.inf
        s_lane, end = nxt
        if s_lane == lane:
            d = end - pos
            if d < v * v / (2.0 * decel) + 10.0:
                self.released.add(vid)
                return None
        else:
            edge, _, idx = s_lane.rpartition("_")
            d = self.V.getDrivingDistance(vid, edge, end, int(idx))
            if d < 0.0:                  # not reachable from here (SUMO says -1e300 or so)
                return math.inf
        return max(0.0, d) + mingap

    def forget(self, vid: str) -> None:
        self.next.pop(vid, None)
        self.released.discard(vid)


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


def _run(sumo, cfg, session, vtypes, end, on_server_loss, log, record, leader_length_as):
    V, S, T, L = sumo.t.vehicle, sumo.t.simulation, sumo.t.vehicletype, sumo.t.lane
    dt = S.getDeltaT()
    with sumo.guard("reading vTypes"):
        types = list(T.getIDList())
        if vtypes == ["*"]:
            vtypes = types   # every vType (the null test)
        elif not vtypes:
            vtypes = [t for t in types if T.getParameter(t, "platoon.driven").lower() == "true"]
    unknown = [t for t in vtypes if t not in types]
    if unknown:
        raise UsageError(f"vType(s) {', '.join(unknown)} not in {cfg.name} (it has {', '.join(types)})")
    observed = set(vtypes)
    driven_types = set(vtypes) if session is not None else set()
    model = {}
    if session is not None:
        m = session.model
        model = {"name": m.name, "content_hash": m.content_hash, "kind": m.kind}
    res = ScenarioResult(cfg, sumo.backend, sumo.version, sorted(driven_types), dt, end, model,
                         observed_types=sorted(observed))
    idmap = IdMap()
    no_leader_length = session.model.default_leader_length_m if session is not None else 0.0
    vtype_params = _Types(T)
    ctrl: list[str] = []       # driven vehicles now in the network
    ctrl_set: set[str] = set()
    watched: list[str] = []    # vehicles of the observed vTypes now in the network
    watched_set: set[str] = set()
    ended: list[int] = []
    type_of: dict[str, str] = {}
    lim_of: dict[str, tuple] = {}  # vehicle → its vType's (accel, decel, edecel, minGap, tau, length)
    moved: dict[str, bool] = {}
    start_x: dict[str, float] = {}
    last_speed: dict[str, float] = {}
    last_tls: dict[str, tuple] = {}
    edge_of: dict[str, str] = {}
    lanes = _Lanes(L)
    committed: set[tuple] = set()
    TL = sumo.t.trafficlight
    # The next switch of each light, read once per light and step (committed vehicles only).
    switch_at: dict[str, float] = {}
    switch_step = [-1.0]

    def next_switch(tls_id: str) -> float:
        if switch_step[0] != now:
            switch_at.clear()
            switch_step[0] = now
        t = switch_at.get(tls_id)
        if t is None:
            t = switch_at[tls_id] = TL.getNextSwitch(tls_id)
        return t

    logics: dict[tuple[str, str], tuple] = {}

    def upcoming(tls_id: str, link: int, state: str) -> str:
        """The state of ``link`` during the coming step: the next phase's where the light
        switches at its start (static programs: the phase after the current one, or the first
        of its ``next``); else ``state``."""
        if next_switch(tls_id) > now + 1e-6:
            return state
        prog = TL.getProgram(tls_id)
        key = (tls_id, prog)
        phases = logics.get(key)
        if phases is None:
            phases = ()
            for lg in TL.getAllProgramLogics(tls_id):
                if lg.programID == prog:
                    phases = tuple((ph.state, tuple(ph.next)) for ph in lg.phases)
            logics[key] = phases
        if not phases:
            return state
        i = TL.getPhase(tls_id)
        if not 0 <= i < len(phases):
            return state
        nxt_i = phases[i][1][0] if phases[i][1] else (i + 1) % len(phases)
        nxt_state = phases[nxt_i][0] if 0 <= nxt_i < len(phases) else ""
        return nxt_state[link] if 0 <= link < len(nxt_state) else state
    E = sumo.t.edge
    with sumo.guard("network"):
        has_tls = TL.getIDCount() > 0
        edges = [e for e in E.getIDList() if not e.startswith(":")]
        route = _Route(V)
        # Built for SUMO-only runs too: the free-flow measure asks it which links yield.
        row = _RightOfWay(E, L, edges, route, lanes, TL, sumo.t.person)
        if not row.links:
            row = None
        ahead_limits = _LimitsAhead(V, L, E, route, lanes) if session is not None else None
        merging = _Merging(V) if session is not None else None
        # Mergers need a second lane: on single-lane networks no blinker is read.
        multi_lane = any(E.getLaneNumber(e) > 1 for e in edges)
        stops_of = _Stops(V) if session is not None else None
        keep_right = (_NoOvertakingRight(V, T, L, E)
                      if session is not None and not _lefthand(cfg) else None)
    # Flow per edge: counting entries per edge costs one call per edge and step, per vehicle one
    # call per vehicle and step; take the cheaper one for this network.
    per_edge = len(edges) <= 200
    on_edge: dict[str, set] = {e: set() for e in edges}
    seen_collisions: set[tuple[str, str]] = set()
    speeds: dict[str, float] = {}
    sumo_held: set[str] = set()   # driven vehicles SUMO drives into and through a stop
    driver = ServerDriver(sumo, session, dt, on_server_loss, log,
                          "SUMO's own model drives them from now on")
    steppings = (vtype_steppings(cfg)
                 if session is not None and session.model.kind == "sumo-idm" else None)
    t0 = time.perf_counter()
    with sumo.guard("network"):
        loop = _loop_offsets(E, L)
    ring = loop is not None
    edge_start, C = loop if loop is not None else ({}, 0.0)
    res.loop = ring
    if ring:
        res.x_len = C

    while True:
        ts = time.perf_counter()
        with sumo.guard("simulation"):
            if S.getMinExpectedNumber() <= 0 or S.getTime() >= end - 1e-9:
                break
        t_step = time.perf_counter()
        sumo.step()
        t_read = time.perf_counter()
        t_call = t_apply = t_done = None
        res.steps += 1
        with sumo.guard("reading the simulation"):
            now = S.getTime()
            for vid in S.getDepartedIDList():
                res.departed += 1
                moved[vid] = False
                tid = type_of[vid] = V.getTypeID(vid)
                lim_of[vid] = vtype_params.get(tid)
                if ring:
                    start_x[vid] = edge_start.get(V.getRoadID(vid), 0.0) + V.getLanePosition(vid)
                if tid in observed:
                    watched.append(vid)
                    watched_set.add(vid)
                if driver.driving and tid in driven_types:
                    V.setSpeedMode(vid, 0)
                    ctrl.append(vid)
                    ctrl_set.add(vid)
                    res.driven_vehicles += 1
                    stops_of.depart(vid)
            gone = list(S.getArrivedIDList()) + list(S.getStartingTeleportIDList())
            res.arrived += S.getArrivedNumber()
            res.teleports += S.getStartingTeleportNumber()
            for vid in gone:
                route.forget(vid)
                if row is not None:
                    row.forget(vid)
                if ahead_limits is not None:
                    ahead_limits.forget(vid)
                if merging is not None:
                    merging.forget(vid)
                if stops_of is not None:
                    stops_of.forget(vid)
                sumo_held.discard(vid)
                lim_of.pop(vid, None)
                last_speed.pop(vid, None)
                last_tls.pop(vid, None)
                edge_of.pop(vid, None)
                watched_set.discard(vid)
                if vid in ctrl_set:
                    ctrl_set.discard(vid)
                    n = idmap.end(vid)
                    if n is not None:
                        ended.append(n)
            if len(ctrl) != len(ctrl_set):
                ctrl = [v for v in ctrl if v in ctrl_set]
            if len(watched) != len(watched_set):
                watched = [v for v in watched if v in watched_set]
            # Back from a teleport (after the removals above: a teleport often starts and ends
            # in the same step — a collision's, or a jam's onto a free next edge — and the
            # vehicle must then be driven again, with fresh state, not left at its last
            # setSpeed under speed mode 0).
            teleported = set(S.getEndingTeleportIDList())
            for vid in teleported:
                if driver.driving and type_of.get(vid) in driven_types and vid not in ctrl_set:
                    V.setSpeedMode(vid, 0)
                    ctrl.append(vid)
                    ctrl_set.add(vid)
                    stops_of.depart(vid)
                if type_of.get(vid) in observed and vid not in watched_set:
                    watched.append(vid)
                    watched_set.add(vid)
            for c in S.getCollisions():
                key = (c.collider, c.victim)
                if key not in seen_collisions:
                    seen_collisions.add(key)
                    ev = {"t_s": now, "collider": c.collider, "victim": c.victim,
                          "type": c.type, "lane": c.lane, "pos_m": c.pos}
                    res.collisions.append(ev)
                    if c.collider in watched_set or c.victim in watched_set:
                        log(f"collision at t={now:g} s: {c.collider} into {c.victim} on {c.lane} "
                            f"({c.type})")
            if per_edge:
                for e in edges:
                    now_on = set(E.getLastStepVehicleIDs(e))
                    entered = len(now_on - on_edge[e])
                    if entered:
                        res.edge_entries[e] = res.edge_entries.get(e, 0) + entered
                    on_edge[e] = now_on
            ids = V.getIDList()
            prev_speeds, speeds = speeds, {}
            lc_help: dict[str, bool] = {}   # driven vehicle → whether it helps a merger
            see = merging is not None and multi_lane and driver.driving
            get_signals = V.getSignals
            get_allowed, get_leader = V.getAllowedSpeed, V.getLeader
            get_lane, get_pos = V.getLaneID, V.getLanePosition
            # Lane positions read this step (by the loop below or by the rule against
            # overtaking on the right, for the neighbours), so that none is read twice.
            positions: dict[str, float] = {}
            for vid in ids:
                v = speeds[vid] = V.getSpeed(vid)
                if see:
                    sig = get_signals(vid) & 3     # a blinker: maybe a merger (see _Merging)
                    if sig:
                        merging.see(vid, sig, ctrl_set, lc_help)
                res.vehicle_steps += 1
                res.speed_sum += v
                if v > MOVING_ABOVE:
                    moved[vid] = True
                elif v < STOP_BELOW and moved.get(vid):
                    moved[vid] = False
                    res.stops += 1
                if not per_edge:
                    road = V.getRoadID(vid)
                    if road and road[0] != ":" and edge_of.get(vid) != road:
                        edge_of[vid] = road
                        res.edge_entries[road] = res.edge_entries.get(road, 0) + 1
                if record:
                    if ring:
                        x = (start_x.get(vid, 0.0) + V.getDistance(vid)) % C
                    else:
                        x = V.getPosition(vid)[0]
                    res.samples.append((now, x, v))
            if len(ids) > 1:
                vs = list(speeds.values())
                mean = sum(vs) / len(vs)
                res.speed_std_sum += math.sqrt(sum((x - mean) ** 2 for x in vs) / len(vs))
                res.speed_std_steps += 1
            # The observed vehicles: what the server needs (if driven) and what is measured.
            drive = ctrl and driver.driving
            rows: list[tuple] = []   # one per driven vehicle, the request's columns
            names: list[str] = []
            for vid in watched:
                v = speeds[vid] if vid in speeds else V.getSpeed(vid)
                lim = lim_of.get(vid) or vtype_params.get(type_of[vid])
                accel, decel, edecel, mingap, tau, _ = lim
                allowed = get_allowed(vid)
                lead = get_leader(vid, LOOKAHEAD)
                lane, pos = get_lane(vid), positions.get(vid)
                if pos is None:
                    pos = positions[vid] = get_pos(vid)
                n_lane = lanes.length(lane)
                stop, tls, pass_d, pass_t = _stop_distance(
                    V, vid, v, lim, lane, pos, n_lane, committed, dt, has_tls, now,
                    next_switch, upcoming if drive and vid in ctrl_set else None, route)
                seen_stop = stop   # what the free-flow measure sees, in either kind of run
                if row is not None and drive and (lane in row.links or lane[0] == ":") \
                        and vid in ctrl_set:
                    stop = min(stop, row.stop(V, vid, lane, pos, n_lane, v, allowed,
                                              lim, now, dt))
                prev_v = last_speed.get(vid)
                measure_step(res, vid, v, prev_v, allowed, decel, lane, now, dt,
                             vid in teleported, log)
                last_speed[vid] = v
                prev_tls = last_tls.get(vid)
                # Passed the light: it is no longer the next one, or the next one's line is
                # farther than before (a lane change only changes the link index).
                if prev_tls is not None and prev_tls[2] < LOOKAHEAD and (
                        tls is None or tls[0] != prev_tls[0] or tls[2] > prev_tls[2] + 1e-6):
                    # It passed the stop line during the step just simulated, under the state
                    # the light had in that step (SUMO switches lights before moving vehicles)
                    # — if the line was within the step's travel: a lane change or a new route
                    # far from the line also changes the next light (on a generated spider
                    # network 8 "passes" 100 m and more before a red, SUMO's own cars alike).
                    k = prev_tls[1]
                    reach = max(prev_v or 0.0, v) * dt + 0.5
                    state = TL.getRedYellowGreenState(prev_tls[0]) if prev_tls[2] <= reach else ""
                    if 0 <= k < len(state) and state[k] in RED:
                        ev = {"t_s": now, "vehicle": vid, "tls": prev_tls[0], "link": k}
                        res.red_light_violations.append(ev)
                        log(f"red light passed at t={now:g} s: {vid} at {prev_tls[0]} link {k}")
                    committed.discard((vid, prev_tls[0], prev_tls[1]))
                if tls is not None:
                    last_tls[vid] = tls
                elif prev_tls is not None:
                    del last_tls[vid]
                # SUMO answers some junction foes with a gap of -DBL_MAX: no usable leader.
                has = bool(lead and lead[0]) and lead[1] > -1e6
                foe_inside = False   # a leader on a crossing path while both are in a junction
                if has and lane.startswith(":"):
                    llane = V.getLaneID(lead[0])
                    foe_inside = (llane.startswith(":") and llane != lane
                                  and llane not in lanes.successors(lane))
                elif has:
                    # getLeader also returns a vehicle crossing the junction ahead on a foe path
                    # (SUMO's "link leader", at a gap that is not a bumper gap along this lane):
                    # one on an internal lane closer than this lane's end can be nothing else. It
                    # is not a leader to follow: where this vehicle must stop at the line anyway
                    # (red, yield) it is ignored, else the line is a stop point while it is there
                    # (if the vehicle can still stop there at decel; else it goes on, and SUMO's
                    # own check of vehicles inside the junction, kept on, holds it if need be).
                    to_end = n_lane - pos
                    if lead[1] + mingap < to_end < LOOKAHEAD:
                        lid = lead[0]
                        llen = (lim_of.get(lid) or vtype_params.get(
                            type_of.get(lid) or V.getTypeID(lid)))[5]
                        if lead[1] + mingap + llen < to_end and V.getLaneID(lid).startswith(":"):
                            has = False
                            # Only where it can still stop there at decel: braking harder for a
                            # foe that is leaving made the followers run into it (4 collisions
                            # on a generated priority network).
                            if stop > to_end + 0.5 and _can_stop(v, to_end, lim[1], mingap, dt):
                                stop = max(0.0, to_end)
                if has and not foe_inside:
                    # The bumper gap to the vehicle followed. getLeader also answers vehicles on
                    # another path through the junction ahead, merging into the same exit or
                    # crossing, at gaps along the merge that may be negative; a gap below minGap
                    # counts only when the leader is on this very lane (a collision with any
                    # other vehicle is counted as one).
                    lid, gap = lead
                    bumper = gap + mingap
                    if bumper < res.min_gap and (bumper >= mingap or V.getLaneID(lid) == lane):
                        res.min_gap = bumper
                if (not has or lead[1] + mingap > FREE_GAP) and seen_stop == math.inf and not (
                        row is not None and row.minor_ahead(vid, lane, n_lane - pos)):
                    res.free_steps += 1
                    res.free_speed_sum += v
                if not drive or vid not in ctrl_set:
                    continue
                if has:
                    lid, gap = lead
                    llim = lim_of.get(lid) or vtype_params.get(type_of.get(lid) or V.getTypeID(lid))
                    ldecel, ll = llim[1], llim[5]
                    if leader_length_as is not None:
                        ll = leader_length_as
                    sp = gap + mingap + ll
                    if sp < 0.0:
                        res.overlaps += 1
                        sp = 0.0
                    ls = speeds.get(lid)
                    lv = ls if ls is not None else V.getSpeed(lid)
                    # A leader braking harder than its decel right now (an emergency stop) may
                    # go on doing so: the safe speed assumes what it saw in the last step
                    # (followers assuming decel ran into such leaders).
                    lp = prev_speeds.get(lid)
                    if lp is not None and (lp - lv) / dt > ldecel:
                        ldecel = (lp - lv) / dt
                else:
                    # No leader (has_leader False): the server takes a free road; the
                    # length sent is its own default, from GetModel.
                    lv, sp, ll, ldecel = v, 0.0, no_leader_length, decel
                d_stop = (stops_of.distance(vid, lane, pos, v, decel, mingap)
                          if stops_of.next.get(vid) is not None else math.inf)
                if d_stop is None:
                    # SUMO's own model drives it into its stop and through it (see _Stops).
                    if vid not in sumo_held:
                        V.setSpeed(vid, -1)
                        sumo_held.add(vid)
                    continue
                sumo_held.discard(vid)
                stop = min(stop, d_stop)
                cap = (allowed if n_lane - pos > v * v / (2.0 * decel) + 3.0 * v * dt + 10.0
                       else ahead_limits.cap(vid, lane, pos, n_lane, v, decel, dt, allowed))
                if vid in lc_help and merging.holds(vid, v, dt):
                    # SUMO's planned speed, lane-change advice included (see _Merging); for the
                    # merger itself only when it asks it to slow down.
                    planned = max(V.getSpeedWithoutTraCI(vid), 0.0)
                    if lc_help[vid] or planned < v:
                        cap = min(cap, planned)
                if keep_right is not None and v >= _NoOvertakingRight.CONGESTED:
                    cap = min(cap, keep_right.cap(vid, type_of[vid], lane, pos, n_lane,
                                                  v, lim, dt, now, speeds, positions,
                                                  vtype_params, type_of))
                rows.append((idmap.get(vid), v, lv, sp, ll, has, max(cap, 1e-3), accel, decel,
                             edecel, mingap, tau, ldecel, stop, pass_d, pass_t))
                names.append(vid)
                res.driven_speed_sum += v
            res.driven_vehicle_steps += len(rows)
            res.max_driven = max(res.max_driven, len(rows))
            cols = [list(c) for c in zip(*rows)] if rows else [[] for _ in range(16)]
            req = dict(zip(("ids", "v", "lv", "s", "ll", "has", "allowed", "accel", "decel",
                            "edecel", "mingap", "tau", "ldecel", "stop", "pass_d", "pass_t"),
                           cols))
        t_call = time.perf_counter()
        if drive and req["ids"]:
            answer = driver.drive(names, req["ids"], req["v"], req["lv"], req["s"], req["ll"],
                                req["has"], ended, hand_back=ctrl, drop_in={
                                    "allowed_speed_mps": req["allowed"],
                                    "max_accel_mps2": req["accel"], "decel_mps2": req["decel"],
                                    "emergency_decel_mps2": req["edecel"],
                                    "min_gap_m": req["mingap"], "time_headway_s": req["tau"],
                                    "leader_decel_mps2": req["ldecel"],
                                    "stop_distance_m": req["stop"],
                                    "pass_distance_m": req["pass_d"],
                                    "pass_time_s": req["pass_t"],
                                    **({"idm_stepping_s": [steppings.get(type_of[n], 0.25)
                                                           for n in names]}
                                       if steppings is not None else {})})
            if not answer:
                res.server_lost = driver.lost
                ctrl, ctrl_set = [], set()
                continue
            _count_shares(res, names, type_of, answer, req["has"], req["stop"])
            ended = []
            t_apply = t_call + driver.call_s
        t_done = time.perf_counter()
        t_apply = t_apply or t_done
        res.phase_s.append((t_read - t_step, t_call - t_read, t_apply - t_call, t_done - t_apply))
        res.step_wall_s.append(t_done - ts)
    res.wall_s = time.perf_counter() - t0
    if session is not None:
        res.server_calls, res.server_s = session.calls, session.call_s
        res.safety_limited = session.limited
        res.out_of_domain = session.out_of_domain
        res.server_emergency = session.emergency_braking
        res.safety = session.safety
    if not ring and res.samples:
        res.x_len = max(x for _, x, _ in res.samples)
    return res


def measure_step(res: ScenarioResult, vid: str, v: float, prev_v: float | None, allowed: float,
                 decel: float, lane: str, now: float, dt: float, teleported: bool, log) -> bool:
    """The per-step measures of an observed vehicle, alike in both designs and in either kind
    of run: a speed above the allowed one (not in the step a teleport put it back: SUMO sets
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
        "overlaps_sent_as_zero": res.overlaps,
        "safety": res.safety,
        "design": res.design,
        **_share_summary(res),
        "complete": res.server_lost is None, "server_lost": res.server_lost,
        "timing": {"wall_s": res.wall_s, "step_median_ms": med * 1e3,
                   "step_mean_ms": (sum(steps) / len(steps) * 1e3) if steps else 0.0,
                   "server_calls": res.server_calls, "server_s": res.server_s},
    }


def _count_shares(res: ScenarioResult, names, type_of, answer, has, stop) -> None:
    """The bridge design's share accounting: from the server's model weight per vehicle, whether
    it had an obstacle (a leader or a stop point), and whether the server's frame changed it."""
    weights = answer.model_weight or [1.0] * len(names)
    for name, w, h, st, lim in zip(names, weights, has, stop, answer.limited):
        if not (h or st != math.inf):
            share = "free_road"
        else:
            share = "learned" if w >= 1.0 else ("out_of_domain" if w <= 0.0 else "blended")
        counts = res.shares.setdefault(type_of[name], dict.fromkeys(SHARES, 0))
        counts[share] += 1
        if lim:
            res.server_limited += 1
            counts["server_limited"] = counts.get("server_limited", 0) + 1


def _share_summary(res: ScenarioResult) -> dict:
    """Who drove the driven vehicle-steps (those the server answered), partitioned: the learned
    model at full weight, blended with the fallback, the fallback alone with a leader (outside
    the model's domain), SUMO's own model on a free road, SUMO's own model approaching a junction
    or a stop or in a merge;
    and how often the safety layer changed a commanded speed — SUMO (``sumo`` design: its safe
    speed, limits ahead, lane-change cooperation; commanded against resulting speed) or the
    server's frame before sending it (its vehicle limits; in the ``bridge`` design also its safe
    speed and yellow commitment). In all, and per driven vType."""
    total = {k: sum(c.get(k, 0) for c in res.shares.values()) for k in SHARES}
    changed = sum(res.sumo_changed.values()) + res.server_limited
    # The bridge design commands every driven step (speed mode 0).
    commanded = res.commanded_steps if res.design == "sumo" else sum(total.values())
    by_type = {}
    for tid, c in sorted(res.shares.items()):
        ch = res.sumo_changed_by_vtype.get(tid, {})
        by_type[tid] = {**{f"{k}_vehicle_steps": c.get(k, 0) for k in SHARES},
                        "safety_changed_vehicle_steps": (sum(ch.values())
                                                         + c.get("server_limited", 0)),
                        "server_limited_vehicle_steps": c.get("server_limited", 0)}
    return {
        "driven_vehicle_steps": sum(total.values()),
        **{f"{k}_vehicle_steps": total[k] for k in SHARES},
        "commanded_vehicle_steps": commanded,
        "safety_changed_vehicle_steps": changed,
        "safety_changed_by_cause": {
            "sumo_slower": res.sumo_changed.get("slower", 0),
            "sumo_faster": res.sumo_changed.get("faster", 0),
            "sumo_lane_change_or_rule": res.sumo_changed.get("yield", 0),
            "server_vehicle_limits": res.server_limited,
        },
        "shares_by_vtype": by_type,
    }


def shares_line(s: dict) -> str:
    """The share accounting of summary ``s`` in one line (percent of the driven vehicle-steps)."""
    n = s.get("driven_vehicle_steps") or 0
    if not n:
        return "no driven vehicle-steps"
    pct = {k: 100.0 * s[f"{k}_vehicle_steps"] / n for k in SHARES}
    cmd = s.get("commanded_vehicle_steps") or 0
    changed = 100.0 * s["safety_changed_vehicle_steps"] / cmd if cmd else 0.0
    return (f"learned {pct['learned']:.1f} %, blended {pct['blended']:.1f} %, outside the "
            f"domain {pct['out_of_domain']:.1f} %, free road (SUMO) {pct['free_road']:.1f} %, "
            f"approach (SUMO) {pct['approach']:.1f} % of {n} driven vehicle-steps; the safety layer "
            f"changed {changed:.1f} % of {cmd} commands")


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
    if res.samples and not plots.have_matplotlib():
        s["timespace"] = {"skipped": "matplotlib is not installed (apt-get install "
                                     "python3-matplotlib, or pip install 'platoon-bridge[plots]')"}
        print(f"platoon_bridge: no timespace.png: {s['timespace']['skipped']}", file=sys.stderr)
    elif res.samples:
        vmax = max(v for _, _, v in res.samples) or 1.0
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
          f"{s['max_decel_mps2']:.2f} m/s², emergency brakings {s['emergency_brakings']}")
    if s["driven_vehicles"]:
        print(f"  {shares_line(s)}")
    if not s["complete"]:
        print(f"  INCOMPLETE: server lost at step {s['server_lost']['step']}; SUMO drove the rest")

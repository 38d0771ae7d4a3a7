"""``scenario``: any .sumocfg, the vehicles of chosen vTypes driven by the server, SUMO's rules
kept by SUMO (issue 18's design; what the runs share with their measures is ``scenario.py``).

SUMO keeps every rule it has: driven vehicles keep their vType (``--twin``: commanded vehicles of
a vType whose car-following model is not a safe-speed bound run on a Krauss twin, see
``write_twins``) and their lane changing. Each simulation step the bridge reads what the model
and the measures need once (on libsumo the whole loop runs in compiled code,
:mod:`platoon_bridge.observe`, the same as the Python loop here, which reads with plain getters,
:class:`_Getters`, under ``--observer python``; TraCI: one variable subscription per vehicle)
and sends every driven vehicle to the server (its carried state follows the vehicle through
every step). Who drives the step:

- **the model**, behind a leader within ``LOOKAHEAD`` m: the server's acceleration a is commanded
  as the next speed ``setSpeed(v + a·dt)`` under ``SPEED_MODE`` 27 (SUMO's safe speed, max accel,
  right of way, braking at red; not max decel). SUMO may lower it (its safe speed with the vType's
  own model, limits ahead, turns) or bound it by accel: what it changed is counted (commanded
  against resulting speed);
- **SUMO's own vType model** (``setSpeed(id, -1)``): on a free road (no leader within
  ``LOOKAHEAD`` m: the free-road law of every SUMO model); approaching a junction, within the
  distance SUMO plans the approach over (``_planning_distance``: ``MSVehicle::planMoveInternal``
  plans it from the TraCI speed otherwise, and the foes yield differently) unless every link
  within it is a plain continuation (``_LaneInfo.plain_ahead``: no signal, no foe, no merge); behind a junction's
  foe that ``getLeader`` answers as its leader (``_LaneInfo.on_path``); while a vehicle ahead on
  the lane beside it blinks to change into its lane (the nearest follower there, whom SUMO's lane
  changer asks to make room); near a ``<stop>`` or
  stopped (a command would replace SUMO's stop speed); on the lanes of a merge
  (``_LaneInfo.merge_zone``: its lane changer slows and speeds vehicles there, which a command
  replaces); and, for at least ``YIELD_HOLD_S``, wherever SUMO's own speed
  (``getSpeedWithoutTraCI``: its lane changer's request) was below the commanded result by
  more than a dawdling vType's random imperfection can lower it in one step.

The server's drop-in frame is ``simulator_keeps_safety``: domain, blend, fallback and the vehicle's
accel, decel and allowed speed are the server's; the safe speed, signals, right of way and stops
are SUMO's. The user's configuration stands: the step length (any: the model decides at its own
dt), the collision action, teleports, warnings. The measured reason for each of these choices is
in sumo_scenarios/README.md ("scenario").

Every run measures, for the vehicles of the driven vTypes (also in a ``--sumo-only`` run, where SUMO
drives them, so that the two compare): collisions, speed-limit violations, red-light violations
(a vehicle entering a signalised link while its light is red), the minimum bumper gap,
decelerations beyond the vType's decel (emergency brakings), the free-flow speed (speed samples
without a leader within FREE_GAP m, no signal within FREE_GAP m and no yielding junction within
FREE_GAP m), the flow per edge, the mean speed, and who drove each driven vehicle-step (the
share accounting of ``summary``).
"""

from __future__ import annotations

import bisect
import math
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

from .client import IdMap, Session
from .controller import ServerDriver
from .errors import ServerAnswerInvalid, UsageError
from .scenario import (BOTH_CHANGED, FAR_LEADER, FREE_GAP, LOGGED_EVENTS, LOOKAHEAD, MINOR_LINKS, MOVING_ABOVE, RED,
                       SHARES, SPEED_TOLERANCE, STOP_BELOW,
                       ScenarioResult, _cfg_value, _loop_offsets, _Types, change_size_bin,
                       column_max,
                       domain_ranges, interaction_range, interaction_range_at, limiting_input,
                       measure_step, run_end, vtype_steppings)
from .sim import NEUTRAL_FLAGS, Sumo

# SUMO's vehicle classes that are no road vehicles: ``--vtypes '*'`` leaves their vTypes to SUMO
# (a tram or a train on SUMO's rail model, a ship, a person's type).
NOT_ROAD_CLASSES = frozenset({"tram", "rail_urban", "rail", "rail_electric", "rail_fast",
                              "subway", "cable_car", "ship", "aircraft", "drone", "pedestrian",
                              "wheelchair", "container"})
COMMAND_TOLERANCE = 1e-6  # m/s between commanded and resulting speed before SUMO "changed" it
YIELD_TOLERANCE = 1e-3    # m/s by which SUMO's own speed must be lower before SUMO drives
# s SUMO keeps a vehicle it took over for its lane changer's request: the request is renewed each
# step while a merge is under way, and handing back at once lost it every other step.
YIELD_HOLD_S = 2.0
PLANNING_MARGIN_M = 10.0  # m added to the planning distance of a junction approach
# Speed mode of a commanded vehicle: SUMO's safe speed (1), max accel (2), right of way (8) and
# braking at red (16), *without* max decel (4): with bit 4 SUMO holds a commanded speed at
# v - decel·dt even where its safe speed asks for more (SUMO 1.15, measured: commanded cars ran
# into a merging car braking at exactly decel while getSpeedWithoutTraCI asked for less, 46
# collisions on the shipped on-ramp); without it SUMO brakes up to emergencyDecel, as alone.
SPEED_MODE = 27

TWIN_SUFFIX = "@platoon"
# Car-following models whose follow speed is a safe-speed bound (Krauss and its variants: as fast
# as the vehicle can go and still stop behind its leader). A vType on another model (IDM, ACC,
# W99, …) bounds a commanded speed by *its own* answer — min(learned, IDM) — so its commanded
# vehicles run on a twin: the same vType on Krauss without dawdling.
BOUNDING_MODELS = {"Krauss", "KraussOrig1", "KraussPS", "KraussX", "SKOrig"}
# Models whose own speed is lowered at random each step by their imperfection, by up to
# sigma·accel·dt (Krauss's dawdling, MSCFModel_Krauss::dawdle2). SUMO's own speed
# (getSpeedWithoutTraCI) carries that draw: below the commanded result by less than it, it is
# not a request of the lane changer (measured on SUMO's A10 motorway, Krauss cars and trucks
# with sigma 0.8: 84 % of the commands were handed to SUMO's dawdling model as "lane-change
# yields"; the shipped off-ramp's default cars, sigma 0.5: 85 %).
DAWDLING_MODELS = BOUNDING_MODELS


def _model_of(el: ET.Element, default: str) -> str:
    """The car-following model a ``<vType>`` element names (attribute or child), else
    ``default``."""
    model = el.get("carFollowModel")
    if model is None:
        cf = [c for c in el if c.tag.startswith("carFollowing-")]
        model = cf[0].tag.split("-", 1)[1] if cf else default
    return model


def default_model(cfg: Path, sumo_args: list[str] | None) -> str:
    """The model of a vType that names none: ``--default.carfollowmodel`` in ``sumo_args``,
    else in the configuration, else SUMO's Krauss."""
    args = list(sumo_args or [])
    for i, a in enumerate(args[:-1]):
        if a == "--default.carfollowmodel":
            return args[i + 1]
    return _cfg_value(cfg, "default.carfollowmodel") or "Krauss"


def vtype_models(cfg: Path, default: str) -> dict[str, str]:
    """vType id → car-following model, for the vTypes of the configuration's route and
    additional files (SUMO's built-in types, not listed, run on ``default``)."""
    out = {}
    for el in _vtype_elements(cfg):
        out.setdefault(el.get("id"), _model_of(el, default))
    return out


def _cfg_files(cfg: Path, key: str) -> list[Path]:
    v = _cfg_value(cfg, key)
    return [(cfg.parent / f.strip()).resolve() for f in (v or "").split(",") if f.strip()]


def _vtype_elements(cfg: Path):
    """Every ``<vType>`` element of the configuration's additional and route files, in SUMO's
    load order (a file that does not parse is skipped: SUMO reports it itself)."""
    for f in _cfg_files(cfg, "additional-files") + _cfg_files(cfg, "route-files"):
        try:
            root = ET.parse(f).getroot()
        except (OSError, ET.ParseError):
            continue
        yield from root.iter("vType")


def write_twins(cfg: Path, vtypes: set[str] | None, out: Path,
                cf_default: str = "Krauss") -> dict[str, str]:
    """Writes ``out``, an additional file with a bounding twin of each vType of ``vtypes`` (None:
    every vType of the files) that
    runs on a non-Krauss model (read from the configuration's route and additional files): the
    same attributes and parameters, ``carFollowModel="Krauss" sigma="0"``. Returns vType → twin
    id. A commanded vehicle runs on its twin; SUMO's own model drives it (free road, junctions)
    on its own vType. A vType that names no model runs on ``cf_default`` (SUMO's
    ``--default.carfollowmodel``)."""
    import copy
    twins, els = {}, []
    for el in _vtype_elements(cfg):
        tid = el.get("id")
        if (vtypes is not None and tid not in vtypes) or tid in twins:
            continue
        if _model_of(el, cf_default) in BOUNDING_MODELS:
            continue
        t = copy.deepcopy(el)
        for c in [c for c in t if c.tag.startswith("carFollowing-")]:
            t.remove(c)
        t.set("id", tid + TWIN_SUFFIX)
        t.set("carFollowModel", "Krauss")
        t.set("sigma", "0")
        for k in list(t.attrib):
            if k in ("delta", "stepping", "adaptFactor", "adaptTime", "cc1", "cc2", "cc3",
                     "cc4", "cc5", "cc6", "cc7", "cc8", "cc9", "tmp1", "tmp2", "tmp3",
                     "tmp4", "tmp5", "speedControlGain", "gapClosingControlGainSpeed",
                     "gapClosingControlGainSpace", "gapControlGainSpeed", "gapControlGainSpace",
                     "collisionAvoidanceGainSpeed", "collisionAvoidanceGainSpace",
                     "collisionAvoidanceOverride", "security", "estimation", "k", "phi",
                     "taulast", "epsilon", "sigmaerror", "jerkmax", "treaction", "tpreview",
                     "tPersDrive", "tPersEstimate", "vehdynamics", "maxvehpreview",
                     "dawdleFactor"):
                del t.attrib[k]
        twins[tid] = tid + TWIN_SUFFIX
        els.append(t)
    if twins:
        root = ET.Element("additional")
        root.extend(els)
        out.parent.mkdir(parents=True, exist_ok=True)
        ET.ElementTree(root).write(out, encoding="unicode")
    return twins


def run(cfg: Path, session: Session | None, vtypes: list[str], end: float | None = None,
        use_traci: bool = False, seed: int = 42, on_server_loss: str = "fail", log=None,
        record: bool = True, leader_length_as: float | None = None,
        sumo_args: list[str] | None = None, twin: bool = False,
        count_calls: bool = False, observer: str = "auto") -> ScenarioResult:
    """Runs ``cfg`` (see :func:`platoon_bridge.scenario.run`)."""
    end = run_end(cfg, end)
    cf_default = default_model(cfg, sumo_args)
    args = ["-c", str(cfg), "--seed", str(seed), "--end", repr(end), *(sumo_args or [])]
    log = log or (lambda msg: print(msg, file=sys.stderr))
    with tempfile.TemporaryDirectory(prefix="platoon-twins-") as tmp:
        twins = {}
        if session is not None and twin:
            driven = None if vtypes == ["*"] else (set(vtypes) or marked_vtypes(cfg))
            twins = write_twins(cfg, driven, Path(tmp) / "twins.add.xml", cf_default)
            if twins:
                adds = [str(p) for p in _cfg_files(cfg, "additional-files")]
                args += ["--additional-files", ",".join(adds + [str(Path(tmp) / "twins.add.xml")])]
        sumo = Sumo(args, use_traci=use_traci, base_flags=NEUTRAL_FLAGS, count_calls=count_calls)
        try:
            res = _run(sumo, cfg, session, vtypes, end, on_server_loss, log, record,
                       leader_length_as, twins, cf_default, observer)
            res.sumo_calls = sumo.calls
            return res
        finally:
            sumo.close()


def marked_vtypes(cfg: Path) -> set[str]:
    """The vTypes of the configuration's files with ``<param key="platoon.driven" value="true"/>``."""
    return {el.get("id") for el in _vtype_elements(cfg)
            if any(p.get("key") == "platoon.driven" and p.get("value", "").lower() == "true"
                   for p in el.iter("param"))}


def driven_vtypes_arg(cfg: Path, spec: str | None) -> list[str]:
    """The vTypes a ``--vtypes`` argument names (comma-separated), else the marked ones (``[]``),
    else, on a network nobody marked (any public one), ``["*"]``: every road vType."""
    vtypes = [s for s in (spec or "").split(",") if s]
    if not vtypes and not marked_vtypes(cfg):
        return ["*"]
    return vtypes


class _LaneInfo:
    """What the measures need of a lane, read once per lane (lanes do not change during a run):
    its length, and whether one of its links yields (minor link, stop sign, all-way stop)."""

    def __init__(self, L, E):
        self.L, self.E = L, E
        self.len: dict[str, float] = {}
        self.minor: dict[str, bool] = {}
        self.merge: dict[str, bool] = {}
        self.multi: dict[str, bool] = {}
        self.internal: dict[str, tuple[str, str]] | None = None   # see on_path
        self.into: dict[str, int] | None = None   # links into each lane (see plain_ahead)
        self.plain: dict[tuple[str, str], tuple[str, float] | None] = {}

    def length(self, lane: str) -> float:
        n = self.len.get(lane)
        if n is None:
            n = self.len[lane] = self.L.getLength(lane)
        return n

    def beside(self, lane: str) -> bool:
        """Whether another lane runs beside ``lane`` (a normal lane of an edge of two or more)."""
        m = self.multi.get(lane)
        if m is None:
            edge = lane.rpartition("_")[0]
            m = self.multi[lane] = bool(edge) and edge[0] != ":" and self.E.getLaneNumber(edge) > 1
        return m

    def merge_zone(self, lane: str) -> bool:
        """Whether ``lane`` ends where a lane beside it goes on (a lane drop, an acceleration
        lane), or lies beside such a lane: where SUMO's lane changer merges vehicles and asks
        their neighbours to make room."""
        m = self.merge.get(lane)
        if m is None:
            edge, _, idx = lane.rpartition("_")
            m = False
            if edge and edge[0] != ":" and idx.isdigit():
                n = self.E.getLaneNumber(edge)
                ends = [not self.L.getLinks(f"{edge}_{i}") for i in range(n)]
                if any(ends) and not all(ends):
                    i = int(idx)
                    m = any(ends[j] for j in (i - 1, i, i + 1) if 0 <= j < n)
            self.merge[lane] = m
        return m

    def plain_ahead(self, V, vid: str, lane: str, to_end: float, reach: float) -> bool:
        """Whether every link the vehicle meets within ``reach`` m on its route (``to_end``:
        the rest of its lane) is a plain continuation: a priority link (state ``M``: no signal,
        no sign to yield at) whose way through the junction crosses or merges with no other
        (``getInternalFoes`` of its internal lane empty), the only link into its target lane,
        that lane not a merge's (:meth:`merge_zone`), and no lower speed limit on the way or on
        the target lane than on the lane it leaves. SUMO's junction model has nobody to
        weigh there, so the model may drive on (measured: the null test holds either way, and on
        SUMO's A10 motorway SUMO drove 29.6 % of the vehicle-steps, now 20.8 %). Where the route
        ends within ``reach`` m, a lane does not continue on the route, or a link is not plain:
        False (SUMO drives the approach)."""
        if self.into is None:
            self.into = {}
            for ln in self.L.getIDList():
                if ln[:1] != ":":
                    for c in self.L.getLinks(ln):
                        self.into[c[0]] = self.into.get(c[0], 0) + 1
        route = V.getRoute(vid)
        i = V.getRouteIndex(vid)
        cur, dist = lane, to_end
        while i + 1 < len(route):
            key = (cur, route[i + 1])
            step = self.plain.get(key, False)
            if step is False:
                step = None   # (the link's target lane, the way's length), None: not plain
                for c in self.L.getLinks(cur):
                    to, via, state = c[0], c[4], c[5]   # TraCIConnection's fields
                    if to.rpartition("_")[0] == route[i + 1]:
                        # (without internal lanes, a network built with --no-internal-links,
                        # the foes cannot be told: not plain)
                        # (a lower speed limit on the way or beyond — a turn's internal lane,
                        # a slower road: SUMO's own model slows for it before the junction, the
                        # model knows only the lane it is on; measured: 11 and 16 vehicle-steps
                        # above the allowed speed on two generated cities without this)
                        limit = self.L.getMaxSpeed(cur)
                        if (state == "M" and via and not self.L.getInternalFoes(via)
                                and self.into.get(to, 0) == 1 and not self.merge_zone(to)
                                and self.L.getMaxSpeed(via) >= limit
                                and self.L.getMaxSpeed(to) >= limit):
                            step = (to, self.length(via) + self.length(to))
                        break
                self.plain[key] = step
            if step is None:
                return False
            dist += step[1]
            if dist >= reach:
                return True
            cur, i = step[0], i + 1
        return False

    def on_path(self, V, vid: str, lane: str, leader_lane: str) -> bool:
        """Whether ``leader_lane`` (not ``lane``, the vehicle's own) lies on the vehicle's way:
        an edge of its remaining route, or a junction's internal lane that leads from its own
        lane (or a later edge of its route) to a later edge of its route. ``getLeader`` also
        answers a junction's foes — a vehicle turning into the same edge from another approach,
        one crossing, one leaving the same lane in another direction — with a geometric gap
        (measured: a foe turning in 160 m ahead answered at gap 0 m); SUMO's own model weighs
        those with its junction model (``MSVehicle::adaptToLinkLeaders``), not as a leader."""
        route = V.getRoute(vid)
        ahead = route[V.getRouteIndex(vid):]
        if leader_lane[:1] != ":":
            return leader_lane.rpartition("_")[0] in ahead
        if self.internal is None:
            self.internal = self._internal_paths()
        src, dst = self.internal.get(leader_lane, (None, None))
        return (src is not None and dst in ahead
                and (src == lane or src.rpartition("_")[0] in ahead[1:]))

    def _internal_paths(self) -> dict[str, tuple[str, str]]:
        """Internal lane → (the normal lane its link leaves, the edge it leads to), for every
        link of the network (an internal lane may come in several segments)."""
        out = {}
        for lane in self.L.getIDList():
            if lane[:1] == ":":
                continue
            for link in self.L.getLinks(lane):
                cur, seen = link[4], []
                while cur and cur[0] == ":" and cur not in seen:
                    seen.append(cur)
                    nxt = self.L.getLinks(cur)
                    cur = nxt[0][0] if nxt else ""
                dst = link[0].rpartition("_")[0]
                for c in seen:
                    out.setdefault(c, (lane, dst))
        return out

    def yields(self, lane: str) -> bool:
        m = self.minor.get(lane)
        if m is None:
            m = self.minor[lane] = any(not link[1] or link[5] in MINOR_LINKS
                                       for link in self.L.getLinks(lane))
        return m


class _Signals:
    """Red-light violations, measured where SUMO says what happened: a vehicle whose lane changes
    from a signalised link's incoming lane to that link's internal (or outgoing) lane entered the
    link during the step just simulated, under the state its light has now (SUMO switches lights
    before it moves vehicles). The controlled links are read once per light."""

    def __init__(self, TL):
        self.TL = TL
        # incoming lane → [(internal or outgoing lane, light, link index)]
        self.links: dict[str, list[tuple[str, str, int]]] = {}
        for tls in TL.getIDList():
            for k, group in enumerate(TL.getControlledLinks(tls)):
                for inc, out, via in group:
                    self.links.setdefault(inc, []).append((via or out, tls, k))
                    if via:
                        self.links[inc].append((out, tls, k))
        self.state: dict[str, str] = {}
        self.state_at = -1.0

    def passed_red(self, prev_lane: str, lane: str, now: float) -> tuple[str, int] | None:
        for target, tls, k in self.links.get(prev_lane, ()):
            if target == lane:
                if self.state_at != now:
                    self.state.clear()
                    self.state_at = now
                s = self.state.get(tls)
                if s is None:
                    s = self.state[tls] = self.TL.getRedYellowGreenState(tls)
                return (tls, k) if k < len(s) and s[k] in RED else None
        return None


def _planning_distance(v: float, accel: float, decel: float, tau: float, dt: float) -> float:
    """How far ahead SUMO plans a vehicle's approach to the links it meets (MSVehicle::
    planMoveInternal: one step at the highest next speed plus its brake gap), with
    PLANNING_MARGIN_M: within it, a junction's approach is SUMO's."""
    vmax = v + accel * dt
    return vmax * (dt + tau) + vmax * vmax / (2.0 * decel) + PLANNING_MARGIN_M


def _count_change(res: ScenarioResult, tid: str, cause: str) -> None:
    """One commanded step whose speed SUMO decided (``cause``), in all and for vType ``tid``."""
    res.sumo_changed[cause] = res.sumo_changed.get(cause, 0) + 1
    by_type = res.sumo_changed_by_vtype.setdefault(tid, {})
    by_type[cause] = by_type.get(cause, 0) + 1


def _count_both(shares: dict, tid: str) -> None:
    """One command that the server limited and SUMO changed too (counted once in the
    ``safety_changed_vehicle_steps``, under both causes in ``safety_changed_by_cause``)."""
    counts = shares[tid]
    counts[BOTH_CHANGED] = counts.get(BOTH_CHANGED, 0) + 1


def _stop_within(V, vid: str, lane: str, pos: float, reach: float, with_stops: set) -> bool:
    """Whether the vehicle's next ``<stop>`` is within ``reach`` m (or it is stopped): SUMO then
    drives it — a commanded speed would replace SUMO's stop speed (``processNextStop`` acts
    before the TraCI speed in ``MSCFModel::finalizeSpeed``)."""
    nxt = V.getStops(vid, 1)
    if not nxt:
        with_stops.discard(vid)
        return False
    if V.isStopped(vid):
        return True
    st = nxt[0]
    if st.lane == lane:
        return st.endPos - pos < reach
    d = V.getDrivingDistance(vid, st.lane.rsplit("_", 1)[0], st.endPos)
    return 0.0 <= d < reach


class _Getters:
    """What ``getAllSubscriptionResults`` would answer, read with plain libsumo getters: every
    vehicle's speed (and road or position, for flows and the time-space diagram), and for the
    vehicles of ``observed`` what the model and the measures need."""

    def __init__(self, V, tc, position: bool, distance: bool, road: bool, own: bool, lanes):
        self.V, self.tc = V, tc
        self.observed: set[str] = set()
        self.position, self.distance, self.road = position, distance, road
        self.own = own   # SUMO's own speed and the blinkers: only where a server commands
        self.lanes = lanes
        names = ("getSpeed", "getLeader", "getAllowedSpeed", "getLaneID", "getLanePosition",
                 "getSpeedWithoutTraCI", "getSignals", "getRoadID", "getPosition", "getDistance")
        self.fns = {n: self.getter(n) for n in names}   # bound once, not per step

    def getter(self, name: str):
        """libsumo's ``vehicle.<name>``, as the compiled function its Python wrapper calls where
        there is one (each wrapper is a plain pass-through; calling past it made the five reads
        per vehicle 1.80 → 1.43 µs, measured interleaved on Bologna's first 900 s). Its
        ``getLeader`` answers ``("", -1)`` without a leader, never the wrapper's legacy ``None``;
        the loop reads either as no leader. Through any other object (``bench``'s call counter)
        its own attribute."""
        try:
            import libsumo
            from libsumo import _libsumo
        except ImportError:
            return getattr(self.V, name)
        if self.V is not libsumo.vehicle:
            return getattr(self.V, name)
        return getattr(_libsumo, f"vehicle_{name}", None) or getattr(self.V, name)

    def read(self) -> dict:
        V, tc, get = self.V, self.tc, self.fns.__getitem__
        K_SPEED, K_LEADER, K_ALLOWED, K_LANE, K_LANEPOS, K_OWN, K_ROAD, K_POSITION, K_DISTANCE = (
            tc.VAR_SPEED, tc.VAR_LEADER, tc.VAR_ALLOWED_SPEED, tc.VAR_LANE_ID, tc.VAR_LANEPOSITION,
            tc.VAR_SPEED_WITHOUT_TRACI, tc.VAR_ROAD_ID, tc.VAR_POSITION, tc.VAR_DISTANCE)
        speed, leader, allowed = get("getSpeed"), get("getLeader"), get("getAllowedSpeed")
        lane, lane_pos, own = get("getLaneID"), get("getLanePosition"), get("getSpeedWithoutTraCI")
        observed, with_own = self.observed, self.own
        K_SIGNALS, signals, beside = tc.VAR_SIGNALS, get("getSignals"), self.lanes.beside
        road, get_road = self.road, get("getRoadID")   # (an observed vehicle's is its lane's)
        extra = [(k, f) for k, f, on in ((K_POSITION, get("getPosition"), self.position),
                                         (K_DISTANCE, get("getDistance"), self.distance)) if on]
        out = {}
        for vid in V.getIDList():
            if vid in observed:
                r = {K_SPEED: speed(vid), K_LEADER: leader(vid, LOOKAHEAD),
                     K_ALLOWED: allowed(vid), K_LANE: lane(vid), K_LANEPOS: lane_pos(vid)}
                if with_own:
                    r[K_OWN] = own(vid)
                    if beside(r[K_LANE]):
                        r[K_SIGNALS] = signals(vid)
            else:
                r = {K_SPEED: speed(vid)}
                if road:
                    r[K_ROAD] = get_road(vid)
            for k, f in extra:
                r[k] = f(vid)
            out[vid] = r
        return out


# The measures' constants (scenario.py), handed to the compiled observer: one source of each.
OBSERVER_CONSTANTS = {"lookahead": LOOKAHEAD, "free_gap": FREE_GAP, "stop_below": STOP_BELOW,
                      "moving_above": MOVING_ABOVE, "speed_tolerance": SPEED_TOLERANCE,
                      "logged_events": LOGGED_EVENTS}
_OBSERVER_NOTE: list[str] = []   # why the compiled observer is unavailable, logged once a process


def _compiled_observer(observer: str, log, **kw):
    """The compiled loop of a libsumo run (:mod:`platoon_bridge.observe`), or None
    where it is unavailable and ``observer`` is ``auto`` (the Python loop then runs; the reason
    is logged once per process). ``observer="compiled"`` makes unavailability an error."""
    from . import observe
    try:
        return observe.Observer(constants=OBSERVER_CONSTANTS, **kw)
    except observe.Unavailable as e:
        if observer == "compiled":
            raise UsageError(f"--observer compiled: {e}") from None
        if not _OBSERVER_NOTE:
            _OBSERVER_NOTE.append(str(e))
            log(f"platoon_bridge: the compiled observer is unavailable, the bridge's loop runs "
                f"in Python (slower): {e}")
        return None


def _next_step(sumo, S, end: float) -> tuple[float, float, float] | None:
    """SUMO's next step unless the run is over (no vehicle expected any more, or ``end``
    reached): the ``perf_counter`` times at the start, before and after ``simulationStep``;
    None when over."""
    ts = time.perf_counter()
    with sumo.guard("simulation"):
        if S.getMinExpectedNumber() <= 0 or S.getTime() >= end - 1e-9:
            return None
    t_step = time.perf_counter()
    sumo.step()
    return ts, t_step, time.perf_counter()


def _compiled_loop(sumo, res: ScenarioResult, obs, driver: ServerDriver, session, end: float,
                   log, record: bool) -> ScenarioResult:
    """The run with the loop in compiled code (the same as the Python loop of :func:`_run`,
    which stays the reference): per step one call reads SUMO, measures and, where a server
    drives (``session``), builds the request; the server answers; one call applies the
    answer. Without a session it only measures."""
    from .observe import BadAnswer
    S = sumo.t.simulation
    res.observer = "compiled"
    if session is not None:
        encode = obs.encoded(stepping=session.model.kind == "sumo-idm")
    t0 = time.perf_counter()
    try:
        while (times := _next_step(sumo, S, end)) is not None:
            ts, t_step, t_read = times
            res.steps += 1
            with sumo.guard("reading the simulation"):
                events = obs.step()
                n = obs.request_size() if obs.drive_now() else 0
            _take_events(res, events, log)
            t_call = time.perf_counter()
            t_apply = None
            if n:
                # The request and the answer pass through as bytes (observe.cpp writes and
                # reads them); the SUMO ids and the driven vehicles to hand back are listed only
                # for an error or a lost server.
                answer = driver.step_encoded(encode, obs.request_names, hand_back=obs.ctrl_names)
                if answer is None:
                    res.server_lost = driver.lost
                    with sumo.guard("handing vehicles back to SUMO"):
                        obs.lost()
                    continue
                t_apply = time.perf_counter()
                try:
                    with sumo.guard("applying the speeds"):
                        c = obs.apply_answer(answer)
                except BadAnswer as e:
                    raise ServerAnswerInvalid(session.step_index - 1, obs.request_names(),
                                              str(e)) from None
                session.counted(n, c["limited"], c["out_of_domain"], c["emergency_braking"])
            t_done = time.perf_counter()
            t_apply = t_apply or t_done
            res.phase_s.append((t_read - t_step, t_call - t_read, t_apply - t_call,
                                t_done - t_apply))
            res.step_wall_s.append(t_done - ts)
        res.wall_s = time.perf_counter() - t0
        r = obs.results()
        _take_results(res, r)
        for name in ("driven_vehicles", "driven_vehicle_steps", "commanded_steps",
                     "server_limited", "commanded_speed_violations", "commanded_brakings",
                     "overlaps", "driven_speed_sum"):
            setattr(res, name, r[name])
        res.max_driven = r["max_driven"]
        res.sumo_changed = dict(r["sumo_changed"])
        res.sumo_changed_by_size = dict(r["sumo_changed_by_size"])
        res.sumo_changed_by_vtype = {t: dict(c) for t, c in r["sumo_changed_by_vtype"].items()}
        res.shares = {t: dict(c) for t, c in r["shares"].items()}
        if record:
            res.samples = obs.samples()
            if not res.loop and len(res.samples):
                res.x_len = column_max(res.samples, 1)
    finally:
        obs.close()
    _session_stats(res, session)
    return res


def _drop_in(cols: dict, stepping: list[float] | None) -> dict:
    """The request's drop-in columns (``drop_in`` of ``Session.step``) from a loop's columns by
    their short names; ``stepping``: each vehicle's IDM stepping, sent for ``sumo-idm`` only."""
    out = {"allowed_speed_mps": cols["allowed"], "max_accel_mps2": cols["accel"],
           "decel_mps2": cols["decel"], "emergency_decel_mps2": cols["edecel"],
           "min_gap_m": cols["mingap"], "time_headway_s": cols["tau"],
           "leader_decel_mps2": cols["ldecel"], "leader_accel_mps2": cols["laccel"]}
    if stepping is not None:
        out["idm_stepping_s"] = stepping
    return out


def _take_events(res: ScenarioResult, events: list[dict], log) -> None:
    """The compiled observer's events of one step, into ``res`` and the log."""
    for ev in events:
        if "log" in ev:
            log(ev["log"])
        elif "collision" in ev:
            res.collisions.append(ev["collision"])
        else:
            res.red_light_violations.append(ev["red_light"])


def _take_results(res: ScenarioResult, r: dict) -> None:
    """The compiled observer's measures (``obs.results()``) into ``res``."""
    for name in ("departed", "arrived", "teleports", "vehicle_steps", "stops",
                 "observed_steps", "speed_violations", "emergency_brakings", "free_steps",
                 "speed_std_steps", "speed_sum", "speed_std_sum", "max_over_allowed",
                 "max_decel", "free_speed_sum"):
        setattr(res, name, r[name])
    res.min_gap = math.inf if r["min_gap"] is None else r["min_gap"]
    res.edge_entries = dict(r["edge_entries"])


def _session_stats(res: ScenarioResult, session) -> None:
    """What the session counted over the run, into ``res``."""
    if session is not None:
        res.server_calls, res.server_s = session.calls, session.call_s
        res.safety_limited = session.limited
        res.out_of_domain = session.out_of_domain
        res.server_emergency = session.emergency_braking
        res.safety = session.safety


def _run(sumo, cfg, session, vtypes, end, on_server_loss, log, record, leader_length_as, twins,
         cf_default, observer="auto"):
    import traci.constants as tc
    # The variables read per vehicle and step, bound once (a local is the cheapest lookup).
    K_SPEED, K_LEADER, K_ALLOWED, K_LANE, K_LANEPOS, K_OWN, K_ROAD, K_POSITION, K_DISTANCE = (
        tc.VAR_SPEED, tc.VAR_LEADER, tc.VAR_ALLOWED_SPEED, tc.VAR_LANE_ID, tc.VAR_LANEPOSITION,
        tc.VAR_SPEED_WITHOUT_TRACI, tc.VAR_ROAD_ID, tc.VAR_POSITION, tc.VAR_DISTANCE)
    K_SIGNALS = tc.VAR_SIGNALS
    V, S, T, L = sumo.t.vehicle, sumo.t.simulation, sumo.t.vehicletype, sumo.t.lane
    E, TL = sumo.t.edge, sumo.t.trafficlight
    with sumo.guard("network"):
        edges = [e for e in E.getIDList() if not e.startswith(":")]
        signals = _Signals(TL)
        loop = _loop_offsets(E, L)
    # Flow per edge: counting entries per edge costs one call per edge and step, per vehicle one
    # read of its road; take the cheaper one for this network. Where every vType is observed
    # (``*``: compare, null) each vehicle's lane is read anyway, and its edge is the lane's.
    per_edge = len(edges) <= 200 and vtypes != ["*"]
    lanes = _LaneInfo(L, E)
    ring = loop is not None
    extra = ((K_DISTANCE,) if ring else (K_POSITION,)) if record else ()
    if sumo.use_traci:
        blinkers = (K_SIGNALS,) if session is not None else ()   # read for ``cooperating``
        # TraCI's subscribe takes the leader's distance as a parameter of VAR_LEADER.
        def subscribe(vid, observed, extra):
            if observed:
                V.subscribe(vid, (K_LEADER, K_SPEED, K_ALLOWED,
                                  K_LANE, K_LANEPOS,
                                  K_OWN) + blinkers + extra,
                            parameters={K_LEADER: ("d", LOOKAHEAD)})
            else:
                V.subscribe(vid, (K_SPEED,) + (() if per_edge else (K_ROAD,)) + extra)
    else:
        # libsumo: plain getters, not subscriptions. In-process a call costs well under a
        # microsecond, while a subscription is evaluated inside simulationStep and converted to
        # Python dicts (bench, 1000 cars: SUMO's step 21 ms with a subscription per vehicle
        # against SUMO alone's 5.7, reading 27 ms). The loop reads the same dict either way.
        getters = _Getters(V, tc, record and not ring, record and ring, not per_edge,
                           session is not None, lanes)

        def subscribe(vid, observed, extra):
            if observed:
                getters.observed.add(vid)
    dt = S.getDeltaT()
    with sumo.guard("reading vTypes"):
        types = list(T.getIDList())
        left_to_sumo = {}
        if vtypes == ["*"]:
            # Every road vType (compare and null on a network nobody marked): rail, water, air
            # and foot are no car-following a model learned on road traffic should drive.
            classes = {t: T.getVehicleClass(t) for t in types}
            left_to_sumo = {t: c for t, c in classes.items() if c in NOT_ROAD_CLASSES}
            vtypes = [t for t in types if t not in left_to_sumo]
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
                         observed_types=sorted(observed), design="sumo",
                         left_to_sumo=left_to_sumo)
    idmap = IdMap()
    no_leader_length = session.model.default_leader_length_m if session is not None else 0.0
    vtype_params = _Types(T)
    models = vtype_models(cfg, cf_default)
    yield_tol: dict[str, float] = {}   # vType → how much lower SUMO's own speed must be

    def yield_tolerance(tid: str) -> float:
        """YIELD_TOLERANCE, plus the most a dawdling vType's imperfection lowers its own speed
        in one step (a commanded twin does not dawdle)."""
        t = yield_tol.get(tid)
        if t is None:
            t = YIELD_TOLERANCE
            if tid not in twins and models.get(tid, cf_default) in DAWDLING_MODELS:
                t += T.getImperfection(tid) * vtype_params.get(tid)[0] * dt
            yield_tol[tid] = t
        return t
    ctrl: dict[str, None] = {}      # driven vehicles now in the network (insertion order)
    watched: dict[str, None] = {}   # vehicles of the observed vTypes now in the network
    ended: list[int] = []
    type_of: dict[str, str] = {}
    moved: dict[str, bool] = {}
    start_x: dict[str, float] = {}
    last_speed: dict[str, float] = {}
    last_lane: dict[str, str] = {}
    edge_of: dict[str, str] = {}
    commanded: dict[str, float] = {}   # driven vehicle → the speed commanded for this step
    limited_cmds: set[str] = set()     # those of them whose answer the server limited
    yielding: dict[str, float] = {}    # driven vehicle SUMO drives → the model's speed for it
    last_commanded: dict[str, float] = {}
    yield_until: dict[str, float] = {}   # SUMO drives a yielding vehicle at least until then
    with_stops: set[str] = set()       # driven vehicles with a <stop> still ahead
    # lane → (length, internal, ends at a yielding or signalised link, merge zone): what the
    # loop asks of each lane, in one lookup.
    lane_facts: dict[str, tuple[float, bool, bool, bool]] = {}
    on_edge: dict[str, set] = {e: set() for e in edges}
    edge_start, C = loop if loop is not None else ({}, 0.0)
    res.loop = ring
    if ring:
        res.x_len = C
    seen_collisions: set[tuple[str, str]] = set()
    speeds: dict[str, float] = {}
    driver = ServerDriver(sumo, session, dt, on_server_loss, log,
                          "SUMO's own model drives them from now on")
    shares = res.shares
    ranges = domain_ranges(session.model) if session is not None else None
    # The model's interaction range: beyond it the model has no weight at any speed (its
    # domain's spacing ranges and margins), so a leader there leaves a free road in the share
    # accounting (issue 19's definition). A model without a domain interacts with every leader
    # SUMO reports.
    reach_m = interaction_range(ranges) if ranges else math.inf
    steppings = (vtype_steppings(cfg)
                 if session is not None and session.model.kind == "sumo-idm" else None)
    if observer == "compiled" and sumo.use_traci:
        raise UsageError("--observer compiled needs libsumo (not --traci: SUMO runs in another "
                         "process there)")
    if not sumo.use_traci and observer != "python":
        with sumo.guard("starting the compiled observer"):
            obs = _compiled_observer(observer, log, record=record, ring=ring, per_edge=per_edge,
                                     dt=dt, observed_types=sorted(observed), edges=edges,
                                     edge_start=edge_start, ring_length=C)
            if obs is not None and session is not None:
                obs.drive(driven=sorted(driven_types), twins=twins,
                          dawdling={t: models.get(t, cf_default) in DAWDLING_MODELS
                                    for t in {*types, *models}},
                          default_dawdles=cf_default in DAWDLING_MODELS, steppings=steppings,
                          ranges=ranges, reach_m=reach_m, no_leader_length=no_leader_length,
                          leader_length_as=leader_length_as,
                          command_tolerance=COMMAND_TOLERANCE, yield_tolerance=YIELD_TOLERANCE,
                          yield_hold=YIELD_HOLD_S, planning_margin=PLANNING_MARGIN_M,
                          speed_mode=SPEED_MODE)
        if obs is not None:
            return _compiled_loop(sumo, res, obs, driver, session, end, log, record)
    res.observer = "python"
    t0 = time.perf_counter()

    def hand_back(name: str) -> None:
        """SUMO's own vType model drives ``name`` from this step on (if it was commanded)."""
        if name in driver.commanding:
            V.setSpeed(name, -1)
            V.setSpeedMode(name, 31)
            if type_of[name] in twins:
                V.setType(name, type_of[name])
            driver.commanding.discard(name)

    def start_watching(vid: str, tid: str) -> None:
        if tid in observed and vid not in watched:
            watched[vid] = None
        if driver.driving and tid in driven_types and vid not in ctrl:
            ctrl[vid] = None

    while (times := _next_step(sumo, S, end)) is not None:
        ts, t_step, t_read = times
        res.steps += 1
        with sumo.guard("reading the simulation"):
            now = S.getTime()
            for vid in S.getDepartedIDList():
                res.departed += 1
                moved[vid] = False
                tid = type_of[vid] = V.getTypeID(vid)
                if ring:
                    start_x[vid] = edge_start.get(V.getRoadID(vid), 0.0) + V.getLanePosition(vid)
                subscribe(vid, tid in observed, extra)
                start_watching(vid, tid)
                if vid in ctrl and V.getStops(vid, 1):
                    with_stops.add(vid)
                if vid in ctrl:
                    res.driven_vehicles += 1
            gone = list(S.getArrivedIDList()) + list(S.getStartingTeleportIDList())
            res.arrived += S.getArrivedNumber()
            res.teleports += S.getStartingTeleportNumber()
            for vid in gone:
                last_speed.pop(vid, None)
                last_lane.pop(vid, None)
                edge_of.pop(vid, None)
                commanded.pop(vid, None)
                yielding.pop(vid, None)
                yield_until.pop(vid, None)
                with_stops.discard(vid)
                watched.pop(vid, None)
                if ctrl.pop(vid, 0) is None:
                    n = idmap.end(vid)
                    if n is not None:
                        ended.append(n)
            # Back from a teleport (after the removals above: a teleport often starts and ends
            # in the same step), driven again with fresh state.
            teleported = set(S.getEndingTeleportIDList())
            for vid in teleported:
                tid = type_of.get(vid)
                if tid is not None:
                    start_watching(vid, tid)
                    if vid in ctrl and V.getStops(vid, 1):
                        with_stops.add(vid)
            for c in S.getCollisions():
                key = (c.collider, c.victim)
                if key not in seen_collisions:
                    seen_collisions.add(key)
                    ev = {"t_s": now, "collider": c.collider, "victim": c.victim,
                          "type": c.type, "lane": c.lane, "pos_m": c.pos}
                    res.collisions.append(ev)
                    if c.collider in watched or c.victim in watched:
                        log(f"collision at t={now:g} s: {c.collider} into {c.victim} on {c.lane} "
                            f"({c.type})")
            if per_edge:
                for e in edges:
                    now_on = set(E.getLastStepVehicleIDs(e))
                    entered = len(now_on - on_edge[e])
                    if entered:
                        res.edge_entries[e] = res.edge_entries.get(e, 0) + entered
                    on_edge[e] = now_on
            sub = V.getAllSubscriptionResults() if sumo.use_traci else getters.read()
            prev_speeds, speeds = speeds, {}
            for vid, r in sub.items():
                v = r[K_SPEED]
                if v < 0.0:
                    continue   # teleporting: SUMO answers an invalid value (-2^30)
                speeds[vid] = v
                res.vehicle_steps += 1
                res.speed_sum += v
                if v > MOVING_ABOVE:
                    moved[vid] = True
                elif v < STOP_BELOW and moved.get(vid):
                    moved[vid] = False
                    res.stops += 1
                if not per_edge:
                    lane = r.get(K_LANE)
                    road = lane.rpartition("_")[0] if lane is not None else r[K_ROAD]
                    if road and road[0] != ":" and edge_of.get(vid) != road:
                        edge_of[vid] = road
                        res.edge_entries[road] = res.edge_entries.get(road, 0) + 1
                if record:
                    if ring:
                        x = (start_x.get(vid, 0.0) + r[K_DISTANCE]) % C
                    else:
                        x = r[K_POSITION][0]
                    res.samples.append((now, x, v))
            if len(speeds) > 1:
                vs = list(speeds.values())
                mean = sum(vs) / len(vs)
                res.speed_std_sum += math.sqrt(sum((x - mean) ** 2 for x in vs) / len(vs))
                res.speed_std_steps += 1
            # What SUMO did to last step's commands. A command replaces the speed SUMO's lane
            # changer asks for (MSCFModel::finalizeSpeed applies the TraCI speed after the
            # lane-change model's patchSpeed): where SUMO's own speed (getSpeedWithoutTraCI) was
            # below the commanded result, SUMO's own model drives the vehicle (for YIELD_HOLD_S at
            # least) until the model asks for less than SUMO does again — the min of the two,
            # each computed natively.
            for vid, cmd in commanded.items():
                v = speeds.get(vid)
                if v is None:
                    continue
                if abs(v - cmd) > COMMAND_TOLERANCE:
                    _count_change(res, type_of[vid], "slower" if v < cmd else "faster")
                    if vid in limited_cmds:
                        _count_both(shares, type_of[vid])
                    size = change_size_bin(abs(v - cmd))
                    res.sumo_changed_by_size[size] = res.sumo_changed_by_size.get(size, 0) + 1
                own = sub[vid].get(K_OWN, v)
                if 0.0 <= own < v - yield_tolerance(type_of[vid]):
                    yielding[vid] = cmd
                    yield_until[vid] = now + YIELD_HOLD_S
            for vid in [x for x in yielding if x not in commanded]:
                v = speeds.get(vid)
                if v is None or (yielding[vid] < v - YIELD_TOLERANCE
                                 and now >= yield_until.get(vid, 0.0) - 1e-9):
                    del yielding[vid]   # the model is the slower one again: it commands
            res.commanded_steps += len(commanded)
            last_commanded, commanded = commanded, {}
            limited_cmds = set()
            drive = bool(ctrl) and driver.driving
            # The vehicles SUMO's lane changer asks to make room: a vehicle that wants to change
            # lanes blinks (SUMO sets the blinker from its lane-change wish) and asks its follower
            # on the target lane to let it in (MSLCM_LC2013::informFollower) during one step's
            # lane changing, for the next step's speed (patchSpeed, before the TraCI speed). A
            # command made now would replace that request, and the bridge would see it in
            # getSpeedWithoutTraCI only a step late. SUMO drives the nearest follower there,
            # found among the vehicles read this step (SUMO's getNeighbors, once per blinking
            # vehicle, cost a learned run on the Bologna city network a third more: every
            # vehicle about to turn blinks too).
            cooperating: set[str] = set()
            if drive:
                targets: dict[str, list[float]] = {}   # lane → where blinking vehicles are
                for vid in watched:
                    r = sub.get(vid)
                    sig = r.get(K_SIGNALS) if r is not None else None
                    if sig and sig & 3:   # bit 0: the right blinker, bit 1: the left
                        edge, _, idx = r[K_LANE].rpartition("_")
                        to = int(idx) - 1 if sig & 1 else int(idx) + 1
                        if to >= 0:
                            targets.setdefault(f"{edge}_{to}", []).append(r[K_LANEPOS])
                if targets:
                    on: dict[str, list[tuple[float, str]]] = {}
                    for vid in watched:
                        r = sub.get(vid)
                        if r is not None and r[K_LANE] in targets:
                            on.setdefault(r[K_LANE], []).append((r[K_LANEPOS], vid))
                    for lane_id, where in targets.items():
                        behind = sorted(on.get(lane_id, ()))
                        for x in where:
                            k = bisect.bisect_right(behind, (x, "\uffff")) - 1
                            if k >= 0:
                                cooperating.add(behind[k][1])
            rows: list[tuple] = []   # one per driven vehicle, the request's columns
            names: list[str] = []
            who: list[str] = []      # per row: what drives it if the model does not
            for vid in watched:
                r = sub.get(vid)
                if r is None or vid not in speeds:
                    continue
                v = r[K_SPEED]
                tid = type_of[vid]
                lim = vtype_params.get(tid)
                accel, decel, edecel, mingap, tau, _ = lim
                allowed = r[K_ALLOWED]
                lead = r[K_LEADER]
                lane, pos = r[K_LANE], r[K_LANEPOS]
                brakings = res.emergency_brakings
                if measure_step(res, vid, v, last_speed.get(vid), allowed, decel, lane, now, dt,
                                vid in teleported, log) and vid in last_commanded:
                    res.commanded_speed_violations += 1
                if res.emergency_brakings > brakings and vid in last_commanded:
                    res.commanded_brakings += 1
                last_speed[vid] = v
                prev_lane = last_lane.get(vid)
                if prev_lane is not None and prev_lane != lane:
                    red = signals.passed_red(prev_lane, lane, now)
                    if red is not None:
                        ev = {"t_s": now, "vehicle": vid, "tls": red[0], "link": red[1]}
                        res.red_light_violations.append(ev)
                        log(f"red light passed at t={now:g} s: {vid} at {red[0]} link {red[1]}")
                last_lane[vid] = lane
                # SUMO answers some junction foes with a gap of -DBL_MAX: no usable leader.
                has = bool(lead and lead[0]) and lead[1] > -1e6
                if has:
                    # The bumper gap; a gap below minGap counts only behind a leader on this very
                    # lane (getLeader also answers vehicles merging from another path).
                    lid, gap = lead
                    bumper = gap + mingap
                    if bumper < res.min_gap and (bumper >= mingap or (
                            sub.get(lid, {}).get(K_LANE, V.getLaneID(lid)) == lane)):
                        res.min_gap = bumper
                facts = lane_facts.get(lane)
                if facts is None:
                    facts = lane_facts[lane] = (lanes.length(lane), lane[0] == ":",
                                                lanes.yields(lane) or lane in signals.links,
                                                lanes.merge_zone(lane))
                length, internal, controlled, merge = facts
                to_end = length - pos
                near = internal or to_end < FREE_GAP and controlled
                if (not has or lead[1] + mingap > FREE_GAP) and not near:
                    res.free_steps += 1
                    res.free_speed_sum += v
                if not drive or vid not in ctrl:
                    continue
                if has:
                    lid, gap = lead
                    ltid = type_of.get(lid) or V.getTypeID(lid)
                    llim = vtype_params.get(ltid)
                    ldecel, ll = llim[1], llim[5]
                    if leader_length_as is not None:
                        ll = leader_length_as
                    sp = gap + mingap + ll
                    if sp < 0.0:
                        res.overlaps += 1
                        sp = 0.0
                    lv = speeds[lid] if lid in speeds else V.getSpeed(lid)
                    # A leader braking harder than its decel right now may go on doing so.
                    # Its acceleration of the last step extrapolates it where one step spans
                    # several of the model's (a 1 s step, a 0.5 s model).
                    lp = prev_speeds.get(lid)
                    la = 0.0 if lp is None else (lv - lp) / dt
                    if -la > ldecel:
                        ldecel = -la
                else:
                    lv, sp, ll, ldecel, la = v, 0.0, no_leader_length, decel, 0.0
                # Who drives this step: the model behind a leader on its way, SUMO on a free
                # road and where a junction is within the distance SUMO plans its approach over.
                reach = _planning_distance(v, accel, decel, tau, dt)
                if merge:
                    who.append("approach")   # a merge: SUMO's lane changer drives it
                elif vid in with_stops and _stop_within(V, vid, lane, pos, reach, with_stops):
                    who.append("approach")   # a stop: SUMO drives it in and out
                elif not has:
                    who.append("free_road")
                elif vid in cooperating:
                    who.append("approach")   # making room for a lane change: SUMO's lane changer
                elif internal or (to_end < reach
                                  and not lanes.plain_ahead(V, vid, lane, to_end, reach)):
                    who.append("approach")   # a junction
                elif (lead_lane := (sub.get(lead[0], {}).get(K_LANE)
                                    or V.getLaneID(lead[0]))) != lane and not lanes.on_path(
                                        V, vid, lane, lead_lane):
                    who.append("approach")   # a junction's foe ahead: SUMO's junction model
                else:
                    who.append("")
                rows.append((idmap.get(vid), v, lv, sp, ll, has, max(allowed, 1e-3), accel,
                             decel, edecel, mingap, tau, ldecel, la))
                names.append(vid)
                res.driven_speed_sum += v
            res.driven_vehicle_steps += len(rows)
            res.max_driven = max(res.max_driven, len(rows))
            cols = [list(c) for c in zip(*rows)] if rows else [[] for _ in range(14)]
            req = dict(zip(("ids", "v", "lv", "s", "ll", "has", "allowed", "accel", "decel",
                            "edecel", "mingap", "tau", "ldecel", "laccel"), cols))
        t_call = time.perf_counter()
        t_apply = None
        if drive and req["ids"]:
            r = driver.step(names, req["ids"], req["v"], req["lv"], req["s"], req["ll"],
                            req["has"], ended, hand_back=list(ctrl), drop_in=_drop_in(
                                req, [steppings.get(type_of[n], 0.25) for n in names]
                                if steppings is not None else None))
            if r is None:
                res.server_lost = driver.lost
                with sumo.guard("handing vehicles back to SUMO"):
                    for name in ctrl:
                        if type_of[name] in twins:
                            V.setType(name, type_of[name])
                ctrl, commanded, yielding = {}, {}, {}
                limited_cmds = set()
                continue
            ended = []
            t_apply = time.perf_counter()
            with sumo.guard("applying the speeds"):
                for name, v, lv, sp, ll, a, w, lim_hit, sumo_drives in zip(
                        names, req["v"], req["lv"], req["s"], req["ll"], r.acceleration,
                        r.model_weight or [1.0] * len(names), r.limited, who):
                    share = sumo_drives or ("learned" if w >= 1.0 else
                                            "out_of_domain" if w <= 0.0 else "blended")
                    # The spacing the model sees: the server presents every leader as a car of
                    # the model's reference length at its true bumper gap
                    # (Situation::model_input), and its domain weight is of that spacing.
                    sp = sp - ll + no_leader_length
                    far = (share == "out_of_domain" and ranges is not None
                           and sp > interaction_range_at(ranges, v))
                    if far:
                        # A leader beyond the model's interaction range at this speed: a free
                        # road (the server's fallback drives it, IDM's free-road law with the
                        # far leader's small interaction term; handing it to SUMO's own model
                        # instead broke the crossing's braking test: Krauss brakes late and
                        # handed vehicles over too close to stop within decel).
                        share = "free_road"
                    counts = shares.get(type_of[name])
                    if counts is None:
                        counts = shares[type_of[name]] = dict.fromkeys(SHARES, 0)
                    counts[share] += 1
                    if far and sp <= reach_m:
                        counts[FAR_LEADER] = counts.get(FAR_LEADER, 0) + 1
                    if ranges is not None and share in ("blended", "out_of_domain"):
                        key = f"{share}:{limiting_input(ranges, v, lv, sp)}"
                        counts[key] = counts.get(key, 0) + 1
                    if sumo_drives:
                        yielding.pop(name, None)
                        hand_back(name)
                        continue
                    if lim_hit:
                        res.server_limited += 1
                        counts["server_limited"] = counts.get("server_limited", 0) + 1
                    nv = max(0.0, v + a * dt)
                    if name in yielding:
                        # SUMO's own (lane-change) speed is the lower: it drives this step.
                        yielding[name] = nv
                        _count_change(res, type_of[name], "yield")
                        if lim_hit:
                            _count_both(shares, type_of[name])
                        res.commanded_steps += 1
                        hand_back(name)
                        continue
                    if name not in driver.commanding:
                        V.setSpeedMode(name, SPEED_MODE)
                        twin = twins.get(type_of[name])
                        if twin is not None:
                            V.setType(name, twin)
                    V.setSpeed(name, nv)
                    driver.commanding.add(name)
                    commanded[name] = nv
                    if lim_hit:
                        limited_cmds.add(name)
            for name in set(driver.commanding) - ctrl.keys():
                driver.commanding.discard(name)
        t_done = time.perf_counter()
        t_apply = t_apply or t_done
        res.phase_s.append((t_read - t_step, t_call - t_read, t_apply - t_call, t_done - t_apply))
        res.step_wall_s.append(t_done - ts)
    res.wall_s = time.perf_counter() - t0
    _session_stats(res, session)
    if not ring and res.samples:
        res.x_len = column_max(res.samples, 1)
    return res

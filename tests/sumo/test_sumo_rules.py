"""The bridge's design (``scenario``, platoon_bridge/sumo_rules.py): SUMO keeps its rules, the model commands the speed behind a leader. Its null test — SUMO's own IDM served as the
model (``platoon serve --model sumo-idm``) through the bridge must give SUMO alone's traffic, judged
by SUMO's own statistic-output and tripinfo-output — on generated networks with signals and with
priority junctions; and the share accounting on scenarios with a known answer."""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import unittest
import xml.etree.ElementTree as ET
from pathlib import Path

from support import binary, run_bridge, tmpdir

from platoon_bridge.__main__ import DROP_IN_MODEL
from platoon_bridge.server import LocalServer

TOOLS = Path(os.environ.get("SUMO_HOME", "/usr/share/sumo")) / "tools"   # randomTrips.py


def generated(d: Path, period: str, *netgenerate: str) -> Path:
    """A netgenerate network in ``d`` with randomTrips' traffic of SUMO's default vType (fixed
    seeds), 600 s at 0.5 s steps; returns the .sumocfg."""
    d.mkdir(parents=True, exist_ok=True)
    p = subprocess.run(["netgenerate", *netgenerate, "--no-turnarounds", "-o", str(d / "net.net.xml"),
                        "--no-warnings"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    p = subprocess.run([sys.executable, str(TOOLS / "randomTrips.py"), "-n", str(d / "net.net.xml"),
                        "-o", str(d / "trips.xml"), "-p", period, "-e", "400", "--seed", "7",
                        "--fringe-factor", "5", "--trip-attributes",
                        'departLane="best" departSpeed="max"'], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    cfg = d / "run.sumocfg"
    cfg.write_text("""<configuration>
    <input><net-file value="net.net.xml"/><route-files value="trips.xml"/></input>
    <time><begin value="0"/><end value="600"/><step-length value="0.5"/></time>
    <processing><time-to-teleport value="300"/></processing>
</configuration>
""")
    return cfg


def on_ramp(d: Path) -> Path:
    """A freeway on-ramp in ``d`` (netconvert from plain XML): a two-lane main road, a one-lane
    ramp joining it as the right lane of a 250 m three-lane section, which then drops back to
    two lanes; random arrivals of SUMO's default vType, 3,000 veh/h on the main road and 600
    veh/h on the ramp, 900 s of demand in a 1,200 s run at 0.5 s steps. Returns the .sumocfg."""
    d.mkdir(parents=True, exist_ok=True)
    (d / "n.nod.xml").write_text(
        '<nodes><node id="a" x="0" y="0"/><node id="b" x="1200" y="0"/>'
        '<node id="c" x="1450" y="0"/><node id="d" x="2600" y="0"/>'
        '<node id="r" x="700" y="-150"/></nodes>')
    (d / "n.edg.xml").write_text(
        '<edges><edge id="ab" from="a" to="b" numLanes="2" speed="27.78"/>'
        '<edge id="rb" from="r" to="b" numLanes="1" speed="22.22"/>'
        '<edge id="bc" from="b" to="c" numLanes="3" speed="27.78"/>'
        '<edge id="cd" from="c" to="d" numLanes="2" speed="27.78"/></edges>')
    (d / "n.con.xml").write_text(
        '<connections><connection from="ab" to="bc" fromLane="0" toLane="1"/>'
        '<connection from="ab" to="bc" fromLane="1" toLane="2"/>'
        '<connection from="rb" to="bc" fromLane="0" toLane="0"/></connections>')
    p = subprocess.run(["netconvert", "-n", "n.nod.xml", "-e", "n.edg.xml", "-x", "n.con.xml",
                        "-o", "net.net.xml", "--no-warnings"], cwd=d, capture_output=True,
                       text=True)
    assert p.returncode == 0, p.stderr
    (d / "routes.xml").write_text(
        '<routes><route id="main" edges="ab bc cd"/><route id="ramp" edges="rb bc cd"/>'
        '<flow id="m" route="main" begin="0" end="900" probability="0.833" departLane="best" '
        'departSpeed="max"/><flow id="q" route="ramp" begin="0" end="900" probability="0.167" '
        'departLane="best" departSpeed="max"/></routes>')
    cfg = d / "run.sumocfg"
    cfg.write_text("""<configuration>
    <input><net-file value="net.net.xml"/><route-files value="routes.xml"/></input>
    <time><begin value="0"/><end value="1200"/><step-length value="0.5"/></time>
</configuration>
""")
    return cfg


def straight_road(d: Path, length_m: int, speed: str) -> None:
    """``d``/net.net.xml: one straight one-lane edge ``ab`` of ``length_m`` m at ``speed`` m/s."""
    d.mkdir(parents=True, exist_ok=True)
    (d / "n.nod.xml").write_text(f'<nodes><node id="a" x="0" y="0"/>'
                                 f'<node id="b" x="{length_m}" y="0"/></nodes>')
    (d / "n.edg.xml").write_text(f'<edges><edge id="ab" from="a" to="b" numLanes="1" '
                                 f'speed="{speed}"/></edges>')
    p = subprocess.run(["netconvert", "-n", "n.nod.xml", "-e", "n.edg.xml", "-o", "net.net.xml",
                        "--no-warnings"], cwd=d, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr


# A driven platoon of SUMO-default cars (Krauss with ``sigma``) behind a slow car that makes
# ``stops`` (``<stop>`` elements) on the one-lane road of :func:`one_lane`.
QUEUE_BEHIND_A_STOP = (
    '<vType id="slow" maxSpeed="8" sigma="0"/><vType id="car" sigma="{sigma}">'
    '<param key="platoon.driven" value="true"/></vType><route id="r" edges="ab"/>'
    '<vehicle id="lead" type="slow" route="r" depart="0" departSpeed="8">{stops}</vehicle>'
    '<flow id="f" type="car" route="r" begin="2" end="40" period="4" departSpeed="8"/>')


def one_lane(name: str, length_m: int, speed: str, routes: str, end_s: int) -> str:
    """A .sumocfg of ``routes`` (the inside of ``<routes>``) on :func:`straight_road`, ``end_s``
    s at 0.5 s steps, in a fresh folder; returns its path."""
    d = tmpdir(name)
    straight_road(d, length_m, speed)
    (d / "r.rou.xml").write_text(f"<routes>{routes}</routes>")
    (d / "run.sumocfg").write_text(
        '<configuration><input><net-file value="net.net.xml"/><route-files value="r.rou.xml"/>'
        f'</input><time><end value="{end_s}"/><step-length value="0.5"/></time></configuration>')
    return str(d / "run.sumocfg")


def small_signalised_grid(name: str) -> Path:
    """netgenerate's 3×3 grid of signalised junctions (200 m, 2 lanes), SUMO's default cars."""
    return generated(tmpdir(name), "1.0", "--grid", "--grid.number", "3", "--grid.length", "200",
                     "--default.lanenumber", "2", "--default-junction-type", "traffic_light")


def with_drop_in_server(*args: str) -> subprocess.CompletedProcess:
    """``run_bridge(*args, --server …)`` against a `platoon serve` of the default drop-in model
    started for it and stopped after."""
    srv = LocalServer(model=DROP_IN_MODEL, binary=binary()).start()
    try:
        return run_bridge(*args, "--server", srv.address)
    finally:
        srv.stop()


def crossings_grid(name: str) -> Path:
    """netgenerate's 3×3 grid of signalised junctions with sidewalks and pedestrian crossings,
    persons walking and SUMO's default cars (randomTrips, fixed seeds), junction collisions
    checked and a short time-to-teleport: SUMO alone has collisions (cars into persons on the
    crossings) and teleports there."""
    d = tmpdir(name)
    net = d / "net.net.xml"
    p = subprocess.run(["netgenerate", "--grid", "--grid.number", "3", "--grid.length", "200",
                        "--default-junction-type", "traffic_light", "--sidewalks.guess",
                        "--crossings.guess", "--no-turnarounds", "-o", str(net), "--no-warnings"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    for args in (["-o", str(d / "ped.rou.xml"), "--pedestrians", "-p", "1", "--seed", "5"],
                 ["-o", str(d / "car.trips.xml"), "-p", "0.7", "--seed", "3", "--fringe-factor",
                  "5", "--prefix", "c", "--trip-attributes",
                  'departLane="best" departSpeed="max"']):
        p = subprocess.run([sys.executable, str(TOOLS / "randomTrips.py"), "-n", str(net),
                            "-e", "400", *args], capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
    (d / "run.sumocfg").write_text("""<configuration>
    <input><net-file value="net.net.xml"/><route-files value="car.trips.xml,ped.rou.xml"/></input>
    <time><begin value="0"/><end value="600"/><step-length value="0.5"/></time>
    <processing><collision.check-junctions value="true"/><time-to-teleport value="20"/></processing>
</configuration>
""")
    return d / "run.sumocfg"


class CompiledObserver(unittest.TestCase):
    """A run without a server on libsumo is measured in compiled code (observe.cpp); the Python
    loop is the reference. Both must give the same summary, every count and every sum."""

    def same(self, cfg: Path, vtypes: list[str], end: float | None = None, server=None,
             **kw) -> dict:
        """Both loops' summaries of one run of ``cfg``, held equal; ``server``: a LocalServer
        driving ``vtypes`` (a fresh session each), else SUMO alone."""
        from platoon_bridge import scenario
        from platoon_bridge.client import Client
        got = {}
        for observer in ("python", "compiled"):
            client = session = None
            if server is not None:
                client = Client(server.address).connect()
                session = client.open_session(scenario.step_length(cfg), client_name="observer",
                                              drop_in=True, simulator_keeps_safety=True)
            try:
                res = scenario.run(cfg, session, vtypes, end, observer=observer,
                                   log=lambda m: None, **kw)
            finally:
                if session is not None:
                    session.close()
                    client.close()
            self.assertEqual(res.observer, observer)
            s = scenario.summary(res)
            s.pop("timing")
            s.pop("observer")
            got[observer] = (s, res.samples)
        (a, sa), (b, sb) = got["python"], got["compiled"]
        self.assertEqual(sorted(a), sorted(b))
        for k in a:
            if isinstance(a[k], float):
                self.assertAlmostEqual(a[k], b[k], delta=1e-9 * max(1.0, abs(a[k])), msg=k)
            else:
                self.assertEqual(a[k], b[k], k)
        self.assertEqual(len(sa), len(sb))
        for p, q in zip(sa, sb):
            for x, y in zip(p, q):
                self.assertAlmostEqual(x, y, delta=1e-9 * max(1.0, abs(x)))
        self.assertGreater(a["observed_vehicle_steps"], 1000)
        return a

    def test_shipped_scenarios(self):
        from platoon_bridge import scenario
        # Signals and stops (arterial), a closed loop (ring: positions along it), two marked
        # vTypes with the per-edge flow count (lanedrop_mixed), a merge (onramp).
        for name, vtypes in (("arterial", ["*"]), ("ring", []), ("lanedrop_mixed", []),
                             ("onramp", ["*"])):
            with self.subTest(name):
                s = self.same(scenario.resolve_config(name), vtypes, 300)
                if name == "ring":
                    self.assertTrue(s["closed_loop"])
                else:
                    self.assertGreater(s["free_flow_vehicle_steps"], 0)

    def test_the_server_driving(self):
        # The driving loop in compiled code against the Python one, with the same server: equal
        # commands give equal traffic, so any difference in reading, who drives, the request,
        # applying the answer or the share accounting shows in the summary.
        from platoon_bridge import scenario
        with LocalServer(model=DROP_IN_MODEL, binary=binary()) as srv:
            for name, vtypes, kw in (("arterial", ["*"], {}), ("ring", [], {}),
                                     ("lanedrop_mixed", [], {}), ("onramp", ["*"], {}),
                                     ("offramp", [], {}), ("lanedrop_mixed", [], {"twin": True}),
                                     ("onramp", [], {"leader_length_as": 4.7})):
                with self.subTest(name, **kw):
                    s = self.same(scenario.resolve_config(name), vtypes, 300, server=srv, **kw)
                    self.assertGreater(s["commanded_vehicle_steps"], 1000)
                    self.assertGreater(s["learned_vehicle_steps"], 0)
            s = self.same(crossings_grid("observer-crossings-driven"), ["*"], server=srv)
            self.assertGreater(s["teleports"], 0)
            self.assertGreater(s["approach_vehicle_steps"], 0)
        # SUMO's IDM served (the null test's model): the request's stepping column.
        with LocalServer(model="sumo-idm", binary=binary()) as srv:
            s = self.same(scenario.resolve_config("crossing"), ["*"], 300, server=srv)
            self.assertGreater(s["commanded_vehicle_steps"], 1000)

    def test_the_request_is_what_protobuf_writes_and_a_bad_answer_applies_nothing(self):
        # The compiled loop sends the request and reads the answer as bytes (observe.cpp): each
        # step's bytes must be protobuf's own serialization of the request's columns (every
        # field: ended ids, the drop-in columns, sumo-idm's stepping). A malformed answer, or
        # one that does not fit the request, is refused before anything is applied: a run
        # offered one at every step, then the true one, is the run without them.
        from unittest import mock
        from platoon_bridge import observe, scenario, stubs, sumo_rules
        from platoon_bridge.client import Client
        pb2, _ = stubs.load()
        encoded, apply_answer = observe.Observer.encoded, observe.Observer.apply_answer
        seen = {"steps": 0, "ended": 0, "stepping": 0, "refused": set()}

        def checked_encoded(obs, stepping):
            encode = encoded(obs, stepping)

            def check(session_id, step_index):
                wire = encode(session_id, step_index)
                names, ids, cols, ended = obs.request()
                req = pb2.StepRequest(
                    session_id=session_id, step_index=step_index, vehicle_ids=ids,
                    speed_mps=cols["v"], leader_speed_mps=cols["lv"], spacing_m=cols["s"],
                    leader_length_m=cols["ll"], has_leader=cols["has"], ended_ids=ended,
                    **sumo_rules._drop_in(cols, cols["stepping"] if stepping else None))
                self.assertEqual(wire, req.SerializeToString())
                self.assertEqual(obs.request_names(), names)
                seen["steps"] += 1
                seen["ended"] += bool(ended)
                seen["stepping"] += stepping
                return wire
            return check

        def offered_bad_first(obs, answer):
            n = obs.request_size()
            one = pb2.StepResponse(acceleration_mps2=[0.5]).SerializeToString()
            short = pb2.StepResponse(acceleration_mps2=[0.5] * n,
                                     limited=[False] * (n + 1)).SerializeToString()
            for case, bad, why in (("cut", answer[:-3], "truncated"),
                                   ("wire type", b"\x0f", "wire type 7"),
                                   ("too few", one, f"1 acceleration_mps2 for {n} vehicles"),
                                   ("too many", short, f"{n + 1} limited for {n} vehicles")):
                if n == 1 and case == "too few":
                    continue
                with self.assertRaises(observe.BadAnswer) as e:
                    apply_answer(obs, bad)
                self.assertIn(why, str(e.exception))
                seen["refused"].add(case)
            return apply_answer(obs, answer)

        def run(model, cfg, patched):
            with LocalServer(model=model, binary=binary()) as srv:
                client = Client(srv.address).connect()
                session = client.open_session(scenario.step_length(cfg), drop_in=True,
                                              simulator_keeps_safety=True)
                try:
                    with (mock.patch.multiple(observe.Observer, encoded=checked_encoded,
                                              apply_answer=offered_bad_first)
                          if patched else contextlib.nullcontext()):
                        res = scenario.run(cfg, session, ["*"], 200, observer="compiled",
                                           log=lambda m: None)
                finally:
                    session.close()
                    client.close()
            s = scenario.summary(res)
            s.pop("timing")
            return s

        for model, name in ((DROP_IN_MODEL, "arterial"), ("sumo-idm", "crossing")):
            with self.subTest(model):
                cfg = scenario.resolve_config(name)
                self.assertEqual(run(model, cfg, True), run(model, cfg, False))
        self.assertGreater(seen["steps"], 300)
        self.assertGreater(seen["ended"], 10)
        self.assertGreater(seen["stepping"], 100)
        self.assertEqual(len(seen["refused"]), 4)

    def test_without_a_usable_cache_python_measures_or_compiled_is_an_error(self):
        # A cache folder that cannot be made (below a file): `auto` measures in Python and says
        # why once; `--observer compiled` is a usage error naming the cache.
        bad = {"PLATOON_BRIDGE_CACHE": str(Path(__file__).resolve() / "cache")}
        out = tmpdir("observer-no-cache")
        p = run_bridge("scenario", "--config", "ring", "--sumo-only", "--end", "20", "--out",
                       str(out), env_extra=bad)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("the compiled observer is unavailable", p.stderr)
        self.assertEqual(json.loads((out / "summary.json").read_text())["observer"], "python")
        p = run_bridge("scenario", "--config", "ring", "--sumo-only", "--observer", "compiled",
                       "--end", "20", "--out", str(out), env_extra=bad)
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn("--observer compiled: the cache", p.stderr)
        p = run_bridge("scenario", "--config", "ring", "--sumo-only", "--end", "20", "--out",
                       str(out))
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertEqual(json.loads((out / "summary.json").read_text())["observer"], "compiled")
        # TraCI runs in another process: nothing to link against.
        p = run_bridge("scenario", "--config", "ring", "--sumo-only", "--traci", "--observer",
                       "compiled", "--end", "20", "--out", str(out))
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn("needs libsumo (not --traci", p.stderr)

    def test_collisions_and_teleports(self):
        s = self.same(crossings_grid("observer-crossings"), ["*"])
        self.assertGreater(s["collisions"], 0)
        self.assertGreater(s["teleports"], 0)
        self.assertGreater(s["emergency_brakings"], 0)


class NullTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.srv = LocalServer(model="sumo-idm", binary=binary()).start()

    @classmethod
    def tearDownClass(cls):
        cls.srv.stop()

    def null(self, cfg: Path, name: str) -> dict:
        out = tmpdir(f"null-{name}")
        p = run_bridge("null", "--config", str(cfg), "--server", self.srv.address,
                       "--out", str(out))
        print(f"\n{name}:\n{p.stdout.strip()}", file=sys.stderr)
        self.assertEqual(p.returncode, 0, p.stdout[-3000:] + p.stderr[-3000:])
        r = json.loads((out / "null.json").read_text())
        self.assertEqual(r["bridge_summary"]["model"], "sumo-idm")
        self.assertEqual(r["seeds"], 5)
        by = {row["measure"]: row for row in r["rows"]}
        # Every vehicle was driven through the server, and it did drive some of them.
        self.assertGreater(by["inserted"]["bridge"], 100)
        self.assertGreater(r["bridge_summary"]["commanded_vehicle_steps"], 1000)
        self.assertTrue(all(row["passed"] for row in r["rows"]), r["rows"])
        return r

    def test_null_on_a_signalised_grid(self):
        self.null(generated(tmpdir("null-grid-net"), "1.0", "--grid", "--grid.number", "3",
                            "--grid.length", "200", "--default.lanenumber", "2",
                            "--default-junction-type", "traffic_light"), "grid")

    def test_null_on_priority_junctions(self):
        self.null(generated(tmpdir("null-prio-net"), "1.0", "--rand", "--rand.iterations", "40",
                            "--seed", "5", "--default.lanenumber", "1", "--default.speed", "16.67",
                            "--default-junction-type", "priority"), "priority")

    def test_null_on_a_generated_on_ramp(self):
        # Merging traffic: SUMO's lane changer asks vehicles on the main road to make room and
        # the merging ones to adapt (speed advice TraCI does not show; the bridge leaves the
        # followers of blinking vehicles to SUMO). Holds here; the shipped, denser on-ramp's
        # waiting time does not (sumo_scenarios/README.md "Still off").
        r = self.null(on_ramp(tmpdir("null-onramp-net")), "generated on-ramp")
        self.assertGreater(r["bridge_summary"]["learned_vehicle_steps"],
                           r["bridge_summary"]["observed_vehicle_steps"] / 2)

    def test_null_on_the_shipped_crossing(self):
        # An unsignalised priority crossing whose turning and crossing cars getLeader answers
        # as leaders of the cars on the other approaches (a car turning in 160 m ahead of a
        # minor-road car, at gap 0 m): followed as leaders they had minor-road cars brake and
        # wait 7.9 s instead of SUMO's 9.8. SUMO's junction model weighs them
        # (``_LaneInfo.on_path``).
        r = self.null(Path("crossing"), "crossing")
        s = r["bridge_summary"]
        self.assertGreater(s["learned_vehicle_steps"], s["observed_vehicle_steps"] / 2)

    def test_null_on_the_rest_of_the_shipped_suite(self):
        # Signals (arterial), merges at a lane drop with and without trucks, a speed limit that
        # changes. (The rings have no trips; the on-ramp's waiting time is off by 0.06 s at
        # seed 1 — SUMO's lane-change speed advice, which TraCI does not show: see
        # sumo_scenarios/README.md "Still off".)
        for name in ("arterial", "lanedrop", "lanedrop_mixed", "speedzone"):
            with self.subTest(name):
                self.null(Path(name), name)

    def test_null_on_the_shipped_offramp(self):
        # Cars cutting across a three-lane freeway to an exit: SUMO's lane changer asks the
        # follower on the target lane to make room one step ahead of the speed it sets, which a
        # command replaced (time loss 13.30 s against SUMO alone's 11.69-12.79 s). SUMO now
        # drives the nearest follower of a blinking vehicle.
        self.null(Path("offramp"), "offramp")


class Compare(unittest.TestCase):
    """``compare``: the drop-in model against the ``sumo`` program alone, on SUMO's own outputs,
    over the same seeds, on a network nobody marked (every vType driven)."""

    def test_compare_on_a_signalised_grid(self):
        cfg = small_signalised_grid("compare-grid-net")
        out = tmpdir("compare-grid")
        p = with_drop_in_server("compare", "--config", str(cfg), "--seeds", "2", "--end", "300",
                                "--out", str(out))
        print(f"\ncompare:\n{p.stdout.strip()}", file=sys.stderr)
        self.assertEqual(p.returncode, 0, p.stdout[-3000:] + p.stderr[-3000:])
        r = json.loads((out / "compare.json").read_text())
        self.assertEqual(r["model"], DROP_IN_MODEL)
        self.assertEqual(r["seeds"], [1, 2])
        self.assertEqual(r["driven_vtypes"], ["DEFAULT_VEHTYPE"], "none marked: every vType")
        for s in r["model_summaries"]:
            self.assertGreater(s["commanded_vehicle_steps"], 500)
            self.assertGreater(s["learned_vehicle_steps"], 0)
        by = {row["measure"]: row for row in r["rows"]}
        for run in ("alone", "model"):
            for seed_row in r["per_seed"][run]:
                self.assertGreater(seed_row["inserted"], 100)
                self.assertGreater(seed_row["trips (arrived)"], 50)
        # The two SUMO outputs agree: statistic-output's trips are tripinfo-output's rows.
        for run in ("alone", "model"):
            for seed, seed_row in zip(r["seeds"], r["per_seed"][run]):
                rows = (out / f"{run}-{seed}.tripinfo.xml").read_text().count("<tripinfo ")
                self.assertEqual(seed_row["trips (arrived)"], rows)
        t = by["mean time loss s"]
        alone = [x["mean time loss s"] for x in r["per_seed"]["alone"]]
        self.assertAlmostEqual(t["alone_mean"], sum(alone) / 2)
        self.assertAlmostEqual(t["difference_pct"],
                               100 * (t["model_mean"] - t["alone_mean"]) / t["alone_mean"])
        self.assertEqual(t["within"], abs(t["model_mean"] - t["alone_mean"]) <= t["tolerance"])
        self.assertIn("| mean time loss s |", (out / "compare.md").read_text())
        # SUMO alone is the `sumo` program; the bridge observing the same run (--sumo-only,
        # libsumo) sees the same traffic: observing changes nothing.
        obs = tmpdir("compare-grid-observed")
        p = run_bridge("scenario", "--config", str(cfg), "--sumo-only", "--vtypes", "*",
                       "--seed", "1", "--end", "300", "--out", str(obs))
        self.assertEqual(p.returncode, 0, p.stderr[-3000:])
        s = json.loads((obs / "summary.json").read_text())
        self.assertEqual(s["departed"], r["per_seed"]["alone"][0]["inserted"])
        self.assertEqual(s["arrived"], r["per_seed"]["alone"][0]["trips (arrived)"])

    def test_bench_on_a_users_scenario(self):
        # `bench --config`: a user's scenario five ways, one run each (times are measured and
        # printed, never asserted): the rows, their ratios and the bridge runs' split.
        cfg = small_signalised_grid("bench-grid-net")
        out = tmpdir("bench-grid")
        p = with_drop_in_server("bench", "--config", str(cfg), "--end", "200", "--seed", "1",
                                "--repeat", "2", "--out", str(out))
        print(f"\nbench --config:\n{p.stdout.strip()}", file=sys.stderr)
        self.assertEqual(p.returncode, 0, p.stdout[-3000:] + p.stderr[-3000:])
        r = json.loads((out / "bench.json").read_text())
        self.assertEqual(r["vtypes"], ["*"], "none marked: every vType")
        self.assertEqual(r["repeat"], 2)
        for row in r["rows"]:
            self.assertEqual(row["rounds"], 2)
            self.assertEqual(len(row["wall_s_rounds"]), 2)
            self.assertEqual(row["wall_s"], sorted(row["wall_s_rounds"])[1])   # the median round
        runs = {row["run"]: row for row in r["rows"]}
        self.assertEqual(len(runs), 5)
        base = runs["sumo program alone"]["wall_s"]
        inproc = runs["SUMO alone in Python (simulationStep only)"]["wall_s"]
        for row in runs.values():
            self.assertGreater(row["wall_s"], 0.0)
            self.assertAlmostEqual(row["x_sumo_program"], row["wall_s"] / base)
            self.assertAlmostEqual(row["x_sumo_in_python"], row["wall_s"] / inproc)
        only, driven = runs["scenario --sumo-only"], runs["scenario, server driving"]
        # Both bridge runs see the same traffic start (same seed, same insertion), and the
        # parts of a run are never more than the run.
        self.assertGreater(only["departed"], 50)
        self.assertEqual(only["driven_vehicle_steps"], 0)
        self.assertGreater(driven["driven_vehicle_steps"], 500)
        self.assertGreater(driven["grpc_s"], 0.0)
        for row in (only, driven):
            parts = row["sumo_step_s"] + row["read_s"] + row["grpc_s"] + row["apply_s"]
            self.assertLessEqual(parts, row["wall_s"])
        # The compiled loop reads (and commands) the vehicles in C++: Python makes a few calls
        # a step (the end test, the step), far below one per vehicle.
        for row in (only, driven):
            self.assertEqual(row["observer"], "compiled")
            self.assertGreater(row["sumo_calls_per_vehicle_step"], 0.0)
            self.assertLess(row["sumo_calls_per_vehicle_step"], 0.2)
        self.assertIn("× sumo", p.stdout)
        self.assertIn("with --sumo-only", p.stdout)


class Shares(unittest.TestCase):
    """summary.json's share accounting where the answer is known."""

    @classmethod
    def setUpClass(cls):
        cls.srv = LocalServer(model="int-lstm", binary=binary()).start()

    @classmethod
    def tearDownClass(cls):
        cls.srv.stop()

    def scenario(self, config: str, *extra: str) -> dict:
        out = tmpdir(f"shares-{Path(config).stem}-{'-'.join(extra)}")
        p = run_bridge("scenario", "--config", config, "--server", self.srv.address, *extra,
                       "--out", str(out))
        self.assertEqual(p.returncode, 0, p.stderr[-3000:])
        print(f"\n{config} {extra}: {p.stdout.strip()}", file=sys.stderr)
        s = json.loads((out / "summary.json").read_text())
        shares = sum(s[f"{k}_vehicle_steps"] for k in
                     ("learned", "blended", "out_of_domain", "free_road", "approach"))
        self.assertEqual(shares, s["driven_vehicle_steps"], "the shares partition the steps")
        self.assertEqual(sum(v["learned_vehicle_steps"] for v in s["shares_by_vtype"].values()),
                         s["learned_vehicle_steps"])
        # The sizes of SUMO's changes partition them.
        by = s["safety_changed_by_cause"]
        self.assertEqual(sum(by["sumo_by_size"].values()), by["sumo_slower"] + by["sumo_faster"])
        # Which input left the domain partitions the blended and the outside-the-domain steps.
        for share in ("blended", "out_of_domain"):
            self.assertEqual(sum(s[f"{share}_by_input"].values()), s[f"{share}_vehicle_steps"])
            self.assertEqual(sorted(s[f"{share}_by_input"]), ["delta_v", "spacing", "speed"])
        return s

    def lone_car(self) -> str:
        """One driven car alone on a straight 3 km road: a free road all the way."""
        d = tmpdir("lone-car")
        straight_road(d, 3000, "25")
        (d / "r.rou.xml").write_text(
            '<routes><vType id="car" accel="2.6" decel="4.5"><param key="platoon.driven" '
            'value="true"/></vType><route id="r" edges="ab"/><vehicle id="v" type="car" '
            'route="r" depart="0" departSpeed="0"/></routes>')
        (d / "run.sumocfg").write_text(
            '<configuration><input><net-file value="net.net.xml"/><route-files value="r.rou.xml"/>'
            '</input><time><end value="100"/><step-length value="0.5"/></time></configuration>')
        return str(d / "run.sumocfg")

    def test_free_road_is_all_free_road(self):
        s = self.scenario(self.lone_car())
        self.assertGreater(s["driven_vehicle_steps"], 100)
        self.assertEqual(s["free_road_vehicle_steps"], s["driven_vehicle_steps"])

    def test_jam_on_the_ring_is_learned(self):
        # 22 cars on 230 m: every car has a leader at a jam's spacing, inside the shipped
        # model's domain (congested I-80): every step the model is asked is learned at full
        # weight. The ring's junctions (one per edge) are plain continuations — a priority link,
        # no foe, no merge — so SUMO drives no approach to them (it drove 15 % of the steps near
        # them before plain links were the model's), only the steps on their short internal
        # lanes (26 of 13,200 here).
        t = self.scenario("ring", "--end", "300")
        self.assertEqual(t["collisions"], 0)
        self.assertGreater(t["driven_vehicle_steps"], 10000)
        self.assertEqual(t["learned_vehicle_steps"] + t["approach_vehicle_steps"],
                         t["driven_vehicle_steps"])
        self.assertGreater(t["learned_vehicle_steps"], 0.99 * t["driven_vehicle_steps"])

    def test_dawdling_is_not_a_lane_change_request(self):
        # A driven platoon of SUMO-default Krauss cars (sigma 0.5: each step SUMO's own speed is
        # cut at random by up to sigma·accel·dt) behind a slower car that stops twice on a
        # one-lane road (the platoon queues behind it, where SUMO's safe speed binds): no lane to
        # change to, no junction, so nothing SUMO's lane changer could ask for. SUMO's own
        # speed less its dawdling draw is never below the commanded result: the model drives
        # every command. (Read without the draw, SUMO's own speed handed 3,881 of the 5,598
        # commands here to the dawdling model, and 84 % on SUMO's A10 motorway.)
        cfg = one_lane("dawdling", 4000, "25", QUEUE_BEHIND_A_STOP.format(
            sigma="0.5", stops='<stop lane="ab_0" endPos="600" duration="30"/>'
                               '<stop lane="ab_0" endPos="1200" duration="30"/>'), 300)
        t = self.scenario(cfg)
        self.assertGreater(t["commanded_vehicle_steps"], 1000)
        self.assertEqual(t["safety_changed_by_cause"]["sumo_lane_change_or_rule"], 0)

    def test_a_standing_queue_is_inside_the_domain_at_standstill(self):
        # The server presents every leader as a car of the model's reference length (4.7 m) at
        # its true bumper gap. A queue of SUMO-default cars (5 m long) standing minGap (2.5 m)
        # apart is at 7.2 m of it: below the drop-in model's spacing range over all speeds (the
        # 1 % quantile, 7.27 m), but inside the range its data records at standstill (the speed
        # band at 1 m/s), which is what the model's spacing weight is judged by. So the queue is
        # learned at full weight, not blended by spacing as it was before the bands.
        card = json.loads((Path(__file__).resolve().parents[2] / "models" / DROP_IN_MODEL
                           / "model.json").read_text())
        domain = card["domain"]
        self.assertGreater(domain["spacing_m"]["low"], 2.5 + 4.7, "the premise: below the marginal")
        standing = domain["spacing_by_speed"][0]
        self.assertEqual(standing["speed_low_mps"], 0.0)
        self.assertLess(standing["spacing_m"]["low"], 2.5 + 4.7, "the premise: inside the band")
        cfg = one_lane("queue-blame", 2000, "25", QUEUE_BEHIND_A_STOP.format(
            sigma="0", stops='<stop lane="ab_0" endPos="900" duration="200"/>'), 250)
        out = tmpdir("queue-blame-out")
        p = with_drop_in_server("scenario", "--config", cfg, "--out", str(out))
        self.assertEqual(p.returncode, 0, p.stderr[-3000:])
        t = json.loads((out / "summary.json").read_text())
        print(f"\nqueue behind a stop: {p.stdout.strip()}", file=sys.stderr)
        self.assertGreater(t["learned_vehicle_steps"], 500, "the queue stands 100 s or more")
        self.assertLess(t["blended_by_input"].get("spacing", 0), 0.1 * t["learned_vehicle_steps"],
                        t["blended_by_input"])

    def test_a_leader_beyond_the_reach_at_its_speed_is_a_free_road(self):
        # A driven car 78 m behind a car at its own 6 m/s (a 13 s time headway) on a 6 m/s road.
        # The default drop-in model's data has no follower at 5–7 m/s farther than about 45 m
        # behind its leader (the speed band's reach), though it has at 20–25 m/s (its farthest
        # reach, 115 m). So the leader is beyond the model's range at this speed: a free road
        # (the server's fallback drives it), counted as a far leader, not outside the domain.
        card = json.loads((Path(__file__).resolve().parents[2] / "models" / DROP_IN_MODEL
                           / "model.json").read_text())
        bands = [b for b in card["domain"]["spacing_by_speed"] if 4.0 <= b["speed_mps"] <= 8.0]
        self.assertTrue(bands, "the premise: bands around 6 m/s")
        for b in bands:
            self.assertLess(b["spacing_m"]["high"] + b["spacing_m"]["margin"], 70.0, b)
        cfg = one_lane("far-leader", 2000, "6",
                       '<vType id="slow" sigma="0" speedDev="0"/>'
                       '<vType id="car" sigma="0" speedDev="0">'
                       '<param key="platoon.driven" value="true"/></vType><route id="r" edges="ab"/>'
                       '<vehicle id="lead" type="slow" route="r" depart="0" departSpeed="6"/>'
                       '<vehicle id="f" type="car" route="r" depart="13" departSpeed="6"/>', 250)
        out = tmpdir("far-leader-out")
        p = with_drop_in_server("scenario", "--config", cfg, "--out", str(out))
        self.assertEqual(p.returncode, 0, p.stderr[-3000:])
        t = json.loads((out / "summary.json").read_text())
        print(f"\nfar leader: {p.stdout.strip()}", file=sys.stderr)
        n = t["driven_vehicle_steps"]
        self.assertGreater(n, 400)
        self.assertEqual(t["free_road_vehicle_steps"], n)
        self.assertEqual(t["free_road_far_leader_vehicle_steps"], n)
        self.assertEqual(t["shares_by_vtype"]["car"]["free_road_far_leader_vehicle_steps"], n)
        self.assertEqual(t["out_of_domain_vehicle_steps"], 0)

    def test_a_plain_link_is_the_models_unless_the_limit_drops(self):
        # Two 1 km roads at 25 m/s joined by a priority junction (link state M, no foe, the
        # only link into its lane): a plain continuation. Straight on, SUMO leaves the approach
        # to the model; as a sharp left turn, whose internal lane netconvert limits to a few m/s,
        # SUMO's own model drives the approach (it slows for the turn before the junction; the
        # model knows only the lane it is on: without that rule three of its commands entered
        # the turn above the allowed speed here, and 11 on a generated city).
        def cfg(name: str, c: tuple[int, int]) -> str:
            d = tmpdir(name)
            (d / "n.nod.xml").write_text(f'<nodes><node id="a" x="0" y="0"/><node id="b" x="1000" '
                                         f'y="0"/><node id="c" x="{c[0]}" y="{c[1]}"/></nodes>')
            (d / "n.edg.xml").write_text(
                '<edges><edge id="ab" from="a" to="b" numLanes="1" speed="25"/>'
                '<edge id="bc" from="b" to="c" numLanes="1" speed="25"/></edges>')
            p = subprocess.run(["netconvert", "-n", "n.nod.xml", "-e", "n.edg.xml", "-o",
                                "net.net.xml", "--no-warnings"], cwd=d, capture_output=True,
                               text=True)
            self.assertEqual(p.returncode, 0, p.stderr)
            net = (d / "net.net.xml").read_text()
            self.assertIn('from="ab" to="bc" fromLane="0" toLane="0" via=":b_0_0"', net)
            self.assertIn('state="M"', net)
            (d / "r.rou.xml").write_text(
                '<routes><vType id="lead" sigma="0"/><vType id="car" sigma="0"><param '
                'key="platoon.driven" value="true"/></vType><route id="r" edges="ab bc"/>'
                '<vehicle id="L" type="lead" route="r" depart="0" departSpeed="max"/>'
                '<flow id="f" type="car" route="r" begin="4" end="60" period="4" '
                'departSpeed="max"/></routes>')
            (d / "run.sumocfg").write_text(
                '<configuration><input><net-file value="net.net.xml"/><route-files '
                'value="r.rou.xml"/></input><time><end value="150"/><step-length value="0.5"/>'
                '</time></configuration>')
            return str(d / "run.sumocfg")

        runs, speed = {}, {}
        for name, c in (("straight", (2000, 0)), ("turn", (1000, 1000))):
            config = cfg(f"plain-{name}", c)
            lane = ET.parse(Path(config).parent / "net.net.xml").getroot().find(
                ".//lane[@id=':b_0_0']")
            speed[name] = float(lane.get("speed"))
            out = tmpdir(f"plain-{name}-out")
            p = with_drop_in_server("scenario", "--config", config, "--out", str(out))
            self.assertEqual(p.returncode, 0, p.stderr[-3000:])
            print(f"\nplain link, {name}: {p.stdout.strip()}", file=sys.stderr)
            runs[name] = json.loads((out / "summary.json").read_text())
        turn, straight = runs["turn"], runs["straight"]
        self.assertEqual(speed["straight"], 25.0)
        self.assertLess(speed["turn"], 8.0, "the premise: a slow turn")
        self.assertEqual(turn["speed_limit_violations_commanded"], 0)
        self.assertEqual(straight["speed_limit_violations"], 0)
        for s in runs.values():
            self.assertGreater(s["learned_vehicle_steps"], 0.4 * s["driven_vehicle_steps"])
        self.assertGreater(turn["approach_vehicle_steps"], 2 * straight["approach_vehicle_steps"])

    def test_every_vtype_means_every_road_vtype(self):
        # `--vtypes '*'` (compare and null on a network nobody marked) drives the road vTypes;
        # a tram's is left to SUMO's own model, and the summary says so.
        cfg = one_lane("road-only", 1500, "15",
                       '<vType id="car"/><vType id="streetcar" vClass="tram" length="30"/>'
                       '<route id="r" edges="ab"/>'
                       '<flow id="c" type="car" route="r" begin="0" end="100" period="5"/>'
                       '<flow id="t" type="streetcar" route="r" begin="3" end="100" period="20"/>',
                       250)
        t = self.scenario(cfg, "--vtypes", "*")
        left = t["vtypes_left_to_sumo"]
        self.assertEqual(left["streetcar"], "tram")
        self.assertEqual(left.get("DEFAULT_PEDTYPE"), "pedestrian")   # SUMO's built-in
        from platoon_bridge.sumo_rules import NOT_ROAD_CLASSES
        self.assertTrue(set(left.values()) <= NOT_ROAD_CLASSES, left)
        self.assertIn("car", t["driven_vtypes"])
        self.assertNotIn("streetcar", t["driven_vtypes"])
        self.assertNotIn("streetcar", t["shares_by_vtype"])
        self.assertGreater(t["shares_by_vtype"]["car"]["learned_vehicle_steps"], 0)
        self.assertGreaterEqual(t["arrived"], 20 + 4)   # the cars and the trams, SUMO's own

    def test_a_freeway_leaves_the_domain_by_speed(self):
        # The shipped model knows congested I-80 (speeds up to 14.3 m/s, a 3.6 m/s margin;
        # spacings up to 44 m, a 9.4 m margin): on the lane drop's 25–29 m/s freeway a leader
        # within its interaction range (53 m) is outside its domain by speed; most leaders are
        # further: a free road.
        t = self.scenario("lanedrop", "--end", "200")
        outside = t["out_of_domain_vehicle_steps"]
        self.assertGreater(outside, 100)
        self.assertGreater(t["free_road_vehicle_steps"], outside)
        self.assertGreater(t["out_of_domain_by_input"]["speed"], 0.9 * outside)


class LimitingInput(unittest.TestCase):
    """``limiting_input``: the input with the lowest of the server's per-input weights."""

    def test_the_input_furthest_outside_wins(self):
        from platoon_bridge.scenario import limiting_input
        r = {"speed": (0.0, 14.0, 4.0), "delta_v": (-3.0, 3.0, 2.0), "spacing": (6.0, 44.0, 10.0)}
        self.assertEqual(limiting_input(r, 16.0, 16.0, 50.0), "spacing")   # 0.5 vs 0.4
        self.assertEqual(limiting_input(r, 17.0, 17.0, 50.0), "speed")     # 0.25 vs 0.4
        self.assertEqual(limiting_input(r, 10.0, 5.0, 20.0), "delta_v")    # Δv −5: weight 0
        self.assertEqual(limiting_input(r, 20.0, 14.0, 60.0), "speed")     # all 0: the first

    def test_the_spacing_range_is_the_one_at_the_speed(self):
        from platoon_bridge.scenario import (interaction_range, interaction_range_at,
                                             limiting_input, spacing_range_at)
        r = {"speed": (0.0, 30.0, 5.0), "delta_v": (-3.0, 3.0, 2.0), "spacing": (6.0, 80.0, 20.0),
             "spacing_by_speed": [(1.0, (2.0, 20.0, 5.0)), (11.0, (10.0, 50.0, 10.0))]}
        self.assertEqual(spacing_range_at(r, 0.0), (2.0, 20.0, 5.0))
        self.assertEqual(spacing_range_at(r, 30.0), (10.0, 50.0, 10.0))
        low, high, margin = spacing_range_at(r, 6.0)   # halfway between the centres
        self.assertAlmostEqual(low, 6.0)
        self.assertAlmostEqual(high, 35.0)
        self.assertAlmostEqual(margin, 7.5)
        # 40 m at 1 m/s: inside the marginal range, 15 m beyond the band's (weight 0).
        self.assertEqual(limiting_input(r, 1.0, 1.0, 40.0), "spacing")
        self.assertEqual(limiting_input(r, 11.0, 11.0, 40.0), "speed")   # all inside: the first
        self.assertEqual(interaction_range(r), 100.0)
        # At a speed, the reach of the range there (a leader beyond it: a free road).
        self.assertEqual(interaction_range_at(r, 1.0), 25.0)
        self.assertEqual(interaction_range_at(r, 11.0), 60.0)
        self.assertAlmostEqual(interaction_range_at(r, 6.0), 42.5)
        del r["spacing_by_speed"]
        self.assertEqual(spacing_range_at(r, 1.0), (6.0, 80.0, 20.0))
        self.assertEqual(interaction_range_at(r, 1.0), 100.0)


if __name__ == "__main__":
    unittest.main()

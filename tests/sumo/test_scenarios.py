"""Shipped scenarios with the learned model driving the marked vTypes through the server's
drop-in layer (and with SUMO's own model): the checks a SUMO user expects of any car-following
model — no collision, the allowed speed, red lights — on any step length."""

from __future__ import annotations

import json
import os
import xml.etree.ElementTree as ET
import subprocess
from pathlib import Path
import sys
import unittest

from support import REPO, binary, run_bridge, tmpdir

from platoon_bridge.server import LocalServer


TOOLS = Path(os.environ.get("SUMO_HOME", "/usr/share/sumo")) / "tools"   # randomTrips.py

# SUMO-default Krauss cars and 12 m trucks, both driven, 85/15 % ("mix"): the traffic of the
# generated networks below.
DEFAULT_CARS_AND_TRUCKS = """<additional>
    <vType id="car" length="4.5" minGap="2.5" accel="2.6" decel="4.5" sigma="0.5" maxSpeed="50"
           speedDev="0.1" emergencyDecel="9"><param key="platoon.driven" value="true"/></vType>
    <vType id="truck" vClass="truck" length="12.0" minGap="2.5" accel="1.0" decel="4.0"
           maxSpeed="25" speedDev="0.05"><param key="platoon.driven" value="true"/></vType>
    <vTypeDistribution id="mix" vTypes="car truck" probabilities="0.85 0.15"/>
</additional>
"""


class Scenarios(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.srv = LocalServer(model="int-lstm", binary=binary()).start()

    @classmethod
    def tearDownClass(cls):
        cls.srv.stop()

    def run_scenario(self, config: str, *extra: str) -> dict:
        out = tmpdir(f"scenario-{config}-{'-'.join(extra) or 'model'}")
        p = run_bridge("scenario", "--config", config, "--server", self.srv.address, *extra,
                       "--out", str(out))
        self.assertEqual(p.returncode, 0, p.stderr)
        s = json.loads((out / "summary.json").read_text())
        png = (out / "timespace.png").read_bytes()
        self.assertTrue(png.startswith(b"\x89PNG"))
        print(f"\n{config} {extra}: {p.stdout.strip()}", file=sys.stderr)
        return s

    def test_ring_learned(self):
        s = self.run_scenario("ring", "--end", "300")
        self.assertEqual(s["model"], "int-lstm")
        self.assertEqual(s["driven_vehicles"], 22)
        self.assertEqual(s["collisions"], 0, s["collision_events"])
        self.assertEqual(s["teleports"], 0)
        self.assertTrue(s["complete"])
        # Recognised as a ring from its links (not its name): positions along the loop.
        self.assertTrue(s["closed_loop"])

    def test_ring_sumo_idm(self):
        s = self.run_scenario("ring", "--end", "300", "--sumo-only")
        self.assertEqual(s["driven_vehicles"], 0)
        self.assertEqual(s["collisions"], 0)

    def test_unsignalised_crossing_yields(self):
        # Every car driven, no traffic light: SUMO's own right-of-way check is off for driven
        # vehicles, the bridge's must keep them apart inside the junction (checked there).
        s = self.run_scenario("crossing", "--end", "300")
        self.assertEqual(s["driven_vehicles"], s["departed"])
        self.assertGreater(s["arrived"], 50)
        self.assertEqual(s["collisions"], 0, s["collision_events"])
        self.assertFalse(s["closed_loop"])
        # Gaps judged at the conflict point, as SUMO's drivers do, and the model's commands
        # braking no harder than they do: before (the bridge's own right of way), the minor
        # road waited for a gap across the whole junction (mean speed 0.73 of SUMO's) and braked
        # beyond decel twice as often. SUMO's junction model drives every approach, and it
        # brakes beyond decel there as its own cars do (int-lstm, 300 s: 10 of SUMO's own
        # brakings in the steps it drove, SUMO alone 6; 600 s: 14 and 12), so the model is
        # judged on the steps it commanded.
        sumo = self.run_scenario("crossing", "--end", "300", "--sumo-only")
        self.assertGreater(s["mean_speed_mps"], 0.9 * sumo["mean_speed_mps"])
        self.assertLessEqual(s["emergency_brakings_commanded"], sumo["emergency_brakings"])

    def test_stop_signs_need_a_halt(self):
        # One car alone on the minor road of the crossing: at a yield sign (the shipped net, link
        # state "m") it slows to see the foe lanes and goes on without stopping; rebuilt with stop
        # signs (netconvert priority_stop, link state "s") it halts at the line first, as SUMO's
        # cars do.
        nets = REPO / "sumo_scenarios" / "networks"
        d = tmpdir("stop-signs")
        nod = (nets / "crossing.nod.xml").read_text().replace('type="priority"',
                                                              'type="priority_stop"')
        self.assertIn("priority_stop", nod)
        (d / "crossing.nod.xml").write_text(nod)
        p = subprocess.run(["netconvert", "--no-turnarounds", "-n", str(d / "crossing.nod.xml"),
                            "-e", str(nets / "crossing.edg.xml"), "-o", str(d / "stop.net.xml"),
                            "--no-warnings"], capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn('state="s"', (d / "stop.net.xml").read_text())
        (d / "one.rou.xml").write_text("""<routes>
    <vType id="car" length="4.7" minGap="2.0" carFollowModel="IDM" accel="1.4" decel="2.0"
           tau="1.5" maxSpeed="30" speedDev="0">
        <param key="platoon.driven" value="true"/>
    </vType>
    <vehicle id="minor" type="car" depart="0" departSpeed="desired">
        <route edges="sc cn"/>
    </vehicle>
</routes>
""")
        stops = {}
        for name, net in (("yield", nets / "crossing.net.xml"), ("stop", d / "stop.net.xml")):
            (d / f"{name}.sumocfg").write_text(f"""<configuration>
    <input><net-file value="{net}"/><route-files value="one.rou.xml"/></input>
    <time><begin value="0"/><end value="120"/><step-length value="0.5"/></time>
</configuration>
""")
            for extra in ((), ("--sumo-only",)):
                s = self.run_scenario(str(d / f"{name}.sumocfg"), "--fail-on", "collision",
                                      *extra)
                self.assertEqual(s["arrived"], 1)
                stops[name, bool(extra)] = s["stops"]
        self.assertEqual(stops["stop", True], 1)    # SUMO's car halts at the stop sign …
        self.assertEqual(stops["stop", False], 1)   # … and so does the driven one
        self.assertEqual(stops["yield", False], 0)  # at a yield sign with no foe it need not

    def test_speed_limits_ahead(self):
        # A 30 m/s road dropping to 16.67 m/s, then a right turn (its internal lane ~7 m/s):
        # getAllowedSpeed tells only the current lane's limit; the learned cars must slow before
        # each lower one, as SUMO's do, and never drive above the lane's limit.
        s = self.run_scenario("speedzone", "--end", "300")
        self.assertGreater(s["driven_vehicles"], 50)
        self.assertGreater(s["arrived"], 20)
        self.assertEqual(s["speed_limit_violations"], 0)
        self.assertEqual(s["collisions"], 0, s["collision_events"])

    def test_no_overtaking_on_the_right(self):
        # A slow SUMO vehicle (20 m/s) on the left lane, driven cars at 30 m/s behind it on the
        # lane to its right, none of them changing lanes: SUMO's cars stay behind it (its
        # lane-change model forbids passing on the right above 60 km/h), and so must the driven
        # ones (setSpeed overrides that advice; the bridge sends it to the server).
        nets = REPO / "sumo_scenarios" / "networks"
        d = tmpdir("keep-right")
        (d / "keepright.rou.xml").write_text("""<routes>
    <vType id="slow" length="4.7" minGap="2.0" maxSpeed="20" accel="1.4" decel="2.0" sigma="0"
           lcKeepRight="0" lcSpeedGain="0" lcStrategic="-1"/>
    <vType id="car" length="4.7" minGap="2.0" carFollowModel="IDM" accel="1.4" decel="2.0"
           tau="1.5" maxSpeed="30" speedDev="0" lcKeepRight="0" lcSpeedGain="0" lcStrategic="-1">
        <param key="platoon.driven" value="true"/>
    </vType>
    <route id="r" edges="up down"/>
    <vehicle id="slow" type="slow" route="r" depart="0" departLane="2" departSpeed="20"/>
    <flow id="cars" type="car" route="r" begin="4" end="40" period="6" departLane="1"
          departSpeed="30"/>
</routes>
""")
        (d / "keepright.sumocfg").write_text(f"""<configuration>
    <input><net-file value="{nets}/lanedrop.net.xml"/><route-files value="keepright.rou.xml"/></input>
    <time><begin value="0"/><end value="200"/><step-length value="0.5"/></time>
</configuration>
""")
        cfg = str(d / "keepright.sumocfg")
        learned = self.run_scenario(cfg, "--fail-on", "collision,speed-limit")
        sumo = self.run_scenario(cfg, "--sumo-only")
        self.assertEqual(learned["driven_vehicles"], 6)
        # Both kinds of car drive about the slow vehicle's speed, not their own 30 m/s.
        self.assertLess(sumo["free_flow_speed_mps"], 24.0)
        self.assertLess(learned["free_flow_speed_mps"], 24.0)
        self.assertLess(abs(learned["free_flow_speed_mps"] - sumo["free_flow_speed_mps"]),
                        0.05 * sumo["free_flow_speed_mps"])

    def test_bench_reports_every_part_of_the_step(self):
        # `bench` as users run it (small, to be quick): a row per size, with SUMO alone, the
        # co-simulated step and its parts, and the floor, all measured (times are never asserted).
        out = tmpdir("bench")
        p = run_bridge("bench", "--server", self.srv.address, "--vehicles", "12,30", "--steps",
                       "8", "--out", str(out))
        self.assertEqual(p.returncode, 0, p.stderr)
        rows = json.loads((out / "bench.json").read_text())
        self.assertEqual([r["vehicles"] for r in rows], [12, 30])
        for r in rows:
            self.assertEqual(r["steps"], 8)
            for k in ("sumo_alone_step_ms", "driven_step_ms", "floor_step_ms", "sumo_step_ms",
                      "read_ms", "grpc_ms", "apply_ms"):
                self.assertGreater(r[k], 0.0, k)
            self.assertAlmostEqual(r["ratio"], r["driven_step_ms"] / r["sumo_alone_step_ms"])
            self.assertAlmostEqual(r["floor_ratio"],
                                   r["floor_step_ms"] / r["sumo_alone_step_ms"])
            self.assertEqual(r["collisions"], 0)
            # Every driven car is read and commanded each step, in compiled code (observe.cpp):
            # Python's calls into SUMO are the step's few (the end test, the step), fewer than
            # one per vehicle even with 12 cars.
            self.assertGreater(r["sumo_calls_per_vehicle_step"], 0.0)
            self.assertLess(r["sumo_calls_per_vehicle_step"], 1.0)
        self.assertIn("floor", p.stdout)
        self.assertIn("calls/veh", p.stdout)

    def test_merging_vehicles_get_room(self):
        # The lane drop: a third of the traffic must leave the ending lane. SUMO's lane-change
        # model asks the follower on the target lane to make room; for driven followers the
        # bridge passes that on (without it the driven cars queued at the lane's end: mean speed
        # 20.0 against SUMO's 25.7 m/s over 600 s).
        learned = self.run_scenario("lanedrop", "--end", "400", "--fail-on", "collision")
        sumo = self.run_scenario("lanedrop", "--end", "400", "--sumo-only")
        self.assertGreater(learned["driven_vehicles"], 200)
        self.assertGreater(learned["mean_speed_mps"], 0.93 * sumo["mean_speed_mps"])
        self.assertLessEqual(learned["teleports"], sumo["teleports"])

    def generated_grid(self, net: Path, number: int, length: int, lanes: int,
                       *extra: str) -> Path:
        """netgenerate's grid of signalised junctions at ``net``, with DEFAULT_CARS_AND_TRUCKS
        written beside it as types.add.xml."""
        p = subprocess.run(["netgenerate", "--grid", "--grid.number", str(number),
                            "--grid.length", str(length), "--default.lanenumber", str(lanes),
                            "--default-junction-type", "traffic_light", *extra,
                            "--no-turnarounds", "-o", str(net), "--no-warnings"],
                           capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, p.stderr)
        (net.parent / "types.add.xml").write_text(DEFAULT_CARS_AND_TRUCKS)
        return net

    def mixed_trips(self, net: Path, d: Path, period: str, seed: str) -> None:
        """randomTrips' traffic on ``net`` into ``d``/trips.xml: one vehicle every ``period`` s
        for 400 s of the DEFAULT_CARS_AND_TRUCKS mix (``d``/types.add.xml), from the fringe."""
        p = subprocess.run([sys.executable, str(TOOLS / "randomTrips.py"), "-n", str(net), "-o",
                            str(d / "trips.xml"), "-p", period, "-e", "400", "--seed", seed,
                            "--fringe-factor", "5", "--additional-file", str(d / "types.add.xml"),
                            "--trip-attributes",
                            'type="mix" departLane="best" departSpeed="max"'],
                           capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, p.stderr)

    def test_generated_grid_with_lights_and_trucks(self):
        # A road network nobody tuned for: netgenerate's 4x4 grid of signalised junctions (2
        # lanes, 300 m blocks), randomTrips' traffic (fixed seed) of SUMO-default Krauss cars
        # (decel 4.5, minGap 2.5) and trucks, both driven. Krauss counts a bumper gap below
        # minGap as a collision: before the safe speed kept minGap exactly, this run had 105.
        d = tmpdir("grid")
        net = self.generated_grid(d / "grid.net.xml", 4, 300, 2)
        self.mixed_trips(net, d, "1.2", "3")
        (d / "grid.sumocfg").write_text(f"""<configuration>
    <input><net-file value="{net}"/><route-files value="trips.xml"/>
        <additional-files value="types.add.xml"/></input>
    <time><begin value="0"/><end value="600"/><step-length value="0.5"/></time>
</configuration>
""")
        cfg = str(d / "grid.sumocfg")
        # (Not --fail-on speed-limit: SUMO's own cars enter these turns above the internal
        # lane's allowed speed too — 4 vehicle-steps, at most 0.96 m/s over, in the SUMO-only
        # run — and at junctions SUMO drives; the model's own commands never do, below.)
        learned = self.run_scenario(cfg, "--fail-on", "collision,red-light,min-gap")
        sumo = self.run_scenario(cfg, "--sumo-only")
        print(f"speed-limit vehicle-steps: learned run {learned['speed_limit_violations']} "
              f"(commanded {learned['speed_limit_violations_commanded']}), SUMO alone "
              f"{sumo['speed_limit_violations']}", file=sys.stderr)
        self.assertEqual(learned["speed_limit_violations_commanded"], 0)
        self.assertGreater(learned["driven_vehicles"], 250)
        self.assertEqual(learned["collisions"], 0, learned["collision_events"])
        self.assertLessEqual(learned["teleports"], sumo["teleports"])
        self.assertGreaterEqual(learned["min_bumper_gap_m"], 2.5 - 1e-6)  # minGap kept
        self.assertLess(abs(learned["free_flow_speed_mps"] - sumo["free_flow_speed_mps"]),
                        0.05 * sumo["free_flow_speed_mps"])
        # At 1 s steps too (a car 3 m before a 3.5 m/s turn entered it at 3.7 m/s before the
        # limits ahead allowed for a whole step's travel).
        (d / "grid_1s.sumocfg").write_text((d / "grid.sumocfg").read_text().replace(
            '<step-length value="0.5"/>', '<step-length value="1.0"/>'))
        s1 = self.run_scenario(str(d / "grid_1s.sumocfg"),
                               "--fail-on", "collision,red-light,min-gap")
        self.assertEqual(s1["dt_s"], 1.0)
        self.assertEqual(s1["speed_limit_violations_commanded"], 0)

    def test_pedestrian_crossings(self):
        # A 3x3 grid of signalised junctions with sidewalks and pedestrian crossings, persons
        # walking (randomTrips --pedestrians), cars and trucks driven: turning vehicles must wait
        # for persons on the crossing in their way. Before the bridge looked at crossings the
        # driven cars ran into 26 persons where SUMO's own cars ran into 9 (seed 42).
        d = tmpdir("peds")
        net = self.generated_grid(d / "p.net.xml", 3, 200, 1, "--sidewalks.guess",
                                  "--crossings.guess")
        self.assertIn('function="crossing"', net.read_text())
        for args in (["-o", str(d / "ped.rou.xml"), "--pedestrians", "-p", "2", "--seed", "5"],
                     ["-o", str(d / "car.trips.xml"), "-p", "3", "--seed", "3", "--fringe-factor",
                      "5", "--additional-file", str(d / "types.add.xml"), "--prefix", "c",
                      "--trip-attributes", 'type="mix" departLane="best" departSpeed="max"']):
            p = subprocess.run([sys.executable, str(TOOLS / "randomTrips.py"), "-n", str(net),
                                "-e", "400", *args], capture_output=True, text=True)
            self.assertEqual(p.returncode, 0, p.stderr)
        (d / "p.sumocfg").write_text(f"""<configuration>
    <input><net-file value="{net}"/><route-files value="car.trips.xml,ped.rou.xml"/>
        <additional-files value="types.add.xml"/></input>
    <time><begin value="0"/><end value="600"/><step-length value="0.5"/></time>
    <processing><collision.check-junctions value="true"/></processing>
</configuration>
""")
        cfg = str(d / "p.sumocfg")
        # SUMO 1.15's own cars run into persons on crossings too, and how often depends on the
        # seed (2-12 collisions over seeds 1-5 here): one run against one run compares two draws.
        # The null test's rule instead: over the same five seeds, the driven runs' mean within
        # SUMO alone's mean plus its own spread over the seeds (one-sided: fewer is no fault).
        learned, sumo = [], []
        for seed in range(1, 6):
            learned.append(self.run_scenario(cfg, "--seed", str(seed)))
            sumo.append(self.run_scenario(cfg, "--sumo-only", "--seed", str(seed)))
            self.assertGreater(learned[-1]["driven_vehicles"], 100)
        ours = [s["collisions"] for s in learned]
        theirs = [s["collisions"] for s in sumo]
        spread = max(theirs) - min(theirs)
        self.assertLessEqual(sum(ours) / 5, sum(theirs) / 5 + spread,
                             f"driven {ours} against SUMO alone {theirs}: "
                             f"{[s['collision_events'] for s in learned]}")

    def test_exiting_vehicles_reach_the_off_ramp(self):
        # 30 % of the cars leave by an exit from the rightmost of 3 lanes: those on the other
        # lanes must cross in time. SUMO slows a vehicle whose change has become urgent to fit a
        # gap; the bridge passes that on to driven ones (without it: mean speed 0.76 of SUMO's,
        # cars stopping at the diverge).
        learned = self.run_scenario("offramp", "--end", "400", "--fail-on", "collision")
        sumo = self.run_scenario("offramp", "--end", "400", "--sumo-only")
        self.assertGreater(learned["mean_speed_mps"], 0.9 * sumo["mean_speed_mps"])
        self.assertLessEqual(learned["teleports"], sumo["teleports"])

    def test_driven_vehicles_make_their_stops(self):
        # Buses with two bus stops each and a car with a stop on another lane than it departs on,
        # all driven: SUMO's own vehicles stop there; setSpeed drove the driven ones past their
        # stops (SUMO then halted them at the lane's end, 33 m/s²). Every stop must be made where
        # it is, as in the SUMO-only run.
        d = tmpdir("stops")
        (d / "s.nod.xml").write_text('<nodes><node id="a" x="0" y="0"/><node id="b" x="1000" '
                                     'y="0"/><node id="c" x="2000" y="0"/></nodes>')
        (d / "s.edg.xml").write_text('<edges><edge id="ab" from="a" to="b" numLanes="2" '
                                     'speed="16.67"/><edge id="bc" from="b" to="c" numLanes="2" '
                                     'speed="16.67"/></edges>')
        p = subprocess.run(["netconvert", "--no-turnarounds", "-n", str(d / "s.nod.xml"), "-e",
                            str(d / "s.edg.xml"), "-o", str(d / "s.net.xml"), "--no-warnings"],
                           capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, p.stderr)
        (d / "s.add.xml").write_text("""<additional>
    <busStop id="bs1" lane="ab_0" startPos="600" endPos="630"/>
    <busStop id="bs2" lane="bc_0" startPos="400" endPos="430"/>
</additional>
""")
        (d / "s.rou.xml").write_text("""<routes>
    <vType id="car" length="4.5" minGap="2.5" accel="2.6" decel="4.5" sigma="0.5" maxSpeed="40">
        <param key="platoon.driven" value="true"/>
    </vType>
    <vType id="bus" vClass="bus" length="12" minGap="3" accel="1.2" decel="4.0" maxSpeed="20">
        <param key="platoon.driven" value="true"/>
    </vType>
    <route id="r" edges="ab bc"/>
    <flow id="cars" type="car" route="r" begin="0" end="300" vehsPerHour="900"
          departLane="random" departSpeed="desired"/>
    <flow id="buses" type="bus" route="r" begin="0" end="300" period="60" departLane="0"
          departSpeed="desired">
        <stop busStop="bs1" duration="20"/>
        <stop busStop="bs2" duration="20"/>
    </flow>
    <vehicle id="parker" type="car" route="r" depart="30" departLane="0">
        <stop lane="ab_1" endPos="800" duration="30"/>
    </vehicle>
</routes>
""")
        made = {}
        for mode in ("learned", "sumo"):
            (d / f"{mode}.sumocfg").write_text(f"""<configuration>
    <input><net-file value="s.net.xml"/><route-files value="s.rou.xml"/>
        <additional-files value="s.add.xml"/></input>
    <time><begin value="0"/><end value="450"/><step-length value="0.5"/></time>
    <output><stop-output value="{mode}.stops.xml"/></output>
</configuration>
""")
            extra = (("--sumo-only",) if mode == "sumo" else ("--fail-on", "collision"))
            s = self.run_scenario(str(d / f"{mode}.sumocfg"), *extra)
            self.assertEqual(s["arrived"], s["departed"])
            # No halt at a lane's end (the 33 m/s² of the bug): SUMO's safe speed may brake
            # beyond decel behind a vehicle pulling into its stop, never beyond emergencyDecel.
            self.assertLessEqual(s["max_decel_mps2"], 9.0 + 1e-6)
            made[mode] = sorted((e.get("id"), e.get("lane"), round(float(e.get("pos")), 0))
                                for e in ET.parse(d / f"{mode}.stops.xml").getroot()
                                if e.tag == "stopinfo")
        self.assertEqual(len(made["sumo"]), 11)
        self.assertEqual(made["learned"], made["sumo"])

    def test_closed_loops_from_the_network(self):
        from platoon_bridge.scenario import _loop_offsets
        from platoon_bridge.sim import Sumo
        nets = Path(__file__).resolve().parents[2] / "sumo_scenarios" / "networks"
        for name, loop in (("ring", True), ("onramp", False), ("lanedrop", False),
                           ("arterial", False)):
            sumo = Sumo(["-n", str(nets / f"{name}.net.xml")])
            try:
                got = _loop_offsets(sumo.t.edge, sumo.t.lane)
                lanes = [l for l in sumo.t.lane.getIDList() if not l.startswith(":")]
                length = sum(sumo.t.lane.getLength(l) for l in lanes)
            finally:
                sumo.close()
            self.assertEqual(got is not None, loop, name)
            if loop:
                offsets, c = got
                # Every edge once, starting where the previous one ends; the loop's length is
                # its lanes' (one lane per edge on the ring).
                self.assertEqual(sorted(offsets.values())[0], 0.0)
                self.assertEqual(len(offsets), len(lanes))
                self.assertAlmostEqual(c, length, places=6)

    def test_onramp_learned_behind_trucks_without_a_flag(self):
        # The server shows every leader at its true bumper gap as a 4.7 m car (the Int-LSTM was
        # trained on cars' front-to-front spacing): trucks need no flag.
        s = self.run_scenario("onramp", "--fail-on", "collision,speed-limit,min-gap")
        self.assertGreater(s["driven_vehicles"], 500)
        self.assertEqual(s["collisions"], 0, s["collision_events"])
        self.assertEqual(s["teleports"], 0)
        self.assertEqual(s["speed_limit_violations"], 0)
        # Not the 10–12 m/s of the raw model (SUMO's own cars: 24.3 m/s on this measure).
        self.assertGreater(s["free_flow_speed_mps"], 22.0)

    def test_arterial_red_lights_and_speed_limit(self):
        s = self.run_scenario("arterial", "--end", "300",
                              "--fail-on", "collision,speed-limit,red-light")
        self.assertGreater(s["driven_vehicles"], 100)
        self.assertEqual(s["red_light_violations"], 0, s["red_light_events"])
        self.assertLessEqual(s["free_flow_speed_mps"], 13.89 + 1e-3)
        # The red lights made it stop: SUMO (its stop at the line, its safe speed behind the
        # queue) lowered commands. (A standing car held at 0 where its answer would reverse it
        # is no change, so the server's own limits may well be none here.)
        self.assertGreater(s["safety_changed_vehicle_steps"], 0)
        self.assertGreater(s["safety_changed_by_cause"]["sumo_slower"], 0)

    def test_traffic_lights_at_one_second_steps(self):
        # At 1 s steps a light that switches at the start of a step governs that whole step: the
        # bridge must decide on the coming phase, not the one it just read (else cars caught at
        # the yellow's start a step late crossed the first instant of red: 6 in this run).
        src = REPO / "sumo_scenarios" / "scenarios" / "arterial"
        cfg = (src / "arterial.sumocfg").read_text()
        cfg = cfg.replace('value="../../networks/', f'value="{src.parents[1]}/networks/')
        cfg = cfg.replace('value="arterial.rou.xml"', f'value="{src}/arterial.rou.xml"')
        cfg = cfg.replace('<step-length value="0.5"/>', '<step-length value="1.0"/>')
        self.assertIn('<step-length value="1.0"/>', cfg)
        path = tmpdir("arterial-1s") / "arterial_1s.sumocfg"
        path.write_text(cfg)
        s = self.run_scenario(str(path), "--fail-on", "collision,speed-limit,red-light")
        self.assertEqual(s["dt_s"], 1.0)
        self.assertGreater(s["driven_vehicles"], 200)
        self.assertEqual(s["red_light_violations"], 0, s["red_light_events"])

    def red_light_road(self, name: str, car_attrs: str = "", processing: str = "") -> Path:
        """A 300 m road to a light red for its first 300 s, 500 m beyond; two driven cars
        (``car_attrs`` added to their vType) inserted at 10 m/s at t = 0 and 3 s; 120 s at
        0.5 s steps. Returns the .sumocfg."""
        d = tmpdir(name)
        (d / "n.nod.xml").write_text(
            '<nodes><node id="a" x="0" y="0"/><node id="b" x="300" y="0" type="traffic_light"/>'
            '<node id="c" x="800" y="0"/></nodes>')
        (d / "n.edg.xml").write_text(
            '<edges><edge id="ab" from="a" to="b" numLanes="1" speed="15"/>'
            '<edge id="bc" from="b" to="c" numLanes="1" speed="15"/></edges>')
        p = subprocess.run(["netconvert", "-n", "n.nod.xml", "-e", "n.edg.xml", "-o", "net.net.xml",
                            "--no-warnings"], cwd=d, capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, p.stderr)
        (d / "tls.add.xml").write_text(
            '<additional><tlLogic id="b" type="static" programID="red" offset="0">'
            '<phase duration="300" state="r"/><phase duration="30" state="G"/></tlLogic>'
            '</additional>')
        (d / "r.rou.xml").write_text(
            f'<routes><vType id="car" length="4.5" minGap="2.5" accel="2.6" decel="4.5" '
            f'{car_attrs}><param key="platoon.driven" value="true"/></vType>'
            '<route id="r" edges="ab bc"/>'
            '<vehicle id="v0" type="car" route="r" depart="0" departSpeed="10"/>'
            '<vehicle id="v1" type="car" route="r" depart="3" departSpeed="10"/></routes>')
        (d / "run.sumocfg").write_text(
            '<configuration><input><net-file value="net.net.xml"/><route-files value="r.rou.xml"/>'
            '<additional-files value="tls.add.xml"/></input><time><begin value="0"/>'
            f'<end value="120"/><step-length value="0.5"/></time>{processing}</configuration>')
        return d / "run.sumocfg"

    def test_vehicles_are_driven_again_after_a_teleport(self):
        # A light red for 300 s and SUMO's time-to-teleport of 10 s: each of the two driven cars
        # waiting at it is teleported onto the next edge, in one step (the teleport starts and
        # ends together, as after a collision). Before, the bridge dropped such a vehicle and
        # never took it back: it kept its last setSpeed (0, at the light) under speed mode 0,
        # stood on the free edge and was teleported a second time (4 teleports; in a generated
        # grid one drove 100 s at a constant 7 m/s and ran into a queue).
        cfg = self.red_light_road(
            "teleport", processing="<processing><time-to-teleport value=\"10\"/></processing>")
        learned = self.run_scenario(str(cfg), "--fail-on", "collision,speed-limit")
        sumo = self.run_scenario(str(cfg), "--sumo-only")
        self.assertEqual(sumo["teleports"], 2)
        self.assertEqual(learned["teleports"], 2)
        self.assertEqual(learned["arrived"], 2)
        self.assertEqual(learned["driven_vehicles"], 2)
        # Driven on the free edge after the teleport: near the allowed speed, as SUMO's are.
        self.assertGreater(learned["free_flow_speed_mps"], 0.9 * sumo["free_flow_speed_mps"])

    def test_red_light_passes_are_counted_only_at_the_line(self):
        # Counted: cars whose junction model runs reds (jmDriveAfterRedTime) cross a light red
        # from t = 0, SUMO's own model driving.
        cfg = self.red_light_road("red-runners", car_attrs='jmDriveAfterRedTime="1000"')
        s = self.run_scenario(str(cfg), "--sumo-only")
        self.assertEqual([(e["vehicle"], e["tls"], e["link"]) for e in s["red_light_events"]],
                         [("v0", "b", 0), ("v1", "b", 0)])
        # Not counted: the next light changing far from its line. On netgenerate's spider
        # network a lane change just after a junction changes the next light seen 100 m and
        # more ahead; that was counted as a pass whenever the old one showed red (2 in the first
        # 60 s here, 8 in 500 s, SUMO's own cars and the learned ones alike).
        d = tmpdir("spider")
        net = d / "net.net.xml"
        p = subprocess.run(["netgenerate", "--spider", "--spider.arm-number", "5",
                            "--spider.circle-number", "3", "--spider.space-radius", "120",
                            "--default.lanenumber", "2", "--default-junction-type",
                            "traffic_light", "--no-turnarounds", "-o", str(net), "--no-warnings"],
                           capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, p.stderr)
        (d / "types.add.xml").write_text(DEFAULT_CARS_AND_TRUCKS)
        self.mixed_trips(net, d, "1.5", "11")
        (d / "run.sumocfg").write_text(f"""<configuration>
    <input><net-file value="{net}"/><route-files value="trips.xml"/>
        <additional-files value="types.add.xml"/></input>
    <time><begin value="0"/><end value="300"/><step-length value="0.2"/></time>
</configuration>""")
        s = self.run_scenario(str(d / "run.sumocfg"), "--sumo-only")
        self.assertGreater(s["observed_vehicle_steps"], 10_000)
        self.assertEqual(s["red_light_violations"], 0, s["red_light_events"])

    def test_any_step_length(self):
        for config in ("ring_dt01", "ring_dt1"):
            s = self.run_scenario(config, "--end", "120", "--fail-on", "collision,min-gap")
            self.assertEqual(s["driven_vehicles"], 22)
            self.assertAlmostEqual(s["dt_s"], 0.1 if config == "ring_dt01" else 1.0)

    def test_no_driven_vehicle_is_an_error(self):
        out = tmpdir("scenario-none-driven")
        p = run_bridge("scenario", "--config", "lanedrop", "--vtypes", "DEFAULT_VEHTYPE", "--end", "5",
                       "--server", self.srv.address, "--out", str(out))
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn("no vehicle was driven", p.stderr)
        p = run_bridge("scenario", "--config", "lanedrop", "--vtypes", "DEFAULT_VEHTYPE", "--end", "5",
                       "--allow-no-driven", "--server", self.srv.address, "--out", str(out))
        self.assertEqual(p.returncode, 0, p.stderr)

    def test_network_file_is_not_a_config(self):
        from support import SCEN
        p = run_bridge("scenario", "--config", str(SCEN / "networks" / "ring.net.xml"),
                       "--server", self.srv.address, "--out", str(tmpdir("scenario-net")))
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn(".sumocfg", p.stderr)

    def test_onramp_traci(self):
        s = self.run_scenario("onramp", "--end", "60", "--traci")
        self.assertEqual(s["backend"], "traci")
        self.assertGreater(s["driven_vehicles"], 10)


if __name__ == "__main__":
    unittest.main()

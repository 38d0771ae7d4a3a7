"""Both shipped scenarios with the learned model driving every car (and with SUMO's IDM)."""

from __future__ import annotations

import json
import sys
import unittest

from support import binary, run_bridge, tmpdir

from platoon_bridge.server import LocalServer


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

    def test_ring_sumo_idm(self):
        s = self.run_scenario("ring", "--end", "300", "--sumo-only")
        self.assertEqual(s["driven_vehicles"], 0)
        self.assertEqual(s["collisions"], 0)

    def test_onramp_learned(self):
        # The Int-LSTM reads front-to-front spacing and was trained on cars: behind a 12 m truck
        # it keeps a car's spacing, i.e. a bumper gap ~7 m too short, and (600 s, measured) rear-
        # ends trucks 5 times. Presented as 4.7 m leaders at their true bumper gap it does not.
        s = self.run_scenario("onramp", "--leader-length-as", "4.7")
        self.assertGreater(s["driven_vehicles"], 500)
        self.assertEqual(s["collisions"], 0, s["collision_events"])
        self.assertEqual(s["teleports"], 0)

    def test_onramp_traci(self):
        s = self.run_scenario("onramp", "--end", "60", "--traci")
        self.assertEqual(s["backend"], "traci")
        self.assertGreater(s["driven_vehicles"], 10)


if __name__ == "__main__":
    unittest.main()

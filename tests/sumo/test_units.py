"""Small pure-Python parts: metrics, regress comparison, id mapping, stubs, SUMO-only replay."""

from __future__ import annotations

import unittest

from support import data_dir

from platoon_bridge import metrics, regress, stubs
from platoon_bridge.client import IdMap


class Units(unittest.TestCase):
    def test_metrics_definitions(self):
        rec = [[0, 1, 2], [0, 1, 2], [0, 1, 2]]
        gen = [[0, 1, 2], [0, 2, 2], [0, 1, 5]]
        ae = metrics.window_errors(rec, gen)  # followers 2..3, steps 2..3
        self.assertEqual(ae, [[1, 0], [0, 3]])
        self.assertEqual(metrics.window_mae(ae), 1.0)
        self.assertEqual(metrics.pmaae(ae), 3)
        agg = metrics.aggregate([ae, [[0, 0], [0, 1]]])
        self.assertEqual(agg["mae_m"], (1.0 + 0.25) / 2)
        self.assertEqual(agg["mmaae_m"], (3 + 1) / 2)

    def test_regress_compare(self):
        base = {"model": "m", "windows": 2,
                "checks": {"mae_m": {"value": 1.0, "abs_tol": 0.1},
                           "sumo_idm.mae_m": {"value": 2.0, "rel_tol": 0.1}}}
        ok = {"model": "m", "windows": 2, "complete": True, "mae_m": 1.05,
              "sumo_idm": {"mae_m": 1.5}}
        r = regress.compare(ok, base)
        self.assertTrue(r["passed"])
        self.assertEqual([x["status"] for x in r["rows"]], ["ok", "improved"])
        bad = dict(ok, mae_m=1.2)
        r = regress.compare(bad, base)
        self.assertFalse(r["passed"])
        self.assertIn("<failure", regress.junit(r))
        self.assertFalse(regress.compare(dict(ok, complete=False), base)["passed"])
        self.assertFalse(regress.compare(dict(ok, windows=3), base)["passed"])

    def test_id_map(self):
        m = IdMap()
        a, b = m.get("a"), m.get("b")
        self.assertEqual((a, b, m.get("a")), (1, 2, 1))
        self.assertEqual(m.end("a"), 1)
        self.assertIsNone(m.end("a"))
        self.assertEqual(m.get("a"), 3, "a vehicle that comes back starts fresh")

    def test_stubs_up_to_date(self):
        stubs.generate()
        self.assertTrue(stubs.up_to_date())
        pb2, _ = stubs.load()
        req = pb2.StepRequest(vehicle_ids=[1, 2], speed_mps=[3.0, 4.0])
        self.assertEqual(list(pb2.StepRequest.FromString(req.SerializeToString()).speed_mps), [3.0, 4.0])

    def test_sumo_leader_prescription_exact(self):
        """Without a server (SUMO's IDM on both roads): the leader equals the record and the
        followers start exactly at their recorded state."""
        from platoon_bridge import data, replay
        ws = data.load_eval_windows(data_dir())[:5]
        res = replay.replay(ws, None)
        for r in res.runs:
            for k in range(r.window.samples):
                self.assertLess(abs(r.x[0][k] - r.window.x[0][k]), 1e-9)
                self.assertEqual(r.v[0][k], r.window.v[0][k])
                self.assertLess(abs(r.x_idm[0][k] - r.window.x[0][k]), 1e-9)
            for i in range(r.window.vehicles):
                self.assertLess(abs(r.x[i][0] - r.window.x[i][0]), 1e-9)
                self.assertEqual(r.v[i][0], r.window.v[i][0])


if __name__ == "__main__":
    unittest.main()

"""The proof that the bridge adds no error: SUMO replays of the i80-lane2 evaluation windows,
followers driven by the real server, equal offline generation (`platoon eval`) with the same model
to 1e-3 m at every step, and the prescribed leader equals the record."""

from __future__ import annotations

import sys
import unittest

from support import binary, data_dir, negative_spacing_windows, rust_eval

from platoon_bridge import data, replay
from platoon_bridge.client import Client
from platoon_bridge.server import LocalServer

TOL_M = 1e-3       # followers vs offline generation
ROUNDING_M = 5.1e-5  # trajectories.csv writes positions with 4 decimals


class ReplayMatchesOfflineGeneration(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.windows = data.load_eval_windows(data_dir())

    def test_windows_are_the_rust_split(self):
        ev = rust_eval("int-lstm")
        self.assertEqual([w.id for w in self.windows], list(ev),
                         "window ids and order differ from `platoon eval`")
        for w in self.windows:
            rec = ev[w.id]["rec"]
            for i in range(w.vehicles):
                for k in range(w.samples):
                    self.assertLessEqual(abs(w.x[i][k] - rec[i][k]), ROUNDING_M, (w.id, i, k))
                    self.assertLessEqual(abs(w.v[i][k] - ev[w.id]["vrec"][i][k]), ROUNDING_M,
                                         (w.id, i, k))

    def _check(self, model: str, use_traci: bool):
        ev = rust_eval(model)
        excluded = negative_spacing_windows(ev)
        ws = [w for w in self.windows if w.id not in excluded]
        print(f"\n[{model}, {'traci' if use_traci else 'libsumo'}] {len(ws)} windows; excluded "
              f"(offline generation has negative spacing, which the server refuses): "
              f"{', '.join(excluded) or 'none'}", file=sys.stderr)
        with LocalServer(model=model, binary=binary()) as srv, Client(srv.address) as c:
            s = c.open_session(ws[0].dt, client_name="test_replay_exact")
            res = replay.replay(ws, s, use_traci=use_traci, idm=False)
            s.close()
        worst_f = worst_l = 0.0
        where = None
        for r in res.runs:
            gen, w = ev[r.window.id]["gen"], r.window
            self.assertEqual(len(r.x[0]), w.samples)
            for k in range(w.samples):
                worst_l = max(worst_l, abs(r.x[0][k] - w.x[0][k]))
                for i in range(1, w.vehicles):
                    e = abs(r.x[i][k] - gen[i][k])
                    if e > worst_f:
                        worst_f, where = e, (w.id, i + 1, k)
        print(f"  max |x_sumo - x_offline| over followers and steps = {worst_f:.2e} m at {where}; "
              f"max |x_sumo - x_recorded| for leaders = {worst_l:.2e} m", file=sys.stderr)
        self.assertLessEqual(worst_f, TOL_M, f"follower differs from offline generation at {where}")
        self.assertLessEqual(worst_l, 1e-9, "leader differs from the record")
        self.assertEqual(sum(r.overlaps for r in res.runs), 0)
        return res

    def test_int_lstm_libsumo(self):
        self._check("int-lstm", use_traci=False)

    def test_int_lstm_traci(self):
        self._check("int-lstm", use_traci=True)

    def test_idm_server_libsumo(self):
        # The server's built-in IDM uses the leader length (bumper gap): this checks the lengths.
        self._check("idm", use_traci=False)


if __name__ == "__main__":
    unittest.main()

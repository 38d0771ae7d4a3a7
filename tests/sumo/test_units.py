"""Small parts: the replay's scoring by `platoon score`, regress comparison, id mapping, stubs,
SUMO-only replay."""

from __future__ import annotations

import unittest

from support import binary, data_dir, run_bridge, tmpdir

from platoon_bridge import regress, stubs
from platoon_bridge.__main__ import DROP_IN_MODEL
from platoon_bridge.client import IdMap


class Units(unittest.TestCase):
    def test_spawn_server_alone_serves_the_shipped_default(self):
        """`--spawn-server` naming no model: the drop-in model for scenarios, the suite, compare
        and the bench, the paper's Int-LSTM for replays and the regression gate; both shipped."""
        from pathlib import Path

        from platoon_bridge.__main__ import DROP_IN_MODEL, PAPER_MODEL, parser
        p = parser()
        for cmd, want in (("scenario --config ring", DROP_IN_MODEL), ("suite", DROP_IN_MODEL),
                          ("compare --config ring", DROP_IN_MODEL), ("probe", DROP_IN_MODEL),
                          ("bench", DROP_IN_MODEL), ("replay", PAPER_MODEL),
                          ("regress", PAPER_MODEL), ("null --config ring", "sumo-idm")):
            a = p.parse_args([*cmd.split(), "--spawn-server", "--out", "x"])
            self.assertEqual(a.spawn_server, want, cmd)
            a = p.parse_args([*cmd.split(), "--spawn-server", "idm", "--out", "x"])
            self.assertEqual(a.spawn_server, "idm", cmd)
        models = Path(__file__).resolve().parents[2] / "models"
        for name in (DROP_IN_MODEL, PAPER_MODEL):
            self.assertTrue((models / name / "model.json").is_file(), name)

    def test_replay_is_scored_by_the_paper_metrics(self):
        """A SUMO-only replay of 5 windows, scored by `platoon score`, against MAE and MMaAE
        recomputed here from the replay's own positions (followers 2..I, steps 2..T)."""
        from platoon_bridge import data, replay
        res = replay.replay(data.load_eval_windows(data_dir())[:5], None)
        m = replay.score(res, "i80-lane2")
        maes, pmaaes = [], []
        for r in res.runs:
            ae = [abs(r.window.x[i][t] - r.x[i][t])
                  for i in range(1, r.window.vehicles) for t in range(1, r.window.samples)]
            maes.append(sum(ae) / len(ae))
            pmaaes.append(max(ae))
        self.assertEqual(m["windows"], 5)
        self.assertAlmostEqual(m["mae_m"], sum(maes) / 5, delta=1e-8)
        self.assertAlmostEqual(m["mmaae_m"], sum(pmaaes) / 5, delta=1e-8)
        for n, w in enumerate(m["per_window"]):
            self.assertAlmostEqual(w["mae_m"], maes[n], delta=1e-8)
        clean = [e for e, r in zip(maes, res.runs) if not r.window.flags]
        self.assertEqual(m["unflagged"]["windows"], len(clean))

    def test_replay_of_a_users_own_file(self):
        """`replay --data FILE`: a tidy file made here (the first AstaZero span, thinned to
        about 3.3 Hz, a rate that does not divide 0.5 s) is windowed by the Rust rules and
        replayed in SUMO; its metrics equal `platoon eval --data` on the same file."""
        import csv
        import gzip
        import json
        import subprocess
        d = tmpdir("own-file")
        src = data_dir() / "platoons" / "openacc_astazero.csv.gz"
        with gzip.open(src, "rt", newline="") as f, open(d / "mine.csv", "w", newline="") as out:
            r, w = csv.reader(f), csv.writer(out)
            h = next(r)
            w.writerow(h)
            first = None
            for row in r:
                first = first or row[h.index("platoon_id")]
                if row[h.index("platoon_id")] != first:
                    break
                if round(float(row[h.index("t_s")]) * 10) % 3 == 0:
                    w.writerow(row)
        p = run_bridge("replay", "--spawn-server", "idm", "--no-idm", "--data", str(d / "mine.csv"),
                       "--out", str(d / "replay"))
        self.assertEqual(p.returncode, 0, p.stderr[-2000:])
        e = subprocess.run([str(binary()), "eval", "--model", "idm", "--data", str(d / "mine.csv"),
                            "--out", str(d / "eval")], capture_output=True, text=True)
        self.assertEqual(e.returncode, 0, e.stderr[-2000:])
        got = json.loads((d / "replay" / "metrics.json").read_text())
        want = json.loads((d / "eval" / "metrics.json").read_text())
        self.assertGreater(got["windows"], 10)
        self.assertEqual(got["windows"], want["windows"])
        self.assertAlmostEqual(got["mae_m"], want["mae_m"], delta=1e-3)
        self.assertAlmostEqual(got["mmaae_m"], want["mmaae_m"], delta=1e-3)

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


class Probe(unittest.TestCase):
    """``probe`` on a served model whose answer is known: the paper's IDM (``idm``: a 1.4, b
    2.0, v0 30, s0 2, T 1.5) probed with that very vehicle must answer IDM's steady-following
    acceleration, bounded by the vehicle's decel — the probe's own IDM column; and the drop-in
    model's row comes back for every grid point."""

    def run_probe(self, model: str, tau: float = 1.5, *extra: str) -> dict:
        from platoon_bridge.server import LocalServer
        out = tmpdir(f"probe-{model}-{tau}-{'-'.join(extra)}")
        srv = LocalServer(model=model, binary=binary()).start()
        try:
            p = run_bridge("probe", "--server", srv.address, "--accel", "1.4", "--decel", "2.0",
                           "--vehicle-min-gap", "2", "--tau", str(tau), "--length", "4.7",
                           "--allowed", "30", "--speeds", "5,15,25", "--spacings",
                           "20,40,60,90", *extra, "--out", str(out))
        finally:
            srv.stop()
        self.assertEqual(p.returncode, 0, p.stderr[-3000:])
        import json
        return json.loads((out / "probe.json").read_text())

    def test_probe_of_idm_is_idm(self):
        r = self.run_probe("idm")
        self.assertEqual(len(r["rows"]), 12)
        for row in r["rows"]:
            v, s = row["speed_mps"], row["spacing_m"]
            want = 1.4 * (1 - (v / 30) ** 4 - ((2 + 1.5 * v) / (s - 4.7)) ** 2)
            self.assertAlmostEqual(row["idm_mps2"], min(max(want, -2.0), 1.4), places=9)
            self.assertAlmostEqual(row["model_mps2"], row["idm_mps2"], places=4, msg=row)
            self.assertEqual(row["model_weight"], 1.0)

    def test_probe_of_idm_behind_a_leader_pulling_away_or_closing(self):
        # --delta-v: the leader that much faster (slower); the served IDM's answer is IDM's with
        # its approach term, s* = s0 + v·T + v·(v − v_leader) / (2·sqrt(a·b)).
        for dv in (1.5, -2.0):
            with self.subTest(delta_v=dv):
                r = self.run_probe("idm", 1.5, "--delta-v", str(dv))
                self.assertEqual(r["delta_v_mps"], dv)
                self.assertEqual(len(r["rows"]), 12)
                for row in r["rows"]:
                    v, s = row["speed_mps"], row["spacing_m"]
                    self.assertEqual(row["leader_speed_mps"], v + dv)
                    s_star = 2 + max(0.0, 1.5 * v - v * dv / (2 * (1.4 * 2.0) ** 0.5))
                    want = 1.4 * (1 - (v / 30) ** 4 - (s_star / (s - 4.7)) ** 2)
                    self.assertAlmostEqual(row["idm_mps2"], min(max(want, -2.0), 1.4),
                                           places=9)
                    self.assertAlmostEqual(row["model_mps2"], row["idm_mps2"], places=4,
                                           msg=row)
                # The approach term matters on this grid: a closing leader brakes the answer.
                same = {(x["speed_mps"], x["spacing_m"]): x["idm_mps2"]
                        for x in self.run_probe("idm")["rows"]}
                moved = [row for row in r["rows"]
                         if abs(row["idm_mps2"] - same[(row["speed_mps"], row["spacing_m"])])
                         > 0.05]
                self.assertTrue(moved, f"Δv {dv} changed no answer")

    def run_discharge(self, model: str, *extra: str) -> tuple[int, dict]:
        from platoon_bridge.server import LocalServer
        out = tmpdir(f"discharge-{model}")
        srv = LocalServer(model=model, binary=binary()).start()
        try:
            p = run_bridge("probe", "--server", srv.address, "--accel", "1.4", "--decel", "2.0",
                           "--vehicle-min-gap", "2", "--tau", "1.5", "--length", "4.7",
                           "--allowed", "30", *extra, "--out", str(out))
        finally:
            srv.stop()
        if p.returncode != 0:
            return p.returncode, {"stderr": p.stderr}
        import json
        return 0, json.loads((out / "probe.json").read_text())["discharge"]

    def test_discharge_of_idm_is_idm(self):
        # The paper's IDM served, probed with that very vehicle: its queue leaves the stop line
        # as the probe's own IDM integrates it, vehicle for vehicle.
        rc, r = self.run_discharge("idm", "--discharge", "8")
        self.assertEqual(rc, 0, r)
        m, i = r["model"], r["idm"]
        self.assertEqual(len(m["crossing_s"]), 8)
        for a, b in zip(m["crossing_s"], i["crossing_s"]):
            self.assertAlmostEqual(a, b, places=6)
        # The HCM definitions, on the probe's own numbers.
        heads = i["headway_s"]
        self.assertAlmostEqual(heads[0], i["crossing_s"][0])
        sat = sum(heads[4:]) / len(heads[4:])
        self.assertAlmostEqual(i["saturation_headway_s"], sat)
        self.assertAlmostEqual(i["saturation_flow_veh_per_h"], 3600.0 / sat)
        self.assertAlmostEqual(i["start_up_lost_time_s"], sum(h - sat for h in heads[:4]))
        # Standing minGap apart, IDM never comes closer than s0 = minGap while starting.
        self.assertGreaterEqual(i["min_bumper_gap_m"], 2.0 - 1e-9)
        self.assertTrue(all(b > a for a, b in zip(i["crossing_s"], i["crossing_s"][1:])))

    def test_discharge_needs_a_saturated_part(self):
        rc, r = self.run_discharge("idm", "--discharge", "5")
        self.assertEqual(rc, 2, r)
        self.assertIn("at least 6 vehicles", r["stderr"])

    def test_a_vehicle_base_follows_the_vtypes_headway(self):
        # drop-in-bounded adds its residual to the vehicle's own IDM: probed with tau 1 and 2 s,
        # its answers differ by what the two IDMs differ by (the residual sees the same inputs;
        # IDM's free term cancels). drop-in-residual adds its residual to the IDM it was trained
        # on: the vType's tau does not reach it.
        compared = 0
        for model, follows in (("drop-in-bounded", True), ("drop-in-residual", False)):
            one, two = self.run_probe(model, 1.0), self.run_probe(model, 2.0)
            for a, b in zip(one["rows"], two["rows"]):
                self.assertEqual((a["speed_mps"], a["spacing_m"]),
                                 (b["speed_mps"], b["spacing_m"]))
                inside = all(-2.0 + 1e-6 < r[k] < 1.4 - 1e-6 for r in (a, b)
                             for k in ("model_mps2", "idm_mps2"))
                if a["model_weight"] < 1.0 or b["model_weight"] < 1.0 or not inside:
                    continue
                compared += 1
                want = a["idm_mps2"] - b["idm_mps2"] if follows else 0.0
                self.assertAlmostEqual(a["model_mps2"] - b["model_mps2"], want, places=4,
                                       msg=(model, a, b))
        self.assertGreaterEqual(compared, 4, "too few grid points inside every bound")

    def test_probe_of_the_drop_in_model(self):
        r = self.run_probe(DROP_IN_MODEL)
        self.assertEqual(r["model"], DROP_IN_MODEL)
        self.assertEqual(sorted({(x["speed_mps"], x["spacing_m"]) for x in r["rows"]}),
                         sorted((v, s) for v in (5.0, 15.0, 25.0) for s in (20.0, 40.0, 60.0, 90.0)))
        for row in r["rows"]:
            self.assertLessEqual(row["model_mps2"], 1.4 + 1e-9)
            self.assertGreaterEqual(row["model_mps2"], -2.0 - 1e-9)


class SuiteNames(unittest.TestCase):
    """``suite`` without any shipped scenario is an error naming where it looked, not an empty
    suite that passes (a copy of the package without ``scenarios/`` beside it ran none, exit 0)."""

    def test_no_shipped_scenarios_is_an_error(self):
        import argparse
        from unittest import mock
        from platoon_bridge import scenario, suite
        from platoon_bridge.errors import UsageError
        self.assertIn("ring", suite.scenario_names(argparse.Namespace(scenarios=None)))
        with mock.patch.object(scenario, "SHIPPED", {}):
            with self.assertRaises(UsageError) as e:
                suite.scenario_names(argparse.Namespace(scenarios=None))
        self.assertIn(str(scenario.SCENARIOS), str(e.exception))

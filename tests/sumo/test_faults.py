"""Fault paths, each with libsumo and with TraCI: server unreachable at start, server lost mid-run
(fail, or fall back to SUMO's model), a refused session, a SUMO error; outputs never half-written."""

from __future__ import annotations

import json
import socket
import unittest

from support import binary, data_dir, run_bridge, tmpdir

from platoon_bridge import __main__ as cli
from platoon_bridge import errors
from platoon_bridge.client import Session
from platoon_bridge.server import LocalServer

BACKENDS = (("libsumo", []), ("traci", ["--traci"]))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class KillServerAtCall:
    """Kills the real server process (SIGKILL) just before the N-th Step call (``Session._call``:
    every Step, built by protobuf or serialized by the compiled loop)."""

    def __init__(self, srv: LocalServer, n: int):
        self.srv, self.n, self.calls = srv, n, 0
        self.orig = Session._call

    def __enter__(self):
        hook = self

        def step(session, *a, **k):
            hook.calls += 1
            if hook.calls == hook.n:
                hook.srv.kill()
            return hook.orig(session, *a, **k)

        Session._call = step
        return self

    def __exit__(self, *exc):
        Session._call = self.orig


class Faults(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        data_dir()
        binary()

    def test_unreachable_at_start(self):
        port = free_port()  # nothing listens there
        for name, flag in BACKENDS:
            with self.subTest(backend=name):
                out = tmpdir(f"unreachable-{name}")
                p = run_bridge("replay", *flag, "--server", f"127.0.0.1:{port}",
                               "--connect-timeout", "1", "--limit", "1", "--out", str(out))
                self.assertEqual(p.returncode, errors.EXIT_SERVER_UNREACHABLE, p.stderr)
                self.assertIn(f"no platoon server reachable at 127.0.0.1:{port}", p.stderr)
                self.assertFalse((out / "metrics.json").exists())

    def test_server_lost_fail(self):
        for name, flag in BACKENDS:
            with self.subTest(backend=name):
                out = tmpdir(f"lost-fail-{name}")
                with LocalServer(model="int-lstm", binary=binary()) as srv, \
                        KillServerAtCall(srv, 30):
                    code = cli.main(["replay", *flag, "--server", srv.address, "--limit", "3",
                                     "--no-idm", "--out", str(out)])
                self.assertEqual(code, errors.EXIT_SERVER_LOST)
                self.assertEqual(sorted(p.name for p in out.iterdir()), [],
                                 "a failed run must leave no (half-written) outputs")

    def test_server_lost_fallback_to_sumo(self):
        for name, flag in BACKENDS:
            with self.subTest(backend=name):
                out = tmpdir(f"lost-sumo-{name}")
                with LocalServer(model="int-lstm", binary=binary()) as srv, \
                        KillServerAtCall(srv, 30):
                    code = cli.main(["replay", *flag, "--server", srv.address, "--limit", "3",
                                     "--on-server-loss", "sumo", "--out", str(out)])
                self.assertEqual(code, errors.EXIT_OK)
                m = json.loads((out / "metrics.json").read_text())
                self.assertFalse(m["complete"])
                lost = m["server_lost"]
                self.assertEqual(lost["step"], 29)  # the 30th request has step index 29
                self.assertEqual(len(lost["vehicles"]), 4, lost)
                self.assertEqual(m["windows"], 3)
                self.assertTrue(m["per_window"][-1]["driven_by_sumo"])
                self.assertLess(m["leader_max_abs_error_m"], 1e-9)

    def test_scenario_server_lost(self):
        for name, flag in BACKENDS:
            with self.subTest(backend=name):
                out = tmpdir(f"scen-lost-{name}")
                with LocalServer(model="int-lstm", binary=binary()) as srv, \
                        KillServerAtCall(srv, 20):
                    code = cli.main(["scenario", *flag, "--config", "ring", "--end", "30",
                                     "--server", srv.address, "--on-server-loss", "sumo",
                                     "--out", str(out)])
                self.assertEqual(code, errors.EXIT_OK)
                s = json.loads((out / "summary.json").read_text())
                self.assertFalse(s["complete"])
                self.assertEqual(s["server_lost"]["step"], 19)
                self.assertEqual(len(s["server_lost"]["vehicles"]), 22)
                self.assertEqual(s["steps"], 60)

    def test_raw_session_refuses_another_dt(self):
        # A raw session (replay: the model alone) at a 1 s step cannot be served by a model
        # trained at 0.5 s: FAILED_PRECONDITION. A drop-in session (scenario mode) can.
        from platoon_bridge.client import Client
        from platoon_bridge.errors import ServerRefused
        with LocalServer(model="int-lstm", binary=binary()) as srv:
            with Client(srv.address).connect() as c:
                with self.assertRaises(ServerRefused) as e:
                    c.open_session(1.0)
                self.assertIn("FAILED_PRECONDITION", str(e.exception))
                s = c.open_session(1.0, drop_in=True)
                r = s.step([1], [10.0], [10.0], [30.0])
                self.assertEqual(len(r.acceleration), 1)
                s.close()

    def test_sumo_error(self):
        bad = tmpdir("badcfg") / "bad.sumocfg"
        bad.write_text('<configuration><input><net-file value="/nonexistent.net.xml"/>'
                       '</input></configuration>')
        for name, flag in BACKENDS:
            with self.subTest(backend=name):
                out = tmpdir(f"sumo-err-{name}")
                p = run_bridge("scenario", *flag, "--config", str(bad), "--sumo-only",
                               "--out", str(out))
                self.assertEqual(p.returncode, errors.EXIT_SUMO, p.stderr)
                self.assertIn("SUMO error", p.stderr)
                self.assertFalse((out / "summary.json").exists())


if __name__ == "__main__":
    unittest.main()

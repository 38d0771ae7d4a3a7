"""`suite` as a Kubernetes Indexed Job: `--index K --of N` runs the units (scenario, driver) at
positions K mod N and writes their folders, `--merge` builds the table from the folders; the
merged table is the plain run's, number for number (real SUMO, real `platoon serve`)."""

from __future__ import annotations

import json
import os
import unittest
from unittest import mock

from support import REPO, binary, run_bridge, tmpdir

from platoon_bridge.server import LocalServer

# One short scenario: ring, 60 s at 0.5 s steps (about a second per unit).
ARGS = ("--scenarios", "ring", "--end", "60")
NO_SERVER = "127.0.0.1:1"   # nothing listens there: a unit that opened a session would fail


def table_rows(md: str) -> list[str]:
    return [line for line in md.splitlines() if line.startswith("| ring |")]


def without_timing(results: dict) -> dict:
    for runs in results.values():
        for driver in ("learned", "sumo"):
            runs[driver].pop("timing")
    return results


class SuiteShards(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        # The shipped model by its folder (what `int-lstm` names), so that a binary built in
        # another checkout serves it too.
        cls.srv = LocalServer(model=str(REPO / "models" / "int-lstm"), binary=binary()).start()

    @classmethod
    def tearDownClass(cls):
        cls.srv.stop()

    def suite(self, *args: str):
        return run_bridge("suite", *ARGS, *args, timeout=300)

    def test_two_shards_merge_to_the_plain_table(self):
        plain = tmpdir("suite-plain")
        p = self.suite("--server", self.srv.address, "--out", str(plain))
        self.assertIn(p.returncode, (0, 1), p.stderr)
        plain_md = (plain / "suite.md").read_text()
        self.assertEqual(len(table_rows(plain_md)), 3, plain_md)

        out = tmpdir("suite-shards")
        s0 = self.suite("--server", self.srv.address, "--index", "0", "--of", "2",
                        "--out", str(out))
        self.assertEqual(s0.returncode, 0, s0.stderr)
        self.assertIn(f"0 {out / 'ring-learned'}", s0.stdout)
        self.assertNotIn("| scenario |", s0.stdout)
        self.assertTrue((out / "ring-learned" / "summary.json").is_file())
        self.assertFalse((out / "ring-sumo").exists())
        self.assertFalse((out / "suite.md").exists())
        # Pod 1 of an Indexed Job: the index from the environment; SUMO's own run opens no
        # session, so no server is needed.
        with mock.patch.dict(os.environ, {"JOB_COMPLETION_INDEX": "1"}):
            s1 = self.suite("--server", NO_SERVER, "--of", "2", "--out", str(out))
        self.assertEqual(s1.returncode, 0, s1.stderr)
        self.assertIn(f"1 {out / 'ring-sumo'}", s1.stdout)
        self.assertFalse((out / "suite.md").exists())

        m = self.suite("--server", NO_SERVER, "--merge", "--out", str(out))
        self.assertEqual(m.returncode, p.returncode, m.stderr)
        merged_md = (out / "suite.md").read_text()
        self.assertEqual(table_rows(merged_md), table_rows(plain_md))
        self.assertEqual(merged_md, plain_md)
        self.assertEqual(table_rows(m.stdout), table_rows(p.stdout))
        self.assertEqual(without_timing(json.loads((out / "suite.json").read_text())),
                         without_timing(json.loads((plain / "suite.json").read_text())))

    def test_no_wave_check_reports_the_waves_without_failing_on_them(self):
        # int-lstm on the ring (60 s): SUMO's safe speed holds it to uniform flow, so its waves
        # check fails. Merged from the same folders, it fails the suite (exit 1) without the
        # flag, and with it the check is still measured and written (passed false, not
        # enforced) while the suite passes on the rest.
        out = tmpdir("suite-waves")
        p = self.suite("--server", self.srv.address, "--out", str(out))
        self.assertIn(p.returncode, (0, 1), p.stderr)
        waves = {c["check"]: c for c in
                 json.loads((out / "suite.json").read_text())["ring"]["checks"]}["waves"]
        self.assertFalse(waves["passed"], f"the premise: no waves in 60 s ({waves['detail']})")
        self.assertEqual(p.returncode, 1, p.stdout)
        self.assertIn("ring: waves: speed sd", p.stdout)
        m = self.suite("--merge", "--no-wave-check", "--out", str(out))
        self.assertEqual(m.returncode, 0, m.stdout + m.stderr)
        checks = json.loads((out / "suite.json").read_text())["ring"]["checks"]
        waves = {c["check"]: c for c in checks}["waves"]
        self.assertFalse(waves["passed"])
        self.assertFalse(waves["enforced"])
        self.assertTrue(all(c["passed"] and c["enforced"] for c in checks if c is not waves))
        self.assertIn("waves not enforced, would fail (speed sd", (out / "suite.md").read_text())

    def test_merge_names_the_missing_folder(self):
        out = tmpdir("suite-half")
        s0 = self.suite("--server", self.srv.address, "--index", "0", "--of", "2",
                        "--out", str(out))
        self.assertEqual(s0.returncode, 0, s0.stderr)
        m = self.suite("--merge", "--out", str(out))
        self.assertNotIn(m.returncode, (0, 1), m.stdout)
        self.assertIn(str(out / "ring-sumo"), m.stderr)
        self.assertNotIn(str(out / "ring-learned"), m.stderr)
        self.assertFalse((out / "suite.md").exists())

    def test_index_out_of_range_is_a_usage_error(self):
        out = tmpdir("suite-bad-index")
        p = self.suite("--server", NO_SERVER, "--index", "2", "--of", "2", "--out", str(out))
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn("--index 2 out of range for --of 2", p.stderr)
        with mock.patch.dict(os.environ, {"JOB_COMPLETION_INDEX": "2"}):
            p = self.suite("--server", NO_SERVER, "--of", "2", "--out", str(out))
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn("$JOB_COMPLETION_INDEX 2 out of range for --of 2", p.stderr)
        self.assertEqual(list(out.iterdir()), [])

    def test_list_gives_the_units_and_their_number(self):
        out = tmpdir("suite-list")
        p = self.suite("--list", "--out", str(out))
        self.assertEqual(p.returncode, 0, p.stderr)
        lines = [line.split() for line in p.stdout.splitlines()]
        self.assertEqual(lines[0], ["0", "ring", "learned", str(out / "ring-learned")])
        self.assertEqual(lines[1], ["1", "ring", "sumo", str(out / "ring-sumo")])
        self.assertTrue(p.stdout.splitlines()[2].startswith("2 units"), p.stdout)


if __name__ == "__main__":
    unittest.main()

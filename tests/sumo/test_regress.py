"""`regress`: passes with the shipped model against the committed baseline, fails (exit 1, JUnit
failure, markdown report) with a deliberately worse model."""

from __future__ import annotations

import hashlib
import json
import shutil
import struct
import unittest

from support import REPO, SCEN, binary, data_dir, run_bridge, tmpdir

BASELINE = SCEN / "baselines" / "i80-lane2.int-lstm.json"


def worse_model(dst) -> None:
    """A copy of models/int-lstm with the output bias raised by 0.25 (≈ +0.4 m/s² on every
    acceleration), re-hashed the way crates/model/src/checkpoint.rs does (SHA-256 of the weights
    bytes + canonical JSON of model.json without content_hash) so that the server loads it."""
    src = REPO / "models" / "int-lstm"
    shutil.copytree(src, dst)
    w = bytearray((src / "weights.safetensors").read_bytes())
    n = struct.unpack("<Q", w[:8])[0]
    header = json.loads(w[8:8 + n])
    a, _ = header["head.b"]["data_offsets"]
    o = 8 + n + a
    (b,) = struct.unpack("<f", w[o:o + 4])
    w[o:o + 4] = struct.pack("<f", b + 0.25)
    meta = json.loads((src / "model.json").read_text())
    recorded = meta.pop("content_hash")

    def canon(m):
        return json.dumps(m, sort_keys=True, separators=(",", ":"), ensure_ascii=False).encode()

    orig = (src / "weights.safetensors").read_bytes()
    assert hashlib.sha256(orig + canon(meta)).hexdigest() == recorded, "canonical JSON differs"
    (dst / "weights.safetensors").write_bytes(bytes(w))
    meta["content_hash"] = hashlib.sha256(bytes(w) + canon(meta)).hexdigest()
    (dst / "model.json").write_text(json.dumps(meta, indent=2) + "\n")


class Regress(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        data_dir()
        binary()

    def test_shipped_model_passes(self):
        out = tmpdir("regress-ok")
        p = run_bridge("regress", "--baseline", str(BASELINE), "--spawn-server", "int-lstm",
                       "--out", str(out))
        print("\n" + p.stdout, end="")
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        self.assertIn("PASSED", p.stdout)
        self.assertIn('failures="0"', (out / "regress.junit.xml").read_text())
        self.assertIn("passed", (out / "regress.md").read_text())

    def test_worse_model_fails(self):
        model = tmpdir("worse") / "int-lstm-worse"
        worse_model(model)
        out = tmpdir("regress-worse")
        p = run_bridge("regress", "--baseline", str(BASELINE), "--spawn-server", str(model),
                       "--out", str(out))
        print("\n" + p.stdout, end="")
        self.assertEqual(p.returncode, 1, p.stdout + p.stderr)
        self.assertIn("REGRESSED", p.stdout)
        junit = (out / "regress.junit.xml").read_text()
        self.assertIn("<failure", junit)
        self.assertIn("FAILED", (out / "regress.md").read_text())


if __name__ == "__main__":
    unittest.main()

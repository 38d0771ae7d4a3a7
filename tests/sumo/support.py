"""Shared helpers of the SUMO bridge tests (real Debian SUMO, real `platoon serve` on loopback).

Run: /usr/bin/python3 -m unittest discover -s tests/sumo -t tests/sumo   (scripts/sumo_tests.sh)
The `platoon` binary: $PLATOON_BIN, else $CARGO_TARGET_DIR or /var/tmp/platoon-target
{release,debug}/platoon. The data: $PLATOON_DATA_DIR, else ../shared/data.
"""

from __future__ import annotations

import csv
import functools
import os
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SCEN = REPO / "sumo_scenarios"
# PLATOON_BRIDGE_INSTALLED=1 (scripts/package_tests.sh): test the copy `pip install
# ./sumo_scenarios` installed in the running venv, not the checkout's, and its `platoon-bridge`
# command line.
INSTALLED = os.environ.get("PLATOON_BRIDGE_INSTALLED") == "1"
if not INSTALLED and str(SCEN) not in sys.path:
    sys.path.insert(0, str(SCEN))

from platoon_bridge import server as _server  # noqa: E402

if INSTALLED and Path(_server.__file__).resolve().is_relative_to(REPO):
    raise RuntimeError(f"PLATOON_BRIDGE_INSTALLED=1 but platoon_bridge was imported from the "
                       f"checkout ({_server.__file__}); run from a venv with the package installed")


def binary() -> Path:
    """The `platoon` binary; a missing binary is an error, not a skip (CI builds it first)."""
    try:
        return _server.find_binary()
    except Exception as e:  # UsageError
        raise RuntimeError(f"the SUMO bridge tests need the `platoon` binary: {e}") from None


def data_dir() -> Path:
    d = Path(os.environ.get("PLATOON_DATA_DIR") or REPO.parent / "shared" / "data")
    if not (d / "platoons").is_dir():
        # Missing data is a failure, never a skip: CI must not pass without running the tests.
        raise RuntimeError(f"the SUMO bridge tests need the shared data; none at {d} "
                           "(set PLATOON_DATA_DIR)")
    return d


_TMP = tempfile.TemporaryDirectory(prefix="platoon-sumo-tests.")


def tmpdir(name: str) -> Path:
    p = Path(_TMP.name) / name
    p.mkdir(parents=True, exist_ok=True)
    return p


def run_bridge(*args: str, timeout: float = 600,
               env_extra: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """`python3 -m platoon_bridge ARGS` as a subprocess (the user's command line; the installed
    `platoon-bridge` script under PLATOON_BRIDGE_INSTALLED=1), with `env_extra` added to the
    environment."""
    if INSTALLED:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        cmd = [str(Path(sys.executable).parent / "platoon-bridge")]
    else:
        env = dict(os.environ, PYTHONPATH=str(SCEN))
        cmd = [sys.executable, "-m", "platoon_bridge"]
    env.update(env_extra or {})
    return subprocess.run([*cmd, *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=timeout)


@functools.lru_cache(maxsize=None)
def rust_eval(model: str) -> dict:
    """`platoon eval --model MODEL --split i80-lane2`: {window id: {"rec": [[x]], "gen": [[x]],
    "vrec": [[v]], "vgen": [[v]]}} from its trajectories.csv (positions at 1e-4 m)."""
    out = tmpdir(f"eval-{model.replace('/', '_')}")
    p = subprocess.run([str(binary()), "eval", "--model", model, "--split", "i80-lane2",
                        "--data-dir", str(data_dir()), "--out", str(out)],
                       cwd=REPO, capture_output=True, text=True, timeout=600,
                       env={k: v for k, v in os.environ.items() if not k.startswith("PLATOON_")})
    if p.returncode != 0:
        raise RuntimeError(f"platoon eval failed ({p.returncode}): {p.stderr[-2000:]}")
    windows: dict = {}
    with open(out / "trajectories.csv", newline="") as f:
        for row in csv.DictReader(f):
            w = windows.setdefault(row["window"], {"rec": [], "gen": [], "vrec": [], "vgen": []})
            i = int(row["position_in_platoon"]) - 1
            for key, col in (("rec", "x_recorded_m"), ("gen", "x_generated_m"),
                             ("vrec", "v_recorded_mps"), ("vgen", "v_generated_mps")):
                while len(w[key]) <= i:
                    w[key].append([])
                w[key][i].append(float(row[col]))
    return windows


def negative_spacing_windows(ev: dict) -> list[str]:
    """Windows whose offline generation makes a follower overlap its leader (spacing < 0):
    the server refuses negative spacing, so SUMO cannot reproduce them step for step."""
    bad = []
    for wid, w in ev.items():
        g = w["gen"]
        if any(g[i - 1][k] - g[i][k] < 0 for i in range(1, len(g)) for k in range(len(g[i]))):
            bad.append(wid)
    return bad

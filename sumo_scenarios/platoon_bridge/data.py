"""The evaluation windows the bridge replays, as the Rust side defines them.

The split rules (which files and spans, resampling, speeds from positions, window length and
stride, artefact flags, the default vehicle length) exist once, in ``crates/data``; the bridge
asks the ``platoon`` binary for the windows (``platoon data windows --split S``: one CSV row per
window, vehicle and sample, numbers written exactly) and only parses them. Any split the binary
knows (``platoon data summary``) can be replayed, or a user's own tidy file (``data_path``).
"""

from __future__ import annotations

import csv
import io
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

from .resources import default_data_dir


class DataError(Exception):
    """The data folder is missing, a split is unknown, or the windows could not be read."""


@dataclass
class Window:
    """A recorded platoon over ``samples`` steps at ``dt``; vehicle 0 is the leader.
    ``x``, ``v``: ``[vehicles][samples]`` (m, m/s); ``lengths``: the data's length of each vehicle,
    or the Rust side's default where the data gives none (``length_known`` False)."""

    source: str
    span: int
    start: int
    vehicle_ids: list[str]
    lengths: list[float]
    length_known: list[bool]
    t0: float
    dt: float
    x: list[list[float]]
    v: list[list[float]]
    flags: list[str] = field(default_factory=list)

    @property
    def id(self) -> str:
        return f"{self.source}/{self.span}@{self.start}"

    @property
    def vehicles(self) -> int:
        return len(self.x)

    @property
    def samples(self) -> int:
        return len(self.x[0]) if self.x else 0

    def length(self, i: int) -> float:
        return self.lengths[i]


def parse_windows(text: str) -> list[Window]:
    """The windows of ``platoon data windows``' CSV, in its order."""
    out: list[Window] = []
    by_id: dict[str, Window] = {}
    r = csv.DictReader(io.StringIO(text))
    for n, row in enumerate(r, start=2):
        try:
            w = by_id.get(row["window"])
            if w is None:
                w = Window(row["source"], int(row["span"]), int(row["start"]), [], [], [],
                           float(row["t0_s"]), float(row["dt_s"]), [], [],
                           [f for f in row["flags"].split(";") if f])
                by_id[row["window"]] = w
                out.append(w)
            i = int(row["position_in_platoon"]) - 1
            if i == len(w.x):
                w.vehicle_ids.append(row["vehicle_id"])
                w.lengths.append(float(row["length_m"]))
                w.length_known.append(row["length_known"] == "1")
                w.x.append([])
                w.v.append([])
            elif i != len(w.x) - 1:
                raise DataError(f"vehicle {i + 1} out of order")
            if int(row["k"]) != len(w.x[i]):
                raise DataError(f"sample k = {row['k']} out of order")
            w.x[i].append(float(row["x_m"]))
            w.v[i].append(float(row["v_mps"]))
        except (KeyError, ValueError, TypeError, DataError) as e:
            raise DataError(f"`platoon data windows` output, line {n}: {e}") from None
    return out


def load_eval_windows(data_dir: Path | None = None, split: str = "i80-lane2",
                      binary: Path | None = None, data_path: Path | None = None) -> list[Window]:
    """The evaluation windows of ``split`` (or of the tidy file or folder ``data_path``), in the
    order ``platoon eval`` scores them, from ``platoon data windows`` (``binary``: default
    :func:`platoon_bridge.server.find_binary`)."""
    from .errors import UsageError
    from .server import find_binary
    data_dir = Path(data_dir) if data_dir else default_data_dir()
    if data_path is None and not (data_dir / "platoons").is_dir():
        raise DataError(f"{data_dir / 'platoons'}: no such folder (set --data-dir or "
                        "PLATOON_DATA_DIR)")
    try:
        exe = Path(binary) if binary else find_binary()
    except UsageError as e:
        raise DataError(f"the windows come from the `platoon` binary: {e}") from None
    cmd = [str(exe), "data", "windows", "--data-dir", str(data_dir)]
    cmd += ["--data", str(data_path)] if data_path else ["--split", split]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise DataError(f"`{' '.join(cmd)}` failed ({p.returncode}): {p.stderr.strip()[-2000:]}")
    ws = parse_windows(p.stdout)
    if not ws:
        raise DataError(f"`{' '.join(cmd)}`: no evaluation windows")
    return ws

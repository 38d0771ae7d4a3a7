"""Evaluation windows of the tidy platoon data, prepared exactly as the Rust side does.

The rules are those of ``crates/data/src/prepare.rs`` and ``crates/data/src/split.rs``
(split ``i80-lane2``):

- sources: every tidy file ``DATA_DIR/platoons/ngsim_i80*.csv[.gz]``;
- evaluation spans: the spans whose ``lane`` (of their first row) is 2;
- resampling to dt by decimation: every (dt / native_dt)-th sample from the span's first one;
- speeds: backward differences of the resampled positions, ``v_k = (x_k - x_{k-1}) / dt``
  (sample 0 keeps the recorded speed and is never used);
- windows of ``window_samples`` (41 = 20 s) starting at resampled sample 1, then every
  ``stride`` samples (20 s -> 40 samples);
- artefact flags ``spacing<4m``, ``|a|>8``, ``v<0`` as in prepare.rs.

The tests compare the windows built here against the recorded columns of the Rust
``platoon eval`` output (trajectories.csv), so a drift between the two implementations fails.
"""

from __future__ import annotations

import csv
import gzip
import io
from dataclasses import dataclass, field
from pathlib import Path

from .resources import default_data_dir

MIN_PLAUSIBLE_SPACING = 4.0
MAX_PLAUSIBLE_ACCEL = 8.0
DEFAULT_VEHICLE_LENGTH = 4.7
SPLITS = ("i80-lane2",)


class DataError(Exception):
    """The data folder is missing or a file is malformed."""


@dataclass
class Span:
    source: str
    platoon_id: int
    lane: int | None
    t: list[float]
    vehicle_ids: list[str]
    lengths: list[float | None]
    x: list[list[float]]
    v: list[list[float]]


@dataclass
class Window:
    """A recorded platoon over ``samples`` steps at ``dt``; vehicle 0 is the leader."""

    source: str
    span: int
    start: int
    vehicle_ids: list[str]
    lengths: list[float | None]
    lane: int | None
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
        return self.lengths[i] if self.lengths[i] is not None else DEFAULT_VEHICLE_LENGTH


def _open_text(path: Path):
    if path.name.endswith(".gz"):
        return io.TextIOWrapper(gzip.open(path, "rb"), encoding="utf-8", newline="")
    return open(path, encoding="utf-8", newline="")


def read_spans(path: Path, lane: int | None = None) -> list[Span]:
    """The spans of one tidy file (optionally only those whose lane is ``lane``)."""
    spans: dict[tuple[str, int], Span] = {}
    order: list[tuple[str, int]] = []
    with _open_text(path) as f:
        r = csv.reader(f)
        header = next(r)
        c = {name: header.index(name) for name in
             ("source", "platoon_id", "position_in_platoon", "vehicle_id", "t_s", "x_m",
              "v_mps", "length_m", "lane")}
        for row in r:
            key = (row[c["source"]], int(row[c["platoon_id"]]))
            s = spans.get(key)
            if s is None:
                lane_s = row[c["lane"]]
                s = Span(key[0], key[1], int(lane_s) if lane_s else None, [], [], [], [], [])
                spans[key] = s
                order.append(key)
            if lane is not None and s.lane != lane:
                continue
            pos = int(row[c["position_in_platoon"]])
            if pos == len(s.vehicle_ids) + 1:
                length = row[c["length_m"]]
                s.vehicle_ids.append(row[c["vehicle_id"]])
                s.lengths.append(float(length) if length else None)
                s.x.append([])
                s.v.append([])
            elif pos != len(s.vehicle_ids):
                raise DataError(f"{path}: span {key}: rows of position {pos} out of order")
            if pos == 1:
                s.t.append(float(row[c["t_s"]]))
            s.x[pos - 1].append(float(row[c["x_m"]]))
            s.v[pos - 1].append(float(row[c["v_mps"]]))
    out = [spans[k] for k in order]
    if lane is not None:
        out = [s for s in out if s.lane == lane]
    return out


def flags(x: list[list[float]], v: list[list[float]], dt: float) -> list[str]:
    f = []
    if any(l - fo < MIN_PLAUSIBLE_SPACING for a, b in zip(x, x[1:]) for l, fo in zip(a, b)):
        f.append("spacing<4m")
    if any(abs((s[k + 1] - s[k]) / dt) > MAX_PLAUSIBLE_ACCEL for s in v for k in range(len(s) - 1)):
        f.append("|a|>8")
    if any(s < 0.0 for vs in v for s in vs):
        f.append("v<0")
    return f


def windows_of(span: Span, dt: float = 0.5, window_samples: int = 41, stride: int = 40) -> list[Window]:
    native = span.t[1] - span.t[0]
    ratio = dt / native
    step = round(ratio)
    if step == 0 or abs(ratio - step) > 1e-6:
        raise DataError(f"span {span.source}/{span.platoon_id}: dt {dt} is not a multiple of {native}")
    xs = [xv[::step] for xv in span.x]
    vs = []
    for xv, v0 in zip(xs, span.v):
        vs.append([v0[0]] + [(b - a) / dt for a, b in zip(xv, xv[1:])])
    n = len(xs[0])
    out = []
    start = 1
    while start + window_samples <= n:
        x = [s[start:start + window_samples] for s in xs]
        v = [s[start:start + window_samples] for s in vs]
        out.append(Window(span.source, span.platoon_id, start, list(span.vehicle_ids),
                          list(span.lengths), span.lane, span.t[0] + dt * start, dt, x, v,
                          flags(x, v, dt)))
        start += max(1, stride)
    return out


def load_eval_windows(data_dir: Path | None = None, split: str = "i80-lane2", dt: float = 0.5,
                      window_s: float = 20.0, stride_s: float = 20.0) -> list[Window]:
    """The evaluation windows of ``split``, in the order ``platoon eval`` uses."""
    if split not in SPLITS:
        raise DataError(f"unknown split `{split}` (known: {', '.join(SPLITS)})")
    data_dir = Path(data_dir) if data_dir else default_data_dir()
    pdir = data_dir / "platoons"
    if not pdir.is_dir():
        raise DataError(f"{pdir}: no such folder (set --data-dir or PLATOON_DATA_DIR)")
    files = sorted(p for p in pdir.iterdir()
                   if (p.name.endswith(".csv") or p.name.endswith(".csv.gz"))
                   and not p.name.startswith("platoon_index") and p.name.startswith("ngsim_i80"))
    if not files:
        raise DataError(f"{pdir}: no tidy platoon files matching `ngsim_i80*.csv[.gz]`")
    samples = int(round(window_s / dt)) + 1
    stride = max(1, int(round(stride_s / dt)))
    by_source: dict[str, list[Span]] = {}
    for f in files:
        for s in read_spans(f, lane=2):
            by_source.setdefault(s.source, []).append(s)
    out: list[Window] = []
    for source in sorted(by_source):
        for s in by_source[source]:
            out.extend(windows_of(s, dt, samples, stride))
    return out

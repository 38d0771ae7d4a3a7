#!/usr/bin/python3
"""How the bridge should read SUMO: plain libsumo getters against variable subscriptions.

For N vehicles (the `bench` scenario: N IDM cars on a 6-lane road) and each way of reading what
the bridge reads per driven vehicle and step (speed, allowed speed, leader within 250 m, lane,
lane position), the median over 90 steps of `simulationStep` and of the reading itself. Each way
runs twice, alternating, so that a disturbance shows as a difference between the two rows.

    PYTHONPATH=sumo_scenarios /usr/bin/python3 scripts/bench_sumo_reading.py [N ...]
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

import libsumo as t
from libsumo import constants as tc

from platoon_bridge import bench

VARS = [tc.VAR_SPEED, tc.VAR_ALLOWED_SPEED, tc.VAR_LANE_ID, tc.VAR_LANEPOSITION]


def run(n: int, mode: str, steps: int = 100) -> tuple[float, float]:
    cfg = bench.build(Path(tempfile.mkdtemp()), n, steps + 10)
    t.start(["sumo", "-c", str(cfg), "--no-step-log", "--no-warnings"])
    V = t.vehicle
    step_s, read_s = [], []
    try:
        for k in range(steps):
            t0 = time.perf_counter()
            t.simulationStep()
            t1 = time.perf_counter()
            if mode == "getters":
                rows = [(V.getSpeed(v), V.getAllowedSpeed(v), V.getLeader(v, 250.0),
                         V.getLaneID(v), V.getLanePosition(v)) for v in V.getIDList()]
            else:
                for v in t.simulation.getDepartedIDList():
                    V.subscribe(v, VARS)
                    V.subscribeLeader(v, 250.0)
                rows = [(r[tc.VAR_SPEED], r[tc.VAR_ALLOWED_SPEED], r.get(tc.VAR_LEADER),
                         r[tc.VAR_LANE_ID], r[tc.VAR_LANEPOSITION])
                        for r in V.getAllSubscriptionResults().values()]
            t2 = time.perf_counter()
            if k >= 10:
                step_s.append(t1 - t0)
                read_s.append(t2 - t1)
    finally:
        t.close()
    assert rows, "no vehicle read"
    return statistics.median(step_s) * 1e3, statistics.median(read_s) * 1e3


def main() -> None:
    ns = [int(a) for a in sys.argv[1:]] or [100, 1000]
    print(f"{'vehicles':>8} {'way':>13} {'simulationStep ms':>18} {'reading ms':>11} {'sum ms':>8}")
    for n in ns:
        for mode in ("getters", "subscriptions") * 2:
            s, r = run(n, mode)
            print(f"{n:>8} {mode:>13} {s:>18.3f} {r:>11.3f} {s + r:>8.3f}")


if __name__ == "__main__":
    main()

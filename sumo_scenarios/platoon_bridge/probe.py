"""``probe``: a served model's steady-following response, beside IDM with the same vehicle.

For each (speed, spacing) of a grid, one vehicle follows a leader that drives at the vehicle's
own speed at a constant spacing, for ``hold`` seconds of steps (the model's carried state
settles on that situation); the acceleration the server answers at the last step is the
model's response there (the drop-in frame SUMO gets: domain blend, fallback, the vehicle's
accel and decel; no safe speed). Beside it, IDM with the vehicle's own parameters (a = accel,
b = decel, v0 = the allowed speed, s0 = minGap, T = tau, δ = 4: what SUMO's IDM would ask in
that situation, without its sub-steps), bounded by the vehicle's decel and accel as the server
bounds the model. Where a car-following model is meant to hold an equilibrium — close a large
gap, open a short one — this table shows whether it does.
"""

from __future__ import annotations

import json
from pathlib import Path

from .errors import EXIT_OK, UsageError
from .output import write_atomically


def idm(v: float, spacing: float, length: float, accel: float, decel: float, v0: float,
        s0: float, tau: float) -> float:
    """IDM's acceleration (δ = 4) behind a leader at the same speed, ``spacing`` m ahead (front
    to front, the leader ``length`` m long)."""
    gap = max(spacing - length, 1e-6)
    s_star = s0 + v * tau
    return accel * (1.0 - (v / v0) ** 4 - (s_star / gap) ** 2)


def _floats(spec: str, name: str) -> list[float]:
    try:
        vals = [float(x) for x in spec.split(",") if x.strip()]
    except ValueError:
        raise UsageError(f"--{name}: a comma-separated list of numbers, got {spec!r}") from None
    if not vals or any(x < 0 for x in vals):
        raise UsageError(f"--{name}: at least one value, none negative (got {spec!r})")
    return vals


def probe(session, speeds: list[float], spacings: list[float], veh: dict, hold_s: float,
          dt: float) -> list[dict]:
    """The grid's rows: speed, spacing, the model's acceleration and weight, and IDM's."""
    grid = [(v, s) for v in speeds for s in spacings]
    n = len(grid)
    ids = list(range(1, n + 1))
    col = lambda x: [x] * n  # noqa: E731
    drop_in = {"allowed_speed_mps": col(veh["allowed"]), "max_accel_mps2": col(veh["accel"]),
               "decel_mps2": col(veh["decel"]), "emergency_decel_mps2": col(veh["edecel"]),
               "min_gap_m": col(veh["min_gap"]), "time_headway_s": col(veh["tau"]),
               "leader_decel_mps2": col(veh["decel"])}
    r = None
    for _ in range(max(1, round(hold_s / dt))):
        r = session.step(ids, [v for v, _ in grid], [v for v, _ in grid], [s for _, s in grid],
                         col(veh["length"]), col(True), drop_in=drop_in)
    weights = r.model_weight or [1.0] * n
    rows = []
    for (v, s), a, w in zip(grid, r.acceleration, weights):
        i = idm(v, s, veh["length"], veh["accel"], veh["decel"], veh["allowed"], veh["min_gap"],
                veh["tau"])
        rows.append({"speed_mps": v, "spacing_m": s, "model_mps2": a, "model_weight": w,
                     "idm_mps2": min(max(i, -veh["decel"]), veh["accel"])})
    return rows


def table(rows: list[dict], spacings: list[float], model: str) -> str:
    head = ("| speed m/s \\ spacing m | " + " | ".join(f"{s:g}" for s in spacings) + " |\n"
            + "|---|" + "---|" * len(spacings) + "\n")
    by = {}
    for r in rows:
        by.setdefault(r["speed_mps"], []).append(r)
    body = ""
    for v, rs in by.items():
        cells = [f"{r['model_mps2']:+.2f} / {r['idm_mps2']:+.2f}"
                 + ("" if r["model_weight"] >= 1.0 else f" (w {r['model_weight']:.2f})")
                 for r in rs]
        body += f"| {v:g} | " + " | ".join(cells) + " |\n"
    return (f"{model} / IDM with the same vehicle, m/s², behind a leader at the same speed (w: "
            "the model's weight where below 1, blended with the fallback)\n\n" + head + body)


def run(a, open_session) -> int:
    speeds, spacings = _floats(a.speeds, "speeds"), _floats(a.spacings, "spacings")
    veh = {"accel": a.accel, "decel": a.decel, "edecel": a.emergency_decel,
           "min_gap": a.vehicle_min_gap, "tau": a.tau, "length": a.length, "allowed": a.allowed}
    if min(veh.values()) <= 0:
        raise UsageError("the vehicle's accel, decel, emergency decel, min gap, tau, length and "
                         "allowed speed must be positive")
    with open_session(a, "platoon_bridge probe", a.dt, drop_in=True) as sess:
        name = sess.model.name
        rows = probe(sess, speeds, spacings, veh, a.hold, a.dt)
    md = table(rows, spacings, name)
    print(md)
    if a.out:
        a.out.mkdir(parents=True, exist_ok=True)
        write_atomically(a.out / "probe.md", lambda f: f.write(md))
        write_atomically(a.out / "probe.json", lambda f: f.write(json.dumps(
            {"model": name, "vehicle": veh, "hold_s": a.hold, "dt_s": a.dt, "rows": rows},
            indent=2) + "\n"))
    return EXIT_OK

"""``probe``: a served model's steady-following response, beside IDM with the same vehicle.

For each (speed, spacing) of a grid, one vehicle follows a leader that drives at the vehicle's
own speed (``--delta-v``: that much faster, or slower) at a constant spacing, for ``hold``
seconds of steps (the model's carried state settles on that situation); the acceleration the
server answers at the last step is the model's response there (the drop-in frame SUMO gets:
domain blend, fallback, the vehicle's accel and decel; no safe speed). Beside it, IDM with the
vehicle's own parameters (a = accel, b = decel, v0 = the allowed speed, s0 = minGap, T = tau,
δ = 4: what SUMO's IDM would ask in that situation, without its sub-steps), bounded as the
server's frame bounds the model (:func:`frame`: the vehicle's decel and accel, the allowed
speed). Where a car-following model is meant to hold an equilibrium — close a large gap, open a
short one — this table shows whether it does.

``--discharge N`` asks the question of a signalised city instead: how fast a standing queue of N
leaves a stop line that turns green (:func:`discharge`: headways, saturation flow and start-up
lost time as the Highway Capacity Manual defines them).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from .errors import EXIT_OK, UsageError
from .output import write_atomically


def _floats(spec: str, name: str) -> list[float]:
    try:
        vals = [float(x) for x in spec.split(",") if x.strip()]
    except ValueError:
        raise UsageError(f"--{name}: a comma-separated list of numbers, got {spec!r}") from None
    if not vals or any(x < 0 for x in vals):
        raise UsageError(f"--{name}: at least one value, none negative (got {spec!r})")
    return vals


def probe(session, speeds: list[float], spacings: list[float], veh: dict, hold_s: float,
          dt: float, delta_v: float = 0.0) -> list[dict]:
    """The grid's rows: speed, spacing, the model's acceleration and weight, and IDM's (with
    its approach term: the leader ``delta_v`` m/s faster, never below standstill)."""
    grid = [(v, s) for v in speeds for s in spacings]
    n = len(grid)
    ids = list(range(1, n + 1))
    col = lambda x: [x] * n  # noqa: E731
    drop_in = {"allowed_speed_mps": col(veh["allowed"]), "max_accel_mps2": col(veh["accel"]),
               "decel_mps2": col(veh["decel"]), "emergency_decel_mps2": col(veh["edecel"]),
               "min_gap_m": col(veh["min_gap"]), "time_headway_s": col(veh["tau"]),
               "leader_decel_mps2": col(veh["decel"])}
    leader = [max(0.0, v + delta_v) for v, _ in grid]
    r = None
    for _ in range(max(1, round(hold_s / dt))):
        r = session.step(ids, [v for v, _ in grid], leader, [s for _, s in grid],
                         col(veh["length"]), col(True), drop_in=drop_in)
    weights = r.model_weight or [1.0] * n
    rows = []
    for (v, s), lv, a, w in zip(grid, leader, r.acceleration, weights):
        i = idm_dv(v, lv, s - veh["length"], veh["accel"], veh["decel"], veh["allowed"],
                   veh["min_gap"], veh["tau"])
        rows.append({"speed_mps": v, "spacing_m": s, "leader_speed_mps": lv, "model_mps2": a,
                     "model_weight": w, "idm_mps2": frame(i, v, veh, dt)})
    return rows


def idm_dv(v: float, lv: float, gap: float, accel: float, decel: float, v0: float, s0: float,
           tau: float) -> float:
    """IDM's acceleration (δ = 4) with the approach term: leader speed ``lv``, bumper ``gap``."""
    s_star = s0 + max(0.0, v * tau + v * (v - lv) / (2.0 * math.sqrt(accel * decel)))
    return accel * (1.0 - (v / v0) ** 4 - (s_star / max(gap, 1e-6)) ** 2)


def frame(a: float, v: float, veh: dict, dt: float) -> float:
    """What the server's drop-in frame does to an answer when SUMO keeps the safety rules
    (``Frame::Simulator``): within accel and decel, never above the allowed speed, never below
    standstill."""
    a = min(max(a, -veh["decel"]), veh["accel"])
    a = min(a, max((veh["allowed"] - v) / dt, -veh["decel"]))
    return max(a, -v / dt)


# HCM's convention (Highway Capacity Manual, ch. 19, signalised intersections): the saturation
# headway is the mean headway from the fifth queued vehicle on; the start-up lost time is what
# the first four headways add above it.
SATURATED_FROM = 5


def discharge(session, n: int, veh: dict, hold_s: float, dt: float,
              duration_s: float) -> dict:
    """A queue of ``n`` vehicles standing minGap apart behind a stop line turns green.

    The queue's first vehicle is scripted: it accelerates at the vehicle's accel up to the
    allowed speed (as SUMO's own cars start: at once). Vehicles 2..n follow it, each behind the
    one before, driven by the server (all in one step per ``dt``, after ``hold_s`` of standing so
    that the model's state settles), and, in a second run, by IDM with the same vehicle (the
    probe's IDM, with its approach term). Each vehicle's headway is the time between the rear
    bumpers of it and the vehicle before crossing the stop line (the first's from green).
    Returns, per driver, the crossing times, the headways, the saturation headway (the mean from
    the ``SATURATED_FROM``-th vehicle on), the start-up lost time, the saturation flow, the time
    each follower first moves faster than 1 m/s and the smallest bumper gap."""
    if n < SATURATED_FROM + 1:
        raise UsageError(f"--discharge {n}: at least {SATURATED_FROM + 1} vehicles (the "
                         f"saturation headway is the mean from the {SATURATED_FROM}th on)")
    length, spacing0 = veh["length"], veh["min_gap"] + veh["length"]
    ids = list(range(1, n))
    col = lambda x: [x] * (n - 1)  # noqa: E731
    drop_in = {"allowed_speed_mps": col(veh["allowed"]), "max_accel_mps2": col(veh["accel"]),
               "decel_mps2": col(veh["decel"]), "emergency_decel_mps2": col(veh["edecel"]),
               "min_gap_m": col(veh["min_gap"]), "time_headway_s": col(veh["tau"]),
               "leader_decel_mps2": col(veh["decel"])}

    def served(x, v, last):
        # last: each vehicle's acceleration over the step before (SUMO's getAcceleration), its
        # follower's leader_accel_mps2.
        r = session.step(ids, v[1:], v[:-1], [x[i - 1] - x[i] for i in range(1, n)],
                         col(length), col(True),
                         drop_in={**drop_in, "leader_accel_mps2": last[:-1]})
        return [frame(a, vi, veh, dt) for a, vi in zip(r.acceleration, v[1:])]

    def idm_step(x, v, last):
        return [frame(idm_dv(v[i], v[i - 1], x[i - 1] - x[i] - length, veh["accel"],
                             veh["decel"], veh["allowed"], veh["min_gap"], veh["tau"]), v[i],
                      veh, dt) for i in range(1, n)]

    out = {}
    for name, follow in (("model", served), ("idm", idm_step)):
        x = [-i * spacing0 for i in range(n)]   # fronts; the first at the stop line (x = 0)
        v = [0.0] * n
        last = [0.0] * n
        if name == "model":
            for _ in range(max(1, round(hold_s / dt))):
                follow(x, v, last)   # standing, the leader still: the state settles
        cross, moving = [None] * n, [None] * n
        min_gap = math.inf
        t = 0.0
        while t < duration_s - 1e-9 and cross[-1] is None:
            acc = [min(veh["accel"], (veh["allowed"] - v[0]) / dt)] + follow(x, v, last)
            t += dt
            for i in range(n):
                before = v[i]
                v[i] = max(0.0, v[i] + acc[i] * dt)
                last[i] = (v[i] - before) / dt
                x[i] += v[i] * dt
                if cross[i] is None and x[i] - length > 0.0:
                    # Within the step the position moves at the step's speed: the crossing is
                    # where that line meets the stop line.
                    cross[i] = t - (x[i] - length) / v[i]
                if moving[i] is None and v[i] > 1.0:
                    moving[i] = t
            min_gap = min([min_gap] + [x[i - 1] - length - x[i] for i in range(1, n)])
        if cross[-1] is None:
            raise UsageError(f"--discharge: the last of {n} vehicles had not crossed the stop "
                             f"line after {duration_s:g} s ({name}); give a longer --duration")
        heads = [cross[0]] + [cross[i] - cross[i - 1] for i in range(1, n)]
        sat = sum(heads[SATURATED_FROM - 1:]) / len(heads[SATURATED_FROM - 1:])
        out[name] = {"crossing_s": cross, "headway_s": heads, "moving_after_s": moving,
                     "saturation_headway_s": sat, "saturation_flow_veh_per_h": 3600.0 / sat,
                     "start_up_lost_time_s": sum(h - sat for h in heads[:SATURATED_FROM - 1]),
                     "min_bumper_gap_m": min_gap}
    return out


def discharge_table(res: dict, model: str) -> str:
    m, i = res["model"], res["idm"]
    n = len(m["headway_s"])
    rows = "".join(
        f"| {k + 1} | {m['headway_s'][k]:.2f} / {i['headway_s'][k]:.2f} | "
        + (f"{m['moving_after_s'][k]:.1f} / {i['moving_after_s'][k]:.1f}" if k else "scripted")
        + " |\n" for k in range(n))
    return (f"Queue discharge at a stop line turning green, {model} / IDM with the same vehicle "
            f"(the first vehicle scripted: the vehicle's accel from standstill)\n\n"
            "| vehicle | headway at the stop line s | moving (> 1 m/s) after s |\n|---|---|---|\n"
            + rows
            + f"\nsaturation headway (vehicles {SATURATED_FROM}–{n}) {m['saturation_headway_s']:.2f}"
            f" / {i['saturation_headway_s']:.2f} s, saturation flow "
            f"{m['saturation_flow_veh_per_h']:.0f} / {i['saturation_flow_veh_per_h']:.0f} veh/h,"
            f" start-up lost time {m['start_up_lost_time_s']:.2f} / "
            f"{i['start_up_lost_time_s']:.2f} s, smallest bumper gap "
            f"{m['min_bumper_gap_m']:.2f} / {i['min_bumper_gap_m']:.2f} m\n")


def table(rows: list[dict], spacings: list[float], model: str, delta_v: float = 0.0) -> str:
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
    leader = ("at the same speed" if delta_v == 0 else
              f"{abs(delta_v):g} m/s {'faster' if delta_v > 0 else 'slower'}")
    return (f"{model} / IDM with the same vehicle, m/s², behind a leader {leader} (w: "
            "the model's weight where below 1, blended with the fallback)\n\n" + head + body)


def run(a, open_session) -> int:
    speeds, spacings = _floats(a.speeds, "speeds"), _floats(a.spacings, "spacings")
    veh = {"accel": a.accel, "decel": a.decel, "edecel": a.emergency_decel,
           "min_gap": a.vehicle_min_gap, "tau": a.tau, "length": a.length, "allowed": a.allowed}
    if not math.isfinite(a.delta_v):
        raise UsageError(f"--delta-v: a finite number of m/s, got {a.delta_v}")
    if min(veh.values()) <= 0:
        raise UsageError("the vehicle's accel, decel, emergency decel, min gap, tau, length and "
                         "allowed speed must be positive")
    with open_session(a, "platoon_bridge probe", a.dt, drop_in=True) as sess:
        name = sess.model.name
        if a.discharge:
            res = discharge(sess, a.discharge, veh, a.hold, a.dt, a.duration)
        else:
            rows = probe(sess, speeds, spacings, veh, a.hold, a.dt, a.delta_v)
    if a.discharge:
        md = discharge_table(res, name)
        doc = {"model": name, "vehicle": veh, "hold_s": a.hold, "dt_s": a.dt,
               "discharge": res}
    else:
        md = table(rows, spacings, name, a.delta_v)
        doc = {"model": name, "vehicle": veh, "hold_s": a.hold, "dt_s": a.dt,
               "delta_v_mps": a.delta_v, "rows": rows}
    print(md)
    if a.out:
        a.out.mkdir(parents=True, exist_ok=True)
        write_atomically(a.out / "probe.md", lambda f: f.write(md))
        write_atomically(a.out / "probe.json",
                         lambda f: f.write(json.dumps(doc, indent=2) + "\n"))
    return EXIT_OK

"""``suite``: every shipped scenario twice — the marked vTypes driven by the server (drop-in) and
by SUMO's own model — with the traffic measures side by side and the drop-in checks, all of
them hard (exit 1 when any fails: the CI gate):

- no collision, no vehicle-step above the allowed speed, no red light passed;
- minimum bumper gap ≥ 0.5 m, teleports no more than SUMO's, free-flow speed within 5 % of
  SUMO's on the same road, and on the rings stop-and-go waves (mean per-step speed standard
  deviation over the vehicles > 0.5 m/s, as in Sugiyama et al.'s 22-car experiment).
"""

from __future__ import annotations

import json
from pathlib import Path

from . import scenario
from .errors import EXIT_OK, EXIT_REGRESSION, UsageError
from .output import write_atomically

SAFETY = ("collision", "speed-limit", "red-light")
WAVE_STD = 0.5       # m/s
FREE_FLOW_TOL = 0.05
MIN_GAP = 0.5        # m


def checks(learned: dict, sumo: dict, name: str) -> list[tuple[str, bool, str]]:
    """(check, passed, detail) for one scenario's learned run against its SUMO run."""
    out = [(c, not scenario.failures(learned, [c]), "; ".join(scenario.failures(learned, [c])))
           for c in SAFETY]
    g = learned["min_bumper_gap_m"]
    out.append(("min-gap", g is None or g >= MIN_GAP, "-" if g is None else f"{g:.2f} m"))
    out.append(("teleports", learned["teleports"] <= sumo["teleports"],
                f"{learned['teleports']} vs {sumo['teleports']}"))
    fl, fs = learned["free_flow_speed_mps"], sumo["free_flow_speed_mps"]
    if fl is not None and fs:
        out.append(("free-flow", abs(fl - fs) <= FREE_FLOW_TOL * fs, f"{fl:.2f} vs {fs:.2f} m/s"))
    # Sugiyama's experiment: on a closed loop (a ring road, read from the network) waves form.
    if learned.get("closed_loop"):
        sd = learned["speed_std_mps"]
        out.append(("waves", sd > WAVE_STD, f"speed sd {sd:.2f} m/s"))
    return out


def _row(name: str, who: str, s: dict) -> str:
    def f(x, fmt="{:.2f}"):
        return "-" if x is None else fmt.format(x)
    return (f"| {name} | {who} | {f(s['mean_speed_mps'])} | {f(s['free_flow_speed_mps'])} | "
            f"{s['max_flow_veh_per_h']:.0f} | {s['speed_std_mps']:.2f} | {s['collisions']} | "
            f"{s['teleports']} | {s['emergency_brakings']} | {s['speed_limit_violations']} | "
            f"{s['red_light_violations']} | {f(s['min_bumper_gap_m'])} | {_shares(s)} |")


def _shares(s: dict) -> str:
    """learned / blended / outside the domain / free road / junction, % of the driven
    vehicle-steps, and the % of commands SUMO changed."""
    n = s.get("driven_vehicle_steps") or 0
    if not n:
        return "- | - | - | - | - | -"
    cells = [f"{100.0 * s[f'{k}_vehicle_steps'] / n:.0f}" for k in scenario.SHARES]
    cmd = s.get("commanded_vehicle_steps") or 0
    cells.append(f"{100.0 * s['safety_changed_vehicle_steps'] / cmd:.0f}" if cmd else "-")
    return " | ".join(cells)


def run(a, open_session) -> int:
    names = [s for s in (a.scenarios or "").split(",") if s] or list(scenario.SHIPPED)
    unknown = [n for n in names if n not in scenario.SHIPPED]
    if unknown:
        raise UsageError(f"unknown scenario(s) {', '.join(unknown)} (shipped: "
                         f"{', '.join(scenario.SHIPPED)})")
    a.out.mkdir(parents=True, exist_ok=True)
    rows, results, hard_failures = [], {}, []
    for name in names:
        cfg = scenario.resolve_config(name)
        print(f"suite: {name} (step {scenario.step_length(cfg):g} s): learned …", flush=True)
        with open_session(a, f"platoon_bridge suite {name}", scenario.step_length(cfg),
                          drop_in=True) as sess:
            lres = scenario.run(cfg, sess, [], a.end, seed=a.seed,
                                on_server_loss=a.on_server_loss, design=a.design, twin=a.twin)
        learned = scenario.write_outputs(a.out / f"{name}-learned", lres)
        print(f"suite: {name}: SUMO's own model …", flush=True)
        sres = scenario.run(cfg, None, [], a.end, seed=a.seed, design=a.design)
        sumo = scenario.write_outputs(a.out / f"{name}-sumo", sres)
        if learned["driven_vehicles"] == 0:
            hard_failures.append(f"{name}: the server drove no vehicle")
        cs = checks(learned, sumo, name)
        for c, ok, detail in cs:
            if not ok:
                hard_failures.append(f"{name}: {c}: {detail}")
        results[name] = {"learned": learned, "sumo": sumo,
                         "checks": [{"check": c, "passed": ok, "detail": d} for c, ok, d in cs]}
        rows.append(_row(name, f"learned ({learned['model']})", learned))
        rows.append(_row(name, "SUMO (vType's model)", sumo))
        verdict = ", ".join(f"{c} {'ok' if ok else 'FAILED'}" + (f" ({d})" if d and c not in SAFETY else "")
                            for c, ok, d in cs)
        rows.append(f"| {name} | checks | {verdict} ||||||||||||||||")
    head = ("| scenario | driver | mean speed m/s | free-flow speed m/s | max flow veh/h | speed sd "
            "m/s | collisions | teleports | emergency brakings | speed-limit violations | "
            "red-light violations | min bumper gap m | learned % | blended % | outside the "
            "domain % | free road % | approach % | SUMO changed % |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    md = ("Drop-in suite: the vehicles of the marked vTypes driven by the server (learned) and by "
          "SUMO's own model, same scenario and seed. Measures over every vehicle (mean speed, "
          "speed sd, flow) or over the marked vTypes (the rest). Shares, of the driven "
          "vehicle-steps: the learned model at full weight, blended with the fallback, the "
          "fallback alone behind a leader outside the model's domain, SUMO's own model on a free "
          "road and approaching a junction; SUMO changed: commanded speeds SUMO lowered or bounded "
          "(its safe speed, limits ahead, lane-change cooperation).\n\n" + head + "\n" +
          "\n".join(rows) + "\n")
    write_atomically(a.out / "suite.md", lambda f: f.write(md))
    write_atomically(a.out / "suite.json", lambda f: f.write(json.dumps(results, indent=2) + "\n"))
    print(md)
    print(f"wrote {Path(a.out) / 'suite.md'}, suite.json and one folder per run")
    for f in hard_failures:
        print(f"platoon_bridge suite: FAILED: {f}", flush=True)
    return EXIT_REGRESSION if hard_failures else EXIT_OK

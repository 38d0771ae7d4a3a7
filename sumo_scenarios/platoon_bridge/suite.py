"""``suite``: every shipped scenario twice — the marked vTypes driven by the server (drop-in) and
by SUMO's own model — with the traffic measures side by side and the drop-in checks, all of
them hard (exit 1 when any fails: the CI gate):

- no collision, no vehicle-step above the allowed speed, no red light passed;
- minimum bumper gap ≥ 0.5 m, teleports no more than SUMO's, free-flow speed within 5 % of
  SUMO's on the same road, and on the rings stop-and-go waves (mean per-step speed standard
  deviation over the vehicles > 0.5 m/s, as in Sugiyama et al.'s 22-car experiment).

The work is a list of units, (scenario, driver) for each scenario and driver in ``DRIVERS``
(:func:`units`); each unit writes its own folder OUT/{scenario}-{driver} (:func:`run_unit`), and
the table and checks are built from those folders alone (:func:`merge`). A plain run does all
three; ``--index K --of N`` runs the units at positions K mod N (a Kubernetes Indexed Job's
pod K), ``--merge`` builds the table from the folders the shards wrote.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from . import scenario
from .errors import EXIT_OK, EXIT_REGRESSION, DataError, UsageError
from .output import write_atomically

SAFETY = ("collision", "speed-limit", "red-light")
WAVE_STD = 0.5       # m/s
FREE_FLOW_TOL = 0.05
MIN_GAP = 0.5        # m
DRIVERS = ("learned", "sumo")  # the two runs of each scenario, in this order
INDEX_ENV = "JOB_COMPLETION_INDEX"  # a Kubernetes Indexed Job's pod index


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
    vehicle-steps, and the % of commands the safety layer changed (SUMO or the server's vehicle
    limits, at all / SUMO by 0.1 m/s or more)."""
    n = s.get("driven_vehicle_steps") or 0
    if not n:
        return "- | - | - | - | - | - | - | -"
    cells = [f"{100.0 * s[f'{k}_vehicle_steps'] / n:.0f}" for k in scenario.SHARES]
    cells.append(scenario.learned_of_in_range(s) or "-")
    cmd = s.get("commanded_vehicle_steps") or 0
    big = scenario.changed_by_at_least(s, 0.1)
    cells.append(f"{100.0 * s['safety_changed_vehicle_steps'] / cmd:.0f} / "
                 f"{100.0 * (big or 0) / cmd:.0f}" if cmd else "-")
    cells.append(scenario.left_by(s) or "-")
    return " | ".join(cells)


def scenario_names(a) -> list[str]:
    if not scenario.SHIPPED:
        # A copy of the package without the shipped folder beside it (or inside it, installed)
        # would otherwise run an empty suite and pass.
        raise UsageError(f"no shipped scenarios: no */*.sumocfg under {scenario.SCENARIOS}")
    names = [s for s in (a.scenarios or "").split(",") if s] or list(scenario.SHIPPED)
    unknown = [n for n in names if n not in scenario.SHIPPED]
    if unknown:
        raise UsageError(f"unknown scenario(s) {', '.join(unknown)} (shipped: "
                         f"{', '.join(scenario.SHIPPED)})")
    return names


def units(names: list[str]) -> list[tuple[str, str]]:
    """The suite's units in order: each scenario's learned run, then its SUMO run."""
    return [(name, driver) for name in names for driver in DRIVERS]


def unit_dir(out: Path, name: str, driver: str) -> Path:
    return Path(out) / f"{name}-{driver}"


def run_unit(a, name: str, driver: str, open_session) -> dict:
    """Runs one unit and writes OUT/{name}-{driver} (summary.json, timespace.png). Only a
    learned unit opens a session (and spawns a server with --spawn-server)."""
    cfg = scenario.resolve_config(name)
    if driver == "learned":
        print(f"suite: {name} (step {scenario.step_length(cfg):g} s): learned …", flush=True)
        with open_session(a, f"platoon_bridge suite {name}", scenario.step_length(cfg),
                          drop_in=True) as sess:
            res = scenario.run(cfg, sess, [], a.end, seed=a.seed,
                               on_server_loss=a.on_server_loss, twin=a.twin)
    elif driver == "sumo":
        print(f"suite: {name}: SUMO's own model …", flush=True)
        res = scenario.run(cfg, None, [], a.end, seed=a.seed)
    else:
        raise UsageError(f"unknown suite driver {driver!r} (one of {', '.join(DRIVERS)})")
    return scenario.write_outputs(unit_dir(a.out, name, driver), res)


def _read_summaries(out: Path, names: list[str]) -> dict[str, dict[str, dict]]:
    """{name: {driver: summary}} from OUT's unit folders; every unit's summary.json must be
    there, and a scenario's two runs must have run alike (same end, same design)."""
    missing = [unit_dir(out, n, d) for n, d in units(names)
               if not (unit_dir(out, n, d) / "summary.json").is_file()]
    if missing:
        raise DataError(f"suite --merge: {len(missing)} of {2 * len(names)} unit folders missing "
                        f"or without summary.json: {', '.join(str(m) for m in missing)} (run "
                        f"their shards first; `suite --list` gives each folder's index)")
    out_ = {}
    for name in names:
        got = {}
        for d in DRIVERS:
            f = unit_dir(out, name, d) / "summary.json"
            try:
                got[d] = json.loads(f.read_text(encoding="utf-8"))
            except (OSError, ValueError) as e:
                raise DataError(f"suite --merge: cannot read {f}: {e}") from None
        for key in ("end_s", "design"):
            vals = {d: got[d].get(key) for d in DRIVERS}
            if len(set(map(repr, vals.values()))) > 1:
                raise DataError(f"suite --merge: {name}'s runs differ in {key} ("
                                + ", ".join(f"{d} {v}" for d, v in vals.items())
                                + "): run every shard with the same --end and --design")
        out_[name] = got
    return out_


def merge(a, names: list[str]) -> int:
    """The table, the checks, suite.md and suite.json from OUT/{name}-{driver}/summary.json."""
    runs = _read_summaries(a.out, names)
    rows, results, hard_failures = [], {}, []
    # A skipped check is measured and reported, not enforced (`--no-wave-check`).
    skipped = {"waves"} if a.no_wave_check else set()

    def word(c, ok):
        return ("ok" if ok else "FAILED") if c not in skipped else (
            "not enforced, " + ("would pass" if ok else "would fail"))

    for name in names:
        learned, sumo = runs[name]["learned"], runs[name]["sumo"]
        if learned["driven_vehicles"] == 0:
            hard_failures.append(f"{name}: the server drove no vehicle")
        cs = checks(learned, sumo, name)
        for c, ok, detail in cs:
            if not ok and c not in skipped:
                hard_failures.append(f"{name}: {c}: {detail}")
        results[name] = {"learned": learned, "sumo": sumo,
                         "checks": [{"check": c, "passed": ok, "detail": d,
                                     "enforced": c not in skipped} for c, ok, d in cs]}
        rows.append(_row(name, f"learned ({learned['model']})", learned))
        rows.append(_row(name, "SUMO (vType's model)", sumo))
        verdict = ", ".join(f"{c} {word(c, ok)}" + (f" ({d})" if d and c not in SAFETY else "")
                            for c, ok, d in cs)
        rows.append(f"| {name} | checks | {verdict} ||||||||||||||||||")
    head = ("| scenario | driver | mean speed m/s | free-flow speed m/s | max flow veh/h | speed sd "
            "m/s | collisions | teleports | emergency brakings | speed-limit violations | "
            "red-light violations | min bumper gap m | learned % | blended % | outside the "
            "domain % | free road % | approach % | learned % of the leader-in-range steps | safety layer changed % (any / SUMO by ≥ 0.1 m/s) | domain left by "
            "v/Δv/s % |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    md = ("Drop-in suite: the vehicles of the marked vTypes driven by the server (learned) and by "
          "SUMO's own model, same scenario and seed. Measures over every vehicle (mean speed, "
          "speed sd, flow) or over the marked vTypes (the rest). Shares, of the driven "
          "vehicle-steps: the learned model at full weight, blended with the fallback, the "
          "fallback alone behind a leader outside the model's domain, a free road (no leader within "
          "the model's interaction range at the vehicle's speed) and SUMO's own model approaching "
          "a junction or a stop, behind a junction's foe, making room for a lane change or in a "
          "merge; learned % of the leader-in-range steps: learned over learned + blended + outside "
          "the domain; safety layer changed: commands SUMO lowered or bounded (its safe speed, "
          "limits ahead, lane-change cooperation) or the server held to the vehicle's allowed "
          "speed, at all, and those SUMO changed by 0.1 m/s or more (most "
          "smaller changes are standing cars' creep that SUMO holds at 0); domain left by: of the blended and "
          "outside-the-domain steps, the % whose speed, Δv or spacing was furthest outside the "
          "model's domain.\n\n" + head + "\n" +
          "\n".join(rows) + "\n")
    write_atomically(a.out / "suite.md", lambda f: f.write(md))
    write_atomically(a.out / "suite.json", lambda f: f.write(json.dumps(results, indent=2) + "\n"))
    print(md)
    print(f"wrote {Path(a.out) / 'suite.md'}, suite.json and one folder per run")
    for f in hard_failures:
        print(f"platoon_bridge suite: FAILED: {f}", flush=True)
    return EXIT_REGRESSION if hard_failures else EXIT_OK


def shard(a) -> tuple[int, int] | None:
    """(K, N) of ``--index K --of N`` (K from $JOB_COMPLETION_INDEX without --index), or None."""
    if a.of is None:
        if a.index is not None:
            raise UsageError("--index K needs --of N (the number of shards)")
        return None
    if a.of < 1:
        raise UsageError(f"--of {a.of}: the number of shards must be at least 1")
    k = a.index
    if k is None:
        env = os.environ.get(INDEX_ENV)
        if env is None:
            raise UsageError(f"--of {a.of} needs --index K or ${INDEX_ENV} (set by a Kubernetes "
                             f"Indexed Job)")
        try:
            k = int(env)
        except ValueError:
            raise UsageError(f"${INDEX_ENV}={env!r} is not an integer") from None
        src = f"${INDEX_ENV}"
    else:
        src = "--index"
    if not 0 <= k < a.of:
        raise UsageError(f"{src} {k} out of range for --of {a.of}: the shard index must be in "
                         f"0..{a.of - 1}")
    return k, a.of


def run(a, open_session) -> int:
    if a.merge and (a.index is not None or a.of is not None or a.list):
        raise UsageError("--merge runs nothing: it takes neither --index/--of nor --list")
    if a.list and (a.index is not None or a.of is not None):
        raise UsageError("--list takes neither --index nor --of")
    names = scenario_names(a)
    work = units(names)
    if a.list:
        for i, (name, driver) in enumerate(work):
            print(f"{i:>3}  {name:<16} {driver:<8} {unit_dir(a.out, name, driver)}")
        print(f"{len(work)} units (one unit per index: --of {len(work)}, the Job's completions)")
        return EXIT_OK
    if a.merge:
        return merge(a, names)
    sh = shard(a)
    a.out.mkdir(parents=True, exist_ok=True)
    if sh is None:
        for name, driver in work:
            run_unit(a, name, driver, open_session)
        return merge(a, names)
    k, n = sh
    mine = [(i, name, driver) for i, (name, driver) in enumerate(work) if i % n == k]
    for _, name, driver in mine:
        run_unit(a, name, driver, open_session)
    ran = ", ".join(f"{i} {unit_dir(a.out, name, driver)}" for i, name, driver in mine)
    print(f"suite: shard {k} of {n} ran {len(mine)} of {len(work)} units"
          + (f": {ran}" if mine else "") + "; `suite --merge` with the same --scenarios builds "
          "the table", flush=True)
    return EXIT_OK

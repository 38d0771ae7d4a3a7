"""``python3 -m platoon_bridge COMMAND`` (PYTHONPATH=sumo_scenarios; installed: ``platoon-bridge``),
COMMAND one of replay, scenario, suite, null, compare, probe, regress, bench, stubs."""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from pathlib import Path

from . import errors
from .errors import BridgeError, UsageError


# The shipped models the commands serve when ``--spawn-server`` names none: the paper's
# Int-LSTM (I-80) for the replays and the regression gate, the drop-in model (every source, a
# bounded residual on each vehicle's own IDM: README, "The drop-in model") for scenarios, the
# suite, compare, probe and the bench.
PAPER_MODEL = "int-lstm"
DROP_IN_MODEL = "drop-in-bounded"


def _server_args(p: argparse.ArgumentParser, default_model: str) -> None:
    g = p.add_argument_group("server")
    g.add_argument("--server", default="127.0.0.1:50051", metavar="HOST:PORT",
                   help="address of a running `platoon serve` (default %(default)s)")
    g.add_argument("--spawn-server", metavar="MODEL", nargs="?", const=default_model,
                   help="start a local `platoon serve --model MODEL` on a free loopback port "
                        "for this run (drop-in-bounded, drop-in-residual, int-lstm, drop-in-lstm, idm, sumo-idm "
                        "or a checkpoint folder; with no MODEL: %(const)s); the binary is "
                        "$PLATOON_BIN, else $CARGO_TARGET_DIR or /var/tmp/platoon-target "
                        "{release,debug}/platoon")
    # From the environment by default: a token on the command line shows in process listings.
    g.add_argument("--token", default=os.environ.get("PLATOON_TOKEN") or None,
                   help="bearer token, if the server requires one (default $PLATOON_TOKEN)")
    g.add_argument("--connect-timeout", type=float, default=5.0, metavar="S")
    g.add_argument("--on-server-loss", choices=("fail", "sumo"), default="fail",
                   help="when the server is lost mid-run: stop (exit 4), or let SUMO's own "
                        "car-following model drive the vehicles concerned (default %(default)s)")
    g.add_argument("--collision-cap", action="store_true",
                   help="ask the server's safety layer to cap each acceleration so that the bumper "
                        "gap stays >= --min-gap if the leader keeps its speed (off by default: "
                        "replays must reproduce the model exactly)")
    g.add_argument("--min-gap", type=float, metavar="M", help="gap kept by --collision-cap (server default 0.5 m)")
    g.add_argument("--max-decel", type=float, metavar="MPS2", help="safety layer: a >= -MPS2")
    g.add_argument("--max-accel", type=float, metavar="MPS2", help="safety layer: a <= MPS2")
    p.add_argument("--traci", action="store_true", help="use TraCI (a sumo child process) "
                                                         "instead of libsumo")


def _replay_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("windows")
    g.add_argument("--split", default="i80-lane2",
                   help="the split whose evaluation windows are replayed (`platoon data summary` "
                        "lists them; default i80-lane2)")
    g.add_argument("--data", type=Path, metavar="PATH",
                   help="replay your own tidy platoon file (or folder of them) instead of a split, "
                        "windowed as `platoon eval --data` does")
    g.add_argument("--data-dir", type=Path, help="default $PLATOON_DATA_DIR or ../shared/data")
    g.add_argument("--windows", help="comma-separated window ids (source/span@start) to replay")
    g.add_argument("--limit", type=int, help="replay only the first N windows")
    g.add_argument("--no-idm", action="store_true", help="skip the SUMO-IDM baseline")


@contextlib.contextmanager
def _session(a, client_name: str, dt: float, drop_in: bool = False):
    """Yields an open session (spawning a server first if asked)."""
    from .client import Client
    from .server import LocalServer
    srv = None
    try:
        address = a.server
        if a.spawn_server:
            srv = LocalServer(model=a.spawn_server).start()
            address = srv.address
        client = Client(address, token=a.token, connect_timeout=a.connect_timeout).connect()
        try:
            safety = {}
            if getattr(a, "collision_cap", False):
                safety["collision_cap"] = True
                safety["no_negative_speed"] = True
            if getattr(a, "min_gap", None) is not None:
                safety["min_gap_m"] = a.min_gap
            if getattr(a, "max_decel", None) is not None:
                safety["max_decel_mps2"] = a.max_decel
            if getattr(a, "max_accel", None) is not None:
                safety["max_accel_mps2"] = a.max_accel
            # SUMO keeps the safety rules of a drop-in run; the server keeps the model's.
            session = client.open_session(
                dt, client_name=client_name, safety=safety or None, drop_in=drop_in,
                simulator_keeps_safety=drop_in)
            try:
                yield session
            finally:
                session.close()
        finally:
            client.close()
    finally:
        if srv:
            srv.stop()


def _design_args(p) -> None:
    p.add_argument("--design", choices=("sumo",), default="sumo",
                   help="sumo, the only design: SUMO keeps every rule (speed mode 27: the model "
                        "commands the speed behind a leader, SUMO's own model drives on a free "
                        "road, at junction approaches and wherever its lane changer asks for "
                        "less; see sumo_scenarios/README.md). The former 'bridge' design (speed "
                        "mode 0, SUMO's rules re-implemented in Python) is removed; the flag is "
                        "accepted for one more release")
    p.add_argument("--twin", action="store_true",
                   help="commanded vehicles of a vType whose car-following model "
                        "is not a safe-speed bound (IDM, ACC, ...) run on a Krauss twin without "
                        "dawdling, so that the model may follow closer than that model would "
                        "(measured: SUMO's lane changing then differs; off by default)")


def _seeds_args(p, seeds: int, runs: str, name: str) -> None:
    """--seeds, --seed, --end and --out of the commands that run SUMO alone over seeds."""
    p.add_argument("--seeds", type=int, default=seeds,
                   help=f"{runs}, seeds SEED.. (default %(default)s)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--end", type=float, help="simulated seconds (default: the config's end)")
    p.add_argument("--out", type=Path, required=True,
                   help=f"folder for {name}.md, {name}.json and SUMO's output files")


def _load_windows(a):
    from . import data
    try:
        ws = data.load_eval_windows(a.data_dir, a.split, data_path=getattr(a, "data", None))
    except data.DataError as e:
        raise errors.DataError(str(e)) from None
    if a.windows:
        want = [s.strip() for s in a.windows.split(",") if s.strip()]
        by_id = {w.id: w for w in ws}
        missing = [s for s in want if s not in by_id]
        if missing:
            raise UsageError(f"no such evaluation window: {', '.join(missing)}")
        ws = [by_id[s] for s in want]
    if a.limit is not None:
        ws = ws[:a.limit]
    if not ws:
        raise errors.DataError("no windows to replay")
    return ws


def run_replay(a, log=print) -> dict:
    from . import replay
    ws = _load_windows(a)
    source = str(a.data) if getattr(a, "data", None) else a.split
    log(f"replaying {len(ws)} windows of {source} ({'traci' if a.traci else 'libsumo'})")
    with _session(a, f"platoon_bridge replay {source}", ws[0].dt) as session:
        res = replay.replay(ws, session, use_traci=a.traci, idm=not a.no_idm,
                            on_server_loss=a.on_server_loss, log=log)
    m = replay.score(res, source, trajectories=replay.write_trajectories(a.out, res))
    replay.write_outputs(a.out, res, m)
    return m


def _print_replay(m: dict) -> None:
    print(f"{'model':<28} {'windows':>7} {'MAE m':>8} {'MMaAE m':>8}   (unflagged: MAE, MMaAE)")
    u = m["unflagged"]
    print(f"{m['model'] + ' via SUMO':<28} {m['windows']:>7} {m['mae_m']:>8.3f} {m['mmaae_m']:>8.3f}"
          f"   ({u['windows']} w: {u['mae_m']:.3f}, {u['mmaae_m']:.3f})")
    if "sumo_idm" in m:
        s, u = m["sumo_idm"], m["sumo_idm"]["unflagged"]
        print(f"{'SUMO IDM (paper params)':<28} {s['windows']:>7} {s['mae_m']:>8.3f} {s['mmaae_m']:>8.3f}"
              f"   ({u['windows']} w: {u['mae_m']:.3f}, {u['mmaae_m']:.3f})")
    print(f"leader max |x_sumo - x_recorded| = {m['leader_max_abs_error_m']:.3g} m; "
          f"overlaps {sum(w['overlaps'] for w in m['per_window'])}, "
          f"collisions {sum(w['collisions'] for w in m['per_window'])}")
    if not m["complete"]:
        print(f"INCOMPLETE: server lost at step {m['server_lost']['step']}; SUMO's IDM drove the rest")


def cmd_replay(a) -> int:
    m = run_replay(a)
    _print_replay(m)
    print(f"wrote {a.out}/{{metrics.json,trajectories.csv,trajectories.svg}}")
    return errors.EXIT_OK


def cmd_scenario(a) -> int:
    from . import scenario
    cfg = scenario.resolve_config(a.config)
    vtypes = [s for s in (a.vtypes or "").split(",") if s]
    fail_on = _fail_on(a.fail_on)
    if a.sumo_only:
        res = scenario.run(cfg, None, vtypes, a.end, use_traci=a.traci, seed=a.seed,
                           on_server_loss=a.on_server_loss, observer=a.observer)
    else:
        with _session(a, f"platoon_bridge scenario {cfg.name}", scenario.step_length(cfg),
                      drop_in=True) as s:
            res = scenario.run(cfg, s, vtypes, a.end, use_traci=a.traci, seed=a.seed,
                               on_server_loss=a.on_server_loss,
                               leader_length_as=a.leader_length_as, twin=a.twin,
                               observer=a.observer)
    summary = scenario.write_outputs(a.out, res)
    scenario.print_summary(summary)
    files = "summary.json" + (",timespace.png" if "file" in summary.get("timespace", {}) else "")
    print(f"wrote {a.out}/{{{files}}}")
    if not a.sumo_only and res.driven_vehicles == 0 and not a.allow_no_driven:
        raise UsageError(f"{cfg.name}: no vehicle was driven by the server (driven vTypes: "
                         f"{', '.join(res.driven_types) or 'none'}; mark a vType with "
                         f"<param key=\"platoon.driven\" value=\"true\"/> or pass --vtypes; "
                         f"--allow-no-driven accepts such a run)")
    failed = scenario.failures(summary, fail_on, a.min_bumper_gap)
    for f in failed:
        print(f"platoon_bridge: check failed (--fail-on): {f}", file=sys.stderr)
    return errors.EXIT_REGRESSION if failed else errors.EXIT_OK


def _fail_on(spec: str | None) -> list[str]:
    from . import scenario
    names = [s.strip() for s in (spec or "").split(",") if s.strip()]
    if names == ["all"]:
        return list(scenario.FAIL_ON)
    bad = [n for n in names if n not in scenario.FAIL_ON]
    if bad:
        raise UsageError(f"--fail-on: unknown check(s) {', '.join(bad)} "
                         f"(known: {', '.join(scenario.FAIL_ON)}, or all)")
    return names


def cmd_suite(a) -> int:
    from . import suite
    return suite.run(a, _session)


def cmd_null(a) -> int:
    from . import nulltest
    return nulltest.run(a, _session)


def cmd_compare(a) -> int:
    from . import compare
    return compare.run(a, _session)


def cmd_probe(a) -> int:
    from . import probe
    return probe.run(a, _session)


def cmd_regress(a) -> int:
    from . import regress
    from .resources import shipped
    baseline = regress.load_baseline(a.baseline or shipped("baselines") / "i80-lane2.int-lstm.json")
    if a.split is None:
        a.split = baseline.get("split", "i80-lane2")
    m = run_replay(a, log=lambda s: print(s, file=sys.stderr))
    rep = regress.compare(m, baseline)
    regress.write_reports(rep, a.out, a.junit, a.report)
    regress.print_table(rep)
    return errors.EXIT_OK if rep["passed"] else errors.EXIT_REGRESSION


def cmd_bench(a) -> int:
    from . import bench
    if a.config:
        return _bench_config(a)
    sizes = [int(x) for x in a.vehicles.split(",")]
    rows = bench.run(sizes, a.steps,
                     lambda: _session(a, "platoon_bridge bench", bench.STEP_S, drop_in=True),
                     use_traci=a.traci)
    print(f"{'vehicles':>8} {'SUMO alone':>11} {'co-sim':>8} {'ratio':>6} {'floor':>8} {'ratio':>6}"
          f"   of the co-sim step: {'SUMO step':>9} {'reading':>8} {'gRPC':>7} {'applying':>8}"
          f" {'calls/veh':>9}   (ms per step, medians, {rows[0]['backend']})")
    for r in rows:
        print(f"{r['vehicles']:>8} {r['sumo_alone_step_ms']:>11.3f} {r['driven_step_ms']:>8.3f} "
              f"{r['ratio']:>5.2f}× {r['floor_step_ms']:>8.3f} {r['floor_ratio']:>5.2f}×   "
              f"{'':>19}{r['sumo_step_ms']:>9.3f} {r['read_ms']:>8.3f} "
              f"{r['grpc_ms']:>7.3f} {r['apply_ms']:>8.3f} {r['sumo_calls_per_vehicle_step']:>9.2f}")
    print("ratio: over SUMO alone (its own IDM, simulationStep only) on the same scenario in this "
          "run. floor: the thinnest drop-in loop through libsumo and gRPC (three getters and "
          "setSpeed per vehicle, one Step; none of the bridge's checks or measurements): what "
          "any Python co-simulation pays here. calls/veh: Python calls into SUMO per vehicle and "
          "step of the co-simulation (counted in a separate 20-step run).")
    if a.out:
        a.out.mkdir(parents=True, exist_ok=True)
        from .output import write_atomically
        write_atomically(a.out / "bench.json", lambda f: f.write(json.dumps(rows, indent=2) + "\n"))
    return errors.EXIT_OK


def _bench_config(a) -> int:
    """``bench --config``: a user's scenario, SUMO alone against the bridge (bench.run_config)."""
    from . import bench, scenario
    from .sumo_rules import driven_vtypes_arg
    cfg = scenario.resolve_config(a.config)
    end = scenario.run_end(cfg, a.end)
    vtypes = driven_vtypes_arg(cfg, a.vtypes)
    rows = bench.run_config(cfg, end, vtypes, a.seed,
                            lambda: _session(a, f"platoon_bridge bench {cfg.name}",
                                             scenario.step_length(cfg), drop_in=True),
                            use_traci=a.traci, repeat=a.repeat)
    each = ("one run each" if a.repeat <= 1
            else f"each run's round of median wall time, of {a.repeat}")
    print(f"{cfg.name}, {end:g} s, seed {a.seed}, {each}, this machine "
          f"({rows[-1]['backend']}; vehicles departed {rows[-1]['departed']}):")
    print(f"{'run':<44} {'wall s':>7} {'× sumo':>7} {'× in Py':>7}   {'SUMO steps':>10} "
          f"{'reading+bridge':>14} {'gRPC':>6} {'applying':>8}")
    for r in rows:
        parts = "".join(f"{r[k]:>{w}.2f}" if k in r else " " * w
                        for k, w in (("sumo_step_s", 13), ("read_s", 15), ("grpc_s", 7),
                                     ("apply_s", 9)))
        print(f"{r['run']:<44} {r['wall_s']:>7.2f} {r['x_sumo_program']:>6.2f}× "
              f"{r['x_sumo_in_python']:>6.2f}×{parts}")
    calls = rows[-1].get("sumo_calls_per_vehicle_step")
    alone_calls = rows[3].get("sumo_calls_per_vehicle_step")
    print("× sumo: over the `sumo` program's wall time; × in Py: over SUMO stepping alone in this "
          "process (the bridge's backend, simulationStep only). Wall times include loading the "
          "network; the server's start is not counted. The split is seconds summed over the run"
          + (f"; Python calls into SUMO per vehicle-step: {calls:.2f} with the server driving, "
             f"{alone_calls:.3f} with --sumo-only (each counted in a "
             f"{bench.COUNTED_STEPS_CONFIG}-step run of its own)."
             if calls is not None and alone_calls is not None else ".")
          + f" The bridge's loop: {rows[3].get('observer', 'python')} with --sumo-only, "
            f"{rows[-1].get('observer', 'python')} with the server driving "
            f"(platoon_bridge/observe.py).")
    if a.out:
        a.out.mkdir(parents=True, exist_ok=True)
        from .output import write_atomically
        write_atomically(a.out / "bench.json", lambda f: f.write(json.dumps(
            {"config": str(cfg), "end_s": end, "seed": a.seed, "vtypes": vtypes,
             "repeat": a.repeat, "rows": rows},
            indent=2) + "\n"))
    return errors.EXIT_OK


def cmd_stubs(a) -> int:
    from . import stubs
    d = stubs.generate(force=a.force)
    print(f"stubs up to date in {d}")
    return errors.EXIT_OK


def parser() -> argparse.ArgumentParser:
    """The command line of every subcommand."""
    # `platoon-bridge` when run as the installed console script.
    prog = ("platoon-bridge" if Path(sys.argv[0]).name == "platoon-bridge"
            else "python3 -m platoon_bridge")
    p = argparse.ArgumentParser(prog=prog,
                                description="Drive SUMO vehicles with the platoon car-following "
                                            "server (gRPC).")
    sub = p.add_subparsers(dest="cmd", required=True)

    r = sub.add_parser("replay", help="recorded platoons: leader prescribed, followers from the "
                                      "server, scored against the record and SUMO's IDM")
    _server_args(r, PAPER_MODEL)
    _replay_args(r)
    r.add_argument("--out", type=Path, required=True, help="output folder")
    r.set_defaults(func=cmd_replay)

    s = sub.add_parser("scenario", help="a SUMO scenario with the vehicles of chosen vTypes "
                                        "driven by the server")
    _server_args(s, DROP_IN_MODEL)
    s.add_argument("--config", required=True,
                   help="`ring`, `onramp` (shipped) or a .sumocfg path")
    s.add_argument("--vtypes", help="comma-separated vType ids driven by the server (default: "
                                    "the vTypes with <param key=\"platoon.driven\" value=\"true\"/>)")
    s.add_argument("--end", type=float, help="simulated seconds (default: the config's end)")
    s.add_argument("--seed", type=int, default=42)
    s.add_argument("--leader-length-as", type=float, metavar="M",
                   help="present every leader to the model as M m long at its true bumper gap "
                        "(spacing = gap + M): for models trained on cars only, behind trucks")
    _design_args(s)
    s.add_argument("--sumo-only", action="store_true",
                   help="no server: every vehicle under SUMO's own model (the baseline, measured "
                        "alike on the vehicles of the marked vTypes)")
    s.add_argument("--observer", choices=("auto", "compiled", "python"), default="auto",
                   help="on libsumo: which loop reads SUMO, measures the run and (with a "
                        "server) drives it. auto (default): compiled code "
                        "(platoon_bridge/observe.cpp, built on first use with g++ against the "
                        "libsumo headers) where it can be built, else Python; compiled: that or "
                        "an error; python: the reference loop (the same results, slower). "
                        "summary.json's `observer` says which ran")
    s.add_argument("--fail-on", metavar="CHECKS",
                   help="exit 1 when the run has any of these (comma-separated): collision, "
                        "speed-limit, red-light, emergency-braking, teleport, min-gap; or all")
    s.add_argument("--min-bumper-gap", type=float, default=0.5, metavar="M",
                   help="the smallest bumper gap the min-gap check accepts (default 0.5 m)")
    s.add_argument("--allow-no-driven", action="store_true",
                   help="accept a run in which the server drove no vehicle")
    s.add_argument("--out", type=Path, required=True)
    s.set_defaults(func=cmd_scenario)

    u = sub.add_parser("suite", help="the shipped scenario suite, learned and SUMO-IDM: a table "
                                     "of traffic measures and the drop-in checks; exit 1 on any "
                                     "collision, speed-limit or red-light violation")
    _server_args(u, DROP_IN_MODEL)
    u.add_argument("--scenarios", help="comma-separated scenario names (default: all shipped); "
                                       "the shards' unit list follows it")
    u.add_argument("--end", type=float, help="simulated seconds per run (default: each config's; "
                                             "the same in every shard)")
    u.add_argument("--seed", type=int, default=42, help="SUMO's seed (default %(default)s; the "
                                                        "same in every shard)")
    _design_args(u)
    u.add_argument("--no-wave-check", action="store_true",
                   help="measure and report the rings' waves check, but do not fail on it (for "
                        "a model that SUMO's safe speed holds to uniform flow on the ring: "
                        "int-lstm asks to follow closer than the ring's vType allows, and SUMO "
                        "lowers 94 %% of its commands there; see README, 'In SUMO'). Given "
                        "with --merge it applies to the merged checks")
    u.add_argument("--out", type=Path, required=True,
                   help="folder for suite.md, suite.json and one folder per run")
    k = u.add_argument_group(
        "shards (a Kubernetes Indexed Job)",
        "The suite's units are (scenario, driver) in order: each scenario of --scenarios, its "
        "learned run then its SUMO run (index 0 and 1 are the first scenario's); the list "
        "depends on --scenarios only, and every shard and the merge must be given the same "
        "--scenarios (and the same --end, --seed, --design, --twin, or the runs do not "
        "compare). Each unit writes OUT/SCENARIO-DRIVER; a SUMO unit needs no server.")
    k.add_argument("--index", type=int, metavar="K",
                   help="with --of N: run only the units at positions K mod N and write their "
                        "folders (no table); default $JOB_COMPLETION_INDEX")
    k.add_argument("--of", type=int, metavar="N", help="the number of shards (0 <= K < N)")
    k.add_argument("--merge", action="store_true",
                   help="run nothing: build suite.md, suite.json and the checks from OUT's unit "
                        "folders (every one must be there); exit 1 when a check fails")
    k.add_argument("--list", action="store_true",
                   help="print the units with their indices and their number (a Job's "
                        "completions for one unit per index), run nothing")
    u.set_defaults(func=cmd_suite)

    n = sub.add_parser("null", help="the bridge's null test: SUMO's own IDM alone (over seeds) "
                                    "and served through the bridge as the model (serve "
                                    "sumo-idm), side by side on SUMO's statistic-output and "
                                    "tripinfo-output; exit 1 when a measure is off")
    _server_args(n, "sumo-idm")
    n.add_argument("--config", required=True, help="`ring`, `onramp` (shipped) or a .sumocfg path")
    _design_args(n)
    _seeds_args(n, 5, "SUMO-alone runs", "null")
    n.set_defaults(func=cmd_null)

    c = sub.add_parser("compare", help="a served model against SUMO alone on SUMO's own "
                                       "statistic-output and tripinfo-output, over the same "
                                       "seeds, side by side, for any .sumocfg")
    _server_args(c, DROP_IN_MODEL)
    c.add_argument("--config", required=True, help="`ring`, `onramp` (shipped) or a .sumocfg path")
    c.add_argument("--vtypes", help="comma-separated vType ids driven by the server, or '*' for "
                                    "every road vType (rail, water and foot classes stay "
                                    "SUMO's; default: the vTypes marked <param "
                                    "key=\"platoon.driven\" value=\"true\"/>; every road vType "
                                    "when none is marked)")
    _design_args(c)
    _seeds_args(c, 3, "runs of each", "compare")
    c.set_defaults(func=cmd_compare)

    pr = sub.add_parser("probe", help="a served model's steady-following response (a leader at "
                                      "the vehicle's own speed, or --delta-v faster) over a "
                                      "grid of speeds and spacings, beside IDM with the same "
                                      "vehicle")
    _server_args(pr, DROP_IN_MODEL)
    pr.add_argument("--speeds", default="5,10,15,20,25,30", help="m/s (default %(default)s)")
    pr.add_argument("--spacings", default="10,20,30,40,50,60,80,100",
                    help="front-to-front m (default %(default)s)")
    pr.add_argument("--delta-v", type=float, default=0.0, metavar="MPS",
                    help="the leader drives this much faster than the vehicle (negative: "
                         "slower; the spacing is held all the same, so the answer is the "
                         "model's to that situation, e.g. a leader pulling away; default 0)")
    pr.add_argument("--hold", type=float, default=20.0, metavar="S",
                    help="seconds held in each situation before the answer is read (default "
                         "%(default)s)")
    pr.add_argument("--dt", type=float, default=0.5, help="step length s (default %(default)s)")
    pr.add_argument("--discharge", type=int, metavar="N",
                    help="instead of the grid: a queue of N vehicles standing minGap apart "
                         "leaves a stop line that turns green (the first scripted at the "
                         "vehicle's accel, the others served); headways, saturation flow and "
                         "start-up lost time (HCM), beside IDM with the same vehicle")
    pr.add_argument("--duration", type=float, default=120.0, metavar="S",
                    help="with --discharge: the longest the queue may take (default "
                         "%(default)s)")
    v = pr.add_argument_group("the vehicle (default: SUMO's default passenger car)")
    v.add_argument("--accel", type=float, default=2.6)
    v.add_argument("--decel", type=float, default=4.5)
    v.add_argument("--emergency-decel", type=float, default=9.0)
    v.add_argument("--vehicle-min-gap", type=float, default=2.5, metavar="M",
                   help="the vType's minGap (default %(default)s)")
    v.add_argument("--tau", type=float, default=1.0)
    v.add_argument("--length", type=float, default=5.0,
                   help="the leader's length (with --discharge: every car's)")
    v.add_argument("--allowed", type=float, default=30.0, metavar="MPS",
                   help="the allowed speed (the vType's max speed × speed factor, the lane's "
                        "limit; IDM's v0; default %(default)s)")
    pr.add_argument("--out", type=Path, help="folder for probe.md and probe.json")
    pr.set_defaults(func=cmd_probe)

    g = sub.add_parser("regress", help="replay and compare with a baseline metrics file; "
                                       "exit 1 on regression")
    _server_args(g, PAPER_MODEL)
    _replay_args(g)
    g.set_defaults(split=None)
    g.add_argument("--baseline", type=Path,
                   help="baseline metrics.json (default: the shipped i80-lane2.int-lstm.json)")
    g.add_argument("--out", type=Path, required=True, help="folder for the replay outputs")
    g.add_argument("--junit", type=Path, help="JUnit XML file (default OUT/regress.junit.xml)")
    g.add_argument("--report", type=Path, help="markdown report (default OUT/regress.md)")
    g.set_defaults(func=cmd_regress)

    b = sub.add_parser("bench", help="per-step wall time with N server-driven vehicles vs "
                                     "SUMO's own IDM, in one run")
    _server_args(b, DROP_IN_MODEL)
    b.add_argument("--vehicles", default="100,1000,5000",
                   help="the straight road's sizes, comma-separated (default %(default)s)")
    b.add_argument("--steps", type=int, default=200,
                   help="timed steps per size on the straight road (default %(default)s)")
    b.add_argument("--config", help="a user's scenario (.sumocfg) instead of the straight road: "
                                    "the sumo program alone, SUMO stepping alone in Python (and "
                                    "with the reads --sumo-only needs), scenario --sumo-only "
                                    "and the server driving, one run each (see --repeat)")
    b.add_argument("--end", type=float, help="with --config: simulated seconds (default: the "
                                             "config's end)")
    b.add_argument("--vtypes", help="with --config: the driven vTypes (default: the marked "
                                    "ones; every vType where none is marked)")
    b.add_argument("--seed", type=int, default=42,
                   help="with --config: SUMO's seed, the same in every run (default %(default)s)")
    b.add_argument("--repeat", type=int, default=1, metavar="N",
                   help="with --config: N rounds of the five runs, each run's round of median "
                        "wall time reported (a shared machine's slow phases fall on every run "
                        "alike)")
    b.add_argument("--out", type=Path, help="folder for bench.json")
    b.set_defaults(func=cmd_bench)

    st = sub.add_parser("stubs", help="(re)generate the gRPC stubs from proto/")
    st.add_argument("--force", action="store_true")
    st.set_defaults(func=cmd_stubs)
    return p


def main(argv=None) -> int:
    a = parser().parse_args(argv)
    try:
        return a.func(a)
    except BridgeError as e:
        kind = type(e).__name__
        print(f"platoon_bridge: error ({kind}): {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print("platoon_bridge: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

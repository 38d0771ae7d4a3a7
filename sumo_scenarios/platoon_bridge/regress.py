"""``regress``: replay a platoon set and compare its metrics with a committed baseline.

Baseline file (JSON)::

    {"split": "i80-lane2", "model": "int-lstm", "windows": 49,
     "checks": {"mae_m": {"value": 3.1, "abs_tol": 0.05, "rel_tol": 0.02}, ...}}

A check's key is a path into metrics.json (``sumo_idm.mae_m``). A metric *regresses* when it
exceeds ``value + max(abs_tol, rel_tol·|value|)`` (all checked metrics are errors: lower is
better); one that falls below ``value - tolerance`` passes and is reported as an improvement to
record in the baseline. The run also fails when the replay was incomplete (server lost), the
number of windows differs, or the model name differs from the baseline's.
"""

from __future__ import annotations

import json
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

from .errors import UsageError
from .output import write_atomically


def load_baseline(path: Path) -> dict:
    try:
        b = json.loads(Path(path).read_text())
    except (OSError, ValueError) as e:
        raise UsageError(f"baseline {path}: {e}") from None
    if not isinstance(b.get("checks"), dict) or not b["checks"]:
        raise UsageError(f"baseline {path}: no `checks`")
    return b


def _get(m: dict, key: str):
    cur = m
    for part in key.split("."):
        if not isinstance(cur, dict) or part not in cur:
            return None
        cur = cur[part]
    return cur


def compare(m: dict, baseline: dict) -> dict:
    rows = []
    for key, c in baseline["checks"].items():
        base = float(c["value"])
        tol = max(float(c.get("abs_tol", 0.0)), float(c.get("rel_tol", 0.0)) * abs(base))
        got = _get(m, key)
        if got is None:
            rows.append({"metric": key, "baseline": base, "value": None, "tolerance": tol,
                         "status": "missing", "passed": False})
            continue
        got = float(got)
        if got > base + tol:
            status, ok = "REGRESSED", False
        elif got < base - tol:
            status, ok = "improved", True
        else:
            status, ok = "ok", True
        rows.append({"metric": key, "baseline": base, "value": got, "delta": got - base,
                     "tolerance": tol, "status": status, "passed": ok})
    problems = []
    if not m.get("complete", False):
        problems.append("the replay is incomplete (server lost mid-run)")
    if "windows" in baseline and m.get("windows") != baseline["windows"]:
        problems.append(f"windows: {m.get('windows')} replayed, baseline has {baseline['windows']}")
    if "model" in baseline and m.get("model") != baseline["model"]:
        problems.append(f"model: served `{m.get('model')}`, baseline is for `{baseline['model']}`")
    return {"model": m.get("model"), "model_content_hash": m.get("model_content_hash"),
            "split": m.get("split"), "windows": m.get("windows"), "rows": rows,
            "problems": problems,
            "passed": all(r["passed"] for r in rows) and not problems}


def print_table(rep: dict) -> None:
    print(f"regress: model {rep['model']} on {rep['split']} ({rep['windows']} windows)")
    print(f"{'metric':<24} {'baseline':>10} {'value':>10} {'delta':>9} {'tol':>8}  status")
    for r in rep["rows"]:
        v = "-" if r["value"] is None else f"{r['value']:.4f}"
        d = "-" if r["value"] is None else f"{r['delta']:+.4f}"
        print(f"{r['metric']:<24} {r['baseline']:>10.4f} {v:>10} {d:>9} {r['tolerance']:>8.4f}  {r['status']}")
    for p in rep["problems"]:
        print(f"problem: {p}")
    print("PASSED" if rep["passed"] else "FAILED: regression against the baseline")


def junit(rep: dict) -> str:
    cases = []
    for r in rep["rows"]:
        name = quoteattr(r["metric"])
        if r["passed"]:
            cases.append(f'    <testcase classname="platoon.regress" name={name}/>')
        else:
            msg = (f"{r['metric']} = {r['value']} exceeds baseline {r['baseline']} + "
                   f"tolerance {r['tolerance']}" if r["value"] is not None else "metric missing")
            cases.append(f'    <testcase classname="platoon.regress" name={name}>\n'
                         f'      <failure message={quoteattr(msg)}>{escape(msg)}</failure>\n'
                         f'    </testcase>')
    for i, p in enumerate(rep["problems"]):
        cases.append(f'    <testcase classname="platoon.regress" name="run-{i}">\n'
                     f'      <failure message={quoteattr(p)}>{escape(p)}</failure>\n    </testcase>')
    fails = sum(not r["passed"] for r in rep["rows"]) + len(rep["problems"])
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            f'<testsuites>\n  <testsuite name="platoon-regress" tests="{len(cases)}" '
            f'failures="{fails}" errors="0">\n' + "\n".join(cases) + "\n  </testsuite>\n</testsuites>\n")


def markdown(rep: dict) -> str:
    lines = [f"# Replay regression: {'passed' if rep['passed'] else 'FAILED'}", "",
             f"Model `{rep['model']}` (`{rep['model_content_hash']}`) on `{rep['split']}`, "
             f"{rep['windows']} windows, replayed in SUMO.", "",
             "| metric | baseline | value | delta | tolerance | status |",
             "|---|---:|---:|---:|---:|---|"]
    for r in rep["rows"]:
        v = "–" if r["value"] is None else f"{r['value']:.4f}"
        d = "–" if r["value"] is None else f"{r['delta']:+.4f}"
        lines.append(f"| `{r['metric']}` | {r['baseline']:.4f} | {v} | {d} | {r['tolerance']:.4f} | {r['status']} |")
    if rep["problems"]:
        lines += ["", "Problems:", ""] + [f"- {p}" for p in rep["problems"]]
    return "\n".join(lines) + "\n"


def write_reports(rep: dict, out: Path, junit_path: Path | None, report_path: Path | None) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_atomically(junit_path or out / "regress.junit.xml", lambda f: f.write(junit(rep)))
    write_atomically(report_path or out / "regress.md", lambda f: f.write(markdown(rep)))
    write_atomically(out / "regress.json", lambda f: f.write(json.dumps(rep, indent=2) + "\n"))

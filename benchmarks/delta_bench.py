"""Speed on the Delta (problems/delta_line.toml, robots/models/delta.xml), in one run.

Targets: ``crossing check delta_line`` <= 1 s; a warm polynomial plan <= 50 ms; a warm
fixed-path NLP <= 300 ms; a warm free-path NLP <= 5 s. ``rows()`` measures each:

- check: a fresh Python process imports ``crossing``, numpy and Pinocchio, then runs the
  ``check`` verb once (reading the MJCF, assembling, the mobility and idle-motion
  analysis, the crossing analysis and its sensitivities); the row gives that call's wall
  and CPU time, and beside it the wall time of the whole command (``python -m crossing
  check``: interpreter start-up and imports included);
- plans: medians of :data:`REPEATS` warm ``crossing.plan`` calls in the same process
  (process CPU time; wall time beside it, which waiting on a shared machine inflates).

A plan that fails or raises is a row with its message and ``met = False``, never an
error of the suite. Nothing here is asserted by the tests (speed lives in benchmarks).
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from benchmarks.section import Section

PROBLEM = "delta_line"
REPEATS = 5
ROOT = Path(__file__).resolve().parents[1]

PLANS = (
    ("warm polynomial plan", "polynomial", [], 0.050),
    ("warm fixed-path NLP", "nlp", ["nlp.path=fixed"], 0.300),
    ("warm free-path NLP", "nlp", ["nlp.path=free"], 5.0),
)
"""(label, method, overrides, target [s])."""

CHECK_TARGET = 1.0
"""[s] for the check verb."""

_CHECK_SCRIPT = """
import contextlib, io, json, sys, time
import numpy, pinocchio, crossing, crossing.cli
t0, c0 = time.perf_counter(), time.process_time()
with contextlib.redirect_stdout(io.StringIO()):
    code = crossing.cli.main(["check", sys.argv[1]])
print(json.dumps({"code": code, "wall": time.perf_counter() - t0,
                  "cpu": time.process_time() - c0}))
"""


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


def _check_row() -> dict:
    """The check verb in a fresh process: the call, then the whole command."""
    out = subprocess.run(
        [sys.executable, "-c", _CHECK_SCRIPT, PROBLEM],
        capture_output=True,
        text=True,
        env=_env(),
        cwd=ROOT,
        timeout=300,
    )
    t0 = time.perf_counter()
    whole = subprocess.run(
        [sys.executable, "-m", "crossing", "check", PROBLEM],
        capture_output=True,
        text=True,
        env=_env(),
        cwd=ROOT,
        timeout=300,
    )
    whole_wall = time.perf_counter() - t0
    row = {"target": f"check {PROBLEM} (first call in a fresh process)", "limit": CHECK_TARGET}
    try:
        m = json.loads(out.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        return row | {"met": False, "message": (out.stderr.strip().splitlines() or ["?"])[-1]}
    row.update(
        measured=round(m["cpu"], 3),
        measured_wall=round(m["wall"], 3),
        command_wall=round(whole_wall, 3),
        exit_code=m["code"],
        met=bool(m["code"] == 0 and m["cpu"] <= CHECK_TARGET),
    )
    if whole.returncode != 0:
        row["message"] = (whole.stderr.strip().splitlines() or ["?"])[-1]
    return row


def _plan_row(label: str, method: str, overrides: list[str], limit: float) -> dict:
    import crossing
    from crossing.errors import CrossingError

    row = {"target": f"{label} {PROBLEM} {method} {' '.join(overrides)}".rstrip(), "limit": limit}
    p = crossing.load_problem(PROBLEM, overrides)
    try:
        sol = crossing.plan(p, method)  # warm (and the solver built)
    except CrossingError as e:
        return row | {"met": False, "message": str(e)}
    if not sol.found:
        return row | {"met": False, "message": sol.message}
    walls, cpus = [], []
    for _ in range(REPEATS):
        t0, c0 = time.perf_counter(), time.process_time()
        sol = crossing.plan(p, method)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    cpu, wall = statistics.median(cpus), statistics.median(walls)
    row.update(
        measured=round(cpu, 4),
        measured_wall=round(wall, 4),
        status=sol.status,
        met=bool(sol.found and sol.status == "ok" and cpu <= limit),
    )
    return row


def rows() -> list[dict]:
    """One row per Delta speed target, measured now."""
    return [_check_row()] + [_plan_row(*args) for args in PLANS]


def _load() -> str:
    try:
        return f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    except OSError:  # pragma: no cover - platform without getloadavg
        return "load average unknown"


def run(quick: bool) -> dict:
    """The rows (the same in a quick run: four measurements) and the machine load."""
    return {"rows": rows(), "load": _load()}


def _state(r: dict) -> str:
    if "measured" not in r:
        return "not measured: " + r.get("message", "?")
    if r["met"]:
        return "met"
    return f"not met: {r['measured'] / r['limit']:.2f}x the target"


def report(data: dict) -> list[str]:
    """Markdown: the table of targets."""
    lines = [
        f"The Delta of `{PROBLEM}` (24 joint velocities, ball joints, six idle rod spins). "
        "Check: the verb's first call in a fresh process (its CPU seconds; wall beside it; "
        "the whole command's wall, start-up and imports included, in the last column). "
        f"Plans: medians of {REPEATS} warm calls, CPU seconds (wall beside). "
        f"Measured with {data.get('load', 'load unknown')}.",
        "",
        "| target | measured [s CPU] | wall [s] | command wall [s] | target [s] | met |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for r in data["rows"]:
        cells = [
            r["target"],
            r.get("measured", "-"),
            r.get("measured_wall", "-"),
            r.get("command_wall", "-"),
            f"<= {r['limit']:g}",
            _state(r).replace("|", "/"),
        ]
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    return lines


def readme(data: dict) -> list[str]:
    """README bullets: one per target."""
    out = []
    for r in data["rows"]:
        got = f"{r['measured']:g} s CPU" if "measured" in r else "not measured"
        out.append(f"- Delta, {r['target']}: {got} (target <= {r['limit']:g} s, {_state(r)})")
    return out


def section() -> Section:
    """The report section of the Delta targets."""
    return Section("delta", "Speed on the Delta", run, report, readme)


if __name__ == "__main__":
    data = run(False)
    print("\n".join(report(data)))

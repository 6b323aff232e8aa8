"""Benchmark suite: thesis reproduction, method comparison, core timing ratios, NLP scaling.

The thesis table lives in :mod:`benchmarks.thesis`, the NLP solve time against the number
of nodes in :mod:`benchmarks.scaling` (``nlp_scaling.png``), the extra sections in
:mod:`benchmarks.sections`; :mod:`benchmarks.report` renders the results (``report.md``,
the block of docs/benchmarks.md) and :mod:`benchmarks.plots` draws them.

``crossing bench [--quick] [--out DIR] [--readme]`` writes ``DIR/report.md``,
``DIR/results.json`` (every figure of the report) and plots; ``--readme`` replaces the
block between the ``bench:start``/``bench:end`` markers of docs/benchmarks.md with the headline
numbers (never typed by hand). Timings are ratios to one Pinocchio RNEA call measured
in the same run, so they compare across machines.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np

import crossing
from benchmarks.plots import plot
from benchmarks.report import README_END, README_START, readme_block, report
from benchmarks.section import Section
from crossing import files
from crossing.errors import CrossingError


def _cpu_s() -> float:
    """CPU seconds so far of this process and of its children that have ended [s]."""
    import resource

    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


class Progress:
    """A one-line text progress bar on stderr."""

    def __init__(self, total: int) -> None:
        self.total, self.done = total, 0
        self.last, self.last_cpu = time.perf_counter(), _cpu_s()
        self.times: dict[str, float] = {}
        """Wall seconds of each step [s], by label (results.json ``step_s``)."""
        self.cpu: dict[str, float] = {}
        """CPU seconds of each step [s] (this process and its finished children, every
        thread: what the step costs on an idle machine), by label (``step_cpu_s``)."""

    def step(self, label: str) -> None:
        now, cpu = time.perf_counter(), _cpu_s()
        self.times[label] = self.times.get(label, 0.0) + now - self.last
        self.cpu[label] = self.cpu.get(label, 0.0) + cpu - self.last_cpu
        self.last, self.last_cpu = now, cpu
        self.done += 1
        n = 30 * self.done // self.total
        sys.stderr.write(f"\r[{'#' * n}{'.' * (30 - n)}] {self.done}/{self.total} {label:<40}")
        sys.stderr.flush()
        if self.done == self.total:
            sys.stderr.write("\n")


def _median_time(fn, repeats: int) -> float:
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def thesis_five_bar() -> list[dict]:
    """Five-bar rows of the thesis table (see :mod:`benchmarks.thesis`)."""
    from benchmarks import thesis

    return thesis.thesis_five_bar()


def thesis_paminsa() -> list[dict]:
    """PAMINSA rows of the thesis table (empty if the model or problem is missing)."""
    from robots import REGISTRY

    if "paminsa" not in REGISTRY or "paminsa_thesis" not in _problems():
        return []
    from benchmarks import thesis

    return thesis.thesis_paminsa()


def _startup_section() -> Section:
    from benchmarks import startup

    return Section("startup", "Start-up and plot cost", startup.run, startup.report, startup.readme)


def _extra_sections() -> list[Section]:
    from benchmarks import cycle_bench, delta_bench, map_bench, sections

    return [
        _startup_section(),
        *sections.all_sections(),
        map_bench.section(),
        cycle_bench.section(),
        delta_bench.section(),
    ]


EXTRA_SECTIONS: list[Section] = _extra_sections()
"""Extra sections (start-up, plan speed, TOPP, design, sweep, free path; see
:mod:`benchmarks.sections`): append a :class:`Section` here."""


QUICK_FREE_PATH = ("five_bar_thesis",)
"""Problems with free-path rows in a quick run (the 3-RRR's free min-time NLP alone
takes ~16 s on this machine)."""

FREE_PATH_MAX_NV = 10
"""Trees benchmarked with nlp.path = free (the PAMINSA's 31-joint free-path NLP does not
converge in reasonable time yet)."""


def _problems() -> list[str]:
    """The one-segment problems benchmarked per problem (method rows, core timings).

    A task problem (``[[task.waypoints]]``) is left out: its one-segment path is a thesis
    problem's (benchmarked under that name) and its cycle has its own section
    (:mod:`benchmarks.cycle_bench`).
    """
    from problems import REGISTRY

    return sorted(n for n in REGISTRY if crossing.load_problem(n).data["task"]["waypoints"] is None)


def _nlp_available() -> bool:
    try:
        import crossing.nlp  # noqa: F401
    except Exception:  # noqa: BLE001 - the NLP planner is optional in the suite
        return False
    return True


def _nlp_variants(quick: bool) -> list[tuple[str, list[str]]]:
    if not _nlp_available():
        return []
    v = [("nlp effort", ["nlp.objective=effort"]), ("nlp peak", ["nlp.objective=peak"])]
    return v


def _method_row(label: str, sol, mech, solve_s: float) -> dict:
    """One comparison row, re-verified with numeric Pinocchio."""
    from crossing.verify import verify_trajectory

    row = {"method": label, "status": sol.status, "found": sol.found, "solve_s": solve_s}
    if not (sol.found and sol.trajectory is not None):
        row["message"] = sol.message
        return row
    tr = sol.trajectory
    v = verify_trajectory(mech, tr)
    row.update(
        actuators=list(tr.actuator_names),
        effort_units=list(tr.effort_units),
        peak=tr.peak_effort.tolist(),
        rms=np.sqrt(np.mean(tr.tau**2, axis=0)).tolist(),
        duration=float(tr.t[-1]),
        crossing_speed=(
            sol.extra["crossing_speed"]  # free path: the chord rate (its law is t/tf)
            if "crossing_speed" in sol.extra
            else float(sol.law(sol.crossing_time, 1))
            if sol.crossing_time is not None and sol.law is not None
            else None
        ),
        max_path_deviation=sol.extra.get("max_path_deviation"),
        effort_rel_error=v.effort_rel_error,
        crossing_residual=v.crossing_residual,
    )
    return row


def compare_methods(problem_name: str, quick: bool, progress: Progress | None) -> list[dict]:
    """Peak / RMS effort, time, crossing speed, solve time, re-verified violation."""

    base = crossing.load_problem(problem_name)
    mech = crossing.build_mechanism(base)
    variants = [("quintic", "quintic", []), ("polynomial", "polynomial", [])]
    variants.append(("piecewise", "piecewise", []))
    variants += [(label, "nlp", over) for label, over in _nlp_variants(quick)]
    rows = []
    ref_peak, ref_label = None, None
    for label, method, over in variants:
        prob = base.with_overrides(over) if over else base
        t0 = time.perf_counter()
        try:
            sol = crossing.plan(prob, method)
        except CrossingError as e:
            rows.append({"method": label, "status": "error", "message": str(e)})
            if progress:
                progress.step(f"{problem_name}: {label}")
            continue
        row = _method_row(label, sol, mech, time.perf_counter() - t0)
        if label in ("polynomial", "piecewise") and sol.found and ref_peak is None:
            # one number when the actuators share a unit (the convention for the
            # five-bar), one per actuator when they mix N and N m (the PAMINSA)
            pk = sol.trajectory.peak_effort
            same_unit = len(set(mech.effort_units)) == 1
            ref_peak = (
                f"{np.max(pk):.6g}" if same_unit else "[" + ",".join(f"{v:.6g}" for v in pk) + "]"
            )
            ref_label = label
        rows.append(row)
        if progress:
            progress.step(f"{problem_name}: {label}")
    if not _nlp_variants(quick):
        return rows
    free_ok = mech.nv <= FREE_PATH_MAX_NV
    timed = [("nlp time", [], True), ("nlp free effort", ["nlp.path=free"], False)]
    timed.append(("nlp free time", ["nlp.path=free"], True))
    for label, over, needs_peak in timed:
        skip = None
        if needs_peak and ref_peak is None:
            skip = "no reference peak: neither the polynomial nor the piecewise law gave one"
        elif "nlp.path=free" in over and quick and problem_name not in QUICK_FREE_PATH:
            skip = "free path: quick run (benchmarked on " + ", ".join(QUICK_FREE_PATH) + ")"
        elif "nlp.path=free" in over and not free_ok:
            skip = (
                f"free path not benchmarked on a {mech.nv}-joint tree: at 8 intervals it "
                "takes ~30 s and its optimum breaks a fold limit between nodes"
            )
        if skip:
            rows.append({"method": label, "status": "skipped", "message": skip})
            if progress:
                progress.step(f"{problem_name}: {label} skipped")
            continue
        extra = over + (["nlp.objective=time", f"limits.effort={ref_peak}"] if needs_peak else [])
        prob = base.with_overrides(extra)
        t0 = time.perf_counter()
        try:
            sol = crossing.plan(prob, "nlp")
            row = _method_row(label, sol, mech, time.perf_counter() - t0)
        except CrossingError as e:
            row = {"method": label, "status": "error", "message": str(e)}
        if needs_peak:
            row["effort_limit"] = f"{ref_peak} (peak of the {ref_label} law)"
        rows.append(row)
        if progress:
            progress.step(f"{problem_name}: {label}")
    return rows


def _timings_for(name: str, repeats: int) -> dict[str, float]:
    from crossing.analysis import analyse_crossing
    from crossing.dynamics import crossing_residual, efforts, efforts_limit
    from crossing.kinematics import motion_state, solve_pose
    from crossing.path import LinePath
    from crossing.singularity import type2_indicator

    prob = crossing.load_problem(name)
    mech = crossing.build_mechanism(prob)
    x = 0.7 * np.asarray(prob.path_start) + 0.3 * np.asarray(prob.path_end)
    xd = 0.1 * (np.asarray(prob.path_end) - np.asarray(prob.path_start))
    st = motion_state(mech, x, xd, xd)
    q0 = st.q + 1e-3
    path = LinePath(np.asarray(prob.path_start), np.asarray(prob.path_end))
    ana = analyse_crossing(mech, path, prob.crossing_speed)
    sd, sdd = ana.s_d, ana.s_dd

    def state_at(t: float):
        s = ana.s_star + sd * t + 0.5 * sdd * t * t
        xs, xds, xdds = path.motion(s, sd + sdd * t, sdd)
        return motion_state(mech, xs, xds, xdds, ana.kin.q, check_workspace=False)

    rnea = _median_time(lambda: mech.rnea(st.q, st.qd, st.qdd), repeats * 10)
    ops = {
        "IK from a nearby guess": (lambda: solve_pose(mech, x, q0), repeats),
        "closure Jacobian": (lambda: mech.evaluate(st.q), repeats * 5),
        "Type 2 indicator": (lambda: type2_indicator(mech, st.kin), repeats * 5),
        "crossing residual": (lambda: crossing_residual(mech, st.kin, st.qd, st.qdd), repeats),
        "efforts from a solved state": (lambda: efforts(mech, st), repeats * 5),
        "efforts per sample": (
            lambda: efforts(mech, motion_state(mech, x, xd, xd, st.q)),
            repeats,
        ),
        "finite effort limit at the crossing": (
            lambda: efforts_limit(mech, state_at, 0.0),
            repeats,
        ),
    }
    out = {f"{name}: RNEA [us]": rnea * 1e6}
    for label, (fn, n) in ops.items():
        out[f"{name}: {label} / RNEA"] = _median_time(fn, n) / rnea
    return out


def core_timings(repeats: int) -> dict[str, float]:
    """Median time of core operations as ratios to one Pinocchio RNEA call."""
    out: dict[str, float] = {}
    for name in _problems():
        out.update(_timings_for(name, repeats))
    return out


def run(quick: bool, out: Path, update_readme: bool = False) -> dict:
    """Run the suite; write report.md, results.json and plots into ``out``."""
    from benchmarks import scaling

    out.mkdir(parents=True, exist_ok=True)
    names = _problems()
    n_nlp = len(_nlp_variants(quick))
    per_problem = 3 + n_nlp + (3 if n_nlp else 0)
    paminsa = "paminsa_thesis" in names
    nodes = scaling.nodes_for(quick) if _nlp_available() and scaling.PROBLEM in names else ()
    total = (
        1
        + (3 if paminsa else 0)
        + per_problem * len(names)
        + 1
        + len(nodes)
        + (1 if n_nlp else 0)
        + len(EXTRA_SECTIONS)
        + 1
    )
    prog = Progress(total)
    t_start = time.perf_counter()
    results: dict = {"when": time.strftime("%Y-%m-%d %H:%M"), "quick": quick}
    results["thesis"] = thesis_five_bar()
    prog.step("thesis five-bar")
    if paminsa:
        from benchmarks import thesis

        for label, fn in (
            ("thesis PAMINSA 5.48, 5.56-5.57", thesis.paminsa_crossing_rows),
            ("thesis PAMINSA laws 5.58-5.63", thesis.paminsa_law_rows),
            ("thesis PAMINSA table 6.3", thesis.paminsa_statics_rows),
        ):
            results["thesis"] += fn()
            prog.step(label)
    results["methods"] = {n: compare_methods(n, quick, prog) for n in names}
    results["timings"] = core_timings(5 if quick else 30)
    prog.step("core timings")
    results["nlp_scaling"] = scaling.run(nodes, scaling.repeats_for(quick), prog) if nodes else None
    results["nlp"] = None
    if n_nlp:
        from benchmarks import nlp_bench

        results["nlp"] = nlp_bench.run(quick)
        prog.step("NLP objectives")
    results["sections"] = {}
    for sec in EXTRA_SECTIONS:
        if quick and sec.full_only:
            results["sections"][sec.key] = {"skipped": f"full run only: {sec.full_only}"}
            prog.step(f"{sec.title} (full run only)")
            continue
        try:
            results["sections"][sec.key] = sec.run(quick)
        except Exception as e:  # noqa: BLE001 - one section's failure is reported, not fatal
            results["sections"][sec.key] = {"error": f"{type(e).__name__}: {e}"}
        data = results["sections"][sec.key]
        if sec.thesis_rows and "error" not in data:
            results["thesis"] += data.get("rows") or []
        prog.step(sec.title)
    prog.done = prog.total - 1  # the count above is exact; never end short of the bar
    prog.step("report")
    results["plots"] = plot(results, out)
    results["elapsed_s"] = time.perf_counter() - t_start
    results["step_s"] = dict(prog.times)
    results["step_cpu_s"] = dict(prog.cpu)
    results["cpu_s"] = _cpu_s()
    results["load_end"] = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    results["cores"] = os.cpu_count()
    outputs = {
        out / "results.json": json.dumps(results, indent=1, default=str),
        out / "report.md": report(results, EXTRA_SECTIONS),
    }
    if update_readme:
        readme = Path(__file__).resolve().parent.parent / "docs" / "benchmarks.md"
        text = readme.read_text()
        if README_START in text and README_END in text:
            a = text.index(README_START)
            b = text.index(README_END) + len(README_END)
            outputs[readme] = text[:a] + readme_block(results, EXTRA_SECTIONS) + text[b:]
    files.write_outputs(outputs)  # together or not at all, never a partial file
    return results


def cli_run(quick: bool = False, out: str | os.PathLike = "bench-out", readme: bool = False) -> int:
    """Entry point of ``crossing bench``: run the suite, write into ``out``; exit code 0.

    Args:
        quick: the short run (fewer problems' variants, fewer repeats).
        out: output folder (created if missing).
        readme: also rewrite the benchmark block of docs/benchmarks.md (the README's
            headline table links to it).
    """
    if not str(out).strip():
        raise CrossingError("empty bench output folder; give a folder name", path=str(out))
    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise CrossingError(f"bench output {folder} exists and is not a folder", path=str(folder))
    run(bool(quick), folder, bool(readme))
    print(f"wrote {folder / 'report.md'}, {folder / 'results.json'}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(cli_run(quick="--quick" in sys.argv, out=os.getcwd()))

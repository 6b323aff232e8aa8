"""Benchmark suite: thesis reproduction, method comparison, core timing ratios.

``crossing bench [--quick] [--out DIR] [--readme]`` writes ``DIR/report.md``,
``DIR/results.json`` (every figure of the report) and plots; ``--readme`` replaces the
block between the ``bench:start``/``bench:end`` markers of README.md with the headline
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
from crossing.errors import CrossingError


class Progress:
    """A one-line text progress bar on stderr."""

    def __init__(self, total: int) -> None:
        self.total, self.done = total, 0

    def step(self, label: str) -> None:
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


def _row(quantity, thesis, ours, note=""):
    rel = None
    if thesis not in (None, 0) and ours is not None:
        rel = abs(ours - thesis) / abs(thesis)
    return {"quantity": quantity, "thesis": thesis, "ours": ours, "rel_diff": rel, "note": note}


def thesis_five_bar() -> list[dict]:
    """Five-bar numbers of thesis 5.3.1 beside ours."""
    from crossing.analysis import analyse_crossing
    from crossing.dynamics import crossing_form
    from crossing.kinematics import solve_pose
    from crossing.path import LinePath
    from crossing.timing import eighth_order_crossing_law, rest_to_rest_quintic

    prob = crossing.load_problem("five_bar_thesis")
    mech = crossing.build_mechanism(prob)
    rows = []
    kin = solve_pose(mech, np.array([0.0, np.sqrt(0.06)]))
    f = crossing_form(mech, kin)
    from crossing.singularity import uncontrollable_motion

    ts = uncontrollable_motion(mech, kin).t_s
    rows.append(_row("5.26 t_s y-component at Cs", 1.0, float(ts[1]), "t_s = (0, 1) at Cs"))
    rows.append(
        _row(
            "5.28 ratio x_d^2 / y_d^2 coefficients",
            248 / -48,
            float(f.quadratic[0, 0] / f.quadratic[1, 1]),
            "same up to one scale factor",
        )
    )
    path = LinePath(np.asarray(prob.path_start), np.asarray(prob.path_end))
    ana = analyse_crossing(mech, path, 1.0)
    rows.append(
        _row(
            "5.31 s(ts) (crossing path parameter)",
            0.5,
            ana.s_star,
            "Cs printed as (0, 0.245); the singular point is (0, sqrt(0.06))",
        )
    )
    ys = np.sqrt(0.06)
    exact = analyse_crossing(
        mech, LinePath(np.array([0.1, ys + 0.1]), np.array([-0.1, ys - 0.1])), 1.0
    )
    rows.append(
        _row(
            "5.37 s_dd(ts) for s_d = 1 [1/s^2]",
            -0.2521,
            exact.s_dd,
            "thesis value implied by its eq. 5.38 (least squares); ours from the condition",
        )
    )
    law = eighth_order_crossing_law(0, 1, 2, 0, 0.5, 1, 1, exact.s_dd)
    printed = [-0.25851, 3.84228, -5.72792, 3.58909, -1.07101, 0.12606]
    ours = law.monomial_coefficients()[3:9]
    for k, (p, o) in enumerate(zip(printed, ours, strict=True), start=3):
        rows.append(_row(f"5.38 coefficient of t^{k}", p, float(o), "built with s_dd = -0.2521"))
    q = rest_to_rest_quintic(0, 2).monomial_coefficients()[3:6]
    for k, (p, o) in enumerate(zip([1.25, -0.9375, 0.1875], q, strict=True), start=3):
        rows.append(_row(f"5.39 coefficient of t^{k}", p, float(o), ""))
    return rows


def thesis_paminsa() -> list[dict]:
    """PAMINSA numbers of thesis 3.12, 5.48, 5.56-5.63 beside ours (if the model exists)."""
    from robots import REGISTRY

    if "paminsa" not in REGISTRY or "paminsa_thesis" not in _problems():
        return []
    from crossing.analysis import analyse_crossing
    from crossing.path import LinePath

    prob = crossing.load_problem("paminsa_thesis")
    mech = crossing.build_mechanism(prob)
    path = LinePath(np.asarray(prob.path_start), np.asarray(prob.path_end))
    ana = analyse_crossing(mech, path, prob.crossing_speed)
    rows = [
        _row(
            "3.12 singular circle radius at phi = 0 [m]",
            0.25,
            float(np.hypot(ana.point[0], ana.point[1])),
            "",
        ),
        _row(
            "5.48 constant term",
            0.06827,
            float(ana.form.constant / _scale_548(ana)),
            "scaled so the x_dd coefficient is 0.06441; thesis leg masses differ (see tests)",
        ),
    ]
    dx = path.tangent(ana.s_star)[0]
    rows.append(
        _row(
            "5.57 x_dd(ts) for x_d = 0.05 [m/s^2]",
            -1.32583,
            float(ana.s_dd * dx),
            "computed from the model; ~2.87 kg of counterweight reproduces the thesis",
        )
    )
    return rows


def _scale_548(ana) -> float:
    lin = ana.form.linear[0]
    return lin / 0.06441 if lin != 0 else 1.0


def _problems() -> list[str]:
    from problems import REGISTRY

    return sorted(REGISTRY)


def _nlp_variants(quick: bool) -> list[tuple[str, list[str]]]:
    try:
        import crossing.nlp  # noqa: F401
    except Exception:  # noqa: BLE001 - the NLP planner is optional in the suite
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
        peak=tr.peak_effort.tolist(),
        rms=np.sqrt(np.mean(tr.tau**2, axis=0)).tolist(),
        duration=float(tr.t[-1]),
        crossing_speed=(
            float(sol.law(sol.crossing_time, 1))
            if sol.crossing_time is not None and sol.law is not None
            else None
        ),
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
    ref_peak = None
    for label, method, over in variants:
        prob = base.with_overrides(over) if over else base
        t0 = time.perf_counter()
        try:
            sol = crossing.plan(prob, method)
        except CrossingError as e:
            rows.append({"method": label, "status": "error", "message": str(e)})
            continue
        row = _method_row(label, sol, mech, time.perf_counter() - t0)
        if label == "polynomial" and sol.found:
            ref_peak = float(np.max(sol.trajectory.peak_effort))
        rows.append(row)
        if progress:
            progress.step(f"{problem_name}: {label}")
    if ref_peak is not None and _nlp_variants(quick):
        prob = base.with_overrides(["nlp.objective=time", f"limits.effort={ref_peak}"])
        t0 = time.perf_counter()
        try:
            sol = crossing.plan(prob, "nlp")
            row = _method_row("nlp time", sol, mech, time.perf_counter() - t0)
        except CrossingError as e:
            row = {"method": "nlp time", "status": "error", "message": str(e)}
        rows.append(row)
        if progress:
            progress.step(f"{problem_name}: nlp time")
    return rows


def _timings_for(name: str, repeats: int) -> dict[str, float]:
    from crossing.dynamics import crossing_residual, efforts
    from crossing.kinematics import motion_state, solve_pose

    prob = crossing.load_problem(name)
    mech = crossing.build_mechanism(prob)
    x = 0.7 * np.asarray(prob.path_start) + 0.3 * np.asarray(prob.path_end)
    xd = 0.1 * (np.asarray(prob.path_end) - np.asarray(prob.path_start))
    st = motion_state(mech, x, xd, xd)
    q0 = st.q + 1e-3
    rnea = _median_time(lambda: mech.rnea(st.q, st.qd, st.qdd), repeats * 10)
    ops = {
        "IK from a nearby guess": (lambda: solve_pose(mech, x, q0), repeats),
        "closure Jacobian": (lambda: mech.evaluate(st.q), repeats * 5),
        "crossing residual": (lambda: crossing_residual(mech, st.kin, st.qd, st.qdd), repeats),
        "efforts per sample": (
            lambda: efforts(mech, motion_state(mech, x, xd, xd, st.q)),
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


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, list):
        return ", ".join(f"{x:.4g}" for x in v)
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _report(results: dict) -> str:
    lines = ["# crossing benchmark report", ""]
    lines.append(f"Run {results['when']} ({'quick' if results['quick'] else 'full'}).")
    lines += ["", "## Thesis reproduction", ""]
    lines.append("| quantity | thesis | ours | rel. diff | note |")
    lines.append("| --- | --- | --- | --- | --- |")
    for r in results["thesis"]:
        rel = "-" if r["rel_diff"] is None else f"{100 * r['rel_diff']:.3g} %"
        lines.append(
            f"| {r['quantity']} | {_fmt(r['thesis'])} | {_fmt(r['ours'])} | {rel} | {r['note']} |"
        )
    lines += ["", "## Method comparison", ""]
    for name, rows in results["methods"].items():
        lines += [f"### {name}", ""]
        lines.append(
            "| method | status | peak abs(tau) | RMS tau | tf [s] | s_d(ts) | solve [s] "
            "| effort rel. err | crossing residual |"
        )
        lines.append("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
        for r in rows:
            lines.append(
                f"| {r['method']} | {r['status']} | {_fmt(r.get('peak'))} | {_fmt(r.get('rms'))} "
                f"| {_fmt(r.get('duration'))} | {_fmt(r.get('crossing_speed'))} "
                f"| {_fmt(r.get('solve_s'))} | {_fmt(r.get('effort_rel_error'))} "
                f"| {_fmt(r.get('crossing_residual'))} |"
            )
        lines.append("")
    lines += ["## Core timings (ratios to one RNEA call, same run)", ""]
    lines.append("| operation | value |")
    lines.append("| --- | --- |")
    for k, v in results["timings"].items():
        lines.append(f"| {k} | {v:.3g} |")
    if results.get("nlp"):
        lines += ["", "## NLP", "", "```", json.dumps(results["nlp"], indent=1), "```"]
    return "\n".join(lines) + "\n"


def _plot(results: dict, out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    for name, rows in results["methods"].items():
        ok = [r for r in rows if r.get("peak")]
        if not ok:
            continue
        fig, ax = plt.subplots(figsize=(7, 3.5))
        labels = [r["method"] for r in ok]
        peaks = [max(r["peak"]) for r in ok]
        ax.bar(labels, peaks, color="#4a7ab5")
        ax.set_yscale("log")
        ax.set_ylabel("peak |tau| (log)")
        ax.set_title(f"{name}: peak effort per method")
        fig.tight_layout()
        f = out / f"{name}_methods.png"
        fig.savefig(f, dpi=100)
        plt.close(fig)
        files.append(f.name)
    return files


README_START, README_END = "<!-- bench:start -->", "<!-- bench:end -->"


def _readme_block(results: dict) -> str:
    lines = [README_START, "", f"Generated by `crossing bench` on {results['when']}.", ""]
    for name, rows in results["methods"].items():
        for r in rows:
            if r.get("peak"):
                lines.append(
                    f"- {name}, {r['method']}: peak |tau| {_fmt(r['peak'])}, "
                    f"status {r['status']}, solve {r['solve_s']:.3g} s"
                )
    for k, v in results["timings"].items():
        lines.append(f"- {k}: {v:.3g}")
    lines += ["", README_END]
    return "\n".join(lines)


def run(quick: bool, out: Path, update_readme: bool = False) -> dict:
    """Run the suite; write report.md, results.json and plots into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    names = _problems()
    n_nlp = len(_nlp_variants(quick))
    per_problem = 3 + n_nlp + (1 if n_nlp else 0)
    total = 2 + per_problem * len(names) + 1 + (1 if not quick and n_nlp else 0) + 1
    prog = Progress(total)
    results: dict = {"when": time.strftime("%Y-%m-%d %H:%M"), "quick": quick}
    results["thesis"] = thesis_five_bar()
    prog.step("thesis five-bar")
    results["thesis"] += thesis_paminsa()
    prog.step("thesis PAMINSA")
    results["methods"] = {n: compare_methods(n, quick, prog) for n in names}
    results["timings"] = core_timings(5 if quick else 30)
    prog.step("core timings")
    try:
        from benchmarks import nlp_bench

        if not quick and n_nlp:
            results["nlp"] = nlp_bench.run(quick)
            prog.step("NLP scaling")
    except ImportError:
        results["nlp"] = None
    prog.done = min(prog.done, prog.total - 1)
    prog.step("report")
    results["plots"] = _plot(results, out)
    (out / "results.json").write_text(json.dumps(results, indent=1, default=str))
    (out / "report.md").write_text(_report(results))
    if update_readme:
        readme = Path(__file__).resolve().parent.parent / "README.md"
        text = readme.read_text()
        if README_START in text and README_END in text:
            a = text.index(README_START)
            b = text.index(README_END) + len(README_END)
            readme.write_text(text[:a] + _readme_block(results) + text[b:])
    return results


def cli_run(args) -> int:
    """Entry point of ``crossing bench``."""
    out = Path(args.out)
    run(bool(args.quick), out, bool(getattr(args, "readme", False)))
    print(f"wrote {out / 'report.md'}, {out / 'results.json'}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(cli_run(type("A", (), {"quick": "--quick" in sys.argv, "out": os.getcwd()})))

"""How a bench run reads: ``report.md`` and the README's bench block.

Pure functions of the results dict that :func:`benchmarks.suite.run` builds (and writes
as ``results.json``): nothing here measures anything.
"""

from __future__ import annotations

from collections.abc import Sequence

from benchmarks.section import Section


def fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, list):
        return ", ".join(f"{x:.4g}" for x in v)
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def num(v) -> str:
    """A thesis-table number: enough digits to show the printed ones."""
    if v is None:
        return "-"
    return f"{v:.10g}"


def cell(text: str) -> str:
    """Text for a markdown table cell (a bare | would split the cell)."""
    return str(text).replace("|", "\\|")


def thesis_summary(rows: list[dict]) -> dict:
    """Counts of the thesis table: agreeing, within printed rounding, explained."""
    agree = sum(1 for r in rows if r["rel_diff"] is not None and r["rel_diff"] <= 1e-9)
    rounding = sum(1 for r in rows if r.get("within_rounding") and (r["rel_diff"] or 0.0) > 1e-9)
    unpaired = sum(1 for r in rows if r["rel_diff"] is None and not r.get("within_rounding"))
    return {
        "rows": len(rows),
        "agree": agree,
        "within_rounding": rounding,
        "explained_differences": len(rows) - agree - rounding - unpaired,
        "unpaired": unpaired,
    }


def report(results: dict, sections: Sequence[Section]) -> str:
    """``report.md``: every figure of a run, a section per part of the suite."""
    lines = ["# crossing benchmark report", ""]
    lines.append(f"Run {results['when']} ({'quick' if results['quick'] else 'full'}).")
    if results.get("elapsed_s") is not None and results.get("cpu_s") is not None:
        load = results.get("load_end")
        lines.append(
            f"It took {results['elapsed_s']:.0f} s wall, {results['cpu_s']:.0f} s CPU (this "
            f"process and its children); load average {'?' if load is None else f'{load:.1f}'} "
            f"at the end on {results.get('cores') or '?'} cores. Per step: results.json "
            "`step_s` (wall), "
            "`step_cpu_s` (CPU)."
        )
    lines += ["", "## Thesis reproduction", ""]
    sm = thesis_summary(results["thesis"])
    lines.append(
        f"{sm['rows']} rows: {sm['agree']} agree to 1e-9, {sm['within_rounding']} within the "
        f"printed rounding, {sm['explained_differences']} differ (explained in the note), "
        f"{sm['unpaired']} have no thesis number or none of ours to compare (see the note). "
        "Thesis values are typed from the thesis; ours are computed in this run."
    )
    lines.append("")
    lines.append("| quantity | thesis | ours | rel. diff | note |")
    lines.append("| --- | --- | --- | --- | --- |")
    for r in results["thesis"]:
        rel = "-" if r["rel_diff"] is None else f"{100 * r['rel_diff']:.3g} %"
        lines.append(
            f"| {cell(r['quantity'])} | {num(r['thesis'])} | {num(r['ours'])} | {rel} "
            f"| {cell(r['note'])} |"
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
                f"| {r['method']} | {r['status']} | {fmt(r.get('peak'))} | {fmt(r.get('rms'))} "
                f"| {fmt(r.get('duration'))} | {fmt(r.get('crossing_speed'))} "
                f"| {fmt(r.get('solve_s'))} | {fmt(r.get('effort_rel_error'))} "
                f"| {fmt(r.get('crossing_residual'))} |"
            )
        lines.append("")
        notes = [
            f"- {r['method']}: limits.effort = {r['effort_limit']}"
            for r in rows
            if "effort_limit" in r
        ]
        notes += [
            f"- {r['method']}: {r['message']}"
            for r in rows
            if r.get("status") in ("skipped", "error") and r.get("message")
        ]
        notes += [
            f"- {r['method']}: largest distance from the line {r['max_path_deviation']:.3g} m"
            for r in rows
            if r.get("max_path_deviation") is not None
        ]
        if notes:
            lines += notes + [""]
        if any("free" in r["method"] and r.get("peak") for r in rows):
            lines += [
                "The free-path rows' s_d(ts) is the rate of the chord coordinate at the "
                "crossing; the effort objective sums tau^2 over actuators in SI units (N m "
                "and N weigh alike).",
                "",
            ]
    lines += ["## Core timings (ratios to one RNEA call, same run)", ""]
    lines.append("| operation | value |")
    lines.append("| --- | --- |")
    for k, v in results["timings"].items():
        lines.append(f"| {k} | {v:.3g} |")
    sc = results.get("nlp_scaling")
    if sc:
        lines += ["", f"## NLP solve time against nodes ({sc['problem']}, fixed path)", ""]
        k = sc.get("exponent")
        lines.append(
            f"Medians of {sc['rows'][0]['repeats']} runs per node count"
            + (f"; solve time grows like nodes^{k:.2f} over the solved rows" if k else "")
            + ". Plot: `nlp_scaling.png`."
        )
        lines += [
            "",
            "| nodes | status | variables | constraints | IPOPT solve [s] | iterations "
            "| NLP build [s] | plan() [s] | peak abs(tau) |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for r in sc["rows"]:
            lines.append(
                f"| {r['nodes']} | {', '.join(r['statuses'])}"
                + ("" if r["found"] else f" ({r['ipopt_status']})")
                + f" | {fmt(r['n_variables'])} "
                f"| {fmt(r['n_constraints'])} | {fmt(r['solve_s_median'])} "
                f"| {fmt(r['iterations_median'])} | {fmt(r['build_s_median'])} "
                f"| {fmt(r['plan_s_median'])} | {fmt(r['peak'])} |"
            )
    if results.get("plots"):
        lines += ["", "## Plots", ""] + [f"- `{f}`" for f in results["plots"]]
    if results.get("nlp"):
        lines += nlp_report(results["nlp"])
        tg = results["nlp"].get("targets") or []
        if tg:
            lines += ["", "## NLP solve-time targets (this machine)", ""]
            lines.append("| target | target [s] | IPOPT solve [s] | first build [s] | met |")
            lines.append("| --- | --- | --- | --- | --- |")
            for r in tg:
                lines.append(
                    f"| {r['target']} | {r['target_s']:g} | {fmt(r['solve_s'])} "
                    f"| {fmt(r['build_first_s'])} | {'yes' if r['met'] else 'no'} |"
                )
    for sec in sections:
        data = (results.get("sections") or {}).get(sec.key)
        if data is None:
            continue
        lines += ["", f"## {sec.title}", ""]
        if "error" in data and len(data) == 1:
            lines.append(f"Not measured: {data['error']}")
        elif "skipped" in data and len(data) == 1:
            lines.append(f"Not run: {data['skipped']}.")
        else:
            lines += list(sec.report(data))
    return "\n".join(lines) + "\n"


def nlp_report(nlp: dict) -> list[str]:
    """The NLP benchmark (benchmarks.nlp_bench) as a table, one row per robot and case."""
    lines = ["", f"## NLP objectives (medians of {nlp.get('repeats', '?')} runs)", ""]
    lines.append(
        "| problem | case | status | iterations | IPOPT solve [s] | plan() [s] | first build [s] "
        "| tf [s] | peak abs(tau) | integral tau^2 | max violation |"
    )
    lines.append("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, rob in (nlp.get("robots") or {}).items():
        if "skipped" in rob or "error" in rob:
            lines.append(
                f"| {name} | - | {cell(rob.get('skipped') or rob.get('error'))} |" + " - |" * 8
            )
            continue
        base = rob.get("baseline") or {}
        if base:
            lines.append(
                f"| {name} | baseline ({base.get('method')}) | - | - | - "
                f"| {fmt(base.get('plan_time_median'))} | - | - "
                f"| {fmt(base.get('peak_effort'))} | {fmt(base.get('effort_integral'))} | - |"
            )
        for case, r in rob.items():
            if case == "baseline":
                continue
            label = case.removeprefix("nlp_").replace("_", " ")
            if "error" in r:
                lines.append(f"| {name} | {label} | error: {cell(r['error'])} |" + " - |" * 8)
                continue
            lines.append(
                f"| {name} | {label} | {r.get('status')} | {fmt(r.get('iterations_median'))} "
                f"| {fmt(r.get('solve_time_median'))} | {fmt(r.get('plan_time_median'))} "
                f"| {fmt(r.get('build_time_first'))} | {fmt(r.get('tf'))} "
                f"| {fmt(r.get('peak_effort'))} | {fmt(r.get('effort_integral'))} "
                f"| {fmt(r.get('max_violation'))} |"
            )
    return lines


README_START, README_END = "<!-- bench:start -->", "<!-- bench:end -->"


def readme_timings(timings: dict[str, float]) -> list[str]:
    """One README line per robot: its RNEA time and the other operations in RNEA calls."""
    per: dict[str, list[str]] = {}
    for k, v in timings.items():
        name, op = k.split(": ", 1)
        if op == "RNEA [us]":
            per.setdefault(name, []).insert(0, f"one RNEA {v:.3g} us")
        else:
            per.setdefault(name, []).append(f"{op.removesuffix(' / RNEA')} {v:.3g}")
    return [f"- {name} timings in RNEA calls: {', '.join(ops)}" for name, ops in per.items()]


def _run_line(results: dict) -> str:
    """``Generated by `crossing bench --quick` on WHEN: W s wall, C s CPU, load L ...``."""
    cmd = "crossing bench --quick" if results.get("quick") else "crossing bench"
    line = f"Generated by `{cmd}` on {results['when']}"
    if results.get("elapsed_s") is None or results.get("cpu_s") is None:
        return line + "."
    load = results.get("load_end")
    load_text = "?" if load is None else f"{load:.1f}"
    return (
        f"{line}: {results['elapsed_s']:.0f} s wall, {results['cpu_s']:.0f} s CPU, load "
        f"average {load_text} at the end on {results.get('cores') or '?'} cores (figures of "
        "one run on that machine and load)."
    )


def readme_block(results: dict, sections: Sequence[Section]) -> str:
    """The README's bench block (between :data:`README_START` and :data:`README_END`)."""
    lines = [README_START, "", f"Generated by `crossing bench` on {results['when']}.", ""]
    lines[-2] = _run_line(results)
    sm = thesis_summary(results["thesis"])
    lines.append(
        f"- thesis reproduction: {sm['rows']} numbers, {sm['agree']} agree, "
        f"{sm['within_rounding']} within the printed rounding, "
        f"{sm['explained_differences']} differ with an explanation, {sm['unpaired']} without "
        "a pair to compare (report.md)"
    )
    for name, rows in results["methods"].items():
        for r in rows:
            if r.get("status") == "skipped":
                continue  # the reason is in report.md
            if r.get("peak"):
                lines.append(
                    f"- {name}, {r['method']}: peak |tau| {fmt(r['peak'])}, "
                    f"status {r['status']}, solve {r['solve_s']:.3g} s"
                )
            else:
                solve = f", after {r['solve_s']:.3g} s" if r.get("solve_s") is not None else ""
                lines.append(f"- {name}, {r['method']}: no trajectory, status {r['status']}{solve}")
    lines += readme_timings(results["timings"])
    sc = results.get("nlp_scaling")
    if sc:
        for r in sc["rows"]:
            solve = "-" if r["solve_s_median"] is None else f"{r['solve_s_median']:.3g} s"
            lines.append(
                f"- {sc['problem']} NLP, {r['nodes']} nodes: IPOPT {solve}, "
                f"{fmt(r['iterations_median'])} iterations, {', '.join(r['statuses'])}"
            )
    for sec in sections:
        data = (results.get("sections") or {}).get(sec.key)
        if sec.readme is not None and data is not None and not {"error", "skipped"} & set(data):
            lines += list(sec.readme(data))
    for r in (results.get("nlp") or {}).get("targets") or []:
        lines.append(
            f"- NLP target, {r['target']}: IPOPT {fmt(r['solve_s'])} s (target "
            f"{r['target_s']:g} s, {'met' if r['met'] else 'not met'}; first build "
            f"{fmt(r['build_first_s'])} s)"
        )
    lines += ["", README_END]
    return "\n".join(lines)

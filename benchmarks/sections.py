"""Extra sections of the bench report: plan speed, TOPP, design, sweep, free path.

Each ``*_section()`` returns a :class:`benchmarks.section.Section` built on one benchmark
module (its ``rows()`` keeps its own measurements; this module only picks the quick
inputs, adds the comparison with the issue's target and renders Markdown). Sections
whose module is missing (``benchmarks.free_bench``) report "not available", not an error.
"""

from __future__ import annotations

import cProfile
import importlib
import importlib.util
import inspect
import os
import pstats

from benchmarks.report import cell, fmt
from benchmarks.section import Section

# --------------------------------------------------------------------------- helpers


def _g(v, digits: int = 4) -> str:
    """A number to ``digits`` significant digits ("-" for none)."""
    return "-" if v is None else f"{v:.{digits}g}"


def _table(header: list[str], body: list[list]) -> list[str]:
    """A Markdown table; cells through :func:`~benchmarks.report.cell` (a bare | splits)."""
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    lines += ["| " + " | ".join(cell(fmt(c)) for c in r) + " |" for r in body]
    return lines


def _load() -> str:
    """The 1-minute load average beside the cores (the reason a ratio of walls drops)."""
    try:
        la = os.getloadavg()[0]
    except OSError:  # pragma: no cover - platform without getloadavg
        return "load average unknown"
    return f"load average {la:.1f} on {os.cpu_count()} cores"


def _profile_top(fn, n: int = 3) -> str:
    """Where ``fn()`` spends its time: the top ``n`` functions by own time, in % of it."""
    prof = cProfile.Profile()
    prof.enable()
    fn()
    prof.disable()
    st = pstats.Stats(prof)
    total = st.total_tt or 1.0
    top = sorted(st.stats.items(), key=lambda kv: kv[1][2], reverse=True)[:n]
    parts = []
    for (file, _line, func), (_, ncalls, tt, _, _) in top:
        where = func if file == "~" else f"{os.path.basename(file)}:{func}"
        parts.append(f"{where} {100 * tt / total:.0f} % ({ncalls} calls)")
    return "own time in " + ", ".join(parts)


# --------------------------------------------------------------------------- plan speed


def _sampling_call(target: str):
    """A call of ``sample_law`` as timed by the row ``target`` (``sampling NAME (METHOD)``)."""
    import numpy as np

    import crossing
    from crossing.path import LinePath
    from crossing.sampling import sample_law, sample_times

    name, method = target.split()[1], target.split("(")[1].split(")")[0]
    p = crossing.load_problem(name)
    mech = crossing.build_mechanism(p)
    sol = crossing.plan(p, method)
    path = LinePath(np.asarray(p.path_start, float), np.asarray(p.path_end, float))
    times, ts = sample_times(p.duration, p.samples, sol.crossing_time)
    return lambda: sample_law(mech, path, sol.law, times, crossing_time=ts)


def _plan_call(target: str):
    """A call of ``plan`` as timed by the row ``target`` (``warm plan NAME METHOD SETS``)."""
    import crossing

    words = target.split()
    p = crossing.load_problem(words[2], words[4:])
    crossing.plan(p, words[3])  # warm, as the row
    return lambda: crossing.plan(p, words[3])


def _why(row: dict) -> str:
    """The reason an unmet target is not met: the profile of the call it times."""
    t = row["target"]
    try:
        call = _sampling_call(t) if t.startswith("sampling") else _plan_call(t)
        return _profile_top(call)
    except Exception as e:  # noqa: BLE001 - the reason is a note, not a measurement
        return f"not profiled ({type(e).__name__}: {e})"


def run_plan_speed(quick: bool) -> dict:
    """Issue 13's planning-speed targets (:func:`benchmarks.plan_speed.rows`) with ratios."""
    from benchmarks import plan_speed

    rows = plan_speed.rows()
    for r in rows:
        r["ratio"] = r["measured"] / r["limit"]
        if not r["met"] and not r.get("informative"):
            r["reason"] = _why(r)
    return {"rows": rows}


def _target_cell(r: dict) -> str:
    if r.get("informative"):
        return "informative"
    unit = "RNEA calls" if r["unit"] == "RNEA calls" else "s"
    return f"<= {r['limit']:g} {unit}"


def report_plan_speed(data: dict) -> list[str]:
    lines = [
        "Issue 13's targets in one process: sampling in RNEA calls per sample (process CPU "
        "time of `sample_law` over the CPU time of one RNEA call of the same robot, timed "
        "beside it); warm `plan()` in process CPU seconds, wall seconds beside (medians of "
        "5 warm runs). A target not met shows the measured / target ratio and where the "
        "time goes (a profile of the same call).",
        "",
    ]
    body = []
    for r in data["rows"]:
        met = "met" if r["met"] else f"not met: {r['ratio']:.2f}x the target"
        if r.get("informative"):
            met = "-"
        body.append(
            [
                r["target"],
                r["measured"],
                r.get("measured_wall"),
                _target_cell(r),
                met,
                r.get("reason", "-"),
            ]
        )
    return lines + _table(["target", "measured", "wall [s]", "target", "met", "reason"], body)


def readme_plan_speed(data: dict) -> list[str]:
    out = []
    for r in data["rows"]:
        if r.get("informative"):  # follow_path against the analytic guess: a ratio
            out.append(
                f"- plan speed, {r['target']}: {r['measured']:g}x in CPU time "
                f"(informative: {r['unit'].split('informative: ')[-1]})"
            )
            continue
        unit = "RNEA calls" if r["unit"] == "RNEA calls" else "s CPU"
        state = "met" if r["met"] else f"not met, {r['ratio']:.2f}x"
        out.append(
            f"- plan speed, {r['target']}: {r['measured']:g} {unit} "
            f"(target <= {r['limit']:g}, {state})"
        )
    return out


def plan_speed_section() -> Section:
    return Section(
        "plan_speed",
        "Planning speed (issue 13 targets)",
        run_plan_speed,
        report_plan_speed,
        readme_plan_speed,
    )


# --------------------------------------------------------------------------- TOPP

TOPP_QUICK = {"grids": (1000, 2000)}  # ours at its default 2000 stages: what plan() uses


def run_topp(quick: bool) -> dict:
    """Time-optimal vs plain TOPP-RA (:func:`benchmarks.topp_bench.rows`)."""
    from benchmarks import topp_bench

    kw = TOPP_QUICK if quick else {}
    return {"rows": topp_bench.rows(**kw), "rtol": topp_bench.TIME_RTOL, "inputs": kw}


def report_topp(data: dict) -> list[str]:
    from benchmarks import topp_bench

    rtol = data.get("rtol", 1e-3)
    lines = [
        "The project's time-optimal plan through the crossing (`nlp.objective = time`, "
        "fixed path) against plain TOPP-RA on uniform grids skipping the pole, "
        "Richardson-extrapolated over its two finest grids. Targets: time ratio within "
        f"{100 * rtol:g} % of 1; solve ratio (ours warm / finest TOPP-RA) <= 1."
        + (" Quick run: coarser grids." if data.get("inputs") else ""),
        "",
    ]
    lines += topp_bench.report(data["rows"]).splitlines()
    lines.append("")
    for r in data["rows"]:
        tr, sr = r.get("time_ratio"), r.get("solve_ratio")
        t_ok = "met" if r.get("within_target") else "not met"
        s_ok = "-" if sr is None else ("met" if sr <= 1 else "not met")
        lines.append(
            f"- {r['problem']}: time ratio {_g(tr, 6)} ({t_ok}), solve ratio {_g(sr, 3)} ({s_ok})"
        )
    return lines


def readme_topp(data: dict) -> list[str]:
    out = []
    for r in data["rows"]:
        tr, sr = r.get("time_ratio"), r.get("solve_ratio")
        out.append(
            f"- time-optimal vs TOPP-RA, {r['problem']}: tf {_g(r.get('tf'), 6)} s vs "
            f"{_g(r.get('tf_reference'), 6)} s (ratio {_g(tr, 6)}, "
            f"{'within' if r.get('within_target') else 'outside'} 0.1 %), solve "
            f"{_g(r.get('solve_time'), 3)} s vs {_g(r.get('solve_time_reference'), 3)} s "
            f"(ratio {_g(sr, 3)})"
        )
    return out


def topp_section() -> Section:
    return Section(
        "topp", "Time-optimal vs TOPP-RA (fixed path)", run_topp, report_topp, readme_topp
    )


# --------------------------------------------------------------------------- design


def run_design(quick: bool) -> dict:
    """The design rows of the thesis table (:func:`benchmarks.design_bench.rows`)."""
    from benchmarks import design_bench

    return {"rows": design_bench.rows(quick=quick)}


def report_design(data: dict) -> list[str]:
    rows = data["rows"]
    lines = [
        f"{len(rows)} rows of the dynamic-parameter design (thesis 5.3.1, 5.3.2, 6.3) are in "
        "the thesis table above (their values computed by `crossing.design` in this run):",
        "",
    ]
    return lines + [f"- {r['quantity']}" for r in rows]


def readme_design(data: dict) -> list[str]:
    out = []
    for r in data["rows"]:
        thesis = "" if r["thesis"] is None else f" (thesis {r['thesis']:g})"
        ours = "none found (report.md)" if r["ours"] is None else _g(r["ours"])
        out.append(f"- design, {r['quantity']}: {ours}{thesis}")
    return out


def design_section() -> Section:
    return Section(
        "design",
        "Dynamic-parameter design",
        run_design,
        report_design,
        readme_design,
        thesis_rows=True,
    )


# --------------------------------------------------------------------------- sweep

SWEEP_REPEATS = {True: 1, False: 9}
"""Back-to-back (serial, sweep) pairs per run kind: quick, full. A quick run times one
pair of each kind (its ratios are single pairs: the full run's medians are the figures
to quote); both run the issue's 200-case grid (:data:`benchmarks.sweep_bench.GRID`): on
a smaller one the fixed cost of a sweep (~30 ms) is what the ratio measures."""


def run_sweep(quick: bool) -> dict:
    """Sweep throughput (:func:`benchmarks.sweep_bench.rows`), with the machine's load."""
    from benchmarks import sweep_bench

    load0 = _load()
    rows = sweep_bench.rows(repeats=SWEEP_REPEATS[bool(quick)])
    return {"rows": rows, "load_before": load0, "load_after": _load()}


def report_sweep(data: dict) -> list[str]:
    rows = data["rows"]
    runs = [r for r in rows if "cases_per_s" in r]
    over = [r for r in rows if "overhead_fraction" in r]
    lines = [
        f"{runs[0]['cases'] if runs else '?'} cases of the five-bar polynomial sweep, serial "
        "in one process against `crossing sweep` on warmed local Dask clusters (wall "
        f"clock). Machine: {data.get('load_before')} before, {data.get('load_after')} "
        "after: the 2-worker ratio is bounded by the cores actually free.",
        "",
    ]
    body = []
    for r in runs:
        met = "-" if "met" not in r else ("met" if r["met"] else "not met")
        body.append(
            [
                r["name"],
                r["cases"],
                _g(r["wall_s"], 3),
                _g(r["cases_per_s"], 3),
                _g(r["ratio"], 3),
                r.get("target"),
                met,
            ]
        )
    lines += _table(
        ["run", "cases", "wall [s]", "cases/s", "x serial", "target", "met"],
        body,
    )
    for r in runs:
        if r.get("stalled_pairs") is not None and r.get("pairs"):
            lines.append(
                f"\n{r['name']}: the host took {1e3 * (r.get('steal_s') or 0):.0f} ms of the "
                f"cores (median of the parallel runs); {_stalls(r)}"
                + (
                    f"; on cores nothing else takes (CPU-time bound): {r['cpu_bound_ratio']:.2f}x"
                    if r.get("cpu_bound_ratio") is not None
                    else ""
                )
            )
    for r in runs:
        if r.get("target") and not r["met"]:
            lines.append(
                f"\n{r['name']}: {r['ratio']:.2f}x serial, {r['ratio'] / 1.7:.2f} of the 1.7x "
                f"target ({data.get('load_after')})"
                + (f". Why: {r['why']}" if r.get("why") else "")
            )
    if over:
        o = over[0]
        lines += [""] + _table(
            [
                "overhead per case [s]",
                "plan per case [s]",
                "fraction (wall)",
                "fraction (CPU)",
                "fraction (CPU, idle cluster excluded)",
                "target",
                "met",
            ],
            [
                [
                    _g(o["overhead_s"], 3),
                    _g(o["plan_s"], 3),
                    _g(o["overhead_fraction"], 3),
                    _g(o["cpu_overhead_fraction"], 3),
                    _g(o["net_cpu_overhead_fraction"], 3),
                    o["target"],
                    "met" if o["met"] else "not met",
                ]
            ],
        )
    return lines


def _pair_range(r: dict) -> str:
    ratios = [p["ratio"] for p in r.get("pairs", [])]
    if not ratios:
        return ""
    if len(ratios) == 1:
        return "one pair (quick run)"
    return f"median of {len(ratios)} pairs, {min(ratios):.2f}-{max(ratios):.2f}"


def _stalls(r: dict) -> str:
    """``host stall in 5 of 9 pairs, the other 4: 1.71x`` ('' where steal is unknown)."""
    stalled, n = r.get("stalled_pairs"), len(r.get("pairs", []))
    if stalled is None or not n:
        return ""
    text = f"host stall in {stalled} of {n} pairs"
    if stalled < n and r.get("unstalled_ratio") is not None:
        text += f", the other {n - stalled}: {r['unstalled_ratio']:.2f}x"
    return text


def readme_sweep(data: dict) -> list[str]:
    out = []
    plain = next(
        (r["ratio"] for r in data["rows"] if r.get("name", "").startswith("2 plain")), None
    )
    for r in data["rows"]:
        if r.get("cases_per_s") and "worker" in r["name"]:
            notes = [_pair_range(r), _stalls(r) if "met" in r else ""]  # 1 worker: no stall
            if "met" in r:
                notes.insert(0, f"target 1.7x, {'met' if r['met'] else 'not met'}")
                if plain:
                    notes.append(f"{r['ratio'] / plain:.0%} of 2 plain processes")
            note = "; ".join(n for n in notes if n)
            out.append(
                f"- sweep, {r['name'].split('of ')[-1]}: {r['cases_per_s']:.3g} cases/s, "
                f"{r['ratio']:.2f}x serial" + (f" ({note})" if note else "")
            )
        elif r.get("cases_per_s") and r["name"].startswith("2 plain processes"):
            note = "; ".join(n for n in (_pair_range(r), _stalls(r)) if n)
            out.append(
                f"- sweep, 2 plain processes without Dask (what the machine allows): "
                f"{r['ratio']:.2f}x serial" + (f" ({note})" if note else "")
            )
        elif "overhead_fraction" in r:
            out.append(
                f"- sweep overhead per case: {100 * r['overhead_fraction']:.1f} % of a plan "
                f"(wall), {100 * r['cpu_overhead_fraction']:.1f} % (CPU) (target 10 %, "
                f"{'met' if r['met'] else 'not met'})"
            )
    return out + [f"- sweep machine: {data.get('load_after')}"]


SWEEP_FULL_ONLY = (
    "three Dask clusters started, warmed and timed against the serial loop take ~80 s of "
    "CPU even at one pair of each (`crossing bench` runs 9 pairs)"
)


def sweep_section() -> Section:
    return Section(
        "sweep",
        "Sweep throughput (Dask)",
        run_sweep,
        report_sweep,
        readme_sweep,
        full_only=SWEEP_FULL_ONLY,
    )


# --------------------------------------------------------------------------- free path

FREE_MODULE = "benchmarks.free_bench"


def run_free(quick: bool) -> dict:
    """``benchmarks.free_bench.rows()`` if that module exists; else "not available"."""
    if importlib.util.find_spec(FREE_MODULE) is None:
        return {"available": False, "message": f"{FREE_MODULE} is not in this tree"}
    mod = importlib.import_module(FREE_MODULE)
    params = inspect.signature(mod.rows).parameters
    rows = mod.rows(quick=quick) if "quick" in params else mod.rows()
    return {"available": True, "rows": [dict(r) for r in rows]}


def _scalar(v) -> object:
    """A cell of the generic table: dicts as k=v pairs, nested lists flattened."""
    if isinstance(v, dict):
        return "; ".join(f"{k}={fmt(x)}" for k, x in v.items())
    if isinstance(v, list | tuple) and not all(isinstance(x, int | float) for x in v):
        return "; ".join(str(_scalar(x)) for x in v)
    if isinstance(v, tuple):
        return list(v)
    return v


def report_free(data: dict) -> list[str]:
    if not data.get("available"):
        return [f"Not available: {data.get('message')}."]
    rows = data["rows"]
    if not rows:
        return ["No rows."]
    keys = list(dict.fromkeys(k for r in rows for k in r))
    return _table(keys, [[_scalar(r.get(k)) for k in keys] for r in rows])


def readme_free(data: dict) -> list[str]:
    if not data.get("available"):
        return []
    out = []
    for r in data["rows"]:
        items = [(k, v) for k, v in r.items() if isinstance(v, str | int | float | bool)]
        if not items:
            continue
        (_, head), rest = items[0], items[1:5]
        if "warm_plan_s" in r:  # a (robot, objective) case: the numbers
            rest = [(k, r.get(k)) for k in README_FREE_KEYS if r.get(k) is not None]
        out.append(f"- free path, {head}: " + ", ".join(f"{k} {fmt(v)}" for k, v in rest))
    return out


README_FREE_KEYS = (
    "objective",
    "nodes",
    "converged",
    "warm_plan_s",
    "warm_plan_cpu_s",
    "target_s",
    "first_plan_s",
    "ratio_to_fixed",
    "limits_verified_on_grid",
)
"""The README line of a free-path case: what issue 12 asks to see."""


def plot_free(data: dict, path) -> bool:
    """IPOPT time and iterations against the intervals (the free-path rows that carry
    ``intervals_total``), log-log; returns False when there is nothing to draw."""
    rows = [r for r in data.get("rows") or [] if r.get("intervals_total") is not None]
    if not rows:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from benchmarks.scaling import _save

    fig, ax = plt.subplots(figsize=(6.5, 4))
    ax2 = ax.twinx()
    for robot in dict.fromkeys(r["robot"] for r in rows):
        rr = sorted((r for r in rows if r["robot"] == robot), key=lambda r: r["intervals_total"])
        n = [r["intervals_total"] for r in rr]
        ax.loglog(n, [r.get("ipopt_s") or float("nan") for r in rr], "o-", label=f"{robot}: IPOPT")
        ax2.plot(
            n, [r.get("iterations") or float("nan") for r in rr], "^:", label=f"{robot}: iterations"
        )
        bad = [r for r in rr if not r.get("converged")]
        if bad:
            ax.loglog(
                [r["intervals_total"] for r in bad],
                [r.get("ipopt_s") or float("nan") for r in bad],
                "x",
                color="#c0392b",
                ms=10,
                mew=2,
                label="not converged",
            )
    ax.set_xlabel("intervals (both segments)")
    ax.set_ylabel("IPOPT time [s]")
    ax2.set_ylabel("IPOPT iterations")
    ax2.set_ylim(bottom=0)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper left", fontsize=8)
    ax.set_title("free-path NLP (warm, min effort) against the intervals")
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)
    return True


def free_section() -> Section:
    return Section("free_path", "Free path", run_free, report_free, readme_free)


# --------------------------------------------------------------------------- robust


def run_robust(quick: bool) -> dict:
    """Monte Carlo throughput (:func:`benchmarks.robust_bench.rows`), with the load."""
    from benchmarks import robust_bench

    load0 = _load()
    return {"rows": robust_bench.rows(quick), "load_before": load0, "load_after": _load()}


def report_robust(data: dict) -> list[str]:
    lines = [
        "Monte Carlo trials of `crossing robust` in one process (issue 26's goal case; "
        f"machine: {data.get('load_before')} before, {data.get('load_after')} after).",
        "",
    ]
    body = []
    for r in data["rows"]:
        if "error" in r:
            body.append([r["name"], r["error"], "-", "-", "-", "-", "-"])
            continue
        body.append(
            [
                r["name"],
                r["trials"],
                _g(r["trials_per_s"], 3),
                _g(r["trials_per_cpu_s"], 3),
                _g(r["projected_1000_on_2_cores_s"], 3),
                f"<= {r['target_s']:g} s: " + ("met" if r["met"] else "not met"),
                f"{r['ok']}/{r['trials']}",
            ]
        )
    return lines + _table(
        ["case", "trials", "trials/s", "trials/CPU s", "1000 on 2 cores [s]", "target", "ok"],
        body,
    )


def readme_robust(data: dict) -> list[str]:
    r = data["rows"][0]
    if "error" in r:
        return [f"- robust: {r['error']}"]
    return [
        f"- robust (five-bar, 1 kHz loop): {r['trials_per_cpu_s']:.2f} trials per CPU s, "
        f"1,000 trials on 2 cores ~{r['projected_1000_on_2_cores_s']:.0f} s (target 60 s)"
    ]


def robust_section() -> Section:
    return Section("robust", "Robustness trials", run_robust, report_robust, readme_robust)


def all_sections() -> list[Section]:
    """The extra sections in report order."""
    return [
        plan_speed_section(),
        topp_section(),
        design_section(),
        sweep_section(),
        free_section(),
        robust_section(),
    ]

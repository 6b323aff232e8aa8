"""Command line: ``crossing plan|check|simulate|bench|problems ...``.

Thin: parse, call the API, report. One small ``_cmd_<verb>`` per verb; heavy modules are
imported inside them.

Exit codes: 0 success; 1 the method ran but produced no valid trajectory (refused law,
infeasible NLP: nothing written); 2 misuse (bad problem, unreachable pose, a file that
cannot be written ...), with a one-line message naming the problem and the fix; 3 an
internal error (a bug: one line asking for a report; ``CROSSING_DEBUG=1`` shows the
traceback); 130 interrupted (Ctrl-C), 143 terminated (SIGTERM). Outputs are written
atomically (:mod:`crossing.files`): all of them or none, never a partial file.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from collections.abc import Sequence

from crossing.errors import CrossingError

DEBUG_ENV = "CROSSING_DEBUG"
"""Set this environment variable to 1 to see the traceback of an internal error."""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="crossing",
        description="Plan parallel-robot trajectories through Type 2 singularities.",
    )
    sub = p.add_subparsers(dest="verb", required=True)

    def common(sp):
        sp.add_argument("problem", help="a registered problem name or a TOML file")
        sp.add_argument(
            "--set",
            dest="overrides",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="override a problem key (dot path, TOML value); repeatable",
        )

    pl = sub.add_parser("plan", help="plan a trajectory, write CSV and plot")
    common(pl)
    pl.add_argument(
        "--method", help="polynomial | piecewise | quintic | nlp (default: the problem's)"
    )
    pl.add_argument("--out", metavar="FILE.csv", help="trajectory CSV to write")
    pl.add_argument("--plot", metavar="FILE.png", help="plot to write")

    ck = sub.add_parser("check", help="print the crossing analysis of a problem")
    common(ck)

    sm = sub.add_parser(
        "simulate",
        help="forward-simulate a planned trajectory CSV",
        description="Simulate a planned CSV (the problem from the JSON record beside it). "
        "Exit 0 status ok; 1 off_plan, extra_crossings, wrong_assembly_mode or diverged "
        "(the CSV is still written); 2 misuse.",
    )
    common(sm)
    sm.add_argument("trajectory", metavar="TRAJ.csv", help="a CSV written by 'crossing plan'")
    sm.add_argument(
        "--controller", default="feedforward", help="feedforward | pd | computed-torque"
    )
    sm.add_argument(
        "--saturate",
        type=float,
        default=None,
        metavar="LIMIT",
        help="actuator saturation |tau| <= LIMIT [N m or N]",
    )
    sm.add_argument(
        "--mismatch",
        action="append",
        default=[],
        metavar="robot.KEY=FACTOR",
        help="scale a robot parameter of the simulated robot; repeatable",
    )
    sm.add_argument("--friction", type=float, default=0.0, help="viscous friction [N m s/rad]")
    sm.add_argument(
        "--step", type=float, default=None, metavar="SECONDS", help="largest RK4 step [s] (1e-3)"
    )
    gains = sm.add_mutually_exclusive_group()
    gains.add_argument(
        "--kp",
        default=None,
        metavar="KP[,KP...]",
        help="pd proportional gains: one or per actuator",
    )
    sm.add_argument(
        "--kd", default=None, metavar="KD[,KD...]", help="pd derivative gains: one or per actuator"
    )
    gains.add_argument(
        "--pd-bandwidth",
        type=float,
        default=None,
        metavar="RAD_S",
        help="pd gains kp = w^2 Ma_ii, kd = 2 w Ma_ii from the actuated inertia (not with --kp)",
    )
    sm.add_argument(
        "--tolerance",
        default=None,
        metavar="M[,RAD]",
        help="largest task error of status ok: positions [m], angles [rad] (1e-3,1e-2)",
    )
    sm.add_argument("--out", metavar="SIM.csv", help="simulated motion CSV to write")
    sm.add_argument("--plot", metavar="SIM.png", help="plot to write")

    bn = sub.add_parser("bench", help="run the benchmark suite and write a report")
    bn.add_argument(
        "--quick", action="store_true", help="short run (a few minutes; the full run is longer)"
    )
    bn.add_argument("--out", default="bench-out", metavar="DIR", help="output folder")
    bn.add_argument("--readme", action="store_true", help="rewrite the README's benchmark block")

    sub.add_parser("problems", help="list the registered problems")

    dg = sub.add_parser("design", help="robot masses that let the crossing exist, optimised")
    common(dg)
    dg.add_argument(
        "--vary",
        action="append",
        default=[],
        required=True,
        metavar="KEY=LO:HI",
        help="a robot parameter and its bounds, e.g. robot.m_cw=0:10; repeatable",
    )
    dg.add_argument(
        "--objective",
        default=None,
        help="peak | effort | added_mass (default: peak, or added_mass when the efforts mix "
        "units and limits.effort is not set)",
    )
    dg.add_argument("--method", help="planning method (default: the problem's)")
    dg.add_argument(
        "--actuators", default=None, metavar="NAME[,NAME...]", help="efforts the objective sees"
    )
    dg.add_argument("--out", metavar="FILE.json", help="design result (JSON) to write")
    dg.add_argument("--plot", metavar="FILE.png", help="objective against the varied key")
    dg.add_argument("--csv", metavar="FILE.csv", help="re-planned trajectory CSV to write")

    sw = sub.add_parser("sweep", help="plan a grid of cases in parallel (Dask), one CSV row each")
    common(sw)
    sw.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="KEY=V1,V2,...|KEY=LO:HI:N",
        help="a swept problem key (TOML values; arrays: [a,b],[c,d]); repeatable: product",
    )
    sw.add_argument("--method", help="M[,M...] (default: the problem's plan.method)")
    sw.add_argument("--out", default="sweep.csv", metavar="FILE.csv", help="results (resumed)")
    sw.add_argument("--plot", metavar="FILE.png", help="plot of one or two grid keys")
    sw.add_argument("--workers", type=int, default=None, help="local processes (default: cores)")
    sw.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="an existing Dask scheduler")
    return p


def _fmt_vec(v) -> str:
    import numpy as np

    return "(" + ", ".join(f"{x:.6g}" for x in np.atleast_1d(v)) + ")"


def _cmd_plan(args) -> int:
    from crossing.api import plan
    from crossing.planning import build_mechanism
    from crossing.problem import load_problem

    problem = load_problem(args.problem, args.overrides)
    sol = plan(problem, args.method)
    if not sol.found:
        print(f"crossing: {sol.status}: {sol.message}; no file written", file=sys.stderr)
        return 1
    if sol.status != "ok":
        print(f"crossing: warning: {sol.message}", file=sys.stderr)
    for w in sol.warnings:
        print(f"crossing: warning: {w}", file=sys.stderr)
    print(sol.message)
    outputs = {}
    if args.out is not None:
        import hashlib

        from crossing.record import record_bytes, record_path, solution_record
        from crossing.trajectory import csv_bytes

        csv = csv_bytes(sol.trajectory)
        rec = solution_record(problem, sol, args.overrides)
        rec["csv_sha256"] = hashlib.sha256(csv).hexdigest()
        outputs[args.out] = csv
        outputs[record_path(args.out)] = record_bytes(rec)
    if args.plot is not None:
        from crossing.plotting import render_solution

        outputs[args.plot] = render_solution(
            sol, build_mechanism(problem), _plot_format(args.plot), title=problem.name
        )
    _write(outputs)
    if args.out is not None:
        print(f"wrote {args.out} ({len(sol.trajectory.t)} samples) and its record")
    if args.plot is not None:
        print(f"wrote {args.plot}")
    return 0


def _write(outputs: dict) -> None:
    """Write every output or none (crossing.files)."""
    if outputs:
        from crossing import files

        files.write_outputs(outputs)


def _cmd_check(args) -> int:
    from crossing.analysis import analyse_crossing
    from crossing.path import LinePath
    from crossing.planning import build_mechanism
    from crossing.problem import load_problem

    problem = load_problem(args.problem, args.overrides)
    mech = build_mechanism(problem)
    import numpy as np

    path = LinePath(np.asarray(problem.path_start, float), np.asarray(problem.path_end, float))
    ana = analyse_crossing(mech, path, problem.crossing_speed)
    names = mech.task_names
    print(f"problem        {problem.name} (robot {mech.name})")
    print(f"crossing at    s* = {ana.s_star:.10g} (path parameter), t = {problem.crossing_time}")
    print(
        "point          "
        + ", ".join(f"{n} = {v:.10g}" for n, v in zip(names, ana.point, strict=True))
    )
    print(f"t_s            {_fmt_vec(ana.t_s)} over ({', '.join(names)}) (unit twist)")
    kin = ana.kin
    a1 = np.vstack([kin.closure_jacobian, kin.task_jacobian])
    sv = np.linalg.svd(a1 / np.linalg.norm(a1, axis=1)[:, None], compute_uv=False)
    print(
        f"type1          indicator {ana.type1:.4g}, rcond of [Jc; Jt] {sv[-1] / sv[0]:.3g} "
        "(rcond > 0: not a Type 1 singularity)"
    )
    print("condition      t_s . W_p = sum of:")
    for name, c in ana.form.terms():
        if abs(c) > 1e-12:
            print(f"  {c:+.6g} {name}")
    cond = ana.condition
    print(
        f"along path     a s_dd + b s_d^2 + c = 0 with a = {cond.a:.8g}, b = {cond.b:.8g}, "
        f"c = {cond.c:.8g}"
    )
    if ana.s_dd is not None:
        print(f"required       s_dd(ts) = {ana.s_dd:.8g} 1/s^2 for s_d(ts) = {ana.s_d:g} 1/s")
        dx = path.tangent(ana.s_star)
        print(
            "  task         "
            + ", ".join(
                f"{n}_d = {v * ana.s_d:.6g}, {n}_dd = {v * ana.s_dd:.6g}"
                for n, v in zip(names, dx, strict=True)
                if abs(v) > 0
            )
        )
    from crossing.design import sensitivity_lines

    for line in sensitivity_lines(problem):
        print(line)
    return 0


_SIM_FLAGS = {
    "controller": "--controller",
    "saturate": "--saturate",
    "mismatch": "--mismatch",
    "friction": "--friction",
    "step": "--step",
    "kp": "--kp",
    "kd": "--kd",
    "pd_bandwidth": "--pd-bandwidth",
    "tolerance": "--tolerance",
}


def _cmd_simulate(args) -> int:
    """``crossing simulate``: exit 0 status ok, 1 not ok (CSV written as evidence)."""
    from dataclasses import replace

    from crossing.sim import (
        Gains,
        load_for_record,
        parse_gains,
        record_of,
        simulate,
        stderr_progress,
    )

    given = [
        _SIM_FLAGS[f] for f in ("kp", "kd", "pd_bandwidth") if getattr(args, f, None) is not None
    ]
    if given and args.controller != "pd":
        raise CrossingError(
            f"{', '.join(given)} set the gains of --controller pd, not of {args.controller}: "
            "add --controller pd or drop them",
            flags=given,
        )
    gains = Gains()
    for flag in ("kp", "kd"):
        value = getattr(args, flag, None)
        if value is not None:
            gains = replace(gains, **{flag: parse_gains(value, _SIM_FLAGS[flag])})
    tolerance = None
    if args.tolerance is not None:
        try:
            tol = tuple(float(v) for v in args.tolerance.split(","))
        except ValueError:
            raise CrossingError(
                f"--tolerance {args.tolerance!r}: expected M or M,RAD (positions [m], angles "
                "[rad]), e.g. 1e-3,1e-2",
                tolerance=args.tolerance,
            ) from None
        tolerance = tol[0] if len(tol) == 1 else tol
    try:
        record = record_of(args.trajectory)
        problem = load_for_record(args.problem, args.overrides, record)
        res = simulate(
            problem,
            args.trajectory,
            controller=args.controller,
            saturate=args.saturate,
            mismatch=args.mismatch,
            friction=args.friction if args.friction is not None else 0.0,
            step=1e-3 if args.step is None else args.step,
            gains=gains,
            pd_bandwidth=args.pd_bandwidth,
            tolerance=tolerance,
            progress=stderr_progress("simulate"),
        )
    except CrossingError as e:  # library errors name arguments; the CLI names its flags
        name = e.data.get("argument")
        flag = _SIM_FLAGS.get(name) if isinstance(name, str) else None
        if flag and str(e).startswith(name):
            raise type(e)(flag + str(e)[len(name) :], **e.data) from None
        raise
    for w in res.warnings:
        print(f"crossing: warning: {w}", file=sys.stderr)
    for line in res.summary():
        print(line)
    if args.out or args.plot:  # SIM.csv, SIM.json and the plot: all written or none
        from crossing import files
        from crossing.record import record_path

        outputs = res.outputs(args.out, args.overrides, args.plot, title=problem.name)
        files.write_outputs(outputs, [args.trajectory, record_path(args.trajectory)])
        if args.out:
            print(f"wrote {args.out} ({len(res.t)} samples) and {record_path(args.out)}")
        if args.plot:
            print(f"wrote {args.plot}")
    if not res.ok:
        print(
            f"crossing: simulation status {res.status} ({', '.join(res.findings)}): task error "
            f"max {res.max_err_task:.3g} m, Type 2 crossings {res.crossings} (planned "
            f"{res.crossings_planned}), end mode {res.final_mode:+d} (planned "
            f"{res.planned_mode:+d}), to t = {res.t[-1]:.6g} s",
            file=sys.stderr,
        )
        return 1
    return 0


def _cmd_bench(args) -> int:
    from benchmarks.suite import cli_run

    return cli_run(quick=args.quick, out=args.out, readme=args.readme)


def _cmd_problems(args) -> int:
    from problems import REGISTRY

    for name in sorted(REGISTRY):
        print(name)
    return 0


_DESIGN_FLAGS = {"vary": "--vary", "objective": "--objective", "actuators": "--actuators"}


def _cmd_design(args) -> int:
    """``crossing design``: exit 0 a valid optimum, 1 none in the bounds (no CSV), 2 misuse."""
    from crossing import files
    from crossing.design import default_objective, design, render_design
    from crossing.problem import load_problem
    from crossing.record import jsonable, record_bytes, record_path, solution_record

    vary: dict[str, tuple[float, float]] = {}
    for item in args.vary:
        key, sep, rng = item.partition("=")
        lo, sep2, hi = rng.partition(":")
        key = key.strip()
        try:
            if not (sep and sep2 and key):
                raise ValueError
            bounds = (float(lo), float(hi))
        except ValueError:
            raise CrossingError(
                f"--vary {item!r}: expected KEY=LO:HI, e.g. robot.m_cw=0:10", item=item
            ) from None
        if key in vary:
            raise CrossingError(f"--vary {key} is given twice; give each key once", item=item)
        vary[key] = bounds
    if args.csv:  # its record goes beside it: check it with the other outputs, before work
        rec = str(record_path(args.csv))
        for flag in ("out", "plot"):
            other = getattr(args, flag)
            if other and os.path.abspath(other) == os.path.abspath(rec):
                raise CrossingError(
                    f"--{flag} {other} is the record of --csv {args.csv}; use another name",
                    path=other,
                )
        try:
            files.check_target(rec)
        except CrossingError as e:
            raise CrossingError(f"--csv (its record): {e}", **e.data) from None
    acts = [a.strip() for a in args.actuators.split(",") if a.strip()] if args.actuators else None
    problem = load_problem(args.problem, args.overrides)
    try:
        objective = args.objective
        if objective is None:
            objective, why = default_objective(problem, acts)
            if why:
                print(
                    f"objective      {objective} (default: {why}; for peak or effort set "
                    "limits.effort, one value per actuator, or --actuators of one unit)"
                )
        res = design(
            problem,
            vary,
            objective,
            args.method,
            actuators=acts,
            progress=lambda line: print(f"design: {line}", file=sys.stderr, flush=True),
        )
    except CrossingError as e:  # library errors name arguments and keys; add the flags
        msg, name, key = str(e), e.data.get("argument"), e.data.get("key")
        if name in _DESIGN_FLAGS and msg.startswith(name):
            raise type(e)(_DESIGN_FLAGS[name] + msg[len(name) :], **e.data) from None
        if key in vary:
            data = {k: v for k, v in e.data.items() if k != "key"}
            lo, hi = vary[key]
            raise type(e)(f"--vary {key}={lo:g}:{hi:g}: {msg}", vary_key=key, **data) from None
        raise

    def fmt(v):
        return "n/a (no valid crossing)" if v is None else f"{v:.6g}"

    outputs: dict = {}
    if args.out:
        outputs[args.out] = record_bytes(res.to_json())
    if args.plot:
        outputs[args.plot] = render_design(res, _plot_format(args.plot))
    if not res.found:
        _write(outputs)
        print(f"crossing: {res.status}: {res.message}; no CSV written", file=sys.stderr)
        return 1
    if args.csv:
        import hashlib

        from crossing.trajectory import csv_bytes

        csv = csv_bytes(res.solution.trajectory)
        rec = solution_record(res.problem, res.solution, args.overrides)
        rec["csv_sha256"] = hashlib.sha256(csv).hexdigest()
        rec["design"] = jsonable(
            {k: v for k, v in res.to_json().items() if k in ("varied", "optimum", "objective")}
        )
        outputs[args.csv] = csv
        outputs[record_path(args.csv)] = record_bytes(rec)
    _write(outputs)
    for k, v in res.optimum.items():
        lo, hi = res.varied[k]
        print(f"optimum        {k} = {v:.6g} (bounds {lo:g}:{hi:g})")
    print(f"objective      {res.objective}: before {fmt(res.before)}, after {fmt(res.after)}")
    print(f"plans          {res.evaluations}; re-planned: {res.solution.message}")
    for w in res.solution.warnings:
        print(f"crossing: warning: {w}", file=sys.stderr)
    if args.out:
        print(f"wrote {args.out}")
    if args.plot:
        print(f"wrote {args.plot}")
    if args.csv:
        print(f"wrote {args.csv} ({len(res.solution.trajectory.t)} samples) and its record")
    return 0


def _cmd_sweep(args) -> int:
    from crossing.sweep.command import run

    return run(args)


_PLOT_FORMATS = ("png", "pdf", "svg", "jpg", "jpeg")


def _plot_format(path: str) -> str:
    return os.path.splitext(path)[1].lower().lstrip(".")


OUTPUT_FILES = {
    "plan": ("out", "plot"),
    "simulate": ("out", "plot"),
    "design": ("out", "plot", "csv"),
    "sweep": ("out", "plot"),
}
"""Per verb, the flags that name output FILES (checked before any work; a new verb that
writes files adds its entry; folders such as ``bench --out`` are not listed)."""


def _check_outputs(args) -> None:
    """Refuse output paths that cannot be written, before any work is done."""
    from crossing import files

    targets = []
    for flag in OUTPUT_FILES.get(args.verb, ()):
        path = getattr(args, flag, None)
        if path is None:
            continue
        targets.append((f"--{flag}", path))
        if flag == "out" and args.verb == "plan":
            from crossing.record import record_path

            if str(path).lower().endswith(".json"):
                raise CrossingError(
                    f"--out {path}: the trajectory is a CSV and its record goes beside it as "
                    "<stem>.json; give a .csv name",
                    path=path,
                )
            if path.strip():
                targets.append(("--out (its record)", str(record_path(path))))
        if flag == "plot" and path.strip() and _plot_format(path) not in _PLOT_FORMATS:
            raise CrossingError(
                f"--plot {path}: unsupported image format {_plot_format(path)!r}; use one of: "
                + ", ".join(_PLOT_FORMATS),
                path=path,
            )
    inputs = [getattr(args, "trajectory", None)] if getattr(args, "trajectory", None) else []
    seen = {}
    for flag, path in targets:
        try:
            files.check_target(path, inputs)
        except CrossingError as e:
            where = flag if path and str(path) in str(e) else f"{flag} {path!r}"
            raise CrossingError(f"{where}: {e}", **e.data) from None
        key = os.path.abspath(path)
        if key in seen:
            raise CrossingError(
                f"{flag} {path}: the same file as {seen[key]}; use distinct files", path=path
            )
        seen[key] = flag


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that every ``finally`` (temporary files) runs."""


def _on_sigterm(signum, frame):  # pragma: no cover - exercised in a subprocess test
    raise Terminated()


def _with_flag(e: CrossingError, given: Sequence[str] = ()) -> str:
    """The library's one-line message, plus the CLI flag that sets the key it names.

    No hint when the key came from a ``--set`` (the user used the flag already) or is
    unknown (the message lists the valid keys).
    """
    msg = " ".join(str(e).split())
    key = e.data.get("key")
    set_keys = {str(o).split("=", 1)[0].strip() for o in given}
    if (
        isinstance(key, str)
        and "." in key
        and key not in set_keys
        and "--set" not in msg
        and "unknown key" not in msg
    ):
        msg += f" (in the problem file, or override it with --set {key}=...)"
    return msg


def _internal_error(e: BaseException) -> int:
    if os.environ.get(DEBUG_ENV, "") not in ("", "0"):
        import traceback

        traceback.print_exception(e, file=sys.stderr)
    first = " ".join(str(e).split())[:200]
    print(
        f"crossing: internal error ({type(e).__name__}: {first}); this is a bug, please "
        f"report it with the command line (set {DEBUG_ENV}=1 for the traceback)",
        file=sys.stderr,
    )
    return 3


def _run(args) -> int:
    _check_outputs(args)
    verbs = {
        "plan": _cmd_plan,
        "check": _cmd_check,
        "simulate": _cmd_simulate,
        "bench": _cmd_bench,
        "problems": _cmd_problems,
        "design": _cmd_design,
        "sweep": _cmd_sweep,
    }
    return verbs[args.verb](args)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``crossing`` command; returns the exit code."""
    try:
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread (tests calling main() from a thread)
        previous = None
    args = None
    try:
        args = _parser().parse_args(argv)
        return _run(args)
    except CrossingError as e:
        given = getattr(args, "overrides", None) or ()
        print(f"crossing: error: {_with_flag(e, given)}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # stdout closed by the reader (crossing problems | head)
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 0
    except OSError as e:  # a file that cannot be read or written after all
        name = e.filename or e.filename2 or "(file not named by the system)"
        print(f"crossing: error: {name}: {e.strerror or e}", file=sys.stderr)
        return 2
    except Terminated:
        print("crossing: terminated (SIGTERM); no partial file left", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("crossing: interrupted; no partial file left", file=sys.stderr)
        return 130
    except SystemExit:
        raise
    except Exception as e:  # noqa: BLE001 - the last line of defence: no traceback
        return _internal_error(e)
    finally:
        if previous is not None:
            try:
                signal.signal(signal.SIGTERM, previous)
            except (ValueError, TypeError):
                pass


if __name__ == "__main__":
    sys.exit(main())

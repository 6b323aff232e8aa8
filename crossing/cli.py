"""Command line: ``crossing plan|check|problems ...`` (thin: parse, call the API, report).

Exit codes: 0 success; 1 the method ran but produced no valid trajectory (refused law,
infeasible NLP: nothing written); 2 misuse (bad problem, unreachable pose, ...), with a
one-line message naming the problem and the fix.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from crossing.errors import CrossingError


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

    sm = sub.add_parser("simulate", help="forward-simulate a planned trajectory CSV")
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
    sm.add_argument("--out", metavar="SIM.csv", help="simulated motion CSV to write")
    sm.add_argument("--plot", metavar="SIM.png", help="plot to write")

    bn = sub.add_parser("bench", help="run the benchmark suite and write a report")
    bn.add_argument("--quick", action="store_true", help="short run (about a minute)")
    bn.add_argument("--out", default="bench-out", metavar="DIR", help="output folder")
    bn.add_argument("--readme", action="store_true", help="rewrite the README's benchmark block")

    sub.add_parser("problems", help="list the registered problems")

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
    return "(" + ", ".join(f"{x:.6g}" for x in np.atleast_1d(v)) + ")"


def _cmd_plan(args) -> int:
    from crossing.planning import build_mechanism, plan
    from crossing.problem import load_problem
    from crossing.trajectory import write_csv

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
    if args.out:
        write_csv(sol.trajectory, args.out)
        print(f"wrote {args.out} ({len(sol.trajectory.t)} samples)")
    if args.plot:
        from crossing.plotting import plot_solution

        plot_solution(sol, build_mechanism(problem), args.plot, title=problem.name)
        print(f"wrote {args.plot}")
    return 0


def _cmd_check(args) -> int:
    from crossing.analysis import analyse_crossing
    from crossing.path import LinePath
    from crossing.planning import build_mechanism
    from crossing.problem import load_problem

    problem = load_problem(args.problem, args.overrides)
    mech = build_mechanism(problem)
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
    return 0


def _cmd_simulate(args) -> int:
    from crossing.simulate import cli_run

    return cli_run(args)


def _cmd_bench(args) -> int:
    from benchmarks.suite import cli_run

    return cli_run(args)


def _cmd_problems(args) -> int:
    from problems import REGISTRY

    for name in sorted(REGISTRY):
        print(name)
    return 0


def _cmd_sweep(args) -> int:
    from crossing.sweep.command import run

    return run(args)


_PLOT_FORMATS = ("png", "pdf", "svg", "jpg", "jpeg")


def _check_outputs(args) -> None:
    """Refuse output paths that cannot be written, before any work is done."""
    import os

    for flag in ("out", "plot"):
        path = getattr(args, flag, None)
        if not path or (args.verb == "bench" and flag == "out"):
            continue
        folder = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(folder):
            raise CrossingError(f"--{flag} {path}: folder {folder} does not exist; create it first")
        if not os.access(folder, os.W_OK):
            raise CrossingError(f"--{flag} {path}: folder {folder} is not writable")
        if flag == "plot":
            ext = os.path.splitext(path)[1].lower().lstrip(".")
            if ext not in _PLOT_FORMATS:
                raise CrossingError(
                    f"--plot {path}: unsupported image format {ext!r}; use one of: "
                    + ", ".join(_PLOT_FORMATS)
                )


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``crossing`` command; returns the exit code."""
    args = _parser().parse_args(argv)
    try:
        _check_outputs(args)
        verbs = {
            "plan": _cmd_plan,
            "check": _cmd_check,
            "simulate": _cmd_simulate,
            "bench": _cmd_bench,
            "problems": _cmd_problems,
            "sweep": _cmd_sweep,
        }
        return verbs[args.verb](args)
    except CrossingError as e:
        print(f"crossing: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # a file that cannot be written after all (permissions, disk)
        print(f"crossing: error: {e.filename or ''}: {e.strerror or e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())

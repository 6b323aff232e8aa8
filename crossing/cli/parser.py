"""The argument parser of ``crossing``: every verb and every flag, in one place.

Only argparse here: no checks beyond argparse's own, no work. A new flag is added here
and read by its verb's module; a new flag naming an output FILE is also listed in
:data:`crossing.cli.outputs.OUTPUT_FILES` (checked before any work).
"""

from __future__ import annotations

import argparse


class _Version(argparse.Action):
    """``--version``: ``crossing 0.1.0`` (the installed distribution's version), exit 0.

    Looked up only when asked (``importlib.metadata`` is not imported otherwise).
    """

    def __init__(self, option_strings, dest=argparse.SUPPRESS, **kw) -> None:
        kw.setdefault("help", "print the version of crossing and exit")
        super().__init__(option_strings, dest=dest, default=argparse.SUPPRESS, nargs=0, **kw)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        from importlib.metadata import PackageNotFoundError, version

        try:
            text = version("crossing")
        except PackageNotFoundError:
            text = "unknown (not installed: run from a source tree)"
        print(f"crossing {text}")  # on stdout, as argparse's own version action
        parser.exit()


def loop_flags(sp) -> None:
    """The control-loop flags of ``simulate`` and ``robust`` (:mod:`crossing.sim.loop`)."""
    sp.add_argument(
        "--rate",
        type=float,
        default=None,
        metavar="HZ",
        help="controller rate [Hz]: effort held between ticks (default: continuous)",
    )
    sp.add_argument(
        "--delay", type=float, default=None, metavar="SECONDS", help="measurement delay [s]"
    )
    sp.add_argument(
        "--encoder",
        type=float,
        default=None,
        metavar="COUNTS",
        help="actuated-joint encoder counts per turn (per metre for a slider); velocities "
        "estimated by backward difference",
    )
    sp.add_argument(
        "--noise",
        type=float,
        default=None,
        metavar="SIGMA",
        help="white effort noise per tick, standard deviation [N m or N]",
    )
    sp.add_argument(
        "--velocity-filter",
        type=float,
        default=None,
        metavar="HZ",
        help="first-order low-pass cutoff [Hz] on the encoder velocity estimate",
    )
    sp.add_argument("--seed", type=int, default=None, help="seed of the random draws (0)")


def build_parser() -> argparse.ArgumentParser:
    """The ``crossing`` parser; ``args.verb`` names the verb run."""
    p = argparse.ArgumentParser(
        prog="crossing",
        description="Plan parallel-robot trajectories through Type 2 singularities.",
    )
    p.add_argument("--version", action=_Version)
    sub = p.add_subparsers(dest="verb", required=True)

    def common(sp, optional: bool = False):
        if optional:
            sp.add_argument(
                "problem",
                nargs="?",
                default=None,
                help="a registered problem name or a TOML file (default: the problem of "
                "the record beside TRAJ.csv)",
            )
        else:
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

    cy = sub.add_parser(
        "cycle",
        help="plan a task of several segments (a pick-and-place cycle), write one CSV",
        description="Plan the [[task.waypoints]] of PROBLEM segment by segment (docs/tasks.md) "
        "and write one CSV for the cycle (the plan's columns plus 'segment') and its record. "
        "Exit 0 the cycle is ok (and, with --simulate, every segment simulates ok); 1 not; 2 "
        "misuse (a rest on the Type 2 locus is refused naming the waypoint).",
    )
    common(cy)
    cy.add_argument(
        "--method", help="polynomial | piecewise | quintic | nlp (default: the problem's)"
    )
    cy.add_argument("--out", metavar="FILE.csv", help="the cycle's CSV to write")
    cy.add_argument(
        "--plot",
        metavar="FILE.png",
        help="efforts, joint accelerations and type2 against time, waypoints, crossings and "
        "payload changes marked",
    )
    cy.add_argument(
        "--simulate", action="store_true", help="simulate every segment and report its status"
    )
    cy.add_argument(
        "--controller",
        default="feedforward",
        help="with --simulate: feedforward | pd | computed-torque",
    )

    ck = sub.add_parser("check", help="print the crossing analysis of a problem")
    common(ck)
    ck.add_argument(
        "--timing",
        action="store_true",
        help="also search the (ts, s_d) plane of the problem's crossing law (automatic timing)",
    )
    ck.add_argument("--plot", metavar="FILE.png", help="with --timing: the (ts, s_d) validity map")

    sm = sub.add_parser(
        "simulate",
        help="forward-simulate a planned trajectory CSV",
        description="Simulate a planned CSV (the problem from the JSON record beside it; "
        "PROBLEM may be left out when that record names it). Exit 0 status ok; 1 off_plan, "
        "extra_crossings, wrong_assembly_mode or diverged (the CSV is still written); 2 "
        "misuse.",
    )
    common(sm, optional=True)
    sm.add_argument("trajectory", metavar="TRAJ.csv", help="a CSV written by 'crossing plan'")
    sm.add_argument(
        "--controller",
        default="feedforward",
        help="feedforward | pd | computed-torque | crossing-aware",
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
    loop_flags(sm)
    sm.add_argument("--out", metavar="SIM.csv", help="simulated motion CSV to write")
    sm.add_argument("--plot", metavar="SIM.png", help="plot to write")

    rb = sub.add_parser(
        "robust",
        help="Monte Carlo of a planned crossing: model error, control loop, controller",
        description="Simulate TRAJ.csv --trials times on robots whose --spread parameters "
        "are drawn uniformly in +-P % (independently per key and trial; KEY may be a glob, "
        "robot.m*), under one control loop; report the fraction ending ok. Exit 0 when the "
        "trials ran; 2 misuse.",
    )
    common(rb)
    rb.add_argument("trajectory", metavar="TRAJ.csv", help="a CSV written by 'crossing plan'")
    rb.add_argument(
        "--controller",
        default="crossing-aware",
        help="feedforward | pd | computed-torque | crossing-aware (default crossing-aware)",
    )
    rb.add_argument("--trials", type=int, default=100, metavar="N", help="trials (100)")
    rb.add_argument(
        "--spread",
        action="append",
        default=[],
        metavar="KEY=P%",
        help="a robot parameter (or glob, robot.m*) and its spread, e.g. robot.m*=10%%; repeatable",
    )
    rb.add_argument(
        "--saturate", type=float, default=None, metavar="LIMIT", help="|tau| <= LIMIT [N m or N]"
    )
    loop_flags(rb)
    rb.add_argument(
        "--step", type=float, default=None, metavar="SECONDS", help="largest RK4 step [s] (1e-3)"
    )
    rb.add_argument(
        "--pd-bandwidth", type=float, default=None, metavar="RAD_S", help="pd gains (as simulate)"
    )
    rb.add_argument(
        "--tolerance", type=float, default=None, metavar="M", help="task tolerance of ok [m]"
    )
    rb.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="Dask worker processes (1: in this process; default: in this process below "
        "20 trials, else the number of cores)",
    )
    rb.add_argument(
        "--scheduler", metavar="tcp://HOST:PORT", help="run on an existing Dask scheduler"
    )
    rb.add_argument("--out", metavar="R.json", help="the result: counts, fraction, every trial")
    rb.add_argument("--plot", metavar="R.png", help="task error per trial and statuses")

    ex = sub.add_parser(
        "export",
        help="the plan resampled at a drive's rate: q, q_d, q_dd, tau per actuator (CSV)",
        description="Resample TRAJ.csv at --rate for a drive: t, then per actuator NAME, "
        "NAME_d, NAME_dd, tau_NAME; the record beside --out says the rate and the units. "
        "PROBLEM may be left out when the record beside TRAJ.csv names it. Exit 0 written; "
        "2 misuse.",
    )
    common(ex, optional=True)
    ex.add_argument("trajectory", metavar="TRAJ.csv", help="a CSV written by 'crossing plan'")
    ex.add_argument("--rate", type=float, required=True, metavar="HZ", help="the drive's rate [Hz]")
    ex.add_argument("--out", required=True, metavar="drive.csv", help="the CSV to write")

    an = sub.add_parser(
        "animate",
        help="a GIF or MP4 of a planned or simulated CSV, the mechanism drawn from its model",
        description="Animate TRAJ.csv (from 'crossing plan' or 'crossing simulate'): the "
        "mechanism, the Type 2 locus, the uncontrollable motion at the crossing, the efforts. "
        "Exit 0 written; 2 misuse.",
    )
    common(an)
    an.add_argument("trajectory", metavar="TRAJ.csv", help="a planned or simulated CSV")
    an.add_argument("--out", required=True, metavar="FILE.gif|FILE.mp4", help="file to write")
    an.add_argument("--plan", metavar="PLAN.csv", help="the plan of a simulation, drawn as a ghost")
    an.add_argument("--frames", type=int, metavar="N", help="number of frames (default 60)")
    an.add_argument("--fps", type=float, help="frames per second (default 20)")
    an.add_argument("--dpi", type=int, help="dots per inch of the 9 x 4.5 in frames (default 80)")

    bn = sub.add_parser("bench", help="run the benchmark suite and write a report")
    bn.add_argument(
        "--quick", action="store_true", help="short run (a few minutes; the full run is longer)"
    )
    bn.add_argument("--out", default="bench-out", metavar="DIR", help="output folder")
    bn.add_argument(
        "--readme", action="store_true", help="rewrite the benchmark block of docs/benchmarks.md"
    )

    sub.add_parser("problems", help="list the registered problems")

    mp = sub.add_parser(
        "map",
        help="workspace map: reachable region, Type 1/2 loci, transmission, crossability",
    )
    common(mp)
    mp.add_argument(
        "--over",
        action="append",
        default=[],
        required=True,
        metavar="KEY=LO:HI:N",
        help="a swept task coordinate; give two (a third: slices); the others held at path.start",
    )
    mp.add_argument(
        "--direction",
        metavar="D1,D2,...",
        help="crossing direction in task space (default: path.end - path.start)",
    )
    mp.add_argument(
        "--at",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="hold a task coordinate not swept at VALUE (default: its path.start value)",
    )
    mp.add_argument("--out", metavar="MAP.csv", help="map CSV to write (its record beside it)")
    mp.add_argument("--plot", metavar="MAP.png", help="figure to write")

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
        help="margin | peak | effort | added_mass (default: margin with one --vary, the "
        "value farthest from the edges of its window of clean laws; with several: peak, or "
        "added_mass when the efforts mix units and limits.effort is not set)",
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
    sw.add_argument(
        "--out",
        default="sweep.csv",
        metavar="FILE.csv",
        help="results, a row per case and method, appended as they finish; run again to "
        "resume (default: sweep.csv)",
    )
    sw.add_argument("--plot", metavar="FILE.png", help="plot of one or two grid keys")
    sw.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="processes of the local Dask cluster (default: the number of cores)",
    )
    sw.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run on an existing Dask scheduler instead of a local cluster",
    )
    return p

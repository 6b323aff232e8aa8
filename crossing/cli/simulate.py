"""``crossing simulate``: forward-simulate a planned CSV and say whether it followed the plan.

Parses the controller flags into the library's typed arguments (:mod:`crossing.sim`),
renames the library's argument names in its messages to the CLI's flags, prints the
summary. Exit 0 status ok; 1 not ok (the CSV is still written, as evidence).
"""

from __future__ import annotations

import sys

from crossing.errors import CrossingError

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
    "rate": "--rate",
    "delay": "--delay",
    "encoder": "--encoder",
    "noise": "--noise",
    "seed": "--seed",
    "velocity_filter": "--velocity-filter",
}


def _source(args, record) -> object:
    """The problem to load: PROBLEM as given, else the problem of the record.

    Raises:
        CrossingError: no PROBLEM and no usable record beside TRAJ.csv, or a record whose
            problem names code (``robot.module``: a record alone never names code to run).
    """
    if args.problem is not None:
        return args.problem
    from crossing.record import record_path

    where = record_path(args.trajectory)
    data = record.get("problem") if record else None
    if not isinstance(data, dict):
        raise CrossingError(
            f"simulate {args.trajectory}: no PROBLEM given and no record naming one beside "
            f"it ({where}); give it: crossing simulate PROBLEM {args.trajectory}",
            argument="problem",
        )
    robot = data.get("robot")
    if isinstance(robot, dict) and "module" in robot:
        raise CrossingError(
            f"{where}: its problem's robot.module names code to import; a record alone never "
            f"runs code: give PROBLEM (crossing simulate PROBLEM {args.trajectory})",
            key="robot.module",
        )
    return data


def cmd_simulate(args) -> int:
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
        problem = load_for_record(_source(args, record), args.overrides, record)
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
            rate=args.rate,
            delay=args.delay,
            encoder=args.encoder,
            noise=args.noise,
            velocity_filter=args.velocity_filter,
            seed=args.seed,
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

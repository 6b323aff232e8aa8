"""``crossing design``: optimise robot parameters so that the crossing exists, re-plan.

Parses ``--vary KEY=LO:HI``, refuses the re-planned CSV's record clashing with the
other outputs before any work, picks the default objective, calls
:func:`crossing.design.design`, prints, writes the JSON result, the plot and the CSV
with its record (all or none). Exit 0 a valid optimum; 1 none in the bounds (no CSV).
"""

from __future__ import annotations

import os
import sys

from crossing.cli.outputs import plot_format, write
from crossing.errors import CrossingError

_DESIGN_FLAGS = {"vary": "--vary", "objective": "--objective", "actuators": "--actuators"}


def cmd_design(args) -> int:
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
    acts = None
    if args.actuators is not None:
        acts = [a.strip() for a in args.actuators.split(",") if a.strip()]
        if not acts:
            raise CrossingError(
                f"--actuators {args.actuators!r}: empty; give actuator names, comma-separated "
                "(e.g. --actuators q1,q2), or leave the flag out for all of them",
                argument="actuators",
            )
    problem = load_problem(args.problem, args.overrides)
    try:
        objective = args.objective
        if objective is None:
            objective, why = default_objective(problem, acts, len(vary))
            if why:
                hint = (
                    "; for peak or effort set limits.effort, one value per actuator, or "
                    "--actuators of one unit"
                    if objective == "added_mass"
                    else "; --objective peak|effort|added_mass for the others"
                )
                print(f"objective      {objective} (default: {why}{hint})")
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
        outputs[args.plot] = render_design(res, plot_format(args.plot))
    if not res.found:
        write(outputs)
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
    write(outputs)
    for k, v in res.optimum.items():
        lo, hi = res.varied[k]
        print(f"optimum        {k} = {v:.6g} (bounds {lo:g}:{hi:g})")
    for k, (lo, hi) in (res.window or {}).items():
        print(
            f"window         {k} in [{lo:.6g}, {hi:.6g}]: "
            + (
                "clean laws (ok, forward, on the segment)"
                if res.objective == "margin"
                else "valid laws"
            )
        )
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

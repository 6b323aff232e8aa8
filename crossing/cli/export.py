"""``crossing export``: a plan resampled at a drive's rate (:mod:`crossing.sim.export`).

Writes ``--out drive.csv`` and its record ``drive.json`` (both or none). Exit 0 written;
2 misuse.
"""

from __future__ import annotations

from crossing.errors import CrossingError


def cmd_export(args) -> int:
    """``crossing export [PROBLEM] TRAJ.csv --rate HZ --out drive.csv``: exit 0 written."""
    from crossing import files
    from crossing.cli.simulate import _source
    from crossing.record import record_bytes, record_path
    from crossing.sim import load_for_record, read_plan, record_of
    from crossing.sim.export import export_plan

    record = record_of(args.trajectory)
    problem = load_for_record(_source(args, record), args.overrides, record)
    mech = problem.robot_spec().build(problem.robot_params)
    plan = read_plan(args.trajectory, mech)
    try:
        ref = export_plan(plan, mech, args.rate)
    except CrossingError as e:
        if e.data.get("argument") == "rate":
            raise type(e)("--" + str(e), **e.data) from None
        raise
    csv = ref.csv_bytes()
    files.write_outputs(
        {args.out: csv, record_path(args.out): record_bytes(ref.record(csv))},
        [args.trajectory, record_path(args.trajectory)],
    )
    print(
        f"wrote {args.out} ({len(ref.t)} rows at {ref.rate:g} Hz, {len(ref.actuator_names)} "
        f"actuators: {', '.join(ref.actuator_names)}) and {record_path(args.out)}"
    )
    return 0

"""``crossing robust``: Monte Carlo of a planned crossing under model error and a real loop.

Parses the flags into :func:`crossing.sim.robust.robust`, prints the summary, writes
``--out R.json`` and ``--plot R.png`` (all or none). Exit 0 when the trials ran (whatever
their fraction ``ok``); 2 misuse.
"""

from __future__ import annotations

import json

from crossing.errors import CrossingError

_FLAGS = {
    "controller": "--controller",
    "trials": "--trials",
    "spread": "--spread",
    "saturate": "--saturate",
    "rate": "--rate",
    "delay": "--delay",
    "encoder": "--encoder",
    "noise": "--noise",
    "seed": "--seed",
    "velocity_filter": "--velocity-filter",
    "step": "--step",
    "workers": "--workers",
    "pd_bandwidth": "--pd-bandwidth",
    "tolerance": "--tolerance",
}


def cmd_robust(args) -> int:
    """``crossing robust``: exit 0 when the trials ran."""
    from crossing.sim import load_for_record, record_of
    from crossing.sim.robust import robust, stderr_progress

    try:
        record = record_of(args.trajectory)
        problem = load_for_record(args.problem, args.overrides, record)
        res = robust(
            problem,
            args.trajectory,
            controller=args.controller,
            trials=args.trials,
            spread=args.spread,
            rate=args.rate,
            delay=args.delay,
            encoder=args.encoder,
            noise=args.noise,
            velocity_filter=args.velocity_filter,
            saturate=args.saturate,
            seed=0 if args.seed is None else args.seed,
            step=1e-3 if args.step is None else args.step,
            pd_bandwidth=args.pd_bandwidth,
            tolerance=args.tolerance,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=stderr_progress(),
        )
    except CrossingError as e:  # library errors name arguments; the CLI names its flags
        name = e.data.get("argument")
        flag = _FLAGS.get(name) if isinstance(name, str) else None
        if flag and str(e).startswith(name):
            raise type(e)(flag + str(e)[len(name) :], **e.data) from None
        raise
    for line in res.summary():
        print(line)
    outputs: dict = {}
    if args.out:
        outputs[args.out] = (json.dumps(res.record(), indent=1) + "\n").encode()
    if args.plot:
        from crossing.cli.outputs import plot_format
        from crossing.sim.robust_plot import render_robust

        outputs[args.plot] = render_robust(res, plot_format(args.plot))
    if outputs:
        from crossing import files

        files.write_outputs(outputs, [args.trajectory])
        for path in outputs:
            print(f"wrote {path}")
    return 0

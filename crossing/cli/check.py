"""``crossing check``: print the crossing analysis of a problem (no plan, no file).

The mechanism's mobility and idle motions (how many, which joints), then where the
problem's line meets the Type 2 locus, ``t_s``, the Type 1 margin, the terms
of the crossing condition, the required acceleration, and the design sensitivities.
First the two end poses are solved exactly as ``plan`` solves them (from the seed, within
the model's assembly and working modes): an end that ``plan`` would refuse is refused
here (exit 2, the same message), so a ``check`` that passes means the plan can start.
A path that never meets the locus is refused (exit 2, with the nearest locus point of the
reachable region) unless ``plan.method = quintic``, which plans it rest to rest: then
``check`` says so and exits 0. Exit 0.
"""

from __future__ import annotations


def _fmt_vec(v) -> str:
    import numpy as np

    return "(" + ", ".join(f"{x:.6g}" for x in np.atleast_1d(v)) + ")"


def _print_mechanism(problem, mech) -> None:
    """The problem, the mechanism's mobility, idle motions and (model files) assembly."""
    print(f"problem        {problem.name} (robot {mech.name})")
    print(
        f"mobility       {mech.mobility} (nv = {mech.nv} less {mech.n_rows} independent "
        f"closure rows of {sum(c.n_rows for c in mech.declared_closures)})"
    )
    print(f"idle motions   {mech.idle.describe()}")
    if getattr(mech, "assembly", None) is not None:  # a model file's seed, assembled
        print(f"assembly       {mech.assembly.describe()}")


def cmd_check(args) -> int:
    """Run ``crossing check`` from its parsed arguments; returns the exit code."""
    from crossing.analysis import analyse_crossing
    from crossing.errors import NotSingularError
    from crossing.path import LinePath
    from crossing.planning import _check_end_poses, build_mechanism
    from crossing.problem import load_problem

    problem = load_problem(args.problem, args.overrides)
    mech = build_mechanism(problem)
    import numpy as np

    path = LinePath(np.asarray(problem.path_start, float), np.asarray(problem.path_end, float))
    _check_end_poses(mech, path)  # what plan checks first (path.start, path.end)
    if "auto" in (problem.crossing_time, problem.crossing_speed):  # searched by plan
        problem = problem.with_overrides({"timing.crossing_speed": None})
    try:
        ana = analyse_crossing(mech, path, problem.crossing_speed)
    except NotSingularError as e:
        if "crossings" in e.data:  # meets it more than once
            raise
        from crossing.workspace_map import nearest_locus

        if problem.method != "quintic":  # the crossing laws need the crossing
            raise NotSingularError(f"{e}; {nearest_locus(problem)}", **e.data) from None
        _print_mechanism(problem, mech)  # quintic plans a path that misses the locus
        print(
            "crossing       none: the path does not meet the Type 2 locus; plan.method = "
            f"quintic plans it rest to rest ({nearest_locus(problem)})"
        )
        return 0
    names = mech.task_names
    _print_mechanism(problem, mech)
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
    if getattr(args, "timing", False):
        from crossing.cli.timing_check import print_timing_map

        return print_timing_map(problem, mech, path, ana, getattr(args, "plot", None))
    return 0

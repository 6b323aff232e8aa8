"""Thesis-table rows of the dynamic-parameter design (thesis 5.3.2, 6.3; issue 14).

Every "ours" is computed here by :mod:`crossing.design` (regressor, re-planned and
re-verified solutions); thesis values are typed from the thesis text with their section.
Rows use :func:`benchmarks.thesis.row` (quantity, thesis, ours, rel_diff, note).
"""

from __future__ import annotations

import numpy as np

import crossing
from benchmarks.thesis import row
from crossing import design as dz

#: bounds of the searches (stated in the rows)
M_CW = (0.0, 10.0)
R_BOUNDS = (0.0, 1.0)


def _printer(progress: bool):
    if not progress:
        return None
    import sys

    return lambda line: print(f"design: {line}", file=sys.stderr, flush=True)


def _cli_default_row() -> dict:
    """``crossing design paminsa_thesis --vary robot.m_cw=0:10``, run as the user runs it.

    A process of its own (``python -m crossing``): the benchmarks sit above the CLI and
    never import it (the ``bench`` verb imports them).
    """
    import json
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "design.json"
        args = ["design", "paminsa_thesis", "--vary", "robot.m_cw=0:10", "--out", str(out)]
        run = subprocess.run(
            [sys.executable, "-m", "crossing", *args], capture_output=True, text=True
        )
        rc = run.returncode
        if rc != 0 or not out.exists():
            raise RuntimeError(f"crossing design exited {rc}: {run.stderr.strip()[-300:]}")
        data = json.loads(out.read_text())
    first = run.stdout.splitlines()[0]
    window = (data.get("window") or {}).get("robot.m_cw")
    where = f"window of clean laws [{window[0]:.4g}, {window[1]:.4g}] kg" if window else "no window"
    return row(
        "CLI default design: m_cw farthest from the edges of the window of clean laws [kg]",
        None,
        data["optimum"]["robot.m_cw"] if data["found"] else None,
        f"`crossing design paminsa_thesis --vary robot.m_cw=0:10` (exit {rc}, objective "
        f"{data['objective']['name']}, {data['evaluations']} plans): '{first[:60]}...'; "
        f"the centre of the {where}",
    )


def _paminsa_rows(progress: bool) -> list[dict]:
    p = crossing.load_problem("paminsa_thesis")
    out = [_cli_default_row()]
    ana, rows, pi = dz.crossing_rows_of(p)
    xdd_28 = 0.3 * rows.required_acceleration(pi, p.crossing_speed)
    m557 = dz.value_for_acceleration(p, "robot.m_cw", -1.32583 / 0.3)
    out.append(
        row(
            "5.57 m_cw giving x_dd(ts) = -1.32583 m/s^2 [kg]",
            2.8,
            m557,
            f"the thesis used the prototype's 2.8 kg with its Lagrange model; ours needs "
            f"x_dd(ts) = {xdd_28:.4g} m/s^2 at 2.8 kg and reaches -1.32583 at {m557:.4f} kg "
            "(root of the regressor's linear dependence, re-analysed)",
        )
    )
    m_st, rms = dz.static_balance(p, "robot.m_cw", ["q1", "q2", "q3"])
    out.append(
        row(
            "6.3.1 static balancing counterweight m_cw [kg]",
            2.783,
            m_st,
            f"least squares of the rotary gravity torques (rms {rms:.1e} N m left)",
            decimals=3,
        )
    )
    res = dz.design(
        p,
        {"robot.m_cw": M_CW},
        "peak",
        "piecewise",
        actuators=["q1", "q2", "q3"],
        progress=_printer(progress),
    )
    feas = sorted(h["values"]["robot.m_cw"] for h in res.history if h["objective"] is not None)
    window = f"[{feas[0]:.4f}, {feas[-1]:.4f}] kg" if feas else "empty"
    out.append(
        row(
            "6.3.2 m_cw minimising the peak rotary torque [kg]",
            1.3,
            res.optimum["robot.m_cw"] if res.found else None,
            "the thesis optimises another motion (fig. 6.25, z = -0.7 m, no crossing); at "
            f"the 5.3.2.2 crossing the piecewise law is valid only for m_cw in {window} "
            f"(s_dd(ts) moves by about -31 1/s^2 per kg) and the peak falls toward its lower "
            f"edge ({res.evaluations} plans, bounds {M_CW[0]:g}-{M_CW[1]:g} kg)",
        )
    )
    if res.found and res.before:
        red = 100 * (1 - res.after / res.before)
        out.append(
            row(
                "6.3.2 peak rotary torque reduction vs 2.8 kg [%]",
                45.0,
                red,
                f"{res.before:.4g} -> {res.after:.4g} N m on the crossing motion; the thesis's "
                "'up to 45 %' is on its fig. 6.25 motion",
            )
        )
    win, seg = dz.law_acceleration_window(p, "polynomial")
    poly = dz.design(
        p, {"robot.m_cw": M_CW}, "added_mass", "polynomial", progress=_printer(progress), n_grid=5
    )
    if win is None:
        why = "no s_dd(ts) keeps the 8th-order law on the reachable line"
    else:
        ms = [dz.value_for_acceleration(p, "robot.m_cw", v) for v in win]
        why = (
            f"the law stays on the reachable line (s in [{seg[0]:.3f}, {seg[1]:.3f}]) only for "
            f"s_dd(ts) in [{win[0]:.4g}, {win[1]:.4g}] 1/s^2, i.e. m_cw in "
            f"[{min(ms):.4f}, {max(ms):.4f}] kg, where it still meets the locus again"
        )
    out.append(
        row(
            "5.58 smallest m_cw with a valid 8th-order law [kg]",
            None,
            poly.optimum["robot.m_cw"] if poly.found else None,
            ("none in 0-10 kg: " if not poly.found else "") + why + "; eq. 5.58 itself "
            "reaches x = -9.1 m ('cannot be reproduced by the prototype')",
        )
    )
    return out


def _five_bar_rows(progress: bool, quick: bool) -> list[dict]:
    f = crossing.load_problem("five_bar_thesis")
    keys = ["robot.r1", "robot.r2"] if quick else ["robot.r1", "robot.r2", "robot.r3", "robot.r4"]
    res = dz.design(
        f,
        dict.fromkeys(keys, R_BOUNDS),
        "peak",
        "polynomial",
        max_plans=20 if quick else 60,
        progress=_printer(progress),
    )
    shown = ", ".join(f"{k[6:]} = {v:.3f}" for k, v in res.optimum.items())
    out = [
        row(
            "5.3.1 five-bar: peak torque of the 8th-order law, best r_i [N m]",
            None,
            res.after,
            f"{', '.join(k[6:] for k in keys)} in [{R_BOUNDS[0]:g}, {R_BOUNDS[1]:g}] "
            f"(masses, inertias fixed): {shown}; {res.before:.4g} N m at r_i = 0.5 "
            f"({res.evaluations} plans, local search)",
        )
    ]
    mi = dz.motion_independence(f)
    L = f.robot_params["L2"]
    out.append(
        row(
            "5.3.1 five-bar: rank of the crossing form in the distal-link parameters",
            None,
            mi.rank,
            f"{len(mi.active)} parameters enter ({', '.join(mi.active)}); null direction "
            f"{np.round(mi.null[0], 4).tolist()} = +m and -m at C (I_zz = {L:g} mc_x): not "
            "physical, so n.Y vanishes for every motion only with mc_x = I_zz = 0 on both "
            "distal links (all their mass at B and D, no inertia about them)",
        )
    )
    return out


def rows(quick: bool = False, progress: bool = False) -> list[dict]:
    """Design rows of the thesis table (PAMINSA CLI default, 5.57, 6.3.1, 6.3.2, 5.58;
    five-bar); ``progress``: one line per plan on stderr."""
    return _paminsa_rows(progress) + _five_bar_rows(progress, quick)


if __name__ == "__main__":
    import sys

    for r in rows(quick="--quick" in sys.argv, progress=True):
        print(r)

"""The IPOPT progress printer reports every iteration it is asked to."""

from __future__ import annotations

import io

import casadi as ca

from crossing.nlp.progress import IterationPrinter


def test_one_line_per_iteration_with_the_objective():
    x = ca.MX.sym("x", 2)
    buf = io.StringIO()
    printer = IterationPrinter(2, 1, "rosenbrock", every=1, stream=buf)
    f = (x[0] - 1) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2
    opts = {"iteration_callback": printer, "ipopt.print_level": 0, "print_time": False}
    opts["ipopt.sb"] = "yes"
    solver = ca.nlpsol("s", "ipopt", {"x": x, "f": f, "g": x[0] + x[1]}, opts)
    solver(x0=[-1, 1], lbg=-10, ubg=10)
    lines = buf.getvalue().splitlines()
    # IPOPT calls back at iteration 0 too
    assert len(lines) == solver.stats()["iter_count"] + 1
    assert lines[0] == "rosenbrock: IPOPT iteration 1, objective 4"  # f(-1, 1) = 4

"""Progress lines on stderr for long NLP solves (an IPOPT iteration callback)."""

from __future__ import annotations

import sys
import time

import casadi as ca
import numpy as np

__all__ = ["IterationPrinter"]


class IterationPrinter(ca.Callback):
    """``iteration_callback`` of ``nlpsol``: one line every ``every`` IPOPT iterations.

    Each line gives the iteration and the objective (IPOPT's scaled value); after
    :meth:`start` with the row bounds, also the largest constraint violation and the
    seconds since the solve began.
    Keep a reference to the object for as long as the solver lives (CasADi does not).

    Args:
        nx: number of decision variables; ng: number of constraints.
        label: prefix of the lines; every: iterations between lines (0: silent, the
            iterations and the last violation are still recorded); after: seconds of a
            solve before the first line (short solves stay quiet).
    """

    def __init__(
        self, nx: int, ng: int, label: str, every: int = 25, stream=None, after: float = 0.0
    ):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.label, self.every, self.after = nx, ng, label, every, after
        self.stream = sys.stderr if stream is None else stream
        self.iteration = 0
        self.last_violation = float("nan")
        self._bounds = None
        self._t0 = time.perf_counter()
        self.construct(f"progress_{id(self)}", {})

    def start(self, lbg=None, ubg=None) -> None:
        """Reset the count before a solve; ``lbg``, ``ubg``: (ng,) row bounds (optional)."""
        self.iteration = 0
        self.last_violation = float("nan")
        self._bounds = None if lbg is None else (np.asarray(lbg), np.asarray(ubg))
        self._t0 = time.perf_counter()

    def get_n_in(self):
        """Inputs: the outputs of nlpsol."""
        return ca.nlpsol_n_out()

    def get_n_out(self):
        """One dummy output."""
        return 1

    def get_name_in(self, i):
        """Name of input i."""
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        """Name of the output."""
        return "ret"

    def get_sparsity_in(self, i):
        """Shapes of x, f, g, lam_x, lam_g (the rest empty)."""
        name = ca.nlpsol_out(i)
        if name == "f":
            return ca.Sparsity.scalar()
        if name in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if name in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        """Count the iteration; print every ``every`` (0: continue)."""
        self.iteration += 1
        names = ca.nlpsol_out()
        if self._bounds is not None:
            g = np.asarray(arg[names.index("g")]).ravel()
            lo, hi = self._bounds
            v = np.maximum(np.maximum(lo - g, g - hi), 0.0) if g.size else np.zeros(1)
            self.last_violation = float(np.max(v)) if v.size else 0.0
        if (
            self.every
            and self.iteration % self.every == 0
            and time.perf_counter() - self._t0 >= self.after
        ):
            f = float(arg[names.index("f")])
            line = f"{self.label}: IPOPT iteration {self.iteration}, objective {f:.6g}"
            if self._bounds is not None:
                line += (
                    f", constraint violation {self.last_violation:.3g}, "
                    f"{time.perf_counter() - self._t0:.1f} s"
                )
            print(line, file=self.stream, flush=True)
        return [0]

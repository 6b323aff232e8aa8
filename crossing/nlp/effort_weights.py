"""Per-actuator weights of the ``"effort"`` objective, and where they came from.

The NLPs' ``"effort"`` objective is ``integral sum_i w_i tau_i(t)^2 dt``. Actuators in
different units (the PAMINSA: three rotary motors in N m, a slider in N) make the plain
sum meaningless: the slider's ~300 N would dominate and the rotary efforts grow freely.
So, unless ``nlp.effort_weights`` gives them, the weights normalise each actuator by a
scale of its own:

* ``1 / limits.effort_i^2`` when ``limits.effort`` is given (each effort as a fraction of
  what its actuator can give);
* else ``1 / peak_i^2``, ``peak_i`` the largest ``|tau_i|`` of the NLP's warm-start law
  on its grid away from the crossing (each effort as a fraction of what the crossing law
  asks of that actuator), floored at :data:`PEAK_FLOOR` times the largest peak.

:func:`effort_weights` returns the (na,) weights and a :data:`SOURCES` label; the
fixed-path NLP (:mod:`crossing.nlp.fixed`) decides them from its warm start, the free
path takes those of its fixed-path warm start, so that both optimise the same objective.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "PEAK_FLOOR",
    "SOURCES",
    "effort_weights",
    "effort_weights_text",
    "weighted_effort_integral",
]

PEAK_FLOOR = 1e-3
"""Smallest peak scale of an actuator, as a fraction of the largest actuator's peak (an
actuator the warm law leaves idle would otherwise get an unbounded weight)."""
SOURCES = ("nlp.effort_weights", "limits.effort", "warm-start peaks")
"""Where the weights came from, as reported in ``extra["effort_weights_from"]``."""


def effort_weights(
    given, effort_limit: np.ndarray | None, warm_peaks: np.ndarray
) -> tuple[np.ndarray, str]:
    """(na,) weights ``w_i`` of ``integral sum_i w_i tau_i^2 dt`` and their source.

    Args:
        given: ``nlp.effort_weights``: None, a positive number, or (na,) positive numbers
            [1/(N m)^2 or 1/N^2].
        effort_limit: (na,) ``limits.effort`` [N m or N], or None.
        warm_peaks: (na,) largest ``|tau_i|`` of the warm-start law [N m or N].

    Returns:
        ``(weights (na,), source)``, ``source`` one of :data:`SOURCES`.
    """
    peaks = np.abs(np.asarray(warm_peaks, float).ravel())
    na = peaks.size
    if given is not None:
        return np.broadcast_to(np.asarray(given, float), (na,)).copy(), SOURCES[0]
    if effort_limit is not None:
        lim = np.broadcast_to(np.asarray(effort_limit, float), (na,))
        if np.all(np.isfinite(lim)) and np.all(lim > 0):
            return 1.0 / lim**2, SOURCES[1]
    top = float(np.max(peaks)) if na and np.all(np.isfinite(peaks)) else 0.0
    if top <= 0.0:
        return np.ones(na), SOURCES[2]
    return 1.0 / np.maximum(peaks, PEAK_FLOOR * top) ** 2, SOURCES[2]


def weighted_effort_integral(t: np.ndarray, tau: np.ndarray, weights) -> float:
    """``integral sum_i w_i tau_i^2 dt`` by the trapezoid rule on samples.

    Args:
        t: (N,) sample times [s].
        tau: (N, na) efforts [N m or N].
        weights: (na,) weights (None: all 1, the plain integral [N^2 m^2 s]).
    """
    tau = np.asarray(tau, float)
    w = np.ones(tau.shape[1]) if weights is None else np.asarray(weights, float)
    return float(np.trapezoid((tau**2) @ w, np.asarray(t, float)))


def effort_weights_text(extra: dict, traj) -> str:
    """``", weighted ... (weights from ...)"`` for an ``"effort"`` plan's message, else "".

    Also sets ``extra["effort_objective"]``: the weighted integral on the samples.
    """
    w = extra.get("effort_weights")
    if extra.get("objective") != "effort" or w is None:
        return ""
    extra["effort_objective"] = weighted_effort_integral(traj.t, traj.tau, w)
    ws = ", ".join(f"{v:.3g}" for v in w)
    return (
        f", objective integral sum w tau^2 = {extra['effort_objective']:.6g} (weights w = "
        f"{ws} from {extra['effort_weights_from']})"
    )

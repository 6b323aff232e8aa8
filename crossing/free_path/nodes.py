"""The free-path NLP's node functions: the closed-loop model at one node, in SX.

What is here:

* :func:`node_functions`: the residual rows of a regular node (closure, task, velocity,
  acceleration, balance) and of the crossing node (the same plus jerk, the Type 2
  condition ``S n = 0, Jc n = 0, |n| = 1`` and the L'Hopital row of the finite efforts),
  built from the symbolic twin (:mod:`crossing.nlp.symbolic`);
* :func:`locus_function`: ``det [Jc; S]``, whose sign tells the side of the Type 2 locus;
* the per-process cache of both, keyed by :func:`_fingerprint` (a digest of the model),
  and of their SX derivatives (:func:`_cached_node_calls`, through
  :mod:`crossing.free_path.derivatives`).

How the pieces of the free-path NLP connect (each module imports only those before it):
this module (node functions) -> :mod:`crossing.free_path.draft` (the unknowns, their
bounds, guess and scales) -> :mod:`crossing.free_path.rows` (the constraint rows and the
objective, which map these node functions over the nodes) ->
:mod:`crossing.free_path.solver` (IPOPT on the finished draft, its runner and cache);
:mod:`crossing.free_path.transcription` runs the steps in order.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict

import casadi as ca
import numpy as np

from crossing.free_path.derivatives import node_call
from crossing.nlp.symbolic import SymbolicMechanism, time_derivative

EXPAND_MAX_NV = 10
"""Largest tree (nv) planned as a small one: the locus-side rows (the determinant of an
nv x nv stack, in SX) and one stage at nlp.nodes; bigger trees (the PAMINSA, nv = 31)
start at 8 intervals (:mod:`crossing.free_path.pipeline`). Which graph is expanded to SX
is :data:`crossing.free_path.draft.WHOLE_SX_MAX_NV`."""
CACHE_SIZE = 8
"""Built free-path solvers (:mod:`crossing.free_path.solver`) and node functions (here)
kept per process, by structure."""
_NODE_FUNCTIONS: OrderedDict = OrderedDict()


def node_functions(sm: SymbolicMechanism) -> tuple[ca.Function, ca.Function]:
    """SX residual functions of a regular node and of the crossing node.

    Returns:
        ``F(q, qd, qdd, tau, lam, x, xd, xdd) -> (4 nv,)`` and
        ``Fx(q, qd, qdd, qddd, n, tau, lam, x, xd, xdd, xddd) -> (6 nv + 2,)``.
    """
    nv, nc, nt, na = sm.nv, sm.nc, sm.nt, sm.na
    q, qd, qdd, qddd, n = (ca.SX.sym(k, nv) for k in ("q", "qd", "qdd", "qddd", "n"))
    tau, lam = ca.SX.sym("tau", na), ca.SX.sym("lam", nc)
    x, xd, xdd, xddd = (ca.SX.sym(k, nt) for k in ("x", "xd", "xdd", "xddd"))
    cl, tk = sm.closure(q), sm.task(q)
    H = ca.jacobian(ca.vertcat(cl, tk), q)
    Jc = H[:nc, :]
    S = ca.DM(sm.S)
    z = ca.DM.zeros(nc)
    vel = ca.mtimes(H, qd)
    acc = time_derivative(vel, [(q, qd), (qd, qdd)])
    r = sm.rnea(q, qd, qdd)
    dyn = r - ca.mtimes(S.T, tau) - ca.mtimes(Jc.T, lam)
    common = [cl, tk - x, vel - ca.vertcat(z, xd), acc - ca.vertcat(z, xdd), dyn]
    F = ca.Function("node", [q, qd, qdd, tau, lam, x, xd, xdd], [ca.vertcat(*common)])
    jerk = time_derivative(acc, [(q, qd), (qd, qdd), (qdd, qddd)])
    sing = ca.vertcat(ca.mtimes(S, n), ca.mtimes(Jc, n), ca.dot(n, n) - 1.0)
    dr = time_derivative(r, [(q, qd), (qd, qdd), (qdd, qddd)])
    lim = ca.dot(n, ca.jtimes(ca.mtimes(Jc.T, lam), q, qd) - dr)
    Fx = ca.Function(
        "crossing_node",
        [q, qd, qdd, qddd, n, tau, lam, x, xd, xdd, xddd],
        [ca.vertcat(*common, jerk - ca.vertcat(z, xddd), sing, lim)],
    )
    return F, Fx


def _fingerprint(sm: SymbolicMechanism) -> str:
    """A digest of everything the symbolic twin is built from (tree, closures, tasks, S)."""
    h = hashlib.sha1()

    def feed(v):
        if isinstance(v, dict):
            for k in sorted(v):
                h.update(str(k).encode())
                feed(v[k])
        elif isinstance(v, list | tuple):
            for u in v:
                feed(u)
        elif isinstance(v, np.ndarray):
            h.update(np.ascontiguousarray(v, float).tobytes())
        else:
            h.update(repr(v).encode())

    feed(sm.desc)
    feed([(c.frame_a, c.frame_b, tuple(c.axes)) for c in sm.mech.closures])
    feed([(t.frame, t.kind) for t in sm.mech.tasks])
    feed(sm.S)
    return h.hexdigest()


def locus_function(sm: SymbolicMechanism) -> ca.Function:
    """``D(q) -> det [Jc; S]``: its sign tells the side of the Type 2 locus (SX).

    The stack is singular where a motion ``n`` with ``Jc n = 0`` and ``S n = 0`` exists
    (the crossing node's condition): locked actuators no longer hold the mechanism.
    """
    q = ca.SX.sym("q", sm.nv)
    H = ca.vertcat(ca.jacobian(sm.closure(q), q), ca.DM(sm.S))
    return ca.Function("locus_det", [q], [ca.det(H)])


def _cached_node_functions(sm: SymbolicMechanism, key: str):
    """``(F, Fx, D)`` of the model of fingerprint ``key``, cached.

    :func:`node_functions` and :func:`locus_function` (``D`` None above
    :data:`EXPAND_MAX_NV`: the locus-side rows are for small trees only).
    """
    if key not in _NODE_FUNCTIONS:
        D = locus_function(sm) if sm.nv <= EXPAND_MAX_NV else None
        _NODE_FUNCTIONS[key] = (*node_functions(sm), D)
        while len(_NODE_FUNCTIONS) > CACHE_SIZE:
            _NODE_FUNCTIONS.popitem(last=False)
    return _NODE_FUNCTIONS[key]


def _cached_node_calls(key: str, F, Fx, nt: int, p: int, dyn: tuple, has_T: bool):
    """The regular and crossing :class:`NodeCall` s (SX derivatives), cached."""
    k = (key, "calls", p, dyn, has_T)
    if k not in _NODE_FUNCTIONS:
        _NODE_FUNCTIONS[k] = (
            node_call(F, 5, nt, p, 3, dyn, has_T),
            node_call(Fx, 7, nt, p, 4, dyn, has_T),
        )
        while len(_NODE_FUNCTIONS) > CACHE_SIZE:
            _NODE_FUNCTIONS.popitem(last=False)
    return _NODE_FUNCTIONS[k]


def clear_node_cache() -> None:
    """Forget every node function and its derivatives (the next plan builds them again)."""
    _NODE_FUNCTIONS.clear()

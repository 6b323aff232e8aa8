"""Every call into Pinocchio goes through this module, so API drift lives in one place.

Tested with Pinocchio 4.1 (PyPI ``pin``). Frames are addressed by id; all Jacobians and
accelerations are returned in ``LOCAL_WORLD_ALIGNED`` (origin at the frame, axes of the
world), i.e. linear rows are the world velocity of the frame origin.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

__all__ = [
    "pin",
    "frame_id",
    "joint_id",
    "kinematics",
    "frame_pose",
    "frame_jacobian",
    "frame_classical_acceleration",
    "rnea",
    "rnea_derivatives",
    "mass_matrix",
    "nonlinear_effects",
    "energies",
]


def frame_id(model: pin.Model, name: str) -> int:
    """Id of frame ``name``; raises ``KeyError`` with the known names if absent."""
    if not model.existFrame(name):
        raise KeyError(f"no frame {name!r} in model; frames: {[f.name for f in model.frames]}")
    return model.getFrameId(name)


def joint_id(model: pin.Model, name: str) -> int:
    """Id of joint ``name``; raises ``KeyError`` with the known names if absent."""
    if not model.existJointName(name):
        raise KeyError(f"no joint {name!r} in model; joints: {list(model.names)}")
    return model.getJointId(name)


def kinematics(model: pin.Model, data: pin.Data, q: np.ndarray) -> None:
    """Placements of joints and frames and the joint Jacobians at ``q`` (nq,)."""
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)


def frame_pose(data: pin.Data, fid: int) -> tuple[np.ndarray, np.ndarray]:
    """(position (3,) [m], rotation (3, 3)) of a frame; needs :func:`kinematics` first."""
    M = data.oMf[fid]
    return M.translation.copy(), M.rotation.copy()


def frame_jacobian(model: pin.Model, data: pin.Data, fid: int) -> np.ndarray:
    """(6, nv) Jacobian [linear; angular] of a frame in LOCAL_WORLD_ALIGNED."""
    return pin.getFrameJacobian(model, data, fid, LWA)


def frame_classical_acceleration(
    model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, a: np.ndarray
) -> None:
    """Run forward kinematics at (q, v, a); then read accelerations with :func:`frame_acc`."""
    pin.forwardKinematics(model, data, q, v, a)


def frame_acc(model: pin.Model, data: pin.Data, fid: int) -> np.ndarray:
    """(6,) classical acceleration [linear; angular] of a frame in LOCAL_WORLD_ALIGNED."""
    return pin.getFrameClassicalAcceleration(model, data, fid, LWA).vector.copy()


def rnea(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, a: np.ndarray):
    """Tree inverse dynamics (nv,): joint efforts of the *open* tree [N m or N]."""
    return pin.rnea(model, data, q, v, a).copy()


def rnea_derivatives(model: pin.Model, data: pin.Data, q, v, a):
    """(dtau/dq, dtau/dv, dtau/da), each (nv, nv), of the tree inverse dynamics."""
    pin.computeRNEADerivatives(model, data, q, v, a)
    M = data.M.copy()
    M = np.triu(M) + np.triu(M, 1).T
    return data.dtau_dq.copy(), data.dtau_dv.copy(), M


def mass_matrix(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """(nv, nv) joint-space mass matrix of the tree, symmetrised."""
    M = pin.crba(model, data, q)
    return np.triu(M) + np.triu(M, 1).T


def nonlinear_effects(model: pin.Model, data: pin.Data, q, v) -> np.ndarray:
    """(nv,) Coriolis, centrifugal and gravity efforts of the tree."""
    return pin.nonLinearEffects(model, data, q, v).copy()


def energies(model: pin.Model, data: pin.Data, q, v) -> tuple[float, float]:
    """(kinetic [J], potential [J]) energy of the tree at (q, v)."""
    kin = pin.computeKineticEnergy(model, data, q, v)
    pot = pin.computePotentialEnergy(model, data, q)
    return float(kin), float(pot)

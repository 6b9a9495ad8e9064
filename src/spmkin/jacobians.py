"""Joint axes, velocity matrices, dexterity and singularity measures.

Velocity equation ``A @ omega = B @ dtheta1`` with row K of ``A`` equal to ``(w_K x v_K)^T``
and ``B = diag((u_K x w_K) . v_K)``; ``J = inv(A) @ B``. ``det(A) = 0`` is a parallel
(type-2) singularity, ``det(B) = 0`` a serial (type-1) one.
"""

from __future__ import annotations

import numpy as np

from .design import Design
from .errors import InputError
from .rotations import as_rotation


def _theta1_for(design: Design, R: np.ndarray, theta1) -> np.ndarray:
    if theta1 is None:
        from .inverse import inverse_kinematics

        return inverse_kinematics(design, R).theta1
    t1 = np.asarray(theta1, dtype=float)
    if t1.shape[-1:] != (3,):
        raise InputError(f"theta1 must have shape (..., 3), got {t1.shape}")
    return t1


def joint_axes(design: Design, R, theta1=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The unit joint axes ``u``, ``w``, ``v`` of the three legs.

    Parameters
    ----------
    design : Design
    R : array_like, shape (..., 3, 3)
        Platform rotations.
    theta1 : array_like, shape (..., 3), optional
        Actuated angles (rad); by default those of the inverse kinematics in the design's
        working mode.

    Returns
    -------
    u, w, v : ndarray, each shape (..., 3, 3)
        Row K is the axis of leg K in the base frame: actuated (``u_K``), first passive
        (``w_K``) and platform (``v_K``) joint.
    """
    R = as_rotation(R)
    t1 = _theta1_for(design, R, theta1)
    shape = np.broadcast_shapes(R.shape[:-2], t1.shape[:-1])
    w = design.intermediate_axes(t1)
    v = np.einsum("...ij,kj->...ki", R, design.platform_axes)
    u = np.broadcast_to(design.base_axes, shape + (3, 3))
    return u, np.broadcast_to(w, shape + (3, 3)), np.broadcast_to(v, shape + (3, 3))


def velocity_matrices(design: Design, R, theta1=None) -> tuple[np.ndarray, np.ndarray]:
    """The matrices ``A`` and ``B`` of ``A @ omega = B @ dtheta1`` (omega in the base frame).

    Returns
    -------
    A : ndarray, shape (..., 3, 3)
        Row K is ``(w_K x v_K)^T``.
    B : ndarray, shape (..., 3, 3)
        ``diag((u_K x w_K) . v_K)``.
    """
    u, w, v = joint_axes(design, R, theta1)
    A = np.cross(w, v)
    b = np.einsum("...ki,...ki->...k", np.cross(u, w), v)
    B = b[..., :, None] * np.eye(3)
    return A, B


def jacobian(design: Design, R, theta1=None) -> np.ndarray:
    """``J = inv(A) @ B`` (..., 3, 3): actuated rates (rad/s) to omega (rad/s); NaN where A is
    singular."""
    A, B = velocity_matrices(design, R, theta1)
    out = np.full(A.shape, np.nan)
    good = np.abs(np.linalg.det(A)) > 1e-300
    if good.any():
        out[good] = np.linalg.solve(A[good], B[good])
    return out


def _inverse_condition(M: np.ndarray) -> np.ndarray:
    s = np.linalg.svd(M, compute_uv=False)
    with np.errstate(invalid="ignore", divide="ignore"):
        eta = s[..., -1] / s[..., 0]
    return np.where(s[..., 0] > 0, eta, 0.0)


def dexterity(design: Design, R, theta1=None) -> np.ndarray:
    """``eta = 1 / cond(J)`` (2-norm), in [0, 1]; 0 at a serial or parallel singularity.

    Shape (...). Computed as ``1 / cond(inv(B) @ A)`` so it stays finite where A is singular.
    """
    A, B = velocity_matrices(design, R, theta1)
    b = np.diagonal(B, axis1=-2, axis2=-1)
    serial = np.any(np.abs(b) < 1e-300, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        M = A / np.where(serial[..., None], 1.0, b)[..., :, None]
    return np.where(serial, 0.0, _inverse_condition(M))


def parallel_dexterity(design: Design, R, theta1=None) -> np.ndarray:
    """``eta_A = 1 / cond(A)`` in [0, 1] (the paper's Fig. 2 map); 0 at a parallel singularity.
    Shape (...)."""
    A, _ = velocity_matrices(design, R, theta1)
    return _inverse_condition(A)


def serial_measure(design: Design, R, theta1=None) -> np.ndarray:
    """``min_K |(u_K x w_K) . v_K| / sin(alpha1) sin(alpha2)`` in [0, 1]: 0 at a serial
    singularity of some leg. Shape (...)."""
    _, B = velocity_matrices(design, R, theta1)
    b = np.abs(np.diagonal(B, axis1=-2, axis2=-1))
    return b.min(axis=-1) / (np.sin(design.alpha1) * np.sin(design.alpha2))

"""Forward kinematics with a fourth sensor on a passive joint (the paper's section 4).

With ``theta2_L`` known (case 1, eqs. 10-11), the two closure equations are linear in
``(cos theta3_L, sin theta3_L)``; with ``theta3_L`` known (case 2, eqs. 12-13) they are linear in
``(cos theta2_L, sin theta2_L)``. Either way a 2x2 linear system and one ``atan2`` give the
unique orientation: no polynomial, no assembly-mode choice. Legs B and C are handled by taking
them as the leading leg (relabelling).

The closed form is only as good as its 2x2 system: ``condition = |det| / (|row1| |row2|)``, the
sine of the angle between the two equations' lines, is 1 when they cross at right angles and 0
where the closed form breaks down (e.g. ``theta2_L`` on any design with alpha2 = 90 deg).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from ._vec3 import unpack
from .closure import (
    closure_residual,
    equations_at_x,
    equations_at_y,
    io_coefficients,
    rotation_from_leading,
)
from .design import Design
from .errors import InputError, reasons_where
from .forward import as_actuated
from .sensors import PASSIVE, parse_sensor

RED_OK = 0
RED_ILL_POSED = 1
RED_INCONSISTENT = 2
_BAD_INPUT = 3  # a non-finite reading: raised as an exception, never returned

#: Default smallest accepted ``condition`` of the 2x2 system: below it sensor noise is
#: amplified more than about 20 times (with noisy readings an ill-posed system shows a
#: condition of the order of the noise, not 0).
MIN_CONDITION = 0.05
#: Default largest accepted closure residual of the estimate (readings that no pose explains).
MAX_RESIDUAL = 0.05


@njit(cache=True)
def _redundant_sample(u, m, um, vp, link, pairs, frames, lead, joint, theta1, values, n,
                      min_condition, max_residual, frame, E, out):
    """Sample n; fills out[n] = (R row-major, condition, residual); returns the status."""
    th = (theta1[n, 0], theta1[n, 1], theta1[n, 2])
    value = values[n]
    if not (math.isfinite(th[0]) and math.isfinite(th[1]) and math.isfinite(th[2])
            and math.isfinite(value)):
        out[n] = math.nan
        return _BAD_INPUT
    io_coefficients(u, m, um, link, pairs, lead, th, frame, E)
    c = math.cos(value)
    s = math.sin(value)
    # each equation as a cos(z) + b sin(z) + r = 0 in the unknown angle z
    if joint == 2:  # x known (paper eqs. 1-2)
        a1, b1, r1, a2, b2, r2 = equations_at_x(E, c, s)
    else:  # y known (paper eq. 12)
        a1, b1, r1, a2, b2, r2 = equations_at_y(E, c, s)
    det = a1 * b2 - a2 * b1
    scale = math.sqrt((a1 * a1 + b1 * b1) * (a2 * a2 + b2 * b2))
    condition = abs(det) / scale if scale > 0.0 else 0.0
    if det == 0.0 or not condition >= min_condition:
        out[n] = math.nan
        out[n, 9] = condition
        return RED_ILL_POSED
    cz = (b1 * r2 - b2 * r1) / det
    sz = -(a1 * r2 - a2 * r1) / det
    # atan2 of the paper's eqs. (11) and (13), taken as a direction in the plane
    nz = math.sqrt(cz * cz + sz * sz)
    if nz == 0.0:  # both equations are satisfied by no direction: nothing to normalise
        out[n] = math.nan
        out[n, 9] = condition
        return RED_INCONSISTENT
    if joint == 2:
        cx, sx, cy, sy = c, s, cz / nz, sz / nz
    else:
        cx, sx, cy, sy = cz / nz, sz / nz, c, s
    r = rotation_from_leading(frame, link, frames, lead, cx, sx, cy, sy)
    for i in range(9):
        out[n, i] = r[i]
    residual = closure_residual(r, u, m, um, vp, link, th)
    out[n, 9] = condition
    out[n, 10] = residual
    if not residual <= max_residual:
        return RED_INCONSISTENT
    return RED_OK


@njit(cache=True)
def _redundant_serial(P, lead, joint, theta1, value, min_condition, max_residual, out):
    u, m, um, vp, link, _wm, pairs, frames = unpack(P)
    frame = np.empty((3, 3))
    E = np.empty((2, 3, 3))
    bad = 0
    for n in range(theta1.shape[0]):
        st = _redundant_sample(
            u, m, um, vp, link, pairs, frames, lead, joint, theta1, value, n, min_condition,
            max_residual, frame, E, out)
        out[n, 11] = st
        bad += st == _BAD_INPUT
    return bad


@njit(cache=True, parallel=True)
def _redundant_parallel(P, lead, joint, theta1, value, min_condition, max_residual, out):
    u, m, um, vp, link, _wm, pairs, frames = unpack(P)
    n_total = theta1.shape[0]
    chunk = 1024
    bad = 0
    for c in prange((n_total + chunk - 1) // chunk):
        frame = np.empty((3, 3))
        E = np.empty((2, 3, 3))
        for n in range(c * chunk, min(n_total, (c + 1) * chunk)):
            st = _redundant_sample(
                u, m, um, vp, link, pairs, frames, lead, joint, theta1, value, n,
                min_condition, max_residual, frame, E, out)
            out[n, 11] = st
            bad += st == _BAD_INPUT
    return bad


PARALLEL_THRESHOLD = 4096


@dataclass(slots=True)
class RedundantFKSolution:
    """Result of :func:`forward_kinematics_redundant` (views of one result buffer).

    Attributes
    ----------
    R : ndarray, shape (..., 3, 3)
        The platform rotation; NaN where the closed form is ill-posed.
    status : ndarray of int8, shape (...)
        0 ok, 1 ill-posed (``condition < min_condition``), 2 inconsistent readings (the
        estimate's closure residual exceeds ``max_residual``).
    condition : ndarray, shape (...)
        ``|det| / (|row1| |row2|)`` of the 2x2 system, in [0, 1].
    residual : ndarray, shape (...)
        Largest loop-closure error ``|w_K . v_K - cos(alpha2)|`` of the estimate over the three
        legs (zero for exact readings; grows with sensor noise).
    sensor : str
        The passive-joint sensor used.
    """

    buffer: np.ndarray  # (..., 12): R row-major, condition, residual, status
    sensor: str
    min_condition: float = MIN_CONDITION

    @property
    def R(self) -> np.ndarray:
        return self.buffer[..., :9].reshape(self.buffer.shape[:-1] + (3, 3))

    @property
    def condition(self) -> np.ndarray:
        return self.buffer[..., 9]

    @property
    def residual(self) -> np.ndarray:
        return self.buffer[..., 10]

    @property
    def status(self) -> np.ndarray:
        return self.buffer[..., 11].astype(np.int8)

    @property
    def ok(self) -> np.ndarray:
        return self.status == RED_OK

    @property
    def reason(self) -> np.ndarray:
        """(...) str: why a sample failed, "" where it is ok."""
        def describe(idx):
            if self.status[idx] == RED_ILL_POSED:
                return (f"ill-posed: {self.sensor} closed form has condition "
                        f"{self.condition[idx]:.3g} < {self.min_condition:g}")
            return f"inconsistent readings: closure residual {self.residual[idx]:.3g}"

        return reasons_where(self.status != RED_OK, describe)


def forward_kinematics_redundant(
    design: Design,
    theta1,
    sensor: str,
    value,
    *,
    min_condition: float = MIN_CONDITION,
    max_residual: float = MAX_RESIDUAL,
) -> RedundantFKSolution:
    """Closed-form forward kinematics from the three actuated angles and one passive joint.

    Parameters
    ----------
    design : Design
    theta1 : array_like, shape (..., 3)
        Actuated angles theta1A, theta1B, theta1C (rad).
    sensor : str
        The passive joint read: one of ``theta2A theta2B theta2C theta3A theta3B theta3C``
        (``theta2A`` is the paper's case 1, ``theta3A`` its case 2).
    value : array_like, shape (...)
        The reading of that joint (rad); broadcast against ``theta1[..., 0]``.
    min_condition : float
        Samples whose 2x2 system has a smaller ``condition`` are reported ill-posed.
    max_residual : float
        Samples whose estimate leaves a larger closure residual are reported inconsistent.

    Returns
    -------
    RedundantFKSolution
    """
    code = _PASSIVE_CODES.get(sensor)
    if code is None:
        info = parse_sensor(sensor)  # raises for an unknown name
        raise InputError(f"{info.name} is an actuated joint; give a passive one "
                         "(theta2X, theta3X)")
    t1 = np.asarray(theta1, dtype=float)
    val = np.asarray(value, dtype=float)
    if t1.ndim < 1 or t1.shape[-1] != 3:
        raise InputError(f"theta1 must have shape (..., 3) (legs A, B, C), got {t1.shape}")
    shape = t1.shape[:-1]
    if val.shape != shape:
        try:
            shape = np.broadcast_shapes(shape, val.shape)
        except ValueError:
            raise InputError(f"{sensor} of shape {val.shape} does not broadcast with theta1 "
                             f"of shape {t1.shape}") from None
        t1 = np.broadcast_to(t1, shape + (3,))
        val = np.broadcast_to(val, shape)
    t1f = np.ascontiguousarray(t1).reshape(-1, 3)
    vf = np.ascontiguousarray(val).reshape(-1)
    out = np.empty(shape + (12,))  # R row-major, condition, residual, status
    run = _redundant_parallel if vf.shape[0] >= PARALLEL_THRESHOLD else _redundant_serial
    bad = run(design.kernel_params.packed, code[0], code[1], t1f, vf, float(min_condition),
              float(max_residual), out.reshape(-1, 12))
    if bad:
        as_actuated(t1)  # raises, naming the first non-finite actuated angle
        idx = tuple(int(i) for i in np.argwhere(~np.isfinite(val))[0])
        raise InputError(f"{sensor} must be finite: value {float(val[idx])!r} at index {idx}")
    return RedundantFKSolution(out, sensor, float(min_condition))


#: sensor name -> (leading leg, joint) of the passive joints
_PASSIVE_CODES = {name: (parse_sensor(name).leg, parse_sensor(name).joint) for name in PASSIVE}

"""The Cramer-Rao bound of the orientation from a set of joint sensors, and which sensor sets
are safe at a pose.

With independent normal sensor noise ``sigma_i`` and the joint-angle derivatives ``D_i =
d theta_i / d omega`` (:mod:`._sensitivity`), the Fisher information of the rotation error
(base frame) is ``sum_i D_i^T D_i / sigma_i^2`` and the bound is its inverse. With the three
actuated sensors only it blows up at a parallel singularity (``D = inv(B) A`` is singular); a
passive sensor adds a row that is not.

Examples
--------
Near the haptic design's central singularity the three actuated sensors say little about the
orientation; a fourth on theta3A restores it (bounds in deg for 0.04 deg noise):

>>> import numpy as np, spmkin
>>> d = spmkin.Design.preset("haptic")
>>> R = d.central_rotation(np.radians(49.0))
>>> sig = np.radians(0.04)
>>> bool(np.degrees(rms_bound(crb(d, R, spmkin.ACTUATED, sig))) > 1.0)
True
>>> bool(np.degrees(rms_bound(crb(d, R, spmkin.ACTUATED + ("theta3A",), sig))) < 0.1)
True
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._kernels.sensitivity import sensitivities_batch
from ..boundary import MAX_SIGMA as MAX_SIGMA  # re-exported: the one meaning
from ..boundary import MIN_SIGMA as MIN_SIGMA
from ..boundary import as_limit, as_sigma
from ..design import Design
from ..errors import InputError, UnreachableError
from ..inverse import working_mode_array
from ..redundant import forward_kinematics_redundant
from ..rotations import as_rotation
from ..sensors import ACTUATED, ALL_SENSORS, PASSIVE
from ..sensors import sensor_indices as sensor_indices  # re-exported
from ..sensors import sensor_names as sensor_names
from ..status import OK


def joint_sensitivities(design: Design, R, working_mode=None):
    """All nine joint angles and their derivatives with respect to the platform rotation.

    Returns
    -------
    angles : ndarray (..., 9)
        theta1A..C, theta2A..C, theta3A..C (rad).
    D : ndarray (..., 9, 3)
        ``d angle / d omega`` (omega in the base frame, rad/rad).
    ok : ndarray (...) bool
        Reachable, in the working mode.

    Examples
    --------
    The angles are those of the inverse kinematics; ``D`` is their derivative:

    >>> import numpy as np, spmkin
    >>> from scipy.spatial.transform import Rotation
    >>> d = spmkin.Design.preset("haptic")
    >>> R = d.central_rotation(np.radians(30.0))
    >>> angles, D, ok = joint_sensitivities(d, R)
    >>> angles.shape, D.shape, bool(ok)
    ((9,), (9, 3), True)
    >>> bool(np.allclose(angles, spmkin.inverse_kinematics(d, R).joints))
    True
    >>> h = 1e-7  # a small turn about the base x axis
    >>> moved, _, _ = joint_sensitivities(d, Rotation.from_rotvec([h, 0, 0]).as_matrix() @ R)
    >>> bool(np.allclose((moved - angles) / h, D[:, 0], atol=1e-5))
    True
    """
    R = as_rotation(R)
    shape = R.shape[:-2]
    flat = np.ascontiguousarray(R.reshape(-1, 3, 3))
    n = flat.shape[0]
    wm = working_mode_array(design, working_mode, shape).reshape(-1, 3)
    angles = np.empty((n, 9))
    D = np.empty((n, 9, 3))
    status = np.empty(n, np.int8)
    det = np.empty(n)
    sensitivities_batch(design.kernel_params.packed, flat, wm, angles, D, status, det)
    ok = status == OK
    angles[~ok] = np.nan
    D[~ok] = np.nan
    return angles.reshape(shape + (9,)), D.reshape(shape + (9, 3)), ok.reshape(shape)


def crb(design: Design, R, sensors: Sequence[str], sigma, *,
        unreachable: str = "raise") -> np.ndarray:
    """Cramer-Rao lower bound (..., 3, 3) on the covariance of the rotation error (rad^2, base
    frame) from the named sensors with noise ``sigma`` (rad; scalar or per-sensor mapping).

    Entries are ``inf`` where the sensors do not determine the orientation to first order,
    that is where the Fisher information is singular to rounding (its smallest singular value
    below ``1e-14`` times its largest): the three actuated sensors exactly at a parallel
    singularity. Close to one the bound is finite but huge, and it is the honest bound there:
    at ``Design.preset("haptic").central_rotation(np.radians(50))``, about 8e-7 rad from the
    central singularity (at phi = 49.99995924 deg), the three actuated sensors with 0.04 deg
    noise give a trace of about 1.3e9 deg^2. ``sensors`` may be the readings mapping itself
    (its keys are used).

    Parameters
    ----------
    design : Design
    R : array_like, shape (..., 3, 3)
        Poses (platform rotations).
    sensors : sequence of str, or mapping keyed by sensor names
        Three or more distinct sensors.
    sigma : float or mapping
        The noise of every sensor (rad), or one per sensor.
    unreachable : {"raise", "nan"}
        What a pose the design cannot reach in its working mode gives: ``"raise"`` (default)
        an :class:`~spmkin.errors.UnreachableError` naming the first such index; ``"nan"`` a
        NaN bound for that pose (for a batch that is masked afterwards, as
        :func:`safe_sensors` does with the ``ok`` of :func:`joint_sensitivities`).

    Raises
    ------
    UnreachableError
        With ``unreachable="raise"``, if a pose is unreachable (naming its index).
    InputError
        For a bad design, sensor set, sigma, rotation or ``unreachable``.

    Examples
    --------
    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> cov = crb(d, d.central_rotation(0.5), ("theta1A", "theta1B", "theta1C", "theta3A"), 1e-3)
    >>> cov.shape, bool(np.all(np.isfinite(cov)))
    ((3, 3), True)
    >>> R = d.central_rotation(np.radians([49.99995923816225, 50.0]))
    >>> np.isfinite(np.trace(crb(d, R, spmkin.ACTUATED, 1e-3), axis1=-2, axis2=-1)).tolist()
    [False, True]
    >>> crb(d, np.stack([R[0], np.eye(3)]), spmkin.ACTUATED, 1e-3)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.UnreachableError: Expected R reachable by haptic ..., got pose (1,) unreachable...
    >>> bool(np.isnan(crb(d, np.eye(3), spmkin.ACTUATED, 1e-3, unreachable="nan")).all())
    True
    """
    if not isinstance(design, Design):
        raise InputError(f"Expected design as a spmkin.Design, got {type(design).__name__}")
    if unreachable not in ("raise", "nan"):
        raise InputError(f"Expected unreachable as 'raise' or 'nan', got {unreachable!r}")
    sensors = sensor_names(sensors)
    if len(sensors) < 3:
        raise InputError(f"Expected three or more sensors (three unknown angles), got "
                         f"{list(sensors)}")
    idx = sensor_indices(sensors)
    sig = as_sigma(sigma, sensors)
    _, D, ok = joint_sensitivities(design, R)
    if unreachable == "raise" and not np.all(ok):
        where = tuple(int(i) for i in np.argwhere(~np.asarray(ok))[0])
        raise UnreachableError(f"Expected R reachable by {design.name} in its working mode "
                               f"(a bound needs a pose), got pose {where} unreachable (use "
                               "unreachable='nan' for a NaN bound there)")
    Ds = D[..., idx, :] / sig[:, None]
    info = np.einsum("...ki,...kj->...ij", Ds, Ds)
    out = np.full(info.shape, np.nan)
    if ok.any():
        good_info = info[ok]
        s = np.linalg.svd(good_info, compute_uv=False)
        well = s[..., -1] > 1e-14 * s[..., 0]
        inv = np.full(good_info.shape, np.inf)
        if well.any():
            inv[well] = np.linalg.inv(good_info[well])
        out[ok] = inv
    return out


def rms_bound(cov: np.ndarray) -> float:
    """The RMS geodesic error the bound allows over a set of poses: ``sqrt(mean(trace))``.

    Examples
    --------
    The RMS error (deg) the bound allows for readings with 0.04 deg noise, at two poses:

    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> R = d.central_rotation(np.radians([30.0, 40.0]))
    >>> cov = crb(d, R, ("theta1A", "theta1B", "theta1C", "theta3A"), np.radians(0.04))
    >>> round(float(np.degrees(rms_bound(cov))), 4)
    0.0523
    """
    return float(np.sqrt(np.mean(np.trace(cov, axis1=-2, axis2=-1))))


def safe_sensors(design: Design, R, *, min_condition: float = 1e-2,
                 max_gain: float = 50.0) -> dict[str, np.ndarray]:
    """Which solvers are safe at poses R (...): ``{solver: (...) bool}``.

    ``"fk3"``: the 3-sensor FKM, safe where its bound's RMS gain (geodesic error over sensor
    noise) is at most ``max_gain``; each passive sensor name: its closed form, safe where its
    2x2 condition is at least ``min_condition``; ``"mle:<sensors>"``: the maximum-likelihood
    estimate with the three actuated sensors and that passive one, by the same gain rule.

    Examples
    --------
    At the haptic design's central singularity (phi = 50 deg) the 3-sensor FKM is not safe; a
    fourth sensor on theta3A is:

    >>> import numpy as np, spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> safe = safe_sensors(d, d.central_rotation(np.radians([30.0, 50.0])))
    >>> safe["fk3"].tolist(), safe["theta3A"].tolist(), safe["mle:theta3A"].tolist()
    ([True, False], [True, True], [True, True])
    >>> len(safe)  # fk3, and each of the six passive joints alone and with theta1A-C
    13
    """
    min_condition = as_limit(min_condition, "min_condition", allow_zero=True, allow_inf=True)
    max_gain = as_limit(max_gain, "max_gain", allow_inf=True)
    angles, _, ok = joint_sensitivities(design, R)
    out: dict[str, np.ndarray] = {}
    gain3 = np.sqrt(np.trace(crb(design, R, ACTUATED, 1.0, unreachable="nan"), axis1=-2,
                            axis2=-1))
    out["fk3"] = ok & (gain3 <= max_gain)
    for sensor in PASSIVE:
        i = ALL_SENSORS.index(sensor)
        t1 = np.where(ok[..., None], angles[..., :3], 0.0)
        cond = forward_kinematics_redundant(design, t1, sensor, np.where(ok, angles[..., i], 0),
                                            min_condition=0.0).condition
        out[sensor] = ok & (cond >= min_condition)
        gain = np.sqrt(np.trace(crb(design, R, ACTUATED + (sensor,), 1.0, unreachable="nan"),
                                axis1=-2, axis2=-1))
        out[f"mle:{sensor}"] = ok & (gain <= max_gain)
    return out

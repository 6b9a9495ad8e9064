"""Simulated as-built devices and their logs, to test and to plan a calibration.

:func:`perturbed` draws an as-built SPM around a drawing: every chart coordinate of
:mod:`.model` (the nine encoder offsets, both link angles, the tilts of every axis and the
azimuth of every proximal link) gets an independent normal error of standard deviation
``scale``. The device is then described in its *device frames* (the gauge rule of
:mod:`.model`: ``u_A`` and the plane of ``u_A, u_B`` (for a coaxial base: the zero of encoder
theta1A), ``v_A^P`` and the plane of ``v_A^P, v_B^P`` are the drawing's), since no reading of
the device can tell other frames apart; the drawing-frame description is kept too.

:func:`simulate_log` gives the readings of a device along random or planned poses, with normal
noise and optional quantisation to counts per turn, and optional outlier poses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..design import Design
from ..errors import InputError
from ..fusion import crb
from ..inverse import inverse_kinematics
from ..rotations import as_rotation
from ..sensors import ACTUATED, ALL_SENSORS, readings_from_joints
from .checks import count, real_in, seed_value
from .model import ALL_PARAMETERS, Chart, frame_rotated, rodrigues

DEFAULT_SENSORS = ACTUATED + ("theta2A", "theta3A")


@dataclass(frozen=True)
class AsBuilt:
    """A simulated as-built device.

    Attributes
    ----------
    design : Design
        The true device in its device frames (what a calibration can identify).
    drawing_frames : Design
        The same device in the drawing's frames.
    nominal : Design
    truth : dict name -> value (rad)
        Every parameter of the chart (with the azimuths folded into the offsets of theta1) in
        device frames.
    scale : float
    seed : int

    Examples
    --------
    >>> a = perturbed(Design.preset("haptic"), math.radians(0.2), seed=3)
    >>> sorted(a.truth)[:2], a.nominal.name
    (['alpha1_A', 'alpha1_B'], 'haptic')
    """

    design: Design
    drawing_frames: Design
    nominal: Design
    truth: dict
    scale: float
    seed: int


def device_frames(nominal: Design, device: Design) -> Design:
    """``device`` described in its device frames (see the module docstring).

    Examples
    --------
    >>> import math
    >>> a = perturbed(Design.preset("haptic"), math.radians(0.3), seed=0)
    >>> import numpy as np
    >>> bool(np.allclose(a.design.base_axes[0], [1, 0, 0]))
    True
    """
    from scipy.optimize import least_squares  # core, loaded on first use (start-up time)

    chart = Chart(nominal)
    base = ["tilt1_uA", "tilt2_uA", "offset_theta1A" if nominal.is_coaxial else "tilt1_uB"]
    held = [ALL_PARAMETERS.index(n) for n in base + ["tilt1_vA", "tilt2_vA", "tilt1_vB"]]

    def fun(q):
        d = frame_rotated(device, base=rodrigues(q[:3]), platform=rodrigues(q[3:]))
        return chart.coordinates(d)[held]

    sol = least_squares(fun, np.zeros(6), xtol=1e-15, ftol=1e-15, gtol=1e-15)
    return frame_rotated(device, base=rodrigues(sol.x[:3]), platform=rodrigues(sol.x[3:]))


def perturbed(design: Design, scale: float, seed: int = 0) -> AsBuilt:
    """An as-built device: every link angle, axis, azimuth and offset off by ~``scale`` rad.

    Parameters
    ----------
    design : Design
        The drawing.
    scale : float
        Standard deviation of every error (rad).
    seed : int

    Examples
    --------
    >>> import math
    >>> a = perturbed(Design.preset("haptic"), math.radians(0.2), seed=3)
    >>> abs(math.degrees(a.truth["alpha2_B"] - math.radians(105))) < 1.0
    True
    """
    if not isinstance(design, Design):
        raise InputError(f"Expected design as a spmkin.Design, got {type(design).__name__}")
    scale = real_in(scale, "scale (rad)", 0.0, math.pi)
    seed = count(seed, "seed", 0)
    rng = np.random.default_rng(seed)
    full = Chart(design, azimuth=(True, True, True))
    x = rng.normal(scale=scale, size=30)
    raw = full.design(x, name=f"{design.name}-as-built-{seed}")
    dev = device_frames(design, raw)
    chart = Chart(design)
    xd = chart.coordinates(dev)
    truth = {n: chart.nominal_value(n) + float(xd[i]) for i, n in enumerate(ALL_PARAMETERS)
             if not n.startswith("azimuth")}
    return AsBuilt(dev, raw, design, truth, float(scale), int(seed))


def random_poses(design: Design, n: int, seed=0, *, sensors: Sequence[str] = DEFAULT_SENSORS,
                 spread: float = 0.45, max_gain: float = 25.0, max_reach: float = 0.97):
    """n random reachable poses (n, 3, 3) around the central position, with a margin to the
    workspace boundary (``reach <= max_reach``) and a well-determined orientation from
    ``sensors`` (the RMS gain of their Cramer-Rao bound at most ``max_gain``).

    Examples
    --------
    >>> random_poses(Design.preset("haptic"), 5).shape
    (5, 3, 3)
    """

    n = count(n, "n", 1)
    seed = seed_value(seed)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    out = []
    have = 0
    for _ in range(200):
        m = max(64, 2 * (n - have))

        R = Rotation.from_rotvec(rng.normal(scale=spread, size=(m, 3))).as_matrix() @ \
            design.central_rotation(rng.uniform(-math.pi, math.pi, size=m))
        ik = inverse_kinematics(design, R)
        good = ik.ok & (ik.reach <= max_reach)
        if good.any():
            gain = np.sqrt(np.trace(crb(design, R[good], tuple(sensors), 1.0), axis1=-2,
                                    axis2=-1))
            R = R[good][np.isfinite(gain) & (gain <= max_gain)]
            out.append(R)
            have += len(R)
        if have >= n:
            break
    if have < n:
        raise InputError(f"could not find {n} reachable, well-conditioned poses of "
                         f"{design.name} (found {have})")
    return np.concatenate(out)[:n]


@dataclass(frozen=True)
class Log:
    """A simulated log: ``readings`` sensor -> (n,) rad, the true orientations ``R`` (n, 3, 3),
    times ``t`` (n,), and the indices of the poses made outliers.

    Examples
    --------
    >>> log = simulate_log(Design.preset("haptic"), 6, math.radians(0.01), seed=1, outliers=2)
    >>> log.R.shape, log.t.shape, len(log.outliers)
    ((6, 3, 3), (6,), 2)
    """

    readings: dict
    R: np.ndarray
    t: np.ndarray
    outliers: np.ndarray


def simulate_log(design: Design, n: int | None = None, sigma: float = 0.0, seed: int = 0, *,
                 sensors: Sequence[str] = DEFAULT_SENSORS, poses=None,
                 counts_per_turn: int | None = None, outliers: int = 0,
                 outlier_size: float = math.radians(2.0), unreachable: str = "raise") -> Log:
    """Readings of ``design`` (a device, e.g. :attr:`AsBuilt.design`) along poses.

    Parameters
    ----------
    design : Design
        The device; its sensor model (offsets, directions) is applied.
    n : int, optional
        Number of random poses (:func:`random_poses`); or give ``poses``.
    sigma : float
        Normal noise of every reading (rad).
    seed : int
    sensors : sensor names
    poses : (n, 3, 3), optional
        The orientations (e.g. from :func:`calibration_poses`); each must be reachable.
    counts_per_turn : int, optional
        Quantise every reading to this many counts per turn.
    outliers : int
        Number of poses whose readings get one gross error each (``outlier_size`` on a random
        sensor).
    unreachable : "raise" or "drop"
        What to do with given poses the device cannot reach (a plan made on the nominal
        design may touch the boundary of the device's workspace).

    Examples
    --------
    >>> log = simulate_log(Design.preset("haptic"), 10, 0.001, seed=1)
    >>> sorted(log.readings)[:2], log.R.shape
    (['theta1A', 'theta1B'], (10, 3, 3))
    """
    if not isinstance(design, Design):
        raise InputError(f"Expected design as a spmkin.Design, got {type(design).__name__}")
    rng = np.random.default_rng(seed_value(seed))
    sigma = real_in(sigma, "sigma (rad)", 0.0, math.pi)
    outliers = count(outliers, "outliers", 0)
    outlier_size = real_in(outlier_size, "outlier_size (rad)", 0.0, math.pi)
    if counts_per_turn is not None:
        counts_per_turn = count(counts_per_turn, "counts_per_turn", 1)
    if unreachable not in ("raise", "drop"):
        raise InputError(f"Expected unreachable as 'raise' or 'drop', got {unreachable!r}")
    if poses is None:
        if n is None:
            raise InputError("Expected n or poses, got neither")
        R = random_poses(design, count(n, "n", 1), rng, sensors=sensors)
    else:
        R = as_rotation(poses)
        if R.ndim != 3:
            raise InputError(f"Expected poses of shape (n, 3, 3), got {R.shape}")
    ik = inverse_kinematics(design, R)
    if unreachable == "drop" and not ik.ok.all():
        R = R[ik.ok]
        ik = inverse_kinematics(design, R)
    if not ik.ok.all():
        i = int(np.flatnonzero(~ik.ok)[0])
        raise InputError(f"poses: pose {i} is not reachable by {design.name}: {ik.reason[i]}")
    joints = ik.joints
    out = {}
    for s in sensors:
        z = readings_from_joints(design, s, joints[:, ALL_SENSORS.index(s)])
        z = z + rng.normal(scale=sigma, size=z.shape) if sigma > 0 else z
        if counts_per_turn:
            q = 2 * math.pi / int(counts_per_turn)
            z = np.round(z / q) * q
        out[s] = np.arctan2(np.sin(z), np.cos(z))
    bad = np.zeros(0, dtype=np.int64)
    if outliers > len(R):
        raise InputError(f"Expected outliers <= the number of poses ({len(R)}), got {outliers}")
    if outliers:
        bad = np.sort(rng.choice(len(R), size=int(outliers), replace=False))
        for j in bad:
            s = sensors[int(rng.integers(len(sensors)))]
            out[s][j] = out[s][j] + outlier_size * rng.choice([-1.0, 1.0])
    return Log(out, R, np.arange(len(R), dtype=float), bad)

"""Haptic rendering in the stream (``spmkin stream --render SPEC.toml``): motor torques per
record.

The spec (TOML, angles in degrees, torques in N m)::

    limits_nm = [0.5, 0.5, 0.5]           # motor torque limits (required, each > 0)
    torque_nm = [0.0, 0.0, 0.05]          # a constant platform torque in {B} (optional)
    velocity_cutoff_hz = 50.0             # low-pass of the estimated omega (optional)
    [spring]                              # optional
    target_deg = [135.0, 54.7356, 50.0]   # ZXZ Euler angles psi, theta, phi
    stiffness_nm_per_rad = 2.0            # >= 0
    damping_nms_per_rad = 0.01            # >= 0 (optional, default 0)
    [wall]                                # optional
    half_angle_deg = 20.0                 # in (0, 180)
    stiffness_nm_per_rad = 5.0            # >= 0
    axis = [0.0, 0.0, 1.0]                # in {B} (optional: the design's symmetry axis)
    pointer = [0.0, 0.0, 1.0]             # in {P} (optional)
    damping_nms_per_rad = 0.0             # (optional)

Each record gets ``tau_A, tau_B, tau_C`` (N m) = :meth:`spmkin.haptics.Renderer.step` (computed
by :meth:`~spmkin.haptics.Renderer.render` on the batch, equal to it) at the
record's orientation ``R_k`` (the tracker's) with the angular velocity of
:class:`spmkin.haptics.VelocityEstimator`: ``omega_k = log(R_k R_{k-1}^T) / (t_k - t_{k-1})``
(rad/s, {B}; low-passed with ``velocity_cutoff_hz``). ``omega = 0`` (the estimator restarts)
on the first record, on a record after one without an orientation, and on a record whose
``t`` is not greater than the previous record's (or not a number). ``render_status`` is the
renderer's status label (``ok``, ``saturated``, ``near-singular``, ...); a record without an
orientation has no torques (empty) and its own status as ``render_status``.

The estimator's state is carried from batch to batch, so a record's torques do not depend on
how the stream was split into batches.
"""

from __future__ import annotations

import math
import tomllib
from typing import Any

import numpy as np

from ..design import Design
from ..errors import InputError, SpmkinError
from ..haptics import Renderer, Spring, VelocityEstimator, Wall
from ..rotations import rotation_from_euler
from .solver import CHUNK

#: The extra record fields of ``--render``.
RENDER_FIELDS = ("tau_A", "tau_B", "tau_C", "render_status")

_TOP = {"limits_nm", "torque_nm", "velocity_cutoff_hz", "spring", "wall"}
_SPRING = {"target_deg", "stiffness_nm_per_rad", "damping_nms_per_rad"}
_WALL = {"half_angle_deg", "stiffness_nm_per_rad", "axis", "pointer", "damping_nms_per_rad"}


class RenderSpecError(InputError):
    """A render spec that cannot be used (the message names the key).

    Examples
    --------
    >>> try:
    ...     renderer_from_spec({"limits_nm": [1, 1]}, Design.preset("haptic"))
    ... except RenderSpecError as exc:
    ...     print(exc)
    limits_nm: Expected 3 numbers, got [1, 1]
    """


def _number(value: Any, key: str, lo: float | None = None, positive: bool = False,
            hi: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise RenderSpecError(f"{key}: Expected a finite number, got {value!r}")
    v = float(value)
    if positive and not v > 0:
        raise RenderSpecError(f"{key}: Expected a number > 0, got {value!r}")
    if lo is not None and v < lo:
        raise RenderSpecError(f"{key}: Expected a number >= {lo:g}, got {value!r}")
    if hi is not None and not v < hi:
        raise RenderSpecError(f"{key}: Expected a number < {hi:g}, got {value!r}")
    return v


def _vector(value: Any, key: str, positive: bool = False) -> list[float]:
    if not isinstance(value, list) or len(value) != 3:
        raise RenderSpecError(f"{key}: Expected 3 numbers, got {value!r}")
    return [_number(v, f"{key}[{i}]", positive=positive) for i, v in enumerate(value)]


def _table(spec: Any, key: str, allowed: set[str], required: tuple[str, ...]) -> dict:
    if not isinstance(spec, dict):
        raise RenderSpecError(f"{key or 'spec'}: Expected a table, got {spec!r}")
    prefix = f"{key}." if key else ""
    for k in spec:
        if k not in allowed:
            raise RenderSpecError(f"{prefix}{k}: Expected one of the keys "
                                  f"{', '.join(sorted(allowed))}, got an unknown key")
    for k in required:
        if k not in spec:
            raise RenderSpecError(f"{prefix}{k}: Expected this key, got none")
    return spec


def renderer_from_spec(spec: dict, design: Design) -> tuple[Renderer, float | None]:
    """The :class:`~spmkin.haptics.Renderer` of a parsed spec (a dict) and its velocity
    cutoff (Hz or None).

    Examples
    --------
    >>> spec = {"limits_nm": [1, 1, 1], "spring": {"target_deg": [135, 54.7356, 50],
    ...                                            "stiffness_nm_per_rad": 2.0}}
    >>> renderer, cutoff = renderer_from_spec(spec, Design.preset("haptic"))
    >>> renderer.spring.stiffness, cutoff
    (2.0, None)
    """
    _table(spec, "", _TOP, ("limits_nm",))
    limits = _vector(spec["limits_nm"], "limits_nm", positive=True)
    torque = _vector(spec["torque_nm"], "torque_nm") if "torque_nm" in spec else None
    cutoff = (_number(spec["velocity_cutoff_hz"], "velocity_cutoff_hz", positive=True)
              if "velocity_cutoff_hz" in spec else None)
    spring = wall = None
    if "spring" in spec:
        s = _table(spec["spring"], "spring", _SPRING, ("target_deg", "stiffness_nm_per_rad"))
        angles = _vector(s["target_deg"], "spring.target_deg")
        spring = Spring(rotation_from_euler(*np.radians(angles)),
                        _number(s["stiffness_nm_per_rad"], "spring.stiffness_nm_per_rad", 0.0),
                        _number(s.get("damping_nms_per_rad", 0.0),
                                "spring.damping_nms_per_rad", 0.0))
    if "wall" in spec:
        w = _table(spec["wall"], "wall", _WALL, ("half_angle_deg", "stiffness_nm_per_rad"))
        half = _number(w["half_angle_deg"], "wall.half_angle_deg", positive=True, hi=180.0)
        axis = _vector(w["axis"], "wall.axis") if "axis" in w else None
        pointer = _vector(w["pointer"], "wall.pointer") if "pointer" in w else [0.0, 0.0, 1.0]
        for key, v in (("wall.axis", axis), ("wall.pointer", pointer)):
            if v is not None and not any(v):
                raise RenderSpecError(f"{key}: Expected a nonzero vector, got {v}")
        wall = Wall(math.radians(half),
                    _number(w["stiffness_nm_per_rad"], "wall.stiffness_nm_per_rad", 0.0),
                    axis=axis, pointer=tuple(pointer),
                    damping=_number(w.get("damping_nms_per_rad", 0.0),
                                    "wall.damping_nms_per_rad", 0.0))
    try:
        renderer = Renderer(design, limits, spring=spring, wall=wall, torque=torque)
    except SpmkinError as exc:  # every value is checked above: a safety net
        raise RenderSpecError(f"spec: {exc}") from None
    return renderer, cutoff


def load_render_spec(path: str, design: Design) -> tuple[Renderer, float | None]:
    """Read a render spec file (TOML): the renderer and the velocity cutoff (Hz or None).

    Raises :class:`RenderSpecError` (the file, then the key) for a file that cannot be read,
    is not TOML, or holds a bad key or value.

    Examples
    --------
    >>> import os, tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "r.toml")
    ...     with open(path, "w") as fh:
    ...         _ = fh.write("limits_nm = [1, 1, 1]\\ntorque_nm = [0, 0, 0.1]\\n")
    ...     renderer, cutoff = load_render_spec(path, Design.preset("haptic"))
    >>> renderer.spring is None, cutoff
    (True, None)
    """
    try:
        with open(path, "rb") as fh:
            spec = tomllib.load(fh)
    except OSError as exc:
        raise RenderSpecError(f"{path}: cannot read it: {exc.strerror or exc}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, RecursionError) as exc:
        raise RenderSpecError(f"{path}: Expected a TOML file, got {exc}") from None
    try:
        return renderer_from_spec(spec, design)
    except RenderSpecError as exc:
        raise RenderSpecError(f"{path}: {exc}") from None


class StreamRenderer:
    """The per-record rendering of a stream, its velocity estimate carried across batches.

    ``apply(t, R, status)`` for a batch of records (times (n,), orientations (n, 3, 3) NaN
    where none, status codes (n,)) gives ``(n, 4)``: ``tau_A, tau_B, tau_C`` (N m, NaN where
    no orientation) and the render status code.

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> r = StreamRenderer(Renderer(d, [1, 1, 1], torque=[0, 0, 0.1]))
    >>> R = d.central_rotation(0.5)[None]
    >>> out = r.apply(np.array([0.0]), R, np.zeros(1, np.int8))
    >>> out.shape, int(out[0, 3])  # 0: ok
    ((1, 4), 0)
    """

    def __init__(self, renderer: Renderer, cutoff: float | None = None):
        self.renderer = renderer
        self.estimator = VelocityEstimator(cutoff)
        self._t: float | None = None  # the previous record's time, None: no orientation

    def apply(self, t: np.ndarray, R: np.ndarray, status: np.ndarray) -> np.ndarray:
        """The rendered motor torques (n, 3; N m) and the renderer's status (column 3) of the
        samples ``t``, ``R``, ``status``, the angular velocity estimated from the stream;
        NaN torques and the sample's own status where there is no orientation.

        Examples
        --------
        >>> d = Design.preset("haptic")
        >>> r = StreamRenderer(Renderer(d, [1, 1, 1]))
        >>> out = r.apply(np.array([0.0]), np.full((1, 3, 3), np.nan), np.ones(1, np.int8))
        >>> bool(np.isnan(out[0, :3]).all()), int(out[0, 3])  # no orientation: its own status
        (True, 1)
        """
        n = len(t)
        out = np.full((n, 4), np.nan)
        out[:, 3] = status
        good = np.isfinite(R).all(axis=(1, 2))
        omega = np.zeros((n, 3))
        est = self.estimator
        for i, (ti, has) in enumerate(zip(t.tolist(), good.tolist(), strict=True)):
            if not has:
                self._t = None
                continue
            if self._t is None or not ti > self._t:
                est.reset()  # the first sample, after a gap or a time that does not increase
            omega[i] = est.update(R[i], ti)
            self._t = ti if math.isfinite(ti) else None
        rows = np.flatnonzero(good)
        for a in range(0, rows.size, CHUNK):  # serial kernel calls: no thread pool is started
            idx = rows[a:a + CHUNK]
            done = self.renderer.render(R[idx], omega[idx])
            out[idx, :3] = done.tau_motor
            out[idx, 3] = done.status
        return out

    def warm_up(self) -> None:
        """Load the compiled kernel before the first record (the state is left as new).

        Examples
        --------
        >>> StreamRenderer(Renderer(Design.preset("haptic"), [1, 1, 1])).warm_up()
        """
        self.renderer.step(np.eye(3), np.zeros(3))
        self.estimator.reset()
        self._t = None

"""Orientation conversions (ZXZ Euler angles, quaternions), checks and the geodesic angle.

Conversions are built on :class:`scipy.spatial.transform.Rotation`; this module only adds
batch shapes ``(...)`` and the conventions' angle ranges.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy.spatial.transform import Rotation

from ._kernels.rotations import euler_quaternion_kernel, geodesic
from .errors import InputError, NotARotationError

#: Largest accepted ``max |R^T R - I|`` and ``|det R - 1|`` for an input rotation matrix.
ROTATION_TOLERANCE = 1e-6


def wrap_angle(angle: np.ndarray | float) -> np.ndarray:
    """Wrap angles (rad) to (-pi, pi].

    A non-finite angle (NaN, +-inf: there is no wrapped value) or any other bad input raises
    :class:`~spmkin.errors.InputError` naming the index.

    Examples
    --------
    >>> float(wrap_angle(3 * np.pi / 2))
    -1.5707963267948966
    >>> wrap_angle([0.0, np.inf])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: angle must be finite: value inf at index (1,) ...
    """
    a = as_real_array(angle, "angle")
    require_finite(a, "angle")
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def rotation_from_euler(psi, theta, phi) -> np.ndarray:
    """Rotation matrices ``R = Rz(psi) Rx(theta) Rz(phi)`` (intrinsic ZXZ).

    Parameters
    ----------
    psi, theta, phi : array_like, broadcastable to a common shape (...)
        Euler angles (rad).

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> np.allclose(rotation_from_euler(0.0, 0.0, 0.0), np.eye(3))
    True
    """
    arrays = [as_real_array(v, name) for name, v in (("psi", psi), ("theta", theta),
                                                     ("phi", phi))]
    try:
        psi, theta, phi = np.broadcast_arrays(*arrays)
    except ValueError:
        raise InputError("Expected psi, theta, phi of broadcastable shapes, got shapes "
                         f"{', '.join(str(a.shape) for a in arrays)}") from None
    for name, a in (("psi", psi), ("theta", theta), ("phi", phi)):
        require_finite(a, name)
    angles = np.stack([psi, theta, phi], axis=-1)
    flat = angles.reshape(-1, 3)
    if flat.shape[0] == 0:
        return np.empty(angles.shape[:-1] + (3, 3))
    mats = Rotation.from_euler("ZXZ", flat).as_matrix()
    return mats.reshape(angles.shape[:-1] + (3, 3))


def euler_from_rotation(R) -> np.ndarray:
    """ZXZ Euler angles ``(psi, theta, phi)`` of rotation matrices.

    ``theta`` is in [0, pi], ``psi`` and ``phi`` in (-pi, pi]. At ``theta = 0`` or ``pi``
    (gimbal lock) only ``psi + phi`` (or ``psi - phi``) is defined; ``phi`` is then set to 0.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)

    Returns
    -------
    ndarray, shape (..., 3)
        ``[..., 0] = psi``, ``[..., 1] = theta``, ``[..., 2] = phi`` (rad).

    Examples
    --------
    >>> np.round(euler_from_rotation(rotation_from_euler(0.1, 0.2, 0.3)), 12)
    array([0.1, 0.2, 0.3])
    """
    R = as_rotation(R)
    flat = R.reshape(-1, 3, 3)
    if flat.shape[0] == 0:
        return np.empty(R.shape[:-2] + (3,))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock: documented above
        angles = Rotation.from_matrix(flat).as_euler("ZXZ")
    angles = wrap_angle(angles)
    return angles.reshape(R.shape[:-2] + (3,))


def quaternion_from_rotation(R) -> np.ndarray:
    """Unit quaternions ``(w, x, y, z)`` (scalar first, w >= 0) of rotations (..., 3, 3).

    Examples
    --------
    >>> quaternion_from_rotation(np.eye(3))
    array([1., 0., 0., 0.])
    """
    R = as_rotation(R)
    flat = R.reshape(-1, 3, 3)
    if flat.shape[0] == 0:
        return np.empty(R.shape[:-2] + (4,))
    q = Rotation.from_matrix(flat).as_quat(canonical=True, scalar_first=True)
    return q.reshape(R.shape[:-2] + (4,))


def rotation_from_rotvec(rotvec) -> np.ndarray:
    """Rotation matrices (..., 3, 3) from rotation vectors (..., 3) (rad).

    Any finite rotation vector gives a rotation (never NaN): tiny and denormal vectors give
    the identity to rounding, and a vector too long for its squared norm (above about 1e154)
    is rescaled before its length is taken. Its angle is then reduced modulo 2 pi by the exact
    argument reduction of the sine and cosine; beyond about 1e15 rad that angle is lost to the
    rounding of ``|rotvec|`` itself (one unit in the last place exceeds 0.1 rad), and the result
    is the well-defined, but arbitrary, rotation by the double-precision length.

    Examples
    --------
    >>> np.allclose(rotation_from_rotvec([0.0, 0.0, 0.0]), np.eye(3))
    True
    >>> np.allclose(rotation_from_rotvec([0.0, 0.0, 2 * np.pi + 0.25]),
    ...             rotation_from_rotvec([0.0, 0.0, 0.25]))
    True
    """
    rv = as_real_array(rotvec, "rotvec")
    if rv.shape[-1:] != (3,):
        raise InputError(f"Expected rotvec of shape (..., 3), got shape {rv.shape}")
    with np.errstate(over="ignore"):  # the fast check's sum may overflow for huge entries
        require_finite(rv, "rotvec")
    flat = rv.reshape(-1, 3)
    if flat.shape[0] == 0:
        return np.empty(rv.shape[:-1] + (3, 3))
    big = np.max(np.abs(flat), axis=-1) > _ROTVEC_RESCALE
    if big.any():  # |rotvec|^2 would overflow: the same rotations with angles in (-pi, pi]
        flat = flat.copy()
        for i in np.flatnonzero(big):
            flat[i] = _short_rotvec(flat[i])
    return Rotation.from_rotvec(flat).as_matrix().reshape(rv.shape[:-1] + (3, 3))


#: Above this largest component, the squared norm of a rotation vector could overflow.
_ROTVEC_RESCALE = 1e150


def _wrap_scalar(a: float) -> float:
    """``a`` in (-pi, pi] by libm's exact argument reduction (any finite double)."""
    return math.atan2(math.sin(a), math.cos(a))


def _short_rotvec(v: np.ndarray) -> np.ndarray:
    """The rotation vector of the rotation ``v`` (3,), with its angle in (-pi, pi]."""
    scale = float(np.max(np.abs(v)))
    axis = v / scale
    norm = float(np.sqrt(axis @ axis))  # in [1, sqrt 3]
    angle = scale * norm
    if math.isfinite(angle):
        angle = _wrap_scalar(angle)
    else:  # |v| beyond the largest double: 4 times its quarter
        angle = _wrap_scalar(4.0 * _wrap_scalar(scale / 4.0 * norm))
    return axis / norm * angle


def geodesic_angle(R1, R2) -> np.ndarray:
    """The geodesic angle (rad, in [0, pi]) between rotations, ``2 arcsin(|R1 - R2|_F / sqrt 8)``.

    Accurate near zero, unlike ``arccos`` of the trace. Shapes broadcast: (..., 3, 3). Both
    arguments are checked like every rotation spmkin takes (:func:`as_rotation`): an infinite
    entry, a partly NaN matrix, or a matrix that is not a proper rotation (zeros, ``-I``, a
    scaled rotation) raises naming ``R1`` or ``R2`` and the index. A matrix that is entirely
    NaN is how a solver marks a sample it did not solve: its angle is NaN (so
    ``geodesic_angle(sol.R, R_true)`` works on a whole batch, NaN where not solved).

    Examples
    --------
    >>> round(float(geodesic_angle(np.eye(3), rotation_from_rotvec([0.0, 0.0, 0.25]))), 12)
    0.25
    >>> geodesic_angle(np.stack([np.eye(3), np.full((3, 3), np.nan)]), np.eye(3))
    array([ 0., nan])
    >>> geodesic_angle(-np.eye(3), np.eye(3))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.NotARotationError: Expected R1 to be a proper rotation matrix ... det = -1 ...
    """
    a, na = _rotation_or_unsolved(R1, "R1")
    b, nb = _rotation_or_unsolved(R2, "R2")
    try:
        shape = np.broadcast_shapes(a.shape, b.shape)
    except ValueError:
        raise InputError(f"Expected R1 and R2 of broadcastable shapes, got {a.shape} and "
                         f"{b.shape}") from None
    out = geodesic(a, b)
    unsolved = np.broadcast_to(na, shape[:-2]) | np.broadcast_to(nb, shape[:-2])
    if np.any(unsolved):
        out = np.where(unsolved, np.nan, out)
    return out


def _rotation_or_unsolved(R, name: str) -> tuple[np.ndarray, np.ndarray]:
    """``R`` checked as rotations, where matrices that are entirely NaN (unsolved samples)
    stand for the identity; returns (checked array, mask of the unsolved ones)."""
    arr = as_real_array(R, name)
    if arr.ndim < 2 or arr.shape[-2:] != (3, 3):
        return as_rotation(arr, name=name), np.zeros((), bool)  # raises on the shape
    unsolved = np.all(np.isnan(arr), axis=(-2, -1))
    if np.any(unsolved):
        arr = np.where(unsolved[..., None, None], np.eye(3), arr)
    return as_rotation(arr, name=name), unsolved


def _index_text(idx) -> str:
    return str(tuple(int(i) for i in idx))


def as_real_array(value, name: str) -> np.ndarray:
    """``value`` as a float array, or a typed error naming ``name`` (and the index).

    Accepts numbers, sequences and arrays of real numbers (int, float, object arrays holding
    real numbers). Rejects None, strings, booleans, complex numbers, ragged sequences and any
    element that is not a real number with :class:`~spmkin.errors.InputError`, in the style
    "Expected ..., got ...". Finiteness is checked by :func:`require_finite`.

    Examples
    --------
    >>> as_real_array([1, 2.5], "x")
    array([1. , 2.5])
    >>> as_real_array("1.0", "x")
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected x as real numbers, got a string '1.0'
    """
    if value is None:
        raise InputError(f"Expected {name} as real numbers, got None")
    if isinstance(value, str | bytes):
        raise InputError(f"Expected {name} as real numbers, got a string {value!r}")
    if isinstance(value, np.ndarray) and value.dtype.kind in "iuf":
        return value.astype(float, copy=False)
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError) as exc:  # ragged nested sequences
        raise InputError(f"Expected {name} as an array of real numbers with one shape, got "
                         f"{type(value).__name__} that numpy cannot stack ({exc})") from None
    kind = arr.dtype.kind
    if kind in "iuf":
        return arr.astype(float, copy=False)
    if kind == "O" or kind in "bcUSVMm":
        flat = arr.reshape(-1)
        for i, item in enumerate(flat):
            if not _is_real_number(item):
                idx = np.unravel_index(i, arr.shape) if arr.ndim else ()
                where = f" at index {_index_text(idx)}" if arr.ndim else ""
                raise InputError(f"Expected {name} as real numbers, got "
                                 f"{_describe(item)}{where}")
        try:
            return arr.astype(float)
        except OverflowError:  # a Python int beyond the largest double
            for i, item in enumerate(flat):
                try:
                    float(item)
                except OverflowError:
                    idx = np.unravel_index(i, arr.shape) if arr.ndim else ()
                    where = f" at index {_index_text(idx)}" if arr.ndim else ""
                    raise InputError(f"Expected {name} as real numbers within the range of a "
                                     f"float, got an integer of {len(str(abs(int(item))))} "
                                     f"digits{where}") from None
            raise InputError(f"Expected {name} as real numbers within the range of a float, "
                             f"got {arr.dtype}") from None  # pragma: no cover
        except (TypeError, ValueError) as exc:
            raise InputError(f"Expected {name} as real numbers, got {arr.dtype} ({exc})") from None
    raise InputError(f"Expected {name} as real numbers, got dtype {arr.dtype}")


def _is_real_number(item) -> bool:
    if isinstance(item, bool | np.bool_) or item is None:
        return False
    if isinstance(item, int | float | np.integer | np.floating):
        return True
    if isinstance(item, complex | np.complexfloating | str | bytes):
        return False
    try:  # other real scalars (Fraction, Decimal, 0-d arrays)
        return np.asarray(item).dtype.kind in "iuf" and np.ndim(item) == 0
    except Exception:  # pragma: no cover - exotic objects
        return False


def _describe(item) -> str:
    if item is None:
        return "None"
    if isinstance(item, str | bytes):
        return f"a string {item!r}"
    if isinstance(item, bool | np.bool_):
        return f"a boolean {item!r}"
    if isinstance(item, complex | np.complexfloating):
        return f"a complex number {item!r}"
    return f"{type(item).__name__} {item!r}"


def require_finite(a: np.ndarray, name: str) -> None:
    """Raise :class:`~spmkin.errors.InputError` naming ``name`` and the first non-finite index.

    Examples
    --------
    >>> require_finite(np.array([0.0, np.nan]), "theta")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: theta must be finite: value nan at index (1,) ...
    """
    if math.isfinite(a.sum()):  # fast path: a sum of finite values is finite (or overflows)
        return
    bad = ~np.isfinite(a)
    if bad.any():
        idx = np.argwhere(bad)[0]
        raise InputError(
            f"{name} must be finite: value {float(a[tuple(idx)])!r} at index "
            f"{_index_text(idx)} (expected finite numbers)"
        )


_require_finite = require_finite


def as_positive(value, name: str) -> float:
    """A positive finite float, or :class:`~spmkin.errors.InputError` naming ``name``.

    Examples
    --------
    >>> as_positive(1e-12, "tol")
    1e-12
    """
    arr = as_real_array(value, name)
    if arr.ndim != 0:
        raise InputError(f"Expected {name} as one number, got shape {arr.shape}")
    v = float(arr)
    if not (math.isfinite(v) and v > 0.0):
        raise InputError(f"Expected {name} as a positive finite number, got {v!r}")
    return v


def as_rotation(R, tolerance: float = ROTATION_TOLERANCE, name: str = "R") -> np.ndarray:
    """Check that ``R`` is a batch of proper rotation matrices and return it as floats.

    Raises
    ------
    InputError
        If ``R`` is not real numbers of shape (..., 3, 3) or a value is not finite.
    NotARotationError
        If a matrix is not orthonormal with determinant +1 within ``tolerance``; the message
        names the argument and the first offending index.

    Examples
    --------
    >>> as_rotation(np.eye(3)).shape
    (3, 3)
    >>> as_rotation(2 * np.eye(3))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.NotARotationError: Expected R to be a proper rotation matrix ... det = 8 ...
    """
    R = as_real_array(R, name)
    if R.ndim < 2 or R.shape[-2:] != (3, 3):
        raise InputError(f"Expected {name} as rotation matrices of shape (..., 3, 3), got "
                         f"shape {R.shape}")
    require_finite(R, name)
    with np.errstate(over="ignore", invalid="ignore"):  # a huge matrix: inf, refused below
        gram = np.einsum("...ki,...kj->...ij", R, R) - np.eye(3)
        ortho = np.max(np.abs(gram), axis=(-2, -1))
        det = np.linalg.det(R) if R.size else np.empty(R.shape[:-2])
    bad = ~((ortho <= tolerance) & (np.abs(det - 1.0) <= tolerance))  # NaN from inf: bad
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0]) if R.ndim > 2 else ()
        raise NotARotationError(
            f"Expected {name} to be a proper rotation matrix (R^T R = I, det R = +1 within "
            f"{tolerance:g}), got max|R^T R - I| = {ortho[idx]:.3g}, det = {det[idx]:.6g} at "
            f"index {idx}"
        )
    return R


def euler_quaternion_fast(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ZXZ Euler angles (n, 3) and scalar-first canonical quaternions (n, 4) of trusted
    rotation matrices (n, 3, 3), without checks.

    For latency-bound paths (``spmkin stream``): scipy's ``Rotation.from_matrix`` costs about
    75 us per call here, more than the whole per-sample budget. The Euler angles follow the
    conventions' explicit inverse (phi = 0 at gimbal lock, as scipy does); the quaternion is
    Shepperd's method. Both are tested against scipy.

    Examples
    --------
    >>> euler, quat = euler_quaternion_fast(rotation_from_euler(0.1, 0.2, 0.3)[None])
    >>> np.round(euler, 12), np.round(quat, 6)
    (array([[0.1, 0.2, 0.3]]), array([[ 0.97517 ,  0.099335, -0.009967,  0.197677]]))
    """
    R = np.ascontiguousarray(R, dtype=float)
    euler = np.empty((R.shape[0], 3))
    quat = np.empty((R.shape[0], 4))
    euler_quaternion_kernel(R, euler, quat)
    return euler, quat


def sample_rotations() -> np.ndarray:
    """4096 fixed pseudo-random rotations (n, 3, 3), uniform over SO(3) (unit quaternions from
    normal samples, seed 0); computed once, read-only.

    Examples
    --------
    >>> R = sample_rotations()
    >>> R.shape, bool(np.allclose(R[7] @ R[7].T, np.eye(3)))
    ((4096, 3, 3), True)
    """
    global _SAMPLE
    if _SAMPLE is None:
        q = np.random.default_rng(0).normal(size=(4096, 4))
        w, xq, yq, zq = (q / np.linalg.norm(q, axis=1, keepdims=True)).T
        R = np.empty((len(w), 3, 3))
        R[:, 0, 0] = 1 - 2 * (yq * yq + zq * zq)
        R[:, 0, 1] = 2 * (xq * yq - zq * w)
        R[:, 0, 2] = 2 * (xq * zq + yq * w)
        R[:, 1, 0] = 2 * (xq * yq + zq * w)
        R[:, 1, 1] = 1 - 2 * (xq * xq + zq * zq)
        R[:, 1, 2] = 2 * (yq * zq - xq * w)
        R[:, 2, 0] = 2 * (xq * zq - yq * w)
        R[:, 2, 1] = 2 * (yq * zq + xq * w)
        R[:, 2, 2] = 1 - 2 * (xq * xq + yq * yq)
        R.setflags(write=False)
        _SAMPLE = R
    return _SAMPLE


_SAMPLE: np.ndarray | None = None

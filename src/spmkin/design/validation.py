"""The checks of a design's constructor arguments: each field validated and normalised (a
number to a float, a base to its canonical tuple), then the geometry as a whole (the platform
determined, the three legs able to close).

:func:`validate` is what ``Design.__post_init__`` runs (the working mode and the name, checked
there, excepted); it sets the normalised fields on the frozen value with
``object.__setattr__``, as a frozen dataclass's own ``__post_init__`` would.

Leg K closes at R iff the angle between ``u_K`` and ``R v_K^P`` lies in the band
``[|alpha1_K - alpha2_K|, min(alpha1_K + alpha2_K, 2 pi - alpha1_K - alpha2_K)]`` (the two
links of the leg span every angle between their difference and their sum); a design none of
whose orientations puts all three legs in their bands is refused.

Examples
--------
>>> import math
>>> from spmkin import Design
>>> Design(math.radians(50), math.radians(105), 1.0, base=("cone", 1)).base
('cone', 1.0)
>>> Design(math.radians(10), math.radians(10), math.radians(80))  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
spmkin.errors.DesignError: the three legs cannot close at any orientation: ...
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..errors import DesignError
from ..rotations import sample_rotations
from ..sensors import ALL_SENSORS, LEGS
from .parts import (
    BASES,
    MAX_ETA0,
    MIN_ANGLE,
    NO_DIRECTIONS,
    NO_OFFSETS,
    JointLimits,
    Legs,
    ParameterCovariance,
    angle_between,
    check_angle,
    cross3,
    number,
)

if TYPE_CHECKING:
    from .value import Design


def validate_geometry(design: Design) -> None:
    """Check and normalise the geometric fields: the symmetric angles and base, or the per-leg
    geometry of a general design (``legs``), which sets ``base = "general"``, ``eta0 = 0``.

    Examples
    --------
    >>> from spmkin import Design
    >>> Design(1.0, 2.0, 1.0, eta0=1).eta0
    1.0
    """
    if design.legs is None:
        _check_symmetric(design)
    else:
        _check_general(design)


def validate_rest(design: Design) -> None:
    """Check and normalise the sensor model, the limits and the covariance, then the geometry
    as a whole: the platform axes pairwise non-parallel and the legs able to close.

    Examples
    --------
    >>> from spmkin import Design
    >>> Design.preset("haptic").replace(directions=(1.0,) * 9).directions == (1,) * 9
    True
    """
    _check_sensor_model(design)
    if design.limits is not None and not isinstance(design.limits, JointLimits):
        raise DesignError(f"Expected limits as a JointLimits, got {design.limits!r}")
    if design.covariance is not None and not isinstance(design.covariance,
                                                        ParameterCovariance):
        raise DesignError(f"Expected covariance as a ParameterCovariance, got "
                          f"{design.covariance!r}")
    _check_platform(design)
    if design.limits is not None and design.limits.actuator_separation is not None \
            and not design.is_coaxial:
        raise DesignError("limits: actuator_separation is for a coaxial design (its arms "
                          "turn about one axis); this design's base axes differ")
    _check_closes(design)


def _check_symmetric(design: Design) -> None:
    for fname in ("alpha1", "alpha2", "beta", "eta0"):
        value = getattr(design, fname)
        if value is None:
            raise DesignError(f"Expected {fname} as a number (radians), got None "
                              "(a general design is built with Design.from_axes)")
        object.__setattr__(design, fname, number(value, fname))
    for fname in ("alpha1", "alpha2", "beta"):
        check_angle(getattr(design, fname), fname)
    if abs(design.eta0) > MAX_ETA0:
        raise DesignError(f"eta0 = {design.eta0!r} rad: too large to place the platform axes "
                          f"(eta0 + 2 pi/3 loses its digits); expected an angle of at most "
                          f"{MAX_ETA0:g} rad in magnitude (reduce it mod 2 pi)")
    base = design.base
    if isinstance(base, str):
        if base != "orthogonal":
            raise DesignError(f"Expected base as {BASES}, got {base!r}")
        return
    try:
        kind, value = base
    except (TypeError, ValueError):
        raise DesignError(f"Expected base as {BASES}, got {base!r}") from None
    if kind == "cone":
        gamma = number(value, "gamma")
        check_angle(gamma, "gamma")
        object.__setattr__(design, "base", ("cone", gamma))
    elif kind == "coaxial":
        sigma0 = number(value, "sigma0")
        if abs(sigma0) > MAX_ETA0:
            raise DesignError(
                f"sigma0 = {sigma0!r} rad: too large to place the proximal links (sigma0 + "
                f"2 pi/3 loses its digits and the three links coincide); expected an angle "
                f"of at most {MAX_ETA0:g} rad in magnitude (reduce it mod 2 pi)")
        object.__setattr__(design, "base", ("coaxial", sigma0))
    else:
        raise DesignError(f"Expected base as {BASES}, got {base!r}")


def _check_general(design: Design) -> None:
    legs = design.legs
    if not isinstance(legs, Legs):
        raise DesignError(f"Expected legs as a Legs value (use Design.from_axes), got {legs!r}")
    for fname in ("alpha1", "alpha2", "beta"):
        if getattr(design, fname) is not None:
            raise DesignError(f"{fname}: a general design (legs given) has per-leg angles; "
                              f"expected None, got {getattr(design, fname)!r}")
    object.__setattr__(design, "base", "general")
    object.__setattr__(design, "eta0", 0.0)
    u = np.array(legs.u)
    w0 = np.array(legs.w0)
    for k in range(3):
        a1 = angle_between(u[k], w0[k])
        if not MIN_ANGLE <= a1 <= math.pi - MIN_ANGLE:
            raise DesignError(
                f"Expected the angle between w0 and u of leg {LEGS[k]} in [{MIN_ANGLE:g}, pi - "
                f"{MIN_ANGLE:g}] rad, got {math.degrees(a1):.6g} deg (w0 of leg {LEGS[k]} "
                f"is parallel to u)")
        check_angle(legs.alpha2[k], f"alpha2 of leg {LEGS[k]}")


def _check_platform(design: Design) -> None:
    vp = design.platform_axes
    nxt = vp[[1, 2, 0]]
    # angle_between of each pair (k, k + 1), the three at once
    ang = np.arctan2(np.linalg.norm(cross3(vp, nxt), axis=-1),
                     np.einsum("ki,ki->k", vp, nxt))
    for k in np.flatnonzero(~((ang >= MIN_ANGLE) & (ang <= math.pi - MIN_ANGLE)))[:1]:
        j = (k + 1) % 3
        raise DesignError(
            f"v_platform of legs {LEGS[k]} and {LEGS[j]} are parallel (angle "
            f"{math.degrees(ang[k]):.6g} deg): the platform would not be determined")


def _check_sensor_model(design: Design) -> None:
    """Validate and normalise ``offsets`` (9 finite rad) and ``directions`` (9 of +-1)."""
    if design.offsets is NO_OFFSETS and design.directions is NO_DIRECTIONS:
        return  # the defaults themselves, normalised already
    raw = _nine(design.offsets, "offsets", "9 numbers (rad)", ", one per sensor")
    offsets = tuple(number(o, f"offset of {n}") for n, o in zip(ALL_SENSORS, raw, strict=True))
    raw_d = _nine(design.directions, "directions", "9 values of +1 or -1")
    directions = []
    for name, d in zip(ALL_SENSORS, raw_d, strict=True):
        if isinstance(d, bool) or not isinstance(d, int | float | np.integer | np.floating) \
                or float(d) not in (-1.0, 1.0):
            raise DesignError(f"direction of {name}: expected +1 or -1, got {d!r}")
        directions.append(int(d))
    object.__setattr__(design, "offsets", offsets)
    object.__setattr__(design, "directions", tuple(directions))


def _nine(values, field: str, what: str, per_sensor: str = "") -> tuple:
    """``values`` as a tuple of nine (one per sensor), or a DesignError naming ``field``."""
    try:
        raw = tuple(values)
    except TypeError:
        raise DesignError(f"Expected {field} as {what}{per_sensor}, got {values!r}") from None
    if len(raw) != 9:
        raise DesignError(f"Expected {field} as {what}, got {len(raw)}")
    return raw


def _check_closes(design: Design) -> None:
    """Reject a geometry whose three legs cannot close at any orientation: 4096 fixed
    quasi-random rotations are tried against the bands, then a local search from the best.
    The first :data:`QUICK_ROTATIONS` of them are tried first in one cheap pass that accepts
    only with a margin (:func:`_closes_quickly`): the same decision, in about 40 us instead
    of 1.3 ms for a design that closes at one of them. Before the local search, a branch and
    bound tries to prove that no rotation comes within the margin of closing
    (:func:`_cannot_close`): the same refusal, in a few ms instead of ~0.3 s (75 of the 76
    refusals of 400 random designs; the decisions of all 400 unchanged)."""
    a1 = design.alpha1_legs
    a2 = design.alpha2_legs
    lo = np.abs(a1 - a2)
    hi = np.minimum(a1 + a2, 2 * math.pi - a1 - a2)
    u, vp = np.array(design.base_axes), np.array(design.platform_axes)
    R = sample_rotations()
    if _closes_quickly(R[:QUICK_ROTATIONS], lo, hi, u, vp):
        return
    viol = _band_violation(R, lo, hi, u, vp)
    if float(viol.min()) <= 0.0:
        return
    if not _cannot_close(lo, hi, u, vp):
        _search_closure(R, viol, lo, hi, u, vp)
        return
    raise DesignError(
        "the three legs cannot close at any orientation: no rotation puts every R v_K^P "
        "within the reach of its leg (check alpha1, alpha2 and the axes)")


def _search_closure(R, viol, lo, hi, u, vp) -> None:
    """The local search of :func:`_check_closes` from the 8 best of the fixed rotations;
    raises its DesignError when none reaches a rotation where the legs close."""
    from scipy.optimize import minimize
    from scipy.spatial.transform import Rotation

    for i in np.argsort(viol)[:8]:
        x0 = Rotation.from_matrix(R[i]).as_rotvec()

        def cost(x):
            Rx = Rotation.from_rotvec(x).as_matrix()[None]
            return float(_band_violation(Rx, lo, hi, u, vp)[0])

        res = minimize(cost, x0, method="Nelder-Mead",
                       options={"xatol": 1e-10, "fatol": 1e-14, "maxiter": 2000})
        if res.fun <= 0.0:
            return
    raise DesignError(
        "the three legs cannot close at any orientation: no rotation puts every R v_K^P "
        "within the reach of its leg (check alpha1, alpha2 and the axes)")


#: How many of the fixed rotations :func:`_check_closes` tries first, in one cheap pass.
QUICK_ROTATIONS = 256
#: How far (rad) inside every band that pass must find a rotation to accept the design: more
#: than the rounding of ``angle(u_K, R v_K^P)`` can move (arccos of a cosine off by a few ulp
#: moves by at most ~5e-8 rad, at 0 and pi), so whatever it accepts the full pass accepts too.
QUICK_MARGIN = 1e-6


def _closes_quickly(R, lo, hi, u, vp) -> bool:
    """True when one of the rotations ``R`` puts every leg at least :data:`QUICK_MARGIN` inside
    its band: the decision of :func:`_check_closes` without its full pass (most designs close
    at many of the fixed rotations; a design that does not falls through to the full pass).

    ``u_K . R v_K^P = sum_ij R_ij u_Ki v_Kj`` is one (n, 9) @ (9, 3) product.

    Examples
    --------
    >>> import math
    >>> from spmkin import Design
    >>> from spmkin.rotations import sample_rotations
    >>> d = Design.preset("agile_eye")
    >>> a1, a2 = d.alpha1_legs, d.alpha2_legs
    >>> lo, hi = abs(a1 - a2), np.minimum(a1 + a2, 2 * math.pi - a1 - a2)
    >>> _closes_quickly(sample_rotations()[:64], lo, hi, d.base_axes, d.platform_axes)
    True
    """
    viol = _violation(R, lo, hi, u, vp)
    return bool(viol.size) and float(viol.min()) <= -QUICK_MARGIN


def _violation(R, lo, hi, u, vp) -> np.ndarray:
    """:func:`_band_violation` as one (n, 9) @ (9, 3) product: ``u_K . R v_K^P = sum_ij
    R_ij u_Ki v_Kj`` (its floats differ by rounding: callers keep :data:`QUICK_MARGIN`)."""
    W = (u[:, :, None] * vp[:, None, :]).reshape(3, 9).T
    c = R.reshape(-1, 9) @ W
    delta = np.arccos(np.clip(c, -1.0, 1.0))
    return np.max(np.maximum(lo - delta, delta - hi), axis=-1)


#: Cells per axis of the first level of :func:`_cannot_close` over the cube [-pi, pi]^3 of
#: rotation vectors, and the most cell centres it evaluates before it leaves the question to
#: the local search (a proof that needs more is not worth its time).
BOUND_CELLS = 8
BOUND_BUDGET = 100_000
#: The eight children of a cell, as offsets of their centres in units of their half side.
_CHILDREN = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)


def _cannot_close(lo, hi, u, vp) -> bool:
    """True when it is proven that no rotation puts every leg within :data:`QUICK_MARGIN`
    rad of its band: then the local search of :func:`_check_closes` cannot succeed either,
    and the design is refused without it (the same decision, in milliseconds instead of the
    ~0.3 s of eight Nelder-Mead runs).

    Branch and bound over the rotation vectors ``r`` in the cube ``[-pi, pi]^3`` (which
    holds the ball ``|r| <= pi``, every rotation): the exponential map is 1-Lipschitz into
    the rotation angle (the singular values of its differential are 1 and
    ``2 sin(theta / 2) / theta``) and so is each leg's ``angle(u_K, R v_K^P)``, hence the
    band violation of every rotation of a cell of half side ``h`` is at least that of its
    centre minus ``sqrt(3) h``. A cell whose bound exceeds the margin is dropped, the others
    split in eight. False (not proven) when some centre closes, the cells outgrow
    :data:`BOUND_BUDGET` or become too small.

    Examples
    --------
    >>> lo, hi = np.full(3, 0.0), np.full(3, 0.35)  # legs reaching 20 deg from their axes
    >>> u, vp = np.eye(3), np.eye(3)[[1, 2, 0]]  # the three v_K must reach u_{K-1}
    >>> _cannot_close(lo, hi, u, vp), _cannot_close(np.zeros(3), np.full(3, 3.0), u, vp)
    (False, False)
    >>> vp_far = -np.eye(3)  # each R v_K near u_K puts two others far: a proof
    >>> _cannot_close(lo, np.full(3, 0.3), np.eye(3), np.array([[1, 0, 0], [-1, 0, 0],
    ...                                                          [0, 1, 0.0]]))
    True
    """
    h = math.pi / BOUND_CELLS
    g = (2.0 * np.arange(BOUND_CELLS) + 1.0 - BOUND_CELLS) * h  # the centres, odd multiples
    c = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    spent = 0
    while len(c):
        reach = math.sqrt(3.0) * h  # the half diagonal of a cell
        c = c[np.linalg.norm(c, axis=1) - reach <= math.pi]  # cells meeting the ball
        spent += len(c)
        if spent > BOUND_BUDGET or h < 1e-6:
            return False
        viol = _violation(_rotations_from_vectors(c), lo, hi, u, vp)
        if (viol <= 0.0).any():
            return False  # closes there: the search decides, as before
        c = c[~(viol > reach + QUICK_MARGIN)]  # NaN stays (never a proof)
        h *= 0.5
        c = (c[:, None, :] + h * _CHILDREN[None]).reshape(-1, 3)
    return True


def _rotations_from_vectors(r: np.ndarray) -> np.ndarray:
    """Rodrigues' formula for rotation vectors r (n, 3), none zero (the cell centres are odd
    multiples of a half side): (n, 3, 3)."""
    theta = np.linalg.norm(r, axis=1)
    k = r / theta[:, None]
    K = np.zeros((len(r), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = k[:, 2], -k[:, 1], k[:, 0]
    s, c1 = np.sin(theta)[:, None, None], (1.0 - np.cos(theta))[:, None, None]
    return np.eye(3) + s * K + c1 * (K @ K)


def _band_violation(R, lo, hi, u, vp) -> np.ndarray:
    """Per rotation, the largest distance (rad) of angle(u_K, R v_K^P) outside its band."""
    v = np.einsum("nij,kj->nki", R, vp)
    delta = np.arccos(np.clip(np.einsum("nki,ki->nk", v, u), -1.0, 1.0))
    return np.max(np.maximum(lo - delta, delta - hi), axis=-1)

"""Identifiability: which directions of the parameters a log determines, which parameters are
held (the gauge rule, equivalences, weak directions) and why; the information's spectrum.

Examples
--------
>>> WEAK
'too weakly determined'
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..design import Design
from .model import GAUGE_PRIORITY, Chart, gauge_generators
from .result import Direction

#: Eigenvalues below this fraction of the largest are null directions.
NULL_TOLERANCE = 1e-9

def gauge_spans(chart: Chart, sel: np.ndarray, at: Design | None = None):
    """Orthonormal bases (p, k) of the base, platform and joint frame rotations expressible
    with the selected parameters alone.

    Examples
    --------
    >>> from spmkin.inverse import inverse_kinematics
    >>> from spmkin.calibration.problem import Problem, evaluate
    >>> from spmkin.calibration.solver import information
    >>> from spmkin.calibration.model import ALL_PARAMETERS
    >>> from spmkin.sensors import ALL_SENSORS
    >>> from spmkin.calibration.simulate import random_poses
    >>> d = Design.preset("haptic")
    >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    >>> chart = Chart(d)
    >>> sel = np.array([ALL_PARAMETERS.index(f"offset_{s}") for s in sensors])
    >>> idx = np.array([ALL_SENSORS.index(s) for s in sensors])
    >>> R = random_poses(d, 6, seed=0)  # reachable poses
    >>> z = inverse_kinematics(d, R).joints[:, idx]  # noise-free readings, zero offsets
    >>> prob = Problem(chart, sel, sensors, idx, np.ones(4), np.full(4, 1e-3), z, None, 1.0)
    >>> [g.shape[1] for g in gauge_spans(chart, sel)]  # offsets alone turn no frame
    [0, 0, 0]
    >>> [g.shape[1] for g in gauge_spans(chart, np.arange(9, 30))]  # the geometry: the platform's
    [0, 3, 3]
    """
    G = gauge_generators(chart, at)
    excl = np.setdiff1d(np.arange(30), sel)
    out = []
    for cols in (slice(0, 3), slice(3, 6), slice(0, 6)):
        Gc = G[:, cols]
        if len(excl):
            _, s, vt = np.linalg.svd(Gc[excl], full_matrices=True)
            rank = int(np.sum(s > 1e-8 * max(1.0, s.max(initial=0.0))))
            null = vt[rank:].T
        else:
            null = np.eye(Gc.shape[1])
        span = Gc[sel] @ null
        if span.shape[1]:
            q, rr = np.linalg.qr(span)
            keep = np.abs(np.diag(rr)) > 1e-8
            span = q[:, keep]
        out.append(span)
    return out


#: The reason of a parameter held as too weakly determined begins with this.
WEAK = "too weakly determined"
_BASE = "base frame: a gauge freedom (turning the whole base changes no reading)"
_PLATFORM = "platform frame: a gauge freedom (turning the platform frame changes no reading)"


def _label(v: np.ndarray, names, spans, weak_sigma: float | None, j: int) -> str:
    v = v / np.linalg.norm(v)
    if weak_sigma is not None:
        return (f"{WEAK}: predicted 1-sigma {math.degrees(weak_sigma):.3g} deg "
                "exceeds max_sigma")
    fits = [s.shape[1] > 0 and np.linalg.norm(v - s @ (s.T @ v)) < 1e-3 for s in spans]
    if fits[0]:
        return _BASE
    if fits[1]:
        return _PLATFORM
    if fits[2]:
        return "base and platform frames: a gauge freedom"
    others = [names[i] for i in np.argsort(-np.abs(v)) if i != j and abs(v[i]) > 0.05]
    if not others:
        return "not seen: no reading of this log depends on it"
    return "equivalent to a combination of " + ", ".join(others[:4]) + \
        (" ..." if len(others) > 4 else "") + " (only the combination is determined)"


def _pivot(N: np.ndarray, order, exclude) -> list[int]:
    """Rows of N (in priority order) that together make N[rows] well-conditioned."""
    chosen: list[int] = []
    for tol in (0.1, 1e-3):
        for i in order:
            if len(chosen) == N.shape[1] or i in exclude or i in chosen:
                continue
            if np.linalg.svd(N[chosen + [i]], compute_uv=False)[-1] > tol:
                chosen.append(i)
    return chosen


def choose_held(S: np.ndarray, names: Sequence[str], max_sigma: float, spans):
    """Held parameters (positions, reasons) and the spectrum of S.

    Examples
    --------
    >>> from spmkin.inverse import inverse_kinematics
    >>> from spmkin.calibration.problem import Problem, evaluate
    >>> from spmkin.calibration.solver import information
    >>> from spmkin.calibration.model import ALL_PARAMETERS
    >>> from spmkin.sensors import ALL_SENSORS
    >>> from spmkin.calibration.simulate import random_poses
    >>> d = Design.preset("haptic")
    >>> sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    >>> chart = Chart(d)
    >>> sel = np.array([ALL_PARAMETERS.index(f"offset_{s}") for s in sensors])
    >>> idx = np.array([ALL_SENSORS.index(s) for s in sensors])
    >>> R = random_poses(d, 6, seed=0)  # reachable poses
    >>> z = inverse_kinematics(d, R).joints[:, idx]  # noise-free readings, zero offsets
    >>> prob = Problem(chart, sel, sensors, idx, np.ones(4), np.full(4, 1e-3), z, None, 1.0)
    >>> ev = evaluate(prob, np.zeros(4), R, np.arange(6))
    >>> held, free = choose_held(information(ev.JR, ev.Jp), [f"offset_{s}" for s in sensors],
    ...                          math.inf, gauge_spans(chart, sel))
    >>> held, free  # no frame rotation in these four offsets: all of them estimated
    ({}, [0, 1, 2, 3])
    """
    p = len(names)
    held: dict[int, str] = {}
    free = list(range(p))
    order = [names.index(n) for n in GAUGE_PRIORITY if n in names]
    order += [i for i in range(p) if i not in order]
    # the frame rotations first: held by the gauge rule's priority when the data leave them open
    Gs = spans[2]
    if Gs.shape[1]:
        top = max(float(np.linalg.eigvalsh(S).max(initial=0.0)), 1e-300)
        if np.all(np.einsum("pk,pq,qk->k", Gs, S, Gs) < NULL_TOLERANCE * top):
            chosen = _pivot(Gs, order, [])
            inv = np.linalg.pinv(Gs[chosen])
            for pos, i in enumerate(chosen):
                v = Gs @ inv[:, pos]
                v = v / np.linalg.norm(v)
                inb = [sp.shape[1] > 0 and np.linalg.norm(v - sp @ (sp.T @ v)) < 1e-3
                       for sp in spans[:2]]
                held[i] = (_BASE if inb[0] else _PLATFORM if inb[1] else
                           "base and platform frames: a gauge freedom")
            free = [i for i in free if i not in held]
    for _round in range(6):
        Sf = S[np.ix_(free, free)]
        if not free:
            break
        evals, evecs = np.linalg.eigh(Sf)
        top = max(float(evals.max(initial=0.0)), 1e-300)
        null = evals < NULL_TOLERANCE * top
        weak = ~null & (evals < 1.0 / max_sigma ** 2)
        bad = null | weak
        if not bad.any():
            break
        N = np.zeros((p, int(bad.sum())))
        N[free] = evecs[:, bad]
        chosen = _pivot(N, order, list(held))
        if not chosen:
            break
        inv = np.linalg.pinv(N[chosen])
        for pos, i in enumerate(chosen):
            v = N @ inv[:, pos]  # the open direction that moves parameter i alone among chosen
            rq = float(v @ S @ v) / float(v @ v)
            weak_sigma = None if rq < NULL_TOLERANCE * top else 1.0 / math.sqrt(rq)
            held[i] = _label(v, names, spans, weak_sigma, i)
        free = [i for i in free if i not in held]
    return held, free


def spectrum(S: np.ndarray, names: Sequence[str], spans) -> tuple[Direction, ...]:
    """Eigen-directions of S, weakest first; the null space split into the frame rotations
    (base, platform) and the rest (undetermined)."""
    evals, evecs = np.linalg.eigh(S)
    top = max(float(evals.max(initial=0.0)), 1e-300)
    null = evals < NULL_TOLERANCE * top
    Nn = evecs[:, null]
    dirs: list[tuple[np.ndarray, float, str]] = []
    if Nn.shape[1]:
        used = np.zeros((len(names), 0))
        for sp, label in ((spans[0], "gauge: base frame"), (spans[1], "gauge: platform frame")):
            if not sp.shape[1]:
                continue
            inside = np.linalg.norm(sp - Nn @ (Nn.T @ sp), axis=0) < 1e-3
            for v in sp[:, inside].T:
                v = v - used @ (used.T @ v)
                if np.linalg.norm(v) > 1e-3:
                    v = v / np.linalg.norm(v)
                    used = np.column_stack([used, v])
                    dirs.append((v, math.inf, label))
        rest = Nn - used @ (used.T @ Nn)
        u_, sv, _ = np.linalg.svd(rest, full_matrices=False)
        for v in u_[:, sv > 1e-3][:, :Nn.shape[1] - used.shape[1]].T:
            dirs.append((v, math.inf, "undetermined"))
    for e, v in zip(evals[~null], evecs[:, ~null].T, strict=True):
        dirs.append((v, 1.0 / math.sqrt(e), ""))
    out = []
    for v, sig, label in dirs:
        order = np.argsort(-np.abs(v))
        comb = tuple((names[i], float(v[i])) for i in order if abs(v[i]) > 0.1)
        out.append(Direction(sig, comb, label))
    return tuple(out)



def held_parameters(chart: Chart, sel: np.ndarray, S: np.ndarray, names: Sequence[str],
                    max_sigma: float) -> tuple[dict[str, str], list[int]]:
    """The parameters held at nominal (name -> reason, in the order of ``names``) and the
    positions of those estimated, from the information ``S`` at the start.

    Examples
    --------
    >>> chart = Chart(Design.preset("haptic"))
    >>> S = np.diag([1e8, 1e-8])  # the second offset barely seen
    >>> held, free = held_parameters(chart, np.array([0, 6]), S,
    ...                              ["offset_theta1A", "offset_theta3A"], math.radians(1))
    >>> list(held), free
    (['offset_theta3A'], [0])
    """
    held_pos, free = choose_held(S, list(names), max_sigma, gauge_spans(chart, sel))
    return {names[i]: why for i, why in sorted(held_pos.items())}, free


def consider_covariance(S: np.ndarray, free: list[int], weak: list[int], names: Sequence[str],
                        prior_sigma: float | None) -> tuple[np.ndarray, np.ndarray, str]:
    """The covariance of the estimated parameters ``S_ff^-1``, with the leak of the weakly
    determined ones ``h = weak`` as nuisances of spread ``prior_sigma``:
    ``S_ff^-1 S_fh P S_hf S_ff^-1``, ``P = prior_sigma^2 I``. Returns the covariance, the
    leak ``d x_f / d x_h = -S_ff^-1 S_fh`` and, without a prior, why the fit is
    ``UNOBSERVABLE`` ("" otherwise).

    Examples
    --------
    >>> S = np.array([[4.0, 1.0], [1.0, 1e-6]])
    >>> cov, leak, why = consider_covariance(S, [0], [1], ["a", "b"], 0.01)
    >>> round(float(cov[0, 0]), 8), leak.tolist(), why
    (0.25000625, [[-0.25]], '')
    >>> consider_covariance(S, [0], [1], ["a", "b"], None)[2][:31]
    'the log does not determine b (h'
    """
    cov = np.linalg.inv(S[np.ix_(free, free)]) if free else np.zeros((0, 0))
    undetermined = ""
    leak = np.zeros((len(free), len(weak)))
    if weak and prior_sigma is None:
        undetermined = (f"the log does not determine {', '.join(names[i] for i in weak)} "
                        "(held at nominal: their deviation biases the estimated parameters); "
                        "give prior_sigma (their tolerance) or a log that spans them")
    elif weak and free and prior_sigma is not None:
        leak = -cov @ S[np.ix_(free, weak)]  # d x_free / d x_weak
        cov = cov + (prior_sigma ** 2) * leak @ leak.T
    return cov, leak, undetermined

"""The orientation uncertainty a design's own uncertainty adds: model noise, to first order.

A calibrated design carries the covariance ``C`` (rad^2) of some calibration parameters ``x``
(:class:`spmkin.design.ParameterCovariance`, coordinates of the chart
:mod:`spmkin.design.chart` about the design, ``x = 0`` the design itself). The readings are
``z_j = d_j theta_j(R; x) + o_j``. The estimate ``R_hat`` of :func:`spmkin.fusion.estimate`
minimises ``sum_j (z_j - h_j(R; 0))^2 / sigma_j^2`` with the design as given, while the
device is ``x`` away from it: to first order, with ``J_R = dh/domega`` (the serial-chain
sensitivities, base frame, ``R <- exp(omega) R``) and ``J_x = dh/dx`` (forward differences of
the chart's forward model; 1 for the offset of a sensor read),

    delta omega = -(J_R^T W J_R)^-1 J_R^T W J_x delta x,     W = diag(sigma_j^-2),

so that the orientation error gains the covariance

    C_R = A C A^T,    A = (J_R^T W J_R)^-1 J_R^T W J_x     (3 x p per pose),

independent of the readings' noise, which adds the estimate's own covariance (the inverse
information): ``estimate.covariance + model_covariance(...)`` is the covariance of
``rotvec(R_hat R_true^T)`` with a calibrated design (measured in
``tests/test_fusion_coverage.py``). With equal ``sigma`` for every sensor (the default,
``sigma=None``) ``W`` cancels.

Examples
--------
>>> import math, numpy as np, spmkin
>>> from spmkin.design import ParameterCovariance
>>> d = spmkin.Design.preset("haptic")
>>> c = ParameterCovariance(("offset_theta1A",), ((math.radians(0.1) ** 2,),))
>>> C = model_covariance(d.replace(covariance=c), d.central_rotation(0.3),
...                      ("theta1A", "theta1B", "theta1C"))
>>> C.shape, bool(np.linalg.eigvalsh(C).max() > 0)
((3, 3), True)
>>> bool(np.all(model_covariance(d, d.central_rotation(0.3), ("theta1A", "theta1B",
...                                                           "theta1C")) == 0))
True
"""

from __future__ import annotations

import numpy as np

from ..boundary import as_sigma
from ..design import Design
from ..design.chart import Chart, index_of, joint_angles
from ..errors import InputError
from ..rotations import as_real_array, as_rotation
from ..sensors import LEGS, sensor_indices, sensor_names

#: Forward-difference step of the parameter derivatives (rad): the error of the derivative is
#: about FD_STEP times the second derivative, 1e-7 relative, far below what a covariance needs.
FD_STEP = 1e-7


def model_covariance(design: Design, R, sensors, sigma=None) -> np.ndarray:
    """The orientation covariance (rad^2, base frame) that ``design.covariance`` adds to an
    estimate from ``sensors`` at orientations ``R`` (first order, see the module).

    Parameters
    ----------
    design : Design
        The design the estimate uses; without a covariance the result is 0.
    R : (..., 3, 3) array_like
        The orientations (the estimates).
    sensors : sequence of str
        The sensors read (at least three).
    sigma : float or mapping sensor -> float, optional
        The readings' noise (rad), which weighs the sensors; ``None`` for equal weights.

    Returns
    -------
    (..., 3, 3) ndarray
        NaN where ``R`` is NaN (an unsolved sample), a leg cannot close at ``R`` or the
        sensors do not determine it.

    Examples
    --------
    >>> import math, spmkin
    >>> from spmkin.design import ParameterCovariance
    >>> d = spmkin.Design.preset("orbita3d")
    >>> c = ParameterCovariance(("alpha2_B", "offset_theta2A"), ((1e-6, 0.0), (0.0, 1e-6)))
    >>> R = d.central_rotation([0.0, 0.2])
    >>> model_covariance(d.replace(covariance=c), R, ("theta1A", "theta1B", "theta1C",
    ...                                               "theta2A")).shape
    (2, 3, 3)
    """
    if not isinstance(design, Design):
        raise InputError(f"Expected design as a Design, got {type(design).__name__}")
    names = sensor_names(sensors)
    if len(names) < 3:
        raise InputError(f"Expected at least three sensors, got {list(names)}")
    idx = sensor_indices(names)
    weights = np.ones(len(names)) if sigma is None else as_sigma(sigma, names) ** -2.0
    Rb = as_real_array(R, "R")
    if Rb.ndim < 2 or Rb.shape[-2:] != (3, 3):
        raise InputError(f"Expected R of shape (..., 3, 3), got shape {Rb.shape}")
    solved = np.isfinite(Rb).all(axis=(-2, -1))  # an unsolved sample (NaN) gives NaN
    Rb = np.where(solved[..., None, None], Rb, np.eye(3))
    Rb = as_rotation(Rb)
    shape = Rb.shape[:-2]
    cov = design.covariance
    if cov is None:
        return np.where(solved[..., None, None], np.zeros(shape + (3, 3)), np.nan)
    cols = np.array([index_of(n) for n in cov.names], dtype=np.int64)
    chart = Chart(design, azimuth=[f"azimuth_w0{k}" in cov.names for k in LEGS])
    Rf = Rb.reshape(-1, 3, 3)
    p = len(cols)
    geo = [q for q, c in enumerate(cols) if c >= 9]
    X = np.zeros((1 + len(geo), 30))
    for q, i in enumerate(geo):
        X[1 + q, cols[i]] = FD_STEP
    theta, ok, D = joint_angles(chart.geometry(X[:1]), Rf, chart.working_mode, derivatives=True)
    d = np.array(design.directions, dtype=float)[idx]
    JR = d[None, :, None] * D[0][:, idx]  # (N, m, 3)
    Jx = np.zeros((len(Rf), len(names), p))
    if geo:
        th, _ = joint_angles(chart.geometry(X[1:]), Rf, chart.working_mode)
        th = th[:, :, idx]
        base = theta[0][:, idx]
        for q, i in enumerate(geo):
            diff = th[q] - base
            Jx[:, :, i] = d * np.arctan2(np.sin(diff), np.cos(diff)) / FD_STEP
    for i, c in enumerate(cols):
        if c < 9:
            Jx[:, idx == c, i] = 1.0
    JRw = JR * weights[None, :, None]
    H = np.einsum("nmi,nmj->nij", JRw, JR)
    B = np.einsum("nmi,nmp->nip", JRw, Jx)
    good = ok[0] & np.all(np.isfinite(H), axis=(1, 2)) & np.all(np.isfinite(B), axis=(1, 2))
    good &= np.linalg.cond(np.where(good[:, None, None], H, np.eye(3))) < 1e12
    out = np.full((len(Rf), 3, 3), np.nan)
    if good.any():
        A = np.linalg.solve(H[good], B[good])
        out[good] = np.einsum("nip,pq,njq->nij", A, cov.array, A)
    full: np.ndarray = out.reshape(shape + (3, 3))
    full[~solved] = np.nan
    return full

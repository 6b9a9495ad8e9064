"""The fusion estimators in the paper's studies: maximum likelihood with 4, 5 and all 9
sensors in the accuracy study, their Cramer-Rao bounds, and the tracker on the singular
trajectory."""

from __future__ import annotations

from ..design import Design
from ..fusion.bound import crb, rms_bound
from ..fusion.mle import estimate
from ..fusion.tracker import Tracker
from ..sensors import ACTUATED, ALL_SENSORS

MLE4 = ACTUATED + ("theta3A",)
MLE5 = ACTUATED + ("theta2A", "theta3A")
MLE9 = tuple(ALL_SENSORS)
LABELS = {"mle4": "MLE: theta1A-C + theta3A", "mle5": "MLE: theta1A-C + theta2A + theta3A",
          "mle9": "MLE: all nine joints"}


def accuracy_extra(design: Design, readings, R_true, sigma: float):
    """The MLE with 4, 5 and 9 sensors, as ``run_accuracy``'s ``extra`` estimators:
    ``{key: (label, R, ok)}``.

    Examples
    --------
    >>> from spmkin.studies.accuracy import run_accuracy
    >>> acc = run_accuracy(Design.preset("haptic"), n=10, estimators=(), extra=accuracy_extra)
    >>> list(acc.errors), bool(acc.errors["mle9"].ok.all())
    (['mle4', 'mle5', 'mle9'], True)
    """
    out = {}
    for key, sensors in (("mle4", MLE4), ("mle5", MLE5), ("mle9", MLE9)):
        est = estimate(design, {s: readings[s] for s in sensors}, sigma)
        out[key] = (LABELS[key], est.R, est.ok)
    return out


def accuracy_bounds(design: Design, R_true, sigma: float) -> dict[str, float]:
    """RMS geodesic error (rad) allowed by the bound of each sensor set over the poses.

    Examples
    --------
    >>> import numpy as np
    >>> d = Design.preset("haptic")
    >>> b = accuracy_bounds(d, d.central_rotation(np.array([0.8, 0.9])), 1e-3)
    >>> bool(b["9 sensors"] < b["5 sensors"] < b["4 sensors (theta3A)"])
    True
    """
    return {
        "3 sensors": rms_bound(crb(design, R_true, ACTUATED, sigma)),
        "4 sensors (theta3A)": rms_bound(crb(design, R_true, MLE4, sigma)),
        "4 sensors (theta2A)": rms_bound(crb(design, R_true, ACTUATED + ("theta2A",), sigma)),
        "5 sensors": rms_bound(crb(design, R_true, MLE5, sigma)),
        "9 sensors": rms_bound(crb(design, R_true, MLE9, sigma)),
    }


def trajectory_extra(design: Design, readings, R_true, sigma: float):
    """The tracker (MLE with theta1A-C + theta3A), as ``run_trajectory``'s ``extra`` track:
    ``{key: (label, R, lost)}``.

    Examples
    --------
    >>> import numpy as np
    >>> from spmkin.studies.trajectory import run_trajectory
    >>> traj = run_trajectory(Design.preset("haptic"), n=11, estimators=(),
    ...                       extra=trajectory_extra)
    >>> list(traj.tracks), bool(np.nanmax(traj.tracks["tracker4"].geodesic_error) < 0.01)
    (['tracker4'], True)
    """
    tracker = Tracker(design, MLE4, sigma, initial=R_true[0])
    steps = tracker.run({s: readings[s] for s in MLE4})
    R = steps.R
    lost = steps.lost
    return {"tracker4": ("tracker: MLE theta1A-C + theta3A", R, lost)}

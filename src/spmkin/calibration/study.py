"""Studies of self-calibration on simulated as-built devices.

:func:`as_built_study` is the *as-built device* section of the project's report: the
orientation error of the maximum-likelihood estimate (:func:`spmkin.estimate`) on a perturbed
haptic device with the nominal model, after self-calibration from 4 and from 5 sensors, and
with the true model. :func:`campaign` measures, over many simulated devices, whether the
estimates fall within their predicted sigmas and whether the predicted sigmas match the
empirical scatter. Orientation errors are measured in the device frames (see
:mod:`.simulate`): the frames no reading can tell apart are the drawing's.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..design import Design
from ..fusion import estimate
from ..rotations import geodesic_angle
from ..sensors import ACTUATED, joints_from_readings
from .plan import calibration_poses
from .simulate import perturbed, random_poses, simulate_log
from .solve import calibrate

SENSORS_4 = ACTUATED + ("theta2A",)
SENSORS_5 = ACTUATED + ("theta2A", "theta3A")
FULL = ("offsets", "links", "axes")
DEG = math.pi / 180.0


def estimate_with(design: Design, readings: dict, sigma):
    """:func:`spmkin.estimate` from readings through ``design``'s sensor model: (R, ok).

    Examples
    --------
    >>> from ..inverse import inverse_kinematics
    >>> from ..sensors import ALL_SENSORS, readings_from_joints
    >>> d = Design.preset("haptic").with_sensor_model(offsets={"theta3A": 0.01})
    >>> R_true = d.central_rotation(np.array([0.4]))
    >>> joints = inverse_kinematics(d, R_true).joints
    >>> z = {s: readings_from_joints(d, s, joints[:, ALL_SENSORS.index(s)]) for s in SENSORS_5}
    >>> R, ok = estimate_with(d, z, 1e-3)
    >>> ok.tolist(), bool(geodesic_angle(R, R_true)[0] < 1e-9)
    ([True], True)
    """
    plain = design.replace(offsets=(0.0,) * 9, directions=(1,) * 9)
    joints = {s: joints_from_readings(design, s, z) for s, z in readings.items()}
    est = estimate(plain, joints, sigma)
    return est.R, np.asarray(est.ok)


@dataclass
class AsBuiltStudy:
    """Result of :func:`as_built_study`: per model the geodesic errors of its best fit (rad,
    NaN where there is none), the table rows (``flagged``: fits the estimator did not call
    ok) and the calibrations.

    Examples
    --------
    >>> row = {"model": "nominal", "sensors": 5, "median_deg": 0.3, "rms_deg": 0.35,
    ...        "p95_deg": 0.6, "failed": 0, "flagged": 1}
    >>> s = AsBuiltStudy(errors={}, rows=[row], calibrations={}, device=None, seconds={})
    >>> s.rows[0]["model"]
    'nominal'
    """

    errors: dict
    rows: list
    calibrations: dict
    device: object
    seconds: dict

    def table(self) -> str:
        """The study's rows as a Markdown table (angles in deg).

        Examples
        --------
        >>> row = {"model": "nominal", "sensors": 5, "median_deg": 0.3, "rms_deg": 0.35,
        ...        "p95_deg": 0.6, "failed": 0, "flagged": 1}
        >>> s = AsBuiltStudy(errors={}, rows=[row], calibrations={}, device=None, seconds={})
        >>> print(s.table().splitlines()[2])
        | nominal | 5 | 0.3000 | 0.3500 | 0.6000 | 0 | 1 |
        """
        lines = ["| model | sensors | median (deg) | RMS (deg) | 95 % (deg) | no fit | "
                 "flagged |", "| --- | --- | --- | --- | --- | --- | --- |"]
        for r in self.rows:
            lines.append(f"| {r['model']} | {r['sensors']} | {r['median_deg']:.4f} | "
                         f"{r['rms_deg']:.4f} | {r['p95_deg']:.4f} | {r['failed']} | "
                         f"{r['flagged']} |")
        return "\n".join(lines)


def as_built_study(design: Design | None = None, scale: float = 0.2 * DEG,
                   sigma: float = 0.04 * DEG, n_calibration: int = 500, n_test: int = 1000,
                   seed: int = 0, params=FULL) -> AsBuiltStudy:
    """FK error of the nominal model, the self-calibrated models (4 and 5 sensors) and the true
    model on a perturbed device.

    Parameters
    ----------
    design : Design, default the haptic preset
    scale : float
        Perturbation of every parameter (rad, 1-sigma).
    sigma : float
        Sensor noise (rad).
    n_calibration, n_test : int
        Poses of the calibration logs (planned) and of the test set (random).
    seed : int
    params : what the calibrations identify

    Returns
    -------
    AsBuiltStudy
        ``errors`` keys: ``nominal (4)``, ``nominal (5)``, ``calibrated (4)``,
        ``calibrated (5)``, ``true (4)``, ``true (5)``; ``table()`` in Markdown.

    Examples
    --------
    >>> s = as_built_study(n_calibration=150, n_test=100)  # doctest: +SKIP
    >>> sorted(s.errors)[0]  # doctest: +SKIP
    'calibrated (4)'
    """
    design = design or Design.preset("haptic")
    dev = perturbed(design, scale, seed)
    cals = {}
    seconds = {}
    for label, sensors in (("4", SENSORS_4), ("5", SENSORS_5)):
        plan = calibration_poses(design, n_calibration, params, sensors, sigma, seed=seed + 1)
        log = simulate_log(dev.design, poses=plan.R, sigma=sigma, seed=seed + 2,
                           sensors=sensors, unreachable="drop")
        t0 = time.perf_counter()
        cals[label] = calibrate(design, log.readings, sigma, params=params)
        seconds[label] = time.perf_counter() - t0
    R_test = random_poses(dev.design, n_test, seed + 3, sensors=SENSORS_5)
    test = simulate_log(dev.design, poses=R_test, sigma=sigma, seed=seed + 4,
                        sensors=SENSORS_5)
    errors = {}
    rows = []
    for model, d in (("nominal", design), ("calibrated", None), ("true", dev.design)):
        for label, sensors in (("4", SENSORS_4), ("5", SENSORS_5)):
            dd = cals[label].design if d is None else d
            R, ok = estimate_with(dd, {s: test.readings[s] for s in sensors}, sigma)
            # the best fit of each model, whatever its verdict (a nominal model that is not
            # the device is mostly flagged inconsistent: that is counted apart)
            fit = np.isfinite(R).all(axis=(-2, -1))
            err = np.full(n_test, np.nan)
            err[fit] = geodesic_angle(R[fit], test.R[fit])
            key = f"{model} ({label})"
            errors[key] = err
            e = err[np.isfinite(err)]
            rows.append({"model": model, "sensors": label,
                         "median_deg": float(np.degrees(np.median(e))),
                         "rms_deg": float(np.degrees(np.sqrt(np.mean(e * e)))),
                         "p95_deg": float(np.degrees(np.quantile(e, 0.95))),
                         "failed": int(np.sum(~np.isfinite(err))),
                         "flagged": int(np.sum(fit & ~ok))})
    return AsBuiltStudy(errors, rows, cals, dev, seconds)


def campaign(seeds: int = 50, design: Design | None = None, scale=(0.2 * DEG, 0.5 * DEG),
             sigma: float = 0.04 * DEG, n: int = 500, sensors=SENSORS_5, params=FULL,
             progress: bool = False) -> dict:
    """Over ``seeds`` simulated devices (perturbation uniform in ``scale``), per estimated
    parameter: the fraction of estimates within 3 predicted sigmas of the truth, and the
    ratio of the empirical scatter of (estimate - truth) to the RMS predicted sigma.

    Returns a dict with ``within3`` (overall fraction), ``ratio`` (name -> ratio), ``worst``
    (the largest |ratio - 1|), ``seconds`` (per calibration) and ``plan`` (the pose plan).

    Examples
    --------
    >>> out = campaign(seeds=1, n=12, params="offsets", sigma=0.01 * DEG)
    >>> sorted(out), 0.0 <= out["within3"] <= 1.0
    (['plan', 'ratio', 'seconds', 'within3', 'worst'], True)
    """
    design = design or Design.preset("haptic")
    plan = calibration_poses(design, n, params, sensors, sigma, seed=12345)
    diffs: dict = {}
    preds: dict = {}
    inside = []
    secs = []
    rng = np.random.default_rng(777)
    for s in range(seeds):
        dev = perturbed(design, float(rng.uniform(*scale)), seed=1000 + s)
        log = simulate_log(dev.design, poses=plan.R, sigma=sigma, seed=2000 + s,
                           sensors=sensors, unreachable="drop")
        t0 = time.perf_counter()
        cal = calibrate(design, log.readings, sigma, params=params)
        secs.append(time.perf_counter() - t0)
        for name, (_t, diff, z) in cal.compare(dev.design).items():
            diffs.setdefault(name, []).append(diff)
            preds.setdefault(name, []).append(cal.sigmas[name])
            inside.append(abs(z) <= 3.0)
        if progress:
            print(f"seed {s}: {secs[-1]:.2f} s, held {sorted(cal.held)}")
    ratio = {k: float(np.std(v) / np.sqrt(np.mean(np.square(preds[k]))))
             for k, v in diffs.items()}
    return {"within3": float(np.mean(inside)), "ratio": ratio,
            "worst": float(max(abs(r - 1) for r in ratio.values())),
            "seconds": float(np.mean(secs)), "plan": plan}

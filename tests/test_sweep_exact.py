"""The sweep's fast paths give the values of the general functions they stand for, bit for
bit: the velocity measures (``velocity_analysis``), the percentiles (``np.percentile``), the
MLE (``estimate``) and the task orientations (built once per sweep, handed out as copies)."""

import math

import numpy as np
import pytest

from spmkin import Design, estimate, inverse_kinematics
from spmkin.jacobians import velocity_analysis
from spmkin.sensors import ACTUATED, ALL_SENSORS
from spmkin.sweep import metrics
from spmkin.sweep.engine import warm_up
from spmkin.sweep.grid import design_grid
from spmkin.sweep.metrics import SweepSpec, task_orientations


@pytest.mark.parametrize("name", ["haptic", "agile_eye", "orbita3d", "as_built_haptic"])
def test_dexterity_is_velocity_analysis(name):
    d = Design.preset(name)
    R = task_orientations(d, SweepSpec(samples=200, cone_deg=40.0))
    ik = inverse_kinematics(d, R)
    R, t1 = R[ik.ok], ik.theta1[ik.ok]
    assert len(R) > 50
    va = velocity_analysis(d, R, t1)
    eta, eta_A, det, serial = metrics.dexterity(d, R, t1)
    assert np.array_equal(eta, va.eta) and np.array_equal(eta_A, va.eta_A)
    assert np.array_equal(det, np.linalg.det(va.A)) and np.array_equal(serial, va.serial)


def test_dexterity_at_the_isotropic_pose_is_velocity_analysis():
    # the agile eye's central pose: A orthogonal, three equal singular values (eta = 1)
    d = Design.preset("agile_eye")
    R = d.central_rotation(np.radians([0.0, 20.0]))
    t1 = inverse_kinematics(d, R).theta1
    va = velocity_analysis(d, R, t1)
    eta, eta_A, _, _ = metrics.dexterity(d, R, t1)
    assert np.array_equal(eta, va.eta) and np.array_equal(eta_A, va.eta_A)
    assert eta[0] == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("n", [*range(1, 40), 100, 101, 999])
def test_quantiles_are_numpy_percentile(n):
    rng = np.random.default_rng(n)
    err = rng.exponential(size=n)
    err[rng.random(n) < 0.15] = np.inf
    want = tuple(float(v) for v in np.degrees(np.percentile(err, [50, 90],
                                                            method="inverted_cdf")))
    assert metrics._q(err) == want
    err[0] = np.nan  # NaN wins in numpy: the fallback keeps that
    assert all(math.isnan(v) for v in metrics._q(err))


def test_mle_fast_path_is_estimate():
    (point,) = design_grid([60.0], [100.0], [54.7356103172])
    d = point.design()
    R = task_orientations(d, SweepSpec(samples=80))
    ik = inverse_kinematics(d, R)
    joints = ik.joints[ik.ok]
    noisy = joints + np.random.default_rng(0).normal(scale=1e-3, size=joints.shape)
    for sensor in ("theta2A", "theta3C"):
        sensors = ACTUATED + (sensor,)
        ok, R_fit = metrics._mle(d, noisy, sensors, 1e-3)
        est = estimate(d, {s: noisy[:, ALL_SENSORS.index(s)] for s in sensors}, 1e-3)
        assert np.array_equal(ok, est.ok) and np.array_equal(R_fit, est.R)
        assert ok.any()
    # a design with a reading model goes through estimate itself
    dm = d.with_sensor_model(offsets={"theta1A": 0.01})
    ok, R_fit = metrics._mle(dm, noisy, ACTUATED + ("theta3A",), 1e-3)
    est = estimate(dm, {s: noisy[:, ALL_SENSORS.index(s)] for s in ACTUATED + ("theta3A",)},
                   1e-3)
    assert np.array_equal(ok, est.ok) and np.array_equal(R_fit, est.R)


def test_task_orientations_are_built_once_and_handed_out_as_copies():
    d = Design.preset("haptic")
    spec = SweepSpec(samples=6)
    a = task_orientations(d, spec)
    a[:] = 0.0  # the caller's own array
    b = task_orientations(d, spec)
    assert np.allclose(b @ b.transpose(0, 2, 1), np.eye(3))
    # designs sharing the central axis share the draws; another axis gives other ones
    assert np.array_equal(b, task_orientations(Design.preset("agile_eye"), spec))
    assert not np.array_equal(b, task_orientations(Design.preset("orbita3d"), spec))


def test_warm_up_runs_the_estimators_of_the_spec():
    assert warm_up(SweepSpec(sensors=("theta2B",), samples=1000, draws=3)) > 0.0

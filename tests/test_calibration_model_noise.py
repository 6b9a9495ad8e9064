"""The uncertainty a calibrated design carries: its parameter covariance survives TOML round
trips exactly, and :func:`spmkin.fusion.model_noise.model_covariance` is the orientation error
a parameter error causes (checked against a re-estimate with a displaced design), so that an
estimate with a calibrated design plus the model covariance has d^2 ~ chi2_3."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats
from scipy.spatial.transform import Rotation

import spmkin
from spmkin.calibration import calibrate, perturbed, simulate_log
from spmkin.design import ParameterCovariance, from_toml_text
from spmkin.design.chart import ALL_PARAMETERS, Chart
from spmkin.fusion import estimate
from spmkin.fusion.model_noise import model_covariance

DEG = math.pi / 180
SENSORS = ("theta1A", "theta1B", "theta1C", "theta2A", "theta3A")


def _readings(design, R, sensors, sigma=0.0, rng=None):
    """The readings of the device ``design`` at ``R`` (its sensor model applied)."""
    ik = spmkin.inverse_kinematics(design, R)
    assert ik.ok.all()
    out = {}
    for s in sensors:
        z = spmkin.readings_from_joints(design, s, ik.joints[..., spmkin.ALL_SENSORS.index(s)])
        if sigma:
            z = z + rng.normal(scale=sigma, size=z.shape)
        out[s] = z
    return out


def _poses(design, n, rng):
    R = Rotation.from_rotvec(rng.normal(scale=0.3, size=(4 * n, 3))).as_matrix() @ \
        design.central_rotation(rng.uniform(-1, 1, 4 * n))
    ok = spmkin.inverse_kinematics(design, R).ok & (spmkin.serial_measure(design, R) > 5e-2)
    return R[ok][:n]


@pytest.mark.parametrize("preset", ["haptic", "orbita3d", "as_built_haptic"])
def test_model_covariance_is_the_first_order_error_of_a_displaced_design(preset):
    """A rank-one covariance dx dx^T must give (A dx)(A dx)^T, A dx being the error of an
    estimate made with the design while the readings come from the design displaced by dx."""
    d = spmkin.Design.preset(preset)
    rng = np.random.default_rng(1)
    names = ("offset_theta2A", "alpha1_B", "alpha2_C", "tilt2_uB", "tilt1_vC", "offset_theta1C")
    cols = [ALL_PARAMETERS.index(n) for n in names]
    dx = rng.normal(scale=2e-5, size=len(names))
    x = np.zeros(30)
    x[cols] = dx
    device = Chart(d).design(x)
    R = _poses(d, 12, rng)
    est = estimate(d, _readings(device, R, SENSORS), 0.01 * DEG)
    assert est.ok.all()
    e = Rotation.from_matrix(np.einsum("nij,nkj->nik", est.R, R)).as_rotvec()
    cov = ParameterCovariance(names, tuple(map(tuple, np.outer(dx, dx))))
    C = model_covariance(d.replace(covariance=cov), R, SENSORS)
    predicted = np.einsum("ni,nj->nij", e, e)
    scale = np.max(np.abs(predicted), axis=(1, 2))
    assert np.all(np.max(np.abs(C - predicted), axis=(1, 2)) < 2e-3 * scale)
    # no covariance, no model noise; a covariance of offsets the sensors do not read, none
    assert np.all(model_covariance(d, R, SENSORS) == 0)
    other = ParameterCovariance(("offset_theta2B",), ((1e-4,),))
    assert np.all(model_covariance(d.replace(covariance=other), R, SENSORS) == 0)


def test_model_covariance_checks_its_arguments():
    d = spmkin.Design.preset("haptic")
    cov = ParameterCovariance(("no_such_parameter",), ((1e-6,),))
    R = d.central_rotation(0.2)
    with pytest.raises(spmkin.InputError, match="no_such_parameter"):
        model_covariance(d.replace(covariance=cov), R, SENSORS)
    with pytest.raises(spmkin.InputError, match="at least three"):
        model_covariance(d, R, ("theta1A", "theta1B"))
    with pytest.raises(spmkin.InputError):
        model_covariance("haptic", R, SENSORS)
    with pytest.raises(spmkin.InputError):
        model_covariance(d, np.ones((3, 3)), SENSORS)
    with pytest.raises(spmkin.InputError):
        model_covariance(d, np.ones(3), SENSORS)
    # an unsolved sample (NaN) gives NaN, the others their covariance
    good = ParameterCovariance(("offset_theta1A",), ((1e-6,),))
    R2 = np.stack([R, np.full((3, 3), np.nan)])
    C = model_covariance(d.replace(covariance=good), R2, SENSORS)
    assert np.isfinite(C[0]).all() and np.isnan(C[1]).all()
    assert np.isnan(model_covariance(d, R2, SENSORS)[1]).all()


def _d2(e, C):
    return np.einsum("ni,nij,nj->n", e, np.linalg.inv(C), e)


def calibrated_d2(seeds, n_log=40, n_test=40, sigma=0.01 * DEG, scale=0.2 * DEG):
    """d^2 of estimates with calibrated designs at new poses: (without, with) model noise."""
    nominal = spmkin.Design.preset("haptic")
    sensors = SENSORS + ("theta2B", "theta3C")
    without, with_model = [], []
    for seed in seeds:
        device = perturbed(nominal, scale, seed=seed).design
        log = simulate_log(device, n_log, sigma, seed=seed, sensors=sensors)
        cal = calibrate(nominal, log.readings, sigma, params=["offsets", "links", "axes"])
        assert cal.design.covariance is not None
        rng = np.random.default_rng(1000 + seed)
        R = _poses(device, n_test, rng)
        # readings in the device's frames: the calibration's gauge is the device frames
        z = _readings(device, R, SENSORS, sigma, rng)
        bare = estimate(cal.design.replace(covariance=None), z, sigma)
        est = estimate(cal.design, z, sigma)  # adds the model covariance itself
        ok = est.ok & bare.ok
        assert np.array_equal(est.R[ok], bare.R[ok])  # the same fit, a wider covariance
        added = model_covariance(cal.design, est.R[ok], SENSORS, sigma)
        fine = np.isfinite(added).all(axis=(1, 2))
        assert np.allclose(est.covariance[ok][fine], bare.covariance[ok][fine] + added[fine],
                           rtol=1e-12, atol=0)
        e = Rotation.from_matrix(np.einsum("nij,nkj->nik", est.R[ok], R[ok])).as_rotvec()
        without.append(_d2(e, bare.covariance[ok]))
        with_model.append(_d2(e, est.covariance[ok]))
    return np.concatenate(without), np.concatenate(with_model)


def test_a_calibrated_design_with_its_model_noise_is_calibrated():
    without, with_model = calibrated_d2(range(3))
    assert np.mean(with_model) < np.mean(without)
    print(f"mean d^2 {np.mean(without):.2f} without, {np.mean(with_model):.2f} with")
    assert 1.5 < np.mean(with_model) < 4.5
    assert np.mean(with_model > stats.chi2.ppf(1 - 1e-3, 3)) < 0.02


@pytest.mark.slow
def test_model_noise_campaign():
    without, with_model = calibrated_d2(range(20), n_test=100)
    tail = stats.chi2.ppf(1 - 1e-2, 3)
    print(f"\nmodel noise: {len(with_model)} estimates with 20 calibrated designs; mean d^2 "
          f"{np.mean(without):.2f} without, {np.mean(with_model):.2f} with the model "
          f"covariance; beyond the 1 % tail {np.mean(without > tail):.3f} / "
          f"{np.mean(with_model > tail):.3f}")
    assert 2.4 < np.mean(with_model) < 3.6
    assert np.mean(with_model > tail) < 0.03


def test_calibrated_design_and_its_covariance_survive_toml_round_trips(tmp_path):
    nominal = spmkin.Design.preset("haptic")
    device = perturbed(nominal, 0.2 * DEG, seed=4).design
    log = simulate_log(device, 30, 0.01 * DEG, seed=4, sensors=SENSORS + ("theta2B",))
    cal = calibrate(nominal, log.readings, 0.01 * DEG, params=["offsets", "links", "axes"])
    d = cal.design
    text = d.to_toml()
    back = from_toml_text(text)
    assert back == d and back.covariance == d.covariance and back.legs == d.legs
    assert back.offsets == d.offsets and back.to_toml() == text
    path = tmp_path / "cal.toml"
    path.write_text(text)
    again = spmkin.Design.from_toml(path)
    assert again.covariance == d.covariance and again.legs == d.legs
    assert np.array_equal(again.kernel_params.packed, d.kernel_params.packed)

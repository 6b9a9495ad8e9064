"""The physics simulation of the singular trajectory: reproducible, checked against MuJoCo's
truth and the kinematics."""

from __future__ import annotations

import math

import numpy as np
import pytest

import spmkin

pytest.importorskip("mujoco")

from spmkin.studies.physics import figure_physics, run_physics  # noqa: E402

DEG = math.pi / 180.0


@pytest.fixture(scope="module")
def short():
    # phi 40 -> 44 -> 40 deg: away from the singularity, every estimator must follow
    return run_physics(spmkin.Design.preset("haptic"), seed=3, duration=1.0,
                       phi_turn=44 * DEG, scenarios=("zero-g", "gravity+payload"))


def test_the_study_is_reproducible_from_its_seed(short):
    again = run_physics(spmkin.Design.preset("haptic"), seed=3, duration=1.0,
                        phi_turn=44 * DEG, scenarios=("zero-g",), estimators=("theta3A",))
    a, b = short.scenarios["zero-g"], again.scenarios["zero-g"]
    np.testing.assert_array_equal(a.R_true, b.R_true)
    for s in spmkin.ALL_SENSORS:
        np.testing.assert_array_equal(a.readings[s], b.readings[s])
    np.testing.assert_array_equal(a.estimators["theta3A"].R, b.estimators["theta3A"].R)
    other = run_physics(spmkin.Design.preset("haptic"), seed=4, duration=0.3,
                        phi_turn=44 * DEG, scenarios=("zero-g",), estimators=("theta3A",))
    assert not np.array_equal(other.scenarios["zero-g"].readings["theta1A"],
                              a.readings["theta1A"])


def test_the_truth_is_a_closed_pose_of_the_kinematics(short):
    for sc in short.scenarios.values():
        # MuJoCo's platform and joints satisfy spmkin's kinematics: its own joint angles are
        # the IK of its platform orientation (soft constraints: to well below the noise)
        ik = spmkin.inverse_kinematics(spmkin.Design.preset("haptic"), sc.R_true)
        assert ik.ok.all()
        diff = spmkin.wrap_angle(ik.joints - sc.joints_true)
        # MuJoCo's constraints are soft: the inertial and gravity loads open the loops, by
        # less than half the sensors' noise (0.04 deg)
        bound = 0.02 * DEG
        assert np.abs(diff).max() < bound
        assert sc.mode_distance.max() < 0.1 * DEG  # the FK of the opened loops
        assert not sc.mode_changed
        # away from the singularity the servos follow the command within their lag and sag
        # (0.3-0.5 deg, amplified by the platform near the singularity: kp = 20 N m/rad)
        assert sc.departure.max() < 1.0 * DEG


def test_every_estimator_follows_away_from_the_singularity(short):
    for sc in short.scenarios.values():
        for key, tr in sc.estimators.items():
            # three sensors amplify the noise near the singularity (the paper's Fig. 5), but
            # no estimator jumps to another mode here
            bound = 2.0 if key in ("fk3", "fk3_best", "tracker3") else 0.3
            assert tr.max_error() < bound * DEG, (sc.name, key)
            assert tr.ok.mean() > 0.9, (sc.name, key, tr.statuses())


def test_readings_carry_the_stated_noise(short):
    sc = short.scenarios["zero-g"]
    noise = spmkin.wrap_angle(np.stack([sc.readings[s] for s in spmkin.ALL_SENSORS], -1)
                              - sc.joints_true)
    assert abs(noise.std() / (0.04 * DEG) - 1) < 0.05


def test_the_paper_path_through_the_singularity(tmp_path):
    """phi 40 -> 60 -> 40 deg under gravity: the four-sensor closed forms and the 9-sensor
    estimators follow MuJoCo's truth wherever it goes; where det(A) of the truth changes sign
    the platform is at the central singularity (phi = 50 deg); the figure is written."""
    study = run_physics(spmkin.Design.preset("haptic"), seed=0, duration=2.0,
                        scenarios=("gravity",), estimators=("theta3A", "mle9", "fk3_best"))
    sc = study.scenarios["gravity"]
    assert sc.command_crossings.size == 2
    for i in sc.crossings:
        assert abs(sc.phi_true[i] - 50 * DEG) < 0.5 * DEG
        assert sc.departure[i] < 45 * DEG
    for key in ("theta3A", "mle9"):
        tr = sc.estimators[key]
        assert np.nanmedian(tr.error) < 0.1 * DEG
    # the oracle mode choice of three sensors: the noise amplified near the singularity
    assert np.nanmedian(sc.estimators["fk3_best"].error) < 1.0 * DEG
    path = tmp_path / "physics.png"
    figure_physics(study, path)
    assert path.stat().st_size > 10_000
    assert "physics simulation of the singular trajectory" in study.summary()


@pytest.mark.parametrize("kwargs, message", [
    (dict(seed=-1), "Expected seed as a whole number >= 0, got -1"),
    (dict(duration=0.0), "Expected duration finite and > 0, got 0.0"),
    (dict(scenarios=("moon",)), "Expected scenarios among zero-g, gravity"),
    (dict(estimators=("fk4",)), "Expected estimators among fk3"),
    (dict(sigma=float("nan")), "Expected sigma finite and > 0"),
])
def test_bad_arguments_raise_typed_errors(kwargs, message):
    with pytest.raises(spmkin.InputError, match=message):
        run_physics(spmkin.Design.preset("haptic"), **kwargs)

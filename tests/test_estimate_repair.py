"""Issue 17 (trust, third round) for the estimator: the fold starts of the global search, the
five-sensor repair that blames a sensor only when it stands out, the power of
``RedundantFKSolution.hidden_fault`` on every design, and typed errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import spmkin
from spmkin.fusion import Tracker, crb, estimate
from spmkin.status import Status

DEG = math.pi / 180
SIG = 0.04 * DEG


def _readings(design, R, sensors, rng=None, sigma=SIG):
    joints = spmkin.inverse_kinematics(design, R).joints
    out = {}
    for s in sensors:
        v = joints[..., spmkin.ALL_SENSORS.index(s)]
        if rng is not None:
            v = v + rng.normal(scale=sigma, size=np.shape(v))
        out[s] = np.angle(np.exp(1j * v))
    return out


# ------------------------------------------------------------------ the five-sensor repair
S5 = spmkin.ACTUATED + ("theta3A", "theta3B")


@pytest.mark.parametrize("through", [True, False])
def test_repair_blames_a_sensor_only_when_it_stands_out(haptic, through):
    """A 2 deg fault on theta3A, a motion through haptic's central singularity (or far from
    it): every GLITCH drops theta3A; where dropping theta3B fits about as well the sample is
    INCONSISTENT and names both."""
    rng = np.random.default_rng(3)
    phi = np.radians(np.linspace(40.0, 60.0, 300)) if through else \
        np.radians(np.linspace(25.0, 35.0, 300))
    R = haptic.central_rotation(phi)
    z = _readings(haptic, R, S5, rng)
    z["theta3A"] = z["theta3A"] + 2 * DEG
    res = Tracker(haptic, S5, SIG, initial=R[0]).run(z)
    glitch = res.status == Status.GLITCH
    assert glitch.sum() > (100 if through else 290)
    right = glitch & (res.dropped == "theta3A")
    # before: 60 of 1000 GLITCH samples through the singularity dropped theta3B; now a wrong
    # drop needs the right repair to fit at least `ambiguity` worse (a chi-square-1 of ~17
    # at 4 sigma of noise, here once in 300 samples)
    assert glitch.sum() - right.sum() <= (2 if through else 0)
    err = spmkin.geodesic_angle(res.R[right], R[right])
    assert np.all(err < 6 * np.sqrt(np.linalg.eigvalsh(res.covariance[right])[:, -1]))
    inc = np.flatnonzero(res.status == Status.INCONSISTENT)
    named = [i for i in inc if "theta3A" in res.reason[i] and "theta3B" in res.reason[i]]
    if through:
        assert len(named) > 0
    for i in named:
        assert "cannot be told" in res.reason[i]
    assert not np.any(res.ok)  # the fault is on every sample: nothing is ok


# ------------------------------------------------------------------ hidden_fault's power
def _random_cone(rng):
    from test_fusion_coverage import random_cone_design
    return random_cone_design(rng)


@pytest.mark.parametrize("name,sensor", [("orbita3d", "theta3A"), ("haptic", "theta3A"),
                                         ("agile_eye", "theta3A"), ("cone", "theta3B")])
def test_a_fault_of_hidden_fault_passes_at_most_20_percent(name, sensor):
    rng = np.random.default_rng(11)
    design = _random_cone(rng) if name == "cone" else spmkin.Design.preset(name)
    R = Rotation.from_rotvec(rng.normal(scale=0.3, size=(400, 3))).as_matrix() @ \
        design.central_rotation(rng.uniform(-math.pi, math.pi, 400))
    ik = spmkin.inverse_kinematics(design, R)
    R = R[ik.ok][:60]
    clean = _readings(design, R, spmkin.ACTUATED + (sensor,))
    t1 = np.stack([clean[s] for s in spmkin.ACTUATED], axis=-1)
    sol = spmkin.forward_kinematics_redundant(design, t1, sensor, clean[sensor], sigma=SIG)
    keep = sol.ok & (sol.hidden_fault < math.pi)
    assert keep.sum() > 20
    h = sol.hidden_fault[keep]
    t1, val = t1[keep], clean[sensor][keep]
    reps = 40
    passed = np.zeros(h.size)
    for i in range(4):  # each reading, both signs
        for sign in (-1.0, 1.0):
            for _ in range(reps // 8):
                tt = t1 + rng.normal(scale=SIG, size=t1.shape)
                vv = val + rng.normal(scale=SIG, size=val.shape)
                if i < 3:
                    tt[:, i] += sign * 1.05 * h
                else:
                    vv = vv + sign * 1.05 * h
                faulty = spmkin.forward_kinematics_redundant(design, tt, sensor, vv, sigma=SIG)
                passed += faulty.ok
    rate = passed / reps  # per pose, over the four readings and both signs
    # the property bounds the pass rate of each reading and sign by 20 %; averaged over the
    # eight, and with 40 draws per pose, well below that
    assert rate.mean() < 0.1
    assert rate.max() <= 0.3


def test_hidden_fault_keeps_its_examples_and_shape(haptic):
    R = haptic.central_rotation(np.radians([10.0, 20.0, 30.0])).reshape(3, 1, 3, 3)
    ik = spmkin.inverse_kinematics(haptic, R)
    sol = spmkin.forward_kinematics_redundant(haptic, ik.theta1, "theta3A", ik.theta3[..., 0])
    assert sol.hidden_fault.shape == (3, 1)
    assert np.all((sol.hidden_fault > 4 * SIG) & (sol.hidden_fault < 5 * DEG))


# ------------------------------------------------------------------ typed errors
S4 = spmkin.ACTUATED + ("theta3A",)


@pytest.mark.parametrize("sigma", [-1.0, math.nan, math.inf, 0.0, "0.01", True, 1e-3 + 0j,
                                   {"theta1A": 1e-3, "theta1B": 1e-3, "theta1C": 1e-3,
                                    "theta3A": -1.0},
                                   {"theta1A": 1e-3, "theta1B": 1e-3, "theta1C": 1e-3,
                                    "theta3A": math.nan}])
def test_bad_sigma_is_a_typed_error_everywhere(haptic, sigma):
    R = haptic.central_rotation(0.5)
    z = {s: float(v) for s, v in _readings(haptic, R, S4).items()}
    t1 = [z[s] for s in spmkin.ACTUATED]
    for call in (lambda: estimate(haptic, z, sigma), lambda: crb(haptic, R, S4, sigma),
                 lambda: Tracker(haptic, S4, sigma),
                 lambda: spmkin.forward_kinematics_redundant(haptic, t1, "theta3A",
                                                             z["theta3A"], sigma=sigma)):
        with pytest.raises(spmkin.InputError, match="Expected sigma"):
            call()


@pytest.mark.parametrize("bad", [0.5 + 0.1j, np.array([0.5 + 0.0j]), "0.5", b"0.5", [0.5, "a"],
                                 None, math.nan, True])
def test_bad_readings_are_typed_errors_naming_the_sensor(haptic, bad):
    R = haptic.central_rotation(0.5)
    z = {s: float(v) for s, v in _readings(haptic, R, S4).items()}
    z["theta3A"] = bad
    with pytest.raises(spmkin.InputError, match="theta3A"):
        estimate(haptic, z, SIG)
    t1 = [z[s] for s in spmkin.ACTUATED]
    with pytest.raises(spmkin.InputError, match="theta3A"):
        spmkin.forward_kinematics_redundant(haptic, t1, "theta3A", bad)
    t1[1] = bad
    with pytest.raises(spmkin.InputError, match="theta1"):
        spmkin.forward_kinematics_redundant(haptic, t1, "theta3A", 0.5)


@pytest.mark.parametrize("bad", [np.eye(3) * (1 + 0j), "eye", np.eye(3) * 2, [[1, 0], [0, 1]]])
def test_bad_rotations_are_typed_errors(haptic, bad):
    R = haptic.central_rotation(0.5)
    z = {s: float(v) for s, v in _readings(haptic, R, S4).items()}
    with pytest.raises(spmkin.InputError):
        estimate(haptic, z, SIG, initial=bad)
    with pytest.raises(spmkin.InputError):
        crb(haptic, bad, S4, SIG)


@pytest.mark.parametrize("kw", [dict(p_value="0.1"), dict(p_value=math.nan), dict(p_value=1.0),
                                dict(chi2_threshold=math.nan), dict(chi2_threshold="3"),
                                dict(chi2_threshold=-1.0), dict(ambiguity=math.nan),
                                dict(ambiguity=-1), dict(separation="2"),
                                dict(max_iterations=2.5), dict(max_iterations="10"),
                                dict(max_iterations=True)])
def test_bad_options_are_typed_errors(haptic, kw):
    R = haptic.central_rotation(0.5)
    z = {s: float(v) for s, v in _readings(haptic, R, S4).items()}
    with pytest.raises(spmkin.InputError, match=next(iter(kw))):
        estimate(haptic, z, SIG, **kw)

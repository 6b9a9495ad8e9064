import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import spmkin
from conftest import designs, pose_near_center, rotations
from spmkin import InputError, UnknownSensorError
from spmkin.status import Status

DEG = math.pi / 180.0


def reading(ik, sensor):
    joint, leg = int(sensor[5]), "ABC".index(sensor[6])
    return (ik.theta2 if joint == 2 else ik.theta3)[..., leg]


def check_verdicts(sol):
    """ok, status and reason agree with the published thresholds and diagnostics."""
    ill = (sol.margin < sol.min_margin) | (sol.condition < sol.min_condition)
    np.testing.assert_array_equal(sol.status == Status.ILL_POSED, ill)
    good = ~ill & (sol.residual <= sol.max_residual) & (sol.sigma <= sol.max_sigma) & (
        sol.nonlinearity <= sol.max_nonlinearity)
    np.testing.assert_array_equal(sol.ok, good)
    reasons = np.atleast_1d(sol.reason)
    assert all((r == "") == o for r, o in zip(reasons, np.atleast_1d(sol.ok), strict=True))
    cov = sol.covariance[~ill]
    if cov.size:
        np.testing.assert_allclose(cov, np.swapaxes(cov, -1, -2), rtol=0, atol=1e-300)
        lam = np.linalg.eigvalsh(cov)
        np.testing.assert_allclose(np.sqrt(lam[..., -1]), sol.sigma[~ill], rtol=1e-6)
        assert np.all(lam[..., 0] >= -1e-12 * lam[..., -1])


@given(designs(), rotations(), st.sampled_from(spmkin.PASSIVE))
def test_every_passive_sensor_gives_back_the_pose(design, pose, sensor):
    R = pose_near_center(design, *pose)
    ik = spmkin.inverse_kinematics(design, R)
    assume(ik.ok)
    sol = spmkin.forward_kinematics_redundant(design, ik.theta1, sensor, reading(ik, sensor))
    assert 0.0 <= sol.condition <= 1.0
    check_verdicts(sol)
    assume(sol.status != Status.ILL_POSED)
    assert spmkin.geodesic_angle(sol.R, R) < 1e-9
    assert sol.residual < 1e-12
    assert abs(sol.consistency) < 1e-3  # exact readings: |q| = 1


@pytest.mark.parametrize("sensor", spmkin.PASSIVE)
def test_haptic_is_well_posed_at_its_parallel_singularity(haptic, sensor):
    """The fourth sensor sees the self-rotation the actuators miss (the paper's point)."""
    phis = np.radians(np.linspace(40, 60, 21))
    R = haptic.central_rotation(phis)
    ik = spmkin.inverse_kinematics(haptic, R)
    sol = spmkin.forward_kinematics_redundant(haptic, ik.theta1, sensor, reading(ik, sensor))
    assert sol.ok.all() and sol.condition.min() > 0.1
    assert np.max(spmkin.geodesic_angle(sol.R, R)) < 1e-12
    assert np.degrees(sol.sigma).max() < 0.5


def test_agile_eye_case_1_is_ill_posed(agile_eye):
    """alpha2 = 90 deg: knowing theta2A leaves two platform orientations (condition 0)."""
    rng = np.random.default_rng(0)
    R = Rotation.from_rotvec(rng.normal(scale=0.4, size=(50, 3))).as_matrix() @ \
        agile_eye.central_rotation(0.3)
    ik = spmkin.inverse_kinematics(agile_eye, R)
    assert ik.ok.all()
    for sensor in ("theta2A", "theta2B", "theta2C"):
        sol = spmkin.forward_kinematics_redundant(agile_eye, ik.theta1, sensor,
                                                  reading(ik, sensor))
        assert (sol.condition < 1e-8).all()
        assert not sol.ok.any() and np.isnan(sol.R).all()
        assert (sol.status == Status.ILL_POSED).all()
        assert all(r.startswith("ill-posed: " + sensor) for r in sol.reason)
    sol = spmkin.forward_kinematics_redundant(agile_eye, ik.theta1, "theta3A", ik.theta3[:, 0])
    check_verdicts(sol)
    assert sol.ok.mean() > 0.8
    posed = sol.status != Status.ILL_POSED
    assert np.max(spmkin.geodesic_angle(sol.R[posed], R[posed])) < 1e-10


def test_noise_raises_the_residual_and_bad_readings_are_flagged(haptic):
    R = haptic.central_rotation(np.radians(30))
    ik = spmkin.inverse_kinematics(haptic, R)
    noisy = spmkin.forward_kinematics_redundant(haptic, ik.theta1 + 1e-3, "theta3A",
                                                ik.theta3[0])
    assert noisy.ok and 1e-6 < noisy.residual < 1e-2
    wild = spmkin.forward_kinematics_redundant(haptic, ik.theta1 + [0, 1.0, -1.0], "theta3A",
                                               ik.theta3[0] + 2.0)
    assert not wild.ok and wild.reason.split(":")[0] in ("inconsistent readings", "ill-posed",
                                                         "uncertain")


def fd_jacobian(design, x, sensor, h=1e-6):
    """Central differences of the closed form's R: (3, 4) rotation-vector columns in {B}."""
    def solve(x):
        return spmkin.forward_kinematics_redundant(design, x[:3], sensor, x[3], min_margin=0,
                                                   max_sigma=np.inf).R
    J = np.empty((3, 4))
    for i in range(4):
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        xm[i] -= h
        J[:, i] = Rotation.from_matrix(solve(xp) @ solve(xm).T).as_rotvec() / (2 * h)
    return J


@pytest.mark.parametrize("sensor", spmkin.PASSIVE)
@pytest.mark.parametrize("which", ["haptic", "cone"])
def test_covariance_is_the_closed_forms_own_first_order_propagation(sensor, which):
    """Sigma = J diag(sigma^2) J^T with J the derivative of the closed form it evaluates, at
    noisy (inconsistent) readings: checked column by column against central differences."""
    design = (spmkin.Design.preset("haptic") if which == "haptic" else
              spmkin.Design(*np.radians([70, 80, 60, 20]), base=("cone", np.radians(60))))
    rng = np.random.default_rng(3)
    R = Rotation.from_rotvec(rng.normal(scale=0.3, size=(200, 3))).as_matrix() @ \
        design.central_rotation(rng.uniform(-np.pi, np.pi, 200))
    ik = spmkin.inverse_kinematics(design, R)
    ik = spmkin.inverse_kinematics(design, R[np.argmax(ik.ok)])
    assert ik.ok
    x = np.r_[ik.theta1, reading(ik, sensor)] + rng.normal(scale=0.01, size=4)
    J = fd_jacobian(design, x, sensor)
    names = spmkin.ACTUATED + (sensor,)
    sig = {"theta1A": 1e-3, "theta1B": 2e-3, "theta1C": 0.5e-3, sensor: 1.5e-3}
    sol = spmkin.forward_kinematics_redundant(design, x[:3], sensor, x[3], sigma=sig,
                                              min_margin=0, max_sigma=np.inf)
    D = np.array([sig[s] for s in names]) ** 2
    ref = J @ np.diag(D) @ J.T
    np.testing.assert_allclose(sol.covariance, ref, rtol=1e-6, atol=1e-8 * np.abs(ref).max())
    for i, name in enumerate(names):  # one sensor at a time: the column itself
        one = {s: (1.0 if s == name else 1e-12) for s in names}
        cov = spmkin.forward_kinematics_redundant(design, x[:3], sensor, x[3], sigma=one,
                                                  min_margin=0, max_sigma=np.inf).covariance
        col = J[:, i]
        np.testing.assert_allclose(cov, np.outer(col, col), rtol=1e-6,
                                   atol=1e-7 * max(1.0, col @ col))
    assert math.isclose(float(sol.sigma) ** 2, np.linalg.eigvalsh(ref)[-1], rel_tol=1e-6)


def test_sigma_scales_the_covariance_and_max_sigma_flags(haptic):
    R = haptic.central_rotation(np.radians([20, 45, 70]))
    ik = spmkin.inverse_kinematics(haptic, R)
    a = spmkin.forward_kinematics_redundant(haptic, ik.theta1, "theta3A", ik.theta3[:, 0],
                                            sigma=1e-4)
    b = spmkin.forward_kinematics_redundant(haptic, ik.theta1, "theta3A", ik.theta3[:, 0],
                                            sigma=2e-4)
    np.testing.assert_allclose(b.covariance, 4 * a.covariance, rtol=1e-12)
    np.testing.assert_allclose(b.sigma, 2 * a.sigma, rtol=1e-12)
    tight = spmkin.forward_kinematics_redundant(haptic, ik.theta1, "theta3A", ik.theta3[:, 0],
                                                max_sigma=0.5 * float(a.sigma.min()),
                                                sigma=1e-4)
    assert not tight.ok.any() and (tight.status == Status.UNCERTAIN).all()
    assert np.isfinite(tight.R).all()  # an uncertain answer is still given
    r = tight.reason[0]
    assert r.startswith("uncertain: propagated 1-sigma ") and "> max_sigma" in r
    assert f"{math.degrees(a.sigma[0]):.3g} deg" in r


def test_readings_go_through_the_sensor_model(haptic):
    R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
    ik = spmkin.inverse_kinematics(haptic, R)
    model = haptic.with_sensor_model(offsets={"theta1B": 0.3, "theta3A": -1.0},
                                     directions={"theta1C": -1, "theta3A": -1})
    z1 = np.stack([spmkin.sensors.readings_from_joints(model, s, ik.theta1[k])
                   for k, s in enumerate(spmkin.ACTUATED)])
    z4 = spmkin.sensors.readings_from_joints(model, "theta3A", ik.theta3[0])
    sol = spmkin.forward_kinematics_redundant(model, z1, "theta3A", z4)
    ref = spmkin.forward_kinematics_redundant(haptic, ik.theta1, "theta3A", ik.theta3[0])
    assert sol.ok and spmkin.geodesic_angle(sol.R, R) < 1e-12
    np.testing.assert_allclose(sol.covariance, ref.covariance, rtol=1e-9)
    # the raw readings taken as joint angles give another (wrong) pose
    raw = spmkin.forward_kinematics_redundant(haptic, z1, "theta3A", z4, min_margin=0)
    assert not (raw.ok and spmkin.geodesic_angle(raw.R, R) < 1e-6)


def test_batch_shapes_broadcast_and_parallel(haptic):
    R = haptic.central_rotation(np.linspace(0.2, 1.2, 5000))
    ik = spmkin.inverse_kinematics(haptic, R)
    big = spmkin.forward_kinematics_redundant(haptic, ik.theta1, "theta3B", ik.theta3[:, 1])
    small = spmkin.forward_kinematics_redundant(haptic, ik.theta1[:3], "theta3B",
                                                ik.theta3[:3, 1])
    np.testing.assert_allclose(big.R[:3], small.R, atol=1e-15)
    np.testing.assert_allclose(big.covariance[:3], small.covariance, rtol=1e-13)
    np.testing.assert_array_equal(big.status[:3], small.status)
    t1 = ik.theta1[:6].reshape(2, 3, 3)
    sol = spmkin.forward_kinematics_redundant(haptic, t1, "theta2C", ik.theta2[:6, 2].reshape(2, 3))
    assert sol.R.shape == (2, 3, 3, 3) and sol.ok.shape == (2, 3)
    assert sol.covariance.shape == (2, 3, 3, 3) and sol.sigma.shape == (2, 3)
    # one reading broadcast over several actuated triples
    sol = spmkin.forward_kinematics_redundant(haptic, t1, "theta2C", 0.1)
    assert sol.R.shape == (2, 3, 3, 3)
    one = spmkin.forward_kinematics_redundant(haptic, ik.theta1[0], "theta3A", ik.theta3[0, 0])
    assert one.R.shape == (3, 3) and one.ok.shape == () and one.covariance.shape == (3, 3)
    assert isinstance(one.reason, str)


def test_bad_inputs(haptic):
    t1 = np.zeros((4, 3))
    fk = spmkin.forward_kinematics_redundant
    with pytest.raises(UnknownSensorError, match="theta4A"):
        fk(haptic, t1, "theta4A", 0.0)
    with pytest.raises(InputError, match="passive joint.*actuated theta1B"):
        fk(haptic, t1, "theta1B", 0.0)
    with pytest.raises(InputError, match="Expected sensor as a passive sensor name.*Design"):
        fk(haptic, t1, haptic, 0.0)
    with pytest.raises(InputError, match="Expected design as a spmkin.Design, got str"):
        fk("haptic", t1, "theta3A", 0.0)
    bad = t1.copy()
    bad[2, 1] = np.nan
    with pytest.raises(InputError, match=r"Expected theta1 finite, got nan at index \(2, 1\)"):
        fk(haptic, bad, "theta3A", np.zeros(4))
    with pytest.raises(InputError, match=r"Expected theta3A finite, got inf at index \(3,\)"):
        fk(haptic, t1, "theta3A", [0, 0, 0, math.inf])
    with pytest.raises(InputError, match="theta3A of a shape that broadcasts"):
        fk(haptic, t1, "theta3A", np.zeros(3))
    with pytest.raises(InputError, match=r"theta1 of shape \(\.\.\., 3\)"):
        fk(haptic, np.zeros(2), "theta3A", 0.0)
    with pytest.raises(InputError, match=r"Expected theta1 as real numbers.*'a' at index \(1,"
                                          r" 2\)"):
        fk(haptic, [[0, 0, 0], [0, 0, "a"]], "theta3A", 0.0)
    with pytest.raises(InputError, match=r"Expected theta3A as real numbers.*1j.*\(1,\)"):
        fk(haptic, t1, "theta3A", np.array([0, 1j, 0, 0]))
    with pytest.raises(InputError, match="Expected theta1 as angles.*got a Design"):
        fk(haptic, haptic, "theta3A", 0.0)
    with pytest.raises(InputError, match="with one shape"):
        fk(haptic, [[0, 0, 0], [0, 0]], "theta3A", 0.0)
    with pytest.raises(InputError, match=r"sigma\['theta3A'\] in \[1e-12, pi\] rad"):
        fk(haptic, t1, "theta3A", 0.0, sigma={"theta1A": 1e-3, "theta1B": 1e-3,
                                               "theta1C": 1e-3, "theta3A": -1.0})
    with pytest.raises(InputError, match=r"only, got \['theta2A'\] too; and no value for "
                                          r"\['theta3A'\]"):
        fk(haptic, t1, "theta3A", 0.0, sigma={"theta1A": 1e-3, "theta1B": 1e-3,
                                               "theta1C": 1e-3, "theta2A": 1e-3})
    with pytest.raises(UnknownSensorError, match="theta9Z"):
        fk(haptic, t1, "theta3A", 0.0, sigma={"theta9Z": 1.0})
    for bad_sigma in (0.0, math.nan, "0.1", 1j):
        with pytest.raises(InputError, match=r"Expected sigma in \[1e-12, pi\] rad"):
            fk(haptic, t1, "theta3A", 0.0, sigma=bad_sigma)
    with pytest.raises(InputError, match="Expected max_sigma as a positive number"):
        fk(haptic, t1, "theta3A", 0.0, max_sigma=-1.0)


def test_a_faulty_reading_is_inconsistent_not_ok():
    """A 2 deg fault on theta1A passed the fixed closure residual (0.05, about 70 noise sigmas)
    as ok, with a stated sigma of 0.06 deg and an error of 1.8 deg; the redundancy tested
    against its own noise catches it, and consistent noisy readings pass at about 1e-4."""
    d = spmkin.Design.preset("haptic")
    R = spmkin.rotation_from_euler(*np.radians([140, 50, 30]))
    ik = spmkin.inverse_kinematics(d, R)
    t = ik.theta1.copy()
    t[0] += np.radians(2.0)
    red = spmkin.forward_kinematics_redundant(d, t, "theta3A", ik.theta3[0])
    assert red.status == spmkin.Status.INCONSISTENT
    assert "noise sigmas" in red.reason
    off = spmkin.forward_kinematics_redundant(d, t, "theta3A", ik.theta3[0],
                                              max_consistency=np.inf)
    assert off.ok  # the old verdict, with the test switched off
    rng = np.random.default_rng(3)
    sig = np.radians(0.04)
    Rs = spmkin.rotation_from_euler(*np.radians([rng.uniform(120, 180, 4000),
                                                 rng.uniform(30, 60, 4000),
                                                 rng.uniform(0, 90, 4000)]))
    iks = spmkin.inverse_kinematics(d, Rs)
    iks = spmkin.inverse_kinematics(d, Rs[iks.ok])
    t1 = iks.theta1 + rng.normal(scale=sig, size=iks.theta1.shape)
    v = iks.theta3[:, 0] + rng.normal(scale=sig, size=len(t1))
    noisy = spmkin.forward_kinematics_redundant(d, t1, "theta3A", v, sigma=sig,
                                                max_consistency=np.inf)
    c = noisy.consistency[noisy.ok]
    assert len(c) > 2000
    assert abs(np.mean(c)) < 0.1 and abs(np.std(c) - 1) < 0.1  # standard normal
    assert np.mean(np.abs(c) > 3.8906) < 2e-3


@pytest.mark.parametrize("bad", [0.0, 1e-300, 10.0, -1.0, np.nan])
def test_sigma_outside_its_range_is_refused(bad):
    d = spmkin.Design.preset("haptic")
    with pytest.raises(spmkin.InputError, match="1e-12, pi"):
        spmkin.forward_kinematics_redundant(d, np.zeros(3), "theta3A", 0.0, sigma=bad)


@pytest.mark.parametrize("k", range(4))
def test_a_fault_of_the_stated_hidden_size_is_caught_on_every_reading(k):
    """``hidden_fault`` is the largest fault the consistency test misses (80 % power, 4.73
    noise sigmas of the redundancy): a fault of that size on any one noise-free reading
    reaches at least that many sigmas, so it is inconsistent; at the central singularity the
    passive reading is not seen at all (pi)."""
    d = spmkin.Design.preset("haptic")
    R = spmkin.rotation_from_euler(*np.radians([150, 45, 60]))
    ik = spmkin.inverse_kinematics(d, R)
    sol = spmkin.forward_kinematics_redundant(d, ik.theta1, "theta3A", ik.theta3[0])
    b = float(sol.hidden_fault)
    assert 0 < b < np.radians(2)
    t1, v = ik.theta1.copy(), float(ik.theta3[0])
    if k < 3:
        t1[k] += b
    else:
        v += b
    bad = spmkin.forward_kinematics_redundant(d, t1, "theta3A", v)
    assert bad.status == Status.INCONSISTENT
    assert abs(float(bad.consistency)) >= 0.95 * 4.7322
    Rs = d.central_rotation(np.radians(50.0))
    iks = spmkin.inverse_kinematics(d, Rs)
    near = spmkin.forward_kinematics_redundant(d, iks.theta1, "theta3A", iks.theta3[0])
    # the first order sees nothing there (pi); the closed form itself catches faults of a
    # few degrees (issue 17: hidden_fault from the nonlinear closed form)
    assert float(near.hidden_fault) > 4 * b

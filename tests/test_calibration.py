"""Self-calibration: the chart and reading model against the library's IK, exact and noisy
recovery of simulated devices, gauges and refused parameters, outliers, TOML, plans, CLI."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

import spmkin
from spmkin import Design, inverse_kinematics
from spmkin.calibration import (
    ALL_PARAMETERS,
    Chart,
    calibrate,
    perturbed,
    random_poses,
    simulate_log,
)
from spmkin.calibration.model import frame_rotated, joint_angles, rodrigues
from spmkin.calibration.plan import calibration_poses
from spmkin.errors import InputError, UnknownSensorError

DEG = math.pi / 180.0
S4 = ("theta1A", "theta1B", "theta1C", "theta2A")
S5 = S4 + ("theta3A",)
FULL = ["offsets", "links", "axes"]
GAUGE_RULE = {"tilt1_uA", "tilt2_uA", "tilt1_uB", "tilt1_vA", "tilt2_vA", "tilt1_vB"}


def wrapped(a):
    return np.arctan2(np.sin(a), np.cos(a))


@pytest.fixture(scope="module")
def haptic():
    return Design.preset("haptic")


@pytest.fixture(scope="module")
def device(haptic):
    return perturbed(haptic, 0.3 * DEG, seed=4)


@pytest.fixture(scope="module")
def poses(device):
    return random_poses(device.design, 300, 11, sensors=S5)


# ---------------------------------------------------------------------- the model
def test_chart_round_trip_and_reading_model(haptic):
    rng = np.random.default_rng(0)
    x = rng.normal(scale=0.5 * DEG, size=30)
    full = Chart(haptic, azimuth=(True, True, True))
    d = full.design(x)
    assert np.allclose(full.coordinates(d), x, atol=1e-12)
    # the link angles are exact in the chart
    assert np.allclose(d.alpha1_legs, haptic.alpha1_legs + x[9:12], atol=1e-13)
    R = random_poses(d, 60, 1)
    th, ok, D = joint_angles(full.geometry(x), R, full.working_mode, derivatives=True)
    ik = inverse_kinematics(d, R)
    assert ok[0].all() and ik.ok.all()
    assert np.abs(wrapped(th[0] - ik.joints)).max() < 1e-12
    _, Dref, _ = spmkin.fusion.joint_sensitivities(d, R)
    assert np.abs(D[0] - Dref).max() < 1e-9
    # the orientation derivatives against finite differences of the IK
    h = 1e-7
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        fd = wrapped(inverse_kinematics(d, rodrigues(e) @ R).joints
                     - inverse_kinematics(d, rodrigues(-e) @ R).joints) / (2 * h)
        assert np.abs(fd - D[0][:, :, j]).max() < 1e-5


def test_azimuth_is_an_offset_of_theta1_and_frames_change_no_reading(haptic):
    rng = np.random.default_rng(1)
    x = rng.normal(scale=0.5 * DEG, size=30)
    d_az = Chart(haptic, azimuth=(True, True, True)).design(x)
    merged = Chart(haptic)
    d_off = merged.design(merged.coordinates(d_az))
    R = random_poses(d_az, 50, 2)
    a = inverse_kinematics(d_az, R).readings()
    b = inverse_kinematics(d_off, R).readings()
    for s in spmkin.ALL_SENSORS:
        assert np.abs(wrapped(a[s] - b[s])).max() < 1e-12
    Qb, Qp = rodrigues(np.array([0.2, -0.1, 0.3])), rodrigues(np.array([-0.3, 0.05, 0.1]))
    turned = frame_rotated(d_az, base=Qb, platform=Qp)
    c = inverse_kinematics(turned, Qb @ R @ Qp.T).readings()
    for s in spmkin.ALL_SENSORS:
        assert np.abs(wrapped(a[s] - c[s])).max() < 1e-12


# ---------------------------------------------------------------------- recovery
def test_exact_data_recovers_the_geometry_to_1e9(haptic, device, poses):
    log = simulate_log(device.design, poses=poses, sigma=0.0, sensors=S5)
    cal = calibrate(haptic, log.readings, 0.04 * DEG, params=FULL)
    assert cal.ok
    assert set(cal.held) == GAUGE_RULE
    worst = max(abs(diff) for _t, diff, _z in cal.compare(device.design).values())
    assert worst < 1e-9
    assert max(cal.rms_after.values()) < 1e-10
    assert len(cal.outliers) == 0


def test_coaxial_design_exact_recovery():
    orbita = Design.preset("orbita3d")
    dev = perturbed(orbita, 0.3 * DEG, seed=2)
    log = simulate_log(dev.design, 150, 0.0, seed=3, sensors=S5)
    cal = calibrate(orbita, log.readings, 0.04 * DEG, params=FULL)
    # rotating a coaxial base about its axis is the zero of encoder theta1A
    assert "offset_theta1A" in cal.held and "gauge" in cal.held["offset_theta1A"]
    assert max(abs(diff) for _t, diff, _z in cal.compare(dev.design).values()) < 1e-9


def test_quantised_log(haptic):
    log = simulate_log(haptic, 20, 0.0, seed=1, sensors=S4, counts_per_turn=4096)
    counts = np.asarray(log.readings["theta1A"]) / (2 * math.pi / 4096)
    assert np.allclose(counts, np.round(counts), atol=1e-6)


def test_noisy_log_within_four_sigma_and_model_fits(haptic, device, poses):
    sigma = 0.04 * DEG
    log = simulate_log(device.design, poses=poses, sigma=sigma, seed=5, sensors=S5)
    cal = calibrate(haptic, log.readings, sigma, params=FULL)
    assert cal.ok and len(cal.estimated) == 17
    z = np.array([v[2] for v in cal.compare(device.design).values()])
    assert np.abs(z).max() < 4.0
    # the residual per pose follows chi-square with m - 3 dof: mean close to the dof
    c2 = cal.chi2[np.isfinite(cal.chi2)]
    assert abs(np.mean(c2) / cal.dof - 1) < 0.2
    assert max(cal.rms_before.values()) > 5 * max(cal.rms_after.values())
    # the calibrated orientations are those of the device, to the noise
    ok = np.all(np.isfinite(cal.orientations), axis=(1, 2))
    err = spmkin.geodesic_angle(cal.orientations[ok], log.R[ok])
    assert np.sqrt(np.mean(err ** 2)) < 3 * sigma


def test_offsets_alone_from_four_sensors(haptic):
    rng = np.random.default_rng(3)
    offsets = rng.normal(scale=0.3 * DEG, size=9)
    dev = haptic.with_sensor_model(offsets=tuple(offsets))
    exact = simulate_log(dev, 120, 0.0, seed=1, sensors=S4)
    cal = calibrate(haptic, exact.readings, 0.04 * DEG, params="offsets")
    assert cal.held == {}
    for name in cal.estimated:
        assert abs(cal.estimates[name] - offsets[ALL_PARAMETERS.index(name)]) < 1e-10
    noisy = simulate_log(dev, 400, 0.04 * DEG, seed=2, sensors=S4)
    cal = calibrate(haptic, noisy.readings, 0.04 * DEG, params="offsets")
    for name in cal.estimated:
        err = cal.estimates[name] - offsets[ALL_PARAMETERS.index(name)]
        assert abs(err) < 4 * cal.sigmas[name]
        assert abs(err) < 0.03 * DEG


# ---------------------------------------------------------------------- identifiability
def test_reference_removes_the_gauge(haptic, device, poses):
    log = simulate_log(device.drawing_frames, poses=poses, sigma=0.0, sensors=S5)
    cal = calibrate(haptic, log.readings, 0.04 * DEG, params=FULL, reference=log.R,
                    reference_sigma=0.01 * DEG)
    assert cal.held == {}
    assert len(cal.estimated) == 23
    x_true = Chart(haptic).coordinates(device.drawing_frames)
    for name in cal.estimated:
        i = ALL_PARAMETERS.index(name)
        assert abs(wrapped(cal.x[i] - x_true[i])) < 1e-8
    # three actuated sensors are enough with a reference
    offsets = tuple(np.linspace(-0.4, 0.4, 9) * DEG)
    dev = haptic.with_sensor_model(offsets=offsets)
    log3 = simulate_log(dev, poses=poses[:40], sigma=0.0, sensors=S4[:3])
    cal3 = calibrate(haptic, log3.readings, 0.04 * DEG, params="offsets", reference=log3.R,
                     reference_sigma=0.01 * DEG)
    assert cal3.ok and cal3.held == {} and cal3.dof == 3
    for name in cal3.estimated:
        assert abs(cal3.estimates[name] - offsets[ALL_PARAMETERS.index(name)]) < 1e-10


def test_gauge_detected_and_unidentifiable_refused(haptic, device, poses):
    log = simulate_log(device.design, poses=poses[:150], sigma=0.01 * DEG, seed=8,
                       sensors=S5)
    cal = calibrate(haptic, log.readings, 0.01 * DEG,
                    params=["axes", "offset_theta2B", "offset_theta1A", "azimuth_w0A"])
    assert GAUGE_RULE <= set(cal.held)
    for name in GAUGE_RULE:
        assert "gauge" in cal.held[name]
    assert "not seen" in cal.held["offset_theta2B"]  # theta2B is not read
    assert "equivalent" in cal.held["azimuth_w0A"] and "offset_theta1A" in cal.held[
        "azimuth_w0A"]
    assert "offset_theta1A" in cal.estimated
    for row in cal.parameters:
        if row.held:
            assert row.estimate == row.nominal and math.isnan(row.sigma)
    assert "offset_theta2B" in cal.message and any("offset_theta2B" in w for w in cal.warnings)
    labels = [d.label for d in cal.spectrum]
    assert labels.count("gauge: base frame") + labels.count("gauge: platform frame") + \
        labels.count("gauge: frames") == 6
    assert labels.count("undetermined") == 2


def test_outlier_poses_dropped(haptic, device, poses):
    sigma = 0.04 * DEG
    log = simulate_log(device.design, poses=poses, sigma=sigma, seed=9, sensors=S5,
                       outliers=6, outlier_size=1.5 * DEG)
    cal = calibrate(haptic, log.readings, sigma, params=FULL)
    assert set(log.outliers.tolist()) <= set(cal.outliers.tolist())
    assert len(cal.outliers) <= 8
    z = np.array([v[2] for v in cal.compare(device.design).values()])
    assert np.abs(z).max() < 4.0


def test_toml_round_trip_gives_the_same_results(haptic, device, poses, tmp_path):
    sigma = 0.04 * DEG
    log = simulate_log(device.design, poses=poses[:200], sigma=sigma, seed=10, sensors=S5)
    cal = calibrate(haptic, log.readings, sigma, params=FULL)
    path = tmp_path / "cal.toml"
    path.write_text(cal.design.to_toml())
    back = Design.from_toml(path)
    R = poses[:50]
    a, b = inverse_kinematics(cal.design, R), inverse_kinematics(back, R)
    assert np.abs(a.joints - b.joints).max() < 1e-10
    ra, rb = a.readings(), b.readings()
    assert max(np.abs(wrapped(ra[s] - rb[s])).max() for s in S5) < 1e-10
    again = calibrate(back, log.readings, sigma, params="offsets")
    assert max(abs(again.x[ALL_PARAMETERS.index(n)]) for n in again.estimated) < 1e-7


def test_bad_inputs(haptic, device, poses):
    log = simulate_log(device.design, poses=poses[:20], sigma=0.0, sensors=S5)
    with pytest.raises(InputError, match="at least 4 sensors"):
        calibrate(haptic, {s: log.readings[s] for s in S4[:3]}, 0.001)
    with pytest.raises(InputError, match="poses"):
        calibrate(haptic, {s: v[:5] for s, v in log.readings.items()}, 0.001, params=FULL)
    bad = dict(log.readings)
    bad["theta2A"] = bad["theta2A"].copy()
    bad["theta2A"][3] = np.nan
    with pytest.raises(InputError, match="index 3"):
        calibrate(haptic, bad, 0.001)
    with pytest.raises(UnknownSensorError):
        calibrate(haptic, {**log.readings, "theta4A": log.readings["theta1A"]}, 0.001)
    with pytest.raises(InputError, match="unknown parameter"):
        calibrate(haptic, log.readings, 0.001, params=["alpha3_A"])
    with pytest.raises(InputError, match="reference_sigma"):
        calibrate(haptic, log.readings, 0.001, reference=log.R)


# ---------------------------------------------------------------------- plan
def test_planned_poses_beat_random_ones(haptic):
    plan = calibration_poses(haptic, 60, "offsets", S4, 0.04 * DEG, candidates=600)
    assert plan.R.shape == (60, 3, 3)
    assert inverse_kinematics(haptic, plan.R).ok.all()
    for name in plan.parameters:
        assert plan.sigma_planned[name] < plan.sigma_random[name]
    # the prediction is the covariance calibrate reports for a log along those poses
    dev = haptic.with_sensor_model(offsets=(0.001,) * 9)
    log = simulate_log(dev, poses=plan.R, sigma=0.04 * DEG, seed=3, sensors=S4)
    cal = calibrate(haptic, log.readings, 0.04 * DEG, params="offsets")
    for name in plan.parameters:
        assert cal.sigmas[name] == pytest.approx(plan.sigma_planned[name], rel=0.05)


# ---------------------------------------------------------------------- CLI
def _cli(*args, cwd):
    src = os.path.dirname(os.path.dirname(os.path.abspath(spmkin.__file__)))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([src, os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-m", "spmkin", *args], cwd=cwd,
                          capture_output=True, text=True, env=env)


def _main(*args):
    from spmkin.cli import main

    return main(list(args))


def test_cli_end_to_end(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    r = _cli("simulate-log", "--design", "haptic", "--perturb", "0.3", "-n", "150", "-o",
             "log.csv", "--truth", "truth.toml", "--sigma-deg", "0.02", "--truth-poses",
             "true_poses.csv", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "log.csv").read_text().startswith("t,theta1A,theta1B,theta1C,theta2A")
    r = _main("calibrate", "log.csv", "--design", "haptic", "--params", "offsets,links,axes",
              "--sigma-deg", "0.02", "-o", "cal.toml", "--report", "rep", "--truth",
              "truth.toml", "--truth-poses", "true_poses.csv")
    assert r == 0, capsys.readouterr().err
    cal = Design.from_toml(tmp_path / "cal.toml")
    truth = Design.from_toml(tmp_path / "truth.toml")
    assert abs(cal.alpha2_legs - truth.alpha2_legs).max() < 0.05 * DEG
    text = (tmp_path / "rep" / "report.md").read_text()
    assert "Against the truth" in text and "gauge" in text
    # accuracy against the true orientations: the calibrated model is the better one
    acc = [line for line in text.splitlines() if line.startswith("- nominal")
           or line.startswith("- calibrated")]
    rms = [float(line.split("RMS ")[1].split(" deg")[0]) for line in acc]
    assert len(rms) == 2 and rms[1] < rms[0] / 3
    for fig in ("residuals.png", "spectrum.png", "parameters.png", "accuracy.png"):
        assert (tmp_path / "rep" / fig).stat().st_size > 1000
    r = _main("calibrate", "--plan", "30", "--design", "haptic", "-o", "poses.csv",
              "--candidates", "300")
    assert r == 0, capsys.readouterr().err
    assert (tmp_path / "poses.csv").read_text().startswith("t,psi,theta,phi")
    r = _main("simulate-log", "--poses", "poses.csv", "-o", "log2.csv")
    assert r == 0, capsys.readouterr().err
    assert len((tmp_path / "log2.csv").read_text().splitlines()) == 31


def test_cli_bad_logs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "few.csv").write_text("t,theta1A,theta1B,theta1C,theta2A\n0,1,2,3,4\n")
    (tmp_path / "nan.csv").write_text("t,theta1A,theta1B,theta1C,theta2A\n0,1,2,3,4\n"
                                      "1,1,nan,3,4\n")
    (tmp_path / "cols.csv").write_text("t,theta1A,theta1B\n0,1,2\n")
    cases = [("few.csv", [], "with at least 5 poses"), ("nan.csv", [], "line 3"),
             ("cols.csv", [], "at least 4 sensors"),
             ("cols.csv", ["--sensors", "theta1A,theta1B,theta1C,theta2A"], "missing column"),
             ("nope.csv", [], "argument log: file 'nope.csv' does not exist")]
    for name, extra, message in cases:
        code = _main("calibrate", name, *extra)
        err = capsys.readouterr().err
        assert code == 2, (name, err)
        assert message in err and len(err.strip().splitlines()) == 1, err


def test_reversed_encoders_and_weak_directions(haptic):
    nominal = haptic.with_sensor_model(directions={"theta2A": -1, "theta1B": -1})
    dev = perturbed(nominal, 0.3 * DEG, seed=6)
    assert dev.design.directions == nominal.directions
    log = simulate_log(dev.design, 150, 0.0, seed=4, sensors=S5)
    cal = calibrate(nominal, log.readings, 0.04 * DEG, params=["offsets", "links", "axes"])
    assert max(abs(diff) for _t, diff, _z in cal.compare(dev.design).values()) < 1e-9
    assert cal.design.directions == nominal.directions
    # a direction the log determines worse than max_sigma is refused, not estimated
    cal = calibrate(nominal, log.readings, 0.04 * DEG, params="links", max_sigma=1e-5)
    assert cal.estimated == ()
    assert all("too weakly determined" in why for why in cal.held.values())
    assert np.allclose(cal.design.alpha1_legs, nominal.alpha1_legs, atol=1e-14)
    assert np.allclose(cal.design.alpha2_legs, nominal.alpha2_legs, atol=1e-14)


# ---------------------------------------------------------------------- honesty (issue 17)
def _narrow(design, n, rng, tilt=3 * DEG, phi=10 * DEG):
    from scipy.spatial.transform import Rotation
    out: list = []
    while len(out) < n:
        R = Rotation.from_rotvec(rng.uniform(-tilt, tilt, (n, 3))).as_matrix() @ \
            design.central_rotation(rng.uniform(-phi, phi, n))
        out.extend(R[inverse_kinematics(design, R).ok])
    return np.array(out[:n])


def _coverage(cal, truth):
    from spmkin.calibration.solve import truth_coordinates
    z = np.array([v[2] for v in cal.compare(truth).values()])
    idx = [ALL_PARAMETERS.index(n) for n in cal.estimated]
    e = cal.x[idx] - truth_coordinates(cal, truth)[idx]
    return z, float(e @ np.linalg.solve(cal.covariance, e)) / len(idx)


def test_weakly_determined_parameters_are_nuisance_or_unobservable(haptic):
    """A narrow log (+-3 deg, phi +-10 deg) with the full model: the parameters it cannot
    see are held; their deviation must be in the 1-sigmas (nuisance) or the fit is not ok."""
    dev = perturbed(haptic, 0.2 * DEG, seed=0).design
    R = _narrow(dev, 60, np.random.default_rng(0))
    sigma = 0.01 * DEG
    log = simulate_log(dev, poses=R, sigma=sigma, seed=0, sensors=S5)
    cal = calibrate(haptic, log.readings, sigma, params=FULL)
    weak = [n for n, why in cal.held.items() if why.startswith("too weakly")]
    assert weak and cal.ok
    z, d2p = _coverage(cal, dev)
    assert np.abs(z).max() < 4.0 and d2p < 3.0
    pc = cal.design.covariance
    assert pc is not None and set(weak) <= set(pc.names)
    assert set(cal.estimated) <= set(pc.names)
    bare = calibrate(haptic, log.readings, sigma, params=FULL, prior_sigma=None)
    assert bare.status == spmkin.Status.UNOBSERVABLE and not bare.ok
    assert all(n in bare.reason for n in weak)
    _z, d2p_bare = _coverage(bare, dev)
    assert d2p_bare > 10  # what the nuisance term hides: the held deviations leak


def test_overstated_sigma_is_a_warning_with_the_ratio(haptic):
    dev = haptic.with_sensor_model(offsets={"theta1A": 0.01, "theta3A": -0.004})
    log = simulate_log(dev, 60, 0.001 * DEG, seed=3, sensors=S5)
    cal = calibrate(haptic, log.readings, 0.01 * DEG)
    assert cal.ok
    assert any("sigma overstated" in w and "0.1" in w for w in cal.warnings)


def test_gross_outliers_found_without_a_flag(haptic):
    dev = haptic.with_sensor_model(offsets={"theta1A": 0.01, "theta3A": -0.004})
    log = simulate_log(dev, 80, 0.01 * DEG, seed=5, sensors=S5 + ("theta2B",), outliers=12)
    cal = calibrate(haptic, log.readings, 0.01 * DEG)
    assert cal.ok and sorted(cal.outliers.tolist()) == sorted(log.outliers.tolist())


@pytest.mark.parametrize("flip", [("theta2A",), ("theta1B",), ("theta3A", "theta1C")])
def test_reversed_encoders_calibrate(haptic, flip):
    dev = haptic.with_sensor_model(directions={s: -1 for s in flip},
                                   offsets={"theta1A": 0.01})
    log = simulate_log(dev, 40, 0.01 * DEG, seed=1, sensors=S5)
    cal = calibrate(haptic, log.readings, 0.01 * DEG)
    assert cal.ok, cal.reason
    assert cal.design.directions == dev.directions
    assert all(any(s in note for note in cal.notes) for s in flip)
    assert abs(cal.estimates["offset_theta1A"] - 0.01) < 5 * cal.sigmas["offset_theta1A"]


def test_every_argument_is_checked(haptic):
    log = simulate_log(haptic, 20, 0.01 * DEG, seed=1, sensors=S5)
    z = log.readings
    bad_kwargs = [dict(huber=0), dict(huber=-1), dict(huber=math.nan), dict(max_sigma=0),
                  dict(max_sigma=-1), dict(max_iterations="10"), dict(max_iterations=0),
                  dict(max_iterations=2.5), dict(outlier_p=0), dict(outlier_p=2),
                  dict(outlier_p=math.nan), dict(max_outliers=math.nan),
                  dict(max_outliers=-0.1), dict(prior_sigma=0), dict(prior_sigma=math.inf),
                  dict(huber=True)]
    for kw in bad_kwargs:
        with pytest.raises(InputError, match=next(iter(kw))):
            calibrate(haptic, z, 0.01 * DEG, **kw)
    for value in (np.array(["1"] * 20), z["theta1A"] + 0j):
        with pytest.raises(InputError, match="theta1A"):
            calibrate(haptic, {**z, "theta1A": value}, 0.01 * DEG)
    with pytest.raises(InputError, match="seed"):
        calibration_poses(haptic, 10, seed=-1, candidates=100)
    with pytest.raises(InputError, match="n "):
        calibration_poses(haptic, -1)
    for kw in (dict(n=-1), dict(n=5, outliers=6), dict(n=5, outliers=-1), dict(n=5, sigma=-1),
               dict(n=5, sigma=math.nan), dict(n=5, seed=-1), dict(n=5, seed="a"),
               dict(n=5, outliers=math.nan)):
        with pytest.raises(InputError):
            simulate_log(haptic, **kw)
    for seed in ("a", -1, 1.5):
        with pytest.raises(InputError, match="seed"):
            perturbed(haptic, 0.01, seed=seed)
    with pytest.raises(InputError, match="scale"):
        perturbed(haptic, -1.0)
    with pytest.raises(spmkin.DesignError, match="sigma0"):
        Design.coaxial(2.0, 1.5, 1.5, sigma0=1e300)


def test_readme_calibration_walkthrough_ends_ok_as_written(tmp_path, monkeypatch, capsys):
    """The README's command-line calibration walkthrough, run as written: exit 0 at every
    step, the parameter table on stdout; ``-o -`` puts the calibrated TOML on stdout."""
    import shlex
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    section = readme.split("### Calibration from the device's own logs", 1)[1]
    block = section.split("```bash\n", 1)[1].split("```", 1)[0]
    commands = [shlex.split(line) for line in block.splitlines() if line.strip()]
    assert [c[:2] for c in commands] == [["spmkin", "simulate-log"], ["spmkin", "calibrate"]]
    monkeypatch.chdir(tmp_path)
    for argv in commands:
        code = _main(*argv[1:])
        out, err = capsys.readouterr()
        assert code == 0, err
    assert "| alpha2_B |" in out and "estimated" in out
    assert (tmp_path / "calibrated.toml").exists() and (tmp_path / "cal" / "report.md").exists()
    cal = Design.from_toml(tmp_path / "calibrated.toml")
    assert cal.covariance is not None and "alpha2_B" in cal.covariance.names
    code = _main("calibrate", "log.csv", "--params", "offsets", "-o", "-")
    out, err = capsys.readouterr()
    assert "| offset_theta1A |" in err and out.startswith('name = "')
    assert not (tmp_path / "-").exists()

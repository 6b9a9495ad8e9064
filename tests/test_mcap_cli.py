"""The command line of the formats: --orientation and --covariance of ik / fk / stream, and the
MCAP options of stream and simulate-log, run as a user would (spmkin.cli.main)."""

import contextlib
import io
import json

import numpy as np
import pytest

import spmkin
from spmkin.cli import main
from spmkin.stream.sinks import COV_FIELDS

pytest.importorskip("mcap_ros2")
from mcap.reader import make_reader  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402

D = spmkin.Design.preset("haptic")
R = D.central_rotation(np.array([0.3, 0.5, 0.7]))


def run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("orientation,values", [
    ("zxz-deg", np.degrees(spmkin.euler_from_rotation(R))),
    ("rpy-deg", np.degrees(spmkin.rpy_from_rotation(R))),
    ("quat-wxyz", spmkin.quaternion_from_rotation(R)),
    ("quat-xyzw", spmkin.quaternion_from_rotation(R, scalar_first=False)),
    ("matrix", R.reshape(-1, 9)),
])
def test_ik_reads_and_fk_writes_every_orientation(tmp_path, orientation, values):
    from spmkin.cli.orientation import ORIENTATIONS
    names = ORIENTATIONS[orientation]
    poses = tmp_path / "poses.csv"
    poses.write_text(",".join(names) + "\n" + "".join(
        ",".join(repr(float(v)) for v in row) + "\n" for row in values))
    joints = tmp_path / "joints.csv"
    code, _, err = run(["ik", poses, "--orientation", orientation, "-o", joints])
    assert code == 0, err
    expect = np.degrees(spmkin.inverse_kinematics(D, R).joints)
    got = np.loadtxt(joints, delimiter=",", skiprows=1, usecols=range(9))
    np.testing.assert_allclose(got, expect, atol=1e-9)
    code, out, err = run(["fk", joints, "--sensor", "theta3A", "--orientation", orientation,
                          "--covariance"])
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0].split(",") == ["sample", *names, "status", "condition", *COV_FIELDS]
    rows = np.array([[float(c) for c in line.split(",")[1:1 + len(names)]]
                     for line in lines[1:]])
    np.testing.assert_allclose(rows, values, atol=1e-8)
    # the covariance: the library's, to the CSV's 12 decimals
    sol = spmkin.forward_kinematics_redundant(D, np.radians(got[:, :3]), "theta3A",
                                              np.radians(got[:, 6]), sigma=np.radians(0.04))
    six = np.array([[float(c) for c in line.split(",")[-6:]] for line in lines[1:]])
    np.testing.assert_allclose(six, sol.covariance.reshape(-1, 9)[:, [0, 1, 2, 4, 5, 8]],
                               atol=1e-12)


def test_orientation_errors_are_one_line_exit_2(tmp_path):
    poses = tmp_path / "q.csv"
    poses.write_text("qx,qy,qz,qw\n0,0,0,1\n0,0,0,2\n")
    code, _, err = run(["ik", poses, "--orientation", "quat-xyzw"])
    assert code == 2 and err.count("\n") == 1 and "|q| = 2 in row 1" in err
    code, _, err = run(["fk", poses, "--covariance"])
    assert code == 2 and "--covariance: only with --sensor" in err


def _bag(tmp_path, n=30):
    path = tmp_path / "sim.mcap"
    code, _, err = run(["simulate-log", "-n", n, "--perturb", 0.0, "--sensors",
                        "theta1A,theta1B,theta1C,theta3A", "--format", "mcap", "-o", path])
    assert code == 0, err
    return path


def test_stream_from_a_simulated_bag_to_a_bag(tmp_path):
    bag = _bag(tmp_path)
    out = tmp_path / "out.mcap"
    code, stdout, err = run(["stream", "--mcap-in", bag, "--mcap-out", out])
    assert code == 0, err
    assert stdout == ""  # the records went to the bag
    with open(out, "rb") as fh:
        topics = [c.topic for _, c, _, _ in make_reader(
            fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages()]
    assert topics.count("/spmkin/status") == 30
    assert topics.count("/spmkin/orientation") == 30
    # and the same bag as JSON lines with the covariance and ROS-ordered quaternions
    code, stdout, err = run(["stream", "--mcap-in", bag, "--format", "jsonl", "--covariance",
                             "--orientation", "quat-xyzw"])
    assert code == 0, err
    recs = [json.loads(line) for line in stdout.splitlines()]
    assert len(recs) == 30 and list(recs[0])[:4] == ["t", "qx", "qy", "qz"]
    assert set(COV_FIELDS) <= set(recs[0]) and recs[0]["status"] == "ok"


def test_stream_mcap_option_errors(tmp_path):
    bag = _bag(tmp_path, 3)
    for argv, text in (
        (["--mcap-in", bag, "--topic", "/nope"], "--topic: expected a topic of"),
        (["--topic", "/joint_states"], "--topic: only with --mcap-in"),
        (["--mcap-in", tmp_path / "none.mcap"], "--mcap-in: Expected a readable MCAP file"),
        (["--mcap-in", bag, "--joint-map", tmp_path / "none.toml"], "--joint-map:"),
        (["--mcap-message", "imu"], "--mcap-message: only with --mcap-out"),
        (["--mcap-in", bag, "--mcap-out", bag], "--mcap-out: expected a file other than"),
    ):
        code, _, err = run(["stream", *argv])
        assert code == 2 and text in err and err.count("\n") == 1, (argv, err)

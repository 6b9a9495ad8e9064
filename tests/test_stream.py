"""End-to-end tests of ``spmkin stream``: the real command as a subprocess."""

import csv
import io
import json
import math
import os
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

import spmkin
from spmkin.status import Status
from spmkin.stream import FIELDS, LatencyHistogram, LineParser, StreamSolver
from test_stream_parse import BAD_LINES

SENSORS = ("theta1A", "theta1B", "theta1C", "theta3A")
CMD = [sys.executable, "-m", "spmkin.cli", "stream"]


def sample_lines(n=50, phi_deg=(40, 60), noise_deg=0.0, seed=0, sensors=SENSORS):
    design = spmkin.Design.preset("haptic")
    phi = np.radians(np.linspace(*phi_deg, n))
    R = design.central_rotation(phi)
    ik = spmkin.inverse_kinematics(design, R)
    cols = [spmkin.ALL_SENSORS.index(s) for s in sensors]
    joints = np.degrees(ik.joints[:, cols])
    joints += np.random.default_rng(seed).normal(scale=noise_deg, size=joints.shape)
    lines = [",".join([repr(i / 1000)] + [repr(float(v)) for v in row])
             for i, row in enumerate(joints)]
    return lines, R, joints


def run(args, stdin_text, timeout=60):
    proc = subprocess.run(CMD + args, input=stdin_text, capture_output=True, text=True,
                          timeout=timeout, check=False)
    return proc


def read_records(text):
    return list(csv.DictReader(io.StringIO(text)))


def test_pipe_orientations_match_the_library():
    lines, R, joints = sample_lines(40, noise_deg=0.01)
    proc = run(["--stats"], "t," + ",".join(SENSORS) + "\n" + "\n".join(lines) + "\n")
    assert proc.returncode == 0, proc.stderr
    recs = read_records(proc.stdout)
    assert len(recs) == 40 and all(r["status"] == "ok" for r in recs)
    assert "latency" in proc.stderr
    design = spmkin.Design.preset("haptic")
    est = spmkin.fusion.estimate(design, {s: np.radians(joints[:, i])
                                          for i, s in enumerate(SENSORS)}, math.radians(0.04))
    euler = np.degrees(spmkin.euler_from_rotation(est.R))
    got = np.array([[float(r["psi"]), float(r["theta"]), float(r["phi"])] for r in recs])
    np.testing.assert_allclose(got, euler, atol=1e-9)
    q = np.array([[float(r[k]) for k in ("qw", "qx", "qy", "qz")] for r in recs])
    np.testing.assert_allclose(q, spmkin.quaternion_from_rotation(est.R), atol=1e-12)
    largest = np.sqrt(np.linalg.eigvalsh(est.covariance)[:, -1])  # the conventions' sigma
    np.testing.assert_allclose([float(r["sigma_deg"]) for r in recs], np.degrees(largest),
                               rtol=1e-9)
    assert [float(r["t"]) for r in recs] == [i / 1000 for i in range(40)]


def test_every_kind_of_bad_input_is_reported_and_the_stream_goes_on():
    lines, _, _ = sample_lines(3)
    bad = list(BAD_LINES) * 3
    text = b"\n".join([lines[0].encode()] + bad + [lines[1].encode(), lines[2].encode()])
    proc = subprocess.run(CMD + ["--format", "jsonl"], input=text + b"\n",
                          capture_output=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    recs = [json.loads(x) for x in proc.stdout.splitlines()]
    assert len(recs) == 3 + len(bad)
    assert [r["status"] for r in recs[:1] + recs[-2:]] == ["ok"] * 3
    assert all(r["status"] == "bad-input" for r in recs[1:-2])
    for r, phrase in zip(recs[1:-2], bad, strict=True):
        assert BAD_LINES[phrase] in r["error"] and len(r["error"]) <= 200
        assert [r[k] for k in FIELDS[1:9]] == [None] * 8  # no orientation
    assert recs[1]["t"] == 0.1 and recs[1]["psi"] is None


def test_the_same_lines_one_at_a_time_or_from_a_file_give_the_same_output(tmp_path):
    lines, _, _ = sample_lines(60, phi_deg=(30, 70), noise_deg=0.02)
    lines[7] = "0.5,1,2,3,4,"
    path = tmp_path / "in.csv"
    path.write_text("\n".join(lines) + "\n")
    whole = subprocess.run(CMD + [str(path)], capture_output=True, text=True, timeout=60,
                           check=True).stdout
    proc = subprocess.Popen(CMD, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    for line in lines:
        proc.stdin.write(line + "\n")
        proc.stdin.flush()
        time.sleep(0.003)
    out, _ = proc.communicate(timeout=60)
    assert out == whole and len(read_records(out)) == 60


def test_glitch_unreachable_and_near_singular_statuses():
    five = ("theta1A", "theta1B", "theta1C", "theta2A", "theta3A")
    lines, _, joints = sample_lines(5, phi_deg=(30, 34), sensors=five)
    glitch = lines[2].split(",")
    glitch[2] = repr(float(joints[2, 1]) + 5.0)  # theta1B off by 5 deg
    far = "0.9,170,-170,10,0,0"
    text = "\n".join([lines[0], lines[1], ",".join(glitch), far, lines[3]]) + "\n"
    proc = run(["--sensors", ",".join(five)], text)
    recs = read_records(proc.stdout)
    status = [r["status"] for r in recs]
    assert status[2] == "glitch" and "theta1B" in recs[2]["error"], recs[2]
    # no orientation, with the tracker's own verdict (no real assembly mode: not converged)
    assert status[3] in ("unreachable", "not-converged") and status[4] == "ok", recs[3]
    assert [recs[3][k] for k in FIELDS[1:9]] == [""] * 8 and recs[3]["error"]
    # (four sensors: inconsistent, in test_stream_parse)
    # a sensor set without a passive joint is tracked from --initial; near-singular at the
    # central singularity
    design = spmkin.Design.preset("haptic")
    R = design.central_rotation(math.radians(50))
    t1 = np.degrees(spmkin.inverse_kinematics(design, R).theta1).tolist()
    solver = StreamSolver(design, ("theta1A", "theta1B", "theta1C"), math.radians(0.04),
                          initial=spmkin.rotation_from_euler(*np.radians([135, 54.7356, 49])))
    assert solver.solve(np.array([t1])).status.tolist() == [int(Status.NEAR_SINGULAR)]


def test_udp_in_and_out_on_loopback():
    lines, _, _ = sample_lines(30)
    out_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    out_sock.bind(("127.0.0.1", 0))
    out_sock.settimeout(20)
    out_port = out_sock.getsockname()[1]
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    in_port = probe.getsockname()[1]
    probe.close()
    proc = subprocess.Popen(CMD + ["--udp", f"127.0.0.1:{in_port}", "--udp-out",
                                   f"127.0.0.1:{out_port}", "--format", "jsonl",
                                   "--idle-timeout", "5", "--stats"],
                            stderr=subprocess.PIPE, text=True)
    send = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    got = []
    try:
        # the command says when its port is bound (after loading its kernels)
        assert "listening on" in proc.stderr.readline()
        deadline = time.time() + 30
        # a datagram splits on newlines only: \r, \x0b, \x1c stay inside their line
        for line in lines[:10] + ["garbage\r\x0b1,2\x1c3"] + lines[10:]:
            send.sendto(line.encode() + b"\r\n", ("127.0.0.1", in_port))
            time.sleep(0.002)
        while len(got) < 31 and time.time() < deadline:
            got.append(json.loads(out_sock.recv(65536)))
    finally:
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=20)
        send.close()
        out_sock.close()
    assert proc.returncode == 0, err
    assert len(got) == 31
    assert [g["status"] for g in got].count("bad-input") == 1
    assert got[10]["status"] == "bad-input" and got[11]["status"] == "ok"


def test_sigterm_stops_cleanly_after_flushing(tmp_path):
    lines, _, _ = sample_lines(20)
    out = tmp_path / "out.csv"
    proc = subprocess.Popen(CMD + ["-o", str(out)], stdin=subprocess.PIPE, text=True,
                            stderr=subprocess.PIPE)
    proc.stdin.write("\n".join(lines) + "\n")
    proc.stdin.flush()
    deadline = time.time() + 30  # the stream stays open: the command waits for more
    while time.time() < deadline and (not out.exists() or
                                      out.read_text().count("\n") < 21):
        time.sleep(0.05)
    time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err
    assert len(read_records(out.read_text())) == 20


def test_replay_at_1khz_reports_latency(tmp_path):
    """A sustained 1 kHz run (reported, not asserted: timing belongs in the benchmark)."""
    lines, _, _ = sample_lines(1000)
    log = tmp_path / "log.csv"
    log.write_text("t," + ",".join(SENSORS) + "\n" + "\n".join(lines) + "\n")
    t0 = time.time()
    proc = run(["--replay", str(log), "--rate", "1000", "--stats", "-o",
                str(tmp_path / "o.csv")], "", timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert time.time() - t0 >= 1.0
    assert len(read_records((tmp_path / "o.csv").read_text())) == 1000
    print(proc.stderr.strip())  # p50 / p99 / max latency of this run


def test_parser_and_histogram_units():
    p = LineParser(SENSORS)
    assert p.parse_line(b"t,theta1A,theta1B,theta1C,theta3A") is None  # header: no record
    t, v = p.parse_line(b"0.5,1,2,3,4")
    assert t == 0.5 and v.tolist() == [1, 2, 3, 4]
    h = LatencyHistogram()
    for x in (1e-5, 2e-5, 3e-5, 1e-3):
        h.add(x)
    s = h.summary()
    assert s["samples"] == 4 and 19 < s["p50_us"] < 21 and s["max_us"] == pytest.approx(1000)
    assert h.counts.size == LatencyHistogram.EDGES.size + 1  # fixed, whatever the count
    assert os.environ.get("SPMKIN_NO_SUCH") is None


def test_memory_stays_flat_over_a_long_stream(tmp_path):
    """The command's own peak memory for 1e4 and for 1e5 samples: no growth with the count."""
    import re

    lines, _, _ = sample_lines(1000)
    path = tmp_path / "in.csv"
    peaks = {}
    for repeat in (10, 100):
        path.write_text("\n".join(lines * repeat) + "\n")
        proc = subprocess.run(CMD + [str(path), "-o", os.devnull, "--stats"],
                              capture_output=True, text=True, timeout=300, check=False)
        assert proc.returncode == 0, proc.stderr
        assert f"{1000 * repeat} records" in proc.stderr
        peaks[repeat] = float(re.search(r"peak memory ([\d.]+) MB", proc.stderr).group(1))
    assert peaks[100] - peaks[10] < 20  # MB: ten times the samples, no more memory

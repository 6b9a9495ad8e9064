"""``spmkin stream --render``: motor torques per record, equal to ``Renderer.step`` on the
tracker's orientation with the angular velocity from successive records and their times; the
same record in any batch split; bad specs one line naming the key, exit 2."""

from __future__ import annotations

import csv
import io
import json
import re
import shlex
from pathlib import Path

import numpy as np
import pytest

from spmkin import Design, inverse_kinematics
from spmkin.cli import main
from spmkin.haptics import Renderer, Spring, Wall
from spmkin.rotations import rotation_from_euler, rotation_from_rotvec, rotvec_from_rotation
from spmkin.stream import LineParser, StreamSolver, process_lines
from spmkin.stream.render import StreamRenderer, load_render_spec

SENSORS = ("theta1A", "theta1B", "theta1C", "theta3A")
SPEC = """\
limits_nm = [0.3, 0.3, 0.3]
torque_nm = [0.0, 0.0, 0.01]
[spring]
target_deg = [135.0, 54.7356, 50.0]
stiffness_nm_per_rad = 0.8
damping_nms_per_rad = 0.02
[wall]
half_angle_deg = 12.0
stiffness_nm_per_rad = 3.0
damping_nms_per_rad = 0.01
"""
README = Path(__file__).resolve().parents[1] / "README.md"


def _lines(n=60, seed=0):
    """A smooth motion of the haptic design sampled at uneven times, with a bad line, an
    unreachable sample and a time that goes back."""
    d = Design.preset("haptic")
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(5e-4, 2e-3, n))
    R0 = d.central_rotation(np.radians(50.0))
    w = np.array([0.3, -0.2, 0.5])
    lines = [b"t," + ",".join(SENSORS).encode()]
    for k in range(n):
        R = rotation_from_rotvec(w * 3.0 * t[k] + 0.1 * np.sin(7 * t[k])) @ R0
        j = np.degrees(inverse_kinematics(d, R).joints)[[0, 1, 2, 6]]
        tk = float(t[k] if k != 40 else t[k - 3])  # 40: a time that does not increase
        lines.append(f"{tk!r},".encode() + ",".join(map(repr, j.tolist())).encode())
    lines[20] = lines[20].split(b",")[0] + b",1,2,x,4"  # bad input: no orientation
    lines[30] = lines[30].split(b",")[0] + b",170,-170,10,0"  # unreachable
    return d, lines


def _renderer(d):
    return Renderer(d, [0.3, 0.3, 0.3], torque=[0.0, 0.0, 0.01],
                    spring=Spring(rotation_from_euler(*np.radians([135.0, 54.7356, 50.0])),
                                  0.8, 0.02),
                    wall=Wall(np.radians(12.0), 3.0, damping=0.01))


def test_columns_equal_renderer_step_with_omega_from_the_times(tmp_path, capsys):
    d, lines = _lines()
    (tmp_path / "in.csv").write_bytes(b"\n".join(lines) + b"\n")
    (tmp_path / "r.toml").write_text(SPEC)
    code = main(["stream", str(tmp_path / "in.csv"), "--render", str(tmp_path / "r.toml"),
                 "-o", str(tmp_path / "out.csv")])
    assert code == 0, capsys.readouterr().err
    rows = list(csv.DictReader(io.StringIO((tmp_path / "out.csv").read_text())))
    assert len(rows) == len(lines) - 1
    assert list(rows[0])[-4:] == ["tau_A", "tau_B", "tau_C", "render_status"]
    # independently: the tracker's orientation, omega = log(R_k R_{k-1}^T) / dt, step
    solver = StreamSolver(d, SENSORS, np.radians(0.04))
    parser = LineParser(SENSORS)
    renderer = _renderer(d)
    prev = None  # (R, t) of the previous record, None after a record without orientation
    zero_omega = 0
    for line, row in zip(lines[1:], rows, strict=True):
        batch = parser.parse_batch([line])
        if batch.rows.size == 0:
            assert row["status"] == "bad-input" and row["render_status"] == "bad-input"
            assert row["tau_A"] == row["tau_B"] == row["tau_C"] == ""
            prev = None
            continue
        solved = solver.solve(batch.values)
        R, t = solved.R[0], float(batch.t[0])
        if not np.isfinite(R).all():
            assert row["render_status"] == row["status"] != "ok"
            assert row["tau_A"] == ""
            prev = None
            continue
        if prev is None or not t > prev[1]:
            omega = np.zeros(3)
            zero_omega += 1
        else:
            omega = rotvec_from_rotation(R @ prev[0].T) / (t - prev[1])
        prev = (R, t)
        step = renderer.step(R, omega)
        tau = np.array([float(row[k]) for k in ("tau_A", "tau_B", "tau_C")])
        np.testing.assert_allclose(tau, step.tau_motor, rtol=1e-9, atol=1e-12)
        assert row["render_status"] == step.status.label
    assert zero_omega == 4  # the first, after the bad line, after unreachable, t going back
    labels = {r["render_status"] for r in rows}
    assert "ok" in labels or "saturated" in labels


def test_same_records_in_any_batch_split():
    d, lines = _lines(80, seed=1)
    spec = load_render_spec_text(d)

    def run(splits):
        solver = StreamSolver(d, SENSORS, np.radians(0.04))
        parser = LineParser(SENSORS)
        render = StreamRenderer(*spec)
        tables, renders = [], []
        for a, b in zip(splits[:-1], splits[1:], strict=True):
            rec, _ = process_lines(lines[a:b], parser, solver, render)
            tables.append(rec.table)
            renders.append(rec.render)
        return np.concatenate(tables), np.concatenate(renders)

    n = len(lines)
    whole = run([0, n])
    ones = run(list(range(n + 1)))
    rng = np.random.default_rng(3)
    cuts = sorted(set(rng.integers(1, n, 9).tolist()))
    some = run([0, *cuts, n])
    for other in (ones, some):
        for a, b in zip(whole, other, strict=True):
            assert np.array_equal(a, b, equal_nan=True)
    assert np.isfinite(whole[1][:, :3]).sum() > 100


def load_render_spec_text(d, text=SPEC):
    import os
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "r.toml")
        Path(path).write_text(text)
        return load_render_spec(path, d)


def test_saturated_samples_are_labelled_and_keep_the_direction(tmp_path, capsys):
    d, lines = _lines(45)
    (tmp_path / "in.csv").write_bytes(b"\n".join(lines) + b"\n")
    (tmp_path / "r.toml").write_text("limits_nm = [0.01, 0.01, 0.01]\ntorque_nm = [0, 0.5, 0.5]\n")
    code = main(["stream", str(tmp_path / "in.csv"), "--render", str(tmp_path / "r.toml"),
                 "--format", "jsonl", "-o", str(tmp_path / "out.jsonl")])
    assert code == 0, capsys.readouterr().err
    recs = [json.loads(x) for x in (tmp_path / "out.jsonl").read_text().splitlines()]
    oriented = [r for r in recs if r["qw"] is not None]
    assert oriented and all(r["render_status"] == "saturated" for r in oriented)
    renderer = Renderer(d, [0.01] * 3, torque=[0, 0.5, 0.5])
    for r in oriented:
        tau = np.array([r["tau_A"], r["tau_B"], r["tau_C"]])
        assert np.isclose(np.abs(tau).max(), 0.01, rtol=1e-12)
        R = rotation_from_euler(*np.radians([r["psi"], r["theta"], r["phi"]]))
        unsat = Renderer(d, [1e6] * 3, torque=[0, 0.5, 0.5]).step(R, np.zeros(3)).tau_motor
        cos = tau @ unsat / np.linalg.norm(tau) / np.linalg.norm(unsat)
        assert cos > 1 - 1e-9  # scaled, not clipped per motor
    assert renderer is not None
    missing = [r for r in recs if r["qw"] is None]
    assert all(r["tau_A"] is None and r["render_status"] == r["status"] for r in missing)


@pytest.mark.parametrize("text, key", [
    (None, "missing.toml"),
    ("limits_nm = [1, 1", "Expected a TOML file"),
    ("limits_nm = [1, 1, 1]\ncolour = 3\n", "colour"),
    ("torque_nm = [0, 0, 1]\n", "limits_nm"),
    ("limits_nm = [1, 1]\n", "limits_nm"),
    ("limits_nm = [1, -1, 1]\n", "limits_nm[1]"),
    ("limits_nm = [1, 1, 1]\ntorque_nm = [0, 1]\n", "torque_nm"),
    ("limits_nm = [1, 1, 1]\n[spring]\ntarget_deg = [0, 0, 0]\nstiffness_nm_per_rad = -2\n",
     "spring.stiffness_nm_per_rad"),
    ("limits_nm = [1, 1, 1]\n[spring]\ntarget_deg = [0, 0]\nstiffness_nm_per_rad = 2\n",
     "spring.target_deg"),
    ("limits_nm = [1, 1, 1]\n[spring]\nstiffness_nm_per_rad = 2\n", "spring.target_deg"),
    ("limits_nm = [1, 1, 1]\n[spring]\ntarget_deg = [0, 0, 0]\nstiffness_nm_per_rad = 2\n"
     "damping = 1\n", "spring.damping"),
    ("limits_nm = [1, 1, 1]\n[wall]\nhalf_angle_deg = 200\nstiffness_nm_per_rad = 1\n",
     "wall.half_angle_deg"),
    ("limits_nm = [1, 1, 1]\n[wall]\nhalf_angle_deg = 20\nstiffness_nm_per_rad = -1\n",
     "wall.stiffness_nm_per_rad"),
    ("limits_nm = [1, 1, 1]\n[wall]\nhalf_angle_deg = 20\nstiffness_nm_per_rad = 1\n"
     "axis = [0, 0, 0]\n", "wall.axis"),
    ("limits_nm = [1, 1, 1]\nvelocity_cutoff_hz = true\n", "velocity_cutoff_hz"),
    ("limits_nm = [1, 1, 1]\nspring = 3\n", "spring"),
])
def test_bad_spec_is_one_line_naming_the_key_exit_2(tmp_path, capsys, text, key):
    spec = tmp_path / ("missing.toml" if text is None else "r.toml")
    if text is not None:
        spec.write_text(text)
    code = main(["stream", str(tmp_path / "never-read.csv"), "--render", str(spec)])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1, err
    assert "--render" in err and key in err, err
    assert "never-read" not in err  # the spec is checked before the input is opened


def test_render_with_mcap_out_is_refused(tmp_path, capsys):
    (tmp_path / "r.toml").write_text("limits_nm = [1, 1, 1]\n")
    code = main(["stream", "--render", str(tmp_path / "r.toml"), "--mcap-out",
                 str(tmp_path / "o.mcap")])
    err = capsys.readouterr().err
    assert code == 2 and "--render" in err and "--mcap-out" in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o.mcap").exists()


def test_readme_render_example_runs_as_written(tmp_path, monkeypatch, capsys):
    section = README.read_text().split("### Haptic rendering in the stream", 1)[1]
    section = section.split("\n## ", 1)[0].split("\n### ", 1)[0]
    spec = section.split("```toml\n", 1)[1].split("```", 1)[0]
    block = section.split("```bash\n", 1)[1].split("```", 1)[0]
    commands = [shlex.split(line.split(" #")[0]) for line in block.splitlines() if line.strip()]
    assert [c[:2] for c in commands] == [["spmkin", "simulate-log"], ["spmkin", "stream"]]
    monkeypatch.chdir(tmp_path)
    (tmp_path / "render.toml").write_text(spec)
    for argv in commands:
        code = main(argv[1:])
        out, err = capsys.readouterr()
        assert code == 0, err
    rows = list(csv.DictReader(io.StringIO((tmp_path / "torques.csv").read_text())))
    assert rows and all(re.fullmatch(r"[a-z-]+", r["render_status"]) for r in rows)
    assert any(r["tau_A"] for r in rows)


@pytest.mark.parametrize("extra", [[], ["--covariance"], ["--orientation", "rpy-deg"],
                                   ["--unwrap"]])
def test_csv_and_jsonl_carry_the_same_render_columns(tmp_path, capsys, extra):
    """The compiled CSV layout (render cells appended) and the general one agree with JSON."""
    _, lines = _lines()
    lines[10] = lines[10].split(b",")[0] + b',1,"2,3",4'  # an error text with quotes, commas
    (tmp_path / "in.csv").write_bytes(b"\n".join(lines) + b"\n")
    (tmp_path / "r.toml").write_text(SPEC)
    base = ["stream", str(tmp_path / "in.csv"), "--render", str(tmp_path / "r.toml"), *extra]
    assert main([*base, "-o", str(tmp_path / "o.csv")]) == 0
    assert main([*base, "--format", "jsonl", "-o", str(tmp_path / "o.jsonl")]) == 0
    capsys.readouterr()
    rows = list(csv.DictReader(io.StringIO((tmp_path / "o.csv").read_text())))
    recs = [json.loads(x) for x in (tmp_path / "o.jsonl").read_text().splitlines()]
    assert len(rows) == len(recs) == len(lines) - 1
    for row, rec in zip(rows, recs, strict=True):
        assert list(row)[-4:] == list(rec)[-4:] == ["tau_A", "tau_B", "tau_C", "render_status"]
        assert row["render_status"] == rec["render_status"] and row["status"] == rec["status"]
        for k in ("tau_A", "tau_B", "tau_C"):
            if rec[k] is None:
                assert row[k] == ""
            else:  # CSV numbers are %.16g (the stream's format), JSON's the shortest repr
                assert float(row[k]) == pytest.approx(rec[k], rel=1e-15, abs=0)
    assert any(r["status"] == "bad-input" and '"' in r["error"] for r in rows)


@pytest.mark.parametrize("fmt", ["csv", "jsonl"])
def test_writer_text_does_not_depend_on_the_batch_size(fmt):
    """A record's text is the same from a large batch (compiled CSV) and alone (Python)."""
    from spmkin.stream import RecordBatch, RecordWriter

    d, lines = _lines(50, seed=2)
    render = StreamRenderer(*load_render_spec_text(d))
    rec, _ = process_lines(lines, LineParser(SENSORS), StreamSolver(d, SENSORS, 7e-4), render)
    writer = RecordWriter(fmt, render=True)
    whole = writer.encode(rec)
    parts = b"".join(writer.encode(RecordBatch(rec.table[i:i + 1], rec.status[i:i + 1],
                                               rec.error[i:i + 1], rec.render[i:i + 1]))
                     for i in range(rec.n))
    assert whole == parts
    assert whole.count(b"\n") == rec.n == len(lines) - 1
    assert b"saturated" in whole or b"ok" in whole


@pytest.mark.parametrize("name", ["orbita3d", "as_built_haptic"])
def test_apply_equals_step_on_other_designs(name):
    """StreamRenderer.apply (one batched render call) equals Renderer.step per sample with the
    omega of log(R_k R_{k-1}^T) / dt, on a coaxial and a general per-leg design."""
    d = Design.preset(name)
    rng = np.random.default_rng(5)
    n = 40
    t = np.cumsum(rng.uniform(5e-4, 2e-3, n))
    R0 = d.central_rotation(0.3) if name != "orbita3d" else np.eye(3)
    R = np.stack([rotation_from_rotvec([0.2 * s, -0.1 * s, 2.0 * s]) @ R0 for s in t])
    R[7] = np.nan  # a record without an orientation
    status = np.zeros(n, np.int8)
    status[7] = 1
    renderer = Renderer(d, [0.05, 0.05, 0.05], torque=[0.01, 0.0, 0.02],
                        spring=Spring(R0, 0.5, 0.01))
    out = StreamRenderer(renderer).apply(t, R, status)
    prev = None
    for k in range(n):
        if k == 7:
            assert np.isnan(out[k, :3]).all() and out[k, 3] == 1
            prev = None
            continue
        omega = (np.zeros(3) if prev is None
                 else rotvec_from_rotation(R[k] @ R[prev].T) / (t[k] - t[prev]))
        step = renderer.step(np.ascontiguousarray(R[k]), omega)
        np.testing.assert_allclose(out[k, :3], step.tau_motor, rtol=1e-9, atol=1e-13)
        assert int(out[k, 3]) == int(step.status)
        prev = k
    assert np.isfinite(out[:, :3]).sum() == 3 * (n - 1)

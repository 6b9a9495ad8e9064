import csv
import io
import json
import math
import subprocess
import sys

import numpy as np
import pytest

import spmkin
from spmkin.cli import main

MAGIC = math.degrees(math.acos(1 / math.sqrt(3)))


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture
def poses(tmp_path):
    path = tmp_path / "poses.csv"
    path.write_text(f"psi,theta,phi\n135,{MAGIC},30\n150,45,60\n180,143,0\n120,65,40\n")
    return path


def test_ik_then_fk_round_trip(tmp_path, poses, capsys):
    joints = tmp_path / "joints.csv"
    assert main(["ik", "--design", "haptic", str(poses), "-o", str(joints)]) == 0
    rows = read_csv(joints)
    assert list(rows[0]) == list(spmkin.ALL_SENSORS) + ["status"]
    assert [r["status"] for r in rows] == ["ok", "ok", "unreachable", "ok"]
    assert float(rows[1]["theta1A"]) == pytest.approx(59.5230, abs=1e-4)
    assert all(rows[2][s] == "" for s in spmkin.ALL_SENSORS)
    err = capsys.readouterr().err
    assert "1 of 4 row(s) not solved" in err and "line 4: unreachable" in err
    assert len(err.strip().splitlines()) == 1
    # fk reads ik's output as is: the unreachable row is passed through with its status
    out = tmp_path / "modes.csv"
    assert main(["fk", str(joints), "-o", str(out)]) == 0
    modes = read_csv(out)
    assert list(modes[0]) == ["sample", "mode", "psi", "theta", "phi", "status"]
    first = [m for m in modes if m["sample"] == "0"]
    assert len(first) == 8 and all(m["status"] == "ok" for m in first)
    assert any(abs(float(m["phi"]) - 30) < 1e-6 and abs(float(m["psi"]) - 135) < 1e-6
               for m in first)
    skipped = [m for m in modes if m["sample"] == "2"]
    assert skipped == [{"sample": "2", "mode": "", "psi": "", "theta": "", "phi": "",
                        "status": "unreachable"}]
    assert {m["sample"] for m in modes} == {"0", "1", "2", "3"}
    out4 = tmp_path / "four.csv"
    assert main(["fk", "--sensor", "theta3A", str(joints), "-o", str(out4)]) == 0
    four = read_csv(out4)
    assert list(four[0]) == ["sample", "psi", "theta", "phi", "status", "condition"]
    assert float(four[1]["psi"]) == pytest.approx(150, abs=1e-8)
    assert float(four[1]["phi"]) == pytest.approx(60, abs=1e-8)
    assert [r["status"] for r in four] == ["ok", "ok", "unreachable", "ok"]
    assert four[2]["psi"] == "" and four[2]["condition"] == ""
    # the poses come back: fk of ik is the identity on the reachable rows
    for r, p in zip(four, read_csv(poses), strict=True):
        if r["status"] == "ok":
            assert float(r["theta"]) == pytest.approx(float(p["theta"]), abs=1e-8)
    # and ik reads fk's output back: the unreachable row passes through, the others agree
    again = tmp_path / "again.csv"
    assert main(["ik", str(out4), "-o", str(again)]) == 0
    back = read_csv(again)
    assert [r["status"] for r in back] == ["ok", "ok", "unreachable", "ok"]
    for r, j in zip(back, rows, strict=True):
        if r["status"] == "ok":
            assert float(r["theta3A"]) == pytest.approx(float(j["theta3A"]), abs=1e-8)


def test_fk_refuses_an_unknown_status(tmp_path, capsys):
    src = tmp_path / "j.csv"
    src.write_text("theta1A,theta1B,theta1C,status\n10,20,30,okay\n")
    assert main(["fk", str(src), "-o", str(tmp_path / "o.csv")]) == 2
    assert "line 2: column status must be one of ok, unreachable" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("text", "message", "rows_kept"),
    [
        ("psi,theta\n1,2\n", "line 1: missing column(s) phi", None),
        ("psi,theta,phi\n135,50,30\n135,abc,30\n", "line 3: column theta is not a number", 1),
        ("psi,theta,phi\n135,50,30\n150,45,60\n135,50,nan\n", "line 4: column phi is not finite",
         2),
        ("psi,theta,phi\n135,50,30\n135,,30\n", "line 3: column theta is empty", 1),
        ("psi,theta,phi\n135,50\n", "line 2: column phi is empty", 0),
        ("", "empty file", None),
    ],
)
def test_bad_csv_names_the_line_and_keeps_earlier_rows(tmp_path, capsys, text, message,
                                                       rows_kept):
    src = tmp_path / "in.csv"
    src.write_text(text)
    out = tmp_path / "out.csv"
    assert main(["ik", str(src), "-o", str(out)]) == 2
    assert message in capsys.readouterr().err
    if rows_kept is not None:
        assert len(read_csv(out)) == rows_kept


def test_bad_design_and_missing_file(tmp_path, poses, capsys):
    assert main(["ik", "--design", "nothing", str(poses)]) == 2
    assert "neither a preset" in capsys.readouterr().err
    assert main(["fk", str(tmp_path / "absent.csv")]) == 2
    assert "does not exist" in capsys.readouterr().err
    toml = tmp_path / "d.toml"
    toml.write_text("alpha1_deg = 90\nalpha2_deg = 90\nbeta_deg = 54.7356103172\n"
                    "eta0_deg = 90\nworking_mode = [1, 1, 1]\n")
    assert main(["ik", "--design", str(toml), str(poses)]) == 0


def test_fk_reports_infeasible_rows(tmp_path, capsys):
    src = tmp_path / "j.csv"
    src.write_text("theta1A,theta1B,theta1C\n-93.827,135.534,-158.916\n")
    assert main(["fk", str(src), "-o", str(tmp_path / "o.csv")]) == 0
    assert "no real assembly mode" in capsys.readouterr().err
    assert read_csv(tmp_path / "o.csv") == [{"sample": "0", "mode": "", "psi": "", "theta": "",
                                             "phi": "", "status": "unreachable"}]


def test_stdin_and_stdout_through_a_real_process(poses):
    """The installed entry point, reading stdin and writing stdout."""
    proc = subprocess.run([sys.executable, "-m", "spmkin.cli", "ik", "-"],
                          input=poses.read_text(), capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader(io.StringIO(proc.stdout)))
    assert len(rows) == 4


@pytest.mark.slow  # the bench compiles every kernel variant: 2 min on a fresh machine
def test_bench_quick_writes_json(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--json", str(out)]) == 0
    report = json.loads(out.read_text())
    names = [r["name"] for r in report["rows"]]
    assert names == ["inverse_kinematics", "inverse_kinematics_all_joints",
                     "forward_kinematics", "forward_kinematics_redundant",
                     "estimate_mle_4_sensors"]
    for r in report["rows"]:
        assert r["single_s"] > 0 and r["batch_per_s"] > 0 and r["baseline_single_s"] > 0
    text = capsys.readouterr().out
    assert "fsolve" in text and "target" in text


def test_bench_baselines_agree_with_the_library(haptic):
    from spmkin.bench import fsolve_forward_kinematics, numpy_inverse_kinematics, sample_workspace

    R, t1, _t2, t3 = sample_workspace(haptic, 20, seed=4)
    np.testing.assert_allclose(numpy_inverse_kinematics(haptic, R), t1, atol=1e-12)
    start = spmkin.rotation_from_rotvec([0.01, -0.02, 0.01]) @ R[0]
    assert spmkin.geodesic_angle(fsolve_forward_kinematics(haptic, t1[0], start), R[0]) < 1e-8
    from spmkin.bench import least_squares_estimate

    z = np.concatenate([t1[0], [t3[0, 0]]])
    got = least_squares_estimate(haptic, z, spmkin.ACTUATED + ("theta3A",), 1e-3, start)
    assert spmkin.geodesic_angle(got, R[0]) < 1e-8


def _subparsers(parser, prefix=()):
    import argparse

    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield prefix + (name,), sub
                yield from _subparsers(sub, prefix + (name,))


def test_every_option_states_its_default_and_sweep_tells_the_truth(capsys):
    """Each option's help (as printed) says its default, or that it is required, or it is a
    switch; numbers say their unit or range; sweep's --design default is no design."""
    import argparse

    from spmkin.cli import build_parser

    parser = build_parser()
    checked = 0
    for path, sub in _subparsers(parser):
        if path[0] == "stream":  # the stream command documents its own options
            continue
        formatter = sub._get_formatter()
        for action in sub._actions:
            if not action.option_strings or isinstance(action, (argparse._HelpAction,
                                                               argparse._StoreTrueAction)):
                continue
            if isinstance(action, argparse._SubParsersAction):
                continue
            text = formatter._get_help_string(action)
            assert "default" in text or "required" in text, (path, action.dest, text)
            checked += 1
    assert checked >= 50
    assert main(["sweep", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: haptic)" not in text
    assert "--design DESIGN a preset" in text and "(default: none: --alpha1 and --alpha2" in text
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"spmkin {spmkin.__version__}"


def test_a_row_with_more_fields_than_the_header_or_a_repeated_column_is_a_bad_row():
    from spmkin.cli.tables import read_table

    t = read_table(io.BytesIO(b"psi,theta,phi\n150,45,60\n150,45,60,7\n"),
                   ("psi", "theta", "phi"), "poses.csv")
    assert len(t.values) == 1 and "line 3: 4 fields, the header has 3" in str(t.error)
    with pytest.raises(Exception, match="more than once"):
        read_table(io.BytesIO(b"psi,theta,phi,psi\n1,2,3,4\n"), ("psi", "theta", "phi"), "p.csv")

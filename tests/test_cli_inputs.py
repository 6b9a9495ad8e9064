"""Unusual inputs to the command line, the stream and calibration: each is one line naming
the argument or file and exit code 2, never a traceback or a silent default."""

from __future__ import annotations

import os
import time

import numpy as np

import spmkin
from spmkin.cli import main


def _write(path, text: str) -> str:
    with open(path, "w", newline="") as fh:
        fh.write(text)
    return str(path)


# ------------------------------------------------------------------ finding 4: linear time
def _count_reason(monkeypatch, cls):
    calls = {"n": 0}
    prop = cls.reason

    def counted(self):
        calls["n"] += 1
        return prop.fget(self)

    monkeypatch.setattr(cls, "reason", property(counted))
    return calls


def test_ik_reads_reason_once(tmp_path, monkeypatch, capsys):
    calls = _count_reason(monkeypatch, spmkin.IKSolution)
    path = _write(tmp_path / "p.csv", "psi,theta,phi\n" + "0,0,0\n" * 50)
    assert main(["ik", path, "-o", str(tmp_path / "o.csv")]) == 0
    assert calls["n"] == 1
    assert "50 of 50 row(s) not solved" in capsys.readouterr().err


def test_fk_sensor_reads_reason_once(tmp_path, monkeypatch, capsys):
    cls = type(spmkin.forward_kinematics_redundant(
        spmkin.Design.preset("haptic"), np.zeros(3), "theta3A", 0.0))
    calls = _count_reason(monkeypatch, cls)
    path = _write(tmp_path / "j.csv", "theta1A,theta1B,theta1C,theta3A\n" + "170,-170,10,0\n" * 50)
    assert main(["fk", "--sensor", "theta3A", path, "-o", str(tmp_path / "o.csv")]) == 0
    assert calls["n"] == 1
    capsys.readouterr()


def test_ik_20000_unreachable_rows_in_linear_time(tmp_path, capsys):
    path = _write(tmp_path / "p.csv", "psi,theta,phi\n" + "0,0,0\n" * 20000)
    start = time.perf_counter()
    assert main(["ik", path, "-o", str(tmp_path / "o.csv")]) == 0
    assert time.perf_counter() - start < 60  # quadratic: about 40 minutes
    assert "20000 of 20000 row(s) not solved" in capsys.readouterr().err


# ------------------------------------------------------------------ finding 3: output = input
POSES = "psi,theta,phi\n0,0,30\n"
JOINTS = "theta1A,theta1B,theta1C,theta3A\n68.15,68.15,68.15,117.78\n"
LOG = "t,theta1A,theta1B,theta1C,theta3A\n0,68.15,68.15,68.15,117.78\n"


def _clash_cases(tmp_path):
    """(argv, the file that must stay untouched, the option named), for every subcommand
    with an input file and an output option."""
    poses = _write(tmp_path / "poses.csv", POSES)
    joints = _write(tmp_path / "joints.csv", JOINTS)
    log = _write(tmp_path / "log.csv", LOG)
    toml = tmp_path / "d.toml"
    toml.write_text(spmkin.Design.preset("haptic").to_toml())
    toml = str(toml)
    link = tmp_path / "link.csv"
    os.symlink(poses, link)
    rel = os.path.relpath(poses)
    return [
        (["ik", poses, "-o", poses], poses, "-o/--output"),
        (["ik", rel, "-o", str(link)], poses, "-o/--output"),  # a symlink, a relative path
        (["ik", poses, "--design", toml, "-o", toml], toml, "-o/--output"),
        (["fk", joints, "-o", joints], joints, "-o/--output"),
        (["fk", "--sensor", "theta3A", joints, "--output", joints], joints, "-o/--output"),
        (["stream", log, "-o", log], log, "-o/--output"),
        (["stream", "--replay", log, "-o", log], log, "-o/--output"),
        (["stream", "--design", toml, "-o", toml], toml, "-o/--output"),
        (["calibrate", log, "-o", log], log, "-o/--output"),
        (["calibrate", log, "--design", toml, "-o", toml], toml, "-o/--output"),
        (["simulate-log", "-n", "3", "--design", toml, "-o", toml], toml, "-o/--output"),
        (["simulate-log", "-n", "3", "--poses", poses, "-o", poses], poses, "-o/--output"),
        (["simulate-log", "-n", "3", "-o", log, "--truth", log], log, "--truth"),
        (["simulate-log", "-n", "3", "-o", str(tmp_path / "new.csv"), "--truth-poses",
          str(tmp_path / "new.csv")], None, "--truth-poses"),
        (["bench", "--quick", "--design", toml, "--json", toml], toml, "--json"),
    ]


def test_output_same_as_input_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for argv, kept, option in _clash_cases(tmp_path):
        before = open(kept).read() if kept else None
        code = main(argv)
        err = capsys.readouterr().err
        assert code == 2, (argv, err)
        assert err.count("\n") == 1 and option in err and "same file" in err, (argv, err)
        if kept:
            assert open(kept).read() == before, argv
        else:
            assert not os.path.exists(tmp_path / "new.csv")


def test_distinct_output_still_written(tmp_path, capsys):
    poses = _write(tmp_path / "poses.csv", POSES)
    out = str(tmp_path / "out.csv")
    assert main(["ik", poses, "-o", out]) == 0
    assert open(out).read().startswith("theta1A")
    capsys.readouterr()


# ------------------------------------------------------------------ finding 2c: calibrate
def test_calibrate_misfit_is_inconsistent_and_says_so(tmp_path, capsys):
    from spmkin import calibration as C
    from spmkin.status import Status

    nominal = spmkin.Design.preset("haptic")
    sig = np.radians(0.04)
    dev = C.perturbed(nominal, np.radians(0.2), seed=0)
    log = C.simulate_log(dev.design, 300, sigma=sig, seed=0)
    cal = spmkin.calibrate(nominal, log.readings, sig, params="offsets")
    assert cal.status == Status.INCONSISTENT and not cal.ok
    assert "fail the chi-square test" in cal.reason and "not trustworthy" in cal.reason
    assert "not trustworthy" in cal.table()
    # the CLI: a verdict line, the misfit said once, a non-zero exit, the TOML still written
    path = tmp_path / "log.csv"
    assert main(["simulate-log", "--perturb", "0.2", "-n", "300", "-o", str(path)]) == 0
    out = tmp_path / "pc.toml"
    code = main(["calibrate", str(path), "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 3
    assert err.splitlines()[-1].startswith("spmkin calibrate: verdict: not ok: inconsistent")
    assert err.count("fail the chi-square test") == 1
    assert out.exists()


def test_calibrate_offsets_only_log_stays_ok(capsys):
    from spmkin import calibration as C

    nominal = spmkin.Design.preset("haptic")
    sig = np.radians(0.04)
    device = nominal.with_sensor_model(offsets={"theta1A": 0.01, "theta2A": -0.005})
    log = C.simulate_log(device, 300, sigma=sig, seed=3)
    cal = spmkin.calibrate(nominal, log.readings, sig, params="offsets")
    assert cal.ok, cal.reason
    assert "not trustworthy" not in cal.table()


# ------------------------------------------------------------------ finding 8: stream options
def test_stream_sigma_deg_out_of_range_names_the_option_in_deg(capsys):
    for value in ("1e300", "1e-300", "181"):
        assert main(["stream", "--sigma-deg", value]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "--sigma-deg" in err and "180] (deg" in err, err


def _stream(tmp_path, text: str, *extra: str) -> tuple[int, list[str]]:
    path = _write(tmp_path / "in.txt", text)
    out = tmp_path / "out.csv"
    code = main(["stream", path, "-o", str(out), *extra])
    return code, out.read_text().splitlines()[1:] if out.exists() else []


def test_stream_solver_failures_carry_their_own_status(tmp_path, capsys):
    code, rows = _stream(tmp_path, "2,180,-180,180,-180\n")
    assert code == 0
    assert rows[0].split(",")[9] == "unobservable", rows  # not "unreachable"
    assert "unobservable" in spmkin.stream.STATUSES


def test_stream_header_with_wrong_sensors_stops_naming_sensors(tmp_path, capsys):
    code, rows = _stream(tmp_path, "t,theta1A,theta1B,theta1C,theta2A\n"
                         "0,68.15,68.15,68.15,117.78\n")
    err = capsys.readouterr().err
    assert code == 2 and rows == []
    assert err.count("\n") == 1 and "--sensors" in err and "theta2A" in err, err


def test_stream_duplicate_json_key_is_bad_input(tmp_path, capsys):
    code, rows = _stream(tmp_path, '{"t":1,"theta1A":68.15,"theta1A":1,"theta1B":68.15,'
                         '"theta1C":68.15,"theta3A":117.78}\n')
    assert code == 0
    assert rows[0].split(",")[9:] == ["bad-input", "duplicate field theta1A"], rows


def test_stream_unparsable_t_is_bad_input(tmp_path, capsys):
    code, rows = _stream(tmp_path, "x,68.15,68.15,68.15,117.78\n1,68.15,68.15,68.15,117.78\n")
    assert [r.split(",")[9] for r in rows] == ["bad-input", "ok"], rows
    code, rows = _stream(tmp_path, '{"t":"4","theta1A":68.15,"theta1B":68.15,'
                         '"theta1C":68.15,"theta3A":117.78}\n')
    assert rows[0].split(",")[9] == "bad-input"


def test_stream_refuses_underscore_numbers_in_both_paths(tmp_path, capsys):
    good = "1,68.15,68.15,68.15,117.78\n"
    # alone (the line-by-line path) and in a batch of good rows (the fast path)
    for text in ("8,1_0,68.15,68.15,117.78\n", good * 5 + "8,6_8.15,68.15,68.15,117.78\n"):
        code, rows = _stream(tmp_path, text)
        assert rows[-1].split(",")[9] == "bad-input", rows
        assert "_" in rows[-1].split(",")[10], rows  # the error quotes the field


def test_tables_refuse_non_ascii_and_underscore_numbers(tmp_path, capsys):
    for cell in ("\u0661\u0662", "\uff11\uff12", "1_0"):
        path = _write(tmp_path / "p.csv", f"psi,theta,phi\n{cell},54.7356,30\n")
        assert main(["ik", path]) == 2
        assert "line 2: column psi is not a number" in capsys.readouterr().err


def test_tables_error_line_is_the_rows_first_line(tmp_path, capsys):
    path = _write(tmp_path / "p.csv", 'psi,theta,phi\n0,0,30\n"1\n2",3,4\n')
    assert main(["ik", path]) == 2
    assert "line 3:" in capsys.readouterr().err


def test_cli_number_options_refuse_non_ascii_digits(capsys):
    import argparse

    from spmkin.cli.args import finite_float, positive_int

    for value in ("\uff10.04", "0_1"):  # fullwidth digits, an underscore
        assert main(["stream", "--sigma-deg", value]) == 2
        assert "--sigma-deg" in capsys.readouterr().err
    for fn, text in ((finite_float, "\uff11\uff12"), (positive_int, "\u0661\u0662")):
        try:
            fn(text)
        except argparse.ArgumentTypeError:
            continue
        raise AssertionError(f"{fn.__name__} accepted {text!r}")


def test_sweep_values_refuse_non_ascii_and_underscore():
    from spmkin.errors import InputError
    from spmkin.sweep.grid import parse_values

    for text in ("\uff13\uff10", "3_0", "30:4_5:5"):
        try:
            parse_values(text, "alpha1")
        except InputError as exc:
            assert "--alpha1" in str(exc)
            continue
        raise AssertionError(f"accepted {text!r}")


def test_deeply_nested_design_toml_is_bad_input(tmp_path, capsys):
    deep = _write(tmp_path / "deep.toml", "a=" + "[" * 5000 + "]" * 5000 + "\n")
    poses = _write(tmp_path / "p.csv", POSES)
    for argv in (["ik", poses, "--design", deep], ["stream", "--design", deep]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert "nested too deeply" in err and err.count("\n") == 1, err

"""Command-line checks of issues 19 and 20: the compiled CSV reader and writer give the row
reader's table and the row writer's text, absurd angles are bad-input, a replay does not wait
silently for a long gap, options that do nothing are refused, and every subcommand shares one
definition of --sigma-deg, --design and -o."""

from __future__ import annotations

import contextlib
import io
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

from spmkin.cli.main import main
from spmkin.cli.tables import (
    COUNT,
    FAST_MIN_ROWS,
    FIXED,
    SIGNIFICANT,
    TEXT,
    read_table,
    write_rows,
    write_table,
)
from spmkin.cli.tables import _read_rows as row_reader  # the reference: the row reader

CLI = Path(__file__).resolve().parents[1] / "src" / "spmkin" / "cli"


def run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def test_the_compiled_reader_reads_every_number_as_float_does():
    rng = np.random.default_rng(11)
    n = 4 * FAST_MIN_ROWS
    v = rng.normal(size=(n, 3)) * 10.0 ** rng.uniform(-30, 30, size=(n, 3))
    forms = [repr, lambda x: f"{x:.12f}", lambda x: f"{x:.6e}", lambda x: f"{x:.3E}",
             lambda x: f"{x:.20g}", lambda x: f"{x:+.3f}"]
    rows = [",".join(forms[(i + j) % len(forms)](float(x)) for j, x in enumerate(r))
            for i, r in enumerate(v)]
    rows[7] = "1e-400,00012.5000,.5"  # underflow to 0, leading zeros, no integer part
    rows[8] = "123456789012345678901234,5.,-0"
    text = "psi,theta,phi\r\n" + "\r\n".join(rows) + "\r\n"
    for data in (text.encode(), text):
        got = read_table(io.BytesIO(data) if isinstance(data, bytes) else io.StringIO(data),
                         ("psi", "theta", "phi"))
        ref = row_reader(io.StringIO(text), ("psi", "theta", "phi"), "<input>", None)
        assert got.error is None and ref.error is None
        np.testing.assert_array_equal(got.values, ref.values)
        assert np.array_equal(np.signbit(got.values), np.signbit(ref.values))


def test_the_compiled_reader_keeps_unsolved_rows_of_an_ik_output():
    rows = [f"{i}.5,{-i}.25,{i % 7},ok" if i % 3 else ",,,unreachable"
            for i in range(3 * FAST_MIN_ROWS)]
    text = "theta1A,theta1B,theta1C,status\n" + "\n".join(rows) + "\n"
    got = read_table(io.BytesIO(text.encode()), ("theta1A", "theta1B", "theta1C"),
                     status_column="status")
    ref = row_reader(io.StringIO(text), ("theta1A", "theta1B", "theta1C"), "<input>",
                     "status")
    np.testing.assert_array_equal(got.values, ref.values)
    assert got.status == ref.status and got.codes is not None
    assert got.codes.tolist() == [0 if s == "ok" else 1 for s in ref.status]


def test_the_compiled_writer_writes_the_row_writers_text():
    rng = np.random.default_rng(12)
    x = np.concatenate([rng.uniform(-400, 400, 300), rng.normal(size=100) * 1e-9,
                        (np.arange(100) + 0.5) / 1e12, rng.uniform(-2e4, 2e4, 30),
                        [0.0, -0.0, np.nan, np.inf, -1e-13, 8999.999999999999, 1e300]])
    cov = rng.normal(size=x.size) * 10.0 ** rng.uniform(-35, 20, x.size)
    cov[:3] = [np.nan, 0.0, 5e-324]
    codes = rng.integers(0, 2, size=x.size)
    labels = ["ok", "unreachable"]
    old = io.StringIO()
    write_rows(old, ["i", "x", "s"], iter([int(i), float(a), labels[c]]
                                          for i, a, c in zip(range(x.size), x, codes,
                                                             strict=True)))
    text = old.getvalue().splitlines()
    new = io.StringIO()
    write_table(new, ["i", "x", "s", "cov"],
                [(COUNT, np.arange(x.size)), (FIXED, x), (TEXT, codes), (SIGNIFICANT, cov)],
                labels)
    got = new.getvalue().splitlines()
    assert [g.rsplit(",", 1)[0] for g in got] == text
    assert [g.rsplit(",", 1)[1] for g in got[1:]] == \
        ["" if np.isnan(c) else f"{c:.16g}" for c in cov]


def test_absurd_angles_are_bad_input_not_solved(tmp_path):
    poses = tmp_path / "poses.csv"
    poses.write_text("psi,theta,phi\n135,54.7356103172,30\n1e308,0,0\n150,45,60\n")
    code, out, err = run(["ik", str(poses)])
    assert code == 0
    status = [r.rsplit(",", 1)[1] for r in out.splitlines()[1:]]
    assert status == ["ok", "bad-input", "ok"]
    assert "line 3: bad-input: column psi = 1e+308 deg" in err
    first = out.splitlines()[1].split(",")  # a solved row: its readings are reachable
    joints = tmp_path / "joints.csv"
    joints.write_text(f"theta1A,theta1B,theta1C,theta3A\n-2e7,0,0,0\n"
                      f"{first[0]},{first[1]},{first[2]},{first[6]}\n")
    code, out, err = run(["fk", str(joints)])
    assert code == 0 and out.splitlines()[1] == "0,,,,,bad-input"
    assert out.splitlines()[-1].endswith(",ok")
    assert "first: line 2: bad-input: column theta1A = -2e+07 deg" in err
    code, out, err = run(["fk", str(joints), "--sensor", "theta3A"])
    assert code == 0 and [r.split(",")[4] for r in out.splitlines()[1:]] == ["bad-input", "ok"]


def test_fk_covariance_has_sixteen_significant_digits(tmp_path):
    poses = tmp_path / "poses.csv"
    poses.write_text("psi,theta,phi\n135,54.7356103172,30\n150,45,60\n")
    joints = tmp_path / "joints.csv"
    assert run(["ik", str(poses), "-o", str(joints)])[0] == 0
    code, out, _ = run(["fk", str(joints), "--sensor", "theta3A", "--covariance"])
    assert code == 0
    head, *rows = out.splitlines()
    k = head.split(",").index("cov_xx")
    for row in rows:
        cxx = row.split(",")[k]
        assert float(cxx) > 0 and re.fullmatch(r"\d\.\d{5,15}e-\d\d", cxx), cxx


def test_a_long_gap_of_a_replay_is_shortened_and_noted(tmp_path):
    log = tmp_path / "gap.csv"
    log.write_text("t,theta1A,theta1B,theta1C,theta3A\n0,10,20,30,5\n1e6,10,20,30,5\n")
    got = subprocess.run([sys.executable, "-m", "spmkin", "stream", "--replay", str(log)],
                         capture_output=True, text=True, timeout=300)
    assert got.returncode == 0, got.stderr
    assert len(got.stdout.splitlines()) == 3
    assert "t steps by 1e+06 s at line 3" in got.stderr


def test_options_that_would_do_nothing_are_refused(tmp_path):
    log = tmp_path / "log.csv"
    log.write_text("t,theta1A,theta1B,theta1C,theta3A\n0,10,20,30,5\n")
    code, out, err = run(["stream", str(log), "--idle-timeout", "1"])
    assert code == 2 and out == "" and "--idle-timeout: only with --udp" in err
    code, out, err = run(["fk", str(log), "--sigma-deg", "0.1"])
    assert code == 2 and "--sigma-deg: only used with --sensor" in err


def test_one_definition_per_shared_option():
    pattern = re.compile(r"add_argument\(\s*\"(--sigma-deg|--design|-o)\"")
    for path in sorted(CLI.glob("*.py")):
        if path.name != "args.py":
            assert not pattern.search(path.read_text()), path.name
    # and the one check gives one range everywhere it is a solver's noise
    for argv in (["stream", "--sigma-deg", "0"], ["calibrate", "--sigma-deg", "0"],
                 ["fk", "-", "--sensor", "theta3A", "--sigma-deg", "0"],
                 ["sweep", "--out", "s", "--alpha1", "50", "--alpha2", "105", "--sigma-deg",
                  "0"]):
        code, _, err = run(argv)
        assert code == 2 and "expected a number in [5.72958e-11, 180] (deg)" in err, argv

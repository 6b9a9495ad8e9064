"""The command line at the library's speed (issue 20): the bulk CSV reader gives the row
reader's table (or hands the input to it), the bulk writer the row writer's text; ik
--continuous and spmkin workspace (issue 18)."""

import contextlib
import io
import math

import numpy as np
import pytest

import spmkin
from spmkin.cli.main import main
from spmkin.cli.tables import (
    COUNT,
    FAST_MIN_ROWS,
    FIXED,
    TEXT,
    TableError,
    format_number,
    label_codes,
    read_table,
    write_rows,
    write_table,
)
from spmkin.cli.tables import _read_rows as row_reader  # the reference: the row reader

N = 3 * FAST_MIN_ROWS


def regular(rng, status=False):
    v = rng.uniform(-180, 180, size=(N, 3))
    head = "psi,theta,phi" + (",status" if status else "")
    rows = [",".join(f"{x:.9f}" for x in r) + (",ok" if status else "") for r in v]
    return head + "\n" + "\n".join(rows) + "\n", v


def variants(rng):
    text, _ = regular(rng)
    lines = text.splitlines()
    yield "regular", text
    yield "no final newline", text.rstrip("\n")
    yield "crlf", text.replace("\n", "\r\n")
    yield "bom", "\ufeff" + text
    yield "spaces", text.replace(",", " , ")
    yield "columns reordered", "\n".join(",".join(reversed(r.split(","))) for r in lines) + "\n"
    for k, bad in [(100, "1,2,x"), (100, "1,2"), (100, "1,2,3,4"), (100, "1,2,nan"),
                   (100, ""), (100, " , , "), (100, '"1",2,3'), (100, "1,2,1_0"),
                   (100, "1,2,\u0661"), (100, "1,2,inf"), (5, "1,2,3e999")]:
        changed = lines[:k] + [bad] + lines[k:]
        yield f"row {k}: {bad!r}", "\n".join(changed) + "\n"
    yield "a lone CR", text.replace("\n", "\r", 1)
    st, _ = regular(rng, status=True)
    yield "status all ok", st
    sl = st.splitlines()
    sl[50] = ",,,unreachable"
    yield "status not ok", "\n".join(sl) + "\n"
    sl[60] = "1,2,3,what"
    yield "status unknown", "\n".join(sl) + "\n"


def same(a, b):
    assert a.columns == b.columns
    np.testing.assert_array_equal(a.values, b.values)
    np.testing.assert_array_equal(a.lines, b.lines)
    assert a.status == b.status
    assert (a.error is None) == (b.error is None)
    if a.error is not None:
        assert str(a.error) == str(b.error) and a.error.line == b.error.line


@pytest.mark.parametrize("as_bytes", [True, False])
def test_the_bulk_reader_gives_the_row_readers_table(as_bytes):
    rng = np.random.default_rng(4)
    for label, text in variants(rng):
        cols = ("psi", "theta", "phi")

        def stream(text=text):
            return io.BytesIO(text.encode("utf-8")) if as_bytes else io.StringIO(text)

        try:
            ref = row_reader(stream(), cols, "in.csv", "status")
        except TableError as exc:
            with pytest.raises(TableError) as got:
                read_table(stream(), cols, "in.csv", status_column="status")
            assert str(got.value) == str(exc), label
            continue
        same(read_table(stream(), cols, "in.csv", status_column="status"), ref)


def test_not_utf8_goes_to_the_row_reader():
    rng = np.random.default_rng(5)
    text, _ = regular(rng)
    data = text.encode() + b"1,2,\xff\n"
    got = read_table(io.BytesIO(data), ("psi", "theta", "phi"), "in.csv")
    assert got.error is not None and "not UTF-8" in str(got.error)
    assert len(got.values) == N


def test_the_compiled_writer_writes_the_row_writers_text():
    rng = np.random.default_rng(6)
    x = np.concatenate([rng.uniform(-400, 400, 500), rng.normal(size=200) * 1e-9,
                        (np.arange(200) + 0.5) / 1e12, rng.uniform(-2e4, 2e4, 50),
                        [0.0, -0.0, np.nan, np.inf, -np.inf, 1e-13, -1e-13, 8999.999999999999,
                         1e300, 5e-324, 100.0, 1000.5]])
    n = x.size
    labels = rng.choice(["ok", "unreachable", "near-singular"], size=n)
    ints = np.arange(n)
    old = io.StringIO()
    write_rows(old, ["i", "x", "y", "s"],
               iter([int(i), float(a), float(b), str(s)]
                    for i, a, b, s in zip(ints, x, x[::-1], labels, strict=True)))
    new = io.StringIO()
    known = ["ok", "unreachable", "near-singular"]
    write_table(new, ["i", "x", "y", "s"],
                [(COUNT, ints), (FIXED, x), (FIXED, x[::-1]), (TEXT, label_codes(labels, known))],
                known)
    assert new.getvalue() == old.getvalue()


def run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def test_ik_continuous_follows_the_turns(tmp_path):
    d = spmkin.Design.preset("orbita3d")
    yaw = np.radians(np.arange(0.0, 3 * 360.0 + 1, 7.0))
    R = d.central_rotation(yaw)
    e = np.degrees(spmkin.euler_from_rotation(R))
    path = tmp_path / "poses.csv"
    path.write_text("psi,theta,phi\n" + "\n".join(",".join(f"{v:.12f}" for v in r) for r in e)
                    + "\n")
    code, out, err = run(["ik", str(path), "--design", "orbita3d", "--continuous"])
    assert code == 0, err
    rows = [line.split(",") for line in out.splitlines()[1:]]
    t1 = np.array([[float(c) for c in r[:3]] for r in rows])
    ref = np.degrees(spmkin.ContinuousIK(d).path(R).theta1)
    np.testing.assert_allclose(t1, ref, atol=1e-9)
    assert np.abs(np.diff(t1, axis=0)).max() < 8.0
    np.testing.assert_allclose(t1[-1], np.degrees(yaw[-1]), atol=1e-6)  # 1078 deg
    code, plain, _ = run(["ik", str(path), "--design", "orbita3d"])
    t_plain = np.array([[float(c) for c in r.split(",")[:3]] for r in plain.splitlines()[1:]])
    assert np.all(np.abs(t_plain) <= 180.0)
    np.testing.assert_allclose(np.angle(np.exp(1j * np.radians(t1 - t_plain))), 0, atol=1e-9)
    # the passive angles and the status are the same as without --continuous
    assert [r[3:] for r in rows] == [r.split(",")[3:] for r in plain.splitlines()[1:]]


def test_fk_writes_every_mode_of_every_row(tmp_path):
    d = spmkin.Design.preset("haptic")
    rng = np.random.default_rng(8)
    t1 = np.degrees(spmkin.inverse_kinematics(
        d, d.central_rotation(rng.uniform(0.3, 0.7, N))).theta1)
    t1[7] = [170.0, -170.0, 5.0]  # no real assembly mode, probably
    path = tmp_path / "j.csv"
    path.write_text("theta1A,theta1B,theta1C\n" + "\n".join(",".join(f"{v:.10f}" for v in r)
                                                            for r in t1) + "\n")
    code, out, err = run(["fk", str(path)])
    assert code == 0
    t1 = np.array([[float(f"{v:.10f}") for v in r] for r in t1])  # as the file has them
    fk = spmkin.forward_kinematics(d, np.radians(t1))
    lines = out.splitlines()[1:]
    expect = []
    for i in range(N):
        modes = np.flatnonzero(fk.valid[i])
        if modes.size == 0:
            expect.append([str(i), "", "", "", "", "unreachable"])
        for m, k in enumerate(modes):
            e = np.degrees(spmkin.euler_from_rotation(fk.R[i, k]))
            expect.append([str(i), str(m), *(format_number(float(v)) for v in e),
                           spmkin.Status(int(fk.mode_status[i, k])).label])
    got = [line.split(",") for line in lines]
    assert [[r[0], r[1], r[5]] for r in got] == [[r[0], r[1], r[5]] for r in expect]
    num = np.array([[float(c) if c else np.nan for c in r[2:5]] for r in got])
    ref = np.array([[float(c) if c else np.nan for c in r[2:5]] for r in expect])
    np.testing.assert_allclose(num, ref, rtol=0, atol=1e-10)


def test_workspace_command_prints_and_plots(tmp_path):
    code, out, err = run(["workspace", "--design", "orbita3d", "--twist-deg", "0",
                          "--azimuth-step-deg", "90", "-o", str(tmp_path / "b.png")])
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0] == "azimuth_deg,max_tilt_deg,status"
    b = spmkin.workspace_boundary(spmkin.Design.preset("orbita3d"),
                                  azimuths=np.radians([0.0, 90.0, 180.0, 270.0]))
    assert [float(r.split(",")[1]) for r in lines[1:]] == pytest.approx(
        np.degrees(b.tilt), abs=1e-4)
    assert (tmp_path / "b.png").read_bytes()[:4] == b"\x89PNG"
    code, _, _ = run(["workspace", "--azimuth-step-deg", "120", "-o", str(tmp_path / "b.svg")])
    assert code == 0 and b"<svg" in (tmp_path / "b.svg").read_bytes()[:400]
    for bad in (["--axis", "0,0"], ["--axis", "0,0,0"], ["-o", str(tmp_path / "b.pdf")],
                ["--azimuth-step-deg", "0"]):
        try:
            code, _, err = run(["workspace", *bad])
        except SystemExit as exc:
            code = exc.code
        assert code == 2, bad
    assert math.isfinite(b.tilt[0])

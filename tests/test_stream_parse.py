"""In-process tests of the stream's pieces: the line parser, the line splitter, the solver's
verdicts, and that a line gives the same record alone or in any batch."""

import json
import math

import numpy as np
import pytest
from scipy.stats import chi2

import spmkin
from spmkin.bench import sample_workspace
from spmkin.sensors import readings_from_joints
from spmkin.stream import (
    FIELDS,
    MAX_ERROR_CHARS,
    MAX_LINE_BYTES,
    STATUSES,
    LineParser,
    LineSplitter,
    Record,
    RecordBatch,
    RecordWriter,
    StreamSolver,
    chi2_quantile,
    datagram_lines,
    process_lines,
)
from spmkin.stream.parse import HeaderError
from spmkin.stream.sinks import t_text

SENSORS = ("theta1A", "theta1B", "theta1C", "theta3A")
FIVE = ("theta1A", "theta1B", "theta1C", "theta2A", "theta3A")


def workspace_lines(n, seed=3, sensors=SENSORS, noise_deg=0.0):
    """CSV lines (no header) of random reachable poses, and their rotations."""
    design = spmkin.Design.preset("haptic")
    R, t1, t2, t3 = sample_workspace(design, n, seed=seed)
    joints = np.degrees(np.concatenate([t1, t2, t3], axis=1))
    cols = [spmkin.ALL_SENSORS.index(s) for s in sensors]
    z = joints[:, cols] + np.random.default_rng(seed).normal(scale=noise_deg,
                                                             size=(n, len(cols)))
    lines = [",".join([repr(i / 1000)] + [repr(float(v)) for v in row]).encode()
             for i, row in enumerate(z)]
    return lines, R, z


def one(parser, line):
    """The single record of one line: ('ok', t, values) or ('bad', t, message)."""
    batch = parser.parse_batch([line])
    assert batch.n == 1
    if batch.bad:
        _, t, msg = batch.bad[0]
        return "bad", t, msg
    return "ok", float(batch.t[0]), batch.values[0].tolist()


BAD_LINES = {  # line -> a phrase its message must hold
    b"0.1,abc,1,2,3": "theta1A is not a number",
    b"0.2,1,2": "expected 5 fields",
    b"0.3,nan,1,2,3": "not finite",
    b"0.4,1,2,3,720": "out of range",
    b"0.5,1,2,3,4,": "expected 5 fields",  # a trailing comma is an extra field
    b"0.6,1,2,3,": "theta3A is missing",
    b"0.7,1e309,2,3,4": "not finite",
    b"0.8," + b"9" * 5000 + b",2,3,4": "not finite",
    b'{"t": 0.9, "theta1A": 1}': "missing field theta1B",
    b"{not json": "not valid JSON",
    b'{"t": 1.0, "theta1A": "x", "theta1B": 1, "theta1C": 2, "theta3A": 3}':
        "field theta1A is not a number",
    b'{"t": 1.1, "theta1A": 1e999, "theta1B": 1, "theta1C": 2, "theta3A": 3}': "not finite",
    b'{"t": 1.2, "theta1A": ' + b"9" * 5000 + b', "theta1B": 1, "theta1C": 2, "theta3A": 3}':
        "not finite",
    b'{"t": 1.3, "theta1A": ' + b"[" * 20000 + b"]" * 20000 + b"}": "nested too deeply",
    b'{"t": "soon", "theta1A": 1, "theta1B": 1, "theta1C": 2, "theta3A": 3}':
        "field t is not a number",
    b"[1, 2, 3]": "expected 5 fields",
    b"\xff\xfe,1,2,3,4": "not valid UTF-8",
    b"1.4,1,2\x0b3,4,5": "not a number",
    b"1.5,1,2\r3,4,5": "not a number",
    b"x" * (MAX_LINE_BYTES + 1): "longer than",
    b"1.6,\xd9\xa1,2,3,4": "not a number",  # non-ASCII digits are not numbers
}


def test_every_bad_line_is_one_bad_input_record_naming_the_field():
    p = LineParser(SENSORS)
    p.parse_line(b"0,1,2,3,4")
    for line, phrase in BAD_LINES.items():
        kind, t, msg = one(p, line)
        assert kind == "bad" and phrase in msg, (line[:60], msg)
        assert len(msg) <= MAX_ERROR_CHARS
    # the line's own t when it can be read, NaN (never an index) otherwise
    assert one(p, b"0.4,1,2,3,720")[1] == 0.4
    assert one(p, b'{"t": 0.9, "theta1A": 1}')[1] == 0.9
    assert math.isnan(one(p, b"abc,1,2,3,4")[1])
    assert math.isnan(one(p, b"{not json")[1])
    assert math.isnan(one(p, b'{"theta1A": 1}')[1])
    # a JSON sample without t has an empty t, not an invented one
    kind, t, values = one(p, b'{"theta1A": 1, "theta1B": 2, "theta1C": 3, "theta3A": 4}')
    assert kind == "ok" and math.isnan(t) and values == [1, 2, 3, 4]


def test_header_fixes_the_field_count_and_may_reorder_or_omit_t():
    p = LineParser(SENSORS)
    assert p.parse_batch([b"", b"theta3A,t,theta1A,theta1B,theta1C\r"]).n == 0
    assert one(p, b"4,0.5,1,2,3") == ("ok", 0.5, [1, 2, 3, 4])
    assert one(p, b"4,0.5,1,2,3,")[0] == "bad"  # a trailing comma
    assert one(p, b"4,0.5,1,2,3,9")[0] == "bad"  # an extra field
    assert one(p, b"4,0.5,1,2")[0] == "bad"
    p = LineParser(SENSORS)
    p.parse_line(b"theta1A,theta1B,theta1C,theta3A")  # no t column: t is empty
    kind, t, values = one(p, b"1,2,3,4")
    assert kind == "ok" and math.isnan(t)
    p = LineParser(SENSORS)
    # a header without the sensors: the stream stops (its rows would be misread)
    with pytest.raises(HeaderError, match=r"--sensors: .*\(no column theta1C, theta3A\)"):
        one(p, b"t,theta1A,theta1B")
    # without a header the row is t and the sensors: one field short is bad input
    p = LineParser(SENSORS)
    assert one(p, b"1,2,3,4")[0] == "bad"


def test_lines_split_on_newline_only_with_flat_memory():
    s = LineSplitter(cap=10)
    assert s.feed(b"a\r\nb\x0bc\x1cd\n") == [b"a\r", b"b\x0bc\x1cd"]
    assert s.feed(b"0123456789ABCDEF") == []  # over the cap: kept as its head only
    assert len(s.pending) == 0 and len(s.overlong) == 11
    assert s.feed(b"more" * 100) == []
    assert s.feed(b"tail\nnext\n") == [b"0123456789\x00", b"next"]  # head + NUL: cap + 1
    assert s.feed(b"last") == [] and s.finish() == [b"last"]
    assert datagram_lines(b"1\r\n2\x0b3\x1c\n") == [b"1\r", b"2\x0b3\x1c"]
    assert datagram_lines(b"1\n\n2") == [b"1", b"", b"2"]


def test_chi2_quantile_matches_scipy():
    for dof in (1, 2, 3, 6):
        for p in (0.5, 0.95, 1 - 1e-4):
            assert chi2_quantile(p, dof) == pytest.approx(chi2.ppf(p, dof), rel=1e-10)


def _outputs(parser, solver, batches):
    """JSON lines (Python's formatting) and CSV (the compiled one) of every batch."""
    js, cs = RecordWriter("jsonl"), RecordWriter("csv")
    out, csv_text = [], b""
    for lines in batches:
        records, _ = process_lines(lines, parser, solver)
        out += [js.format(r) for r in records.records()]
        csv_text += cs.encode(records)
    return out, csv_text


def test_a_line_gives_the_same_record_alone_or_in_any_batch():
    """The fast batch path, the one-line path, the parallel kernel (batches >= 1024), the
    samples without a closed form, noise, glitches and bad lines: identical records."""
    design = spmkin.Design.preset("haptic")
    lines, _, _ = workspace_lines(1500, noise_deg=0.02)
    lines = list(lines)
    cells = lines[5].split(b",")
    cells[1] = repr(float(cells[1]) + 3.0).encode()  # theta1A off by 3 deg
    lines[5] = b",".join(cells)
    lines[700] = b"0.7,1,2,3,4,"
    lines[701] = b'{"t": 0.71, "theta1A": 1e999, "theta1B": 1, "theta1C": 2, "theta3A": 3}'
    lines.insert(0, b"t," + ",".join(SENSORS).encode())
    lines.insert(300, b"")

    def fresh():
        return LineParser(SENSORS), StreamSolver(design, SENSORS, math.radians(0.04))

    alone = _outputs(*fresh(), [[ln] for ln in lines])
    whole = _outputs(*fresh(), [lines])
    cuts = np.sort(np.random.default_rng(1).choice(len(lines), 12, replace=False))
    pieces = _outputs(*fresh(), [c.tolist() for c in np.split(np.array(lines, object), cuts)])
    assert len(alone[0]) == 1500
    assert alone == whole == pieces
    # the compiled CSV numbers are Python's %.16g, and the same records
    py = RecordWriter("csv")
    recs = [json.loads(x) for x in alone[0]]
    assert alone[1].decode().splitlines() == [
        py.format(Record(*[math.nan if r[k] is None else r[k] for k in FIELDS])) for r in recs]
    statuses = {r["status"] for r in recs}
    assert {"ok", "bad-input", "inconsistent"} <= statuses <= set(STATUSES)


def test_noise_free_samples_are_all_found_even_without_a_closed_form():
    """The batch used to give 'no starting point' for about 2 % of valid samples."""
    design = spmkin.Design.preset("haptic")
    solver = StreamSolver(design, SENSORS, math.radians(0.04))
    _, R, z = workspace_lines(4000)
    out = solver.solve(z)
    zr = solver.joints(z)
    no_cf = ~spmkin.forward_kinematics_redundant(design, zr[:, :3], "theta3A", zr[:, 3],
                                                 sigma=math.radians(0.04)).ok
    assert no_cf.sum() > 40  # the case is exercised
    assert set(out.status.tolist()) <= {0, 8}  # ok or near-singular
    err = spmkin.geodesic_angle(out.R, R)
    assert err.max() < 1e-9


def test_readings_go_through_the_designs_reading_model():
    base = spmkin.Design.preset("haptic")
    design = base.with_sensor_model(offsets={"theta1B": 0.3, "theta3A": -1.0},
                                    directions={"theta1C": -1})
    _, R, _ = workspace_lines(50)
    joints = spmkin.inverse_kinematics(design, R).joints
    z = np.column_stack([readings_from_joints(design, s, joints[:, spmkin.ALL_SENSORS.index(s)])
                         for s in SENSORS])
    out = StreamSolver(design, SENSORS, math.radians(0.04)).solve(np.degrees(z))
    assert spmkin.geodesic_angle(out.R, R).max() < 1e-9
    # the same readings read as joint angles (no model) do not explain the poses
    plain = StreamSolver(base, SENSORS, math.radians(0.04)).solve(np.degrees(z))
    assert not (np.nan_to_num(spmkin.geodesic_angle(plain.R, R), nan=1.0) < 1e-6).any()


def test_verdicts_glitch_inconsistent_unreachable_carry_the_right_fields():
    design = spmkin.Design.preset("haptic")
    _, _, z5 = workspace_lines(3, sensors=FIVE)
    z5[1, 1] += 5.0  # theta1B off by 5 deg
    far = np.array([[170.0, -170.0, 10.0, 0.0, 0.0]])
    out = StreamSolver(design, FIVE, math.radians(0.04)).solve(np.vstack([z5, far]))
    labels = [spmkin.Status(c).label for c in out.status.tolist()]
    assert set(labels) <= set(STATUSES)
    # no orientation for the last: the tracker's own verdict, not always "unreachable"
    assert labels[:3] == ["ok", "glitch", "ok"], out.error
    assert labels[3] in ("unreachable", "unobservable", "not-converged"), out.error
    assert "theta1B" in out.error[1]
    assert np.isnan(out.R[3]).all() and np.isnan(out.sigma[3]) and out.error[3]
    _, _, z4 = workspace_lines(2)
    z4[0, 1] += 5.0
    out = StreamSolver(design, SENSORS, math.radians(0.04)).solve(z4)
    assert out.status.tolist() == [9, 0] and "fifth sensor" in out.error[0]
    assert np.isfinite(out.sigma[0])  # the rejected fit is shown, flagged inconsistent


def test_compiled_csv_numbers_are_exactly_percent_16g_and_sigma_is_the_largest_eigenvalue():
    from spmkin.stream.solver import largest_sigma

    rng = np.random.default_rng(0)
    edges = 10.0 ** rng.integers(-7, 15, 3000)
    x = np.concatenate([
        rng.normal(size=30000) * 10.0 ** rng.integers(-9, 17, 30000),
        np.nextafter(edges, 0), np.nextafter(edges, 2 * edges), -edges,
        [0.0, -0.0, 999999999999999.9, 99.99999999999999, 1e-7, 0.00009999999999999999,
         0.30000000000000004, 1 / 3, np.nan, np.inf, -np.inf, 1e300, 5e-324]])
    x = x[: x.size // 9 * 9].reshape(-1, 9)
    batch = RecordBatch(x, np.zeros(len(x), np.int8), [""] * len(x))
    got = RecordWriter("csv").encode(batch).decode().splitlines()
    want = [",".join([t_text(row[0])] + [f"{v:.16g}" if np.isfinite(v) else "" for v in row[1:]])
            + ",ok," for row in x]
    assert got == want
    A = rng.normal(size=(2000, 3, 3))
    cov = A @ A.transpose(0, 2, 1) * 1e-6
    cov[0] = np.diag([1.0, 2.0, 3.0])
    cov[1] = np.nan
    ref = np.sqrt(np.linalg.eigvalsh(np.nan_to_num(cov))[:, -1])
    got = largest_sigma(cov)
    assert np.isnan(got[1]) and got[0] == pytest.approx(math.sqrt(3.0), rel=1e-15)
    np.testing.assert_allclose(got[2:], ref[2:], rtol=1e-12)


def test_an_overlong_line_of_blanks_then_a_sample_is_one_bad_record():
    # 1 MB of spaces then a valid sample: one bad-input record, so later records stay in step
    from spmkin.stream.sources import LineSplitter

    s = LineSplitter()
    lines = s.feed(b" " * 1_000_000 + b"0,1,2,3\n")
    lines += s.feed(b"1,1,2,3\n") + s.finish()
    p = LineParser(("theta1A", "theta1B", "theta1C"))
    batch = p.parse_batch(lines)
    assert batch.n == 2 and batch.rows.tolist() == [1]
    assert "longer than" in batch.bad[0][2]


def test_a_header_after_a_bad_first_line_is_still_the_header():
    p = LineParser(("theta1A", "theta1B", "theta1C"))
    batch = p.parse_batch([b"0,1,x", b"theta1C,t,theta1B,theta1A", b"0.5,1,20,30"])
    assert batch.n == 2 and batch.bad[0][0] == 0
    assert batch.t.tolist() == [1.0] and batch.values.tolist() == [[30.0, 20.0, 0.5]]
    # after a sample has been read, a header-like line is a bad record, not a new header
    q = LineParser(("theta1A", "theta1B", "theta1C"))
    b2 = q.parse_batch([b"0,1,2,3", b"theta1C,t,theta1B,theta1A", b"1,4,5,6"])
    assert b2.n == 3 and [r[0] for r in b2.bad] == [1] and b2.values[-1].tolist() == [4, 5, 6]


def test_compiled_reader_reads_long_decimals_as_float_does_bit_for_bit():
    # 16 to 18 significant digits (Python's 17-digit repr) are read in the kernel
    # (_compiled._long_quotient), not by float(); every double must be float()'s
    from decimal import Decimal

    from spmkin.stream import _compiled
    from spmkin.stream.csvio import parse_table

    rng = np.random.default_rng(11)
    x = rng.standard_normal(60_000) * 10.0 ** rng.integers(-6, 5, 60_000)
    cells = [repr(float(v)) for v in x]
    for nd in (16, 17, 18):  # random digit strings, the point anywhere
        digits = rng.integers(10 ** (nd - 1), 10 ** nd, 20_000, dtype=np.int64)
        points = rng.integers(1, nd, 20_000)
        cells += [f"-{str(d)[:p]}.{str(d)[p:]}" for d, p in zip(digits, points, strict=True)]
    for a in rng.uniform(0.5, 1e3, 5_000):  # within 1e-18 relative of a tie of two doubles
        b = np.nextafter(a, 2.0 * a)
        mid = (Decimal(float(a)) + Decimal(float(b))) / 2
        cells += [format(mid, ".17g"), format(mid, ".18g")]
    cells += ["9007199254740993.0", "0.9007199254740993", "1152921504606846975e-18",
              "4503599627370496.5", "4503599627370497.5", "36028797018963967.0"]
    body = "\n".join(cells).encode()
    n = len(cells)
    values = np.empty((n, 1))
    hard = np.zeros((n, 1), dtype=bool)
    got = _compiled.parse_table(np.frombuffer(body, np.uint8), 1, np.array([0]), -1,
                                np.zeros((1, 2), np.uint8), np.array([2]), 0, values,
                                np.zeros(n, np.int64), hard)
    assert got == n
    ref = np.array([float(c) for c in cells])
    kernel = ~hard[:, 0]
    assert kernel.mean() > 0.95  # the kernel decides nearly all of them itself
    assert np.array_equal(values[kernel, 0], ref[kernel])
    # and the table reader (kernel, then float() for the rest) gives float()'s for all
    assert np.array_equal(parse_table(body, 1, [0]).values[:, 0], ref)

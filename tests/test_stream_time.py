"""The stream's ``t``: every output format writes a text that reads back to exactly the float
parsed from the input (it used to be ``%.16g``, which loses the 17th digit)."""

import csv
import io
import json
import math

import numpy as np
import pytest

from spmkin.cli import main
from spmkin.stream.sinks import RecordBatch, RecordWriter, t_round_trips, t_text

# times that need 17 significant digits, times that do not, and the edges of the fast test
TIMES = [0.30000000000000004, 1765000000.1234567, 0.1, 100.0, 1 / 3, 2.5e-8, 123456.78901234567,
         9007199254740993.0, 1e22 + 2**21, 5e-324, 0.0, -0.30000000000000004]


def test_t_text_reads_back_exactly_and_the_vector_test_agrees_with_python():
    rng = np.random.default_rng(5)
    x = np.concatenate([TIMES, rng.normal(size=20000) * 10.0 ** rng.integers(-12, 25, 20000),
                        np.nextafter(10.0 ** np.arange(-8, 23), 0), [np.nan, np.inf]])
    for v in x.tolist():
        if math.isfinite(v):
            assert float(t_text(v)) == v, v
    want = [not math.isfinite(v) or float(f"{v:.16g}") == v for v in x.tolist()]
    assert t_round_trips(x).tolist() == want


@pytest.mark.parametrize("fmt", ["csv", "jsonl"])
@pytest.mark.parametrize("n", [len(TIMES), 2])  # the compiled rows, and Python's (< 4 rows)
@pytest.mark.parametrize("unwrap", [False, True])
def test_stream_echoes_t_exactly_in_every_format(tmp_path, capsys, fmt, n, unwrap):
    rows = [f"{t!r},10,20,30,5" for t in TIMES]
    rows[3] = "0.1,x,20,30,5"  # a bad-input line keeps its t too
    rows = rows[:n] if n > 2 else [rows[0], rows[1]]
    path = tmp_path / "in.csv"
    path.write_text("t,theta1A,theta1B,theta1C,theta3A\n" + "\n".join(rows) + "\n")
    args = ["stream", str(path), "--format", fmt, "--sensors", "theta1A,theta1B,theta1C,theta3A"]
    if unwrap:
        args += ["--unwrap"]
    assert main(args) == 0
    out = capsys.readouterr().out
    if fmt == "csv":
        got = [float(r["t"]) for r in csv.DictReader(io.StringIO(out))]
    else:
        got = [json.loads(line)["t"] for line in out.splitlines()]
    assert got == [float(r.split(",")[0]) for r in rows]


def test_compiled_batch_and_python_rows_agree_on_t():
    x = np.ones((len(TIMES), 9))
    x[:, 0] = TIMES
    batch = RecordBatch(x, np.zeros(len(x), np.int8), ["bad, quoted" if i % 3 else ""
                                                       for i in range(len(x))])
    w = RecordWriter("csv")
    fast = w.encode(batch).decode().splitlines()
    slow = [w.format(r) for r in batch.records()]
    assert fast == slow
    assert [float(line.split(",")[0]) for line in fast] == TIMES

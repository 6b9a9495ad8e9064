"""Every bad argument, path or file ends a command with one line on stderr, exit code 2.

The cases run as real processes. Starting ``python -m spmkin`` costs ~0.5 s of imports, so
most cases go through one driver process that imports spmkin once and then forks one child
per case: each child runs ``spmkin.cli.main`` exactly as ``python -m spmkin`` does (its own
stdout/stderr files, its own exit code, an uncaught exception printed as a traceback), and is
killed if it outlives the timeout (a hang fails the test). A few cases also run through
``python -m spmkin`` itself.
"""

import csv
import json
import math
import os
import subprocess
import sys

import pytest

import spmkin

MAGIC = math.degrees(math.acos(1 / math.sqrt(3)))
TIMEOUT = 60.0

DRIVER = r"""
import json, os, sys, time, traceback
from spmkin.cli import build_parser, main

build_parser()  # import the command modules once, before forking (no kernel runs here)
import spmkin.sweep.report  # noqa: F401,E402 - sweep-report's imports (pyarrow, matplotlib)

cases = json.load(sys.stdin)
results = []
for i, argv in enumerate(cases):
    out, err = f"case{i}.out", f"case{i}.err"
    pid = os.fork()
    if pid == 0:  # the child: what `python -m spmkin ARGV` does after its imports
        fd_in = os.open(os.devnull, os.O_RDONLY)
        os.dup2(fd_in, 0)
        os.dup2(os.open(out, os.O_WRONLY | os.O_CREAT | os.O_TRUNC), 1)
        os.dup2(os.open(err, os.O_WRONLY | os.O_CREAT | os.O_TRUNC), 2)
        sys.argv = ["spmkin", *argv]
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 1
        except BaseException:
            traceback.print_exc()
            code = 1
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    deadline = time.monotonic() + float(os.environ["SPMKIN_CASE_TIMEOUT"])
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            code = os.waitstatus_to_exitcode(status)
            break
        if time.monotonic() > deadline:
            os.kill(pid, 9)
            os.waitpid(pid, 0)
            code = "hang"
            break
        time.sleep(0.005)
    with open(out) as fo, open(err) as fe:
        results.append({"code": code, "stdout": fo.read(), "stderr": fe.read()})
json.dump(results, sys.stdout)
"""

# (command line, text the one-line message must contain: the argument, file or line)
CASES = [
    # ik / fk: input files, CSV rows, designs, outputs
    ("ik badutf8.csv -o out_utf8.csv", "badutf8.csv, line 4: not UTF-8"),
    ("ik nul.csv", "nul.csv, line 3: column psi"),
    ("ik semi.csv", "semi.csv, line 1: missing column(s)"),
    ("ik utf16.csv", "utf16.csv, line 1: not UTF-8"),
    ("ik underscore.csv", "underscore.csv, line 2: column psi is not a number"),
    ("ik empty.csv", "empty.csv: empty file"),
    ("ik poses.csv --design garbage.toml", "argument --design: garbage.toml: not valid TOML"),
    ("ik poses.csv --design notutf8.toml",
     "argument --design: design file 'notutf8.toml' is not UTF-8"),
    ("ik poses.csv --design partial.toml", "argument --design: partial.toml"),
    ("ik poses.csv --design ''", "argument --design"),
    ("ik poses.csv --design adir", "argument --design: 'adir' is a folder"),
    ("ik poses.csv --design missing.toml", "argument --design"),
    ("ik poses.csv --design nothing", "argument --design"),
    ("ik poses.csv --design", "argument --design"),
    ("ik poses.csv -o missing/out.csv", "argument -o/--output: folder 'missing'"),
    ("ik poses.csv -o adir", "argument -o/--output: 'adir' is a folder"),
    ("ik poses.csv -o afile/x.csv", "argument -o/--output"),
    ("ik poses.csv -o ''", "argument -o/--output"),
    ("ik poses.csv -o /dev/full", "cannot write /dev/full"),
    ("ik adir", "argument input: 'adir' is a folder"),
    ("ik ''", "argument input"),
    ("ik missing.csv", "argument input: file 'missing.csv' does not exist"),
    ("ik", "required: input"),
    ("fk adir", "argument input"),
    ("fk poses.csv", "poses.csv, line 1: missing column(s) theta1A"),
    ("fk badstatus.csv", "badstatus.csv, line 2: column status"),
    ("fk okempty.csv", "okempty.csv, line 2: column theta1B is empty"),
    ("fk joints.csv --sensor theta9Z", "argument --sensor"),
    ("fk joints.csv --sensor ''", "argument --sensor"),
    ("fk joints.csv --sensor theta3A", "joints.csv, line 1: missing column(s) theta3A"),
    # bench
    ("bench --batch 0", "argument --batch"),
    ("bench --batch -5", "argument --batch"),
    ("bench --batch 1e5", "argument --batch"),
    ("bench --batch 99999999999", "argument --batch"),
    ("bench --seed -1", "argument --seed"),
    ("bench --json missing/x.json", "argument --json"),
    ("bench --json adir", "argument --json"),
    # reproduce
    ("reproduce -n 0", "argument -n/--samples"),
    ("reproduce -n abc", "argument -n/--samples"),
    ("reproduce --quick -n -3", "argument -n/--samples"),
    ("reproduce --seed -1", "argument --seed"),
    ("reproduce --sigma-deg 0", "argument --sigma-deg"),
    ("reproduce --sigma-deg inf", "argument --sigma-deg"),
    ("reproduce --sigma-deg nan", "argument --sigma-deg"),
    ("reproduce --out afile", "argument --out: 'afile' exists and is not a folder"),
    ("reproduce --out afile/sub", "argument --out: cannot create folder"),
    ("reproduce --out ''", "argument --out"),
    ("reproduce --design ''", "argument --design"),
    # study
    ("study", "required: STUDY"),
    ("study bogus", "argument STUDY"),
    ("study accuracy -n 0", "argument -n/--samples"),
    ("study accuracy -n -1", "argument -n/--samples"),
    ("study accuracy --seed 1.5", "argument --seed"),
    ("study accuracy --sigma-deg -1", "argument --sigma-deg"),
    ("study accuracy --sensors ''", "argument --sensors"),
    ("study accuracy --sensors bogus", "argument --sensors: 'bogus'"),
    ("study accuracy --sensors theta1A", "argument --sensors: 'theta1A'"),
    ("study accuracy --sensors theta3A,theta3A", "argument --sensors"),
    ("study accuracy --out afile", "argument --out"),
    ("study trajectory -n 0", "argument -n/--samples"),
    ("study trajectory -n 99999999", "argument -n/--samples"),
    ("study maps --grid 0 0", "argument --grid"),
    ("study maps --grid -1 5", "argument --grid"),
    ("study maps --grid 1 1", "argument --grid"),
    ("study maps --grid 5", "argument --grid"),
    ("study maps --grid 99999 99999", "argument --grid"),
    ("study maps --phi-deg nan", "argument --phi-deg"),
    ("study maps --phi-deg inf", "argument --phi-deg"),
    # draw
    ("draw", "required: --euler, -o/--output"),
    ("draw --euler 135 54.7356 50 -o x.txt", "argument -o/--output: 'x.txt'"),
    ("draw --euler 135 54.7356 50 -o x", "argument -o/--output"),
    ("draw --euler 135 54.7356 50 -o adir", "argument -o/--output"),
    ("draw --euler 135 54.7356 50 -o missing/x.png", "argument -o/--output"),
    ("draw --euler 1 2 nan -o x.png", "argument --euler"),
    ("draw --euler 1 2 inf -o x.png", "argument --euler"),
    ("draw --euler a b c -o x.png", "argument --euler"),
    ("draw --euler 1 2 -o x.png", "argument --euler"),
    # sweep
    ("sweep", "required: --out"),
    ("sweep --out s", "--alpha1 is needed"),
    ("sweep --out s --alpha1 50 --alpha2 105 --phi 60:40", "argument --phi"),
    ("sweep --out s --alpha1 50 --alpha2 105 --phi 40:nan", "argument --phi"),
    ("sweep --out s --alpha1 50 --alpha2 105 --phi 1:2:3", "argument --phi"),
    ("sweep --out s --alpha1 50 --alpha2 105 --phi ''", "argument --phi"),
    ("sweep --out s --alpha1 50 --alpha2 105 --working-mode abc", "argument --working-mode"),
    ("sweep --out s --alpha1 50 --alpha2 105 --working-mode +-", "argument --working-mode"),
    ("sweep --out s --alpha1 50 --alpha2 105 --working-mode=+++,", "argument --working-mode"),
    ("sweep --out s --alpha1 50 --alpha2 105 --working-mode=1,2,1", "argument --working-mode"),
    ("sweep --out s --alpha1 50 --alpha2 105 --samples 0", "argument --samples"),
    ("sweep --out s --alpha1 50 --alpha2 105 --samples -3", "argument --samples"),
    ("sweep --out s --alpha1 50 --alpha2 105 --draws 0", "argument --draws"),
    ("sweep --out s --alpha1 50 --alpha2 105 --chunk 0", "argument --chunk"),
    ("sweep --out s --alpha1 50 --alpha2 105 --workers -1", "argument --workers"),
    ("sweep --out s --alpha1 50 --alpha2 105 --workers 100000", "argument --workers"),
    ("sweep --out s --alpha1 50 --alpha2 105 --seed -2", "argument --seed"),
    ("sweep --out s --alpha1 50 --alpha2 105 --sigma-deg nan", "argument --sigma-deg"),
    ("sweep --out s --alpha1 50 --alpha2 105 --sigma-deg 0", "argument --sigma-deg"),
    ("sweep --out s --alpha1 nan --alpha2 105", "argument --alpha1"),
    ("sweep --out s --alpha1 '' --alpha2 105", "argument --alpha1"),
    ("sweep --out s --alpha1 30:inf:5 --alpha2 105", "argument --alpha1"),
    ("sweep --out s --alpha1 30:90:0 --alpha2 105", "argument --alpha1"),
    ("sweep --out s --alpha1 90:30:5 --alpha2 105", "argument --alpha1"),
    ("sweep --out s --alpha1 0:90:5 --alpha2 105", "argument --alpha1: 0 deg is outside"),
    ("sweep --out s --alpha1 50 --alpha2 0.5:179.5:0.001", "argument --alpha2"),
    ("sweep --out s --alpha1 50 --alpha2 105 --beta 180", "argument --beta"),
    ("sweep --out s --alpha1 50 --alpha2 105 --eta0 inf", "argument --eta0"),
    ("sweep --out s --alpha1 50 --alpha2 105 --gamma nan", "argument --gamma"),
    ("sweep --out s --alpha1 1:179:0.01 --alpha2 1:179:0.01", "the grid has 316875601 designs"),
    ("sweep --out s --alpha1 50 --alpha2 105 --workspace cone:abc", "argument --workspace"),
    ("sweep --out s --alpha1 50 --alpha2 105 --workspace cone:-5", "argument --workspace"),
    ("sweep --out s --alpha1 50 --alpha2 105 --workspace sphere:20", "argument --workspace"),
    ("sweep --out s --alpha1 50 --alpha2 105 --sensors ''", "argument --sensors"),
    ("sweep --out s --alpha1 50 --alpha2 105 --sensors theta1A", "argument --sensors"),
    ("sweep --out s --alpha1 50 --alpha2 105 --scheduler nowhere", "argument --scheduler"),
    ("sweep --out afile --alpha1 50 --alpha2 105", "argument --out"),
    ("sweep --out afile/x --alpha1 50 --alpha2 105", "argument --out"),
    ("sweep --out '' --alpha1 50 --alpha2 105", "argument --out"),
    ("sweep --design '' --out s", "argument --design"),
    ("sweep --design garbage.toml --out s", "argument --design"),
    # sweep-report, and the top level
    ("sweep-report", "required: sweep_dir"),
    ("sweep-report missing", "argument sweep_dir"),
    ("sweep-report afile", "argument sweep_dir"),
    ("sweep-report adir", "no sweep results under adir"),
    ("", "required: COMMAND"),
    ("bogus", "argument COMMAND"),
]


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli_errors")
    files = {
        "poses.csv": f"psi,theta,phi\n135,{MAGIC},30\n150,45,60\n180,143,0\n".encode(),
        "badutf8.csv": b"psi,theta,phi\n135,54.7356,30\n150,45,60\n\xff\xfe,1,2\n120,65,40\n",
        "nul.csv": b"psi,theta,phi\n135,54.7356,30\n1\x00,2,3\n",
        "semi.csv": b"psi;theta;phi\n135;54;30\n",
        "utf16.csv": "psi,theta,phi\n".encode("utf-16"),
        "underscore.csv": b"psi,theta,phi\n1_0,2,3\n",
        "empty.csv": b"",
        "joints.csv": b"theta1A,theta1B,theta1C\n10,20,30\n",
        "badstatus.csv": b"theta1A,theta1B,theta1C,status\n10,20,30,okay\n",
        "okempty.csv": b"theta1A,theta1B,theta1C,status\n10,,30,ok\n",
        "garbage.toml": b"this is = = not toml [[[\n",
        "partial.toml": b"alpha1_deg = 50\n",
        "notutf8.toml": b"\xff\xfe\x00",
        "afile": b"x",
    }
    for name, data in files.items():
        (d / name).write_bytes(data)
    (d / "adir").mkdir()
    return d


def _env() -> dict:
    """The environment of the cases: this very spmkin first on the path (the cases run in
    another folder, where a relative PYTHONPATH would not find it)."""
    env = dict(os.environ, SPMKIN_CASE_TIMEOUT=str(TIMEOUT))
    env.pop("SPMKIN_TRACEBACK", None)
    here = os.path.dirname(os.path.dirname(os.path.abspath(spmkin.__file__)))
    env["PYTHONPATH"] = os.pathsep.join([here] + [os.path.abspath(p) for p in
                                                  env.get("PYTHONPATH", "").split(os.pathsep)
                                                  if p])
    return env


def _split(cmd: str) -> list[str]:
    import shlex

    return shlex.split(cmd)


@pytest.fixture(scope="module")
def results(workdir):
    """Run every case once (one driver process, one forked child per case)."""
    proc = subprocess.run([sys.executable, "-c", DRIVER], cwd=workdir, env=_env(),
                          input=json.dumps([_split(c) for c, _ in CASES]), text=True,
                          capture_output=True, timeout=TIMEOUT * 4, check=False)
    assert proc.returncode == 0, proc.stderr
    return dict(zip([c for c, _ in CASES], json.loads(proc.stdout), strict=True))


@pytest.mark.parametrize(("cmd", "needle"), CASES, ids=[c or "<none>" for c, _ in CASES])
def test_bad_input_is_one_line_and_exit_2(results, cmd, needle):
    r = results[cmd]
    err = r["stderr"]
    assert r["code"] == 2, (r["code"], err)
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert needle in lines[0], lines[0]
    assert lines[0].startswith("spmkin"), lines[0]


def test_rows_before_a_bad_row_are_written(results, workdir):
    with open(workdir / "out_utf8.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert "2 row(s) before it were processed and written" in results[
        "ik badutf8.csv -o out_utf8.csv"]["stderr"]


def _spmkin(args, workdir, stdin=b""):
    return subprocess.run([sys.executable, "-m", "spmkin", *args], cwd=workdir, input=stdin,
                          env=_env(), capture_output=True, timeout=TIMEOUT, check=False)


def test_real_processes(workdir):
    """Through ``python -m spmkin`` itself: bad UTF-8 on stdin keeps the rows before it;
    ``--workers -1`` fails at once (it used to hang); ``--version``."""
    proc = _spmkin(["ik", "-"], workdir, (workdir / "badutf8.csv").read_bytes())
    err = proc.stderr.decode()
    assert proc.returncode == 2 and "Traceback" not in err
    assert err.strip() == ("spmkin ik: error: <stdin>, line 4: not UTF-8 text (byte 0xff at "
                           "column 1) (2 row(s) before it were processed and written)")
    assert len(proc.stdout.decode().splitlines()) == 3  # the header and two rows
    proc = _spmkin(["sweep", "--alpha1", "50", "--alpha2", "105", "--workers", "-1", "--out",
                    "s"], workdir)
    assert proc.returncode == 2 and b"argument --workers" in proc.stderr
    assert not (workdir / "s").exists()
    proc = _spmkin(["--version"], workdir)
    assert proc.returncode == 0 and proc.stdout.decode().strip() == (
        f"spmkin {spmkin.__version__}")

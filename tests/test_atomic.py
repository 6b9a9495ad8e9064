"""Atomic output: an interrupted or failed writer never damages an earlier file, at the
library level and through the command line (SIGTERM and SIGINT in a real subprocess)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from spmkin.atomic import atomic_output, atomic_write_text


def test_success_replaces_and_failure_keeps(tmp_path):
    path = tmp_path / "out.txt"
    atomic_write_text(path, "old")
    with pytest.raises(RuntimeError), atomic_output(path) as fh:
        fh.write("new but broken")
        raise RuntimeError("boom")
    assert path.read_text() == "old"
    assert sorted(os.listdir(tmp_path)) == ["out.txt"]  # no temporary left behind
    with atomic_output(path) as fh:
        fh.write("new")
    assert path.read_text() == "new"


def test_permissions_are_those_of_an_ordinary_file(tmp_path):
    mask = os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "a", "x")
    finally:
        os.umask(mask)
    assert (tmp_path / "a").stat().st_mode & 0o777 == 0o644


def test_devices_are_written_not_replaced(tmp_path):
    with atomic_output("/dev/null") as fh:
        fh.write("discarded")
    assert not os.path.isfile("/dev/null")  # still the device, not a regular file
    with pytest.raises(OSError), atomic_output("/dev/full") as fh:
        fh.write("x" * 100_000)
        fh.flush()
    assert not os.path.isfile("/dev/full")


def test_a_symlink_is_followed(tmp_path):
    real = tmp_path / "real.csv"
    real.write_text("old")
    link = tmp_path / "link.csv"
    link.symlink_to(real)
    atomic_write_text(link, "new")
    assert link.is_symlink() and real.read_text() == "new"


def test_unwritable_folder_is_an_oserror(tmp_path):
    with pytest.raises(OSError), atomic_output(tmp_path / "missing" / "x.csv") as fh:
        fh.write("x")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_killed_ik_keeps_the_previous_output(tmp_path, sig):
    # a large input, so that the command is still running when the signal arrives
    poses = tmp_path / "poses.csv"
    with open(poses, "w") as fh:
        fh.write("psi,theta,phi\n")
        fh.writelines(f"{i % 360},{30 + i % 20},{i % 90}\n" for i in range(60_000))
    out = tmp_path / "joints.csv"
    out.write_text("previous output\n")
    proc = subprocess.Popen([sys.executable, "-m", "spmkin", "ik", str(poses), "-o", str(out)],
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    # signal it while it writes: its temporary sibling exists
    while not any(p.name.endswith(".part") for p in tmp_path.iterdir()):
        if proc.poll() is not None or time.monotonic() > deadline:
            break
        time.sleep(0.005)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    if proc.returncode == 0:  # finished before the signal: nothing to check on this machine
        pytest.skip("ik finished before the signal")
    assert proc.returncode == (130 if sig == signal.SIGINT else 128 + signal.SIGTERM)
    assert out.read_text() == "previous output\n"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
    assert len(err.strip().splitlines()) == 1 and "earlier files are as they were" in err


def test_a_missing_optional_package_is_one_line_naming_its_extra(tmp_path):
    # matplotlib made unimportable in a child: `spmkin draw` names the extra, exit code 2
    code = ("import sys; sys.modules['matplotlib'] = None; from spmkin.cli import main; "
            "sys.exit(main(['draw', '--euler', '135', '54.7', '30', '-o', "
            f"{str(tmp_path / 'm.png')!r}]))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "spmkin[plot]" in lines[0] and "matplotlib" in lines[0]

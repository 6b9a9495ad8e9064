"""The compile notice and the warm-up: a cold cache says once that it compiles, a warm one
says nothing; ``spmkin warmup`` fills the cache in worker processes."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from spmkin._kernels.jit import NOTICE
from spmkin.cli import main

CODE = ("import numpy as np; from spmkin.rotations import euler_quaternion_fast as f; "
        "f(np.eye(3)[None]); f(np.eye(3)[None] * 1.0)")


def _run(cache, notice=True):
    env = {k: v for k, v in os.environ.items() if k != "SPMKIN_COMPILE_NOTICE"}
    env["NUMBA_CACHE_DIR"] = str(cache)
    if not notice:
        env["SPMKIN_COMPILE_NOTICE"] = "0"
    return subprocess.run([sys.executable, "-c", CODE], env=env, capture_output=True,
                          text=True, timeout=300, check=True).stderr


def test_a_cold_cache_says_once_that_it_compiles_a_warm_one_nothing(tmp_path):
    assert _run(tmp_path).splitlines() == [NOTICE]
    assert _run(tmp_path) == ""  # now loaded from the cache
    assert _run(tmp_path / "other", notice=False) == ""  # switched off


def test_warmup_command_compiles_a_group(capsys):
    assert main(["warmup", "--jobs", "1", "--group", "inverse"]) == 0
    out = capsys.readouterr().out
    assert "inverse" in out and "done in" in out


def test_warmup_refuses_an_unknown_group():
    from spmkin.errors import InputError
    from spmkin.warmup import run_group

    with pytest.raises(InputError, match="Expected a warm-up group"):
        run_group("everything")

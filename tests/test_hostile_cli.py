"""Regression tests for the hostile review's findings on the command line, the stream and
calibration (/work/wt/findings.md: 2c, 3, 4, 7, 8)."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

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

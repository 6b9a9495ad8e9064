"""Regression tests for the hostile review's findings on the core modules (findings 4-8)."""

from __future__ import annotations

import time

import numpy as np
import pytest

import spmkin
from spmkin import errors
from spmkin.errors import DesignError, InputError, NotARotationError

HAPTIC = spmkin.Design.preset("haptic")


# --- finding 4: reason is built once per result -------------------------------------------

def _count_reasons(monkeypatch, module):
    calls = []

    def counting(failed, describe):
        calls.append(1)
        return errors.reasons_where(failed, describe)

    monkeypatch.setattr(module, "reasons_where", counting)
    return calls


def test_ik_reason_built_once(monkeypatch):
    import spmkin.inverse as inv
    calls = _count_reasons(monkeypatch, inv)
    sol = spmkin.inverse_kinematics(HAPTIC, np.stack([np.eye(3)] * 5))
    assert [sol.reason[k] for k in range(5)] == [sol.reason[0]] * 5
    assert len(calls) == 1


def test_fk_and_nearest_reason_built_once(monkeypatch):
    import spmkin.forward as fwd
    calls = _count_reasons(monkeypatch, fwd)
    fk = spmkin.forward_kinematics(HAPTIC, np.zeros((4, 3)))
    _ = [fk.reason[k] for k in range(4)]
    near = fk.nearest(np.eye(3))
    _ = [near.reason[k] for k in range(4)]
    assert len(calls) == 2


def test_jacobian_reason_built_once(monkeypatch):
    import spmkin.jacobians as jac
    calls = _count_reasons(monkeypatch, jac)
    res = jac.velocity_analysis(HAPTIC, np.stack([np.eye(3)] * 4))
    _ = [res.reason[k] for k in range(4)]
    assert len(calls) == 1


def test_track_reason_built_once(monkeypatch):
    import spmkin.fusion.tracker as tr
    calls = _count_reasons(monkeypatch, tr)
    S = ("theta1A", "theta1B", "theta1C", "theta3A")
    joints = spmkin.inverse_kinematics(HAPTIC, HAPTIC.central_rotation(
        np.radians([30.0, 33.0, 36.0]))).joints
    z = {s: joints[:, spmkin.ALL_SENSORS.index(s)].copy() for s in S}
    z["theta3A"][1] += 0.05
    res = tr.Tracker(HAPTIC, S, np.radians(0.04)).run(z)
    _ = [res.reason[k] for k in range(3)]
    assert len(calls) == 1


def test_ik_reason_loop_is_linear():
    sol = spmkin.inverse_kinematics(HAPTIC, np.stack([np.eye(3)] * 20000))
    t0 = time.perf_counter()
    out = [sol.reason[k] for k in range(20000)]
    assert time.perf_counter() - t0 < 20.0  # quadratic: hours; linear: well under a second
    assert out[-1].startswith("unreachable")

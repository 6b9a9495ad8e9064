"""The long campaign of the MuJoCo check (``python -m pytest -m slow tests/test_export_slow.py
-s``): many random designs (general, coaxial, perturbed) and poses; prints the agreement
figures."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import spmkin
from conftest import DEG, general_designs, reachable_pose
from spmkin.export import (
    compile_mjcf,
    joints_from_qpos,
    load_urdf,
    qpos_from_joints,
    to_mjcf,
    to_urdf,
    urdf_forward,
)

mujoco = pytest.importorskip("mujoco")
pytest.importorskip("yourdfpy")
STATS = {"designs": 0, "poses": 0, "joint": 0.0, "orientation": 0.0, "violation": 0.0,
         "urdf": 0.0, "skipped_near_singular": 0}
PASSIVE_QPOS = [1, 2, 4, 5, 7, 8]


def _settle(model, data, theta1, start):
    mujoco.mj_resetData(model, data)
    data.qpos[:] = start
    data.ctrl[:] = theta1
    for _ in range(160):
        mujoco.mj_step(model, data, nstep=250)
        if np.abs(data.qvel).max() < 1e-9:
            return


@st.composite
def closing_designs(draw):
    """general_designs, skipping the (coaxial) draws that Design refuses as never closing."""
    try:
        return draw(general_designs())
    except spmkin.DesignError:
        assume(False)


@pytest.mark.slow
@settings(max_examples=100)
@given(closing_designs())
def test_campaign_mujoco_and_urdf_agree_with_spmkin(design):
    rng = np.random.default_rng(7)
    model = compile_mjcf(to_mjcf(design, gravity=(0, 0, 0)))
    data = mujoco.MjData(model)
    robot = load_urdf(to_urdf(design))
    counted = False
    for _ in range(4):
        R = reachable_pose(design, rng)
        if R is None:
            return
        if float(spmkin.parallel_dexterity(design, R)) < 0.05:
            STATS["skipped_near_singular"] += 1
            continue
        ik = spmkin.inverse_kinematics(design, R)
        q = qpos_from_joints(ik.joints)
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        viol = float(np.abs(data.efc_pos[:data.ne]).max())
        start = q.copy()
        start[PASSIVE_QPOS] += rng.normal(scale=1 * DEG, size=6)
        _settle(model, data, ik.theta1, start)
        dj = float(np.abs(spmkin.wrap_angle(joints_from_qpos(data.qpos) - ik.joints)).max())
        Rm = data.xmat[model.body("platform").id].reshape(3, 3)
        do = float(spmkin.geodesic_angle(Rm, R))
        du = max(float(spmkin.geodesic_angle(urdf_forward(robot, ik.joints, f), R))
                 for f in ("platform", "closing_B_2", "closing_C_2"))
        assert viol < 1e-9 and dj < 1e-6 and do < 1e-6 and du < 1e-9
        STATS["poses"] += 1
        STATS["violation"] = max(STATS["violation"], viol)
        STATS["joint"] = max(STATS["joint"], dj)
        STATS["orientation"] = max(STATS["orientation"], do)
        STATS["urdf"] = max(STATS["urdf"], du)
        counted = True
    STATS["designs"] += counted


@pytest.mark.slow
def test_campaign_figures():
    print(f"\nMuJoCo/URDF campaign: {STATS}")
    assert STATS["poses"] > 0

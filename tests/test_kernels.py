"""The kernel layer: the packed layout, the jit policy, the one dispatch switch; and the
rotation vectors that used to give NaN."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numba.core.registry import CPUDispatcher

import spmkin
from spmkin import _kernels
from spmkin._kernels import jit, params
from spmkin.rotations import rotation_from_rotvec, sample_rotations

KERNEL_MODULES = sorted(p.stem for p in Path(_kernels.__file__).parent.glob("*.py")
                        if p.stem != "__init__")


def _dispatchers():
    import importlib

    for name in KERNEL_MODULES:
        mod = importlib.import_module(f"spmkin._kernels.{name}")
        for attr, value in vars(mod).items():
            if isinstance(value, CPUDispatcher) and value.__module__ == mod.__name__:
                yield f"{name}.{attr}", value


@pytest.mark.parametrize("preset", spmkin.PRESETS)
def test_the_packed_layout_is_the_designs(preset):
    kp = spmkin.Design.preset(preset).kernel_params
    assert kp.packed.shape == (params.PACKED_SIZE,)
    np.testing.assert_array_equal(params.pack(*kp[:8]), kp.packed)
    for (name, shape), view, named in zip(params.LAYOUT, params.unpack(kp.packed), kp[:8],
                                          strict=True):
        assert view.shape == shape, name
        np.testing.assert_array_equal(view, named)


def test_pack_refuses_a_wrong_block():
    blocks = [np.zeros(shape) for _name, shape in params.LAYOUT]
    blocks[4] = np.zeros((3, 3))
    with pytest.raises(ValueError, match="link of shape"):
        params.pack(*blocks)


def test_every_kernel_follows_the_policy():
    found = dict(_dispatchers())
    assert len(found) > 40
    for name, d in found.items():
        assert type(d._cache).__name__ == "FunctionCache", name  # cache=True
        assert d.targetoptions.get("error_model") == "numpy", name
    for name, d in found.items():
        assert isinstance(d, jit.Kernel), name  # one specialisation per argument types
    # a batch loop compiles once, for its serial and its parallel twin, and releases the GIL
    assert found["inverse.ik_chunk"].targetoptions.get("nogil") is True
    assert "inverse.ik_serial" not in found and "inverse.ik_parallel" not in found


def test_a_constant_argument_does_not_respecialise_a_kernel():
    # numba types a constant argument as a literal: without jit.Kernel, the two calls below
    # compiled the callee twice (for Literal[int](0) and for int64), and everything it calls
    # with it (ik_sample was compiled once per caller passing a constant)
    from spmkin._kernels.closure import leading_frame

    kp = spmkin.Design.preset("haptic").kernel_params

    @jit.kernel
    def twice(u, m, um, link, lead, frame):
        leading_frame(u, m, um, link, 0, (0.1, 0.2, 0.3), frame)
        leading_frame(u, m, um, link, lead, (0.1, 0.2, 0.3), frame)

    frame = np.empty((3, 3))
    twice(kp.u, kp.m, kp.um, kp.link, 1, frame)
    assert not any("Literal" in str(sig) for sig in leading_frame.signatures)


def test_run_parallel_covers_the_batch_once_and_sums_the_returns(monkeypatch):
    monkeypatch.setattr(jit, "MIN_CHUNK", 3)
    monkeypatch.setattr(jit, "THREADS", 3)
    seen = []
    assert jit.run_parallel(lambda lo, hi: seen.append((lo, hi)) or hi - lo, 100, ()) == 100
    assert len(seen) == 12 and sorted(seen)[0][0] == 0 and sorted(seen)[-1][1] == 100
    assert all(a[1] == b[0] for a, b in zip(sorted(seen), sorted(seen)[1:], strict=False))
    assert jit.run_parallel(lambda lo, hi: None, 100, ()) is None  # a chunk returning nothing
    assert jit.run_parallel(lambda lo, hi: hi - lo, 2, ()) == 2  # too small to split


def test_dispatch_uses_the_one_threshold(monkeypatch):
    t = jit.PARALLEL_THRESHOLD
    assert jit.dispatch(t - 1, "s", "p") == "s"
    assert jit.dispatch(t, "s", "p") == "p"
    monkeypatch.setattr(jit, "PARALLEL_THRESHOLD", 10)
    assert jit.dispatch(10, "s", "p") == "p"


def test_the_serial_and_parallel_twins_agree(monkeypatch):
    d = spmkin.Design.preset("haptic")
    R = d.central_rotation(np.linspace(-3.0, 3.0, 60))
    R = R[spmkin.inverse_kinematics(d, R).ok]
    assert len(R) > 10
    t1 = spmkin.inverse_kinematics(d, R).theta1
    results = []
    # ranges of a sample or two on four threads: the parallel twins really split the batch
    monkeypatch.setattr(jit, "MIN_CHUNK", 1)
    monkeypatch.setattr(jit, "MIN_CHUNK_HEAVY", 1)
    monkeypatch.setattr(jit, "THREADS", 4)
    for threshold in (10**9, 0):
        monkeypatch.setattr(jit, "PARALLEL_THRESHOLD", threshold)
        ik = spmkin.inverse_kinematics(d, R)
        fk = spmkin.forward_kinematics(d, t1)
        red = spmkin.forward_kinematics_redundant(d, t1, "theta3A", ik.theta3[..., 0])
        est = spmkin.estimate(d, dict(zip(spmkin.ALL_SENSORS, ik.joints.T, strict=True)),
                              sigma=1e-3)
        results.append((ik.joints, fk.R, red.R, est.R))
    for a, b in zip(*results, strict=True):
        np.testing.assert_array_equal(a, b)


def test_importing_spmkin_compiles_nothing():
    code = ("import spmkin, importlib, pathlib\n"
            "from numba.core.registry import CPUDispatcher\n"
            "from spmkin import _kernels\n"
            "n = 0\n"
            "for p in pathlib.Path(_kernels.__file__).parent.glob('*.py'):\n"
            "    m = importlib.import_module('spmkin._kernels.' + p.stem) if p.stem != "
            "'__init__' else _kernels\n"
            "    for v in vars(m).values():\n"
            "        if isinstance(v, CPUDispatcher):\n"
            "            n += len(v.signatures)\n"
            "print(n)\n")
    src = str(Path(spmkin.__file__).parent.parent)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={"PYTHONPATH": src, "PATH": "/usr/bin:/bin"}, check=True)
    assert out.stdout.strip() == "0"


# --------------------------------------------------------------------- rotation vectors
def _is_rotation(R):
    return (np.all(np.isfinite(R)) and np.allclose(R @ np.swapaxes(R, -1, -2), np.eye(3),
                                                     atol=1e-12)
            and np.allclose(np.linalg.det(R), 1.0, atol=1e-12))


def _rx(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


@pytest.mark.parametrize("v", [[1e300, 0, 0], [1e200, 1e200, 0], [-1e308, 1e308, 1e308],
                               [1.7976931348623157e308] * 3, [1e154, 0, 0], [1e16, 0, 0],
                               [1e-300, 0, 0], [5e-324, 0, 0], [1e-160, 1e-160, 0],
                               [2.2e-308, -1e-310, 0], [0.0, 0.0, 0.0]])
def test_any_finite_rotvec_gives_a_rotation(v):
    assert _is_rotation(rotation_from_rotvec(v))


@pytest.mark.parametrize("angle", [1e300, 1e200, 1e155, 1e151, -1e250])
def test_a_huge_rotvec_turns_by_its_angle_modulo_2pi(angle):
    # exact argument reduction: the rotation of the double angle itself
    expected = _rx(math.atan2(math.sin(angle), math.cos(angle)))
    np.testing.assert_allclose(rotation_from_rotvec([angle, 0.0, 0.0]), expected, atol=1e-12)


def test_rotvec_below_the_rescale_is_unchanged_and_batches_mix():
    v = np.array([[0.3, -0.2, 0.1], [1e300, 0.0, 0.0], [0.0, 1e-320, 0.0], [1e10, 0.0, 0.0]])
    R = rotation_from_rotvec(v)
    assert _is_rotation(R)
    from scipy.spatial.transform import Rotation

    np.testing.assert_array_equal(R[0], Rotation.from_rotvec(v[0]).as_matrix())
    np.testing.assert_array_equal(R[3], Rotation.from_rotvec(v[3]).as_matrix())
    np.testing.assert_allclose(R[2], np.eye(3), atol=1e-300)
    assert v[1, 0] == 1e300  # the input is not modified


def test_tiny_rotvec_is_the_identity_to_first_order():
    R = rotation_from_rotvec([0.0, 0.0, 1e-200])
    assert R[1, 0] == pytest.approx(1e-200, rel=1e-12)
    assert R[0, 0] == 1.0


def test_rotation_from_euler_of_huge_angles_is_a_rotation():
    assert _is_rotation(spmkin.rotation_from_euler(1e300, -1.7e308, 5e-324))


def test_sample_rotations_is_fixed_and_read_only():
    R = sample_rotations()
    assert R is sample_rotations() and R.shape == (4096, 3, 3) and not R.flags.writeable
    assert _is_rotation(R)
    q = np.random.default_rng(0).normal(size=4)
    q /= np.linalg.norm(q)
    from scipy.spatial.transform import Rotation

    expected = Rotation.from_quat(q, scalar_first=True).as_matrix()
    np.testing.assert_allclose(R[0], expected, atol=1e-15)


# --------------------------------------------------------------------- vectorised kernels
def test_atan2_poly_is_within_one_ulp_of_pi_of_math_atan2():
    from numba import njit

    from spmkin._kernels.vec3 import atan2_poly

    @njit(error_model="numpy")
    def both(y, x, a, b):
        for i in range(y.size):
            a[i] = atan2_poly(y[i], x[i])
            b[i] = math.atan2(y[i], x[i])

    rng = np.random.default_rng(3)
    n = 400_000
    ang = np.linspace(-math.pi, math.pi, n)
    mag = 10.0 ** rng.uniform(-300, 300, (2, n)) * rng.choice([-1.0, 1.0], (2, n))
    cases = [(np.sin(ang), np.cos(ang)), (mag[0], mag[1]),
             (np.array([0.0, -0.0, 1.0, -1.0, 0.0, -0.0, 1.0, 1.0]),
              np.array([1.0, 1.0, 0.0, 0.0, -1.0, -1.0, 1.0, -1.0]))]
    for y, x in cases:
        a, b = np.empty(y.size), np.empty(y.size)
        both(y, x, a, b)
        assert np.max(np.abs(a - b)) <= np.spacing(math.pi)
        assert np.array_equal(np.signbit(a), np.signbit(b))  # atan2(-0.0, 1) is -0.0
    # at a few 1e-17 from the axes (a central pose's exact quarter or half turn) the same
    # double as math's, so that a half turn is not read as more than half a turn
    tiny = np.array([1e-17, -1e-17, 6e-17, -6e-17, 1e-30, 0.0])
    ones = np.ones(tiny.size)
    for y, x in ((ones, tiny), (-ones, tiny), (tiny, ones), (tiny, -ones),
                 (np.array([1.0, -1.0, 1.0, -1.0]), np.array([1.0, 1.0, -1.0, -1.0]))):
        a, b = np.empty(y.size), np.empty(y.size)
        both(y, x, a, b)
        assert np.array_equal(a, b), (y, x, a - b)


def test_the_ik_block_kernel_agrees_with_the_per_sample_kernel():
    # every status of the vectorised block pass (ik_chunk) against ik_sample, sample by sample,
    # on a batch that is not a multiple of the block and mixes all the cases
    from spmkin._kernels.inverse import BLOCK, ik_sample, ik_serial
    from spmkin.rotations import ROTATION_TOLERANCE

    d = spmkin.Design.preset("haptic")
    kp = d.kernel_params
    rng = np.random.default_rng(4)
    R = rotation_from_rotvec(rng.normal(scale=2.0, size=(3 * BLOCK + 5, 3)))
    R[3] *= 1.01  # not a rotation
    R[4] = np.diag([1.0, 1.0, -1.0])
    R[5, 0, 0] = np.nan
    R[6] = d.central_rotation(0.3)
    u, vp = kp.u[0], kp.v_platform[0]  # leg A's platform axis along its base axis
    k = np.cross(vp, u)
    R[7] = rotation_from_rotvec(k / np.linalg.norm(k) * math.acos(float(np.clip(vp @ u, -1, 1))))
    wm = np.ascontiguousarray(spmkin.all_working_modes()[rng.integers(0, 8, len(R))])
    n = len(R)
    out = [np.empty((n, 3)) for _ in range(3)] + [np.empty(n, np.int8), np.empty(n, np.int8),
                                                  np.empty(n)]
    bad = ik_serial(kp.packed, R, wm, *out, ROTATION_TOLERANCE)
    ref = [np.empty((n, 3)) for _ in range(3)]
    codes = []
    for i in range(n):
        codes.append(ik_sample(R, i, kp.u, kp.m, kp.um, kp.v_platform, kp.link, wm, *ref,
                               ROTATION_TOLERANCE, False))
    status, worst, reach = (np.array(c) for c in zip(*codes, strict=True))
    assert bad == np.sum(status == 7) == 3
    assert {0, 1, 6, 7} <= set(status.tolist())  # ok, unreachable, degenerate, bad input
    np.testing.assert_array_equal(out[3], status)
    np.testing.assert_array_equal(out[4], worst)
    np.testing.assert_array_equal(out[5], reach)
    np.testing.assert_array_equal(out[1], ref[1])  # cos and sin of theta1: to the bit
    np.testing.assert_array_equal(out[2], ref[2])
    np.testing.assert_allclose(out[0], ref[0], rtol=0, atol=np.spacing(math.pi))
    np.testing.assert_array_equal(np.isnan(out[0]), np.isnan(ref[0]))

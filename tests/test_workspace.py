"""Workspace queries (issue 18, item 6): reachable with the reason, the nearest reachable pose
against a brute-force search written here, the boundary against a bisection written here."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import spmkin
from conftest import DEG, random_unit
from spmkin import InputError, Status
from spmkin.workspace import nearest_reachable, reachable, tilted_poses, workspace_boundary


def inside(design, R):
    return spmkin.inverse_kinematics(design, R).status == Status.OK


def random_general(seed):
    """A per-leg perturbation (up to 2 deg) of a symmetric design: an as-built device."""
    rng = np.random.default_rng(seed)
    base = spmkin.Design.preset(["haptic", "agile_eye", "orbita3d"][seed % 3])
    s = 2 * DEG
    return spmkin.Design.from_axes(
        np.array(base.base_axes) + rng.normal(scale=s, size=(3, 3)),
        np.array(base.w0) + rng.normal(scale=s, size=(3, 3)),
        np.array(base.alpha2_legs) + rng.normal(scale=s, size=3),
        np.array(base.platform_axes) + rng.normal(scale=s, size=(3, 3)),
        base.working_mode, symmetry_axis=base.symmetry_axis)


DESIGNS = {
    "haptic": spmkin.Design.preset("haptic"),
    "agile_eye": spmkin.Design.preset("agile_eye"),
    "orbita3d": spmkin.Design.preset("orbita3d"),
    "general0": random_general(0),
    "general1": random_general(1),
    "general2": random_general(2),
}
TWIST = {"haptic": 0.5, "general0": 0.5}  # haptic's central pose at zero twist is outside


def brute_force_distance(design, R0, n_dirs, rng, step=0.25 * DEG):
    """The smallest entry angle over random ray directions, each scanned at ``step`` and
    bisected: an upper bound of the true distance to the workspace (every answer is inside)."""
    dirs = rng.normal(size=(n_dirs, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    ts = np.arange(1, int(math.pi / step) + 1) * step
    best = math.inf
    for chunk in np.array_split(dirs, max(1, n_dirs // 200)):
        rv = chunk[:, None, :] * ts[None, :, None]
        R = Rotation.from_rotvec(rv.reshape(-1, 3)).as_matrix() @ R0
        ok = inside(design, R).reshape(chunk.shape[0], ts.size)
        for n, row in zip(chunk, ok, strict=True):
            if not row.any():
                continue
            j = int(np.argmax(row))
            lo, hi = (ts[j - 1] if j else 0.0), ts[j]
            if lo >= best:
                continue
            for _ in range(45):
                mid = 0.5 * (lo + hi)
                if inside(design, Rotation.from_rotvec(n * mid).as_matrix() @ R0):
                    hi = mid
                else:
                    lo = mid
            best = min(best, hi)
    return best


def check_nearest(name, count, n_brute, seed=11):
    design = DESIGNS[name]
    rng = np.random.default_rng(seed)
    outs = []  # random poses about the reference pose that are outside
    while len(outs) < count:
        R = Rotation.from_rotvec(rng.normal(scale=0.5, size=3)).as_matrix() @ \
            design.central_rotation(TWIST.get(name, 0.0))
        if inside(design, R):
            continue
        outs.append(R)
    near = nearest_reachable(design, np.stack(outs))
    assert near.found.all() and not near.ok.any()
    assert inside(design, near.R).all()  # a pose inside, to clamp onto
    np.testing.assert_allclose(spmkin.geodesic_angle(near.R, np.stack(outs)), near.distance,
                               atol=1e-12)
    for R0, d in zip(outs, near.distance, strict=True):
        brute = brute_force_distance(design, R0, n_brute, rng)
        assert d <= brute + 1e-9, (d, brute)  # nothing the brute force finds is nearer
        # and nothing strictly nearer is inside: a dense sample of the ball of radius d - 1e-6
        rv = rng.normal(size=(20000, 3))
        rv *= ((d - 1e-6) * rng.uniform(size=20000) ** (1 / 3)
               / np.linalg.norm(rv, axis=1))[:, None]
        assert not inside(design, Rotation.from_rotvec(rv).as_matrix() @ R0).any()


def test_nearest_reachable_against_a_brute_force_search():
    check_nearest("orbita3d", 1, 300)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_nearest_reachable_against_a_brute_force_search_campaign(name):
    check_nearest(name, 4, 2000, seed=hash(name) % 1000)


def test_nearest_reachable_keeps_poses_inside_and_reports_the_input_verdict():
    d = spmkin.Design.preset("haptic").with_limits({"theta1A": (0.0, 1.3)})
    R = np.stack([d.central_rotation(0.5), np.eye(3), d.central_rotation(-0.5)])
    r = reachable(d, R)
    near = nearest_reachable(d, R)
    np.testing.assert_array_equal(near.status, r.status)
    assert r.ok[0] and not r.ok[1:].any()
    assert near.distance[0] == 0.0 and np.array_equal(near.R[0], R[0])
    assert np.all(near.distance[1:] > 0)
    assert inside(d, near.R).all()
    assert list(near.reason) == list(r.reason)
    # the joint limit is part of the workspace: an OUT_OF_LIMITS pose is clamped into them
    lim = spmkin.Design.preset("orbita3d").with_limits({"theta1A": (-0.3, 0.3)})
    R = lim.central_rotation(np.array([0.6, -0.2]))
    near = nearest_reachable(lim, R)
    assert [Status(s) for s in near.status] == [Status.OUT_OF_LIMITS, Status.OK]
    assert inside(lim, near.R).all()
    assert 0 < near.distance[0] <= 0.3 + 1e-9  # at most the turn back to the stop
    assert near.R.shape == (2, 3, 3) and near.distance.shape == (2,)


def test_reachable_names_the_reason():
    d = spmkin.Design.preset("haptic").with_limits({"theta2A": (-0.1, 0.1)})
    r = reachable(d, np.stack([d.central_rotation(0.5), np.eye(3)]))
    assert [Status(s) for s in r.status] == [Status.OUT_OF_LIMITS, Status.UNREACHABLE]
    assert r.reason[0].startswith("outside the joint limits: theta2A")
    assert r.reason[1].startswith("unreachable: leg C")
    assert r.reach[1] > 1 > r.reach[0]


def scan_and_bisect(design, az, twist, step=0.1 * DEG):
    """The boundary, written independently: the platform axis tilted toward azimuth az about
    z_c (azimuth 0 toward e_x projected), by scipy rotations, scanned finely then bisected."""
    z = np.asarray(design.symmetry_axis)
    e = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < math.cos(25 * DEG) else np.array([0, 1.0, 0])
    x = e - (e @ z) * z
    x /= np.linalg.norm(x)
    direction = math.cos(az) * x + math.sin(az) * np.cross(z, x)
    h = np.cross(z, direction)
    R0 = design.central_rotation(twist)

    def pose(t):
        return Rotation.from_rotvec(h * t).as_matrix() @ R0

    ts = np.arange(0, int(math.pi / step) + 1) * step
    ok = inside(design, Rotation.from_rotvec(h[None] * ts[:, None]).as_matrix() @ R0)
    if not ok[0]:
        return math.nan
    if ok.all():
        return math.pi
    j = int(np.argmax(~ok))
    lo, hi = ts[j - 1], ts[j]
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if inside(design, pose(mid)) else (lo, mid)
    return lo


@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_boundary_against_a_bisection(name):
    design = DESIGNS[name]
    twist = TWIST.get(name, 0.0)
    # off the planes of symmetry, where a ray can pass exactly through a DEGENERATE pose
    az = np.radians(np.arange(7.0, 360.0, 30.0))
    b = workspace_boundary(design, azimuths=az, twist=twist)
    ref = np.array([scan_and_bisect(design, a, twist) for a in az])
    np.testing.assert_allclose(b.tilt, ref, atol=1e-9)
    assert np.isfinite(b.tilt).all()
    # just inside is inside, just beyond is outside with the stated status
    R_in = tilted_poses(design, az, b.tilt - 1e-7, twist=twist)
    R_out = tilted_poses(design, az, b.tilt + 1e-7, twist=twist)
    assert inside(design, R_in).all()
    beyond = spmkin.inverse_kinematics(design, R_out).status
    bounded = b.tilt < math.pi
    np.testing.assert_array_equal(beyond[bounded], b.status[bounded])
    assert (b.reason[bounded] != "").all()


def test_boundary_symmetry_and_other_axes():
    # orbita3d is symmetric under a third of a turn about its axis
    d = spmkin.Design.preset("orbita3d")
    az = np.radians([10.0, 130.0, 250.0])
    b = workspace_boundary(d, azimuths=az)
    np.testing.assert_allclose(b.tilt, b.tilt[0], atol=1e-9)
    # another axis: tilting about e_x from a reference pose turned onto e_x
    a = random_unit(np.random.default_rng(2)) * 0.2 + np.array([0, 0, 1.0])
    bx = workspace_boundary(d, axis=a, azimuths=np.radians([0.0, 90.0]))
    R = tilted_poses(d, bx.azimuth, 0.0, axis=a)
    np.testing.assert_allclose(R[:, :, 2] @ (a / np.linalg.norm(a)), 1.0, atol=1e-12)
    assert inside(d, tilted_poses(d, bx.azimuth, bx.tilt - 1e-7, axis=a)).all()
    assert not inside(d, tilted_poses(d, bx.azimuth, bx.tilt + 1e-7, axis=a)).any()
    # the reference pose outside: NaN and its reason
    h = workspace_boundary(spmkin.Design.preset("haptic"), azimuths=[0.0])
    assert math.isnan(h.tilt[0]) and h.reason[0].startswith("the reference pose is outside")


def test_bad_arguments_are_typed_errors():
    d = spmkin.Design.preset("orbita3d")
    with pytest.raises(InputError, match="axis"):
        workspace_boundary(d, axis=[0.0, 0.0, 0.0])
    with pytest.raises(InputError, match="axis"):
        workspace_boundary(d, axis=[1.0, 2.0])
    with pytest.raises(InputError, match="azimuths"):
        workspace_boundary(d, azimuths=[])
    with pytest.raises(InputError, match="azimuths"):
        workspace_boundary(d, azimuths=[0.0, np.nan])
    with pytest.raises(InputError, match="max_tilt"):
        workspace_boundary(d, max_tilt=4.0)
    with pytest.raises(InputError, match="step"):
        workspace_boundary(d, step=0.0)
    with pytest.raises(InputError, match="twist"):
        workspace_boundary(d, twist="a")
    with pytest.raises(InputError, match="n_dirs"):
        nearest_reachable(d, np.eye(3), n_dirs=2)
    with pytest.raises(spmkin.NotARotationError):
        nearest_reachable(d, 2 * np.eye(3))
    with pytest.raises(InputError, match="design"):
        reachable("orbita3d", np.eye(3))

"""The design value (spmkin.design): the presets and axes against the conventions, immutability,
named errors for bad fields and files, exact TOML round trips, the parameter covariance; and
that every name of ``spmkin.__all__`` is exported."""

import dataclasses
import math

import numpy as np
import pytest

import spmkin
from spmkin import Design, DesignError

DEG = math.pi / 180


def test_presets_match_the_conventions():
    h = Design.preset("haptic")
    assert h == Design.preset()
    assert (math.degrees(h.alpha1), math.degrees(h.alpha2)) == pytest.approx((50, 105))
    assert math.degrees(h.beta) == pytest.approx(54.7356, abs=1e-4)
    assert math.degrees(h.eta0) == pytest.approx(-84.1551)
    assert h.working_mode == (-1, -1, -1) and h.base == "orthogonal"
    a = Design.preset("agile_eye")
    assert (a.alpha1, a.alpha2, a.eta0) == pytest.approx((math.pi / 2,) * 3)
    assert a.working_mode == (1, 1, 1)


def test_axes_follow_the_conventions():
    h = Design.preset("haptic")
    np.testing.assert_allclose(h.base_axes, np.eye(3))
    np.testing.assert_allclose(h.symmetry_axis, np.ones(3) / math.sqrt(3))
    v = h.platform_axes
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1)
    np.testing.assert_allclose(v[:, 2], math.cos(h.beta))
    e = np.arctan2(v[:, 1], v[:, 0])
    np.testing.assert_allclose(np.angle(np.exp(1j * (e - h.eta0 - [0, 2 * math.pi / 3,
                                                                  4 * math.pi / 3]))), 0,
                               atol=1e-12)
    cone = Design(1.0, 1.2, 0.9, base=("cone", 0.7))
    np.testing.assert_allclose(cone.base_axes[:, 2], math.cos(0.7))
    np.testing.assert_allclose(cone.symmetry_axis, [0, 0, 1])


def test_intermediate_axes_at_zero_lie_towards_zc():
    h = Design.preset("haptic")
    w = h.intermediate_axes(np.zeros(3))
    for k in range(3):
        u = h.base_axes[k]
        assert math.acos(np.clip(w[k] @ u, -1, 1)) == pytest.approx(h.alpha1)
        # in the plane of u_K and z_c, on the side of z_c
        assert np.linalg.det(np.stack([u, h.symmetry_axis, w[k]])) == pytest.approx(0, abs=1e-12)
        assert (w[k] - (w[k] @ u) * u) @ h.symmetry_axis > 0


def test_design_is_immutable():
    h = Design.preset("haptic")
    with pytest.raises(dataclasses.FrozenInstanceError):
        h.alpha1 = 0.3
    with pytest.raises(ValueError):
        h.base_axes[0, 0] = 2.0
    with pytest.raises(ValueError):
        h.kernel_params.packed[0] = 2.0
    h2 = h.replace(alpha2=1.5)
    assert h2.alpha2 == 1.5 and h.alpha2 != 1.5


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"alpha1": 0.0}, "alpha1"),
        ({"alpha1": math.pi}, "alpha1"),
        ({"alpha2": -0.1}, "alpha2"),
        ({"beta": 4.0}, "beta"),
        ({"alpha2": float("nan")}, "alpha2"),
        ({"eta0": float("inf")}, "eta0"),
        ({"alpha1": "wide"}, "alpha1"),
        ({"working_mode": (1, 0, 1)}, "working_mode"),
        ({"working_mode": (1, 1)}, "working_mode"),
        ({"working_mode": (1, 1, 0.5)}, "working_mode"),
        ({"base": "hexagonal"}, "base"),
        ({"base": ("cone", 0.0)}, "gamma"),
        ({"base": ("cylinder", 1.0)}, "base"),
    ],
)
def test_bad_design_fields_are_named(kwargs, message):
    args = {"alpha1": 1.0, "alpha2": 1.2, "beta": 0.9} | kwargs
    with pytest.raises(DesignError, match=message):
        Design(**args)


def test_unknown_preset():
    with pytest.raises(DesignError, match="unknown preset"):
        Design.preset("stewart")


def test_toml_round_trip(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text('alpha1_deg = 60.0\nalpha2_deg = 95\nbeta_deg = 54.7356\neta0_deg = 10\n'
                    'gamma_deg = 40.0\nworking_mode = [1, -1, 1]\n')
    d = Design.from_toml(path)
    assert d.alpha1 == pytest.approx(60 * DEG) and d.alpha2 == pytest.approx(95 * DEG)
    assert d.base == ("cone", pytest.approx(40 * DEG))
    assert d.working_mode == (1, -1, 1) and d.name == "mine"
    assert Design.from_spec(str(path)) == d
    assert Design.from_dict(d.to_dict()) == d
    assert Design.from_spec("agile_eye") == Design.preset("agile_eye")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("alpha1_deg = 60\nbeta_deg = 50\n", "alpha2_deg"),
        ("alpha1_deg = 60\nalpha2_deg = 90\nbeta_deg = 50\nlength = 3\n", "length"),
        ("alpha1_deg = 'sixty'\nalpha2_deg = 90\nbeta_deg = 50\n", "alpha1_deg"),
        ("alpha1_deg = 60\nalpha2_deg = 190\nbeta_deg = 50\neta0_deg = 0\n"
         "working_mode = [1, 1, 1]\n", "alpha2"),
        ("alpha1_deg = 60\nalpha2_deg = 90\nbeta_deg = 50\neta0_deg = 0\n"
         "working_mode = [1, 2, 1]\n", "working_mode"),
        ("alpha1_deg = 60\nalpha2_deg = 90\nbeta_deg = 50\nworking_mode = [1, 1, 1]\n",
         "missing the key 'eta0_deg'"),
        ("alpha1_deg = 60\nalpha2_deg = 90\nbeta_deg = 50\neta0_deg = 0\n",
         "missing the key 'working_mode'"),
        ("alpha1_deg = = 60\n", "not valid TOML"),
    ],
)
def test_bad_toml_is_named(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(DesignError, match=message):
        Design.from_toml(path)


def test_from_spec_rejects_missing_file():
    with pytest.raises(DesignError, match="does not exist"):
        Design.from_spec("nope.toml")
    with pytest.raises(DesignError, match="neither a preset"):
        Design.from_spec("nonsense")


def test_public_api_is_exported():
    for name in spmkin.__all__:
        assert hasattr(spmkin, name), name


def test_toml_round_trips_are_exact():
    """Every float of a design survives to_toml / from_toml bit for bit (repr floats; angles
    in degrees written so that they convert back exactly), the first trip included."""
    import decimal

    from spmkin.design import ParameterCovariance, exact_degrees, from_toml_text, radians_of

    rng = np.random.default_rng(7)
    for a in rng.uniform(-7, 7, 2000).tolist() + [0.0, -0.0, 1e-300, math.pi, 123.456]:
        d = exact_degrees(a)
        text = repr(d) if isinstance(d, float) else str(d)
        assert radians_of(decimal.Decimal(text)) == a
    designs = [Design.preset(p) for p in ("haptic", "agile_eye", "orbita3d", "as_built_haptic")]
    for _ in range(20):
        u, w0, vp = (rng.normal(size=(3, 3)) for _ in range(3))
        try:
            g = Design.from_axes(u, w0, rng.uniform(1.2, 2.0, 3), vp, (1, -1, 1),
                                 offsets=rng.normal(scale=0.01, size=9).tolist())
        except DesignError:
            continue  # a random geometry that cannot close
        designs.append(g)
        try:
            designs.append(Design(rng.uniform(0.5, 2.5), rng.uniform(0.5, 2.5),
                                  rng.uniform(0.5, 2), rng.uniform(-3, 3),
                                  ("cone", rng.uniform(0.3, 1.2)), name="cone",
                                  directions=(1, 1, 1, 1, -1, 1, 1, 1, 1)))
        except DesignError:
            continue
    m = rng.normal(size=(4, 4))
    cov = ParameterCovariance(("offset_theta1A", "alpha2_B", "tilt2_vC", "alpha1_A"),
                              tuple(map(tuple, 1e-6 * (m @ m.T))))
    designs.append(designs[3].replace(covariance=cov))
    for d in designs:
        back = from_toml_text(d.to_toml())
        fields = ("alpha1", "alpha2", "beta", "eta0", "base", "working_mode", "offsets",
                  "directions", "legs", "limits", "covariance", "name")
        assert all(getattr(back, f) == getattr(d, f) for f in fields), d
        assert np.array_equal(back.kernel_params.packed, d.kernel_params.packed)
        assert back.to_toml() == d.to_toml()


def test_parameter_covariance_is_checked():
    from spmkin.design import ParameterCovariance

    for names, matrix in [((), ()), (("a", "a"), ((1, 0), (0, 1))), (("a",), ((1, 2),)),
                          (("a", "b"), ((1, 0.5), (0.4, 1))), (("a",), ((math.nan,),)),
                          (("a b",), ((1,),)), (("a",), "x")]:
        with pytest.raises(DesignError, match="covariance"):
            ParameterCovariance(names, matrix)
    with pytest.raises(DesignError, match="covariance"):
        Design.preset("haptic").replace(covariance=np.eye(2))


def _designs_for_fast_paths():
    """The presets, their general twins and random symmetric designs of every base."""
    from spmkin.design.presets import PRESETS

    rng = np.random.default_rng(7)
    out = [Design.preset(n) for n in PRESETS]
    out += [d.to_general() for d in out]
    while len(out) < 60:
        a1, a2, b = rng.uniform(0.05, math.pi - 0.05, 3)
        base = [("cone", rng.uniform(0.1, 3.0)), "orthogonal",
                ("coaxial", rng.uniform(-3.0, 3.0))][len(out) % 3]
        try:
            out.append(Design(a1, a2, b, rng.uniform(-3, 3), base, (1, -1, 1)))
        except DesignError:
            pass
    return out


def test_kernel_params_are_the_per_leg_loop_bit_for_bit():
    # the packed parameters are built for the three leading legs at once: the same floats as
    # the loop over the leading leg they replace (every kernel reads them)
    from spmkin.design.parts import unit

    for d in _designs_for_fast_paths():
        vp = np.array(d.platform_axes)
        p = d.kernel_params
        for lead in range(3):
            a, b, c = vp[lead], vp[(lead + 1) % 3], vp[(lead + 2) % 3]
            nab, nac = unit(np.cross(a, b)), unit(np.cross(a, c))
            pairs = [a @ b, np.linalg.norm(np.cross(a, b)), a @ c,
                     np.linalg.norm(np.cross(a, c)), nab @ nac, np.cross(nab, nac) @ a]
            assert p.platform_pairs[lead].tolist() == pairs
            assert p.platform_frames[lead].tolist() == np.stack([a, nab,
                                                                  np.cross(a, nab)]).tolist()
        assert p.um.tolist() == np.cross(d.base_axes, p.m).tolist()


def test_cross3_is_numpy_cross_bit_for_bit():
    from spmkin.design.parts import cross3

    rng = np.random.default_rng(3)
    a = rng.normal(size=(50, 3, 3)) * 10.0 ** rng.integers(-8, 8, size=(50, 3, 1))
    b = rng.normal(size=(50, 3, 3))
    assert np.array_equal(cross3(a, b), np.cross(a, b))
    assert np.array_equal(cross3(a, b[0]), np.cross(a, b[0]))  # broadcast
    assert np.array_equal(cross3(a[0, 0], b[1, 1]), np.cross(a[0, 0], b[1, 1]))


def test_quick_closure_pass_only_accepts_what_the_full_pass_accepts():
    # the cheap first pass over 256 of the rotations accepts a design only 1e-6 rad inside
    # every band, so the full pass (and the local search) decide every other design as before
    from spmkin.design.validation import QUICK_ROTATIONS, _band_violation, _closes_quickly
    from spmkin.rotations import sample_rotations

    R = sample_rotations()
    rng = np.random.default_rng(11)
    quick = full = 0
    for _ in range(300):
        a1, a2 = rng.uniform(0.02, math.pi - 0.02, 2)
        a1v, a2v = np.full(3, a1), np.full(3, a2)
        lo, hi = np.abs(a1v - a2v), np.minimum(a1v + a2v, 2 * math.pi - a1v - a2v)
        u = Design(1.0, 1.0, 1.0, base=("cone", rng.uniform(0.1, 3.0))).base_axes
        vp = Design(1.0, 1.0, rng.uniform(0.05, 3.0), eta0=rng.uniform(-3, 3)).platform_axes
        fast = _closes_quickly(R[:QUICK_ROTATIONS], lo, hi, u, vp)
        ok = float(_band_violation(R, lo, hi, u, vp).min()) <= 0.0
        assert ok or not fast
        quick += fast
        full += ok
    assert 0 < quick < full  # both branches were taken: some designs need the full pass


def test_designs_that_cannot_close_are_still_refused():
    with pytest.raises(DesignError, match="cannot close"):
        Design(math.radians(10), math.radians(10), math.radians(80))
    with pytest.raises(DesignError, match="cannot close"):
        Design(math.radians(10), math.radians(15), math.radians(85), base=("coaxial", 0.3))


def test_the_default_reading_model_is_shared_and_an_equal_one_is_normalised():
    from spmkin.design.parts import NO_DIRECTIONS, NO_OFFSETS

    d = Design(1.0, 1.2, 0.9)
    assert d.offsets is NO_OFFSETS and d.directions is NO_DIRECTIONS
    e = Design(1.0, 1.2, 0.9, offsets=(0,) * 9, directions=(1.0,) * 9)
    assert e == d and all(type(o) is float for o in e.offsets)
    assert all(type(x) is int for x in e.directions)
    with pytest.raises(DesignError, match="direction of theta1A"):
        Design(1.0, 1.2, 0.9, directions=(2,) + (1,) * 8)


def test_parallel_platform_axes_are_named():
    h = Design.preset("haptic")
    v = np.array(h.platform_axes)
    v[1] = v[0]
    with pytest.raises(DesignError, match="v_platform of legs A and B are parallel"):
        Design.from_axes(h.base_axes, h.w0, h.alpha2, v)


def test_a_proof_that_the_legs_cannot_close_agrees_with_the_search():
    # the branch and bound refuses a design only where the local search also fails (it
    # proves every rotation 1e-6 rad outside some band), and never one that closes somewhere
    from spmkin.design.validation import _band_violation, _cannot_close, _search_closure
    from spmkin.rotations import sample_rotations

    R = sample_rotations()
    rng = np.random.default_rng(5)
    proofs = closes = 0
    for _ in range(120):
        a1, a2 = np.full(3, rng.uniform(0.02, 1.2)), np.full(3, rng.uniform(0.02, 1.2))
        lo, hi = np.abs(a1 - a2), np.minimum(a1 + a2, 2 * math.pi - a1 - a2)
        u = Design(1.0, 1.0, 1.0, base=("cone", rng.uniform(0.1, 3.0))).base_axes
        vp = Design(1.0, 1.0, rng.uniform(0.05, 3.0), eta0=rng.uniform(-3, 3)).platform_axes
        viol = _band_violation(R, lo, hi, u, vp)
        proof = _cannot_close(lo, hi, u, vp)
        if float(viol.min()) <= 0.0:
            assert not proof
            closes += 1
        elif proof:
            proofs += 1
            if proofs <= 3:  # the eight Nelder-Mead runs take ~0.3 s
                with pytest.raises(DesignError, match="cannot close"):
                    _search_closure(R, viol, lo, hi, u, vp)
    assert proofs >= 3 and closes >= 10


def test_fixed_unit_is_a_fixed_point_of_itself():
    """A unit axis read back from a file is the same floats: normalising again changes nothing,
    also for the vectors whose plain normalisation walks on by an ulp a step (8 iterations of
    it had left 55 of 200,000 random vectors 1-2 ulp off, and a calibrated design's TOML round
    trip broke on one)."""
    from spmkin.design.parts import fixed_unit

    rng = np.random.default_rng(11)
    for _ in range(20_000):
        v = rng.normal(size=3) * 10.0 ** rng.uniform(-5, 5)
        u = fixed_unit(v)
        assert fixed_unit(np.array(u)) == u
        assert abs(np.linalg.norm(u) - 1.0) <= 8 * np.finfo(float).eps
    walker = np.array([0.734866688153799, 0.678061354579888, -0.014274104775939527])
    assert fixed_unit(walker) == tuple(walker)  # unit to rounding: kept as it is

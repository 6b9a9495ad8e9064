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

"""A design's file: the TOML format (angles in degrees) and the mapping behind it.

The format is described in :func:`from_dict`. Writing uses ``tomli-w``; every
float is written so that reading it back gives the same float: a float ``x`` (not an angle) is
written as ``repr(x)``; an angle ``a`` (rad) as the shortest decimal ``d`` (degrees) with
``math.radians(float(d)) == a`` when ``repr(math.degrees(a))`` or a neighbour of it is one, and
otherwise as a decimal of 25 significant digits, which is read back exactly: a degree value of
more than 17 significant digits is converted with 40-digit decimal arithmetic
(``round(d * pi / 180)``, correctly rounded), where a value of at most 17 digits is converted
as ``math.radians(float(d))`` (the historical rule, which every existing file keeps). A design
therefore never changes on a round trip through :func:`to_toml` and :func:`from_toml`, its
parameter covariance included.

Examples
--------
>>> from spmkin import Design
>>> d = Design.preset("as_built_haptic")
>>> from_toml_text(to_toml(d)) == d
True
"""

from __future__ import annotations

import decimal
import math
import tomllib
from pathlib import Path
from typing import Any

import tomli_w

from ..errors import DesignError
from ..sensors import ALL_SENSORS, LEGS
from .parts import JointLimits, ParameterCovariance
from .presets import PRESETS, from_axes, preset
from .value import Design


def from_dict(data: dict[str, Any], name: str = "custom") -> Design:
    """Build a design from a mapping whose angles are in degrees (the TOML format).

    Symmetric form: ``alpha1_deg``, ``alpha2_deg``, ``beta_deg``, ``eta0_deg`` (required: 0
    would be another robot), optional ``gamma_deg`` (a cone base) or ``base = "coaxial"`` with
    optional ``sigma0_deg``; without either the base is orthogonal. Per-leg form: three ``[[leg]]``
    tables with ``u``, ``w0``, ``alpha2_deg``, ``v_platform`` and optional ``offset_deg``,
    ``direction`` (three values each: joints 1, 2, 3 of the leg) and ``limits_deg`` (three
    ``[lo, hi]`` or empty ``[]``), and optional ``symmetry_axis``. Both forms take
    ``working_mode`` (required: it has no default), ``name``, ``offsets_deg`` /
    ``directions`` / ``limits_deg`` tables keyed by sensor name,
    ``actuator_separation_deg = [lo, hi]`` and a ``[covariance]`` table (``parameters``, a list
    of names, and ``matrix_rad2``, the rows of the matrix in rad^2; see
    :class:`spmkin.design.ParameterCovariance`).

    Examples
    --------
    >>> from spmkin import Design
    >>> d = Design.from_dict({"alpha1_deg": 50, "alpha2_deg": 105, "beta_deg": 54.7356,
    ...                       "eta0_deg": 0, "working_mode": [1, 1, 1]})
    >>> d.base
    'orthogonal'
    >>> Design.from_dict({"alpha1_deg": 50, "alpha2_deg": 105, "beta_deg": 54.7356,
    ...                   "eta0_deg": 0})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.DesignError: design is missing the key 'working_mode' ...
    """
    if not isinstance(data, dict):
        raise DesignError(f"expected a table of design keys, got {type(data).__name__}")
    common = {"working_mode", "name", "offsets_deg", "directions", "limits_deg",
              "actuator_separation_deg", "covariance"}
    symmetric = {"alpha1_deg", "alpha2_deg", "beta_deg", "eta0_deg", "gamma_deg",
                 "sigma0_deg", "base"}
    general = {"leg", "symmetry_axis"}
    known = common | symmetric | general
    unknown = sorted(set(data) - known)
    if unknown:
        raise DesignError(f"unknown design key(s) {unknown}; expected {sorted(known)}")
    name = data.get("name", name)
    if not isinstance(name, str):
        raise DesignError(f"Expected name as a string, got {name!r}")
    offsets: list[float] = [0.0] * 9
    directions: list[Any] = [1] * 9
    ranges: list[Any] = [None] * 9
    tables: tuple[tuple[str, list[Any]], ...] = (
        ("offsets_deg", offsets), ("directions", directions), ("limits_deg", ranges))
    for key, table in tables:
        given = data.get(key, {})
        if not isinstance(given, dict):
            raise DesignError(f"Expected {key} as a table keyed by sensor name, got {given!r}")
        for sensor, value in given.items():
            if sensor not in ALL_SENSORS:
                raise DesignError(f"{key}: unknown sensor {sensor!r}; expected one of "
                                  f"{', '.join(ALL_SENSORS)}")
            i = ALL_SENSORS.index(sensor)
            if key == "offsets_deg":
                table[i] = _rad(value, f"{key}.{sensor}")
            elif key == "directions":
                table[i] = value
            else:
                table[i] = _deg_pair(value, f"{key}.{sensor}")
    if "leg" in data:
        if set(data) & (symmetric - {"base"}) or data.get("base", "general") != "general":
            raise DesignError("a design file has either [[leg]] tables or the symmetric "
                              "keys (alpha1_deg, ...), not both")
        legs = data["leg"]
        if not isinstance(legs, list) or len(legs) != 3:
            raise DesignError("expected three [[leg]] tables (legs A, B, C), got "
                              f"{len(legs) if isinstance(legs, list) else legs!r}")
        u, w0, a2, vp = [], [], [], []
        leg_keys = {"u", "w0", "alpha2_deg", "v_platform", "offset_deg", "direction",
                    "limits_deg"}
        for k, leg in enumerate(legs):
            where = f"leg {LEGS[k]}"
            if not isinstance(leg, dict):
                raise DesignError(f"Expected {where} as a table, got {leg!r}")
            bad = sorted(set(leg) - leg_keys)
            if bad:
                raise DesignError(f"{where}: unknown key(s) {bad}; expected "
                                  f"{sorted(leg_keys)}")
            for key in ("u", "w0", "alpha2_deg", "v_platform"):
                if key not in leg:
                    raise DesignError(f"{where} is missing the key {key!r}")
            u.append(_vector(leg["u"], f"{where}.u"))
            w0.append(_vector(leg["w0"], f"{where}.w0"))
            vp.append(_vector(leg["v_platform"], f"{where}.v_platform"))
            a2.append(_rad(leg["alpha2_deg"], f"{where}.alpha2_deg"))
            leg_tables: tuple[tuple[str, list[Any]], ...] = (
                ("offset_deg", offsets), ("direction", directions), ("limits_deg", ranges))
            for key, table in leg_tables:
                if key not in leg:
                    continue
                values = leg[key]
                if not isinstance(values, list) or len(values) != 3:
                    raise DesignError(f"{where}.{key}: expected three values (joints 1, 2, "
                                      f"3), got {values!r}")
                for j, value in enumerate(values):
                    i = ALL_SENSORS.index(f"theta{j + 1}{LEGS[k]}")
                    if key == "offset_deg":
                        table[i] = _rad(value, f"{where}.{key}")
                    elif key == "direction":
                        table[i] = value
                    elif value not in ([], None):
                        table[i] = _deg_pair(value, f"{where}.{key}")
        zc = data.get("symmetry_axis")
        if zc is not None:
            zc = _vector(zc, "symmetry_axis")
        return from_axes(u, w0, a2, vp, _working_mode(data), symmetry_axis=zc, name=name,
                         offsets=offsets, directions=directions, limits=_limits(ranges, data),
                         covariance=_covariance(data))
    for key in ("alpha1_deg", "alpha2_deg", "beta_deg"):
        if key not in data:
            raise DesignError(f"design is missing the key {key!r}")
    base: str | tuple[str, float] = "orthogonal"
    kind = data.get("base", "cone" if "gamma_deg" in data else "orthogonal")
    if kind == "cone":
        if "gamma_deg" not in data:
            raise DesignError("base 'cone' needs gamma_deg (or use 'orthogonal')")
        base = ("cone", _rad(data["gamma_deg"], "gamma_deg"))
    elif kind == "coaxial":
        if "gamma_deg" in data:
            raise DesignError("gamma_deg is given but base is 'coaxial'")
        base = ("coaxial", _rad(data.get("sigma0_deg", 0.0), "sigma0_deg"))
    elif kind == "orthogonal":
        if "gamma_deg" in data or "sigma0_deg" in data:
            raise DesignError("gamma_deg / sigma0_deg given but base is 'orthogonal'")
    else:
        raise DesignError(f"Expected base as 'orthogonal', 'cone' or 'coaxial', got {kind!r}")
    alpha1 = _rad(data["alpha1_deg"], "alpha1_deg")
    alpha2 = _rad(data["alpha2_deg"], "alpha2_deg")
    beta = _rad(data["beta_deg"], "beta_deg")
    if "eta0_deg" not in data:
        raise DesignError("design is missing the key 'eta0_deg' (the azimuth of v_A^P, degrees): "
                          "it has no default, 0 would be another robot")
    eta0 = _rad(data["eta0_deg"], "eta0_deg")
    return Design(alpha1=alpha1, alpha2=alpha2, beta=beta, eta0=eta0, base=base,
                  working_mode=_working_mode(data), name=name, offsets=tuple(offsets),
                  directions=tuple(directions), limits=_limits(ranges, data),
                  covariance=_covariance(data))


def from_toml(path: str | Path) -> Design:
    """Read a design from a TOML file (angles in degrees, see :meth:`from_dict`); a file
    written by :func:`to_toml` gives back exactly the design written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "o.toml"
    >>> from spmkin import Design
    >>> _ = p.write_text(Design.preset("orbita3d").to_toml())
    >>> Design.from_toml(p) == Design.preset("orbita3d")
    True
    """
    if not isinstance(path, str | Path):
        raise DesignError(f"design file: expected a path, got {type(path).__name__}")
    path = Path(path)
    if not path.exists():
        raise DesignError(f"design file {str(path)!r} does not exist")
    if path.is_dir():
        raise DesignError(f"design file {str(path)!r} is a folder, expected a TOML file")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise DesignError(f"design file {str(path)!r} cannot be read: "
                          f"{exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DesignError(f"design file {str(path)!r} is not UTF-8 text (byte "
                          f"{exc.start})") from None
    text = text.removeprefix("\ufeff")  # a byte-order mark, as CSV files are read
    try:
        data = tomllib.loads(text, parse_float=decimal.Decimal)
    except tomllib.TOMLDecodeError as exc:
        raise DesignError(f"{path}: not valid TOML: {exc}") from None
    except RecursionError:
        raise DesignError(f"{path}: not valid TOML (nested too deeply)") from None
    try:
        return from_dict(data, name=path.stem)
    except DesignError as exc:
        raise DesignError(f"{path}: {exc}") from None


def from_toml_text(text: str, name: str = "custom") -> Design:
    """A design from TOML text (as :func:`from_toml` reads a file).

    Examples
    --------
    >>> from spmkin import Design
    >>> from_toml_text(Design.preset("haptic").to_toml()) == Design.preset("haptic")
    True
    """
    if not isinstance(text, str):
        raise DesignError(f"design text: expected a str, got {type(text).__name__}")
    try:
        data = tomllib.loads(text, parse_float=decimal.Decimal)
    except tomllib.TOMLDecodeError as exc:
        raise DesignError(f"not valid TOML: {exc}") from None
    except RecursionError:
        raise DesignError("not valid TOML (nested too deeply)") from None
    return from_dict(data, name=name)


def from_spec(spec: str | Path | Design) -> Design:
    """A preset name, a TOML path, or a Design (returned as is).

    Examples
    --------
    >>> from spmkin import Design
    >>> Design.from_spec("haptic").name
    'haptic'
    """
    if isinstance(spec, Design):
        return spec
    if not isinstance(spec, str | Path):
        raise DesignError(f"Expected design as a preset name, a TOML path or a Design, got "
                          f"{type(spec).__name__}")
    if str(spec).strip() == "":
        raise DesignError(f"Expected design as a preset ({', '.join(PRESETS)}) or a TOML "
                          "file, got an empty string")
    if str(spec) in PRESETS:
        return preset(str(spec))
    path = Path(spec)
    if path.suffix == ".toml" or path.exists():
        return from_toml(path)
    raise DesignError(
        f"design {str(spec)!r} is neither a preset ({', '.join(PRESETS)}) nor a TOML file"
    )


def to_dict(design: Design, degrees=math.degrees) -> dict[str, Any]:
    """The TOML mapping of this design (degrees); :meth:`from_dict` reads it back.

    ``degrees`` converts an angle (rad) to the value written (:func:`to_toml` passes the exact
    writer :func:`exact_degrees`).

    Examples
    --------
    >>> from spmkin import Design
    >>> h = Design.preset("haptic")
    >>> back = Design.from_dict(h.to_dict())
    >>> abs(back.eta0 - h.eta0) < 1e-15
    True
    """
    out: dict[str, Any] = {"name": design.name}
    if design.legs is None:
        a1, a2, beta = design.symmetric_angles()
        out.update({"alpha1_deg": degrees(a1),
                    "alpha2_deg": degrees(a2),
                    "beta_deg": degrees(beta),
                    "eta0_deg": degrees(design.eta0)})
        if isinstance(design.base, tuple) and design.base[0] == "cone":
            out["gamma_deg"] = degrees(design.base[1])
        elif isinstance(design.base, tuple):
            out["base"] = "coaxial"
            out["sigma0_deg"] = degrees(design.base[1])
    out["working_mode"] = list(design.working_mode)
    lim = design.limits
    if design.legs is not None:
        out["symmetry_axis"] = list(design.legs.symmetry_axis)
        legs = []
        for k in range(3):
            idx = [ALL_SENSORS.index(f"theta{j}{LEGS[k]}") for j in (1, 2, 3)]
            leg: dict[str, Any] = {
                "u": list(design.legs.u[k]), "w0": list(design.legs.w0[k]),
                "alpha2_deg": degrees(design.legs.alpha2[k]),
                "v_platform": list(design.legs.v_platform[k]),
                "offset_deg": [degrees(design.offsets[i]) for i in idx],
                "direction": [design.directions[i] for i in idx],
            }
            if lim is not None and any(lim.ranges[i] is not None for i in idx):
                leg["limits_deg"] = [[degrees(v) for v in r] if r is not None else []
                                     for r in (lim.ranges[i] for i in idx)]
            legs.append(leg)
        out["leg"] = legs
    else:
        offs = {n: degrees(o) for n, o in zip(ALL_SENSORS, design.offsets, strict=True)
                if o != 0.0}
        dirs = {n: d for n, d in zip(ALL_SENSORS, design.directions, strict=True) if d != 1}
        if offs:
            out["offsets_deg"] = offs
        if dirs:
            out["directions"] = dirs
        if lim is not None and any(r is not None for r in lim.ranges):
            out["limits_deg"] = {n: [degrees(v) for v in r]
                                 for n, r in zip(ALL_SENSORS, lim.ranges, strict=True)
                                 if r is not None}
    if lim is not None and lim.actuator_separation is not None:
        out["actuator_separation_deg"] = [degrees(v) for v in lim.actuator_separation]
    cov = design.covariance
    if cov is not None:
        out["covariance"] = {"parameters": list(cov.names),
                             "matrix_rad2": [list(row) for row in cov.matrix]}
    return out


def to_toml(design: Design) -> str:
    """This design as TOML text (degrees, written by ``tomli-w``; every float written exactly,
    so that :func:`from_toml` gives back the same design, see the module's notes).

    Examples
    --------
    >>> from spmkin import Design
    >>> print(Design.preset("agile_eye").to_toml().splitlines()[0])
    name = "agile_eye"
    """
    return tomli_w.dumps(to_dict(design, exact_degrees))


_PI = decimal.Decimal("3.141592653589793238462643383279502884197")
_CONTEXT = decimal.Context(prec=40)


def radians_of(value: decimal.Decimal | float | int) -> float:
    """The angle (rad) of a degree value read from a file: ``math.radians(float(value))``, or,
    for a decimal of more than 17 significant digits (as :func:`exact_degrees` writes), the
    correctly rounded ``value * pi / 180``.

    Examples
    --------
    >>> radians_of(decimal.Decimal("180")) == math.pi
    True
    """
    if isinstance(value, decimal.Decimal) and len(value.as_tuple().digits) > 17:
        return float(_CONTEXT.divide(_CONTEXT.multiply(value, _PI), 180))
    return math.radians(float(value))


def exact_degrees(angle: float) -> float | decimal.Decimal:
    """The degree value (the shortest found) that :func:`radians_of` turns back into
    ``angle`` (rad) exactly.

    Examples
    --------
    >>> exact_degrees(math.radians(50.0))
    50.0
    >>> a = 0.1234567891234567
    >>> radians_of(decimal.Decimal(str(exact_degrees(a)))) == a
    True
    """
    d = math.degrees(angle)
    if not math.isfinite(d):
        return d
    for candidate in (d, math.nextafter(d, math.inf), math.nextafter(d, -math.inf)):
        if math.radians(candidate) == angle:
            return candidate
    exact = _CONTEXT.divide(_CONTEXT.multiply(decimal.Decimal(angle), 180), _PI)
    return exact.quantize(decimal.Decimal(1).scaleb(exact.adjusted() - 24), context=_CONTEXT)


def _checked(value, what: str, unit: str = "degrees"):
    if isinstance(value, bool) or not isinstance(value, int | float | decimal.Decimal):
        raise DesignError(f"Expected {what} as a number ({unit}), got {value!r}")
    if isinstance(value, int) and abs(value) > 10 ** 308:
        raise DesignError(f"Expected {what} as a finite number ({unit}), got an integer too "
                          "large for a float")
    if isinstance(value, decimal.Decimal):
        if not value.is_finite() or not math.isfinite(float(value)):
            raise DesignError(f"Expected {what} as a finite number ({unit}), got {value}")
        return value
    if not math.isfinite(value):
        raise DesignError(f"Expected {what} as a finite number ({unit}), got {value!r}")
    return value


def _rad(value, what: str) -> float:
    return radians_of(_checked(value, what))


def _deg_pair(value, what: str) -> tuple[float, float]:
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise DesignError(f"Expected {what} as [lo, hi] (degrees), got {value!r}")
    return (_rad(value[0], what), _rad(value[1], what))


def _vector(value, what: str) -> list[float]:
    if not isinstance(value, list) or len(value) != 3:
        raise DesignError(f"Expected {what} as three numbers, got {value!r}")
    return [float(_checked(v, what, "a coordinate")) for v in value]


def _working_mode(data: dict) -> tuple:
    if "working_mode" not in data:
        raise DesignError("design is missing the key 'working_mode' (three of +1 / -1, the "
                          "branch of every leg): it has no default, another mode is another "
                          "robot")
    wm = data["working_mode"]
    if not isinstance(wm, list | tuple):
        raise DesignError(f"Expected working_mode as three values +1/-1, got {wm!r}")
    return tuple(wm)


def _limits(ranges: list, data: dict) -> JointLimits | None:
    sep = data.get("actuator_separation_deg")
    if sep is not None:
        sep = _deg_pair(sep, "actuator_separation_deg")
    if sep is None and all(r is None for r in ranges):
        return None
    return JointLimits(tuple(ranges), sep)


def _covariance(data: dict) -> ParameterCovariance | None:
    table = data.get("covariance")
    if table is None:
        return None
    if not isinstance(table, dict) or set(table) != {"parameters", "matrix_rad2"}:
        raise DesignError(f"Expected covariance as a table with the keys 'parameters' and "
                          f"'matrix_rad2', got {table!r}")
    rows = table["matrix_rad2"]
    if not isinstance(rows, list) or not all(isinstance(r, list) for r in rows):
        raise DesignError(f"covariance.matrix_rad2: expected a list of rows, got {rows!r}")
    matrix = tuple(tuple(float(_checked(v, f"covariance.matrix_rad2 row {i}", "rad^2"))
                         for v in row) for i, row in enumerate(rows))
    names = table["parameters"]
    if not isinstance(names, list):
        raise DesignError(f"covariance.parameters: expected a list of names, got {names!r}")
    return ParameterCovariance(tuple(names), matrix)

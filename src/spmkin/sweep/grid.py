"""The grid of designs of a sweep: ranges in degrees (``start:stop:step`` or lists)."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..boundary import working_mode_tuple
from ..design import Design
from ..errors import InputError
from ..inverse import all_working_modes


def parse_values(text: str, name: str) -> list[float]:
    """``"30:90:5"`` (stop included when on the grid), ``"54.7356,70,90"`` or ``"60"``.

    Examples
    --------
    >>> parse_values("30:45:5", "alpha1"), parse_values("54.7356,70", "beta")
    ([30.0, 35.0, 40.0, 45.0], [54.7356, 70.0])
    >>> parse_values("nan", "beta")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected --beta as start:stop:step or a comma list ..., got 'nan'
    """
    text = str(text).strip()
    try:
        if "_" in text or not text.isascii():  # float() reads 1_0 and fullwidth digits
            raise ValueError
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) == 2:
                parts.append(1.0)
            start, stop, step = parts
            if step <= 0 or stop < start:
                raise ValueError
            if not all(map(math.isfinite, parts)):
                raise ValueError
            n = int(math.floor((stop - start) / step + 1e-9)) + 1
            return [round(start + i * step, 10) for i in range(n)]
        values = [float(p) for p in text.split(",") if p.strip()]
        if not all(map(math.isfinite, values)):  # nan / inf would make NaN designs silently
            raise ValueError
        return values
    except ValueError:
        raise InputError(f"Expected --{name} as start:stop:step or a comma list of degrees, "
                         f"got {text!r}") from None


#: Per-leg parameters a sweep can vary on top of the symmetric ones (degrees).
PER_LEG = tuple(f"{p}_{leg}" for p in ("alpha1", "alpha2") for leg in "ABC")


@dataclass(frozen=True)
class DesignPoint:
    """One design of the grid (angles in degrees) with a stable key for resuming.

    ``gamma_deg`` is the cone half-angle of a cone base (None: orthogonal), ``sigma0_deg`` the
    first proximal azimuth of a coaxial base (then ``gamma_deg`` is None). ``legs_deg`` holds
    per-leg overrides ``(("alpha2_B", 104.6), ...)`` of the symmetric link angles: such a
    point is a general design (each leg its own link angles, ``w_K^0`` kept in the plane of
    ``u_K`` and the symmetric ``w_K^0``).

    Examples
    --------
    >>> p = DesignPoint(50.0, 105.0, 54.7356103172, 0.0, None, (1, 1, 1))
    >>> p.key
    'a1=50.000000;a2=105.000000;b=54.735610;e=0.000000;g=orth;w=1,1,1'
    """

    alpha1_deg: float
    alpha2_deg: float
    beta_deg: float
    eta0_deg: float
    gamma_deg: float | None
    working_mode: tuple[int, int, int]
    sigma0_deg: float | None = None
    legs_deg: tuple[tuple[str, float], ...] = ()

    @cached_property
    def key(self) -> str:
        """key (formatted once per point: equality and hashing still compare the fields).

        Examples
        --------
        >>> DesignPoint(50.0, 105.0, 60.0, 0.0, 30.0, (-1, -1, -1)).key.split(";")[-2:]
        ['g=30.000000', 'w=-1,-1,-1']
        """
        if self.sigma0_deg is not None:
            g = f"coax{self.sigma0_deg:.6f}"
        else:
            g = "orth" if self.gamma_deg is None else f"{self.gamma_deg:.6f}"
        key = (f"a1={self.alpha1_deg:.6f};a2={self.alpha2_deg:.6f};b={self.beta_deg:.6f};"
               f"e={self.eta0_deg:.6f};g={g};w={','.join(map(str, self.working_mode))}")
        if self.legs_deg:
            key += ";" + ";".join(f"{n}={v:.6f}" for n, v in self.legs_deg)
        return key

    def design(self) -> Design:
        """design.

        Examples
        --------
        >>> d = DesignPoint(90.0, 90.0, 54.7356103172, 90.0, None, (1, 1, 1)).design()
        >>> round(math.degrees(d.alpha1), 6), d.name.startswith("a1=90")
        (90.0, True)
        """
        if self.sigma0_deg is not None:
            base: str | tuple[str, float] = ("coaxial", math.radians(self.sigma0_deg))
        elif self.gamma_deg is None:
            base = "orthogonal"
        else:
            base = ("cone", math.radians(self.gamma_deg))
        d = Design(math.radians(self.alpha1_deg), math.radians(self.alpha2_deg),
                   math.radians(self.beta_deg), math.radians(self.eta0_deg), base,
                   self.working_mode, name=self.key)
        if not self.legs_deg:
            return d
        a1 = np.array(d.alpha1_legs)
        a2 = np.array(d.alpha2_legs)
        for name, value in self.legs_deg:
            (a1 if name.startswith("alpha1") else a2)["ABC".index(name[-1])] = \
                math.radians(value)
        m = d.kernel_params.m
        w0 = np.cos(a1)[:, None] * d.base_axes + np.sin(a1)[:, None] * m
        return Design.from_axes(d.base_axes, w0, a2, d.platform_axes, d.working_mode,
                                symmetry_axis=d.symmetry_axis, name=self.key)


def design_grid(alpha1, alpha2, beta, eta0=(0.0,), gamma=(None,), working_modes=((1, 1, 1),),
                *, sigma0=None, per_leg=None) -> list[DesignPoint]:
    """Every combination; link angles outside (0, 180) deg are an error.

    ``sigma0`` (a list of degrees) makes every point coaxial instead of using ``gamma``;
    ``per_leg`` maps names of :data:`PER_LEG` (``"alpha2_B"``) to lists of degrees.

    Examples
    --------
    >>> pts = design_grid([50], [105], [54.7356], per_leg={"alpha2_B": [104, 106]})
    >>> [p.design().alpha2_legs.round(4).tolist()[1] for p in pts]
    [1.8151, 1.85]
    """
    per_leg = dict(per_leg or {})
    for name in per_leg:
        if name not in PER_LEG:
            raise InputError(f"Expected per_leg keys among {', '.join(PER_LEG)}, got {name!r}")
    for name, values in [("alpha1", alpha1), ("alpha2", alpha2), ("beta", beta),
                         *per_leg.items()]:
        bad = [v for v in values if not 0 < v < 180]
        if bad:
            raise InputError(f"Expected --{name} in (0, 180) deg, got {bad[0]}")
    bases = [(None, float(s)) for s in sigma0] if sigma0 is not None else \
        [(g, None) for g in gamma]
    names = sorted(per_leg)
    leg_grid = list(itertools.product(*(per_leg[n] for n in names))) if names else [()]
    return [DesignPoint(float(a1), float(a2), float(b), float(e), g, tuple(w), s,
                        tuple(zip(names, map(float, legs), strict=True)))
            for a1, a2, b, e, (g, s), w, legs in itertools.product(
                alpha1, alpha2, beta, eta0, bases, working_modes, leg_grid)]


def parse_working_modes(text: str) -> list[tuple[int, ...]]:
    """``"all"`` (the 8 modes), or ``"+++,---"`` / ``"-1,-1,-1"``.

    Examples
    --------
    >>> parse_working_modes("+++,---"), parse_working_modes("-1,1,-1")
    ([(1, 1, 1), (-1, -1, -1)], [(-1, 1, -1)])
    >>> len(parse_working_modes("all"))
    8
    """
    if text == "all":
        return [working_mode_tuple(row) for row in all_working_modes()]
    bad = InputError(f"Expected --working-mode as all, +++ style or -1,-1,-1, got {text!r}")
    if text and all(c in "+-," for c in text):
        parts = text.split(",")
        if any(len(part) != 3 for part in parts):  # "++" or "+++," is no mode
            raise bad
        return [tuple(1 if c == "+" else -1 for c in part) for part in parts]
    try:
        vals = [int(v) for v in text.split(",")]
    except ValueError:
        raise bad from None
    try:
        return [working_mode_tuple(vals, "--working-mode")]
    except InputError:
        raise bad from None

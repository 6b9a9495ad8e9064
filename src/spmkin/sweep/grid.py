"""The grid of designs of a sweep: ranges in degrees (``start:stop:step`` or lists)."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ..design import Design
from ..errors import InputError


def parse_values(text: str, name: str) -> list[float]:
    """``"30:90:5"`` (stop included when on the grid), ``"54.7356,70,90"`` or ``"60"``."""
    text = str(text).strip()
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) == 2:
                parts.append(1.0)
            start, stop, step = parts
            if step <= 0 or stop < start:
                raise ValueError
            n = int(math.floor((stop - start) / step + 1e-9)) + 1
            return [round(start + i * step, 10) for i in range(n)]
        return [float(p) for p in text.split(",") if p.strip()]
    except ValueError:
        raise InputError(f"--{name}: expected start:stop:step or a comma list of degrees, "
                         f"got {text!r}") from None


@dataclass(frozen=True)
class DesignPoint:
    """One design of the grid (angles in degrees) with a stable key for resuming."""

    alpha1_deg: float
    alpha2_deg: float
    beta_deg: float
    eta0_deg: float
    gamma_deg: float | None
    working_mode: tuple[int, int, int]

    @property
    def key(self) -> str:
        g = "orth" if self.gamma_deg is None else f"{self.gamma_deg:.6f}"
        return (f"a1={self.alpha1_deg:.6f};a2={self.alpha2_deg:.6f};b={self.beta_deg:.6f};"
                f"e={self.eta0_deg:.6f};g={g};w={','.join(map(str, self.working_mode))}")

    def design(self) -> Design:
        base = "orthogonal" if self.gamma_deg is None else ("cone", math.radians(self.gamma_deg))
        return Design(math.radians(self.alpha1_deg), math.radians(self.alpha2_deg),
                      math.radians(self.beta_deg), math.radians(self.eta0_deg), base,
                      self.working_mode, name=self.key)


def design_grid(alpha1, alpha2, beta, eta0=(0.0,), gamma=(None,), working_modes=((1, 1, 1),)
                ) -> list[DesignPoint]:
    """Every combination; link angles outside (0, 180) deg are an error."""
    for name, values in (("alpha1", alpha1), ("alpha2", alpha2), ("beta", beta)):
        bad = [v for v in values if not 0 < v < 180]
        if bad:
            raise InputError(f"--{name}: {bad[0]} deg is outside (0, 180)")
    return [DesignPoint(float(a1), float(a2), float(b), float(e), g, tuple(w))
            for a1, a2, b, e, g, w in itertools.product(alpha1, alpha2, beta, eta0, gamma,
                                                        working_modes)]


def parse_working_modes(text: str) -> list[tuple[int, int, int]]:
    """``"all"`` (the 8 modes), or ``"+++,---"`` / ``"-1,-1,-1"``."""
    if text == "all":
        return [tuple(int(s) for s in row) for row in
                np.array([[1 - 2 * ((i >> (2 - k)) & 1) for k in range(3)] for i in range(8)])]
    if all(c in "+-," for c in text):
        return [tuple(1 if c == "+" else -1 for c in part) for part in text.split(",")]
    vals = [int(v) for v in text.split(",")]
    if len(vals) != 3 or any(v not in (-1, 1) for v in vals):
        raise InputError(f"--working-mode: expected all, +++ style, or -1,-1,-1; got {text!r}")
    return [tuple(vals)]

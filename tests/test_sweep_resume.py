"""``spmkin sweep --resume``: a run resumed with the stored settings continues, one with other
settings is refused (the rows of two experiments never mix)."""

from __future__ import annotations

import pytest

import spmkin


def test_a_sweep_resumed_with_other_settings_is_refused(tmp_path):
    from spmkin.sweep.engine import run_sweep
    from spmkin.sweep.grid import design_grid
    from spmkin.sweep.metrics import SweepSpec

    pts = design_grid([50.0], [105.0], [54.7356], [-84.1551], working_modes=[(-1, -1, -1)])
    spec = SweepSpec(sensors=("theta3A",), samples=5, mle=False)
    run_sweep(pts, spec, tmp_path, workers=0)
    run_sweep(pts, spec, tmp_path, workers=0, resume=True)  # the same settings: fine
    with pytest.raises(spmkin.InputError, match="samples"):
        run_sweep(pts, SweepSpec(sensors=("theta3A",), samples=7, mle=False), tmp_path,
                  workers=0, resume=True)

"""The floating-point peak and the flop counts behind `spmkin bench`'s fraction of the peak."""

from __future__ import annotations

import pytest

from spmkin.bench.peak import FLOPS_PER_SOLVE, count_flops, flops_of_ir, fraction_of_peak


def test_flops_of_ir_weights_each_instruction():
    ir = "\n".join([
        "%1 = fadd double %a, %b",
        "%2 = fmul fast <4 x double> %u, %v",          # 4 lanes
        "%3 = call double @llvm.sqrt.f64(double %1)",
        "%4 = call <2 x double> @llvm.fma.v2f64(<2 x double> %x, <2 x double> %y, "
        "<2 x double> %z)",                              # 2 lanes x 2
        "%5 = call double @acos(double %1)",              # a libm call: 20
        "%6 = add i64 %i, 1",                             # an integer: not counted
        "%7 = fcmp olt double %1, %2",                    # a comparison: not counted
    ])
    assert flops_of_ir(ir) == 1 + 4 + 1 + 4 + 20


def test_fraction_of_peak_marks_the_lower_bounds():
    f = fraction_of_peak({name: 1e6 for name in FLOPS_PER_SOLVE} | {"other": 1.0}, 1e10)
    assert set(f) == set(FLOPS_PER_SOLVE)
    assert f["inverse_kinematics"]["lower_bound"] is False
    assert f["estimate_mle_4_sensors"]["lower_bound"] is True
    assert f["forward_kinematics"]["fraction"] == pytest.approx(
        1e6 * FLOPS_PER_SOLVE["forward_kinematics"] / 1e10)


@pytest.mark.slow  # compiles every solver afresh, one subprocess per row: 2-4 minutes
def test_flop_counts_current():
    """The stored counts are those of the code: each within 25 % of a fresh count."""
    counts = count_flops()
    for name, by_kernel in counts.items():
        # the IK's batch loop is vectorised: its per-sample twin is one lane's arithmetic
        fresh = by_kernel["ik_sample"] if name == "inverse_kinematics" else max(by_kernel.values())
        assert fresh == pytest.approx(FLOPS_PER_SOLVE[name], rel=0.25), (name, by_kernel)

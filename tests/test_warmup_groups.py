"""Every warm-up group runs (spmkin warmup and the test suite's up-front warm-up call them)."""

import pytest

from spmkin import warmup


@pytest.mark.parametrize("group", warmup.GROUPS)
def test_every_group_runs(group):
    assert warmup.run_group(group) >= 0.0

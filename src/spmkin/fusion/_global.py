"""Moved to :mod:`spmkin._kernels.global_search`; this name stays only for
tests/test_fusion_global.py, which reads two of its layout constants (to be dropped when that
test imports them from the kernel layer)."""

from .._kernels.global_search import A_SEARCHED, P_GATE

__all__ = ["A_SEARCHED", "P_GATE"]

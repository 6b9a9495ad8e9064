"""A fixed sample of rotations, uniform over SO(3), shared by tests, benches and presets."""

from __future__ import annotations

import numpy as np


def sample_rotations() -> np.ndarray:
    """4096 fixed pseudo-random rotations (n, 3, 3), uniform over SO(3) (unit quaternions from
    normal samples, seed 0); computed once, read-only.

    Examples
    --------
    >>> R = sample_rotations()
    >>> R.shape, bool(np.allclose(R[7] @ R[7].T, np.eye(3)))
    ((4096, 3, 3), True)
    """
    global _SAMPLE
    if _SAMPLE is None:
        q = np.random.default_rng(0).normal(size=(4096, 4))
        w, xq, yq, zq = (q / np.linalg.norm(q, axis=1, keepdims=True)).T
        R = np.empty((len(w), 3, 3))
        R[:, 0, 0] = 1 - 2 * (yq * yq + zq * zq)
        R[:, 0, 1] = 2 * (xq * yq - zq * w)
        R[:, 0, 2] = 2 * (xq * zq + yq * w)
        R[:, 1, 0] = 2 * (xq * yq + zq * w)
        R[:, 1, 1] = 1 - 2 * (xq * xq + zq * zq)
        R[:, 1, 2] = 2 * (yq * zq - xq * w)
        R[:, 2, 0] = 2 * (xq * zq - yq * w)
        R[:, 2, 1] = 2 * (yq * zq + xq * w)
        R[:, 2, 2] = 1 - 2 * (xq * xq + yq * yq)
        R.setflags(write=False)
        _SAMPLE = R
    return _SAMPLE


_SAMPLE: np.ndarray | None = None

"""The packed design parameters handed to every kernel: the layout, defined once.

A :class:`spmkin.design.KernelParams` carries, besides its named arrays, all of them packed in
one float array (one argument per kernel call, cheap to pass). :func:`pack` builds it and
:func:`unpack` (compiled, inlined) gives the views back; both follow :data:`LAYOUT`.
"""

from __future__ import annotations

import numpy as np

from .jit import inline_kernel

#: The packed parameters, in order: name and shape of each block (see ``KernelParams``).
LAYOUT = (
    ("u", (3, 3)),  # row K = u_K
    ("m", (3, 3)),  # row K = m_K
    ("um", (3, 3)),  # row K = u_K x m_K
    ("v_platform", (3, 3)),  # row K = v_K^P
    ("link", (3, 4)),  # cos/sin alpha1_K, cos/sin alpha2_K
    ("working_mode", (3,)),  # +-1 per leg
    ("platform_pairs", (3, 6)),  # per leading leg L
    ("platform_frames", (3, 3, 3)),  # per leading leg L
)


def _offsets() -> tuple[int, ...]:
    out = [0]
    for _name, shape in LAYOUT:
        out.append(out[-1] + int(np.prod(shape)))
    return tuple(out)


#: Start of each block of :data:`LAYOUT` in the packed array, and its total size last.
OFFSETS = _offsets()
PACKED_SIZE = OFFSETS[-1]
# the offsets as module constants, frozen into the compiled unpack
_U, _M, _UM, _VP, _LINK, _WM, _PAIRS, _FRAMES, _END = OFFSETS


def pack(*arrays: np.ndarray) -> np.ndarray:
    """The packed array of the blocks of :data:`LAYOUT` (given in its order).

    Examples
    --------
    >>> import numpy as np
    >>> blocks = [np.zeros(shape) for _name, shape in LAYOUT]
    >>> pack(*blocks).shape == (PACKED_SIZE,)
    True
    """
    if len(arrays) != len(LAYOUT):
        raise ValueError(f"Expected {len(LAYOUT)} blocks ({', '.join(n for n, _ in LAYOUT)}), "
                         f"got {len(arrays)}")
    for (name, shape), a in zip(LAYOUT, arrays, strict=True):
        if np.shape(a) != shape:
            raise ValueError(f"Expected {name} of shape {shape}, got {np.shape(a)}")
    return np.concatenate([np.asarray(a, dtype=float).ravel() for a in arrays])


@inline_kernel
def unpack(P):
    """Views of the packed design parameters: u, m, um, v_platform (3, 3); link (3, 4) per leg;
    working_mode (3,); pairs (3, 6); frames (3, 3, 3) (see :data:`LAYOUT`).

    Examples
    --------
    >>> import spmkin
    >>> P = spmkin.Design.preset("haptic").kernel_params.packed
    >>> [a.shape for a in unpack(P)][4:]
    [(3, 4), (3,), (3, 6), (3, 3, 3)]
    """
    return (P[_U:_M].reshape(3, 3), P[_M:_UM].reshape(3, 3), P[_UM:_VP].reshape(3, 3),
            P[_VP:_LINK].reshape(3, 3), P[_LINK:_WM].reshape(3, 4), P[_WM:_PAIRS],
            P[_PAIRS:_FRAMES].reshape(3, 6), P[_FRAMES:_END].reshape(3, 3, 3))


__all__ = ["LAYOUT", "OFFSETS", "PACKED_SIZE", "pack", "unpack"]

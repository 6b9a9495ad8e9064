"""Loop-closure equations of the SPM in the angles of a leading leg (the paper's section 2).

Take a leading leg L (A in the paper) and its two passive angles ``x = theta2_L`` and
``y = theta3_L``. Given the three actuated angles, ``w_L`` is known, ``x`` places ``v_L`` on the
cone about ``w_L`` and ``y`` places the platform about ``v_L``; leg L closes by construction.
The closures of the two other legs (the input/output equations of the spherical four-bar
chains L2-L3-M3-M2 and L3-L2-N2-N3, paper eqs. (1)-(2)) are each

    sum_ij E[k, i, j] bx_i by_j = 0,   bx = (1, cos x, sin x),  by = (1, cos y, sin y),

bilinear in the trigonometric bases of ``x`` and ``y``. Fixing ``x`` gives the paper's
``L_k cos(y) + M_k sin(y) + N_k = 0`` (eq. 1-2), fixing ``y`` its eq. (12). The paper's
``xi`` and ``sigma`` are ``x`` and ``y`` up to constant offsets (eq. 10).

Frame at ``w_L``: ``a1 = n(u_L, w_L)``, ``a2 = w_L x a1``; then ``p = n(w_L, v_L) = cos x a1 +
sin x a2``, ``v_L = cos(alpha2) w_L + sin(alpha2) (p x w_L)``, ``t = p x v_L`` and
``n(v_L, v_L+1) = cos y p - sin y t``.

Examples
--------
The joint angles of a pose (from the inverse kinematics) close both equations:

>>> import math, numpy as np, spmkin
>>> d = spmkin.Design.preset("as_built_haptic")
>>> p = d.kernel_params
>>> ik = spmkin.inverse_kinematics(d, spmkin.rotation_from_euler(*np.radians([150, 45, 60])))
>>> x, y = float(ik.theta2[0]), float(ik.theta3[0])
>>> frame, E = np.empty((3, 3)), np.empty((2, 3, 3))
>>> io_coefficients(p.u, p.m, p.um, p.link, p.platform_pairs, 0, tuple(ik.theta1), frame, E)
>>> [abs(io_residual(E, k, math.cos(x), math.sin(x), math.cos(y), math.sin(y))[0]) < 1e-12
...  for k in range(2)]
[True, True]
"""

from __future__ import annotations

from ._kernels.closure import (
    closure_residual,
    equations_at_x,
    equations_at_y,
    io_coefficients,
    io_residual,
    leading_frame,
    rotation_from_leading,
    store_rotation,
)

__all__ = ["leading_frame", "io_coefficients", "io_residual", "rotation_from_leading",
           "closure_residual", "store_rotation", "equations_at_x", "equations_at_y"]

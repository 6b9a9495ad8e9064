"""3D drawings of the SPM (paper Figs. 1 and 3): base axes, the legs' links as arcs on the
unit sphere, and the platform."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from ..design import Design
from ..errors import UnreachableError
from ..inverse import inverse_kinematics
from ..jacobians import joint_axes
from ..rotations import euler_from_rotation
from .style import LEG_COLORS


def arc(a: np.ndarray, b: np.ndarray, radius: float = 1.0, n: int = 40) -> np.ndarray:
    """Points (n, 3) of the great-circle arc from unit vector a to unit vector b."""
    omega = math.acos(float(np.clip(a @ b, -1.0, 1.0)))
    if omega < 1e-9:
        return np.stack([a] * n) * radius
    t = np.linspace(0.0, 1.0, n)[:, None]
    return radius * (np.sin((1 - t) * omega) * a + np.sin(t * omega) * b) / math.sin(omega)


def draw_mechanism(ax, design: Design, R: np.ndarray, theta1=None, color=None, alpha=1.0,
                   label=None, show_axes=True) -> None:
    """Draw one configuration on a 3D axes. ``color`` None colours the legs A, B, C apart."""
    if theta1 is None:
        ik = inverse_kinematics(design, R)
        if not ik.ok:
            raise UnreachableError(f"cannot draw an unreachable pose: {ik.reason}")
        theta1 = ik.theta1
    u, w, v = (np.asarray(x) for x in joint_axes(design, R, theta1))
    for k in range(3):
        c = color or LEG_COLORS[k]
        if show_axes:
            ax.plot(*np.stack([np.zeros(3), 1.35 * u[k]]).T, color="0.25", lw=2.5, alpha=alpha)
            ax.text(*(1.45 * u[k]), 'u' + 'ABC'[k], fontsize=9,
                    color="0.25")
        ax.plot(*arc(u[k], w[k], 1.0).T, color=c, lw=3.0, alpha=alpha)        # proximal
        ax.plot(*arc(w[k], v[k], 0.92).T, color=c, lw=2.0, alpha=alpha, ls="-")  # distal
        ax.plot(*np.stack([0.92 * w[k], 1.0 * w[k]]).T, color=c, lw=1.0, alpha=alpha)
        for p, size in ((u[k], 30), (w[k], 22), (0.92 * v[k], 22)):
            ax.scatter(*p, color=c, s=size, alpha=alpha, depthshade=False)
    tri = 0.92 * np.vstack([v, v[:1]])
    ax.plot(*tri.T, color=color or "0.1", lw=1.5, alpha=alpha, label=label)
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    ax.add_collection3d(Poly3DCollection([0.92 * v], facecolor=color or "0.6",
                                         alpha=0.18 * alpha, edgecolor="none"))
    zp = np.asarray(R) @ np.array([0.0, 0.0, 1.0])
    ax.plot(*np.stack([np.zeros(3), 1.2 * zp]).T, color=color or "0.1", lw=1.2, ls="--",
            alpha=alpha)


def _sphere(ax) -> None:
    uu, vv = np.meshgrid(np.linspace(0, 2 * np.pi, 37), np.linspace(0, np.pi, 19))
    ax.plot_wireframe(np.cos(uu) * np.sin(vv), np.sin(uu) * np.sin(vv), np.cos(vv),
                      color="0.85", lw=0.4)
    ax.set_box_aspect((1, 1, 1))
    lim = 1.25
    ax.set(xlim=(-lim, lim), ylim=(-lim, lim), zlim=(-lim, lim))
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")


def figure_mechanism(design: Design, rotations, labels=None, colors=None, title=None,
                     elev: float = 22.0, azim: float = 35.0) -> Figure:
    """A figure with one or several configurations of ``design`` overlaid."""
    rotations = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    fig = Figure(figsize=(6.4, 6.0), dpi=130)
    ax = fig.add_subplot(projection="3d")
    _sphere(ax)
    for i, R in enumerate(rotations):
        draw_mechanism(ax, design, R, color=None if colors is None else colors[i],
                       label=None if labels is None else labels[i], show_axes=(i == 0),
                       alpha=1.0 if len(rotations) == 1 else 0.85)
    if labels is not None:
        ax.legend(loc="upper left", fontsize=9)
    if title is None:
        psi, theta, phi = np.degrees(euler_from_rotation(rotations[0]))
        title = (f"{design.name}: psi = {psi:.1f} deg, theta = {theta:.1f} deg, "
                 f"phi = {phi:.1f} deg")
    ax.set_title(title, fontsize=11)
    ax.view_init(elev=elev, azim=azim)
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.02, top=0.94)
    return fig

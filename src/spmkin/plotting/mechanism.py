"""3D drawings of the SPM (paper Figs. 1 and 3): base axes, the legs' links as arcs on the
unit sphere, and the platform."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, cast

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..design import Design
from ..errors import UnreachableError
from ..inverse import inverse_kinematics
from ..jacobians import joint_axes
from ..rotations import euler_from_rotation
from .style import LEG_COLORS, apply_style

if TYPE_CHECKING:
    from mpl_toolkits.mplot3d import Axes3D

#: Markers of the joints in the drawings (actuated, first passive, second passive).
JOINT_MARKERS = {1: "o", 2: "s", 3: "^"}
#: Labels sit on a white box so no line crosses their text.
_LABEL_BOX = {"facecolor": "white", "edgecolor": "none", "alpha": 0.85, "pad": 1.5}


def arc(a: np.ndarray, b: np.ndarray, radius: float = 1.0, n: int = 40) -> np.ndarray:
    """Points (n, 3) of the great-circle arc from unit vector a to unit vector b.

    Examples
    --------
    >>> pts = arc(np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), n=3)
    >>> np.round(pts, 6).tolist()
    [[1.0, 0.0, 0.0], [0.707107, 0.707107, 0.0], [0.0, 1.0, 0.0]]
    """
    omega = math.acos(float(np.clip(a @ b, -1.0, 1.0)))
    if omega < 1e-9:
        return np.stack([a] * n) * radius
    t = np.linspace(0.0, 1.0, n)[:, None]
    return radius * (np.sin((1 - t) * omega) * a + np.sin(t * omega) * b) / math.sin(omega)


def draw_mechanism(ax, design: Design, R: np.ndarray, theta1=None, color=None, alpha=1.0,
                   label=None, show_axes=True, sensor: str | None = None,
                   label_sensor: bool = True) -> None:
    """Draw one configuration on a 3D axes. ``color`` None colours the legs A, B, C apart
    (leg palette); joints are marked by kind (circle actuated, square first passive, triangle
    second passive) and ``sensor`` (a passive joint name) gets a ring: the 4th sensor.

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> ax = Figure().add_subplot(projection="3d")
    >>> draw_mechanism(ax, d, d.central_rotation(0.5), sensor="theta3A")
    >>> len(ax.lines) > 6  # links, axes and joint markers
    True
    """
    if theta1 is None:
        ik = inverse_kinematics(design, R)
        if not ik.ok:
            raise UnreachableError(f"cannot draw an unreachable pose: {ik.reason}")
        theta1 = ik.theta1
    u, w, v = (np.asarray(x) for x in joint_axes(design, R, theta1))
    coaxial = design.is_coaxial
    for k in range(3):
        c = color or LEG_COLORS[k]
        if show_axes and not (coaxial and k > 0):
            ax.plot(*np.stack([np.zeros(3), 1.35 * u[k]]).T, color="0.25", lw=2.5, alpha=alpha)
            ax.text(*(1.5 * u[k]), "uA = uB = uC (coaxial)" if coaxial else "u" + "ABC"[k],
                    fontsize=10, color="0.15", bbox=_LABEL_BOX, zorder=10)
        ax.plot(*arc(u[k], w[k], 1.0).T, color=c, lw=3.0, alpha=alpha)        # proximal
        ax.plot(*arc(w[k], v[k], 0.92).T, color=c, lw=1.2, alpha=alpha, ls="-")  # distal
        ax.plot(*np.stack([0.92 * w[k], 1.0 * w[k]]).T, color=c, lw=1.0, alpha=alpha)
        for joint, p, size in ((1, u[k], 34), (2, w[k], 34), (3, 0.92 * v[k], 40)):
            ax.scatter(*p, color=c, s=size, alpha=alpha, depthshade=False,
                       marker=JOINT_MARKERS[joint], edgecolors="k", linewidths=0.5)
    if sensor is not None:
        joint, k = int(sensor[5]), "ABC".index(sensor[6])
        p = w[k] if joint == 2 else 0.92 * v[k]
        ax.scatter(*p, s=150, facecolors="none", edgecolors="k", linewidths=1.8,
                   depthshade=False)
        if label_sensor:
            tip = p + 0.42 * p / max(float(np.linalg.norm(p)), 1e-9) + np.array([0, 0, 0.12])
            ax.plot(*np.stack([p, tip]).T, color="k", lw=0.8)
            ax.text(*tip, f"4th sensor: {sensor}", fontsize=10, color="k", ha="center",
                    va="bottom", bbox=_LABEL_BOX, zorder=10)
    tri = 0.92 * np.vstack([v, v[:1]])
    ax.plot(*tri.T, color=color or "0.1", lw=1.5, alpha=alpha, label=label)
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # matplotlib's 3-D toolkit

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


def _key_handles(sensor: str | None, legs: bool):
    h = []
    if legs:
        h += [Line2D([], [], color=c, lw=3, label=f"leg {k}")
              for k, c in zip("ABC", LEG_COLORS, strict=True)]
    h += [Line2D([], [], color="0.3", lw=3.0, label="thick arc: proximal link (u_K to w_K)"),
          Line2D([], [], color="0.3", lw=1.2, label="thin arc: distal link (w_K to v_K)"),
          Line2D([], [], ls="", marker=JOINT_MARKERS[1], color="0.5", mec="k",
                 label="actuated joint (theta1K, sensor)"),
          Line2D([], [], ls="", marker=JOINT_MARKERS[2], color="0.5", mec="k",
                 label="1st passive joint (theta2K)"),
          Line2D([], [], ls="", marker=JOINT_MARKERS[3], color="0.5", mec="k",
                 label="2nd passive joint (theta3K)")]
    if sensor is not None:
        h.append(Line2D([], [], ls="", marker="o", ms=13, mfc="none", mec="k", mew=2,
                        label=f"4th sensor ({sensor})"))
    return h


def figure_mechanism(design: Design, rotations, labels=None, colors=None, title=None,
                     elev: float = 22.0, azim: float = 35.0,
                     sensor: str | None = None) -> Figure:
    """A figure with one or several configurations of ``design`` overlaid, with a key of the
    legs (leg palette) and of the joints; ``sensor`` marks the 4th sensor's joint.

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> fig = figure_mechanism(d, [d.central_rotation(0.5)], labels=["home"], colors=["C0"],
    ...                        title="haptic")
    >>> fig.axes[0].name
    '3d'
    """
    rotations = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    fig = Figure(figsize=(8.4, 6.0), dpi=130)
    # a "3d" projection makes Axes3D axes; add_axes is typed as returning plain Axes
    ax = cast("Axes3D", fig.add_axes((0.0, 0.02, 0.68, 0.92), projection="3d"))
    _sphere(ax)
    for i, R in enumerate(rotations):
        draw_mechanism(ax, design, R, color=None if colors is None else colors[i],
                       label=None if labels is None else labels[i], show_axes=(i == 0),
                       alpha=1.0 if len(rotations) == 1 else 0.85,
                       sensor=sensor if i == 0 else None, label_sensor=False)
    handles = _key_handles(sensor, legs=colors is None)
    if labels is not None:  # without colours the legs are coloured apart: a neutral key line
        key = colors if colors is not None else ["#444444"] * len(labels)
        handles = [Line2D([], [], color=c, lw=2, label=lab)
                   for c, lab in zip(key, labels, strict=False)] + handles
    fig.legend(handles=handles, loc="center left", bbox_to_anchor=(0.67, 0.5), fontsize=9,
               frameon=False)
    if title is None:
        psi, theta, phi = np.degrees(euler_from_rotation(rotations[0]))
        title = (f"{design.name}: psi = {psi:.1f} deg, theta = {theta:.1f} deg, "
                 f"phi = {phi:.1f} deg")
    ax.set_title(title, fontsize=11)
    ax.view_init(elev=elev, azim=azim)
    if sensor is not None:
        _label_sensor(ax, design, rotations[0], sensor)
    return fig


def _label_sensor(ax, design: Design, R: np.ndarray, sensor: str) -> None:
    """The 4th sensor's label, in the picture's plane, pointing at its joint from the side
    with no other joint (its leader line and text cross no marker)."""
    from mpl_toolkits.mplot3d import proj3d  # matplotlib's 3-D toolkit

    u, w, v = (np.asarray(x) for x in joint_axes(design, R))
    joint, k = int(sensor[5]), "ABC".index(sensor[6])
    target = w[k] if joint == 2 else 0.92 * v[k]
    M = ax.get_proj()
    xy = np.array(proj3d.proj_transform(*target, M)[:2])
    pts = np.array([proj3d.proj_transform(*p, M)[:2]
                    for p in list(u) + list(w) + list(0.92 * v) + list(1.5 * u)])
    away = xy - pts[np.linalg.norm(pts - xy, axis=1) > 1e-9].mean(axis=0)
    away = away / max(float(np.linalg.norm(away)), 1e-12)
    ax.annotate(f"4th sensor: {sensor}", xy=tuple(xy), xytext=tuple(70 * away),
                textcoords="offset points", fontsize=10, ha="center", va="center",
                bbox=_LABEL_BOX, zorder=10,
                arrowprops={"arrowstyle": "-", "lw": 0.9, "color": "k",
                            "shrinkA": 2, "shrinkB": 9})


def figure_singular_joints(design: Design, phi_center: float = 50 * math.pi / 180,
                           half_range: float = 10 * math.pi / 180, n: int = 201) -> Figure:
    """The key fact of the central singularity: the actuated angles (left) hardly change while
    phi sweeps +-``half_range`` about the singular self-rotation; the passive joints (right) do.
    Changes are relative to their value at ``phi_center`` (deg).

    Examples
    --------
    >>> fig = figure_singular_joints(Design.preset("haptic"), n=21)
    >>> len(fig.axes)
    2
    """
    phi = np.linspace(phi_center - half_range, phi_center + half_range, n)
    ik = inverse_kinematics(design, design.central_rotation(phi))
    ik0 = inverse_kinematics(design, design.central_rotation(phi_center))
    fig = Figure(figsize=(9.0, 4.4), dpi=130)
    ax1, ax2 = fig.subplots(1, 2)
    x = np.degrees(phi)

    def d(a, a0):
        return np.degrees((a - a0 + np.pi) % (2 * np.pi) - np.pi)

    for k in range(3):
        ax1.plot(x, d(ik.theta1[:, k], ik0.theta1[k]), color=LEG_COLORS[k],
                 lw=2.5 - 0.7 * k, ls=("-", "--", ":")[k], label=f"theta1{'ABC'[k]}")
        ax2.plot(x, d(ik.theta2[:, k], ik0.theta2[k]), color=LEG_COLORS[k], lw=1.5, ls="--",
                 label=f"theta2{'ABC'[k]}")
        ax2.plot(x, d(ik.theta3[:, k], ik0.theta3[k]), color=LEG_COLORS[k], lw=1.5,
                 label=f"theta3{'ABC'[k]}")
    ax1.set_ylim(-12, 12)
    ax2.set_ylim(-12, 12)
    for ax, what in ((ax1, "actuated joints (the 3-sensor FKM's input)"),
                     (ax2, "passive joints (where a 4th sensor can go)")):
        ax.axvline(np.degrees(phi_center), color="0.4", ls=":", lw=1)
        ax.set_xlabel("self-rotation phi (deg), central position")
        ax.set_title(what, fontsize=10)
    ax1.set_ylabel(f"change from phi = {np.degrees(phi_center):.0f} deg (deg)")
    ax1.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncols=3,
               frameon=False)
    ax2.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncols=3,
               frameon=False)

    apply_style(fig)
    fig.tight_layout()
    return fig

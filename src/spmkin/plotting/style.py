"""Two palettes shared by every figure: one for estimators, one for legs (never mixed).

Estimators: the 3-sensor FKM red, case 1 (theta2A) orange, case 2 (theta3A) blue, maximum
likelihood with 4 sensors green, 5 brown, 9 navy (three hues, not three greens), the bound
grey. Legs A, B, C: purple, brown, magenta; a figure that
compares placements colours a sensor by its leg and tells the joint by hatching
(first passive joint hatched, second plain).
"""

from __future__ import annotations

ESTIMATOR_COLORS = {
    "fk3": "#d62728",      # red: 3 sensors
    "theta2A": "#ff7f0e",  # orange: case 1
    "theta3A": "#1f77b4",  # blue: case 2
    "theta2B": "#bcbd22",
    "theta2C": "#8c564b",
    "theta3B": "#17becf",
    "theta3C": "#9467bd",
    "mle4": "#2ca02c",     # green: maximum likelihood, 4 sensors
    "mle5": "#8c510a",     # brown: maximum likelihood, 5 sensors
    "mle9": "#000080",     # navy: maximum likelihood, every sensor
    "tracker4": "#2ca02c",  # green: tracker (MLE, 4 sensors)
    "crb4": "#7f7f7f",     # grey: bound
    "truth": "#000000",
}
#: Legs A, B, C (mechanism drawings, placement charts): disjoint from the estimator colours.
LEG_COLORS = ("#6a3d9a", "#b15928", "#e7298a")
#: Hatch of a placement bar by passive joint (2: first passive joint, 3: second).
JOINT_HATCH = {2: "///", 3: ""}


def estimator_color(key: str) -> str:
    """The colour of an estimator key (``"mle5"``, ``"truth"``, ...); grey if unknown.

    Examples
    --------
    >>> estimator_color("truth"), estimator_color("unknown")
    ('#000000', '#444444')
    """
    return ESTIMATOR_COLORS.get(key, "#444444")


def leg_color(sensor_or_leg: str) -> str:
    """Colour of a leg "A"/"B"/"C" or of a sensor name's leg ("theta3C" -> leg C).

    Examples
    --------
    >>> leg_color("theta3C") == leg_color("C") == LEG_COLORS[2]
    True
    """
    return LEG_COLORS["ABC".index(sensor_or_leg[-1])]


def apply_style(fig) -> None:
    """Small tick labels and a light grid on every 2-D axis of ``fig``.

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> fig = Figure()
    >>> ax = fig.add_subplot()
    >>> apply_style(fig)
    >>> ax.xaxis.get_tick_params()["labelsize"]
    9
    """
    for ax in fig.axes:
        ax.tick_params(labelsize=9)
        if hasattr(ax, "grid") and ax.name != "3d":
            ax.grid(True, alpha=0.3)

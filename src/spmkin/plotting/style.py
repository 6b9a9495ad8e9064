"""One colour per estimator and per leg, shared by every figure."""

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
    "mle5": "#006400",
    "tracker4": "#2ca02c",  # green: tracker (MLE, 4 sensors)
    "crb4": "#7f7f7f",     # grey: bound
    "truth": "#000000",
}
LEG_COLORS = ("#1f77b4", "#2ca02c", "#d62728")


def estimator_color(key: str) -> str:
    return ESTIMATOR_COLORS.get(key, "#444444")


def apply_style(fig) -> None:
    for ax in fig.axes:
        ax.tick_params(labelsize=9)
        if hasattr(ax, "grid") and ax.name != "3d":
            ax.grid(True, alpha=0.3)

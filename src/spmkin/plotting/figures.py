"""Figures of the studies (paper Figs. 2, 5 and 6b, and the sensor-placement chart)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..studies.accuracy import AccuracyResult, empirical_cdf
from ..studies.maps import NEAR_PARALLEL, NEAR_SERIAL, MapResult
from ..studies.trajectory import TrajectoryResult
from .style import apply_style, estimator_color


def figure_cdf(result: AccuracyResult, keys, title: str, metric: str = "phi",
               threshold_deg: float = 0.1) -> Figure:
    """Empirical CDFs of an error metric ("phi" or "geodesic") for the given estimators."""
    fig = Figure(figsize=(6.4, 4.4), dpi=130)
    ax = fig.add_subplot()
    for key in keys:
        err = result.errors[key]
        e = err.phi_error if metric == "phi" else err.geodesic_error
        x, y = empirical_cdf(np.degrees(e))
        ax.step(np.concatenate([[0.0], x]), np.concatenate([[0.0], y]), where="post",
                color=estimator_color(key), lw=2, label=err.estimator.label)
    ax.axvline(threshold_deg, color="0.3", ls=":", lw=1)
    ax.axhline(0.9, color="0.3", ls=":", lw=1)
    ax.set_xscale("log")
    ax.set_xlim(1e-3, None)
    ax.set_ylim(0, 1.02)
    what = "self-rotation error |phi_est - phi| (deg)" if metric == "phi" else \
        "geodesic error (deg)"
    ax.set_xlabel(what)
    ax.set_ylabel("fraction of samples (CDF)")
    ax.set_title(title, fontsize=11)
    ax.legend(fontsize=8, loc="upper left")
    apply_style(fig)
    fig.tight_layout()
    return fig


def figure_placement(table: list[dict], title: str) -> Figure:
    """p50 and p90 geodesic error of each 4th-sensor placement (and any other estimator)."""
    fig = Figure(figsize=(6.8, 4.0), dpi=130)
    ax = fig.add_subplot()
    names = [row["estimator"] for row in table]
    x = np.arange(len(names))
    p50 = [row["geodesic_p50_deg"] for row in table]
    p90 = [row["geodesic_p90_deg"] for row in table]
    colors = [estimator_color(n) for n in names]
    ax.bar(x - 0.2, p50, 0.4, color=colors, alpha=0.45, hatch="//", edgecolor="0.3",
           label="median")
    ax.bar(x + 0.2, p90, 0.4, color=colors, edgecolor="0.3", label="90th percentile")
    ax.set_xticks(x, names, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("geodesic error (deg)")
    ax.set_ylim(0, None)
    ax.set_title(title, fontsize=11)
    ax.legend(fontsize=8)
    apply_style(fig)
    fig.tight_layout()
    return fig


def figure_maps(result: MapResult) -> Figure:
    """eta and eta_A over (psi, theta), with unreachable and near-singular regions marked."""
    fig = Figure(figsize=(11.0, 4.6), dpi=130)
    psi = np.degrees(result.psi)
    theta = np.degrees(result.theta)
    panels = ((result.eta, "dexterity eta = 1/cond(J)"),
              (result.eta_A, "parallel dexterity eta_A = 1/cond(A)"))
    for i, (values, name) in enumerate(panels):
        ax = fig.add_subplot(1, 2, i + 1)
        mesh = ax.pcolormesh(psi, theta, values, cmap="viridis", vmin=0, vmax=1, shading="auto")
        fig.colorbar(mesh, ax=ax, label=name.split(" = ")[0])
        ax.contourf(psi, theta, (~result.reachable).astype(float), levels=[0.5, 1.5],
                    colors=["0.8"], hatches=["//"])
        if result.near_parallel.any():
            ax.contour(psi, theta, np.nan_to_num(result.eta_A, nan=1.0), levels=[NEAR_PARALLEL],
                       colors=["red"], linewidths=1.2)
        if result.near_serial.any():
            ax.contour(psi, theta, np.nan_to_num(result.serial, nan=1.0), levels=[NEAR_SERIAL],
                       colors=["orange"], linewidths=1.2, linestyles="--")
        ax.set_xlabel("psi (deg)")
        ax.set_ylabel("theta (deg)")
        ax.set_title(f"{name}\n{result.design.name}, phi = {np.degrees(result.phi):.0f} deg",
                     fontsize=10)
    fig.text(0.5, 0.005, "hatched grey: unreachable in the working mode; red: eta_A = "
             f"{NEAR_PARALLEL} (near a parallel singularity); orange dashed: serial measure = "
             f"{NEAR_SERIAL}", ha="center", fontsize=8)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    return fig


def figure_condition_maps(result: MapResult, sensors=("theta2A", "theta3A")) -> Figure:
    """Where each redundant closed form is well posed: its condition over (psi, theta)."""
    fig = Figure(figsize=(5.5 * len(sensors), 4.4), dpi=130)
    psi = np.degrees(result.psi)
    theta = np.degrees(result.theta)
    for i, sensor in enumerate(sensors):
        ax = fig.add_subplot(1, len(sensors), i + 1)
        mesh = ax.pcolormesh(psi, theta, result.condition[sensor], cmap="magma", vmin=0, vmax=1,
                             shading="auto")
        fig.colorbar(mesh, ax=ax, label="condition of the 2x2 system")
        ax.set_xlabel("psi (deg)")
        ax.set_ylabel("theta (deg)")
        ax.set_title(f"closed form with {sensor}, phi = {np.degrees(result.phi):.0f} deg",
                     fontsize=10)
    fig.tight_layout()
    return fig


def figure_trajectory(result: TrajectoryResult) -> Figure:
    """Estimated phi against the true phi along the sweep, and the geodesic error."""
    fig = Figure(figsize=(7.5, 6.0), dpi=130)
    ax, ax2 = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    t = np.arange(result.phi_true.size)
    ax.plot(t, np.degrees(result.phi_true), color="k", lw=2.5, label="true phi")
    for key, track in result.tracks.items():
        ax.plot(t, np.degrees(track.phi), color=estimator_color(key), lw=1.2,
                label=track.estimator.label)
        ax2.semilogy(t, np.degrees(np.maximum(track.geodesic_error, 1e-6)),
                     color=estimator_color(key), lw=1.0)
    ax.axhline(50, color="0.4", ls=":", lw=1)
    ax.set_ylabel("self-rotation phi (deg)")
    ax.set_title(f"{result.design.name}: phi swept through the central singularity "
                 f"(sigma = {np.degrees(result.sigma):.3g} deg)", fontsize=10)
    ax.legend(fontsize=8, loc="best")
    ax2.set_ylabel("geodesic error (deg)")
    ax2.set_xlabel("sample")
    apply_style(fig)
    fig.tight_layout()
    return fig


def figure_breakdown(result: MapResult) -> Figure:
    """Where each solver breaks down: the error gain of the bound (log scale) for the 3-sensor
    FKM and for 4 sensors, and the condition of the two closed forms."""
    from matplotlib.colors import LogNorm

    fig = Figure(figsize=(11.0, 8.6), dpi=130)
    psi = np.degrees(result.psi)
    theta = np.degrees(result.theta)
    panels = [("gain", "3 sensors"), ("gain", "4 sensors: theta3A"),
              ("condition", "theta2A"), ("condition", "theta3A")]
    for i, (kind, key) in enumerate(panels):
        ax = fig.add_subplot(2, 2, i + 1)
        if kind == "gain":
            values = np.clip(result.gain[key], 1.0, 1e4)
            mesh = ax.pcolormesh(psi, theta, values, cmap="inferno_r", shading="auto",
                                 norm=LogNorm(1.0, 1e4))
            fig.colorbar(mesh, ax=ax, label="RMS error / sensor sigma (bound)")
            ax.set_title(f"error gain of the bound, {key}", fontsize=10)
        else:
            mesh = ax.pcolormesh(psi, theta, result.condition[key], cmap="magma", vmin=0,
                                 vmax=1, shading="auto")
            fig.colorbar(mesh, ax=ax, label="condition")
            ax.set_title(f"closed form with {key}: condition of its 2x2 system", fontsize=10)
        ax.set_xlabel("psi (deg)")
        ax.set_ylabel("theta (deg)")
    fig.suptitle(f"{result.design.name}: where each solver breaks down, phi = "
                 f"{np.degrees(result.phi):.0f} deg", fontsize=11)
    fig.tight_layout()
    return fig

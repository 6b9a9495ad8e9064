"""Figures of the studies (paper Figs. 2, 5 and 6b, the placement chart, the workspace maps).

Rules every figure follows: legends outside the data (below or beside the axes); the
estimator palette for estimators and the leg palette for legs
(:mod:`spmkin.plotting.style`); heat maps rasterised (an SVG stays small); 95 % bands or
error bars wherever a Monte Carlo number is shown.
"""

from __future__ import annotations

import numpy as np
from matplotlib import patheffects
from matplotlib.colors import ListedColormap, LogNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from ..plotting.style import JOINT_HATCH, apply_style, estimator_color, leg_color
from .accuracy import AccuracyResult
from .maps import NEAR_PARALLEL, NEAR_SERIAL, MapResult
from .stats import cdf_band
from .trajectory import TrajectoryResult

TASK_CONE_DEG = 26.0


def _legend_below(fig, ax_or_handles, ncols: int = 2, y: float = 0.0, fontsize: int = 9):
    if isinstance(ax_or_handles, list):
        handles = ax_or_handles
    else:
        handles, _ = ax_or_handles.get_legend_handles_labels()
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, y), ncols=ncols,
               fontsize=fontsize, frameon=False)


def _cdf_panel(ax, result: AccuracyResult, keys, metric: str, threshold_deg: float | None,
               band: bool = True) -> None:
    top = 0.0
    for key in keys:
        err = result.errors[key]
        e = np.degrees(err.phi_error if metric == "phi" else err.geodesic_error)
        top = max(top, float(np.nanmax(np.where(np.isfinite(e), e, np.nan), initial=0.0)))
    top = min(max(3.0 * top, 0.3), 200.0)
    x = np.logspace(-3, np.log10(top), 400)
    styles = ("-", "--", "-.", ":")
    for i, key in enumerate(keys):
        err = result.errors[key]
        e = np.degrees(err.phi_error if metric == "phi" else err.geodesic_error)
        c = estimator_color(key)
        F, lo, hi = cdf_band(e, x)
        if band:
            ax.fill_between(x, lo, hi, color=c, alpha=0.22, lw=0, step="post")
        ax.step(x, F, where="post", color=c, lw=1.8, ls=styles[i % len(styles)],
                label=err.estimator.label)
    if threshold_deg is not None:
        ax.axvline(threshold_deg, color="0.3", ls=":", lw=1)
    ax.axhline(0.9, color="0.3", ls=":", lw=1)
    ax.set_xscale("log")
    ax.set_xlim(1e-3, top)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("self-rotation error |phi_est - phi| (deg)" if metric == "phi"
                  else "geodesic error (deg)")
    ax.set_ylabel("fraction of samples (CDF)")


def figure_cdf(result: AccuracyResult, keys, title: str, metric: str = "both",
               threshold_deg: float = 0.1) -> Figure:
    """Empirical CDFs of the errors of the given estimators with pointwise 95 % bands (exact
    binomial), self-rotation and geodesic side by side (``metric="both"``) or one of them.

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.studies.accuracy import run_accuracy
    >>> acc = run_accuracy(Design.preset("haptic"), n=20)
    >>> len(figure_cdf(acc, ["fk3", "theta3A"], "Fig. 5b").axes)
    2
    """
    metrics = ("phi", "geodesic") if metric == "both" else (metric,)
    fig = Figure(figsize=(5.0 * len(metrics) + 0.6, 4.6), dpi=130)
    axes = fig.subplots(1, len(metrics), squeeze=False)[0]
    for ax, m in zip(axes, metrics, strict=False):
        _cdf_panel(ax, result, keys, m, threshold_deg)
        ax.set_title("self-rotation (phi) error" if m == "phi" else "geodesic error",
                     fontsize=10)
    fig.suptitle(title, fontsize=11)
    per_row = min(len(keys), 3 if len(metrics) > 1 else 2)
    _legend_below(fig, axes[0], ncols=per_row)
    apply_style(fig)
    fig.tight_layout(rect=(0, 0.06 + 0.045 * ((len(keys) - 1) // per_row), 1, 1))
    return fig


def figure_placement(rows: list[dict], title: str) -> Figure:
    """p90 (and median) error of each single 4th-sensor placement with 95 % intervals:
    geodesic (left, the deciding metric) and self-rotation phi (right). Bars coloured by leg,
    hatched for the first passive joint.

    ``rows``: dicts with "sensor", "geo_p50", "geo_p90", "phi_p90" (Intervals, deg).

    Examples
    --------
    >>> from spmkin.studies.stats import Interval
    >>> iv = Interval(0.1, 0.08, 0.12)
    >>> rows = [{"sensor": s, "geo_p90": iv, "phi_p90": iv} for s in ("theta2A", "theta3A")]
    >>> [ax.get_ylabel() for ax in figure_placement(rows, "Placement").axes]
    ['geodesic error (deg)', 'self-rotation (phi) error (deg)']
    """
    fig = Figure(figsize=(10.0, 4.4), dpi=130)
    axes = fig.subplots(1, 2, sharey=True)
    names = [r["sensor"] for r in rows]
    x = np.arange(len(names))
    for ax, metric, what in ((axes[0], "geo", "geodesic error"),
                             (axes[1], "phi", "self-rotation (phi) error")):
        for i, r in enumerate(rows):
            c, h = leg_color(r["sensor"]), JOINT_HATCH[int(r["sensor"][5])]
            p90 = r[f"{metric}_p90"]
            ax.bar(i, p90.value, 0.7, color=c, alpha=0.85, hatch=h, edgecolor="k", lw=0.6)
            ax.errorbar(i, p90.value, yerr=[[p90.value - p90.low], [p90.high - p90.value]],
                        color="k", capsize=4, lw=1.2)
            p50 = r.get(f"{metric}_p50")
            if p50 is not None:
                ax.errorbar(i, p50.value, yerr=[[p50.value - p50.low], [p50.high - p50.value]],
                            fmt="o", color="w", mec="k", ecolor="k", capsize=3, ms=5)
        ax.set_xticks(x, [n + (" (case 1)" if n == "theta2A" else " (case 2)"
                               if n == "theta3A" else "") for n in names],
                      rotation=25, ha="right", fontsize=8)
        ax.set_ylabel(f"{what} (deg)")
        top = max(float(r[f"{m}_p90"].high) for r in rows for m in ("geo", "phi")
                  if np.isfinite(r[f"{m}_p90"].high))
        ax.set_ylim(0, 1.08 * top)  # both panels on one scale, every bar whole
        ax.yaxis.set_tick_params(labelleft=True)
        ax.set_title(f"{what}: p90 (bar), median (dot), 95 % intervals", fontsize=9)
    handles = [Patch(facecolor=leg_color(k), edgecolor="k", label=f"leg {k}") for k in "ABC"]
    handles += [Patch(facecolor="w", edgecolor="k", hatch=JOINT_HATCH[2],
                      label="1st passive joint (theta2K)"),
                Patch(facecolor="w", edgecolor="k", label="2nd passive joint (theta3K)")]
    fig.suptitle(title, fontsize=11)
    _legend_below(fig, handles, ncols=5)
    apply_style(fig)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


def _halo():
    return [patheffects.withStroke(linewidth=3.2, foreground="k")]


def _cone_handle():
    return Line2D([], [], color="w", ls="--", lw=1.6, label="26 deg task cone",
                  path_effects=_halo())


def _mark_task(ax, psi_deg, theta_deg, tilt_deg, center) -> list:
    cs = ax.contour(psi_deg, theta_deg, tilt_deg, levels=[TASK_CONE_DEG], colors=["w"],
                    linewidths=1.6, linestyles="--")
    cs.set_path_effects(_halo())
    ax.plot(*center, marker="*", color="w", mec="k", ms=13, ls="")
    return [_cone_handle(),
            Line2D([], [], color="w", mec="k", marker="*", ms=11, ls="",
                   label="central position")]


def _tilt_deg(design, psi, theta) -> np.ndarray:
    P, T = np.meshgrid(psi, theta)
    z = np.stack([np.sin(P) * np.sin(T), -np.cos(P) * np.sin(T), np.cos(T)], axis=-1)
    return np.degrees(np.arccos(np.clip(z @ design.symmetry_axis, -1, 1)))


def _center_deg(design) -> tuple[float, float]:
    zc = design.symmetry_axis
    return (float(np.degrees(np.arctan2(zc[0], -zc[1])) % 360),
            float(np.degrees(np.arccos(zc[2]))))


def _ill_posed(ax, psi, theta, cond, level: float) -> None:
    """Cells where a closed form's condition is below ``level``, filled cyan (exact cells,
    so a thin ill-posed curve shows on a coarse grid too)."""
    bad = np.nan_to_num(cond, nan=1.0) < level
    if bad.any():
        ax.pcolormesh(psi, theta, np.ma.masked_where(~bad, np.ones(bad.shape)),
                      cmap=ListedColormap(["#00e5ff"]), vmin=0, vmax=1, shading="auto",
                      rasterized=True)


def _unreachable(ax, psi, theta, reachable) -> None:
    ax.contourf(psi, theta, (~reachable).astype(float), levels=[0.5, 1.5], colors=["0.85"],
                hatches=["//"]).set_rasterized(True)


def figure_maps(result: MapResult) -> Figure:
    """The paper's Fig. 2: (a) the serial-singularity measure and (b) the parallel dexterity
    eta_A over (psi, theta), the task cone and the central position marked.

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.studies.maps import run_maps
    >>> fig = figure_maps(run_maps(Design.preset("haptic"), n_psi=9, n_theta=6, sensors=()))
    >>> len(fig.axes) >= 2
    True
    """
    fig = Figure(figsize=(11.0, 5.0), dpi=130)
    psi = np.degrees(result.psi)
    theta = np.degrees(result.theta)
    tilt = _tilt_deg(result.design, result.psi, result.theta)
    center = _center_deg(result.design)
    panels = ((result.serial, "(a) serial singularity: min over legs of\n|(u_K x w_K) . v_K| / "
               "(sin alpha1 sin alpha2), in [0, 1]",
               "serial measure", NEAR_SERIAL, "#ff00ff"),
              (result.eta_A, "(b) parallel singularity: eta_A = 1/cond(A)", "eta_A",
               NEAR_PARALLEL, "red"))
    handles = []
    for i, (values, name, cbar, level, color) in enumerate(panels):
        ax = fig.add_subplot(1, 2, i + 1)
        mesh = ax.pcolormesh(psi, theta, values, cmap="viridis", vmin=0,
                             vmax=np.nanmax(values), shading="auto", rasterized=True)
        fig.colorbar(mesh, ax=ax, label=cbar)
        _unreachable(ax, psi, theta, result.reachable)
        cs = ax.contour(psi, theta, np.nan_to_num(values, nan=1.0), levels=[level],
                        colors=[color], linewidths=2.2)
        cs.set_path_effects(_halo())
        h = _mark_task(ax, psi, theta, tilt, center)
        ax.set_xlabel("psi (deg)")
        ax.set_ylabel("theta (deg)")
        ax.set_title(f"{name}\n{result.design.name}, phi = {np.degrees(result.phi):.0f} deg",
                     fontsize=9)
        handles.append(Line2D([], [], color=color, lw=2.2, path_effects=_halo(),
                              label=f"{cbar} = {level} (near singular)"))
    handles += h + [Patch(facecolor="0.85", hatch="//", label="unreachable")]
    _legend_below(fig, handles, ncols=5)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


def figure_condition_maps(result: MapResult, sensors=("theta2A", "theta3A"),
                          min_condition: float = 0.05) -> Figure:
    """Where each redundant closed form is well posed: the condition of its 2x2 system over
    (psi, theta), its ill-posed curve (condition < ``min_condition``; the default 0.05 is
    :data:`spmkin.redundant.MIN_CONDITION`, the estimator's threshold for a closed-form start)
    in red.

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.studies.maps import run_maps
    >>> maps = run_maps(Design.preset("haptic"), n_psi=9, n_theta=6,
    ...                 sensors=("theta2A", "theta3A"))
    >>> len(figure_condition_maps(maps).axes) >= 2
    True
    """
    fig = Figure(figsize=(5.4 * len(sensors), 4.9), dpi=130)
    psi = np.degrees(result.psi)
    theta = np.degrees(result.theta)
    tilt = _tilt_deg(result.design, result.psi, result.theta)
    center = _center_deg(result.design)
    for i, sensor in enumerate(sensors):
        ax = fig.add_subplot(1, len(sensors), i + 1)
        cond = result.condition[sensor]
        mesh = ax.pcolormesh(psi, theta, cond, cmap="magma", vmin=0, vmax=1, shading="auto",
                             rasterized=True)
        fig.colorbar(mesh, ax=ax, label="condition |det| / (|row 1| |row 2|)\n"
                                        "1 = well posed, 0 = singular")
        _unreachable(ax, psi, theta, result.reachable)
        _ill_posed(ax, psi, theta, cond, min_condition)
        h = _mark_task(ax, psi, theta, tilt, center)
        ax.set_xlabel("psi (deg)")
        ax.set_ylabel("theta (deg)")
        ax.set_title(f"closed form with {sensor}, phi = {np.degrees(result.phi):.0f} deg\n"
                     f"min condition {np.nanmin(cond):.3f}", fontsize=9)
    handles = [Patch(facecolor="#00e5ff", label=f"condition < {min_condition} (ill-posed)")
               ] + h + [
        Patch(facecolor="0.85", hatch="//", label="unreachable")]
    _legend_below(fig, handles, ncols=4)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    return fig


def figure_trajectory(result: TrajectoryResult, departure: int | None = None) -> Figure:
    """Estimated phi against the true phi along the sweep, and the geodesic error; the sample
    where the 3-sensor estimate leaves the true motion is marked.

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.studies.trajectory import run_trajectory
    >>> fig = figure_trajectory(run_trajectory(Design.preset("haptic"), n=21), departure=12)
    >>> len(fig.axes)
    2
    """
    fig = Figure(figsize=(8.0, 7.4), dpi=130)
    ax, ax2 = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    t = np.arange(result.phi_true.size)
    phi_true = np.degrees(result.phi_true)
    ax.plot(t, phi_true, color="k", lw=2.5, label="true phi")
    styles = {"fk3": ("-", None), "theta2A": ("--", "s"), "theta3A": (":", "^")}
    every = max(1, t.size // 16)
    for i, (key, track) in enumerate(result.tracks.items()):
        ls, marker = styles.get(key, (("-.", "--", ":")[i % 3], "o"))
        kw = {"color": estimator_color(key), "ls": ls, "marker": marker, "markevery": every,
              "ms": 4, "zorder": 3 + i}
        ax.plot(t, np.degrees(track.phi), lw=1.4, label=track.estimator.label, **kw)
        ax2.semilogy(t, np.degrees(np.maximum(track.geodesic_error, 1e-6)), lw=1.1, **kw)
    if departure is not None:
        for a in (ax, ax2):
            a.axvline(departure, color=estimator_color("fk3"), ls="--", lw=1)
        ax.annotate(f"3 sensors leave the motion\nat phi = "
                    f"{np.degrees(result.phi_true[departure]):.1f} deg",
                    (departure, np.degrees(result.phi_true[departure])),
                    xytext=(10, -40), textcoords="offset points", fontsize=8,
                    arrowprops={"arrowstyle": "->", "lw": 0.8})
    ax.axhline(50, color="0.4", ls=":", lw=1)
    ax.set_ylabel("self-rotation phi (deg)")
    ax.set_title(f"{result.design.name}, simulated: phi swept through the central singularity "
                 f"(sigma = {np.degrees(result.sigma):.3g} deg)", fontsize=10)
    ax2.set_ylabel("geodesic error (deg)")
    # the x axis is the sample; the true phi at ticks of it is written under each
    ticks = np.linspace(0, t.size - 1, 9).round().astype(int)
    ax2.set_xticks(ticks, [f"{i}\n{phi_true[i]:.0f}" for i in ticks])
    ax2.set_xlabel("sample (upper line) and true phi in deg (lower line): "
                   "phi goes 40 -> 60 -> 40 deg")
    _legend_below(fig, ax, ncols=2)
    apply_style(fig)
    fig.tight_layout(rect=(0, 0.09, 1, 1))
    return fig


def figure_workspace(ws, order, best: str) -> Figure:
    """Predicted p90 geodesic error over (psi, theta) (rows: estimators, columns: phi), from the
    propagated covariance; the task cone, the central position, the parallel-singular curve
    and each closed form's ill-posed curve drawn.

    Examples
    --------
    >>> from spmkin import Design
    >>> from spmkin.studies.workspace import run_workspace_maps
    >>> ws = run_workspace_maps(Design.preset("haptic"), 1e-3, ("theta3A",), {"theta3A": "case 2"},
    ...                         phis=(0.8, 0.9), n_psi=5, n_theta=4)
    >>> len(figure_workspace(ws, ["theta3A"], "theta3A").axes) >= 2
    True
    """
    n_r, n_c = len(order), ws.phis.size
    fig = Figure(figsize=(3.6 * n_c + 1.6, 2.9 * n_r + 1.2), dpi=130)
    axes = fig.subplots(n_r, n_c, squeeze=False, sharex=True, sharey=True)
    psi, theta = np.degrees(ws.psi), np.degrees(ws.theta)
    tilt = np.degrees(ws.tilt)
    center = _center_deg(ws.design)
    norm = LogNorm(0.05, 0.5)
    mesh = None
    for r, key in enumerate(order):
        for c in range(n_c):
            ax = axes[r, c]
            v = np.degrees(ws.p90[key][c])
            mesh = ax.pcolormesh(psi, theta, np.clip(v, 0.05, 0.5), cmap="viridis_r",
                                 norm=norm, shading="auto", rasterized=True)
            _unreachable(ax, psi, theta, ws.reachable[c])
            ax.contour(psi, theta, np.nan_to_num(ws.eta_A[c], nan=1.0), levels=[NEAR_PARALLEL],
                       colors=["red"], linewidths=1.0)
            sensor = key[4:] if key.startswith("mle:") else key
            if sensor in ws.condition and not key.startswith("mle:"):
                _ill_posed(ax, psi, theta, ws.condition[sensor][c], 0.05)
            _mark_task(ax, psi, theta, tilt, center)
            if r == 0:
                ax.set_title(f"phi = {np.degrees(ws.phis[c]):.0f} deg", fontsize=12)
            if c == 0:
                ax.set_ylabel(f"{ws.labels[key]}\ntheta (deg)", fontsize=11)
            if r == n_r - 1:
                ax.set_xlabel("psi (deg)", fontsize=11)
            ax.tick_params(labelsize=10)
    cax = fig.add_axes((0.885, 0.3, 0.022, 0.5))
    assert mesh is not None  # order is not empty: subplots refuses zero rows
    fig.colorbar(mesh, cax=cax, label="predicted p90 geodesic error (deg), "
                 "clipped to [0.05, 0.5]")
    handles = [Line2D([], [], color="red", lw=1, label=f"eta_A = {NEAR_PARALLEL} "
                      "(parallel singularity)"),
               Patch(facecolor="#00e5ff", label="closed form ill-posed (condition < 0.05)"),
               _cone_handle(),
               Line2D([], [], color="w", mec="k", marker="*", ms=10, ls="",
                      label="central position"),
               Patch(facecolor="0.85", hatch="//", label="unreachable"),
               Patch(facecolor="white", edgecolor="0.5",
                     label="white: no prediction (the closed form fails there)")]
    fig.legend(handles=handles, loc="lower center", ncols=3, fontsize=10, frameon=False)
    fig.subplots_adjust(left=0.11, right=0.85, bottom=0.12, top=0.95, wspace=0.08, hspace=0.12)
    return fig


def figure_as_built(errors: dict) -> Figure:
    """Empirical CDFs of the geodesic error (deg, log scale) of the MLE on an as-built device
    with the nominal, calibrated and true models (``errors``: label -> (n,) rad, NaN where
    there is no fit), 4 sensors solid and 5 sensors dashed.

    Examples
    --------
    >>> errors = {"nominal (4)": np.array([0.01, 0.02]), "true (5)": np.array([1e-3, np.nan])}
    >>> len(figure_as_built(errors).axes[0].lines)
    2
    """
    fig = Figure(figsize=(6.8, 5.0), dpi=130)
    ax = fig.subplots()
    colors = {"nominal": "#b2182b", "calibrated": "#2166ac", "true": "#1b7837"}
    # calibrated drawn last and dashed-dotted over the true model's thick line, so a
    # calibrated curve on top of the true one still shows
    order = {"true": 0, "nominal": 1, "calibrated": 2}
    width = {"true": 3.2, "nominal": 1.6, "calibrated": 1.4}
    finite = [np.degrees(e[np.isfinite(e)]) for e in errors.values()]
    finite = [e for e in finite if e.size]
    if finite:
        lo = max(min(float(e.min()) for e in finite), 1e-6)
        hi = max(float(e.max()) for e in finite)
        x = np.logspace(np.log10(lo), np.log10(hi) + 0.05, 300)
    for key in sorted(errors, key=lambda k: order.get(k.split(" ")[0], 3)):
        err = errors[key]
        e = np.degrees(err)
        if not np.isfinite(e).any():
            continue
        model = key.split(" ")[0]
        c = colors.get(model, "k")
        F, flo, fhi = cdf_band(e, x)
        ax.fill_between(x, flo, fhi, color=c, alpha=0.15, lw=0, step="post")
        ls = "-" if "(4)" in key else "--"
        if model == "calibrated":
            ls = "-." if "(4)" in key else ":"
        ax.step(x, F, where="post", color=c, ls=ls, lw=width.get(model, 1.4),
                zorder=2 + order.get(model, 3),
                label=key.replace("(4)", "(4 sensors)").replace("(5)", "(5 sensors)"))
    ax.set_xscale("log")
    ax.set_xlabel("geodesic error (deg)")
    ax.set_ylabel("fraction of test poses (CDF, 95 % bands)")
    ax.grid(alpha=0.3)
    _legend_below(fig, ax, ncols=3)
    apply_style(fig)
    fig.tight_layout(rect=(0, 0.14, 1, 1))
    return fig

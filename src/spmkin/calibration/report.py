"""A calibration report: Markdown and HTML with PNG figures (matplotlib imported lazily).

Sections: the parameter table, what the log does not determine (held parameters and why),
residuals before/after (RMS per sensor and histograms), the information spectrum (predicted
1-sigma of every eigen-direction of the parameter information, the null ones marked), per-pose
chi-square, and the accuracy before/after: against the truth when it is known (a simulated
log), else the size of the orientation correction the calibration makes.
"""

from __future__ import annotations

import html
import math
import re
from pathlib import Path

import numpy as np

from ..design import Design
from ..rotations import geodesic_angle
from .solve import Calibration
from .study import estimate_with


def _figures(cal: Calibration, out: Path, truth_R=None) -> dict[str, str]:
    import matplotlib  # an optional package (extra plot): only the figures need it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs = {}
    m = len(cal.sensors)
    fig, axes = plt.subplots(1, m, figsize=(3.0 * m, 2.8), squeeze=False)
    for q, s in enumerate(cal.sensors):
        ax = axes[0, q]
        before = np.degrees(cal.residuals_before[:, q])
        after = np.degrees(cal.residuals_after[:, q])
        before, after = before[np.isfinite(before)], after[np.isfinite(after)]
        hi = float(np.quantile(np.abs(np.concatenate([before, after])), 0.995)) or 1e-6
        bins = np.linspace(-hi, hi, 41)
        ax.hist(before, bins, alpha=0.6, label="nominal")
        ax.hist(after, bins, alpha=0.6, label="calibrated")
        ax.set_title(s)
        ax.set_xlabel("residual (deg)")
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    figs["residuals"] = "residuals.png"
    fig.savefig(out / figs["residuals"], dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 3))
    sig = np.array([d.sigma for d in cal.spectrum])
    finite = np.isfinite(sig)
    x = np.arange(len(sig))
    ax.semilogy(x[finite], np.degrees(sig[finite]), "o", label="determined")
    if (~finite).any():
        top = np.degrees(sig[finite]).max() * 10 if finite.any() else 1.0
        ax.semilogy(x[~finite], np.full((~finite).sum(), top), "rx",
                    label="null (gauge / undetermined)")
    ax.set_xlabel("eigen-direction of the parameter information (weakest first)")
    ax.set_ylabel("predicted 1-sigma (deg)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    figs["spectrum"] = "spectrum.png"
    fig.savefig(out / figs["spectrum"], dpi=110)
    plt.close(fig)

    rows = [r for r in cal.parameters if not r.held]
    if rows:
        fig, ax = plt.subplots(figsize=(6, 0.25 * len(rows) + 1.2))
        y = np.arange(len(rows))
        ax.errorbar([math.degrees(r.estimate - r.nominal) for r in rows], y,
                    xerr=[3 * math.degrees(r.sigma) for r in rows], fmt="o", capsize=2)
        ax.set_yticks(y, [r.name for r in rows], fontsize=7)
        ax.axvline(0, color="k", lw=0.5)
        ax.set_xlabel("estimate - nominal (deg), bars 3 sigma")
        fig.tight_layout()
        figs["parameters"] = "parameters.png"
        fig.savefig(out / figs["parameters"], dpi=110)
        plt.close(fig)

    acc = _accuracy(cal, truth_R)
    if acc is not None:
        fig, ax = plt.subplots(figsize=(5, 3))
        for label in ("nominal", "calibrated", "correction"):
            if label not in acc:
                continue
            e = np.degrees(acc[label][np.isfinite(acc[label])])
            if e.size:
                ax.hist(e, 40, alpha=0.6, label=label)
            else:
                ax.plot([], [], label=f"{label}: no fit")
        ax.set_xlabel("orientation error (deg)" if truth_R is not None else
                      "orientation change nominal -> calibrated (deg)")
        ax.legend(fontsize=8)
        fig.tight_layout()
        figs["accuracy"] = "accuracy.png"
        fig.savefig(out / figs["accuracy"], dpi=110)
        plt.close(fig)
    return figs


def _accuracy(cal: Calibration, truth_R=None):
    """Orientation errors before/after against the truth, or the correction's size.

    Each model's best fit counts at every pose where it has one, whatever its verdict: a
    nominal model that is not the device fails the chi-square test at most poses, and
    keeping only the poses it calls ok would leave the few where it happens to fit (a biased
    "before"). The fits a model's estimator did not call ok are counted apart
    (``out["flagged"]``), and both models are compared on the same poses.
    """

    rows = np.flatnonzero(np.all(np.isfinite(cal.residuals_before), axis=1))
    if not len(rows) or len(cal.sensors) < 4:
        return None
    assert cal.readings is not None  # calibrate always keeps the log
    readings = {s: cal.readings[:, q][rows] for q, s in enumerate(cal.sensors)}
    sig = dict(zip(cal.sensors, cal.sigma.tolist(), strict=True))
    R0, ok0 = estimate_with(cal.nominal, readings, sig)
    R1, ok1 = estimate_with(cal.design, readings, sig)
    fit0 = np.isfinite(R0).all(axis=(-2, -1))
    fit1 = np.isfinite(R1).all(axis=(-2, -1))
    both = fit0 & fit1
    out: dict = {"flagged": {"nominal": int(np.sum(fit0 & ~ok0)),
                             "calibrated": int(np.sum(fit1 & ~ok1))},
                 "poses": len(rows), "no_fit": int(np.sum(~both))}
    if truth_R is not None:
        T = np.asarray(truth_R)[rows]
        for label, R in (("nominal", R0), ("calibrated", R1)):
            e = np.full(len(rows), np.nan)
            e[both] = geodesic_angle(R[both], T[both])
            out[label] = e
    else:
        e = np.full(len(rows), np.nan)
        e[both] = geodesic_angle(R0[both], R1[both])
        out["correction"] = e
    return out


def accuracy_lines(acc: dict) -> list[str]:
    """The Markdown lines of the accuracy section from :func:`_accuracy`'s result, saying
    in words what could not be computed.

    Examples
    --------
    >>> acc = {"flagged": {"nominal": 3, "calibrated": 0}, "poses": 4, "no_fit": 4,
    ...        "nominal": np.full(4, np.nan)}
    >>> accuracy_lines(acc)[0]
    '- nominal: not computed: no pose of the 4 has a fit with both models'
    """
    lines = []
    for label in ("nominal", "calibrated", "correction"):
        if label not in acc:
            continue
        e = acc[label][np.isfinite(acc[label])]
        if e.size == 0:
            lines.append(f"- {label}: not computed: no pose of the {acc['poses']} has a fit "
                         "with both models")
            continue
        flagged = acc["flagged"].get(label)
        lines.append(f"- {label}: median {np.degrees(np.median(e)):.4f} deg, RMS "
                     f"{np.degrees(np.sqrt(np.mean(e * e))):.4f} deg over {e.size} poses"
                     + (f" ({flagged} of them flagged inconsistent by the estimator)"
                        if flagged else ""))
    if acc["no_fit"]:
        lines.append(f"- {acc['no_fit']} of {acc['poses']} poses are left out: one of the "
                     "models has no fit there")
    return lines


def write_report(cal: Calibration, out_dir, truth: Design | None = None, truth_R=None,
                 title: str = "Calibration report") -> Path:
    """Write ``report.md``, ``report.html`` and the PNG figures into ``out_dir``.

    Parameters
    ----------
    cal : Calibration
    out_dir : path (created)
    truth : Design, optional
        The true device (a simulated log): adds the truth column.
    truth_R : (n, 3, 3), optional
        The true orientations of the log: the accuracy section compares against them.

    Returns
    -------
    Path of ``report.md``.

    Examples
    --------
    The figures take seconds, so the doctests do not run this one:

    >>> from .simulate import simulate_log  # doctest: +SKIP
    >>> from .solve import calibrate  # doctest: +SKIP
    >>> log = simulate_log(Design.preset("haptic"), 50, 1e-4, seed=1)  # doctest: +SKIP
    >>> cal = calibrate(Design.preset("haptic"), log.readings, 1e-4)  # doctest: +SKIP
    >>> write_report(cal, "calibration-report").name  # doctest: +SKIP
    'report.md'
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = _figures(cal, out, truth_R)
    md = [f"# {title}", "", f"Nominal design: `{cal.nominal.describe()}`.", "",
          f"Status: **{'ok' if cal.ok else cal.reason}**, {cal.iterations} iterations. "
          + cal.message, ""]
    if cal.notes:
        md += ["Notes: " + "; ".join(cal.notes) + ".", ""]
    md += ["## Parameters", "", cal.table(), ""]
    if truth is not None:
        md += ["## Against the truth", "", "| parameter | truth (deg) | error (deg) | "
               "error (sigmas) |", "| --- | --- | --- | --- |"]
        for name, (t, diff, z) in cal.compare(truth).items():
            md.append(f"| {name} | {math.degrees(t):.5f} | {math.degrees(diff):+.5f} | "
                      f"{z:+.2f} |")
        md.append("")
    if cal.held:
        md += ["## Not determined by this log (held at nominal)", ""]
        md += [f"- `{n}`: {why}" for n, why in cal.held.items()]
        md.append("")
    md += ["## Residuals", "", "| sensor | RMS before (deg) | RMS after (deg) |",
           "| --- | --- | --- |"]
    for s in cal.sensors:
        md.append(f"| {s} | {math.degrees(cal.rms_before[s]):.5f} | "
                  f"{math.degrees(cal.rms_after[s]):.5f} |")
    c2 = cal.chi2[np.isfinite(cal.chi2)]
    mean_c2 = f"mean {np.mean(c2):.3g}" if c2.size else "not computed (no pose was fitted)"
    md += ["", f"Per-pose chi-square ({cal.dof} dof): {mean_c2}; "
           f"{len(cal.outliers)} outlier pose(s) dropped"
           + (f" ({', '.join(map(str, cal.outliers[:20].tolist()))}"
              f"{' ...' if len(cal.outliers) > 20 else ''})" if len(cal.outliers) else "")
           + f"; {len(cal.no_start)} pose(s) without a start.", "",
           f"![residuals]({figs['residuals']})", "", "## Information spectrum", "",
           "| # | predicted 1-sigma (deg) | label | main parameters |",
           "| --- | --- | --- | --- |"]
    for i, d in enumerate(cal.spectrum):
        sig = "inf" if not math.isfinite(d.sigma) else f"{math.degrees(d.sigma):.5f}"
        comb = ", ".join(f"{c:+.2f} {n}" for n, c in d.combination[:4])
        md.append(f"| {i} | {sig} | {d.label} | {comb} |")
    md += ["", f"![spectrum]({figs['spectrum']})", ""]
    if "parameters" in figs:
        md += [f"![parameters]({figs['parameters']})", ""]
    if "accuracy" in figs:
        acc = _accuracy(cal, truth_R)
        md += ["## Accuracy before / after", ""]
        md += accuracy_lines(acc)
        md += ["", f"![accuracy]({figs['accuracy']})", ""]
    if cal.warnings:
        md += ["## Warnings", ""] + [f"- {w}" for w in cal.warnings] + [""]
    text = "\n".join(md)
    path = out / "report.md"
    path.write_text(text)
    body = []
    for line in md:
        if line.startswith("!["):
            src = line[line.index("(") + 1:-1]
            body.append(f'<p><img src="{html.escape(src)}"></p>')
        elif line.startswith("#"):
            level = len(line) - len(line.lstrip("#"))
            body.append(f"<h{level}>{html.escape(line.lstrip('#').strip())}</h{level}>")
        elif line.startswith("|"):
            if set(line) <= set("|- "):
                continue
            cells = [html.escape(c.strip()) for c in line.strip("|").split("|")]
            body.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
        else:
            body.append(f"<p>{html.escape(line)}</p>" if line else "")
    joined = "\n".join(body)
    joined = joined.replace("<p></p>", "")

    joined = re.sub(r"((?:<tr>.*</tr>\n?)+)", r"<table border=1>\1</table>", joined)
    (out / "report.html").write_text(f"<html><head><meta charset='utf-8'><title>"
                                     f"{html.escape(title)}</title></head><body>\n{joined}\n"
                                     "</body></html>\n")
    return path

"""The run of ``spmkin reproduce``: the order of the sections (:mod:`.sections`) and what each
passes the next, the verdict table put in front of the body once every claim is decided,
the closing section, and the files (``report.md``, ``report.html``, ``data/summary.json``).

The output is atomic: the run writes into a fresh temporary folder beside ``out_dir`` and
only a complete run replaces ``out_dir`` with it (the previous report is moved aside, the new
one moved in, the old one deleted), so a previous report stays whole until the new one is
complete, and no file of an earlier run is left among the new ones (files of the user's
beside the report's own are kept). An interrupted run
(Ctrl-C) leaves ``out_dir`` as it was and writes what it finished, marked incomplete, into
``<out_dir>.interrupted/``."""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from ...design import Design
from ...report import Report
from . import beyond, prose, sections
from .files import json_default
from .options import ReproduceOptions
from .physics_section import physics
from .sections import Context
from .sensitivity import sensitivity


def _run_sections(ctx: Context) -> None:
    """Every section in the report's order; the paper's studies first, then spmkin's own."""
    sections.mechanism(ctx)
    maps = sections.maps(ctx)
    acc, pilot = sections.accuracy(ctx)
    traj = sections.trajectory(ctx)
    physics(ctx)
    sections.timing(ctx)
    ctx.body.heading(prose.BEYOND_HEADING)
    ctx.body.para(prose.BEYOND)
    beyond.placement(ctx, acc)
    beyond.workspace(ctx)
    beyond.fusion(ctx, pilot, traj)
    beyond.as_built(ctx)
    beyond.checks(ctx)
    sensitivity(ctx, acc)
    del maps  # the maps section's result is in its data file and the summary


def assemble(ctx: Context) -> Report:
    """The report: the introduction and the verdict table of the paper's claims, then the
    body (its tables renumbered after the verdict table), then the data section.

    Examples
    --------
    >>> import tempfile
    >>> ctx = Context.create(Design.preset("haptic"), Path(tempfile.mkdtemp()),
    ...                      ReproduceOptions.smoke())
    >>> ctx.body.table(["a"], [[1]], caption="One.")
    1
    >>> rep = assemble(ctx)
    >>> [b[0] for b in rep.blocks], rep.n_tables, rep.blocks[4][4]
    (['p', 'h', 'p', 'table', 'table', 'h', 'p'], 2, 2)
    """
    o, d = ctx.options, ctx.design
    rep = Report(ctx.body.title)
    rep.para(prose.introduction(d, o))
    rep.heading(prose.VERDICT_HEADING)
    rep.para(prose.VERDICT_INTRO)
    rep.table(prose.VERDICT_HEADER, prose.verdict_rows(ctx.summary["claims"]),
              caption=prose.VERDICT_CAPTION)
    rep.blocks += ctx.body.blocks
    rep.n_figures, rep.n_tables = ctx.body.n_figures, ctx.body.n_tables + 1
    # the body's tables were numbered from 1; shift them by the verdict table
    shifted = []
    for b in rep.blocks[len(rep.blocks) - len(ctx.body.blocks):]:
        if b[0] == "table" and b[4]:
            b = b[:4] + (b[4] + 1,)
        shifted.append(b)
    rep.blocks[len(rep.blocks) - len(ctx.body.blocks):] = shifted
    rep.heading(prose.DATA_HEADING)
    rep.para(prose.data_and_reproducibility(d, o, ctx.summary.get("seconds", float("nan"))))
    return rep


#: What a run writes into its folder (replaced whole; anything else there is left alone).
OUTPUTS = ("figures", "data", "report.html", "report.md")


def _replace(new: Path, out: Path) -> None:
    """Move the complete run ``new`` to ``out``. A missing ``out`` becomes ``new``; else each
    of :data:`OUTPUTS` is replaced whole (the previous one moved aside until the new one is
    in, ``report.md`` last), so nothing of an earlier run is left in ``figures/`` or
    ``data/``, and files of the user's beside them are kept."""
    if not out.exists():
        new.rename(out)
        return
    stamp = time.time_ns()
    old = []
    for name in OUTPUTS:
        if not (new / name).exists():
            continue
        if (out / name).exists():
            aside = out / f".{name}.old-{stamp}"
            (out / name).rename(aside)
            old.append(aside)
        (new / name).rename(out / name)
    for p in old:
        shutil.rmtree(p) if p.is_dir() else p.unlink()
    shutil.rmtree(new, ignore_errors=True)


def reproduce(design: Design, out_dir: Path, options: ReproduceOptions,
              progress: Callable[[str], None] | None = None,
              accuracy_extra=None, trajectory_extra=None) -> dict:
    """Run every study, write figures, data and the report; returns a summary dict.

    The run writes into a temporary folder and replaces ``out_dir`` only when complete. On
    KeyboardInterrupt ``out_dir`` is left as it was, the finished studies are written, marked
    incomplete, to ``<out_dir>.interrupted/``, and the interrupt is raised again.

    Examples
    --------
    Interrupted as the first study starts (as Ctrl-C would), the report says so, beside the
    output folder, which is untouched:

    >>> import tempfile
    >>> out = Path(tempfile.mkdtemp()) / "rep"
    >>> def stop(message):
    ...     raise KeyboardInterrupt
    >>> try:
    ...     reproduce(Design.preset("haptic"), out, ReproduceOptions.smoke(), progress=stop)
    ... except KeyboardInterrupt:
    ...     print("interrupted")
    interrupted
    >>> out.exists()
    False
    >>> part = out.with_name("rep.interrupted")
    >>> "incomplete" in (part / "report.md").read_text()
    True
    >>> json.loads((part / "data" / "summary.json").read_text())["interrupted"]
    True
    """
    t_start = time.perf_counter()
    out = Path(out_dir).absolute()
    out.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    try:
        ctx = Context.create(design, work, options, progress, accuracy_extra,
                             trajectory_extra)
        summary = ctx.summary
        interrupted = False
        try:
            _run_sections(ctx)
        except KeyboardInterrupt:
            interrupted = True
            ctx.body.heading(prose.INTERRUPTED_HEADING)
            ctx.body.para(prose.INTERRUPTED)
        summary["seconds"] = time.perf_counter() - t_start
        summary["interrupted"] = interrupted
        rep = assemble(ctx)
        if interrupted:
            rep.title += " (interrupted, incomplete)"
        (ctx.out / "data" / "summary.json").write_text(json.dumps(summary, indent=2,
                                                                  default=json_default))
        rep.write(ctx.out)
        if interrupted:
            _replace(work, out.with_name(out.name + ".interrupted"))
            raise KeyboardInterrupt
        _replace(work, out)
    finally:
        if work.exists():
            shutil.rmtree(work, ignore_errors=True)
    return summary

"""Running a sweep: chunks of designs as Dask tasks, rows written to a Parquet dataset as the
tasks finish, and ``resume`` that skips what is already stored.

Each finished chunk becomes one file ``part-<hash of its design keys>.parquet``, written to a
temporary name then renamed, so a crash never leaves half a part; on resume the designs of the
stored parts are skipped before chunking, so a rerun never duplicates a row. Tasks are pure
functions of their designs, so a task lost with a worker is simply run again elsewhere.

The summary of a run gives its rate per worker against a baseline timed in the same run
(numpy ``einsum('nij,nj->ni')`` over a batch of 3x3 matrix-vector products, best of a few
repeats before and after the sweep), so the figure holds on a loaded machine; it is also
stored as ``timing.json`` next to the parts and shown by ``spmkin sweep-report``. The clock
starts once every worker has evaluated one small design (:func:`warm_up`: the compiled
kernels loaded) and stops with the last part written, before the cluster shuts down.

Throughput (issue 20 asks 1.5e5 solves/s per worker, 5.6e-3 of the einsum baseline). The
default settings (two sensors, 100 orientations, one draw, closed form and MLE: 400 solves
per design) over 81 designs (alpha1 40:80:5, alpha2 80:120:5 deg), CPU time of one process
on the 2-core machine shared with other jobs (load 4-8):

- before (778c7d9): 8.0-9.1 ms per design, 4.4-5.0e4 solves/s, 1.0e-3 of einsum. Building
  the Design 2.5 ms (its legs-close check 1.3 ms over 4096 rotations), the kernel
  parameters 1.0 ms (an np.cross loop), the velocity analysis 1.4 ms, orientations, noise,
  closed forms and percentiles 1.5 ms, the MLE 3.1-3.6 ms.
- after: 4.6-5.3 ms per design, 7.6-8.8e4 solves/s, 1.6-1.7e-3 of einsum: the Design 0.26
  ms (the legs-close check tries 256 rotations first), kernel parameters 0.19, IK 0.12,
  velocity measures 0.83 (two batches of 3x3 LAPACK SVDs, most of it), noisy readings
  0.12, the two closed forms 0.24, error metrics 0.27, the MLE 2.8 ms: 58 % of the time,
  for half of the solves. The MLE alone caps a design at 400 / 2.8 ms = 1.4e5 solves/s, so
  the target needs the MLE's kernel faster (its global search runs on 1-56 % of the samples
  by design, 7-25 us per sample here).
- a design whose legs cannot close anywhere (its row: nothing reachable) cost 0.35 s of
  CPU, 70 designs' worth, in the Nelder-Mead search that confirmed it: now a few ms, proven
  by a branch and bound (alpha1 10:30:10 x alpha2 10,20,30,150,170 x beta 54.7,80, 11 of
  30 refused: 129 -> 5.8 ms per design).
- ``spmkin sweep`` (189 designs, alpha1 40:80:2, two local workers, load 7-8, where a worker
  gets about half a core): 2.8-3.1e3 solves/s per worker before (kernel loading and the
  cluster's shut-down inside the clock), 1.4e4 after; 5.5-6.0e-5 -> 2.8e-4 of einsum. On a
  wide grid (alpha1 10:90:10 x alpha2 10:170:20, 38 of 81 designs cannot close; load 3):
  1.2e3 -> 1.6e4 per worker, the same 162 rows.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from ..atomic import atomic_write_text
from ..errors import InputError
from .grid import DesignPoint
from .metrics import SweepSpec, evaluate_design, solves_per_design


def evaluate_chunk(points: Sequence[DesignPoint], spec: SweepSpec) -> list[dict]:
    """evaluate_chunk.

    Examples
    --------
    >>> from .grid import design_grid
    >>> points = design_grid([90.0], [90.0, 100.0], [54.7356103172], [90.0])
    >>> rows = evaluate_chunk(points, SweepSpec(sensors=("theta3A",), samples=5, mle=False))
    >>> len(rows), rows[0]["key"] == points[0].key
    (2, True)
    """
    rows: list[dict] = []
    for p in points:
        rows.extend(evaluate_design(p, spec))
    return rows


def _timed_chunk(points: Sequence[DesignPoint], spec: SweepSpec) -> tuple[list[dict], float]:
    """The rows of :func:`evaluate_chunk` and the seconds the task spent computing them."""
    t0 = time.perf_counter()
    rows = evaluate_chunk(points, spec)
    return rows, time.perf_counter() - t0


#: A design that reaches the whole default task workspace: :func:`warm_up` evaluates it.
_WARM_POINT = DesignPoint(90.0, 90.0, math.degrees(math.acos(1.0 / math.sqrt(3.0))), 90.0,
                          None, (1, 1, 1))


def warm_up(spec: SweepSpec) -> float:
    """Evaluate one design (the agile eye) with ``spec``'s sensors and estimators on a few
    orientations, so that a worker has loaded every compiled kernel of the sweep before its
    first task is timed; returns the seconds it took.

    Examples
    --------
    >>> warm_up(SweepSpec(sensors=("theta3A",), samples=5, mle=False)) >= 0
    True
    """
    t0 = time.perf_counter()
    evaluate_design(_WARM_POINT, dataclasses.replace(spec, samples=min(spec.samples, 8),
                                                     draws=1))
    return time.perf_counter() - t0


def einsum_baseline(n: int = 100_000, repeats: int = 5) -> float:
    """Products per second of ``np.einsum('nij,nj->ni')`` over a batch of ``n`` (best of
    ``repeats``): the yardstick of a sweep's solves per second per worker.

    Examples
    --------
    >>> einsum_baseline(n=1000, repeats=2) > 0
    True
    """
    rng = np.random.default_rng(0)
    A = rng.normal(size=(n, 3, 3))
    x = rng.normal(size=(n, 3))
    np.einsum("nij,nj->ni", A, x)  # first touch of the pages
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        np.einsum("nij,nj->ni", A, x)
        best = min(best, time.perf_counter() - t0)
    return n / max(best, 1e-9)


def rate_line(summary: dict) -> str:
    """One line on the rate of a run: solves/s in all and per worker, and per worker over the
    einsum baseline of the same run.

    Examples
    --------
    >>> print(rate_line({"solves": 4000, "seconds": 0.5, "workers": 2, "busy_seconds": 0.8,
    ...                  "baseline_per_s": 2e7}))  # doctest: +NORMALIZE_WHITESPACE
    8e+03 solves/s, 4e+03 per worker (2 workers; 5e+03/s while computing); einsum('nij,nj->ni')
    baseline 2e+07/s in this run: 0.0002 per worker
    """
    seconds = max(summary["seconds"], 1e-9)
    rate = summary["solves"] / seconds
    per_worker = rate / summary["workers"]
    busy = summary["solves"] / max(summary["busy_seconds"], 1e-9)
    base = summary["baseline_per_s"]
    return (f"{rate:.3g} solves/s, {per_worker:.3g} per worker ({summary['workers']} workers; "
            f"{busy:.3g}/s while computing); einsum('nij,nj->ni') baseline {base:.3g}/s in "
            f"this run: {per_worker / base:.3g} per worker")


def part_name(points: Sequence[DesignPoint]) -> str:
    """part_name.

    Examples
    --------
    >>> from .grid import design_grid
    >>> name = part_name(design_grid([90.0], [90.0], [60.0]))
    >>> name.startswith("part-"), name.endswith(".parquet"), len(name)
    (True, True, 29)
    """
    h = hashlib.sha1("\n".join(p.key for p in points).encode()).hexdigest()[:16]
    return f"part-{h}.parquet"


def stored_keys(out: Path) -> set[str]:
    """Design keys already in the dataset (complete parts only).

    Examples
    --------
    >>> import tempfile
    >>> from .grid import design_grid
    >>> spec = SweepSpec(sensors=("theta3A",), samples=5, mle=False)
    >>> points = design_grid([90.0], [90.0], [54.7356103172], [90.0])
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     write_part(Path(tmp), part_name(points), evaluate_chunk(points, spec))
    ...     print(stored_keys(Path(tmp)) == {points[0].key})
    True
    """
    import pyarrow.parquet as pq  # heavy optional: pyarrow

    keys: set[str] = set()
    for f in sorted(out.glob("part-*.parquet")):
        keys.update(pq.read_table(f, columns=["key"]).column("key").to_pylist())
    return keys


def schema():
    """The columns of a sweep's rows, in order.

    Examples
    --------
    >>> s = schema()
    >>> s.names[:2], "cf_flagged_fraction" in s.names
    (['key', 'alpha1_deg'], True)
    """
    import pyarrow as pa  # heavy optional: pyarrow

    f64, txt = pa.float64(), pa.string()
    cols = [("key", txt), ("alpha1_deg", f64), ("alpha2_deg", f64), ("beta_deg", f64),
            ("eta0_deg", f64), ("gamma_deg", f64), ("sigma0_deg", f64), ("legs", txt),
            ("working_mode", txt), ("sensor", txt),
            ("samples", pa.int64()), ("reachable_fraction", f64), ("eta_min", f64),
            ("eta_mean", f64), ("eta_p10", f64), ("eta_max", f64), ("parallel_closest", f64),
            ("parallel_crossed", pa.bool_()), ("serial_closest", f64), ("cf_p50_deg", f64),
            ("cf_p90_deg", f64), ("cf_ill_posed_fraction", f64), ("mle_p50_deg", f64),
            ("mle_p90_deg", f64), ("cf_flagged_fraction", f64), ("mle_flagged_fraction", f64)]
    return pa.schema(cols)


def write_part(out: Path, name: str, rows: list[dict]) -> None:
    """write_part.

    Examples
    --------
    >>> import tempfile
    >>> from .grid import design_grid
    >>> points = design_grid([90.0], [90.0], [54.7356103172], [90.0])
    >>> rows = evaluate_chunk(points, SweepSpec(sensors=("theta3A",), samples=5, mle=False))
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     write_part(Path(tmp), "part-demo.parquet", rows)
    ...     print(sorted(p.name for p in Path(tmp).iterdir()))  # no temporary file is left
    ['part-demo.parquet']
    """
    import pyarrow as pa  # heavy optional: pyarrow
    import pyarrow.parquet as pq  # heavy optional: pyarrow

    table = pa.Table.from_pylist(rows, schema=schema())
    tmp = out / f".{name}.tmp-{os.getpid()}"
    pq.write_table(table, tmp)
    os.replace(tmp, out / name)


def read_dataset(out: Path) -> dict[str, list]:
    """All rows of a sweep as columns (lists), sorted by design key then sensor.

    Examples
    --------
    >>> import tempfile
    >>> from .grid import design_grid
    >>> points = design_grid([90.0], [90.0, 100.0], [54.7356103172], [90.0])
    >>> spec = SweepSpec(sensors=("theta3A",), samples=5, mle=False)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     _ = run_sweep(points, spec, Path(tmp), workers=0)
    ...     data = read_dataset(Path(tmp))
    >>> len(data["key"]), data["alpha2_deg"]
    (2, [100.0, 90.0])
    """
    import pyarrow as pa  # heavy optional: pyarrow
    import pyarrow.parquet as pq  # heavy optional: pyarrow

    files = sorted(Path(out).glob("part-*.parquet"))
    if not files:
        return {}
    # parts of an older spmkin lack the newer columns: they read as None
    table = pa.concat_tables([pq.read_table(f) for f in files], promote_options="default")
    rows = sorted(table.to_pylist(), key=lambda r: (r["key"], r["sensor"]))
    return {k: [r[k] for r in rows] for k in rows[0]} if rows else {}


def chunk(points: list[DesignPoint], size: int) -> list[list[DesignPoint]]:
    """chunk.

    Examples
    --------
    >>> chunk(list(range(5)), 2)
    [[0, 1], [2, 3], [4]]
    """
    return [points[i:i + size] for i in range(0, len(points), size)]


def calibrate(points: list[DesignPoint], spec: SweepSpec, target_s: float = 0.5) -> int:
    """Designs per task so that a task takes about ``target_s`` (the scheduler's overhead per
    task is then small).

    Examples
    --------
    >>> from .grid import design_grid
    >>> points = design_grid([90.0], [90.0], [54.7356103172], [90.0])
    >>> calibrate(points, SweepSpec(sensors=("theta3A",), samples=5, mle=False)) >= 1
    True
    >>> calibrate([], SweepSpec())
    1
    """
    if not points:
        return 1
    evaluate_design(points[0], spec)  # compile and warm up
    probe = points[:: max(1, len(points) // 4)][:4]
    t0 = time.perf_counter()
    for p in probe:
        evaluate_design(p, spec)
    per = max((time.perf_counter() - t0) / len(probe), 1e-4)
    return max(1, int(target_s / per))


def _check_spec(out: Path, spec: SweepSpec, resume: bool) -> None:
    """The settings of a sweep are stored with it (``spec.json``); resuming with other
    settings would mix rows of two experiments, so it is refused."""

    path = out / "spec.json"
    now = json.loads(json.dumps(dataclasses.asdict(spec)))
    if resume and path.exists():
        before = json.loads(path.read_text())
        diff = sorted(k for k in set(now) | set(before) if now.get(k) != before.get(k))
        if diff:
            raise InputError(f"--resume: {out} was run with other settings ({', '.join(diff)}: "
                             f"{[before.get(k) for k in diff]} then, {[now.get(k) for k in diff]}"
                             " now); use the same settings or another --out")
    atomic_write_text(path, json.dumps(now, indent=1))


def run_sweep(points: list[DesignPoint], spec: SweepSpec, out: Path, *, resume: bool = False,
              scheduler: str | None = None, workers: int | None = None,
              chunk_size: int | None = None,
              progress: Callable[[int, int, float], None] | None = None) -> dict:
    """Evaluate ``points`` and store their rows under ``out``.

    ``workers=0`` runs in this process without Dask; ``scheduler`` connects to a running Dask
    cluster; otherwise a ``LocalCluster`` with ``workers`` processes (default: the cores).
    ``progress(designs_done, designs_total, seconds)`` is called as chunks finish.

    Examples
    --------
    >>> import tempfile
    >>> from .grid import design_grid
    >>> points = design_grid([90.0], [90.0, 100.0], [54.7356103172], [90.0])
    >>> spec = SweepSpec(sensors=("theta3A",), samples=5, mle=False)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     first = run_sweep(points[:1], spec, Path(tmp), workers=0)
    ...     again = run_sweep(points, spec, Path(tmp), workers=0, resume=True)
    >>> first["designs"], again["designs"], again["skipped"]
    (1, 1, 1)
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if not resume and any(out.glob("part-*.parquet")):
        raise FileExistsError(f"{out} already holds a sweep; use --resume or another --out")
    _check_spec(out, spec, resume)
    done = stored_keys(out) if resume else set()
    todo = [p for p in points if p.key not in done]
    n_workers = 1 if workers == 0 else (workers or os.cpu_count() or 1)
    # tasks of about 0.5 s, but at least four per worker while there is work enough
    size = chunk_size or max(1, min(calibrate(todo, spec),
                                    math.ceil(len(todo) / (4 * n_workers))))
    chunks = chunk(todo, size)
    if workers == 0 and chunks:
        warm_up(spec)  # the kernels loaded before the clock starts, as on a Dask worker
    baseline = einsum_baseline()  # while no worker is busy
    t0 = time.perf_counter()
    finished = 0
    busy = 0.0

    def record(ch, result):
        nonlocal finished, busy
        rows, seconds = result
        write_part(out, part_name(ch), rows)
        finished += len(ch)
        busy += seconds
        if progress:
            progress(finished, len(todo), time.perf_counter() - t0)

    if workers == 0:
        for ch in chunks:
            record(ch, _timed_chunk(ch, spec))
        t_end = time.perf_counter()
    else:
        import dask  # heavy optional: dask
        from dask.distributed import Client, LocalCluster, as_completed  # heavy optional: dask

        cluster = None
        if scheduler:
            client = Client(scheduler)
        else:
            # Dask's sampling profiler walks the task thread's stack every 10 ms under the
            # GIL, a cost to a sweep's Python-bound tasks: a local cluster runs without it
            with dask.config.set({"distributed.worker.profile.enabled": False}):
                cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1,
                                       threads_per_worker=1, processes=True,
                                       dashboard_address=None)
            client = Client(cluster)
        try:
            if chunks:
                client.run(warm_up, spec)
            # rates exclude the cluster's start-up and each worker's first load of the kernels
            t0 = time.perf_counter()
            futures = {}
            for ch in chunks:
                fut = client.submit(_timed_chunk, ch, spec, key=part_name(ch)[:-8],
                                    pure=True, retries=3)
                futures[fut] = ch
            for fut in as_completed(futures):
                record(futures[fut], fut.result())
            t_end = time.perf_counter()  # the cluster's shut-down is not the sweep's time
            n_workers = max(1, len(client.scheduler_info().get("workers", {})))
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    seconds = t_end - t0
    summary: dict = {"designs": len(todo), "skipped": len(points) - len(todo),
                     "chunks": len(chunks), "chunk_size": size, "seconds": seconds,
                     "solves": len(todo) * solves_per_design(spec), "workers": n_workers,
                     "busy_seconds": busy, "baseline_per_s": max(baseline, einsum_baseline())}
    summary["rate"] = rate_line(summary)
    atomic_write_text(out / "timing.json", json.dumps(summary, indent=1))
    return summary

"""spmkin sweep: the same rows in one process, on a LocalCluster and on a real Dask cluster;
resume after a kill; a lost worker; metrics on designs where they are known."""

import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from spmkin.cli import main
from spmkin.sweep.engine import read_dataset, run_sweep
from spmkin.sweep.grid import design_grid, parse_values, parse_working_modes
from spmkin.sweep.metrics import SweepSpec

SPEC = SweepSpec(sensors=("theta2A", "theta3A"), samples=30)
POINTS = design_grid([45.0, 60.0, 75.0], [90.0, 105.0], [54.7356103172, 70.0])
CLI = [sys.executable, "-m", "spmkin.cli", "sweep", "--alpha1", "40:80:10", "--alpha2",
       "80:120:10", "--beta", "54.7356103172", "--samples", "20", "--chunk", "1"]


def same(a: dict, b: dict) -> bool:
    if set(a) != set(b) or len(a["key"]) != len(b["key"]):
        return False
    for k in a:
        for x, y in zip(a[k], b[k], strict=True):
            if not (x == y or (isinstance(x, float) and math.isnan(x) and math.isnan(y))):
                return False
    return True


def free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def start_cluster(n_workers=2):
    port = free_port()
    env = os.environ | {"DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    sched = subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1",
                              "--port", str(port), "--no-dashboard"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    address = f"tcp://127.0.0.1:{port}"
    workers = [subprocess.Popen([sys.executable, "-m", "dask", "worker", address, "--nthreads",
                                 "1", "--nworkers", "1", "--no-dashboard", "--no-nanny"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
               for _ in range(n_workers)]
    from dask.distributed import Client

    deadline = time.time() + 60
    while True:
        try:
            with Client(address, timeout=5) as c:
                if len(c.scheduler_info()["workers"]) >= n_workers:
                    break
        except OSError:
            pass
        if time.time() > deadline:
            raise RuntimeError("the dask cluster did not start")
        time.sleep(0.5)
    return address, sched, workers


def stop(*procs):
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()


def test_grid_parsing():
    assert parse_values("30:40:5", "a") == [30.0, 35.0, 40.0]
    assert parse_values("54.7356,70", "b") == [54.7356, 70.0]
    assert parse_working_modes("+-+") == [(1, -1, 1)]
    assert len(parse_working_modes("all")) == 8
    from spmkin import InputError

    with pytest.raises(InputError, match="alpha2"):
        design_grid([40.0], [190.0], [50.0])
    with pytest.raises(InputError, match="start:stop:step"):
        parse_values("3:x", "alpha1")


def test_same_rows_in_process_on_a_local_cluster_and_on_a_real_cluster(tmp_path):
    run_sweep(POINTS, SPEC, tmp_path / "inproc", workers=0)
    run_sweep(POINTS, SPEC, tmp_path / "local", workers=2, chunk_size=2)
    address, sched, workers = start_cluster(2)
    try:
        run_sweep(POINTS, SPEC, tmp_path / "cluster", scheduler=address, chunk_size=3)
    finally:
        stop(*workers, sched)
    a = read_dataset(tmp_path / "inproc")
    assert len(a["key"]) == len(POINTS) * 2
    assert same(a, read_dataset(tmp_path / "local"))
    assert same(a, read_dataset(tmp_path / "cluster"))


def test_resume_after_a_kill_gives_every_row_once(tmp_path):
    full, part = tmp_path / "full", tmp_path / "part"
    cli = CLI[:5] + ["40:80:5", "--alpha2", "80:120:5"] + CLI[8:]  # 81 designs: time to kill
    subprocess.run(cli + ["--workers", "0", "--out", str(full)], check=True,
                   capture_output=True)
    proc = subprocess.Popen(cli + ["--workers", "0", "--out", str(part)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while len(list(part.glob("part-*.parquet"))) < 5 and time.time() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    n_before = len(list(part.glob("part-*.parquet")))
    assert 5 <= n_before < 81
    assert main(cli[3:] + ["--workers", "0", "--out", str(part)]) == 2  # exists: no clobber
    subprocess.run(cli + ["--workers", "0", "--out", str(part), "--resume"], check=True,
                   capture_output=True)
    a, b = read_dataset(full), read_dataset(part)
    keys = list(zip(b["key"], b["sensor"], strict=True))
    assert len(keys) == len(set(keys)) == 81 * 2
    assert same(a, b)


def test_a_lost_worker_loses_and_duplicates_nothing(tmp_path):
    address, sched, workers = start_cluster(2)
    out = tmp_path / "lost"
    try:
        proc = subprocess.Popen(CLI + ["--scheduler", address, "--out", str(out)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        deadline = time.time() + 60
        while len(list(out.glob("part-*.parquet"))) < 3 and time.time() < deadline:
            time.sleep(0.05)
        workers[0].kill()
        _, err = proc.communicate(timeout=180)
        assert proc.returncode == 0, err
    finally:
        stop(*workers, sched)
    b = read_dataset(out)
    keys = list(zip(b["key"], b["sensor"], strict=True))
    assert len(keys) == len(set(keys)) == 25 * 2
    full = tmp_path / "ref"
    run_sweep(design_grid(parse_values("40:80:10", ""), parse_values("80:120:10", ""),
                          [54.7356103172]), SweepSpec(samples=20), full, workers=0)
    assert same(read_dataset(full), b)


def test_metrics_where_they_are_known(tmp_path):
    # the default design: its central singularity lies inside the 26 deg cone, phi 40..60
    haptic = design_grid([50.0], [105.0], [math.degrees(math.acos(1 / math.sqrt(3)))],
                         [-84.1551], working_modes=[(-1, -1, -1)])
    run_sweep(haptic, SweepSpec(samples=200), tmp_path / "h", workers=0)
    h = read_dataset(tmp_path / "h")
    assert h["parallel_closest"] == [0.0, 0.0] and all(h["parallel_crossed"])
    assert h["reachable_fraction"] == [1.0, 1.0]
    assert all(0.01 < v < 0.5 for v in h["mle_p90_deg"])
    # the Agile Eye at its isotropic pose: eta = 1; its theta2A closed form is ill-posed
    eye = design_grid([90.0], [90.0], [math.degrees(math.acos(1 / math.sqrt(3)))], [90.0])
    run_sweep(eye, SweepSpec(samples=5, cone_deg=0.0, phi_deg=(0.0, 0.0)), tmp_path / "e",
              workers=0)
    e = read_dataset(tmp_path / "e")
    assert e["eta_max"][0] == pytest.approx(1.0, abs=1e-9)
    run_sweep(eye, SweepSpec(samples=50, cone_deg=20.0, phi_deg=(-10.0, 10.0)),
              tmp_path / "e2", workers=0)
    e2 = read_dataset(tmp_path / "e2")
    row = dict(zip(e2["sensor"], e2["cf_ill_posed_fraction"], strict=True))
    # theta3A: well conditioned everywhere here; a few percent of the noisy samples fall below
    # the redundant FK's noise margin (a trust check, spmkin.redundant) and are flagged
    assert row["theta2A"] >= 0.9 and row["theta3A"] <= 0.1
    # the report of a sweep
    assert main(["sweep-report", str(tmp_path / "h")]) == 0
    assert (tmp_path / "h" / "report.html").exists()
    assert Path(tmp_path / "h" / "figures" / "pareto.png").stat().st_size > 5000


def test_sweep_cli_takes_fixed_parts_from_a_design(tmp_path, capsys):
    toml = tmp_path / "d.toml"
    toml.write_text("alpha1_deg = 55\nalpha2_deg = 100\nbeta_deg = 60\neta0_deg = 10\n"
                    "gamma_deg = 40\nworking_mode = [1, -1, 1]\n")
    out = tmp_path / "s"
    assert main(["sweep", "--design", str(toml), "--alpha2", "90,100", "--samples", "10",
                 "--workers", "0", "--out", str(out)]) == 0
    d = read_dataset(out)
    assert sorted(set(d["alpha2_deg"])) == [90.0, 100.0]
    assert set(d["alpha1_deg"]) == {55.0} and set(d["gamma_deg"]) == {40.0}
    assert set(d["working_mode"]) == {"+-+"} and set(d["eta0_deg"]) == {10.0}
    assert main(["sweep", "--samples", "5", "--workers", "0", "--out", str(tmp_path / "x")]) == 2
    assert "--alpha1 is needed" in capsys.readouterr().err
    assert main(["sweep", "--alpha1", "50", "--alpha2", "100", "--sensors", "theta1A",
                 "--workers", "0", "--out", str(tmp_path / "y")]) == 2


def test_a_sweep_reports_its_rate_per_worker_against_a_baseline_of_the_same_run(tmp_path):
    import json

    points = design_grid([50.0, 60.0], [100.0], [54.7356103172])
    summary = run_sweep(points, SweepSpec(sensors=("theta3A",), samples=10), tmp_path,
                        workers=0)
    assert summary["workers"] == 1 and summary["solves"] == 2 * 10 * 2
    assert 0 < summary["busy_seconds"] <= summary["seconds"]
    assert summary["baseline_per_s"] > 0
    assert "per worker (1 workers" in summary["rate"] and "baseline" in summary["rate"]
    assert json.loads((tmp_path / "timing.json").read_text())["rate"] == summary["rate"]
    assert main(["sweep-report", str(tmp_path)]) == 0
    assert "einsum" in (tmp_path / "report.md").read_text()

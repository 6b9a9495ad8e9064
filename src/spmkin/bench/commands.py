"""The command line's figures of ``spmkin bench``: ``spmkin stream`` (from a file, from a ROS 2
bag, at 1 kHz through a pipe and UDP, its start-up) and ``spmkin ik`` / ``fk`` on 200 000 rows,
each as a real subprocess against numpy.loadtxt and the library in this process."""

from __future__ import annotations

import math
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

from ..design import Design
from ..inverse import inverse_kinematics
from ..redundant import forward_kinematics_redundant
from ..sensors import ALL_SENSORS
from .solvers import sample_workspace
from .tracker import tracker_motion


# ------------------------------------------------------------------ the stream command
def _stream_stats(stderr: str) -> dict:
    m = re.search(r"(\d+) records .* in ([\d.]+) s; latency read->write p50 ([\d.]+) us, "
                  r"p99 ([\d.]+) us, max ([\d.]+) us", stderr)
    if not m:
        raise RuntimeError(f"spmkin stream gave no statistics: {stderr[-500:]}")
    n, sec, p50, p99, mx = m.groups()
    return {"records": int(n), "seconds": float(sec), "p50_us": float(p50),
            "p99_us": float(p99), "max_us": float(mx)}


def run_stream_bench(design: Design, quick: bool = False, busy_poll: bool = True) -> dict:
    """``spmkin stream`` as a real subprocess: throughput from a file, and latency at 1 kHz
    through a pipe and through UDP on loopback (nothing may be dropped).

    The stream is a smooth 1 kHz motion (:func:`~spmkin.bench.tracker.tracker_motion`, read
    with 0.04 deg of noise): what a device sends, and what the targets are for. The same
    number of independent random workspace poses (a jump at every sample, so the tracker
    searches again at each) is timed from a file too, as the worst case (``file_random``).

    Examples
    --------
    >>> s = run_stream_bench(Design.preset("haptic"), quick=True)  # doctest: +SKIP
    >>> sorted(s)  # doctest: +SKIP
    ['file', 'pipe_1khz', 'startup', 'udp_1khz']
    """

    n_file = 5_000 if quick else 100_000
    seconds = 0.5 if quick else 3.0
    sensors = ("theta1A", "theta1B", "theta1C", "theta3A")
    name = design.name if design.name in ("haptic", "agile_eye") else "haptic"
    if name != design.name:
        design = Design.preset(name)
    # a stream: a smooth 1 kHz motion (the tracker bench's), read with 0.04 deg of noise
    _, joints = tracker_motion(design, n_file, seed=3)
    cols = [ALL_SENSORS.index(s) for s in sensors]
    noise = np.random.default_rng(3).normal(scale=0.04, size=(n_file, len(sensors)))
    rows = np.degrees(joints[:, cols]) + noise
    # the worst case: independent random poses, a jump at every sample (re-acquired each time)
    _, t1, _, t3 = sample_workspace(design, n_file, seed=3)
    jumps = np.degrees(np.column_stack([t1, t3[:, 0]]))

    def csv_lines(values):
        return [",".join([f"{i / 1000:.3f}"] + [repr(float(v)) for v in r])
                for i, r in enumerate(values)]

    lines = csv_lines(rows)
    cmd = [sys.executable, "-m", "spmkin.cli", "stream", "--design", name, "--stats",
           "--sensors", ",".join(sensors)]
    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        files = (("file", lines), ("file_random", csv_lines(jumps)))
        for key, text in files:
            path = f"{tmp}/{key}.csv"
            with open(path, "w") as fh:
                fh.write("t," + ",".join(sensors) + "\n" + "\n".join(text) + "\n")
            # a first run on a few lines, not timed: a kernel that no earlier run of this
            # installation used compiles now (it had made the first file 4x slower)
            with open(f"{tmp}/warm.csv", "w") as fh:
                fh.write("t," + ",".join(sensors) + "\n" + "\n".join(text[:2000]) + "\n")
            subprocess.run(cmd + [f"{tmp}/warm.csv", "-o", f"{tmp}/warm_out.csv"],
                           capture_output=True, text=True, check=True)
        for key, _text in files:
            path = f"{tmp}/{key}.csv"
            done = subprocess.run(cmd + [path, "-o", f"{tmp}/out.csv"], capture_output=True,
                                  text=True, check=True)
            s = _stream_stats(done.stderr)
            loadtxt = n_file / _wall(lambda path=path: np.loadtxt(path, delimiter=",",
                                                                  skiprows=1), 3)
            out[key] = s | {"samples_per_s": s["records"] / s["seconds"], "target_per_s": 1e5,
                            "loadtxt_per_s": loadtxt,
                            "loadtxt_ratio": s["records"] / s["seconds"] / loadtxt,
                            "target_loadtxt_ratio": STREAM_LOADTXT_RATIO}
        out["startup"] = _stream_startup(cmd, lines[0], rounds=1 if quick else 3)
        try:  # the same samples from a ROS 2 bag (JointState, rad), next to the CSV file
            from ..stream.mcap import write_joint_states

            bag = f"{tmp}/in.mcap"
            write_joint_states(bag, np.arange(n_file) / 1000.0,
                               {s: np.radians(rows[:, k]) for k, s in enumerate(sensors)})
            done = subprocess.run(cmd + ["--mcap-in", bag, "-o", f"{tmp}/out2.csv"],
                                  capture_output=True, text=True, check=True)
            s = _stream_stats(done.stderr)
            out["mcap_file"] = s | {"samples_per_s": s["records"] / s["seconds"]}
            done = subprocess.run(cmd + ["--mcap-in", bag, "--mcap-out", f"{tmp}/out.mcap"],
                                  capture_output=True, text=True, check=True)
            s = _stream_stats(done.stderr)
            out["mcap_to_mcap"] = s | {"samples_per_s": s["records"] / s["seconds"]}
        except ImportError:  # the extra ros is not installed
            pass
        # 1 kHz through a pipe
        n_live = int(1000 * seconds)
        live = cmd + (["--busy-poll"] if busy_poll else [])
        # stdin and stdout both pipes, as in a pipeline; a thread drains the output

        proc = subprocess.Popen(live, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        assert proc.stdin is not None and proc.stdout is not None and proc.stderr is not None
        proc.stderr.readline()  # "ready": its kernels are loaded
        counted: list[int] = []
        piped_out = proc.stdout  # narrowed above; a lambda does not keep the narrowing
        drain = threading.Thread(target=lambda: counted.append(sum(1 for _ in piped_out)))
        drain.start()
        _paced(lambda line: (proc.stdin.write(line + "\n"), proc.stdin.flush()),
               lines[:n_live])
        proc.stdin.close()
        err = proc.stderr.read()
        proc.wait()
        drain.join()
        s = _stream_stats(err)
        written = counted[0] - 1  # less the header
        out["pipe_1khz"] = s | {"sent": n_live, "written": written, "target_p99_us": 200.0}
        # 1 kHz through UDP on loopback
        rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        rx.bind(("127.0.0.1", 0))
        rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
        probe.close()
        proc = subprocess.Popen(live + ["--udp", f"127.0.0.1:{port}", "--udp-out",
                                       f"127.0.0.1:{rx.getsockname()[1]}",
                                       "--idle-timeout", "1.0"], stderr=subprocess.PIPE,
                                text=True)
        assert proc.stderr is not None
        proc.stderr.readline()  # "listening on ..."
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        _paced(lambda line: tx.sendto(line.encode(), ("127.0.0.1", port)), lines[:n_live])
        err = proc.stderr.read()
        proc.wait()
        rx.settimeout(0.5)
        received = 0
        try:
            while True:
                rx.recv(65536)
                received += 1
        except TimeoutError:
            pass
        rx.close()
        tx.close()
        s = _stream_stats(err)
        out["udp_1khz"] = s | {"sent": n_live, "received": received, "target_p99_us": 200.0}
    return out


#: Command-line targets (issue 20): ``spmkin ik`` and ``spmkin fk --sensor theta3A`` on a file
#: take at most CLI_RATIO x (numpy.loadtxt of the same file + the library call); ``spmkin
#: stream`` from a file runs at least STREAM_LOADTXT_RATIO x numpy.loadtxt's rate on the same
#: lines; ``spmkin --help`` returns within HELP_S seconds.
CLI_RATIO = 2.0
STREAM_LOADTXT_RATIO = 0.4
HELP_S = 0.5


def _wall(fn, rounds: int) -> float:
    """The best wall time (s) of ``rounds`` calls of fn."""
    best = math.inf
    for _ in range(rounds):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def run_cli_bench(design: Design, quick: bool = False) -> dict:
    """The command line as real subprocesses against the library plus numpy.loadtxt of the
    same CSV in this process; ``spmkin --help``'s start-up.

    Examples
    --------
    >>> c = run_cli_bench(Design.preset("haptic"), quick=True)  # doctest: +SKIP
    >>> sorted(c)  # doctest: +SKIP
    ['fk', 'help', 'ik']
    """
    from ..rotations import euler_from_rotation, rotation_from_euler

    n = 20_000 if quick else 200_000
    rounds = 1 if quick else 3
    R, _t1, _t2, _t3 = sample_workspace(design, n, seed=4)
    name = design.name if design.name in ("haptic", "agile_eye") else "haptic"
    if name != design.name:
        design = Design.preset(name)
    cli = [sys.executable, "-m", "spmkin.cli"]
    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        ik_in, ik_out, fk_out = f"{tmp}/ik.csv", f"{tmp}/joints.csv", f"{tmp}/fk.csv"
        np.savetxt(ik_in, np.degrees(euler_from_rotation(R)), delimiter=",",
                   header="psi,theta,phi", comments="", fmt="%.17g")

        def ik_lib():
            e = np.radians(np.loadtxt(ik_in, delimiter=",", skiprows=1))
            return inverse_kinematics(design, rotation_from_euler(*e.T)).joints

        def fk_lib():
            t = np.radians(np.loadtxt(ik_out, delimiter=",", skiprows=1, usecols=(0, 1, 2, 6)))
            return forward_kinematics_redundant(design, t[:, :3], "theta3A", t[:, 3]).R

        runs = {"ik": (cli + ["ik", "--design", name, ik_in, "-o", ik_out], ik_lib),
                "fk": (cli + ["fk", "--design", name, "--sensor", "theta3A", ik_out, "-o",
                              fk_out], fk_lib)}
        for key, (cmd, lib) in runs.items():
            sec = _wall(lambda cmd=cmd: subprocess.run(cmd, check=True, capture_output=True),
                        rounds)
            base = _wall(lib, rounds)
            out[key] = {"rows": n, "cli_s": sec, "library_loadtxt_s": base,
                        "ratio": sec / base, "target_ratio": CLI_RATIO}
    sec = _wall(lambda: subprocess.run(cli + ["--help"], check=True, capture_output=True),
                3 if quick else 5)
    out["help"] = {"seconds": sec, "target_s": HELP_S}
    return out


def format_cli_report(c: dict) -> str:
    """The command-line section of the report: ``spmkin ik`` / ``fk`` against the library
    plus ``numpy.loadtxt`` with the 2x target, and ``spmkin --help``'s start-up.

    Examples
    --------
    >>> one = {"rows": 10, "cli_s": 1.0, "library_loadtxt_s": 0.8, "ratio": 1.25,
    ...        "target_ratio": 2.0}
    >>> print(format_cli_report({"ik": one, "fk": one,
    ...                          "help": {"seconds": 0.3, "target_s": 0.5}}).splitlines()[1])
      spmkin ik on 10 rows: 1 s, 1.25x numpy.loadtxt + the library (target <= 2x: met)
    """
    lines = ["command line (real subprocesses, best of the rounds):"]
    for key, what in (("ik", "spmkin ik"), ("fk", "spmkin fk --sensor theta3A")):
        r = c[key]
        lines.append(f"  {what} on {r['rows']} rows: {r['cli_s']:.3g} s, {r['ratio']:.3g}x "
                     f"numpy.loadtxt + the library (target <= {r['target_ratio']:g}x: "
                     f"{'met' if r['ratio'] <= r['target_ratio'] else 'NOT met'})")
    h = c["help"]
    lines.append(f"  spmkin --help: {h['seconds']:.2f} s (target <= {h['target_s']:g} s: "
                 f"{'met' if h['seconds'] <= h['target_s'] else 'NOT met'})")
    return "\n".join(lines)


def _stream_startup(cmd, line: str, rounds: int = 3) -> dict:
    """Start-up of ``spmkin stream``: seconds from the spawn to its "ready" line (imports,
    design, compiled kernels loaded) and to the exit after one sample through a pipe (the
    first record written); the median over ``rounds`` runs."""

    ready, total = [], []
    for _ in range(rounds):
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        assert proc.stdin is not None and proc.stdout is not None and proc.stderr is not None
        proc.stderr.readline()  # "ready": the stream reads its first line after this
        ready.append(time.perf_counter() - t0)
        proc.stdin.write(line + "\n")
        proc.stdin.close()
        proc.stdout.read()
        proc.stderr.read()
        proc.wait(timeout=120)
        total.append(time.perf_counter() - t0)
    return {"ready_s": statistics.median(ready), "one_sample_s": statistics.median(total),
            "rounds": rounds, "target_s": 1.0}


def _paced(send, lines, rate: float = 1000.0) -> None:
    """Send lines at ``rate`` per second, sleeping between them as a device driver would
    (a short spin only for the last 0.2 ms, so the sender leaves the cores free)."""
    start = time.perf_counter()
    for i, line in enumerate(lines):
        due = start + i / rate
        while (left := due - time.perf_counter()) > 0:
            if left > 2e-4:
                time.sleep(left - 2e-4)
        send(line)


def format_stream_report(s: dict) -> str:
    """The stream's part of the report as text: from a file (smooth motion and random poses),
    from a bag, the start-up and the 1 kHz latencies.

    Examples
    --------
    >>> lat = {"p50_us": 40.0, "p99_us": 90.0, "max_us": 300.0, "written": 500, "sent": 500,
    ...        "received": 500}
    >>> s = {"file": {"samples_per_s": 2.5e5, "target_per_s": 1e5}, "pipe_1khz": lat,
    ...      "udp_1khz": lat, "startup": {"ready_s": 0.5, "one_sample_s": 0.6, "target_s": 1.0}}
    >>> print(format_stream_report(s).splitlines()[1])
      from a file (a smooth 1 kHz motion): 2.5e+05 samples/s (target >= 100000: met)
    """
    f, p, u = s["file"], s["pipe_1khz"], s["udp_1khz"]
    st = s["startup"]
    return "\n".join([
        "spmkin stream (a real subprocess; at 1 kHz with --busy-poll):",
        f"  from a file (a smooth 1 kHz motion): {f['samples_per_s']:.3g} samples/s "
        f"(target >= 100000: {'met' if f['samples_per_s'] >= f['target_per_s'] else 'NOT met'})",
    ] + ([f"  from a file: {f['loadtxt_ratio']:.3g}x numpy.loadtxt's rate on the same lines "
          f"({f['loadtxt_per_s']:.3g} /s; target >= {f['target_loadtxt_ratio']:g}x: "
          f"{'met' if f['loadtxt_ratio'] >= f['target_loadtxt_ratio'] else 'NOT met'})"]
         if "loadtxt_ratio" in f else []) + (
        [f"  from a file of random poses (a jump at every sample, the worst case): "
         f"{s['file_random']['samples_per_s']:.3g} samples/s, "
         f"{s['file_random']['loadtxt_ratio']:.3g}x numpy.loadtxt"]
        if "file_random" in s else []) + [
        f"  start-up: ready after {st['ready_s']:.2f} s, one sample in and out in "
        f"{st['one_sample_s']:.2f} s (target < {st['target_s']:g} s: "
        f"{'met' if st['one_sample_s'] < st['target_s'] else 'NOT met'})",
        f"  pipe at 1 kHz: p50 {p['p50_us']:.0f} us, p99 {p['p99_us']:.0f} us, max "
        f"{p['max_us']:.0f} us; {p['written']}/{p['sent']} written (p99 target 200 us: "
        f"{'met' if p['p99_us'] <= 200 else 'NOT met'})",
        f"  UDP at 1 kHz: p50 {u['p50_us']:.0f} us, p99 {u['p99_us']:.0f} us, max "
        f"{u['max_us']:.0f} us; {u['received']}/{u['sent']} received (p99 target 200 us: "
        f"{'met' if u['p99_us'] <= 200 else 'NOT met'})",
    ] + [f"  {label}: {s[key]['samples_per_s']:.3g} samples/s "
         f"({s[key]['samples_per_s'] / f['samples_per_s']:.2f} x the CSV file)"
         for key, label in (("mcap_file", "from a ROS 2 bag (JointState) to CSV"),
                            ("mcap_to_mcap", "from a bag to a bag (Imu + status)"))
         if key in s])

"""The solvers' figures of ``spmkin bench``: latency and batch throughput of IK, FK, the
redundant closed form and the MLE against baselines timed in the same run (numpy's
vectorised IK, scipy's fsolve and least_squares, numpy's ``einsum('nij,nj->ni')``), with the
fraction of the machine's floating-point peak (:mod:`.peak`), and the velocity/torque maps.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field

import numpy as np

from ..atomic import atomic_write_text
from ..design import Design
from ..forward import forward_kinematics
from ..fusion.mle import estimate
from ..inverse import inverse_kinematics
from ..redundant import forward_kinematics_redundant
from ..rotations import rotation_from_rotvec
from ..sensors import ACTUATED, ALL_SENSORS
from ..timing import latency, machine_description, throughput
from .peak import fraction_of_peak, peak_flops
from .tracker import format_tracker_report, run_tracker_bench

#: Targets of the core issue (single-call seconds, batch samples/s).
TARGETS = {
    "inverse_kinematics": {"batch_per_s": 5e6},
    "forward_kinematics": {"single_s": 100e-6, "batch_per_s": 1e5},
    "forward_kinematics_redundant": {"single_s": 10e-6, "batch_per_s": 2e6},
    "estimate_mle_4_sensors": {"single_s": 50e-6, "batch_per_s": 2e5},
}
#: Batch throughput as a fraction of numpy's ``einsum('nij,nj->ni')`` (a 3x3 matrix times a
#: 3-vector per sample) over the same batch size, timed in the same run (issue 20).
EINSUM_TARGETS = {"inverse_kinematics": 0.75, "forward_kinematics_redundant": 0.4,
                  "forward_kinematics": 0.04, "estimate_mle_4_sensors": 0.04}


@dataclass
class BenchRow:
    """One solver's figures: single-call latency and batch rate, its baseline's, its targets.

    Examples
    --------
    >>> row = BenchRow("inverse_kinematics", single_s=4e-6, batch_per_s=2e7, batch_size=1000,
    ...                baseline="numpy", baseline_single_s=4e-5, baseline_batch_per_s=4e6)
    >>> round(row.single_speedup, 6), round(row.batch_speedup, 6)
    (10.0, 5.0)
    """
    name: str
    single_s: float
    batch_per_s: float
    batch_size: int
    baseline: str
    baseline_single_s: float
    baseline_batch_per_s: float
    targets: dict = field(default_factory=dict)

    @property
    def single_speedup(self) -> float:
        """The baseline's single-call time over ours (above 1: we are faster).

        Examples
        --------
        >>> row = BenchRow("inverse_kinematics", single_s=4e-6, batch_per_s=2e7, batch_size=1000,
        ...                baseline="numpy", baseline_single_s=4e-5, baseline_batch_per_s=4e6)
        >>> round(row.single_speedup, 6)  # the baseline's time over ours
        10.0
        """
        return self.baseline_single_s / self.single_s

    @property
    def batch_speedup(self) -> float:
        """Our batch rate over the baseline's (above 1: we are faster).

        Examples
        --------
        >>> row = BenchRow("inverse_kinematics", single_s=4e-6, batch_per_s=2e7, batch_size=1000,
        ...                baseline="numpy", baseline_single_s=4e-5, baseline_batch_per_s=4e6)
        >>> round(row.batch_speedup, 6)  # our rate over the baseline's
        5.0
        """
        return self.batch_per_s / self.baseline_batch_per_s


def sample_workspace(design: Design, n: int, seed: int = 0, spread: float = 0.3):
    """Reachable poses around the central position (phi uniform), with their joint angles.

    Examples
    --------
    >>> R, t1, t2, t3 = sample_workspace(Design.preset("haptic"), 5, seed=1)
    >>> R.shape, t1.shape, t3.shape
    ((5, 3, 3), (5, 3), (5, 3))
    """
    rng = np.random.default_rng(seed)
    R0 = design.central_rotation(rng.uniform(-np.pi, np.pi, 4 * n))
    rv = rng.normal(scale=spread, size=(4 * n, 3))
    R = rotation_from_rotvec(rv) @ R0
    ik = inverse_kinematics(design, R)
    keep = np.flatnonzero(ik.ok)[:n]
    if keep.size < n:
        raise RuntimeError("could not draw enough reachable poses for the benchmark")
    return R[keep], ik.theta1[keep], ik.theta2[keep], ik.theta3[keep]


# ------------------------------------------------------------------ baselines
def numpy_inverse_kinematics(design: Design, R: np.ndarray) -> np.ndarray:
    """The closed-form theta1 written in plain vectorised numpy (the IK baseline).

    Examples
    --------
    >>> d = Design.preset("haptic")
    >>> R, t1, _, _ = sample_workspace(d, 20)
    >>> bool(np.allclose(numpy_inverse_kinematics(d, R), t1))  # the baseline agrees with spmkin
    True
    """
    p = design.kernel_params
    v = np.einsum("...ij,kj->...ki", R, p.v_platform)
    a = p.link[:, 1] * np.einsum("kj,...kj->...k", p.m, v)
    b = p.link[:, 1] * np.einsum("kj,...kj->...k", p.um, v)
    c = p.link[:, 2] - p.link[:, 0] * np.einsum("kj,...kj->...k", p.u, v)
    rho = np.hypot(a, b)
    with np.errstate(invalid="ignore"):
        t = np.arctan2(b, a) - p.working_mode * np.arccos(np.clip(c / rho, -1, 1))
    return np.arctan2(np.sin(t), np.cos(t))


def fsolve_forward_kinematics(design: Design, theta1: np.ndarray, R_start: np.ndarray):
    """One assembly mode by ``scipy.optimize.fsolve`` on the three closure equations, started
    at ``R_start`` (what most engineers write first).

    Examples
    --------
    >>> from ..rotations import geodesic_angle
    >>> d = Design.preset("haptic")
    >>> R, t1, _, _ = sample_workspace(d, 1, seed=2)
    >>> R_fk = fsolve_forward_kinematics(d, t1[0], R[0])  # started at the answer: stays there
    >>> bool(geodesic_angle(R_fk, R[0]) < 1e-8)
    True
    """
    from scipy.optimize import fsolve  # heavy optional: scipy.optimize, only for this baseline

    w = design.intermediate_axes(theta1)
    vp = design.platform_axes
    ca2 = np.cos(design.alpha2_legs)

    def closure(rv):
        R = rotation_from_rotvec(rv) @ R_start
        return np.einsum("ki,ki->k", w, vp @ R.T) - ca2

    rv = fsolve(closure, np.zeros(3), xtol=1e-12)
    return rotation_from_rotvec(rv) @ R_start


def least_squares_estimate(design: Design, readings: np.ndarray, sensors, sigma: float,
                           R_start: np.ndarray) -> np.ndarray:
    """The MLE baseline: ``scipy.optimize.least_squares`` on the same weighted residuals,
    with joint angles from the inverse kinematics and numerical derivatives.

    Examples
    --------
    >>> from ..rotations import geodesic_angle
    >>> d = Design.preset("haptic")
    >>> R, t1, _, t3 = sample_workspace(d, 1, seed=2)
    >>> z = np.concatenate([t1[0], t3[0, :1]])  # theta1A..C and theta3A, noise-free
    >>> R_ls = least_squares_estimate(d, z, ("theta1A", "theta1B", "theta1C", "theta3A"),
    ...                               1e-3, R[0])
    >>> bool(geodesic_angle(R_ls, R[0]) < 1e-6)
    True
    """
    from scipy.optimize import least_squares  # heavy optional: scipy.optimize


    cols = [ALL_SENSORS.index(s) for s in sensors]

    def residual(rv):
        ik = inverse_kinematics(design, rotation_from_rotvec(rv) @ R_start)
        if not ik.ok:
            return np.full(len(cols), 1e3)
        return np.angle(np.exp(1j * (ik.joints[cols] - readings))) / sigma

    sol = least_squares(residual, np.zeros(3), xtol=1e-12)
    return rotation_from_rotvec(sol.x) @ R_start


def run_bench(design: Design, batch: int = 100_000, seed: int = 0, quick: bool = False
              ) -> dict:
    """Measure the three solvers and their baselines; returns a JSON-able report.

    Examples
    --------
    >>> report = run_bench(Design.preset("haptic"), batch=300, quick=True)  # doctest: +SKIP
    >>> [r["name"] for r in report["rows"]][0]  # doctest: +SKIP
    'inverse_kinematics'
    """
    if quick:
        batch = min(batch, 5_000)
    R, t1, _t2, t3 = sample_workspace(design, batch, seed)
    t3a = np.ascontiguousarray(t3[:, 0])
    n_base = 50 if quick else 300
    # warm starts a few degrees off the truth, as a tracking loop would have
    rng = np.random.default_rng(seed + 1)
    starts = rotation_from_rotvec(rng.normal(scale=np.radians(2.0), size=(n_base, 3))) @ R[:n_base]
    budget = 0.1 if quick else 0.4

    def fsolve_batch():
        for i in range(n_base):
            fsolve_forward_kinematics(design, t1[i], starts[i])

    fsolve_single = latency(lambda: fsolve_forward_kinematics(design, t1[0], starts[0]),
                            budget)
    fsolve_rate = throughput(fsolve_batch, n_base, rounds=1 if quick else 2)

    rows = [
        BenchRow(
            "inverse_kinematics",
            latency(lambda: inverse_kinematics(design, R[0]), budget),
            throughput(lambda: inverse_kinematics(design, R), batch),
            batch, "numpy vectorised closed form (theta1 only)",
            latency(lambda: numpy_inverse_kinematics(design, R[0]), budget),
            throughput(lambda: numpy_inverse_kinematics(design, R), batch),
        ),
        BenchRow(
            "inverse_kinematics_all_joints",
            latency(lambda: inverse_kinematics(design, R[0]).joints, budget),
            throughput(lambda: inverse_kinematics(design, R).joints, batch),
            batch, "numpy vectorised closed form (theta1 only)",
            latency(lambda: numpy_inverse_kinematics(design, R[0]), budget),
            throughput(lambda: numpy_inverse_kinematics(design, R), batch),
        ),
        BenchRow(
            "forward_kinematics",
            latency(lambda: forward_kinematics(design, t1[0]), budget),
            throughput(lambda: forward_kinematics(design, t1), batch),
            batch, "scipy fsolve, one mode, warm start", fsolve_single, fsolve_rate,
        ),
        BenchRow(
            "forward_kinematics_redundant",
            latency(lambda: forward_kinematics_redundant(design, t1[0], "theta3A", t3a[0]),
                    budget),
            throughput(lambda: forward_kinematics_redundant(design, t1, "theta3A", t3a), batch),
            batch, "scipy fsolve, one mode, warm start", fsolve_single, fsolve_rate,
        ),
    ]
    # maximum likelihood with the three actuated sensors and theta3A

    sigma = np.radians(0.04)
    noise = np.random.default_rng(seed + 2).normal(scale=sigma, size=(batch, 4))
    z = np.column_stack([t1, t3a]) + noise
    sensors = ACTUATED + ("theta3A",)
    batch_readings = {s: z[:, i] for i, s in enumerate(sensors)}
    one = {s: float(z[0, i]) for i, s in enumerate(sensors)}

    def ls_batch():
        for i in range(n_base):
            least_squares_estimate(design, z[i], sensors, sigma, starts[i])

    rows.append(BenchRow(
        "estimate_mle_4_sensors",
        latency(lambda: estimate(design, one, sigma), budget),
        throughput(lambda: estimate(design, batch_readings, sigma), batch),
        batch, "scipy least_squares on the same residuals, warm start",
        latency(lambda: least_squares_estimate(design, z[0], sensors, sigma, starts[0]),
                budget),
        throughput(ls_batch, n_base, rounds=1),
    ))
    for row in rows:
        row.targets = {k: {"target": v, "met": (getattr(row, k) <= v) if k == "single_s"
                           else (getattr(row, k) >= v)}
                       for k, v in TARGETS.get(row.name, {}).items()}
    einsum = throughput(lambda: np.einsum("nij,nj->ni", R, t1), batch, rounds=5)
    for row in rows:
        if row.name in EINSUM_TARGETS:
            ratio = row.batch_per_s / einsum
            row.targets["einsum_ratio"] = {"target": EINSUM_TARGETS[row.name], "ratio": ratio,
                                           "met": ratio >= EINSUM_TARGETS[row.name]}
    peak = peak_flops(512 if quick else 1024, rounds=2 if quick else 3)
    shares = fraction_of_peak({r.name: r.batch_per_s for r in rows}, peak)
    rows += statics_rows(design, R, budget, batch)  # velocities, torques, rendering
    return {
        "design": design.name,
        "machine": machine_description(),
        "einsum_per_s": einsum,
        "peak_flops": peak,
        "fraction_of_peak": shares,
        "rows": [asdict(r) | {"single_speedup": r.single_speedup,
                              "batch_speedup": r.batch_speedup} for r in rows],
        "tracker": run_tracker_bench(design, quick=quick, seed=seed),
    }



#: Targets of issue 18 for the velocity and torque maps: one call at most this many times one
#: numpy.linalg.solve of a 3x3 system timed in the same run; batches at least this rate.
STATICS_SINGLE_RATIO = 1.5
STATICS_BATCH_PER_S = 1e6


def statics_rows(design: Design, R: np.ndarray, budget: float, batch: int) -> list[BenchRow]:
    """Rows of the velocity/torque maps, the Jacobian and the renderer against numpy's solve
    of one 3x3 system (batch: of a stack of them), timed in the same run.

    Examples
    --------
    >>> rows = statics_rows(Design.preset("haptic"), sample_workspace(
    ...     Design.preset("haptic"), 300)[0], 0.01, 300)  # doctest: +SKIP
    >>> rows[0].name  # doctest: +SKIP
    'statics_motor_torques'
    """
    from ..haptics import Renderer, Spring
    from ..jacobians import velocity_analysis
    from ..statics import Prepared, angular_velocity, motor_torques

    rng = np.random.default_rng(18)
    A = rng.normal(size=(3, 3)) + 3.0 * np.eye(3)
    b = rng.normal(size=3)
    As = rng.normal(size=(batch, 3, 3)) + 3.0 * np.eye(3)
    bs = rng.normal(size=(batch, 3, 1))
    solve_one = latency(lambda: np.linalg.solve(A, b), budget)
    solve_many = throughput(lambda: np.linalg.solve(As, bs), batch)
    base = "numpy.linalg.solve of one 3x3 system (batch: a stack)"
    p = Prepared(design)
    R0 = np.ascontiguousarray(R[0])
    x = rng.normal(size=(batch, 3))
    x0 = np.ascontiguousarray(x[0])
    renderer = Renderer(design, [1.0, 1.0, 1.0], spring=Spring(R0, 2.0, 0.02))
    rows = [
        BenchRow("statics_motor_torques", latency(lambda: p.motor_torques(R0, x0), budget),
                 throughput(lambda: motor_torques(design, R, x), batch), batch, base,
                 solve_one, solve_many),
        BenchRow("statics_angular_velocity",
                 latency(lambda: p.angular_velocity(R0, x0), budget),
                 throughput(lambda: angular_velocity(design, R, x), batch), batch, base,
                 solve_one, solve_many),
        BenchRow("velocity_analysis_J", latency(lambda: velocity_analysis(design, R0).J, budget),
                 throughput(lambda: velocity_analysis(design, R).J, batch), batch, base,
                 solve_one, solve_many),
        BenchRow("haptics_render", latency(lambda: renderer.step(R0, x0), budget),
                 throughput(lambda: renderer.render(R, x), batch), batch, base,
                 solve_one, solve_many),
    ]
    for row in rows:
        ratio = row.single_s / row.baseline_single_s
        row.targets = {"single_ratio": {"target": STATICS_SINGLE_RATIO,
                                        "met": ratio <= STATICS_SINGLE_RATIO},
                       "batch_per_s": {"target": STATICS_BATCH_PER_S,
                                       "met": row.batch_per_s >= STATICS_BATCH_PER_S}}
    return rows


def format_report(report: dict) -> str:
    """The solvers' part of the report as text: one line per row, its targets, the tracker.

    Examples
    --------
    >>> row = BenchRow("inverse_kinematics", single_s=4e-6, batch_per_s=2e7, batch_size=1000,
    ...                baseline="numpy", baseline_single_s=4e-5, baseline_batch_per_s=4e6)
    >>> from dataclasses import asdict
    >>> report = {"design": "haptic", "machine": machine_description(),
    ...           "rows": [asdict(row) | {"single_speedup": row.single_speedup,
    ...                                   "batch_speedup": row.batch_speedup}]}
    >>> print(format_report(report).splitlines()[3][:60].rstrip())
    inverse_kinematics                  4.00 us      2e+07 /s
    """
    m = report["machine"]
    lines = [
        f"spmkin bench: design {report['design']}; {m['cpu_count']} cores, "
        f"{m['processor']}, numba {m['numba']} ({m['numba_threads']} threads)",
        "",
        f"{'operation':30s} {'single call':>12s} {'batch':>14s}   baseline "
        f"{'single':>10s} {'batch':>12s} {'x single':>9s} {'x batch':>9s}",
    ]
    for r in report["rows"]:
        lines.append(
            f"{r['name']:30s} {r['single_s'] * 1e6:9.2f} us {r['batch_per_s']:10.3g} /s   "
            f"{'':8s} {r['baseline_single_s'] * 1e6:7.1f} us {r['baseline_batch_per_s']:9.3g} /s"
            f" {r['single_speedup']:8.1f}x {r['batch_speedup']:8.1f}x")
        lines.append(f"{'':30s} baseline: {r['baseline']}")
        for key, t in r["targets"].items():
            what = (f"single call <= {t['target'] * 1e6:g} us" if key == "single_s"
                    else f"batch >= {t['target']:g} /s")
            if key == "single_ratio":
                what = f"single call <= {t['target']:g}x the baseline's"
            if key == "einsum_ratio":
                what = (f"batch >= {t['target']:g}x numpy einsum('nij,nj->ni') "
                        f"({report['einsum_per_s']:.3g} /s): {t['ratio']:.3g}x")
            lines.append(f"{'':30s} target {what}: {'met' if t['met'] else 'NOT met'}")
        share = report.get("fraction_of_peak", {}).get(r["name"])
        if share:
            lines.append(f"{'':30s} {'at least ' if share['lower_bound'] else ''}"
                         f"{100 * share['fraction']:.2g} % of the floating-point peak "
                         f"({share['flops_per_solve']} flops per solve; peak "
                         f"{report['peak_flops'] / 1e9:.3g} GFLOP/s, numpy's matrix product)")
    if "tracker" in report:
        lines += ["", format_tracker_report(report["tracker"])]
    return "\n".join(lines)


def write_json(report: dict, path: str) -> None:
    """Write the report as JSON at ``path`` (atomically: a temporary sibling, then rename).

    Examples
    --------
    >>> import os, tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "bench.json")
    ...     write_json({"design": "haptic", "rows": []}, path)
    ...     print(json.load(open(path)))
    {'design': 'haptic', 'rows': []}
    """
    atomic_write_text(path, json.dumps(report, indent=2))

"""The soak: a real-time loop of read -> track -> render, and its latency distribution.

:func:`run_loop` runs, at ``rate`` Hz for ``seconds``, the loop of a haptic device:

1. *read*: the encoder readings of a simulated motion (a slow wobble of the platform about
   its central position, through the design's reading model, plus Gaussian noise of
   ``sigma``), precomputed so that reading costs what copying four floats does;
2. *track*: :meth:`spmkin.Tracker.update` with four sensors (the three actuated and the
   first passive joint of leg A);
3. *render*: the angular velocity from successive estimates
   (:class:`spmkin.haptics.VelocityEstimator`) and :meth:`spmkin.haptics.Renderer.step` of a
   spring-damper holding the central position, inside the motor limits.

Each iteration starts at its slot ``t0 + k / rate`` (busy-waiting for it: no ``sleep``
jitter); its latency is the time from the read to the rendered torques. A deadline miss is an
iteration that ends after the start of the next slot; after an overrun the loop skips to the
current slot (its readings are those of that time, as on a device) and counts the skipped
slots. The report gives the median, p99, p99.9 and max latency
(s), the misses, the per-stage medians and the tracker's and renderer's statuses.
"""

from __future__ import annotations

import math
import time

import numpy as np

from .design import Design
from .errors import InputError
from .fusion import Tracker
from .haptics import Renderer, Spring, VelocityEstimator
from .inverse import inverse_kinematics
from .rotations import as_positive, rotation_from_rotvec

#: The soak's sensors: the three actuated joints and theta2A.
SOAK_SENSORS = ("theta1A", "theta1B", "theta1C", "theta2A")


def simulated_motion(design: Design, n: int, rate: float, seed: int = 0,
                     amplitude: float = 0.15):
    """A smooth motion about the central position and its noiseless readings.

    Returns the rotations (n, 3, 3) and the readings (n, 4) of :data:`SOAK_SENSORS`; poses
    that the working mode cannot reach are replaced by the previous reachable one.

    Examples
    --------
    >>> import spmkin
    >>> R, z = simulated_motion(spmkin.Design.preset("haptic"), 5, 1000.0)
    >>> R.shape, z.shape
    ((5, 3, 3), (5, 4))
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    f = rng.uniform(0.2, 0.6, size=3)
    ph = rng.uniform(0.0, 2.0 * math.pi, size=3)
    rv = amplitude * np.sin(2.0 * math.pi * f * t[:, None] + ph)
    center = design.central_rotation(0.5)
    R = rotation_from_rotvec(rv) @ center
    ik = inverse_kinematics(design, R)
    ok = ik.ok
    if not ok[0]:
        raise InputError(f"Expected a design that reaches its central position, got "
                         f"{design.name!r}")
    idx = np.maximum.accumulate(np.where(ok, np.arange(n), 0))
    R = R[idx]
    readings = ik.readings(design, SOAK_SENSORS)
    z = np.column_stack([readings[s] for s in SOAK_SENSORS])[idx]
    return R, z


def _quantiles(x: np.ndarray) -> dict:
    return {"median_s": float(np.median(x)), "p99_s": float(np.quantile(x, 0.99)),
            "p999_s": float(np.quantile(x, 0.999)), "max_s": float(np.max(x))}


def run_loop(design: Design, seconds: float, rate: float = 1000.0, sigma: float = 1e-4,
             seed: int = 0, limits=(1.0, 1.0, 1.0)) -> dict:
    """Run the read -> track -> render loop for ``seconds`` at ``rate`` Hz (module doc).

    Parameters
    ----------
    design : Design
    seconds : float
        Duration of the loop (s).
    rate : float
        Loop rate (Hz), 1000 by default.
    sigma : float
        Noise of the simulated encoders (rad).
    seed : int
    limits : (3,) motor torque limits (N m) of the renderer.

    Returns
    -------
    dict
        ``samples``, ``rate_hz``, ``latency`` (median_s, p99_s, p999_s, max_s), ``stages``
        (read_s, track_s, render_s medians), ``iterations`` (run), ``deadline_misses``,
        ``skipped_slots``,
        ``tracker_status`` and ``render_status`` (counts by label), ``max_error_rad`` (the
        largest geodesic error of the tracker against the simulated truth).

    Examples
    --------
    >>> import spmkin
    >>> rep = run_loop(spmkin.Design.preset("haptic"), 0.02)
    >>> rep["samples"], sorted(rep["latency"])
    (20, ['max_s', 'median_s', 'p999_s', 'p99_s'])
    """
    seconds = as_positive(seconds, "seconds")
    rate = as_positive(rate, "rate")
    n = max(1, int(round(seconds * rate)))
    R_true, z = simulated_motion(design, n, rate, seed)
    z = z + np.random.default_rng(seed + 1).normal(scale=sigma, size=z.shape)
    rows = z.tolist()  # plain floats, as a driver would hand them over
    tracker = Tracker(design, SOAK_SENSORS, sigma)
    renderer = Renderer(design, limits, spring=Spring(R_true[0], stiffness=2.0, damping=0.02))
    velocity = VelocityEstimator(cutoff=50.0)
    names = SOAK_SENSORS
    # warm every path (compiled kernels, first-call caches) before the clock starts
    for k in range(min(n, 5)):
        s = tracker.update(dict(zip(names, rows[k], strict=True)))
        renderer.step(s.R, velocity.update(s.R, k / rate))
    tracker.reset()
    velocity.reset()
    period = 1.0 / rate
    latency = np.empty(n)
    stages = np.empty((n, 3))
    misses = skipped = done = 0
    tstat: dict[str, int] = {}
    rstat: dict[str, int] = {}
    err = np.empty(n)
    t0 = time.perf_counter() + 0.01
    k = 0
    while k < n:
        slot = t0 + k * period
        now = time.perf_counter()
        if now >= slot + period:  # overran: skip to the current slot, as a device would
            jump = min(int((now - t0) / period) + 1, n - 1) - k  # wait for the next slot
            if jump > 0:
                skipped += jump
                k += jump
                slot = t0 + k * period
        while now < slot:
            now = time.perf_counter()
        a = time.perf_counter()
        reading = dict(zip(names, rows[k], strict=True))  # read
        b = time.perf_counter()
        step = tracker.update(reading)  # track
        c = time.perf_counter()
        omega = velocity.update(step.R, k * period)  # render
        out = renderer.step(step.R, omega)
        e = time.perf_counter()
        latency[done] = e - a
        stages[done] = (b - a, c - b, e - c)
        err[done] = _angle(step.R, R_true[k])
        done += 1
        if e > slot + period:
            misses += 1
        tl = step.status.label
        tstat[tl] = tstat.get(tl, 0) + 1
        rl = out.status.label
        rstat[rl] = rstat.get(rl, 0) + 1
        k += 1
    latency = latency[:done]
    stages = stages[:done]
    err = err[:done]
    return {
        "design": design.name, "samples": n, "rate_hz": rate, "seconds": seconds,
        "latency": _quantiles(latency),
        "stages": {"read_s": float(np.median(stages[:, 0])),
                   "track_s": float(np.median(stages[:, 1])),
                   "render_s": float(np.median(stages[:, 2]))},
        "iterations": done, "deadline_misses": misses, "skipped_slots": skipped,
        "tracker_status": tstat, "render_status": rstat,
        "max_error_rad": float(np.nanmax(err)),
    }


def _angle(Ra: np.ndarray, Rb: np.ndarray) -> float:
    c = (float(np.einsum("ij,ij->", Ra, Rb)) - 1.0) / 2.0
    return math.acos(min(1.0, max(-1.0, c)))


def format_loop_report(rep: dict) -> str:
    """The soak's report as text.

    Examples
    --------
    >>> rep = {"design": "haptic", "samples": 10, "rate_hz": 1000.0, "seconds": 0.01,
    ...        "latency": {"median_s": 1e-4, "p99_s": 2e-4, "p999_s": 3e-4, "max_s": 4e-4},
    ...        "stages": {"read_s": 1e-6, "track_s": 8e-5, "render_s": 1e-5},
    ...        "iterations": 10, "deadline_misses": 0, "skipped_slots": 0,
    ...        "tracker_status": {"ok": 10},
    ...        "render_status": {"ok": 10}, "max_error_rad": 1e-4}
    >>> print(format_loop_report(rep).splitlines()[1])
    latency: median 100.0 us, p99 200.0 us, p99.9 300.0 us, max 400.0 us
    """
    lat = rep["latency"]
    st = rep["stages"]
    return "\n".join([
        f"spmkin bench --loop: {rep['samples']} iterations at {rep['rate_hz']:g} Hz "
        f"({rep['seconds']:g} s), design {rep['design']}, read -> track (4 sensors) -> render",
        f"latency: median {lat['median_s'] * 1e6:.1f} us, p99 {lat['p99_s'] * 1e6:.1f} us, "
        f"p99.9 {lat['p999_s'] * 1e6:.1f} us, max {lat['max_s'] * 1e6:.1f} us",
        f"stages (median): read {st['read_s'] * 1e6:.1f} us, track {st['track_s'] * 1e6:.1f} "
        f"us, render {st['render_s'] * 1e6:.1f} us",
        f"deadline misses: {rep['deadline_misses']} of {rep['iterations']} iterations "
        f"({100.0 * rep['deadline_misses'] / rep['iterations']:.3g} %), skipped slots: "
        f"{rep['skipped_slots']} of {rep['samples']}",
        f"tracker status: {rep['tracker_status']}; render status: {rep['render_status']}; "
        f"largest tracking error {math.degrees(rep['max_error_rad']):.3g} deg",
    ])


__all__ = ["SOAK_SENSORS", "format_loop_report", "run_loop", "simulated_motion"]

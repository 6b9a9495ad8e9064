"""The paper's singular-trajectory experiment (section 5, Fig. 6) in a physics simulation.

The kinematic study (:mod:`.trajectory`) makes its readings from spmkin's own inverse
kinematics: the platform follows the commanded path by construction. Here the MJCF model of
the design (:func:`spmkin.export.to_mjcf`, loops closed by MuJoCo's constraint solver) is
*driven by its motors*: position servos track the actuated angles ``theta1(t)`` of the
commanded path (the central position, phi from ``phi_start`` to ``phi_turn`` and back, a
triangle wave in time), and the platform goes wherever the dynamics (inertia, gravity, the
payload, the servos' compliance) take it. At the haptic design's central singularity
(phi = 50 deg) the actuated angles are stationary in phi: the motors turn back there, and
nothing in the actuation decides whether the platform continues to phi > 50 deg or returns;
the simulated mechanism may change assembly mode, which no kinematic simulation can show.

All nine joints are read at ``rate`` (1 kHz) through the design's reading model with the
paper's noise ``sigma`` (0.04 deg); the estimators run on these readings and are compared with
MuJoCo's true platform orientation (the body frame {P}):

- ``fk3``: the three-sensor FK tracked (the mode nearest the previous estimate, started on the
  true pose), and ``fk3_best``: every FK mode, the one nearest the truth (an oracle: the best
  any three-sensor mode choice could do), with the number of real modes;
- ``theta2A``, ``theta3A``: the four-sensor closed forms (the paper's cases 1 and 2,
  :func:`spmkin.forward_kinematics_redundant`), memoryless, with their statuses;
- ``mle9``: :func:`spmkin.estimate` on all nine sensors (memoryless);
- ``tracker3`` / ``tracker9``: :class:`spmkin.Tracker` on the three actuated sensors (started
  on the true pose) and on all nine.

**Assembly-mode change.** Two assembly modes meet at a parallel singularity, where
``det(A)`` (the velocity equation's A, rows ``(w_K x v_K)^T``) vanishes; the mechanism changes
assembly mode exactly where ``det(A)`` of its true pose changes sign. The commanded path does
so twice (at phi = 50 deg, out and back). The study reports where the simulated platform's
``det(A)`` changes sign (time, true phi), where it leaves the commanded path (geodesic
distance above ``departure_threshold``, 1 deg), and how far its end pose is from the
commanded one; ``mode_distance`` checks that the truth stays on the kinematics' solution set
(an FK mode of its own noise-free motor angles).

Examples
--------
>>> import spmkin
>>> study = run_physics(spmkin.Design.preset("haptic"), seed=1, duration=0.4,
...                     scenarios=("zero-g",))
>>> sc = study.scenarios["zero-g"]
>>> sc.t.shape, sorted(sc.estimators)[:3]
((400,), ['fk3', 'fk3_best', 'mle9'])
"""

from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..atomic import save_figure
from ..design import Design
from ..errors import InputError, UnreachableError
from ..export.deps import require
from ..export.frames import MassProperties
from ..export.mjcf import joints_from_qpos, qpos_from_joints, to_mjcf
from ..forward import forward_kinematics
from ..fusion import Tracker, estimate
from ..inverse import inverse_kinematics
from ..jacobians import velocity_matrices
from ..redundant import forward_kinematics_redundant
from ..rotations import euler_from_rotation, geodesic_angle, wrap_angle
from ..sensors import ACTUATED, ALL_SENSORS, readings_from_joints
from ..status import OK, Status
from .trajectory import sweep

DEG = math.pi / 180.0
#: The scenarios: gravity in {B} (m/s^2) and payload (kg, centre of mass in {P}, m); the
#: payload is the conventions' worked example (0.5 kg, 5 cm along the platform's z axis).
SCENARIOS = {
    "zero-g": ((0.0, 0.0, 0.0), 0.0, (0.0, 0.0, 0.0)),
    "gravity": ((0.0, 0.0, -9.81), 0.0, (0.0, 0.0, 0.0)),
    "gravity+payload": ((0.0, 0.0, -9.81), 0.5, (0.0, 0.0, 0.05)),
}
LABELS = {
    "fk3": "3 sensors, tracked mode",
    "fk3_best": "3 sensors, best mode (oracle)",
    "theta2A": "4 sensors, theta2A (case 1)",
    "theta3A": "4 sensors, theta3A (case 2)",
    "mle9": "MLE, 9 sensors",
    "tracker3": "tracker, 3 sensors",
    "tracker9": "tracker, 9 sensors",
}


@dataclass
class EstimatorTrack:
    """One estimator along the simulated motion.

    ``R`` (n, 3, 3) its estimate (NaN where it gave none), ``error`` (n,) the geodesic
    distance to MuJoCo's true orientation (rad), ``status`` (n,) int8 codes of
    :class:`spmkin.status.Status` (``fk3``: OK, or NO_START where no mode was near and the
    previous estimate was kept; ``fk3_best``: OK where some mode exists).
    """

    key: str
    label: str
    R: np.ndarray
    error: np.ndarray
    status: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        """(n,) bool: status OK."""
        return self.status == OK

    def statuses(self) -> dict[str, int]:
        """How many samples had each status, by label.

        Examples
        --------
        >>> tr = EstimatorTrack("x", "x", np.zeros((2, 3, 3)), np.zeros(2),
        ...                     np.array([0, 9], np.int8))
        >>> tr.statuses()
        {'ok': 1, 'inconsistent': 1}
        """
        return {Status(int(k)).label: int(v) for k, v in sorted(Counter(self.status).items())}

    def first_failure(self, threshold: float = 1 * DEG) -> int | None:
        """The first sample whose error exceeds ``threshold`` (rad), or None.

        Examples
        --------
        >>> tr = EstimatorTrack("x", "x", np.zeros((3, 3, 3)), np.array([0.0, 0.1, 0.0]),
        ...                     np.zeros(3, np.int8))
        >>> tr.first_failure(0.05), tr.first_failure(1.0)
        (1, None)
        """
        bad = np.flatnonzero(np.nan_to_num(self.error, nan=0.0) > threshold)
        return int(bad[0]) if bad.size else None

    def max_error(self, where=None) -> float:
        """Largest error (rad) over the samples ``where`` (all by default) it estimated."""
        e = self.error if where is None else self.error[where]
        e = e[np.isfinite(e)]
        return float(e.max()) if e.size else math.nan


@dataclass
class PhysicsScenario:
    """One simulated run: the commanded path, MuJoCo's truth, the readings, the estimators.

    Attributes: ``t`` (n,) s; ``phi_command`` (n,) rad; ``theta1_command`` (n, 3) rad;
    ``R_true`` (n, 3, 3) and ``joints_true`` (n, 9) from MuJoCo; ``readings`` name -> (n,);
    ``departure`` (n,) geodesic distance from the commanded pose (rad); ``mode_distance`` (n,)
    distance from the truth to the nearest FK mode of its own motor angles (rad);
    ``n_modes`` (n,) real FK modes; ``det_true`` / ``det_command`` (n,) det(A) along the true
    and the commanded motion; ``crossings`` / ``command_crossings`` the samples where it
    changes sign (the first sample of the new sign); ``departs_index`` the first sample more
    than 1 deg from the commanded pose (or None); ``estimators`` key ->
    :class:`EstimatorTrack`; ``seconds`` the time of the simulation and of each estimator.
    """

    name: str
    gravity: tuple[float, float, float]
    payload_mass: float
    payload_com: tuple[float, float, float]
    t: np.ndarray
    phi_command: np.ndarray
    theta1_command: np.ndarray
    R_true: np.ndarray
    joints_true: np.ndarray
    readings: dict[str, np.ndarray]
    departure: np.ndarray
    mode_distance: np.ndarray
    n_modes: np.ndarray
    det_true: np.ndarray
    det_command: np.ndarray
    crossings: np.ndarray
    command_crossings: np.ndarray
    departs_index: int | None
    estimators: dict[str, EstimatorTrack] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def mode_changed(self) -> bool:
        """True when the simulated mechanism changed assembly mode (det A changed sign)."""
        return bool(self.crossings.size)

    @property
    def phi_true(self) -> np.ndarray:
        """(n,) the true platform's self-rotation phi (rad, ZXZ Euler angle)."""
        return euler_from_rotation(self.R_true)[:, 2]

    def summary(self) -> str:
        """A few lines: the mode change, each estimator's largest error and statuses."""
        lines = [f"{self.name}: gravity {self.gravity} m/s^2, payload {self.payload_mass} kg"]

        def at(idx) -> str:
            return ", ".join(f"t = {self.t[i]:.3f} s (true phi {math.degrees(ph[i]):.2f} deg)"
                             for i in idx) or "never"

        ph = self.phi_true
        lines.append(f"  commanded path crosses the singularity at "
                     f"{', '.join(f't = {self.t[i]:.3f} s' for i in self.command_crossings)}")
        lines.append(f"  simulated mechanism changes assembly mode (det A changes sign): "
                     f"{at(self.crossings)}")
        if self.departs_index is None:
            lines.append(f"  it follows the commanded path (largest departure "
                         f"{math.degrees(float(self.departure.max())):.3g} deg)")
        else:
            i = self.departs_index
            lines.append(f"  it leaves the commanded path at t = {self.t[i]:.3f} s (commanded "
                         f"phi {math.degrees(self.phi_command[i]):.2f} deg); largest departure "
                         f"{math.degrees(float(self.departure.max())):.2f} deg, at the end "
                         f"{math.degrees(self.departure[-1]):.2f} deg")
        far = int((self.mode_distance > 0.1 * DEG).sum())
        lines.append(f"  truth to its nearest FK mode: median "
                     f"{math.degrees(float(np.median(self.mode_distance))):.2g} deg; "
                     f"{far} samples beyond 0.1 deg (the merging pair of modes is lost in the "
                     f"loops' compliance at the singularity)")
        for tr in self.estimators.values():
            med = np.nanmedian(tr.error) if np.isfinite(tr.error).any() else math.nan
            first = tr.first_failure()
            wrong = "never" if first is None else f"t = {self.t[first]:.3f} s"
            lines.append(f"  {tr.label:30s} error median {math.degrees(med):8.4f}, max "
                         f"{math.degrees(tr.max_error()):9.4f}, max when ok "
                         f"{math.degrees(tr.max_error(tr.ok)):9.4f} deg; first > 1 deg: "
                         f"{wrong}; {tr.statuses()}")
        return "\n".join(lines)


@dataclass
class PhysicsStudy:
    """The physics simulation of the singular trajectory (see the module docstring).

    Examples
    --------
    >>> import spmkin
    >>> s = run_physics(spmkin.Design.preset("haptic"), seed=0, duration=0.2,
    ...                 scenarios=("zero-g",), estimators=("fk3", "theta3A"))
    >>> s.seed, list(s.scenarios), s.seconds > 0
    (0, ['zero-g'], True)
    """

    design: Design
    seed: int
    sigma: float
    rate: float
    duration: float
    phi_start: float
    phi_turn: float
    scenarios: dict[str, PhysicsScenario]
    seconds: float

    def summary(self) -> str:
        """The findings as text (degrees).

        Examples
        --------
        >>> import spmkin
        >>> s = run_physics(spmkin.Design.preset("haptic"), seed=0, duration=0.2,
        ...                 scenarios=("zero-g",), estimators=("theta3A",))
        >>> s.summary().splitlines()[0].startswith("physics simulation of the singular")
        True
        """
        head = (f"physics simulation of the singular trajectory ({self.design.name}): phi "
                f"{math.degrees(self.phi_start):g} -> {math.degrees(self.phi_turn):g} -> "
                f"{math.degrees(self.phi_start):g} deg in {self.duration:g} s, readings at "
                f"{self.rate:g} Hz with sigma {math.degrees(self.sigma):g} deg, seed "
                f"{self.seed}; {self.seconds:.2f} s")
        return "\n".join([head] + [sc.summary() for sc in self.scenarios.values()])


ALL_ESTIMATORS = tuple(LABELS)


def _check(design, seed, duration, rate, sigma, scenarios, estimators):
    if not isinstance(design, Design):
        raise InputError(f"Expected design as a spmkin.Design, got {type(design).__name__}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"Expected seed as a whole number >= 0, got {seed!r}")
    for value, name in ((duration, "duration"), (rate, "rate")):
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(value) or value <= 0:
            raise InputError(f"Expected {name} finite and > 0, got {value!r}")
    if isinstance(sigma, bool) or not isinstance(sigma, int | float) \
            or not math.isfinite(sigma) or sigma <= 0:
        raise InputError(f"Expected sigma finite and > 0 (rad), got {sigma!r}")
    for name in scenarios:
        if name not in SCENARIOS:
            raise InputError(f"Expected scenarios among {', '.join(SCENARIOS)}, got {name!r}")
    for name in estimators:
        if name not in LABELS:
            raise InputError(f"Expected estimators among {', '.join(LABELS)}, got {name!r}")
    if round(duration * rate) < 3:
        raise InputError(f"Expected duration * rate >= 3 samples, got {duration * rate!r}")


def run_physics(design: Design, *, seed: int = 0, duration: float = 2.0, rate: float = 1000.0,
                sigma: float = 0.04 * DEG, phi_start: float = 40 * DEG,
                phi_turn: float = 60 * DEG, scenarios=tuple(SCENARIOS),
                estimators=ALL_ESTIMATORS, substeps: int = 4) -> PhysicsStudy:
    """Drive the MJCF model of ``design`` along the singular trajectory and run the estimators
    on its simulated sensors (module docstring). Reproducible from ``seed``.

    Parameters
    ----------
    design : Design
        The design (the paper's is ``haptic``); its central position must be reachable along
        the path.
    seed : int
        The noise's seed (one stream per scenario, derived from it).
    duration : float
        Seconds for the whole path (phi_start -> phi_turn -> phi_start).
    rate : float
        Sensor rate (Hz); the physics steps ``substeps`` times per sample.
    sigma : float
        Sensor noise (rad), the paper's 0.04 deg by default.
    scenarios : names of :data:`SCENARIOS`; estimators : keys of :data:`LABELS`.

    Returns
    -------
    PhysicsStudy

    Examples
    --------
    >>> import spmkin
    >>> s = run_physics(spmkin.Design.preset("haptic"), seed=0, duration=0.2,
    ...                 scenarios=("gravity",), estimators=("theta2A",))
    >>> sc = s.scenarios["gravity"]
    >>> bool(np.degrees(np.nanmax(sc.estimators["theta2A"].error)) < 0.5)
    True
    """
    _check(design, seed, duration, rate, sigma, scenarios, estimators)
    mujoco = require("mujoco")
    start = time.perf_counter()
    n = int(round(duration * rate))
    t = np.arange(n) / rate
    phi = sweep(phi_start, phi_turn, n)
    R_cmd = design.central_rotation(phi)
    ik = inverse_kinematics(design, R_cmd)
    if not ik.ok.all():
        bad = int(np.flatnonzero(~ik.ok)[0])
        raise UnreachableError(f"Expected a reachable path, got sample {bad} (phi = "
                               f"{math.degrees(phi[bad]):.3f} deg): {ik.reason[bad]}")
    theta1_cmd = ik.theta1
    q0 = qpos_from_joints(ik.joints[0])
    out = {}
    for j, name in enumerate(scenarios):
        gravity, mass, com = SCENARIOS[name]
        masses = MassProperties(payload_mass=mass, payload_com=com)
        sim_start = time.perf_counter()
        dt = 1.0 / (rate * substeps)
        xml = to_mjcf(design, gravity=gravity, masses=masses, timestep=dt,
                      solref_timeconst=2 * dt, home=R_cmd[0])
        model = mujoco.MjModel.from_xml_string(xml)
        data = mujoco.MjData(model)
        data.qpos[:] = q0
        data.ctrl[:] = theta1_cmd[0]
        mujoco.mj_forward(model, data)
        # hold the start until the servos carry the load (gravity sags the compliant servos)
        for _ in range(int(0.3 * rate)):
            mujoco.mj_step(model, data, nstep=substeps)
        qpos = np.empty((n, 9))
        R_true = np.empty((n, 3, 3))
        pid = model.body("platform").id
        for i in range(n):
            data.ctrl[:] = theta1_cmd[i]
            mujoco.mj_step(model, data, nstep=substeps)
            qpos[i] = data.qpos
            R_true[i] = data.xmat[pid].reshape(3, 3)
        rng = np.random.default_rng([seed, j])
        joints = joints_from_qpos(qpos)
        noisy = wrap_angle(joints + rng.normal(scale=sigma, size=joints.shape))
        readings = {s: readings_from_joints(design, s, noisy[:, i])
                    for i, s in enumerate(ALL_SENSORS)}
        sim_seconds = time.perf_counter() - sim_start
        out[name] = _analyse(design, name, gravity, mass, com, t, phi, theta1_cmd, R_cmd,
                             R_true, joints, readings, sigma, estimators)
        out[name].seconds["simulation"] = sim_seconds
    return PhysicsStudy(design, int(seed), float(sigma), float(rate), float(duration),
                        float(phi_start), float(phi_turn), out, time.perf_counter() - start)


def track_nearest(sol, R_start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The three-sensor FK tracked along a motion: at each sample the real mode nearest the
    previous estimate (as :func:`.trajectory.track_fk3`; the Frobenius distance orders modes
    as the geodesic angle does), the previous one kept (and the sample ``lost``) where no mode
    is real.

    Examples
    --------
    >>> import spmkin
    >>> d = spmkin.Design.preset("haptic")
    >>> R = d.central_rotation(np.radians([40.0, 41.0, 42.0]))
    >>> sol = spmkin.forward_kinematics(d, spmkin.inverse_kinematics(d, R).theta1)
    >>> R_est, lost = track_nearest(sol, R[0])
    >>> bool(np.allclose(R_est, R, atol=1e-9)), lost.tolist()
    (True, [False, False, False])
    """
    n = sol.R.shape[0]
    out = np.empty((n, 3, 3))
    lost = np.zeros(n, bool)
    previous = R_start
    for i in range(n):
        valid = sol.valid[i]
        if valid.any():
            cand = sol.R[i][valid]
            previous = cand[np.argmin(((cand - previous) ** 2).sum(axis=(1, 2)))]
        else:
            lost[i] = True
        out[i] = previous
    return out, lost


def sign_changes(x: np.ndarray) -> np.ndarray:
    """The indices i where ``sign(x[i]) != sign(x[i - 1])`` (zeros count as no sign).

    Examples
    --------
    >>> sign_changes(np.array([1.0, 0.5, -0.1, -2.0, 3.0])).tolist()
    [2, 4]
    """
    s = np.sign(x)
    return np.flatnonzero((s[1:] * s[:-1]) < 0) + 1


def _analyse(design, name, gravity, mass, com, t, phi, theta1_cmd, R_cmd, R_true, joints,
             readings, sigma, estimators, departure_threshold=1 * DEG) -> PhysicsScenario:
    departure = geodesic_angle(R_true, R_cmd)
    fk_true = forward_kinematics(design, joints[:, :3])
    dist_modes = np.where(fk_true.valid, geodesic_angle(fk_true.R, R_true[:, None]), np.inf)
    mode_distance = dist_modes.min(axis=1)
    det_true = np.linalg.det(velocity_matrices(design, R_true, joints[:, :3])[0])
    det_cmd = np.linalg.det(velocity_matrices(design, R_cmd, theta1_cmd)[0])
    away = departure > departure_threshold
    sc = PhysicsScenario(name, tuple(gravity), float(mass), tuple(com), t, phi, theta1_cmd,
                         R_true, joints, readings, departure, mode_distance,
                         fk_true.n_modes.astype(int), det_true, det_cmd, sign_changes(det_true),
                         sign_changes(det_cmd), int(np.argmax(away)) if away.any() else None)
    theta1 = np.stack([readings[s] for s in ACTUATED], axis=-1)
    n = len(t)

    clock = [time.perf_counter()]

    def add(key, R, status):
        R = np.asarray(R, float)
        good = np.isfinite(R).all(axis=(-2, -1))
        err = np.full(n, np.nan)
        err[good] = geodesic_angle(R[good], R_true[good])
        sc.estimators[key] = EstimatorTrack(key, LABELS[key], R, err,
                                            np.asarray(status, np.int8))
        now = time.perf_counter()
        sc.seconds[key] = now - clock[0]
        clock[0] = now

    if "fk3" in estimators:
        R, lost = track_nearest(forward_kinematics(design, theta1), R_true[0])
        add("fk3", R, np.where(lost, Status.NO_START, OK))
    if "fk3_best" in estimators:
        fk = forward_kinematics(design, theta1)
        d = np.where(fk.valid, geodesic_angle(fk.R, R_true[:, None]), np.inf)
        best = np.argmin(d, axis=1)
        R = fk.R[np.arange(n), best].copy()
        found = fk.valid.any(axis=1)
        R[~found] = np.nan
        add("fk3_best", R, np.where(found, OK, Status.NO_START))
    for key in ("theta2A", "theta3A"):
        if key in estimators:
            sol = forward_kinematics_redundant(design, theta1, key, readings[key], sigma=sigma)
            add(key, sol.R, sol.status)
    if "mle9" in estimators:
        est = estimate(design, readings, sigma)
        add("mle9", est.R, est.status)
    if "tracker3" in estimators:
        res = Tracker(design, ACTUATED, sigma, initial=R_true[0]).run(
            {s: readings[s] for s in ACTUATED})
        add("tracker3", res.R, res.status)
    if "tracker9" in estimators:
        res = Tracker(design, ALL_SENSORS, sigma, initial=R_true[0]).run(readings)
        add("tracker9", res.R, res.status)
    return sc


def figure_physics(study: PhysicsStudy, path: str | Path | None = None):
    """One row per scenario: the commanded and true phi with each estimator's (left), each
    estimator's error against MuJoCo's truth on a log scale, non-ok samples marked (right).
    Saved to ``path`` when given; returns the matplotlib Figure.

    Examples
    --------
    >>> import spmkin
    >>> s = run_physics(spmkin.Design.preset("haptic"), seed=0, duration=0.2,
    ...                 scenarios=("zero-g",), estimators=("fk3", "theta3A"))
    >>> len(figure_physics(s).axes)
    2
    """
    from matplotlib.figure import Figure

    from ..plotting.style import apply_style, estimator_color

    colors = {"fk3_best": "#ff9896", "tracker3": "#9467bd", "tracker9": "#2ca02c",
              "mle9": estimator_color("mle9")}
    rows = len(study.scenarios)
    fig = Figure(figsize=(11.0, 3.2 * rows + 0.8), dpi=120)
    axes = np.atleast_2d(fig.subplots(rows, 2, squeeze=False))
    for r, sc in enumerate(study.scenarios.values()):
        ax, ax2 = axes[r]
        ax.plot(sc.t, np.degrees(sc.phi_command), color="0.6", lw=3, label="commanded phi")
        ax.plot(sc.t, np.degrees(sc.phi_true), color="k", lw=1.2, ls="--", zorder=5,
                label="true phi (MuJoCo)")
        lo = math.degrees(float(min(sc.phi_command.min(), sc.phi_true.min()))) - 10
        hi = math.degrees(float(max(sc.phi_command.max(), sc.phi_true.max()))) + 10
        off = []
        for key, tr in sc.estimators.items():
            c = colors.get(key, estimator_color(key))
            ax2.semilogy(sc.t, np.degrees(np.maximum(tr.error, 1e-5)), color=c, lw=0.8,
                         label=tr.label)
            bad = ~tr.ok & np.isfinite(tr.error)
            ax2.plot(sc.t[bad], np.degrees(np.maximum(tr.error[bad], 1e-5)), ".", color=c,
                     ms=2)
            if key == "fk3_best":  # its mode choice is the truth's: only its error is shown
                continue
            good = np.isfinite(tr.R).all(axis=(-2, -1))
            ph = np.full(len(sc.t), np.nan)
            ph[good] = np.degrees(euler_from_rotation(tr.R[good])[:, 2])
            if np.any((ph < lo) | (ph > hi)):
                off.append(tr.label)
            ax.plot(sc.t, ph, color=c, lw=0.9)
        ax.set_ylim(lo, hi)
        if off:
            ax.text(0.01, 0.02, "off scale: " + "; ".join(off), transform=ax.transAxes,
                    fontsize=7, color="0.3")
        for i in sc.crossings:  # the simulated mechanism changes assembly mode
            for a in (ax, ax2):
                a.axvline(sc.t[i], color="k", ls="--", lw=0.8)
        ax.axhline(50, color="0.4", ls=":", lw=1)
        ax.set_ylabel("self-rotation phi (deg)")
        ax.set_title(f"{sc.name}" + (": assembly-mode change" if sc.mode_changed else ""),
                     fontsize=9)
        ax2.set_ylabel("error vs MuJoCo (deg)")
        ax2.set_title("dots: samples whose status is not ok", fontsize=8)
        if r == rows - 1:
            ax.set_xlabel("time (s)")
            ax2.set_xlabel("time (s)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    more, more_labels = axes[0, 1].get_legend_handles_labels()
    handles, labels = handles + more, labels + more_labels
    fig.legend(handles, labels, loc="lower center", ncols=4, fontsize=8, frameon=False)
    fig.subplots_adjust(bottom=0.8 / (3.2 * rows + 0.8) + 0.06, hspace=0.45)
    apply_style(fig)
    if path is not None:
        save_figure(fig, path)  # atomically: a temporary sibling renamed over path
    return fig


__all__ = ["ALL_ESTIMATORS", "EstimatorTrack", "LABELS", "PhysicsScenario", "PhysicsStudy",
           "SCENARIOS", "figure_physics", "run_physics", "sign_changes"]

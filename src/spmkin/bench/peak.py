"""The machine's floating-point peak and the fraction of it each batch kernel reaches.

**The peak** is measured in the same run as the kernels: the best rate of numpy's product of
two 1024 x 1024 float64 matrices (``2 n^3`` floating-point operations; BLAS on every core,
within some 10-20 % of what the cores can do, since a matrix product is the one workload that
keeps the FMA units fed). It is what "near the hardware" is measured against.

**The work of one solve** (:data:`FLOPS_PER_SOLVE`) is a count of the floating-point
operations of its compiled code, made by :func:`count_flops`: the solver's kernels are
compiled afresh (an empty numba cache, in a subprocess) and every floating-point instruction
of the optimised LLVM IR of its batch loop (the chunk kernel, with what numba linked into it)
is counted once, both sides of every branch included: ``fadd``, ``fsub``, ``fmul``, ``fdiv``,
``fneg``, ``frem`` (1 each, times the vector width), ``llvm.fma`` / ``llvm.fmuladd`` (2),
``llvm.sqrt`` (1), and a libm call (``atan2``, ``acos``, ``sin``, ``cos``, ...) as
:data:`LIBM_FLOPS`, about the operations of its polynomial and range reduction. A
straight-line closed form (IK, the redundant closed form) runs most instructions once per
sample, so its count is close to its work (above it by its error paths). The all-mode FK and
the MLE loop (over roots, starts, iterations) and call kernels that are not linked in, so
their count is a lower bound of their work, and their fraction of the peak a lower bound
too. The counts are stored here (a property of the code, not of the machine); the slow test
``tests/test_bench_peak.py`` counts them again and fails when they drift by over 25 %.

The fraction of the peak of a kernel is ``rate x flops per solve / peak``.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

#: Floating-point operations counted for one libm call (atan2, acos, sin, cos, exp, log).
LIBM_FLOPS = 20

#: Floating-point operations of one solve, counted by :func:`count_flops` (the code of
#: 2026-12-22, after the IK's vectorised block kernel); "at least" for the iterative
#: kernels (see the module docstring).
FLOPS_PER_SOLVE = {
    "inverse_kinematics": 589,
    "forward_kinematics_redundant": 1010,
    "forward_kinematics": 2097,
    "estimate_mle_4_sensors": 4480,
}
#: Kernels whose count is a lower bound of their work (loops over roots, starts, iterations).
LOWER_BOUND = ("forward_kinematics", "estimate_mle_4_sensors")


def peak_flops(n: int = 1024, rounds: int = 3) -> float:
    """The machine's floating-point rate (operations/s) on numpy's product of two n x n
    float64 matrices, the best of ``rounds``.

    Examples
    --------
    >>> peak_flops(64, rounds=1) > 1e6
    True
    """
    rng = np.random.default_rng(0)
    a = rng.random((n, n))
    b = rng.random((n, n))
    a @ b  # warm: BLAS threads started
    best = np.inf
    for _ in range(rounds):
        t0 = time.perf_counter()
        a @ b
        best = min(best, time.perf_counter() - t0)
    return 2.0 * n ** 3 / best


_OPS = re.compile(r"=\s+(fadd|fsub|fmul|fdiv|fneg|frem)\s+(?:(?:fast|reassoc|nnan|ninf|nsz|"
                  r"arcp|contract|afn)\s+)*(<(\d+) x double>|double)")
_CALLS = re.compile(r"call\s+(?:fastcc\s+)?(?:[\w<> ]*?)(<(\d+) x double>|double)\s+"
                    r"@(llvm\.fma|llvm\.fmuladd|llvm\.sqrt|atan2|acos|asin|atan|sin|cos|tan|"
                    r"exp|log|pow|hypot)[\w.]*\(")


def flops_of_ir(ir: str) -> int:
    """The floating-point operations of LLVM IR text, each instruction counted once (see the
    module docstring for the weights).

    Examples
    --------
    >>> flops_of_ir("%a = fmul double %x, %y\\n%b = fadd <4 x double> %u, %v\\n"
    ...             "%c = call double @llvm.fma.f64(double %a, double %x, double %y)\\n"
    ...             "%d = call double @atan2(double %a, double %b)")
    27
    """
    total = 0
    for m in _OPS.finditer(ir):
        total += int(m.group(3) or 1)
    for m in _CALLS.finditer(ir):
        width = int(m.group(2) or 1)
        name = m.group(3)
        weight = 2 if name in ("llvm.fma", "llvm.fmuladd") else 1 if name == "llvm.sqrt" \
            else LIBM_FLOPS
        total += width * weight
    return total


_SCRIPT = r"""
import importlib, json, pkgutil, sys
import numpy as np
import spmkin
import spmkin._kernels as K
from spmkin._kernels.jit import Kernel
from spmkin.bench.peak import flops_of_ir
from spmkin.rotations import rotation_from_rotvec
name = sys.argv[1]
d = spmkin.Design.preset("haptic")
mods = [importlib.import_module("spmkin._kernels." + m.name)
        for m in pkgutil.iter_modules(K.__path__)]
kernels = [v for mod in mods for v in vars(mod).values() if isinstance(v, Kernel)]
if name == "inverse_kinematics":  # poses made without a kernel: nothing compiled before
    R = rotation_from_rotvec(np.random.default_rng(0).normal(scale=0.1, size=(64, 3))) \
        @ d.central_rotation(0.5)
    call = lambda: spmkin.inverse_kinematics(d, R).theta1
else:
    from spmkin.bench.solvers import sample_workspace  # compiles the IK (not counted)
    R, t1, _t2, t3 = sample_workspace(d, 64, 0)
    t3a = np.ascontiguousarray(t3[:, 0])
    z = {"theta1A": t1[:, 0], "theta1B": t1[:, 1], "theta1C": t1[:, 2], "theta3A": t3a}
    call = {"forward_kinematics_redundant":
            lambda: spmkin.forward_kinematics_redundant(d, t1, "theta3A", t3a).R,
            "forward_kinematics": lambda: spmkin.forward_kinematics(d, t1).R,
            "estimate_mle_4_sensors": lambda: spmkin.estimate(d, z, 7e-4).R}[name]
before = {id(k): len(k.signatures) for k in kernels}
call()
if name == "inverse_kinematics":  # the per-sample twin: one lane of the vectorised block
    from spmkin._kernels.inverse import ik_sample
    from spmkin._kernels.params import unpack
    u, m, um, vp, link, _wm, _pairs, _frames = unpack(d.kernel_params.packed)
    t = [np.empty((1, 3)) for _ in range(3)]
    ik_sample(np.ascontiguousarray(R[:1]), 0, u, m, um, vp, link, np.ones((1, 3)), *t, 1e-6,
              False)
# the theta1-only IK compiles the passive angles as a callee but does not run them
skip = {"passive_angles"} if name == "inverse_kinematics" else set()
counts = {}
for k in kernels:
    if (len(k.signatures) > before[id(k)] and not k.targetoptions.get("inline")
            and k.py_func.__name__ not in skip):
        counts[k.py_func.__name__] = sum(flops_of_ir(k.inspect_llvm(sig))
                                         for sig in k.signatures)
print(json.dumps(counts))
"""


def count_flops(names=None) -> dict:
    """Floating-point operations of each bench row's compiled kernels, by kernel (each
    kernel's IR as numba gives it, with what it linked in), counted in a fresh subprocess per
    row with an empty numba cache (it compiles everything the row uses: a few minutes in
    all). A row's count in :data:`FLOPS_PER_SOLVE` is its largest kernel's, the batch loop,
    except the IK's: its batch loop is vectorised (one instruction, four samples, and a scalar
    remainder loop besides), so its count is that of ``ik_sample``, the same arithmetic for
    one sample (one lane).

    The IK kernels are left out of the other rows' counts (their inputs are made with the IK
    first), so the counts of FK and the MLE are lower bounds once more.

    Examples
    --------
    >>> sum(count_flops(["inverse_kinematics"])["inverse_kinematics"].values()) > 100
    ... # doctest: +SKIP
    True
    """
    out = {}
    for name in names or FLOPS_PER_SOLVE:
        with tempfile.TemporaryDirectory() as cache:
            env = dict(os.environ, NUMBA_CACHE_DIR=cache, SPMKIN_COMPILE_NOTICE="0")
            done = subprocess.run([sys.executable, "-c", _SCRIPT, name], capture_output=True,
                                  text=True, env=env, check=True)
        out[name] = json.loads(done.stdout.strip().splitlines()[-1])
    return out


def fraction_of_peak(rates: dict, peak: float) -> dict:
    """``rate x flops per solve / peak`` of each bench row in ``rates`` (solves/s) that has
    a count in :data:`FLOPS_PER_SOLVE`; with the count and whether it is a lower bound.

    Examples
    --------
    >>> f = fraction_of_peak({"inverse_kinematics": 1e7}, 1e11)["inverse_kinematics"]
    >>> f["fraction"] == 1e7 * FLOPS_PER_SOLVE["inverse_kinematics"] / 1e11, f["lower_bound"]
    (True, False)
    """
    return {name: {"flops_per_solve": FLOPS_PER_SOLVE[name],
                   "fraction": rate * FLOPS_PER_SOLVE[name] / peak,
                   "lower_bound": name in LOWER_BOUND}
            for name, rate in rates.items() if name in FLOPS_PER_SOLVE}


__all__ = ["FLOPS_PER_SOLVE", "LIBM_FLOPS", "LOWER_BOUND", "count_flops", "flops_of_ir",
           "fraction_of_peak", "peak_flops"]

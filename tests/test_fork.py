"""fork() safety (issue 17, contract item 4): a child forked after a parallel batch runs the
solvers. With GNU OpenMP as numba's threading layer such a child was killed ("fork() called
from a process already using GNU OpenMP"); spmkin selects a fork-safe layer
(spmkin._kernels.jit.THREADING_LAYER), and its batch twins now run on Python threads whose
pool a forked child re-creates (spmkin._kernels.jit.run_parallel)."""

import os
import subprocess
import sys
import textwrap

import spmkin

CHILD = textwrap.dedent("""
    import os, sys
    import numba
    import numpy as np
    import spmkin
    from spmkin._kernels.jit import PARALLEL_THRESHOLD, THREADING_LAYER

    d = spmkin.Design.preset("haptic")
    R = d.central_rotation(np.linspace(0.3, 0.7, 4 * PARALLEL_THRESHOLD))
    ik = spmkin.inverse_kinematics(d, R)          # a parallel batch in the parent
    assert ik.ok.all()
    t1 = ik.theta1
    pid = os.fork()
    if pid == 0:
        # the child: a parallel batch and a single sample of IK, and a parallel FK batch
        again = spmkin.inverse_kinematics(d, R)
        one = spmkin.inverse_kinematics(d, R[0])
        fk = spmkin.forward_kinematics(d, t1[:PARALLEL_THRESHOLD])
        good = (np.array_equal(again.theta1, t1) and np.array_equal(one.theta1, t1[0])
                and bool(fk.ok.any(axis=-1).all()))
        os._exit(0 if good else 3)
    _, status = os.waitpid(pid, 0)
    print("layer", THREADING_LAYER, "child", os.waitstatus_to_exitcode(status))
    sys.exit(os.waitstatus_to_exitcode(status))
""")


def run_child(env_extra=None):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_THREADING_LAYER"}
    env.update(env_extra or {})
    env["PYTHONPATH"] = os.pathsep.join(
        [os.path.dirname(os.path.dirname(spmkin.__file__))] + sys.path)
    return subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True,
                          text=True, timeout=600)


def test_a_forked_child_runs_the_solvers_after_a_parallel_batch():
    r = run_child()
    assert r.returncode == 0, r.stdout + r.stderr
    assert "child 0" in r.stdout
    assert "GNU OpenMP" not in r.stderr


def test_the_layer_is_fork_safe_and_a_users_choice_is_kept():
    from spmkin._kernels.jit import THREADING_LAYER

    if "NUMBA_THREADING_LAYER" not in os.environ:
        assert THREADING_LAYER in ("tbb", "workqueue")
    r = run_child({"NUMBA_THREADING_LAYER": "workqueue"})
    assert r.returncode == 0, r.stdout + r.stderr
    assert "layer workqueue child 0" in r.stdout

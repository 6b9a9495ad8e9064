"""The command line starts without the library: building the parser (``spmkin --help``)
imports neither numpy nor any solver, and the names it shows are the library's own."""

from __future__ import annotations

import subprocess
import sys

import spmkin
from spmkin.cli import args


def test_the_parser_copies_are_the_library_tables():
    from spmkin.design import PRESETS
    from spmkin.stream.sinks import ORIENTATIONS
    from spmkin.sweep.grid import PER_LEG
    from spmkin.warmup import GROUPS

    assert args.PRESET_NAMES == tuple(PRESETS)
    assert args.ORIENTATION_COLUMNS == dict(ORIENTATIONS)
    assert args.WARMUP_GROUPS == tuple(GROUPS)
    assert args.SWEEP_PER_LEG == tuple(PER_LEG)


def test_building_the_parser_imports_no_numpy():
    code = ("import sys\n"
            "from spmkin.cli import build_parser\n"
            "p = build_parser()\n"
            "for cmd in ('ik', 'fk', 'stream', 'sweep', 'calibrate', 'study'):\n"
            "    try:\n"
            "        p.parse_args([cmd, '--help'])\n"
            "    except SystemExit:\n"
            "        pass\n"
            "print(sorted(m for m in ('numpy', 'scipy', 'numba', 'spmkin.design', "
            "'spmkin.stream', 'spmkin.forward') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"


def test_the_package_names_load_on_first_use():
    for name in spmkin.__all__:
        assert getattr(spmkin, name) is not None, name
        assert name in dir(spmkin)
    assert spmkin.forward_kinematics.__module__ == "spmkin.forward"
    ns: dict = {}
    exec("from spmkin import Design, calibrate, haptics", ns)
    assert ns["Design"] is spmkin.Design and ns["haptics"].__name__ == "spmkin.haptics"
    try:
        spmkin.no_such_name  # noqa: B018
    except AttributeError as exc:
        assert "no_such_name" in str(exc)
    else:
        raise AssertionError("an unknown name must raise AttributeError")

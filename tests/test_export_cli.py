"""The command line of the export package: ``spmkin export mjcf|urdf`` and ``study physics``."""

from __future__ import annotations

import contextlib
import io

import pytest

import spmkin
from spmkin.cli import main

mujoco = pytest.importorskip("mujoco")


def run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def test_export_mjcf_to_a_file_compiles(tmp_path):
    path = tmp_path / "spm.xml"
    code, _, _ = run(["export", "mjcf", "orbita3d", "-o", str(path), "--payload-mass", "0.5",
                      "--payload-com", "0", "0", "0.05", "--actuator", "motor"])
    assert code == 0
    model = mujoco.MjModel.from_xml_string(path.read_text())
    assert (model.njnt, model.nu, model.neq) == (9, 3, 2)
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left behind


def test_export_urdf_to_stdout_loads():
    pytest.importorskip("yourdfpy")
    from spmkin.export import load_urdf

    code, out, _ = run(["export", "urdf", "as_built_haptic"])
    assert code == 0
    assert sorted(load_urdf(out).actuated_joint_names) == sorted(spmkin.ALL_SENSORS)


@pytest.mark.parametrize("argv, fragment", [
    (["export", "mjcf", "no-such-design"], "neither a preset"),
    (["export", "mjcf", "haptic", "-o", "spm.csv"], "expected a file name ending in .xml"),
    (["export", "mjcf", "haptic", "--kp", "-1"], "--kp"),
    (["study", "physics", "--scenarios", "moon"], "scenario"),
])
def test_bad_arguments_end_with_one_line_and_exit_2(argv, fragment, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(argv)
    assert code == 2
    assert fragment in err and len(err.strip().splitlines()) == 1


def test_study_physics_writes_its_figure_and_findings(tmp_path):
    code, out, _ = run(["study", "physics", "--duration", "0.2", "--scenarios", "gravity",
                        "--out", str(tmp_path / "phys")])
    assert code == 0 and "physics simulation of the singular trajectory" in out
    assert (tmp_path / "phys" / "figures" / "physics.png").stat().st_size > 10_000
    assert "gravity" in (tmp_path / "phys" / "physics.txt").read_text()

"""The README's section on simulation runs as written."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest

pytest.importorskip("mujoco")

README = Path(__file__).resolve().parents[1] / "README.md"
SECTION = "## Simulation: MuJoCo and URDF export"


def blocks():
    text = README.read_text()
    section = text[text.index(SECTION):]
    nxt = section.find("\n## ", len(SECTION))
    section = section if nxt < 0 else section[:nxt]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


def test_the_simulation_walkthrough_runs():
    code = blocks()
    assert len(code) == 2
    namespace: dict = {}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        for block in code:
            exec(compile(block, str(README), "exec"), namespace)
    lines = out.getvalue().splitlines()
    assert lines[0] == "True"
    assert lines[1].startswith("physics simulation of the singular trajectory (haptic)")

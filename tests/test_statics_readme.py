"""The README's "Driving the device" walkthrough runs as written."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_driving_the_device_walkthrough_runs(capsys):
    text = README.read_text()
    section = text.split("## Driving the device", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, re.S)
    assert blocks
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {})
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "[-0.746266 -0.579766 -0.159823] 0"
    assert out[1] == "[ 0.059462 -0.083037  0.023576]"
    assert out[2].endswith("N m in every direction")
    assert len(out) == 6

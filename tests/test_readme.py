"""The README's layout block lists every top-level module and package of src/spmkin."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).parents[1]


def layout_names() -> set[str]:
    text = (ROOT / "README.md").read_text()
    block = text.split("## Layout", 1)[1].split("```", 2)[1]
    return set(re.findall(r"^  (\w+(?:\.py|/))", block, flags=re.M))


def source_names() -> set[str]:
    src = ROOT / "src" / "spmkin"
    names = {p.name for p in src.glob("*.py")
             if p.stem not in ("__init__", "__main__", "_version", "_special")}
    names |= {p.name + "/" for p in src.iterdir() if (p / "__init__.py").exists()}
    return names


def test_the_layout_names_every_module_and_nothing_else():
    listed, real = layout_names(), source_names()
    assert listed - real == set(), f"the README lists modules that do not exist: {listed - real}"
    assert real - listed == set(), f"the README's layout misses: {real - listed}"

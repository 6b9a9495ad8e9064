"""The layers of spmkin point only down: a test of the import graph (every import, at module
top or inside a function), so an upward import fails the build. The layers are documented in
docs/ARCHITECTURE.md; this table is their contract."""

from __future__ import annotations

import ast
from pathlib import Path

import spmkin

SRC = Path(spmkin.__file__).parent

#: Rank of each room, lowest first. A module may import only rooms of a lower rank, or its
#: siblings inside the same package (a package's rooms share a rank).
LAYERS = [
    ("spmkin.errors", "spmkin._version", "spmkin._special"),
    ("spmkin.status", "spmkin.sensors", "spmkin._vec3", "spmkin.timing"),
    ("spmkin.rotations",),
    ("spmkin.design",),
    ("spmkin.closure", "spmkin.unwrap"),
    ("spmkin.inverse",),
    ("spmkin.forward",),
    ("spmkin.jacobians", "spmkin.redundant"),
    ("spmkin.fusion",),
    ("spmkin.plotting", "spmkin.report"),
    ("spmkin.calibration", "spmkin.sweep", "spmkin.stream"),
    ("spmkin.studies",),
    ("spmkin.cliargs", "spmkin.tables", "spmkin.bench"),
    ("spmkin.design_cli", "spmkin.studies.cli", "spmkin.sweep.cli", "spmkin.calibration.cli",
     "spmkin.stream.command"),
    ("spmkin.cli",),
    ("spmkin.__main__",),
]
RANK = {name: i for i, names in enumerate(LAYERS) for name in names}


def room(module: str) -> str:
    """The most specific entry of the table that contains ``module``."""
    parts = module.split(".")
    for k in range(len(parts), 0, -1):
        name = ".".join(parts[:k])
        if name in RANK:
            return name
    raise AssertionError(f"{module} is in no layer: add it to tests/test_layers.py")


def modules():
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC.parent).with_suffix("")
        parts = list(rel.parts)
        is_init = parts[-1] == "__init__"
        if is_init:
            parts = parts[:-1]
        yield ".".join(parts), path, is_init


def imports(module: str, path: Path, is_init: bool):
    package = module if is_init else module.rsplit(".", 1)[0]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("spmkin"):
                continue
            if node.module is None:  # from . import a, b: the submodules
                for alias in node.names:
                    yield f"{target}.{alias.name}", node.lineno
            else:
                yield target, node.lineno
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("spmkin"):
                    yield alias.name, node.lineno


def upward_imports():
    bad = []
    for module, path, is_init in modules():
        if module == "spmkin":
            continue  # the package's front door re-exports every layer
        src = room(module)
        for target, line in imports(module, path, is_init):
            if target == "spmkin":
                bad.append(f"{module}:{line} imports the package spmkin (import its room)")
                continue
            dst = room(target)
            if dst == src:
                continue  # siblings inside one room
            if is_init and target.startswith(module + "."):
                continue  # a package's __init__ re-exports its own modules
            if RANK[dst] >= RANK[src]:
                bad.append(f"{module}:{line} -> {target} ({src} rank {RANK[src]} imports "
                           f"{dst} rank {RANK[dst]})")
    return bad


def test_every_module_has_a_layer():
    for module, _path, _init in modules():
        if module != "spmkin":
            room(module)


def test_layers_point_only_down():
    assert upward_imports() == []


def test_the_check_sees_an_upward_import(tmp_path):
    # the checker itself: an import of the command line from the kinematics is caught
    assert RANK[room("spmkin.forward")] < RANK[room("spmkin.cli")]
    assert room("spmkin.studies.reproduce") == "spmkin.studies"
    assert room("spmkin.studies.cli") == "spmkin.studies.cli"
    fake = tmp_path / "fake.py"
    fake.write_text("from .cli import main\n")
    found = list(imports("spmkin.forward", fake, False))
    assert found == [("spmkin.cli", 1)]

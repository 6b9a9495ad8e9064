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
    ("spmkin.boundary", "spmkin.extras"),
    ("spmkin.status", "spmkin.sensors", "spmkin.timing", "spmkin.atomic"),
    ("spmkin._kernels", "spmkin.results"),
    ("spmkin.rotations",),
    ("spmkin.design",),
    ("spmkin.closure", "spmkin.unwrap"),
    ("spmkin.inverse",),
    ("spmkin.workspace",),
    ("spmkin.forward",),
    ("spmkin.jacobians", "spmkin.redundant"),
    ("spmkin.statics",),
    ("spmkin.haptics",),
    ("spmkin.fusion",),
    ("spmkin.soak", "spmkin.export"),
    ("spmkin.plotting", "spmkin.report"),
    ("spmkin.calibration", "spmkin.sweep", "spmkin.stream"),
    ("spmkin.studies",),
    ("spmkin.bench", "spmkin.warmup"),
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


def absolute_target(package: str, node: ast.ImportFrom) -> str:
    """The absolute module an ``ImportFrom`` in ``package`` reads from."""
    if not node.level:
        return node.module or ""
    base = package.split(".")[: len(package.split(".")) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def imports(module: str, path: Path, is_init: bool):
    package = module if is_init else module.rsplit(".", 1)[0]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            target = absolute_target(package, node)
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


#: Private modules that may be imported as a whole (``from . import _x`` / ``import x._y``):
#: the kernel layer, the version, the special functions and a package's own compiled helpers.
PRIVATE_MODULES_ALLOWED = ("_kernels", "_version", "_special", "_compiled")


def private_imports(module: str, path: Path, is_init: bool):
    """``(line, text)`` of every import of another module's underscored name in ``path``."""
    package = module if is_init else module.rsplit(".", 1)[0]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            target = absolute_target(package, node)
            if not target.startswith("spmkin"):
                continue
            parts = target.split(".")
            for i, part in enumerate(parts[1:], 1):
                if part.startswith("_") and (part not in PRIVATE_MODULES_ALLOWED or (
                        part == "_compiled" and ".".join(parts[:i]) != package)):
                    yield node.lineno, f"from {target} import ... (private module {part})"
                    break
            for alias in node.names:
                name = alias.name
                if not (name.startswith("_") and not name.startswith("__")):
                    continue
                if node.module is None and name in PRIVATE_MODULES_ALLOWED:
                    if name != "_compiled" or target == package:
                        continue  # from . import _kernels (a package's own _compiled only)
                yield node.lineno, f"from {target} import {name}"
        elif isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                if parts[0] == "spmkin" and any(p.startswith("_") and p not in
                                                PRIVATE_MODULES_ALLOWED for p in parts[1:]):
                    yield node.lineno, f"import {alias.name}"


def all_private_imports():
    return [f"{module}:{line} {text}" for module, path, is_init in modules()
            for line, text in private_imports(module, path, is_init)]


#: Private imports still to be removed by other branches of issue 13 (calibration, studies):
#: empty this set when they are merged. Nothing may be added to it.
NOT_YET_FIXED: set[str] = set()


def test_no_module_imports_another_modules_private_names():
    assert sorted(set(all_private_imports()) - NOT_YET_FIXED) == []


def test_the_check_sees_a_private_import(tmp_path):
    fake = tmp_path / "fake.py"
    fake.write_text("from .rotations import _geodesic\nfrom .fusion import _global\n"
                    "from ._kernels.forward import fk_sample\nfrom .stream import _compiled\n"
                    "from . import _kernels\nfrom ..design import Design\n"
                    "from ..stream._compiled import encode\n")
    found = [text for _line, text in private_imports("spmkin.studies.x", fake, False)]
    assert found == ["from spmkin.studies.rotations import _geodesic",
                     "from spmkin.studies.fusion import _global",
                     "from spmkin.studies.stream import _compiled",
                     "from spmkin.stream._compiled import ... (private module _compiled)"]
    own = tmp_path / "own.py"
    own.write_text("from . import _compiled\n")
    assert list(private_imports("spmkin.stream.sinks", own, False)) == []


def test_every_kernel_uses_the_jit_policy():
    """numba's decorators are used in one module only (spmkin._kernels.jit): every other
    compiled function is a ``kernel``, ``inline_kernel`` or ``parallel_kernel``."""
    bad = []
    for module, path, _init in modules():
        if module == "spmkin._kernels.jit":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "numba":
                bad.append(f"{module}:{node.lineno} from {node.module} import ...")
            elif isinstance(node, ast.Import) and any(a.name.split(".")[0] == "numba"
                                                      for a in node.names):
                if module != "spmkin.timing":  # reads numba.__version__ only
                    bad.append(f"{module}:{node.lineno} import numba")
            elif isinstance(node, ast.FunctionDef):
                for d in node.decorator_list:
                    f = d.func if isinstance(d, ast.Call) else d
                    name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
                    if name in ("njit", "jit", "vectorize", "guvectorize", "stencil"):
                        bad.append(f"{module}:{node.lineno} @{name} on {node.name}")
    assert bad == []


def test_the_check_sees_an_upward_import(tmp_path):
    # the checker itself: an import of the command line from the kinematics is caught
    assert RANK[room("spmkin.forward")] < RANK[room("spmkin.cli")]
    assert room("spmkin.studies.reproduce") == "spmkin.studies"
    assert room("spmkin.cli.stream") == "spmkin.cli"
    fake = tmp_path / "fake.py"
    fake.write_text("from .cli import main\n")
    found = list(imports("spmkin.forward", fake, False))
    assert found == [("spmkin.cli", 1)]


def test_architecture_table_is_the_layer_table():
    """docs/ARCHITECTURE.md's table of layers says what LAYERS says: one row per rank, in
    order, numbered from 0, naming the same rooms (a package as ``name/``)."""
    import re

    text = (Path(__file__).parents[1] / "docs" / "ARCHITECTURE.md").read_text()
    start = text.index("| rank | rooms | owns |")
    rows = []
    for line in text[start:].splitlines()[2:]:
        if not line.startswith("|"):
            break
        rank, rooms = (cell.strip() for cell in line.strip("|").split("|")[:2])
        names = tuple("spmkin." + n.rstrip("/") for n in re.findall(r"`([^`]+)`", rooms))
        rows.append((rank, names))
    expected = [(str(i), names) for i, names in enumerate(LAYERS)]
    assert rows == expected

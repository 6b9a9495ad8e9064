"""The on-disk kernel cache is keyed by every kernel source, not only the kernel's own file."""

from __future__ import annotations

import shutil
from pathlib import Path

import spmkin
from spmkin._kernels import jit
from spmkin._kernels.inverse import ik_chunk
from spmkin._kernels.track import local_fit

PACKAGE = Path(spmkin.__file__).parent


def _copy_sources(dest: Path) -> None:
    for pattern in jit.KERNEL_SOURCES:
        for path in PACKAGE.glob(pattern):
            target = dest / path.relative_to(PACKAGE)
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, target)


def test_the_digest_changes_with_any_kernel_source(tmp_path):
    _copy_sources(tmp_path)
    assert jit.source_digest(tmp_path) == jit.source_digest()
    callee = tmp_path / "_kernels" / "vec3.py"  # a callee of every kernel, in another file
    callee.write_text(callee.read_text() + "\n# changed\n")
    assert jit.source_digest(tmp_path) != jit.source_digest()
    (tmp_path / "status.py").write_text("")  # the status codes are compiled in too
    assert len({jit.source_digest(tmp_path), jit.source_digest()}) == 2


def test_every_cached_kernel_carries_the_digest_in_its_stamp():
    for kernel in (ik_chunk, local_fit):
        stamp = kernel._cache._cache_file._source_stamp
        assert stamp[1] == jit.source_digest()
        assert stamp[0] is not None  # numba's own stamp (the file's time and size) is kept

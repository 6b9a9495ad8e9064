"""Atomic output: a file is written to a temporary sibling and renamed over its target only
when the writer finished, so an interrupted or failed command never damages an earlier output.

``os.replace`` is atomic on POSIX when source and target are on one file system, which a
sibling in the target's folder guarantees: a reader sees either the old file whole or the new
one whole, never a truncated mix. The temporary file is named ``.NAME.XXXXXX.part`` in the
target's folder and removed when the writer raises (``KeyboardInterrupt`` included); the new
file gets the permissions an ordinary ``open(path, "w")`` would give (``0o666`` less the
umask). ``-`` (or ``None``) means standard output, which is written directly, and so is a
target that exists but is no regular file (a device such as ``/dev/null``, a FIFO): there is no
earlier output to protect, and renaming over a device node would destroy it. A symlink is
followed: the file it names is replaced, the link stays.

Examples
--------
>>> import os, tempfile
>>> with tempfile.TemporaryDirectory() as tmp:
...     path = os.path.join(tmp, "out.csv")
...     atomic_write_text(path, "old\\n")
...     try:
...         with atomic_output(path) as fh:
...             _ = fh.write("half a new fi")
...             raise KeyboardInterrupt
...     except KeyboardInterrupt:
...         pass
...     print(open(path).read().strip(), sorted(os.listdir(tmp)))
old ['out.csv']
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

STDOUT = "-"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike | None, *, binary: bool = False,
                  newline: str | None = "") -> Iterator[IO[Any]]:
    """Open ``path`` for writing through a temporary sibling, renamed over it on success.

    Parameters
    ----------
    path : str, path-like or None
        The target; ``None`` or ``"-"`` writes to standard output directly (flushed at the end).
    binary : bool
        Bytes (``True``) or text (``False``, UTF-8).
    newline : str or None
        Passed to ``open`` for text (``""``: no newline translation, as the csv module wants).

    Examples
    --------
    >>> import os, tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "a.txt")
    ...     with atomic_output(path) as fh:
    ...         _ = fh.write("x")
    ...         exists_during = os.path.exists(path)
    ...     print(exists_during, open(path).read())
    False x
    """
    if path is None or str(path) == STDOUT:
        stream = sys.stdout.buffer if binary else sys.stdout
        yield stream
        stream.flush()
        return
    target = Path(os.path.realpath(path))  # through a symlink: replace the file it names
    if target.exists() and not target.is_file():
        # a device, a FIFO, /dev/stdout: there is nothing to replace, only a stream to write
        direct: IO[Any] = (open(target, "wb") if binary else
                           open(target, "w", encoding="utf-8", newline=newline))
        with direct:
            yield direct
        return
    folder = target.parent
    # the name first, then the file, inside the try: a signal (^C, SIGTERM) that lands
    # while the file is created still removes it (mkstemp creates it before it returns)
    tmp = ""
    try:
        while True:
            tmp = str(folder / f".{target.name}.{os.urandom(6).hex()}.part")
            try:
                fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
                break
            except FileExistsError:
                continue
        if binary:
            fh: IO[Any] = os.fdopen(fd, "wb")
        else:
            fh = os.fdopen(fd, "w", encoding="utf-8", newline=newline)
        with fh:
            yield fh
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            if tmp:
                os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically.

    Examples
    --------
    >>> import os, tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     atomic_write_text(os.path.join(tmp, "t.toml"), "a = 1\\n")
    ...     print(open(os.path.join(tmp, "t.toml")).read().strip())
    a = 1
    """
    with atomic_output(path, newline=None) as fh:
        fh.write(text)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically.

    Examples
    --------
    >>> import os, tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     atomic_write_bytes(os.path.join(tmp, "b.bin"), b"\\x00\\x01")
    ...     print(open(os.path.join(tmp, "b.bin"), "rb").read())
    b'\\x00\\x01'
    """
    with atomic_output(path, binary=True) as fh:
        fh.write(data)


def save_figure(fig, path: str | os.PathLike, **kwargs) -> None:
    """``fig.savefig(path, **kwargs)`` atomically (the format from the file's suffix).

    Examples
    --------
    >>> import os, tempfile
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> fig = plt.figure(figsize=(1, 1))
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     save_figure(fig, os.path.join(tmp, "f.png"))
    ...     print(os.listdir(tmp))
    ['f.png']
    >>> plt.close(fig)
    """
    fmt = kwargs.pop("format", None) or (Path(path).suffix.lstrip(".").lower() or None)
    with atomic_output(path, binary=True) as fh:
        fig.savefig(fh, format=fmt, **kwargs)


__all__ = ["STDOUT", "atomic_output", "atomic_write_bytes", "atomic_write_text", "save_figure"]

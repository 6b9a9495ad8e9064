"""The ``spmkin`` command line: the parser and ``main``. Degrees at the command line and in
files; radians inside. Every subcommand lives in a module of this package (``kinematics``: ik,
fk; ``bench``; ``studies``; ``stream``; ``sweep``; ``designs``; ``calibration``), each with an
``add_commands(sub, design_help)``; shared option types are in :mod:`spmkin.cli.args`, CSV
files in :mod:`spmkin.cli.tables`; every output goes through :mod:`spmkin.atomic`.

Every option is checked as the command line is parsed (:mod:`spmkin.cli.args`); whatever still
goes wrong in a command (a bad CSV row, a file that cannot be written) ends it with one line
on stderr and exit code 2, after the rows before a bad row were written. Exit code 1 is a bug
of spmkin (its one line asks to report it; ``SPMKIN_TRACEBACK=1`` shows the traceback).
An output file that is one of the command's inputs (the input, the log, the design file;
compared as files, so a symlink or another spelling counts) is refused with one line naming
the option and exit code 2, before anything is written
(:func:`spmkin.cli.args.refuse_same_file`).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys

from .._version import __version__
from ..errors import SpmkinError
from ..extras import missing
from . import (
    bench,
    calibration,
    designs,
    export,
    kinematics,
    stream,
    studies,
    sweep,
    warmup,
    workspace,
)
from .args import EXIT_BAD_INPUT, PRESET_NAMES, Parser

EXIT_BUG = 1
EXIT_TERMINATED = 128 + signal.SIGTERM


class Terminated(BaseException):
    """SIGTERM, raised in the main thread so that outputs are cleaned up like on ^C."""


def _on_sigterm(signum, frame):  # pragma: no cover - exercised in a subprocess test
    raise Terminated

#: the command groups, in the order of ``spmkin --help``
#: (export after studies: it adds ``study physics``)
COMMANDS = (kinematics, bench, studies, stream, sweep, designs, calibration, warmup, export,
            workspace)


def build_parser() -> argparse.ArgumentParser:
    """The ``spmkin`` argument parser: every subcommand's options (no library is imported).

    Examples
    --------
    >>> parser = build_parser()
    >>> args = parser.parse_args(["fk", "-", "--sensor", "theta3A"])
    >>> args.command, args.sensor, args.design.name
    ('fk', 'theta3A', 'haptic')
    """
    parser = Parser(
        prog="spmkin",
        description="Kinematics of 3-RRR spherical parallel manipulators. Angles in degrees. "
                    "A bad argument, file or CSV row ends a command with one line on stderr "
                    "and exit code 2.")
    parser.add_argument("--version", action="version", version=f"spmkin {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                parser_class=Parser)
    design_help = f"a preset ({', '.join(PRESET_NAMES)}) or a TOML design file (angles in degrees)"

    for group in COMMANDS:
        group.add_commands(sub, design_help)
    return parser


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.strerror:
        where = f"{exc.filename}: " if exc.filename else ""
        text = f"{where}{exc.strerror}"
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(text.split())


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 ok, 2 bad input, 1 a bug, 130 ^C).

    Examples
    --------
    >>> import contextlib, io
    >>> err = io.StringIO()
    >>> with contextlib.redirect_stderr(err):
    ...     code = main(["ik", "no-such-file.csv"])
    >>> code, "does not exist" in err.getvalue()
    (2, True)
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or an argument error (already printed)
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    prog = f"spmkin {args.command}"
    previous = None
    with contextlib.suppress(ValueError):  # not the main thread: leave SIGTERM alone
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("spmkin: interrupted (outputs not finished were not written; earlier files "
              "are as they were)", file=sys.stderr)
        return 130
    except Terminated:
        print("spmkin: terminated (outputs not finished were not written; earlier files "
              "are as they were)", file=sys.stderr)
        return EXIT_TERMINATED
    except BrokenPipeError:  # the reader of stdout went away: stop quietly
        with contextlib.suppress(OSError):
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        return 0
    except ModuleNotFoundError as exc:  # an optional package: name its extra
        err = missing(exc)
        if err is None or os.environ.get("SPMKIN_TRACEBACK"):
            raise
        print(f"{prog}: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (SpmkinError, OSError, ValueError) as exc:
        if os.environ.get("SPMKIN_TRACEBACK"):
            raise
        print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except MemoryError:
        print(f"{prog}: error: out of memory (try smaller sizes)", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # a bug: one line, and how to report it
        if os.environ.get("SPMKIN_TRACEBACK"):
            raise
        print(f"{prog}: internal error: {type(exc).__name__}: {_one_line(exc)} (a bug in "
              "spmkin: please report it with the command line; SPMKIN_TRACEBACK=1 shows the "
              "traceback)", file=sys.stderr)
        return EXIT_BUG
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())


__all__ = ["main", "build_parser"]

"""Argument types and the parser of the ``spmkin`` command line.

Every option is checked when the command line is parsed, before any work starts: a bad value
ends the command with one line on stderr naming the option, and exit code 2
(``spmkin ik: error: argument -o/--output: folder 'out' does not exist``). The types below
raise :class:`argparse.ArgumentTypeError`; :class:`Parser` prints its errors on one line.

Examples
--------
>>> positive_int("3")
3
>>> finite_float("-1.5")
-1.5
>>> degree_range("40:60")
(40.0, 60.0)
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import weakref
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import NoReturn

from ..errors import InputError, SpmkinError

EXIT_BAD_INPUT = 2

# The names the parser shows before any command runs. They are copies, so that building the
# parser (``spmkin --help``) imports neither numpy nor the library; tests/test_cli_startup.py
# checks each against the library's own table.
#: the design presets (:data:`spmkin.design.PRESETS`)
PRESET_NAMES = ("haptic", "agile_eye", "orbita3d", "as_built_haptic")
#: the orientation columns of ``--orientation`` (:data:`spmkin.stream.sinks.ORIENTATIONS`)
ORIENTATION_COLUMNS: dict[str, tuple[str, ...]] = {
    "zxz-deg": ("psi", "theta", "phi"),
    "rpy-deg": ("roll", "pitch", "yaw"),
    "quat-wxyz": ("qw", "qx", "qy", "qz"),
    "quat-xyzw": ("qx", "qy", "qz", "qw"),
    "matrix": ("r11", "r12", "r13", "r21", "r22", "r23", "r31", "r32", "r33"),
}
#: the solver groups of ``spmkin warmup`` (:data:`spmkin.warmup.GROUPS`)
WARMUP_GROUPS = ("estimate", "tracker", "forward", "redundant", "inverse")
#: the per-leg design parameters of ``spmkin sweep`` (:data:`spmkin.sweep.grid.PER_LEG`)
SWEEP_PER_LEG = ("alpha1_A", "alpha1_B", "alpha1_C", "alpha2_A", "alpha2_B", "alpha2_C")


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (``PROG: error: MESSAGE (see PROG -h)``)
    and whose help shows every option's default (see :class:`HelpFormatter`).

    Examples
    --------
    >>> p = Parser(prog="spmkin demo")
    >>> _ = p.add_argument("--n", type=int, default=3, help="how many")
    >>> p.parse_args(["--n", "5"]).n
    5
    >>> "(default: 3)" in p.format_help()
    True

    A value that starts with a minus sign and a digit is a value, not an option, also when it
    is a range (``--eta0 -90:90:30``, ``--phi -10:10``, ``--euler -30 10 5``):

    >>> _ = p.add_argument("--phi")
    >>> p.parse_args(["--phi", "-10:10"]).phi
    '-10:10'
    """

    #: what argparse may take for a negative number rather than an option: a minus sign, a
    #: digit or a point, then anything an option cannot contain (no letters but e, E)
    NEGATIVE_VALUE = re.compile(r"^-\.?\d[\d.eE+\-:,]*$")

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = self.NEGATIVE_VALUE

    def error(self, message: str):  # noqa: D102 - argparse's hook
        """Print the error as one line with a pointer to ``--help``; exit with code 2.

        Examples
        --------
        >>> import contextlib, io
        >>> p = Parser(prog="spmkin demo")
        >>> err = io.StringIO()
        >>> with contextlib.redirect_stderr(err):
        ...     try:
        ...         p.error("argument --n: expected an integer")
        ...     except SystemExit as exc:
        ...         print(exc.code)
        2
        >>> print(err.getvalue(), end="")
        spmkin demo: error: argument --n: expected an integer (see 'spmkin demo --help')
        """
        message = " ".join(message.split())
        sys.stderr.write(f"{self.prog}: error: {message} (see '{self.prog} --help')\n")
        sys.exit(EXIT_BAD_INPUT)


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Appends ``(default: X)`` to an option's help unless the help already states its
    default, or the default is None/False (a switch, or an option whose absence the help
    explains); and the accepted range of a bounded number (:func:`float_in`, :func:`int_in`),
    taken from the same bounds the check uses, so help and check cannot disagree.

    Examples
    --------
    >>> p = argparse.ArgumentParser(prog="x", formatter_class=HelpFormatter)
    >>> _ = p.add_argument("--seed", type=int, default=0, help="random seed")
    >>> _ = p.add_argument("--quick", action="store_true", help="small sizes")
    >>> text = " ".join(p.format_help().split())
    >>> "random seed (default: 0)" in text, "small sizes (default" in text
    (True, False)
    >>> _ = p.add_argument("-n", type=int_in(2, 50), default=5, help="how many")
    >>> "how many (range 2 to 50) (default: 5)" in " ".join(p.format_help().split())
    True
    """

    def _get_help_string(self, action):
        text = action.help or ""
        accepts = getattr(action.type, "accepts", None)
        if accepts and accepts not in text and "range" not in text:
            text = f"{text} (range {accepts})"
        if "default" in text or any(action.default is x for x in (None, False, argparse.SUPPRESS)):
            return text
        if not action.option_strings and action.nargs not in ("?", "*"):
            return text
        default = action.default
        if isinstance(default, list | tuple):
            default = " ".join(map(str, default))
        return f"{text} (default: {str(default).replace('%', '%%')})"


def reject(message: str) -> NoReturn:
    """Refuse an argument value: argparse prints ``argument OPTION: message``.

    Examples
    --------
    >>> try:
    ...     reject("expected a positive number, got -1")
    ... except argparse.ArgumentTypeError as exc:
    ...     print(exc)
    expected a positive number, got -1
    """
    raise argparse.ArgumentTypeError(message)


# ------------------------------------------------------------------ numbers
def _int(text: str) -> int:
    try:
        if "_" in str(text) or not str(text).isascii():  # int() reads 1_000, and "١٢"
            raise ValueError
        return int(str(text).strip())
    except ValueError:
        reject(f"expected an integer, got {text!r}")


def int_in(lo: int, hi: int | None = None) -> Callable[[str], int]:
    """An integer type accepting ``lo <= value <= hi`` (``hi`` None: no upper bound).

    Examples
    --------
    >>> int_in(2, 10)("5")
    5
    """
    def convert(text: str) -> int:
        value = _int(text)
        if value < lo or (hi is not None and value > hi):
            bound = f"at least {lo}" if hi is None else f"between {lo} and {hi}"
            reject(f"expected an integer {bound}, got {text!r}")
        return value

    convert.__name__ = "integer"
    convert.accepts = f">= {lo}" if hi is None else f"{lo} to {hi}"  # type: ignore[attr-defined]
    return convert


def positive_int(text: str) -> int:
    """An integer >= 1.

    Examples
    --------
    >>> positive_int("1")
    1
    """
    return int_in(1)(text)


def nonneg_int(text: str) -> int:
    """An integer >= 0 (a seed, a count that may be zero).

    Examples
    --------
    >>> nonneg_int("0")
    0
    """
    return int_in(0)(text)


def finite_float(text: str) -> float:
    """A finite number (NaN and infinities are refused).

    Examples
    --------
    >>> finite_float("1e3")
    1000.0
    """
    try:
        if "_" in str(text) or not str(text).isascii():  # float() reads 1_0, and "１２"
            raise ValueError
        value = float(str(text).strip())
    except ValueError:
        reject(f"expected a number, got {text!r}")
    if not math.isfinite(value):
        reject(f"expected a finite number, got {text!r}")
    return value


def float_in(lo: float, hi: float, *, lo_open: bool = True,
             hi_open: bool = False, unit: str = "") -> Callable[[str], float]:
    """A finite float in ``(lo, hi]`` (by default; the ends' openness can be chosen); the
    message of a value outside names the ``unit`` when given.

    Examples
    --------
    >>> float_in(0, 180)("0.04")
    0.04
    >>> try:
    ...     float_in(0, 180, unit="deg")("181")
    ... except argparse.ArgumentTypeError as exc:
    ...     print(exc)
    expected a number in (0, 180] (deg), got '181'
    """
    def convert(text: str) -> float:
        value = finite_float(text)
        if value < lo or value > hi or (lo_open and value == lo) or (hi_open and value == hi):
            interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
            reject(f"expected a number in {interval}{f' ({unit})' if unit else ''}, "
                   f"got {text!r}")
        return value

    convert.__name__ = "number"
    convert.accepts = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"  # type: ignore[attr-defined]
    return convert


def degree_range(text: str) -> tuple[float, float]:
    """``LO:HI`` in degrees (finite, ``LO <= HI``) or one value ``X`` (``X:X``).

    Examples
    --------
    >>> degree_range("50")
    (50.0, 50.0)
    """
    parts = str(text).split(":")
    if len(parts) > 2 or not all(p.strip() for p in parts):
        reject(f"expected LO:HI in degrees, got {text!r}")
    try:
        values = [finite_float(p) for p in parts]
    except argparse.ArgumentTypeError:
        reject(f"expected LO:HI with finite numbers of degrees, got {text!r}")
    lo, hi = values[0], values[-1]
    if lo > hi:
        reject(f"expected LO <= HI, got {text!r}")
    return lo, hi


# ------------------------------------------------------------------ files and folders
def _describe_os_error(exc: OSError) -> str:
    return exc.strerror or str(exc)


def input_file(text: str) -> str:
    """An existing, readable regular file, or ``-`` (stdin).

    Examples
    --------
    >>> import tempfile
    >>> input_file("-")
    '-'
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     try:
    ...         input_file(tmp)
    ...     except argparse.ArgumentTypeError as exc:
    ...         print("folder" in str(exc))
    True
    """
    if text == "-":
        return text
    if not text.strip():
        reject("expected a file name or '-' (stdin), got ''")
    path = Path(text)
    if path.is_dir():
        reject(f"{text!r} is a folder, expected a file")
    if not path.exists():
        reject(f"file {text!r} does not exist")
    if not os.access(path, os.R_OK):
        reject(f"file {text!r} is not readable")
    return text


def existing_dir(text: str) -> str:
    """An existing folder.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     print(existing_dir(tmp) == tmp)
    True
    >>> try:
    ...     existing_dir("")
    ... except argparse.ArgumentTypeError as exc:
    ...     print(exc)
    expected a folder, got ''
    """
    if not text.strip():
        reject("expected a folder, got ''")
    path = Path(text)
    if not path.exists():
        reject(f"folder {text!r} does not exist")
    if not path.is_dir():
        reject(f"{text!r} is not a folder")
    return text


def output_file(suffixes: tuple[str, ...] | None = None, *, stdout: bool = True
                ) -> Callable[[str], str]:
    """A file to write: its folder must exist and be writable, it must not be a folder, and
    (given ``suffixes``) its name must end with one of them; ``-`` is stdout when allowed.

    Examples
    --------
    >>> import os, tempfile
    >>> convert = output_file((".json",), stdout=False)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     print(convert(os.path.join(tmp, "out.json")).endswith("out.json"))
    ...     try:
    ...         convert(os.path.join(tmp, "out.csv"))
    ...     except argparse.ArgumentTypeError as exc:
    ...         print("ending in .json" in str(exc))
    True
    True
    """
    def convert(text: str) -> str:
        if stdout and text == "-":
            return text
        if not text.strip():
            reject("expected a file name, got ''")
        path = Path(text)
        if suffixes is not None and path.suffix.lower() not in suffixes:
            reject(f"{text!r}: expected a file name ending in {', '.join(suffixes)}")
        if path.is_dir():
            reject(f"{text!r} is a folder, expected a file name")
        parent = path.parent
        if not parent.exists():
            reject(f"folder {str(parent)!r} of {text!r} does not exist")
        if not parent.is_dir():
            reject(f"{str(parent)!r} (in {text!r}) is not a folder")
        if not os.access(parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
            reject(f"{text!r} is not writable")
        return text

    convert.__name__ = "file"
    return convert


def output_dir(text: str) -> str:
    """A folder to write into; created with its parents if missing (when the command runs).

    It must not be an existing file, and its nearest existing ancestor must be a writable
    folder.

    Examples
    --------
    >>> import os, tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     new = os.path.join(tmp, "a", "b")
    ...     print(output_dir(new) == new, os.path.exists(new))  # created when the command runs
    True False
    """
    if not text.strip():
        reject("expected a folder, got ''")
    path = Path(text)
    if path.exists():
        if not path.is_dir():
            reject(f"{text!r} exists and is not a folder")
        if not os.access(path, os.W_OK):
            reject(f"folder {text!r} is not writable")
        return text
    ancestor = path.absolute().parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        reject(f"cannot create folder {text!r}: {str(ancestor)!r} is not a folder")
    if not os.access(ancestor, os.W_OK):
        reject(f"cannot create folder {text!r}: {str(ancestor)!r} is not writable")
    return text


# ------------------------------------------------------------------ spmkin values
def design_arg(text: str):
    """A design: a preset name or a TOML design file, loaded (a :class:`~spmkin.Design`).

    Examples
    --------
    >>> design_arg("haptic").name
    'haptic'
    >>> try:
    ...     design_arg("")
    ... except argparse.ArgumentTypeError as exc:
    ...     print(str(exc).startswith("expected a preset"))
    True
    """

    from ..design import PRESETS, Design  # start-up: the library loads when a command runs

    expected = f"a preset ({', '.join(PRESETS)}) or a TOML design file"
    if not str(text).strip():
        reject(f"expected {expected}, got ''")
    if text not in PRESETS and Path(text).is_dir():
        reject(f"{text!r} is a folder, expected {expected}")
    try:
        design = Design.from_spec(text)
    except UnicodeDecodeError as exc:
        reject(f"{text}: not UTF-8 text (byte {exc.object[exc.start]:#04x} at offset "
              f"{exc.start}), expected a TOML design file")
    except OSError as exc:
        reject(f"cannot read design file {text!r}: {_describe_os_error(exc)}")
    except RecursionError:  # tomllib recurses once per nesting level
        reject(f"{text}: not valid TOML (nested too deeply)")
    except (SpmkinError, ValueError) as exc:
        reject(str(exc))
    if text not in PRESETS:
        _DESIGN_FILES[id(design)] = (weakref.ref(design), str(text))
    return design


# the file each design read by design_arg came from (keyed by id, while the design lives)
_DESIGN_FILES: dict[int, tuple[weakref.ref, str]] = {}


def design_file(design) -> str | None:
    """The TOML file a design given to :func:`design_arg` was read from (None for a preset,
    or a design that did not come from :func:`design_arg`).

    Examples
    --------
    >>> design_file(design_arg("haptic")) is None
    True
    """
    entry = _DESIGN_FILES.get(id(design))
    if entry is None or entry[0]() is not design:
        return None
    return entry[1]


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet): the same name is the same file
        return os.path.realpath(a) == os.path.realpath(b)


def refuse_same_file(outputs: Mapping[str, str | None], inputs: Mapping[str, object]) -> None:
    """Raise :class:`~spmkin.errors.InputError` (one line naming the option) when an output
    file is one of the inputs, or two outputs are one file: writing would destroy the input
    (or the other output). Paths are compared as files (:func:`os.path.samefile`: symlinks,
    hard links, relative paths), by their resolved names when one does not exist yet.
    ``None`` and ``-`` (stdin / stdout) are never a clash; an input may be a Design read
    by :func:`design_arg` (its TOML file is compared). The keys are the names the message
    uses (an option, or e.g. ``"the input file"``).

    Examples
    --------
    >>> import os, tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     log = os.path.join(tmp, "log.csv")
    ...     _ = open(log, "w").write("t,theta1A\\n")
    ...     refuse_same_file({"-o/--output": os.path.join(tmp, "out.toml")}, {"the log": log})
    ...     try:
    ...         refuse_same_file({"-o/--output": os.path.join(tmp, ".", "log.csv")},
    ...                          {"the log": log})
    ...     except SpmkinError as exc:
    ...         print(str(exc).split(" (")[0])
    -o/--output: expected a file other than the log, got the same file
    """
    from ..design import Design  # start-up: the library loads when a command runs

    def path_of(value) -> str | None:
        if isinstance(value, Design):
            return design_file(value)
        if value is None or value == "-":
            return None
        return str(value)

    seen: list[tuple[str, str]] = [(name, p) for name, v in inputs.items()
                                   if (p := path_of(v)) is not None]
    for option, value in outputs.items():
        path = path_of(value)
        if path is None:
            continue
        for other, known in seen:
            if _same_file(path, known):
                raise InputError(f"{option}: expected a file other than {other}, got the same "
                                 f"file ({path!r}): writing it would destroy it")
        seen.append((option, path))


def name_list(allowed: tuple[str, ...], what: str) -> Callable[[str], tuple[str, ...]]:
    """A comma-separated, non-empty list of distinct names from ``allowed``.

    Examples
    --------
    >>> name_list(("a", "b"), "sensor")("b, a")
    ('b', 'a')
    """
    def convert(text: str) -> tuple[str, ...]:
        names = tuple(s.strip() for s in str(text).split(","))
        if not text.strip() or not all(names):
            reject(f"expected a comma-separated list of {what}s ({', '.join(allowed)}), "
                  f"got {text!r}")
        for s in names:
            if s not in allowed:
                reject(f"{s!r} is not a {what} ({', '.join(allowed)})")
        if len(set(names)) != len(names):
            reject(f"a {what} is listed twice in {text!r}")
        return names

    convert.__name__ = "list"
    return convert


def add_orientation_option(p, what: str) -> None:
    """Add ``--orientation`` to the subparser ``p``.

    Examples
    --------
    >>> import argparse
    >>> p = argparse.ArgumentParser()
    >>> add_orientation_option(p, "the columns")
    >>> p.parse_args(["--orientation", "quat-xyzw"]).orientation
    'quat-xyzw'
    """
    p.add_argument("--orientation", choices=tuple(ORIENTATION_COLUMNS), default="zxz-deg",
                   help=f"{what}: zxz-deg (psi, theta, phi), rpy-deg (roll, pitch, yaw; "
                   "extrinsic xyz as ROS), quat-wxyz (qw..qz), quat-xyzw (qx, qy, qz, qw: ROS "
                   "order) or matrix (r11..r33), named in the header (default %(default)s)")


# ------------------------------------------------------------------ shared options
# One definition per concept, used by every subcommand that has it (the help and the check
# of --sigma-deg, --design and -o cannot drift apart between commands).

#: The smallest sensor noise (deg) a solver accepts: 1e-12 rad (the trackers' and the
#: estimator's bound); the largest is 180 deg.
SIGMA_MIN_DEG = math.degrees(1e-12)


def add_sigma_option(p, help: str = "sensor noise, 1-sigma (deg)", *,
                     default: float | None = 0.04, zero: bool = False) -> None:
    """Add ``--sigma-deg`` (deg) to the subparser ``p``: a number in [:data:`SIGMA_MIN_DEG`,
    180], or in [0, 180] with ``zero`` (a noise-free simulation).

    Examples
    --------
    >>> p = Parser(prog="x")
    >>> add_sigma_option(p)
    >>> p.parse_args(["--sigma-deg", "0.1"]).sigma_deg, p.parse_args([]).sigma_deg
    (0.1, 0.04)
    """
    if default is not None and "default" not in help:
        help = f"{help} (default: {default:g})"
    p.add_argument("--sigma-deg", metavar="DEG", default=default, help=help,
                   type=float_in(0.0 if zero else SIGMA_MIN_DEG, 180.0, lo_open=False,
                                 unit="deg"))


def add_design_option(p, help: str, *, default: str | None = "haptic") -> None:
    """Add ``--design`` (a preset or a TOML design file, loaded by :func:`design_arg`).

    Examples
    --------
    >>> p = Parser(prog="x")
    >>> add_design_option(p, "the design")
    >>> p.parse_args(["--design", "orbita3d"]).design.name
    'orbita3d'
    """
    p.add_argument("--design", type=design_arg, default=default, help=help)


def add_output_option(p, help: str, *, suffixes: tuple[str, ...] | None = None,
                      stdout: bool = True, required: bool = False,
                      default: str | None = None) -> None:
    """Add ``-o/--output`` (a file to write, checked by :func:`output_file`; ``-`` is
    standard output when ``stdout``).

    Examples
    --------
    >>> p = Parser(prog="x")
    >>> add_output_option(p, "output CSV (default: stdout)")
    >>> p.parse_args(["-o", "-"]).output
    '-'
    """
    p.add_argument("-o", "--output", type=output_file(suffixes, stdout=stdout),
                   metavar="FILE", required=required, default=default, help=help)


def add_sensors_option(p, help: str, *, allowed: tuple[str, ...] | None = None,
                       what: str = "sensor", default: str | None = None,
                       minimum: int = 1) -> None:
    """Add ``--sensors``: a comma-separated list of at least ``minimum`` distinct sensor
    names from ``allowed`` (every sensor by default), read as a tuple (:func:`name_list`).

    Examples
    --------
    >>> p = Parser(prog="x")
    >>> add_sensors_option(p, "the sensors", default="theta1A,theta3A")
    >>> p.parse_args([]).sensors
    ('theta1A', 'theta3A')
    """
    from ..sensors import ALL_SENSORS

    names = name_list(allowed or ALL_SENSORS, what)

    def convert(text: str) -> tuple[str, ...]:
        got = names(text)
        if len(got) < minimum:
            reject(f"expected at least {minimum} distinct {what}s, got {text!r}")
        return got

    convert.__name__ = "list"
    if default is not None and "default" not in help:
        help = f"{help} (default: {default})"
    p.add_argument("--sensors", type=convert, default=default, metavar="LIST", help=help)


__all__ = ["SIGMA_MIN_DEG", "add_sensors_option", "add_sigma_option", "add_design_option",
           "add_output_option",
           "PRESET_NAMES", "ORIENTATION_COLUMNS", "WARMUP_GROUPS", "SWEEP_PER_LEG", "Parser",
           "HelpFormatter", "EXIT_BAD_INPUT", "reject", "int_in", "positive_int",
           "nonneg_int", "finite_float", "float_in", "degree_range", "input_file",
           "existing_dir", "output_file", "output_dir", "design_arg", "design_file",
           "refuse_same_file", "name_list", "add_orientation_option"]

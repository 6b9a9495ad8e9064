"""The ``spmkin`` command line: every subcommand, and nothing else, lives in this package.

The domain packages (:mod:`spmkin.stream`, :mod:`spmkin.studies`, :mod:`spmkin.sweep`,
:mod:`spmkin.calibration`) hold no command-line code; each module here registers its commands
with ``add_commands(sub, design_help)`` (see :mod:`spmkin.cli.main`).

Examples
--------
>>> from spmkin.cli import build_parser
>>> build_parser().parse_args(["ik", "-"]).command
'ik'
"""

from .main import build_parser, main

__all__ = ["build_parser", "main"]

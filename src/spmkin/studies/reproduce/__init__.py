"""``spmkin reproduce``: every study of the paper on one design, with figures, raw data and a
report that sets the paper's claims beside what this run measured, each with a 95 % interval
and a three-tier verdict (:mod:`spmkin.studies.stats`), and spmkin's own results in their own
section.

The paper's section 5 is an experiment on the real device; here every study is a simulation
of the reconstructed design (the report says so where it matters).

The package keeps apart what the report checks, what it says and what it runs:

- :mod:`.claims`: the claims, as data (statement, section, quantity, comparison, designs)
  and their verdicts;
- :mod:`.prose`: the report's words, constants and small functions of a section's numbers;
- :mod:`.sections`: one function per section, running its study and recording its numbers;
- :mod:`.run`: the order of the sections, the verdict table, the report's files;
- :mod:`.measures`: the statistics of a run the sections table; :mod:`.files`: the figures'
  and data files (shared with ``spmkin study``); :mod:`.options`: the sizes of a run.
"""

from .claims import CLAIMS, Claim, claim
from .files import (
    save_figure,
    write_accuracy,
    write_csv,
    write_maps,
    write_trajectory,
    write_workspace,
)
from .measures import departure_sample, error_intervals, placement_rows, trajectory_summary
from .options import DEG, THRESHOLD, ReproduceOptions
from .prose import VERDICT_TEXT, accuracy_table
from .run import reproduce
from .sections import accuracy_claims

__all__ = [
    "CLAIMS", "DEG", "THRESHOLD", "VERDICT_TEXT", "Claim", "ReproduceOptions",
    "accuracy_claims", "accuracy_table", "claim", "departure_sample", "error_intervals",
    "placement_rows", "reproduce", "save_figure", "trajectory_summary", "write_accuracy",
    "write_csv", "write_maps", "write_trajectory", "write_workspace",
]

"""Design-space sweeps: which SPM designs keep singularities out of a task workspace, with the
best dexterity and orientation accuracy, evaluated on Dask (local cores or a cluster)."""

from .grid import DesignPoint, design_grid, parse_values
from .metrics import SweepSpec, evaluate_design, task_orientations

__all__ = ["DesignPoint", "SweepSpec", "design_grid", "evaluate_design", "parse_values",
           "task_orientations"]

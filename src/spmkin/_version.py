"""The version of spmkin (one place; pyproject reads the same number)."""

__version__ = "0.1.0"

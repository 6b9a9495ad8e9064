"""``python -m spmkin.cli``: the same as ``python -m spmkin`` and ``spmkin``."""

import sys

from .main import main

sys.exit(main())

"""``python -m spmkin``: the same as the ``spmkin`` command."""

import sys

from .cli import main

sys.exit(main())

"""``python -m milp_topo``: the same command line as ``milp-topo``."""

import sys

from .cli.main import main

sys.exit(main())

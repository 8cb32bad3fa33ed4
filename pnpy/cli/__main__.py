"""`python -m pnpy.cli ...`: the `pnpy` command."""

import sys

from pnpy.cli import main

sys.exit(main())

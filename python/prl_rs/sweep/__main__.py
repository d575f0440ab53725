"""``python -m prl_rs.sweep``."""

import sys

from prl_rs.sweep.cli import main

sys.exit(main())

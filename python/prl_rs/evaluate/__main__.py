"""``python -m prl_rs.evaluate`` (see prl_rs.evaluate.cli)."""

import sys

from prl_rs.evaluate.cli import main

sys.exit(main())

"""A run's log.csv as the resumption tests compare it (imported by the test modules)."""

import csv

from prl_rs.train.runlog import TIMING_COLUMNS


def read_log(run_dir):
    """log.csv rows without the timing columns, which no two runs share."""
    with open(run_dir / "log.csv", newline="") as f:
        return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in csv.DictReader(f)]

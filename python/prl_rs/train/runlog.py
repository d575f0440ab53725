"""Per-window training log: CSV rows and the same scalars as TensorBoard events."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

COLUMNS = [
    "phase", "round", "episode", "episodes", "success_rate", "collision_rate", "timeout_rate",
    "mean_return", "mean_reward", "nav_time", "loss", "epsilon", "wall_time", "rollout_s",
    "learn_s",
]
SCALARS = COLUMNS[4:12]
# Timings differ between otherwise identical runs.
TIMING_COLUMNS = ("wall_time", "rollout_s", "learn_s")


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return str(value)


class RunLog:
    """``log.csv`` in the run dir; on resume the rows after the checkpoint are dropped.
    ``extra_columns`` follow ``COLUMNS`` (and go to TensorBoard too): a setting's own
    scalars, so that every other run's log reads as before."""

    def __init__(self, run_dir: Path, keep_rows: int | None, tensorboard: bool = True,
                 extra_columns: tuple[str, ...] = ()):
        self.columns = COLUMNS + list(extra_columns)
        self.scalars = SCALARS + list(extra_columns)
        self.path = run_dir / "log.csv"
        rows: list[list[str]] = []
        if keep_rows is not None and self.path.exists():
            with open(self.path, newline="") as f:
                rows = list(csv.reader(f))[1 : 1 + keep_rows]
        with open(self.path, "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(self.columns)
            writer.writerows(rows)
        self.rows = len(rows)
        self.writer = None
        if tensorboard:
            from torch.utils.tensorboard import SummaryWriter

            # purge_step drops events a previous, interrupted session wrote past the checkpoint.
            last = int(rows[-1][2]) + 1 if rows else None
            self.writer = SummaryWriter(str(run_dir / "tb"), purge_step=last)

    def write(self, row: dict[str, Any]) -> None:
        with open(self.path, "a", newline="") as f:
            csv.writer(f).writerow([_fmt(row.get(c, float("nan"))) for c in self.columns])
        self.rows += 1
        if self.writer is not None:
            for key in self.scalars:
                value = row.get(key)
                if isinstance(value, float) and not math.isnan(value):
                    self.writer.add_scalar(f"{row['phase']}/{key}", value, int(row["episode"]))

    def flush(self) -> None:
        if self.writer is not None:
            self.writer.flush()

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()

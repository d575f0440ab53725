"""rich progress display with live success/collision/timeout rates and epsilon."""

from __future__ import annotations

import sys

from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

FIELDS = "succ {task.fields[success]:.2f}  coll {task.fields[collision]:.2f}  " \
    "tout {task.fields[timeout]:.2f}  eps {task.fields[epsilon]:.3f}  loss {task.fields[loss]}"


class Display:
    """Disabled (tests, non-interactive runs with train.progress = false): no bars,
    and log lines go to stderr as plain text, so that a sweep trial's log keeps them."""

    def __init__(self, enabled: bool):
        self.progress = None
        if enabled:
            self.progress = Progress(
                TextColumn("[bold]{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn(FIELDS),
                TimeElapsedColumn(),
                TimeRemainingColumn(),
                refresh_per_second=4,
            )
        self.tasks: dict[str, int] = {}

    def __enter__(self):
        if self.progress is not None:
            self.progress.start()
        return self

    def __exit__(self, *exc):
        if self.progress is not None:
            self.progress.stop()

    def task(self, name: str, total: int, completed: int = 0) -> None:
        if self.progress is not None and name not in self.tasks:
            self.tasks[name] = self.progress.add_task(
                name, total=total, completed=completed, success=0.0, collision=0.0,
                timeout=0.0, epsilon=0.0, loss="-",
            )

    def update(self, name: str, advance: int, stats: dict | None = None, epsilon: float = 0.0,
               loss: float | None = None) -> None:
        if self.progress is None:
            return
        fields = {"epsilon": epsilon}
        if stats:
            fields.update(success=stats["success_rate"], collision=stats["collision_rate"],
                          timeout=stats["timeout_rate"])
        if loss is not None:
            fields["loss"] = f"{loss:.4f}"
        self.progress.update(self.tasks[name], advance=advance, **fields)

    def log(self, text: str) -> None:
        if self.progress is not None:
            self.progress.console.log(text)
        else:
            print(text, file=sys.stderr, flush=True)

"""Progress of a sweep: a rich bar of finished trials (done / running /
pending / failed) and one line per running trial with its current step,
read from the trial's manifest and training log. Without a live display
(``--no-progress``, or output that is not a terminal) one line per event."""

from __future__ import annotations

import csv
import time
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from prl_rs.sweep.trial import Job, read_manifest


def _train_detail(run_dir: Path) -> str:
    """The last training-log row, e.g. 'rl episode 320' (best effort)."""
    path = run_dir / "log.csv"
    try:
        with path.open(newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError:
        return ""
    if not rows:
        return ""
    last = rows[-1]
    return f"{last.get('phase', '')} episode {last.get('episode', '?')}".strip()


def _stage(job: Job, since: float) -> str:
    m = read_manifest(Path(job.run_dir))
    if not m or m.get("updated", 0) < since or m.get("status") != "running":
        return "waiting for a slot"
    stage = m.get("stage") or "starting"
    if stage == "train":
        detail = _train_detail(Path(job.run_dir))
        return f"train ({detail})" if detail else "train"
    return stage


class Display:
    def __init__(self, total: int, done: int, console: Console, live: bool):
        self.console, self.live = console, live and console.is_terminal
        self.counts = {"done": done, "running": 0, "pending": total - done, "failed": 0}
        self.total = total
        self.since = time.time()
        self.tasks: dict[str, tuple[Job, int | None]] = {}
        self.held: set[str] = set()
        self.progress = Progress(TextColumn("{task.description}"), BarColumn(),
                                 MofNCompleteColumn(), TimeElapsedColumn(),
                                 console=console, disable=not self.live)
        self.overall = self.progress.add_task(self._summary(), total=total, completed=done)
        self._last_tick = 0.0

    def _summary(self) -> str:
        c = self.counts
        return (f"trials: [green]{c['done']} done[/] · {c['running']} running · "
                f"{c['pending']} pending · [red]{c['failed']} failed[/]")

    def __enter__(self):
        self.progress.start()
        return self

    def __exit__(self, *exc):
        self.progress.stop()
        return False

    def _say(self, text: str) -> None:
        console = self.progress.console if self.live else self.console
        console.print(text, highlight=False, soft_wrap=True)

    def start(self, job: Job) -> None:
        self.counts["pending"] -= 1
        self.counts["running"] += 1
        task = self.progress.add_task(f"  {job.trial.id}: waiting for a slot", total=None)
        self.tasks[job.trial.id] = (job, task)
        self.progress.update(self.overall, description=self._summary())
        if not self.live:
            self._say(f"start {job.trial.id} ({job.threads} threads)")

    def hold(self, job: Job, source_id: str) -> None:
        """Say once that a trial waits for its warm start's source (else an idle slot
        goes unexplained)."""
        if job.trial.id not in self.held:
            self.held.add(job.trial.id)
            self._say(f"hold {job.trial.id}: it warm-starts from {source_id}, "
                      "which has not finished training")

    def result(self, job: Job, m: dict) -> None:
        _, task = self.tasks.pop(job.trial.id)
        self.progress.remove_task(task)
        self.counts["running"] -= 1
        status = m.get("status")
        if status == "done":
            self.counts["done"] += 1
            train = m.get("train", {}).get("seconds", 0.0)
            evals = sum(e.get("seconds", 0.0) for e in m.get("evals", {}).values())
            self._say(f"[green]done[/] {job.trial.id} (train {train:.0f} s, "
                      f"evaluation {evals:.0f} s)")
        else:
            self.counts["failed"] += 1
            self._say(f"[red]{status}[/] {job.trial.id}: {m.get('error')}")
        self.progress.update(self.overall, completed=self.counts["done"],
                             description=self._summary())

    def tick(self) -> None:
        now = time.time()
        if not self.live or now - self._last_tick < 2.0:
            return
        self._last_tick = now
        for tid, (job, task) in self.tasks.items():
            self.progress.update(task, description=f"  {tid}: {_stage(job, self.since)}")

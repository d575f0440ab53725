"""torch's intra-op thread count for repeated work, chosen by timing it.

Scoring the lookahead candidates and the TD-target passes run torch ops large
enough for two threads to pay on an idle machine (about 1.8x per batched
decision), but OpenMP's threads spin-wait for each other at every op: on a
busy machine one of them loses its core and each op waits for it, so two
threads run several times slower than one (docs/benchmarks.md). Which is
faster depends on the load, which changes while a run trains.

``ThreadChooser`` runs each call at its current best count and now and then
probes the other for a few calls. It compares the probe with the calls just
before it, per unit of work (rows scored), so that both see the same load and
about the same batch size. A probe that is clearly faster switches; one that
is not doubles the wait before the next probe (up to ``max_interval`` calls),
so a setting that keeps losing costs a few calls in a thousand. A call at
the best count that costs ``SLOWDOWN`` times the recent ones (the load rose)
starts a probe after a window of calls at the new level, so a busy spell
after a long idle one costs a few slow calls; a load that falls is followed
within ``max_interval`` calls (the slower count then is at most 2x slower).

The thread count only sets the speed: the trainer's results do not depend on
it (tests/python/test_threads.py checks whole runs bit for bit at 1 and 2
threads and with counts switched at every call), so neither does anything
chosen here.
"""

from __future__ import annotations

import statistics
import time
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager

import torch

WINDOW = 5  # the latest calls at the best count, the probe's reference
PROBE_CALLS = 3  # a probe's calls at the other count; the first warms its threads, uncounted
SWITCH_BELOW = 0.85  # a probe must be this much cheaper than the current best to win
# A call this many times the recent median at the best count: the load rose, so
# the other count is probed at once instead of after up to max_interval calls
# (two threads that lose a core run 10-30x slower; one call in 2048 is too late).
SLOWDOWN = 3.0
# Decisions of fewer envs are too little work to time or to split between threads.
DECISION_MIN_ENVS = 8


@contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """torch's intra-op threads set to n inside the block."""
    before = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)


class ThreadChooser:
    """``adaptive=False``: always ``max_threads`` (train.adaptive_threads = false)."""

    def __init__(self, max_threads: int, min_units: int = 1, first_interval: int = 16,
                 max_interval: int = 2048, adaptive: bool = True):
        self.options = (int(max_threads), 1) if adaptive and max_threads > 1 else (
            int(max_threads),)
        self.best = self.options[0]
        self.min_units = min_units
        self.first_interval = first_interval
        self.max_interval = max_interval
        self.interval = first_interval
        self.countdown = first_interval
        self.recent: deque[float] = deque(maxlen=WINDOW)  # cost per unit at `best`
        self.probe: list[float] | None = None  # costs of the running probe
        self.calls = {n: 0 for n in self.options}  # calls run at each count (for logs)

    @property
    def other(self) -> int:
        return next((n for n in self.options if n != self.best), self.best)

    def _threads_for(self, units: int) -> tuple[int, bool]:
        """The count for this call and whether its time is measured."""
        if len(self.options) == 1 or units < self.min_units:
            return self.best, False
        if self.probe is None and self.countdown <= 0 and len(self.recent) == WINDOW:
            self.probe = []
        return (self.other, True) if self.probe is not None else (self.best, True)

    def _record(self, threads: int, cost: float) -> None:
        if self.probe is None:
            if len(self.recent) == WINDOW and cost > SLOWDOWN * statistics.median(self.recent):
                # Measure the new level at `best` (a full window), then probe.
                self.recent.clear()
                self.countdown = 0
            self.recent.append(cost)
            self.countdown -= 1
            return
        self.probe.append(cost)
        if len(self.probe) < PROBE_CALLS:
            return
        probed = statistics.median(self.probe[1:])
        if probed < SWITCH_BELOW * statistics.median(self.recent):
            self.best = threads  # the count left behind was just measured worse: no rush
            self.recent.clear()
        else:
            self.interval = min(2 * self.interval, self.max_interval)
        self.countdown = self.interval
        self.probe = None

    @contextmanager
    def timed(self, units: int) -> Iterator[int]:
        """Run the block at the chosen thread count; ``units``: its amount of work."""
        threads, measured = self._threads_for(units)
        t0 = time.perf_counter()
        try:
            with torch_threads(threads):
                yield threads
        finally:
            self.calls[threads] += 1
            if measured:
                self._record(threads, (time.perf_counter() - t0) / units)

    def summary(self) -> str:
        """Calls run at each thread count, most threads first (e.g. '4210 / 37')."""
        return " / ".join(str(self.calls[n]) for n in self.options)


def decision_chooser(max_threads: int, adaptive: bool = True) -> ThreadChooser:
    """The chooser of an agent's candidate scoring (``ValueAgent.threads``; units =
    active envs), the same in training and in the evaluator."""
    return ThreadChooser(max_threads, min_units=DECISION_MIN_ENVS, adaptive=adaptive)

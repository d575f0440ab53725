"""Fault injection for the crash tests: ``PRL_RS_KILL_AT=point:n`` makes the
n-th arrival at ``point`` SIGKILL the process (exactly what an out-of-memory
killer or a pulled plug does), so a test can kill a real training subprocess
between two checkpoints, deterministically. Unset (always, outside the
tests), ``reached`` is one dict lookup."""

from __future__ import annotations

import os
import signal

ENV_VAR = "PRL_RS_KILL_AT"
POINTS = ("demo_round", "il_epoch_step", "il_epoch", "rl_rollout", "rl_step", "rl_round")


def _parse(text: str | None) -> tuple[str, int] | None:
    if not text:
        return None
    point, _, count = text.partition(":")
    if point not in POINTS or not count.isdigit() or int(count) < 1:
        raise ValueError(f"{ENV_VAR}={text!r}: expected POINT:N with POINT in {POINTS}, N >= 1")
    return point, int(count)


_TARGET = _parse(os.environ.get(ENV_VAR))
_counts: dict[str, int] = {}


def reached(point: str) -> None:
    if _TARGET is None or _TARGET[0] != point:
        return
    _counts[point] = _counts.get(point, 0) + 1
    if _counts[point] == _TARGET[1]:
        os.kill(os.getpid(), signal.SIGKILL)

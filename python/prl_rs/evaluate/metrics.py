"""Test metrics over episode records (pure numpy, no simulator needed).

An episode record is a mapping with at least ``seed``, ``event`` (1 success,
2 collision, 3 timeout; docs/interfaces.md), ``time`` (s) and ``steps``; the
optional fields ``discounted_return``, ``path_length``, ``min_separation``,
``danger_steps`` and ``danger_dmin_sum`` feed the other metrics. The runner
(``prl_rs.evaluate.runner``) produces such records from the batched simulator.

Definitions follow CrowdNav's test phase (crowdnav-conventions.md):
* rates over all cases, with 95% Wilson score intervals;
* navigation time: mean (and std) over successful episodes only;
* discounted return: mean over all episodes of Σ γ^(t·Δt·v_pref)·r_t;
* danger frequency: running steps with dmin < discomfort_dist over all steps;
* mean dmin in danger: average dmin over those danger steps.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

RUNNING, SUCCESS, COLLISION, TIMEOUT = 0, 1, 2, 3
EVENT_NAMES = {RUNNING: "running", SUCCESS: "success", COLLISION: "collision", TIMEOUT: "timeout"}

# Two-sided 95% normal quantile (scipy.stats.norm.ppf(0.975)).
Z95 = 1.959963984540054

# Scalar metrics that are aggregated across runs (mean ± std), in table order.
SCALAR_METRICS = (
    "success_rate",
    "collision_rate",
    "timeout_rate",
    "nav_time_mean",
    "discounted_return_mean",
    "danger_frequency",
    "danger_mean_dmin",
    "path_length_mean",
    "min_separation_mean",
)


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion successes/n.

    Unlike the normal approximation it stays inside [0, 1] and is not
    degenerate at 0/n or n/n, which matters for collision rates near zero.
    """
    if isinstance(successes, bool) or isinstance(n, bool):
        raise TypeError("successes and n must be integers, not bool")
    successes, n = int(successes), int(n)
    if n <= 0:
        raise ValueError(f"n must be positive, got {n}")
    if not 0 <= successes <= n:
        raise ValueError(f"successes must lie in [0, n={n}], got {successes}")
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / denom
    # Clamp rounding noise so that 0/n gives exactly 0 and n/n exactly 1.
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return lo, hi


def _field(records: Sequence[Mapping[str, Any]], name: str, default: float = math.nan):
    return np.array([float(r.get(name, default)) for r in records], dtype=np.float64)


def _mean(x: np.ndarray) -> float:
    return float(np.mean(x)) if x.size else math.nan


def _std(x: np.ndarray) -> float:
    # Population std over episodes, as CrowdNav's np.std; nan when empty.
    return float(np.std(x)) if x.size else math.nan


def episode_metrics(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Metrics of one evaluation (one policy, one list of cases)."""
    if len(records) == 0:
        raise ValueError("records is empty: no episodes to evaluate")
    events = np.array([int(r["event"]) for r in records], dtype=np.int64)
    bad = sorted(set(events.tolist()) - {SUCCESS, COLLISION, TIMEOUT})
    if bad:
        raise ValueError(
            f"event must be 1 (success), 2 (collision) or 3 (timeout) in every finished "
            f"episode record; got {bad}"
        )
    seeds = [int(r["seed"]) for r in records]
    n = len(records)
    counts = {name: int(np.sum(events == ev)) for ev, name in EVENT_NAMES.items() if ev}
    out: dict[str, Any] = {"num_cases": n}
    for name, count in counts.items():
        out[f"{name}_count"] = count
        out[f"{name}_rate"] = count / n
        out[f"{name}_ci95"] = list(wilson_interval(count, n))

    times = _field(records, "time")
    success_times = times[events == SUCCESS]
    out["nav_time_mean"] = _mean(success_times)
    out["nav_time_std"] = _std(success_times)

    ret = _field(records, "discounted_return")
    out["discounted_return_mean"] = _mean(ret[np.isfinite(ret)])

    steps = _field(records, "steps")
    danger = _field(records, "danger_steps", 0.0)
    danger_sum = _field(records, "danger_dmin_sum", 0.0)
    total_steps = float(np.sum(steps))
    total_danger = float(np.sum(danger))
    out["total_steps"] = int(total_steps)
    out["danger_steps"] = int(total_danger)
    out["danger_frequency"] = total_danger / total_steps if total_steps > 0 else math.nan
    out["danger_mean_dmin"] = (
        float(np.sum(danger_sum)) / total_danger if total_danger > 0 else math.nan
    )

    path = _field(records, "path_length")
    out["path_length_mean"] = _mean(path)
    out["path_length_success_mean"] = _mean(path[events == SUCCESS])
    sep = _field(records, "min_separation")
    finite_sep = sep[np.isfinite(sep)]
    out["min_separation_mean"] = _mean(finite_sep)
    out["min_separation_min"] = float(np.min(finite_sep)) if finite_sep.size else math.nan

    out["success_seeds"] = [s for s, e in zip(seeds, events, strict=True) if e == SUCCESS]
    out["collision_seeds"] = [s for s, e in zip(seeds, events, strict=True) if e == COLLISION]
    out["timeout_seeds"] = [s for s, e in zip(seeds, events, strict=True) if e == TIMEOUT]
    return out


def aggregate_runs(per_run: Iterable[Mapping[str, Any]]) -> dict[str, dict[str, float]]:
    """Mean and spread (sample std, ddof=1; 0 for a single run) of each scalar
    metric across runs, e.g. three training seeds of one method. NaNs (a run
    without successes has no navigation time) are left out of that metric."""
    runs = list(per_run)
    if not runs:
        raise ValueError("per_run is empty: nothing to aggregate")
    agg: dict[str, dict[str, float]] = {}
    for key in SCALAR_METRICS:
        vals = np.array([float(r.get(key, math.nan)) for r in runs], dtype=np.float64)
        vals = vals[np.isfinite(vals)]
        agg[key] = {
            "mean": float(np.mean(vals)) if vals.size else math.nan,
            "std": float(np.std(vals, ddof=1)) if vals.size > 1 else 0.0 if vals.size else math.nan,
            "n": int(vals.size),
        }
    return agg

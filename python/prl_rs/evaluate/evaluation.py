"""Evaluate one or more policies on one case list and gather the result dict
that report.py prints and writes."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from prl_rs.evaluate.metrics import aggregate_runs, episode_metrics
from prl_rs.evaluate.runner import run_cases


def evaluate_policy(
    policy,
    config: Mapping[str, Any],
    seeds: Sequence[int],
    *,
    name: str,
    source: str,
    gamma: float,
    chunk: int | None = None,
    num_threads: int = 0,
    trace_seeds: Sequence[int] = (),
    env_factory=None,
) -> tuple[dict[str, Any], dict]:
    kwargs = {} if env_factory is None else {"env_factory": env_factory}
    records, traces = run_cases(
        policy,
        config,
        seeds,
        gamma=gamma,
        chunk=chunk,
        num_threads=num_threads,
        trace_seeds=trace_seeds,
        **kwargs,
    )
    run = {"name": name, "source": source, "metrics": episode_metrics(records), "records": records}
    return run, traces


def gather(
    runs: list[dict[str, Any]],
    *,
    label: str,
    method: str,
    config: Mapping[str, Any],
    seeds: Sequence[int],
    gamma: float,
    extra: Mapping[str, Any] | None = None,
):
    """The result dict: per-run metrics, the across-run aggregate, the setting."""
    names = [r["name"] for r in runs]
    if len(set(names)) != len(names):
        # Two run dirs with the same base name: keep them apart in tables/CSV.
        for i, r in enumerate(runs):
            r["name"] = f"{r['name']}#{i}"
    seeds = list(seeds)
    contiguous = seeds == list(range(seeds[0], seeds[0] + len(seeds)))
    return {
        "label": label,
        "method": method,
        "env_config": dict(config),
        "gamma": gamma,
        "seeds": {"first": seeds[0], "count": len(seeds)} if contiguous else {"list": seeds},
        **(extra or {}),
        "runs": runs,
        "aggregate": aggregate_runs(r["metrics"] for r in runs),
    }


def run_name(run_dir: Path) -> str:
    return Path(run_dir).resolve().name

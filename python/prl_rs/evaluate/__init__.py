"""Evaluation of navigation policies: test metrics, baselines, batched test
runs, tables, the paper comparison and episode rendering.

``python -m prl_rs.evaluate --help`` for the command line; docs/evaluation.md
for how each table and figure is reproduced.
"""

from prl_rs.evaluate.metrics import aggregate_runs, episode_metrics, wilson_interval
from prl_rs.evaluate.runner import case_seeds, run_cases

__all__ = ["aggregate_runs", "case_seeds", "episode_metrics", "run_cases", "wilson_interval"]

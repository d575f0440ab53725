"""Evaluation output: rich table, metrics.json, metrics.csv, episodes.csv."""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

from prl_rs.evaluate.metrics import SCALAR_METRICS

METRIC_LABELS = {
    "success_rate": "Success rate",
    "collision_rate": "Collision rate",
    "timeout_rate": "Timeout rate",
    "nav_time_mean": "Navigation time (s)",
    "discounted_return_mean": "Discounted return",
    "danger_frequency": "Danger frequency",
    "danger_mean_dmin": "Mean dmin in danger (m)",
    "path_length_mean": "Path length (m)",
    "min_separation_mean": "Min separation (m)",
}
EPISODE_COLUMNS = (
    "run",
    "seed",
    "event",
    "time",
    "steps",
    "discounted_return",
    "path_length",
    "min_separation",
    "danger_steps",
    "danger_dmin_sum",
)


def _fmt(x: Any, digits: int = 3) -> str:
    if x is None:
        return "-"
    x = float(x)
    return "-" if math.isnan(x) else f"{x:.{digits}f}"


def _cell(m: Mapping[str, Any], key: str) -> str:
    if key in ("success_rate", "collision_rate", "timeout_rate"):
        name = key.removesuffix("_rate")
        lo, hi = m[f"{name}_ci95"]
        return f"{_fmt(m[key])} [{_fmt(lo)}, {_fmt(hi)}]"
    if key == "nav_time_mean":
        return f"{_fmt(m[key], 2)} ± {_fmt(m['nav_time_std'], 2)}"
    return _fmt(m[key])


def _failed(seeds: Sequence[int], limit: int = 12) -> str:
    if not seeds:
        return "none"
    shown = ", ".join(str(s) for s in seeds[:limit])
    return shown + (f", ... ({len(seeds)} in all)" if len(seeds) > limit else "")


def metrics_table(result: Mapping[str, Any]) -> Table:
    """One column per run (rates with 95% Wilson intervals), plus mean ± std
    across runs when there are several."""
    runs = result["runs"]
    table = Table(title=f"{result['label']}: {runs[0]['metrics']['num_cases']} test cases")
    table.add_column("Metric", style="bold")
    for run in runs:
        table.add_column(run["name"], justify="right")
    multi = len(runs) > 1
    if multi:
        table.add_column(f"mean ± std ({len(runs)} runs)", justify="right", style="cyan")
    for key in SCALAR_METRICS:
        row = [METRIC_LABELS[key]] + [_cell(r["metrics"], key) for r in runs]
        if multi:
            a = result["aggregate"][key]
            row.append(f"{_fmt(a['mean'])} ± {_fmt(a['std'])}")
        table.add_row(*row)
    return table


def print_result(result: Mapping[str, Any], console: Console | None = None) -> None:
    console = console or Console()
    console.print(metrics_table(result))
    for run in result["runs"]:
        m = run["metrics"]
        prefix = f"[{run['name']}] " if len(result["runs"]) > 1 else ""
        console.print(f"{prefix}collision seeds: {_failed(m['collision_seeds'])}")
        console.print(f"{prefix}timeout seeds: {_failed(m['timeout_seeds'])}")


def _json_safe(x: Any) -> Any:
    # JSON has no NaN/inf: write null (a run without successes has no nav time).
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, Mapping):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_json_safe(v) for v in x]
    return x


def write_outputs(result: Mapping[str, Any], out_dir: Path) -> list[Path]:
    """metrics.json (everything), metrics.csv (one row per run, plus mean/std
    rows), episodes.csv (one row per episode)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    records = {run["name"]: run.pop("records", None) for run in result["runs"]}
    paths = [out_dir / "metrics.json", out_dir / "metrics.csv", out_dir / "episodes.csv"]
    try:
        # Atomic: a sweep or a reader never sees half a metrics.json.
        tmp = paths[0].with_suffix(".json.tmp")
        tmp.write_text(json.dumps(_json_safe(result), indent=2) + "\n")
        os.replace(tmp, paths[0])
        scalar_cols = [
            "num_cases",
            *SCALAR_METRICS,
            "nav_time_std",
            "success_count",
            "collision_count",
            "timeout_count",
        ]
        with paths[1].open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["run", *scalar_cols])
            for run in result["runs"]:
                w.writerow([run["name"], *(run["metrics"][c] for c in scalar_cols)])
            if len(result["runs"]) > 1:
                for stat in ("mean", "std"):
                    agg = result["aggregate"]
                    w.writerow([stat, "", *(agg[k][stat] for k in SCALAR_METRICS), "", "", "", ""])
        with paths[2].open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(EPISODE_COLUMNS)
            for name, recs in records.items():
                for r in recs or []:
                    w.writerow([name, *(r.get(c, "") for c in EPISODE_COLUMNS[1:])])
    finally:
        for run in result["runs"]:
            run["records"] = records[run["name"]]
    return paths

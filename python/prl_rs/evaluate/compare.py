"""The paper's Table 1 (Method, Success rate, Collision rate, Navigation time)
with our numbers beside the paper's reported ones."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

from prl_rs.evaluate import identity as ident
from prl_rs.evaluate.metrics import aggregate_runs

# Reported in the P-RL paper, Table 1 (500 random tests, partial observability).
# Reference values from the paper, not results of this project.
PAPER_TABLE1 = {
    "CADRL": (0.10, 0.00, 15.80),
    "LSTM-RL": (0.71, 0.06, 13.01),
    "SARL": (0.79, 0.16, 12.45),
    "P-RL": (0.90, 0.05, 12.21),
}
COLUMNS = (
    ("success_rate", "Success rate"),
    ("collision_rate", "Collision rate"),
    ("nav_time_mean", "Navigation time"),
)


def find_metrics(path: Path) -> Path:
    """metrics.json of an eval output dir, or of a run dir's eval/ subdir."""
    path = Path(path)
    for cand in (path, path / "metrics.json", path / "eval" / "metrics.json"):
        if cand.is_file():
            return cand
    raise FileNotFoundError(
        f"{path}: no metrics.json here or in {path / 'eval'}; evaluate it first "
        f"(python -m prl_rs.evaluate --run {path})"
    )


# Written to metrics.json (False) by ``evaluate --no-memory``; absent otherwise.
MEMORY_KEY = "memory"
# Written to metrics.json by ``evaluate --predictor`` (the lookahead predictor used at
# test time) when it is not the one the run was trained with; absent otherwise.
LOOKAHEAD_KEY = "test_predictor"


def eval_label(label: str, result: dict[str, Any]) -> str:
    """A row label with the test-time ablations of the evaluation itself."""
    if result.get(LOOKAHEAD_KEY):
        name = result[LOOKAHEAD_KEY]
        label = f"{label} [lookahead {ident.PREDICTOR_LABELS.get(name, name)}]"
    return f"{label} [no memory]" if result.get(MEMORY_KEY) is False else label


def load_results(paths: Sequence[Path]) -> dict[str, list[dict[str, Any]]]:
    """Per-run metrics grouped into rows that may be averaged, in first-seen order.

    A row holds runs whose recorded identity (``prl_rs.evaluate.identity``)
    differs in the training seed alone and that were evaluated on the same
    cases under the same env settings. Unlike runs get rows of their own,
    labelled by what sets them apart; a metrics.json written before identities
    were recorded is never pooled with another.
    """
    groups: dict[tuple, dict[str, Any]] = {}
    for p in paths:
        f = find_metrics(p)
        result = json.loads(f.read_text())
        if "runs" not in result:
            raise ValueError(f"{f}: not a prl_rs.evaluate metrics.json (no 'runs')")
        identity = ident.identity_of(result)
        setting = (json.dumps(result.get("env_config"), sort_keys=True),
                   json.dumps(result.get("seeds"), sort_keys=True), result.get(MEMORY_KEY, True),
                   result.get(LOOKAHEAD_KEY))
        if identity is None:
            method = result.get("method") or result.get("label") or Path(p).name
            key: tuple = ("legacy", str(f))
            row_label = f"{method} [{Path(p).name}]"
            paper_ok = False
        else:
            key = (ident.pool_key(identity), setting)
            row_label = eval_label(ident.label(identity), result)
            paper_ok = (not ident.uses_hidden_state(identity) and identity["observability"] == "partial"
                        and result.get(LOOKAHEAD_KEY) != "oracle")
        seeds = identity["train_seed"] if identity else None
        seeds = seeds if isinstance(seeds, list) else [seeds] * len(result["runs"])
        group = groups.setdefault(key, {"label": row_label, "method": result.get("method"),
                                        "paper_ok": paper_ok, "runs": [], "train_seeds": [],
                                        "sources": []})
        for run, seed in zip(result["runs"], seeds, strict=True):
            if identity is not None and seed in group["train_seeds"]:
                raise ValueError(f"{f}: training seed {seed} of {row_label} appears twice "
                                 f"(also in {group['sources'][group['train_seeds'].index(seed)]})")
            group["runs"].append(run["metrics"])
            group["train_seeds"].append(seed)
            group["sources"].append(str(f))
    _disambiguate(list(groups.values()))
    return {g["label"]: g for g in groups.values()}


def _disambiguate(groups: list[dict[str, Any]]) -> None:
    """Rows with the same label (same agent, other eval settings) get their dir name."""
    seen: dict[str, int] = {}
    for g in groups:
        seen[g["label"]] = seen.get(g["label"], 0) + 1
    for g in groups:
        if seen[g["label"]] > 1:
            g["label"] = f"{g['label']} [{Path(g['sources'][0]).parent.name}]"


def _num(x: Any) -> float:
    return math.nan if x is None else float(x)


def comparison_rows(groups: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    rows = []
    for name, group in groups.items():
        runs = group["runs"]
        clean = [{k: _num(m.get(k)) for k, _ in COLUMNS} for m in runs]
        agg = aggregate_runs(clean)
        rows.append(
            {
                "method": name,
                "runs": len(runs),
                "train_seeds": group["train_seeds"],
                "ours": {k: agg[k] for k, _ in COLUMNS},
                "paper": PAPER_TABLE1.get(group["method"]) if group["paper_ok"] else None,
            }
        )
    return rows


def _ours(a: dict[str, float], key: str, runs: int) -> str:
    digits = 2
    if math.isnan(a["mean"]):
        return "-"
    s = f"{a['mean']:.{digits}f}"
    return s + (f" ± {a['std']:.{digits}f}" if runs > 1 else "")


def _paper(row: dict[str, Any], i: int) -> str:
    return "-" if row["paper"] is None else f"{row['paper'][i]:.2f}"


def table_cells(rows: list[dict[str, Any]]) -> tuple[list[str], list[list[str]]]:
    header = ["Method"]
    for _, label in COLUMNS:
        header += [f"{label} (ours)", f"{label} (paper)"]
    body = []
    for row in rows:
        name = row["method"] + (f", {row['runs']} seeds" if row["runs"] > 1 else "")
        cells = [name]
        for i, (key, _) in enumerate(COLUMNS):
            cells += [_ours(row["ours"][key], key, row["runs"]), _paper(row, i)]
        body.append(cells)
    return header, body


def to_markdown(rows: list[dict[str, Any]]) -> str:
    header, body = table_cells(rows)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in body]
    note = (
        "\n(paper) = figures reported in the P-RL paper's Table 1, for reference only; "
        "(ours) = this project's evaluation, mean ± std across training seeds where several; "
        "rows average only runs that differ in their training seed; (oracle) marks agents "
        "that used hidden human state.\n"
    )
    return "\n".join(lines) + "\n" + note


def print_comparison(rows: list[dict[str, Any]], console: Console | None = None) -> None:
    """Table 1's four columns; each cell is ours, then the paper's figure dimmed."""
    _, body = table_cells(rows)
    table = Table(
        title="Table 1: ours (paper's reported figure)",
        caption="paper figures are reference values from the P-RL paper, not our results",
    )
    table.add_column("Method", justify="left")
    for _, label in COLUMNS:
        table.add_column(label, justify="right")
    for r in body:
        cells = [r[0]]
        for i in range(len(COLUMNS)):
            ours, paper = r[1 + 2 * i], r[2 + 2 * i]
            cells.append(ours if paper == "-" else f"{ours} [dim]({paper})[/dim]")
        table.add_row(*cells)
    (console or Console()).print(table)

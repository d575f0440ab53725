"""The sweep's Table 1: per eval set, one row per grid point (seeds pooled)
and one per training seed; written as summary.md, summary.csv, summary.json.

Rows are grouped by the grid point the sweep gave each trial (policy,
predictor, observability, overrides), never by what a metrics.json says; a
metrics.json that names its setting (``policy``, ``predictor``,
``observability``, ``train_seed``, ``method``, ``il_source``) must agree
with the grid point, and the seeds of one row must share ``scenario`` and
``num_humans`` (trained and tested), or the summary refuses to pool them.
Differing ``git_commit`` values are reported, not refused: a long sweep
resumed after an update is still one sweep.
"""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path
from typing import Any

from rich import box
from rich.console import Console
from rich.table import Table

from prl_rs.evaluate.config import METHOD_NAMES
from prl_rs.evaluate.metrics import aggregate_runs, wilson_interval
from prl_rs.sweep.trial import read_manifest

SPEC = "sweep.json"
RATES = ("success_rate", "collision_rate", "timeout_rate", "nav_time_mean")
# metrics.json key -> what the grid point says it must be.
CHECKED = ("method", "policy", "predictor", "observability", "train_seed", "il_source")
SHARED = ("scenario", "num_humans")  # must agree across the seeds of one row
CSV_COLUMNS = (
    "eval_set", "row", "method", "policy", "predictor", "observability", "overrides", "seed",
    "seeds", "episodes", "success_rate", "success_std", "collision_rate", "collision_std",
    "timeout_rate", "timeout_std", "nav_time", "nav_time_std", "success_ci95_low",
    "success_ci95_high", "trial",
)


def read_spec(sweep_dir: Path) -> dict[str, Any]:
    path = Path(sweep_dir) / SPEC
    if not path.is_file():
        raise FileNotFoundError(f"{sweep_dir} is not a sweep dir (no {SPEC}); "
                                "run python -m prl_rs.sweep run SWEEP.toml --out DIR first")
    return json.loads(path.read_text())


def _expected(point: dict[str, Any]) -> dict[str, Any]:
    return {"method": METHOD_NAMES.get(point["policy"], point["policy"]),
            "policy": point["policy"], "predictor": point["predictor"],
            "observability": point["observability"], "train_seed": point["seed"],
            "il_source": point.get("il_source")}


def _check(path: Path, result: dict[str, Any], point: dict[str, Any]) -> None:
    expected = _expected(point)
    found = {k: result[k] for k in CHECKED if k in result}
    env_obs = result.get("env_config", {}).get("observability")
    if env_obs is not None:
        found.setdefault("observability", env_obs)
    for key, value in found.items():
        if expected[key] is not None and value != expected[key]:
            raise ValueError(f"{path}: {key} = {value!r}, but the sweep trained this trial "
                             f"with {key} = {expected[key]!r}; refusing to pool it (was the "
                             "run dir overwritten?)")


def _shared(result: dict[str, Any]) -> dict[str, Any]:
    """Training setting (top-level keys, where recorded) and test setting (env_config)."""
    env = result.get("env_config", {})
    return {**{f"trained {k}": result.get(k) for k in SHARED},
            **{f"tested {k}": env.get(k) for k in SHARED}}


def _seed_row(sweep_dir: Path, tid: str, point: dict, set_name: str, g: dict) -> dict | None:
    """One trial's metrics on one eval set (None until that evaluation is done),
    checked against its grid point and the other seeds of its row."""
    m = read_manifest(sweep_dir / "trials" / tid)
    if not (m and m.get("evals", {}).get(set_name, {}).get("done")):
        return None
    path = sweep_dir / "trials" / tid / f"eval-{set_name}" / "metrics.json"
    result = json.loads(path.read_text())
    _check(path, result, point)
    shared = _shared(result)
    if g["_shared"] is None:
        g["_shared"] = shared
    elif shared != g["_shared"]:
        raise ValueError(f"{path}: {shared} differs from the other seeds of this row "
                         f"({g['_shared']}); refusing to pool them")
    if result.get("git_commit"):
        g["git_commits"].add(result["git_commit"])
    metrics = result["runs"][0]["metrics"]
    keep = (*RATES, "num_cases", "success_count", "collision_count", "timeout_count",
            "success_ci95", "nav_time_std")
    return {"seed": point["seed"], "trial": tid, **{k: metrics.get(k) for k in keep}}


def _pool(g: dict[str, Any]) -> dict[str, Any]:
    """Mean ± std over seeds, and the success rate of all their episodes together."""
    per_seed = sorted(g.pop("per_seed"), key=lambda r: r["seed"])
    g.pop("_shared")
    g.update(git_commits=sorted(g["git_commits"]), seeds_done=len(per_seed), per_seed=per_seed)
    if per_seed:
        clean = [{k: math.nan if r[k] is None else r[k] for k in RATES} for r in per_seed]
        agg = aggregate_runs(clean)
        g["mean"] = {k: {"mean": agg[k]["mean"], "std": agg[k]["std"]} for k in RATES}
        count = sum(r["success_count"] for r in per_seed)
        n = sum(r["num_cases"] for r in per_seed)
        g["pooled_success"] = {"count": count, "episodes": n, "rate": count / n,
                               "ci95": list(wilson_interval(count, n))}
    return g


def build(sweep_dir: Path) -> dict[str, Any]:
    """Everything the tables show, from sweep.json and the trials' eval outputs."""
    sweep_dir = Path(sweep_dir)
    spec = read_spec(sweep_dir)
    status = {"done": 0, "failed": 0, "interrupted": 0, "running": 0, "pending": 0}
    for tid in spec["trials"]:
        s = (read_manifest(sweep_dir / "trials" / tid) or {}).get("status", "pending")
        status[s if s in status else "pending"] += 1
    sets = {}
    for set_name, flags in spec["eval"].items():
        groups: dict[tuple, dict[str, Any]] = {}  # grid point without the seed -> row
        for tid, point in spec["trials"].items():
            key = (point["policy"], point["predictor"], point["observability"], point["label"])
            g = groups.setdefault(key, {
                "method": METHOD_NAMES.get(point["policy"], point["policy"]),
                "policy": point["policy"], "predictor": point["predictor"],
                "observability": point["observability"], "overrides": point["label"],
                "seeds_planned": 0, "per_seed": [], "_shared": None, "git_commits": set(),
            })
            g["seeds_planned"] += 1
            row = _seed_row(sweep_dir, tid, point, set_name, g)
            if row is not None:
                g["per_seed"].append(row)
        sets[set_name] = {"flags": flags, "rows": [_pool(g) for g in groups.values()]}
    return {"name": spec["name"], "config": spec["config"], "trials": status,
            "eval_sets": sets}


# ---- output --------------------------------------------------------------------

def _f(x: Any, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return f"{x:.{digits}f}"


def _pm(a: dict[str, float], n: int, digits: int = 3) -> str:
    if a["mean"] is None or math.isnan(a["mean"]):
        return "-"
    return _f(a["mean"], digits) + (f" ± {_f(a['std'], digits)}" if n > 1 else "")


def _ci(lo_hi: list[float], rate: float | None = None) -> str:
    head = "" if rate is None else f"{rate:.3f} "
    return f"{head}[{lo_hi[0]:.3f}, {lo_hi[1]:.3f}]"


def _row_cells(g: dict[str, Any]) -> list[str]:
    n = g["seeds_done"]
    head = [g["method"], g["predictor"], g["observability"], g["overrides"] or "-",
            f"{n}/{g['seeds_planned']}"]
    if not n:
        return head + ["-"] * 5
    m = g["mean"]
    p = g["pooled_success"]
    return [*head, _pm(m["success_rate"], n), _pm(m["collision_rate"], n),
            _pm(m["timeout_rate"], n), _pm(m["nav_time_mean"], n, 2),
            _ci(p["ci95"], p["rate"]) + f" (n={p['episodes']})"]


def _seed_cells(g: dict[str, Any], r: dict[str, Any]) -> list[str]:
    return [g["method"], g["predictor"], g["observability"], g["overrides"] or "-",
            str(r["seed"]), _f(r["success_rate"]), _f(r["collision_rate"]),
            _f(r["timeout_rate"]), _f(r["nav_time_mean"], 2),
            _ci(r["success_ci95"]) + f" (n={r['num_cases']})"]


ROW_HEADER = ["method", "predictor", "observability", "overrides", "seeds", "success",
              "collision", "timeout", "navigation time (s)", "success, pooled [Wilson 95%]"]
SEED_HEADER = ["method", "predictor", "observability", "overrides", "seed", "success",
               "collision", "timeout", "navigation time (s)", "success [Wilson 95%]"]


def _md_table(header: list[str], rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header),
            *("| " + " | ".join(r) + " |" for r in rows)]


def to_markdown(s: dict[str, Any]) -> str:
    t = s["trials"]
    lines = [f"# Sweep {s['name']}", "",
             f"Trainer config `{s['config']}`. Trials: {t['done']} done, "
             f"{t['running']} running, {t['failed'] + t['interrupted']} failed or interrupted, "
             f"{t['pending']} pending. Rates are mean ± std (sample std) over training seeds; "
             "the pooled interval counts the episodes of all seeds.", ""]
    for name, es in s["eval_sets"].items():
        cmd = " ".join(["python -m prl_rs.evaluate --run RUN", *es["flags"]])
        lines += [f"## {name}", "", f"Each trial evaluated with `{cmd}`.", ""]
        lines += _md_table(ROW_HEADER, [_row_cells(g) for g in es["rows"]])
        lines += ["", "Per training seed:", ""]
        lines += _md_table(SEED_HEADER, [_seed_cells(g, r) for g in es["rows"]
                                         for r in g["per_seed"]])
        commits = sorted({c for g in es["rows"] for c in g["git_commits"]})
        if len(commits) > 1:
            lines += ["", f"Note: these evaluations come from {len(commits)} commits: "
                      + ", ".join(commits)]
        lines.append("")
    return "\n".join(lines)


def _csv_cell(x: Any) -> Any:
    return "" if x is None or (isinstance(x, float) and math.isnan(x)) else x


def _csv_rows(s: dict[str, Any]):
    for name, es in s["eval_sets"].items():
        for g in es["rows"]:
            head = [g["method"], g["policy"], g["predictor"], g["observability"],
                    g["overrides"]]
            if g["seeds_done"]:
                m, p = g["mean"], g["pooled_success"]
                yield [name, "mean", *head, "", g["seeds_done"], p["episodes"],
                       *(x for k in RATES for x in (m[k]["mean"], m[k]["std"])),
                       *p["ci95"], ""]
            for r in g["per_seed"]:
                yield [name, "seed", *head, r["seed"], 1, r["num_cases"],
                       *(x for k in RATES for x in (r[k], "")), *r["success_ci95"], r["trial"]]


def _json_safe(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_json_safe(v) for v in x]
    return x


def _atomic_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write(s: dict[str, Any], sweep_dir: Path) -> list[Path]:
    sweep_dir = Path(sweep_dir)
    paths = [sweep_dir / "summary.md", sweep_dir / "summary.csv", sweep_dir / "summary.json"]
    _atomic_text(paths[0], to_markdown(s))
    tmp = sweep_dir / ".summary.csv.tmp"
    with tmp.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(CSV_COLUMNS)
        w.writerows([_csv_cell(x) for x in row] for row in _csv_rows(s))
    os.replace(tmp, paths[1])
    _atomic_text(paths[2], json.dumps(_json_safe(s), indent=2) + "\n")
    return paths


def print_summary(s: dict[str, Any], console: Console | None = None) -> None:
    """The seed-pooled rows of each eval set (the files have the per-seed rows too)."""
    console = console or Console()
    if not console.is_terminal:  # a log file: no need to squeeze into 80 columns
        console = Console(file=console.file, width=max(console.width, 150))
    header = ["method", "predictor", "obs.", "overrides", "seeds", "success", "collision",
              "timeout", "nav time (s)", "success pooled [95%]"]
    for name, es in s["eval_sets"].items():
        rows = [_row_cells(g) for g in es["rows"]]
        rows = [[*r[:-1], r[-1].split(" (n=")[0]] for r in rows]
        keep = [i for i in range(len(header))
                if i != 3 or any(r[3] != "-" for r in rows)]  # overrides only if any
        flags = " ".join(es["flags"]) or "default test cases"
        table = Table(title=f"{name} ({flags}): mean ± std over training seeds",
                      box=box.SIMPLE_HEAD)
        for i in keep:
            table.add_column(header[i], justify="left" if i < 4 else "right")
        for r in rows:
            table.add_row(*(r[i] for i in keep))
        console.print(table)

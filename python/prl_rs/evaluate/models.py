"""Shipped trained models: ``python -m prl_rs.evaluate --model NAME`` and ``--list-models``.

Each model is a run directory inside the package (``prl_rs/models/<name>/``)
cut to what evaluation needs: ``model.pt``, ``config.toml`` (the run's
resolved config), ``run_info.json`` (the commit that trained it) and
``shipped_metrics.json`` (its 500-case test figures when it was shipped,
written by ``ship``, with the sweep and trial it came from). Models are seed 0
of their sweep row (the Table 1 sweep's, Belief-RL's best row of the ``belief``
sweep, and the rows at CrowdNav's replay ratio: docs/evaluation.md), not a
picked best seed.
"""

from __future__ import annotations

import json
import shutil
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from prl_rs.evaluate import identity as ident

SHIPPED_FILES = ("model.pt", "config.toml", "run_info.json")
METRICS_FILE = "shipped_metrics.json"


def models_root() -> Path:
    return Path(str(resources.files("prl_rs") / "models"))


def list_models() -> dict[str, Path]:
    """Shipped model name -> its directory, sorted by name."""
    root = models_root()
    if not root.is_dir():
        return {}
    return {d.name: d for d in sorted(root.iterdir()) if (d / "model.pt").is_file()}


def model_dir(name: str) -> Path:
    models = list_models()
    if name not in models:
        known = ", ".join(models) or "none are installed"
        raise ValueError(f"--model {name!r}: no such shipped model (shipped: {known}; "
                         "python -m prl_rs.evaluate --list-models)")
    return models[name]


def updates_per_episode(path: Path) -> int | None:
    """The replay ratio a shipped model was trained at (labels do not name it)."""
    cfg = tomllib.loads((Path(path) / "config.toml").read_text())
    return cfg.get("rl", {}).get("updates_per_episode")


def shipped_metrics(path: Path) -> dict[str, Any]:
    f = Path(path) / METRICS_FILE
    return json.loads(f.read_text()) if f.is_file() else {}


def ship(run_dir: Path, name: str, metrics: Path | None = None, root: Path | None = None) -> Path:
    """Copy a finished run into the package as model ``name``, with the test-set
    figures of ``metrics`` (an eval dir; default the run's eval/, e.g. a sweep
    trial's eval-test/)."""
    from prl_rs.evaluate.compare import find_metrics

    run_dir = Path(run_dir)
    result = json.loads(find_metrics(Path(metrics) if metrics else run_dir).read_text())
    metrics = result["runs"][0]["metrics"]
    if metrics.get("num_cases") != 500:
        raise ValueError(f"{run_dir}: ship a run evaluated on the 500 test cases, got "
                         f"{metrics.get('num_cases')}")
    out = Path(root or models_root()) / name
    out.mkdir(parents=True, exist_ok=True)
    for f in SHIPPED_FILES:
        shutil.copy2(run_dir / f, out / f)
    keys = ("success_rate", "collision_rate", "timeout_rate", "nav_time_mean", "num_cases",
            "success_ci95")
    summary = {k: metrics.get(k) for k in keys}
    identity = {k: result.get(k) for k in ("method", "policy", "predictor", "observability",
                                           "il_source", "train_seed", "git_commit", "label")}
    # The label from the run's own config: an evaluation made before a variant's tag
    # existed would ship a label that hides the variant.
    run_cfg = tomllib.loads((run_dir / "config.toml").read_text())
    identity["label"] = ident.label(ident.run_identity(run_dir, run_cfg, result.get("policy")))
    # A sweep trial's id repeats across sweeps (belief and belief_ratio share one), so the
    # sweep dir is recorded too: tests replay the model against that trial's evaluation.
    in_sweep = run_dir.parent.name == "trials"
    (out / METRICS_FILE).write_text(json.dumps({
        "identity": identity, "test": summary, "source": run_dir.name,
        "sweep": run_dir.parent.parent.name if in_sweep else None}, indent=2) + "\n")
    return out

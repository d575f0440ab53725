"""``python -m prl_rs.sweep export SWEEP_DIR DEST``: what a sweep's results are, without
its checkpoints, for committing or sharing.

Copies the sweep's own files (sweep.toml, sweep.json) and, for every finished
trial, its config.toml, run_info.json, log.csv, trial.json, model.pt (the
trained network, 0.4-0.6 MB; ``models=False`` leaves it out) and
predictor.json (where it learned a predictor) and each eval set's
metrics.json / metrics.csv / episodes.csv, then writes the summary (summary.md,
.csv, .json) of what was exported: the sweep dir's own summary also counts the
finished evaluations of trials still running, which the export leaves out.
Checkpoints, TensorBoard events and subprocess logs stay behind (a P-RL
checkpoint holds the replay memory, about 60 MB). With model.pt an exported
trial is a run dir: ``python -m prl_rs.evaluate --run TRIAL`` re-evaluates it
(the Table 1 sweep's first exports had no models, and the machine that held
them was replaced).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

SWEEP_FILES = ("sweep.toml", "sweep.json")
# predictor.json: a learned predictor's fit and its held-out error beside the others'
TRIAL_FILES = ("config.toml", "run_info.json", "log.csv", "trial.json", "predictor.json")
MODEL_FILE = "model.pt"
EVAL_FILES = ("metrics.json", "metrics.csv", "episodes.csv")


def finished(trial_dir: Path) -> bool:
    manifest = trial_dir / "trial.json"
    if not manifest.is_file():
        return False
    return json.loads(manifest.read_text()).get("status") == "done"


def export(sweep_dir: Path, dest: Path, models: bool = True) -> list[str]:
    """Copy the light files (and the models); returns the ids of the finished trials exported."""
    sweep_dir, dest = Path(sweep_dir), Path(dest)
    if not (sweep_dir / "sweep.json").is_file():
        raise ValueError(f"{sweep_dir} is not a sweep dir (no sweep.json)")
    dest.mkdir(parents=True, exist_ok=True)
    for name in SWEEP_FILES:
        if (sweep_dir / name).is_file():
            shutil.copy2(sweep_dir / name, dest / name)
    done = []
    for trial in sorted((sweep_dir / "trials").iterdir()):
        if not finished(trial):
            continue
        out = dest / "trials" / trial.name
        out.mkdir(parents=True, exist_ok=True)
        for name in TRIAL_FILES + ((MODEL_FILE,) if models else ()):
            if (trial / name).is_file():
                shutil.copy2(trial / name, out / name)
        for ev in sorted(d for d in trial.glob("eval-*") if d.is_dir()):  # not eval-<set>.log
            (out / ev.name).mkdir(exist_ok=True)
            for name in EVAL_FILES:
                if (ev / name).is_file():
                    shutil.copy2(ev / name, out / ev.name / name)
        done.append(trial.name)
    from prl_rs.sweep import summary  # late: summary imports the evaluator's metrics

    summary.write(summary.build(dest), dest)
    return done

"""Where a training run's wall time went, from its log.csv.

    python benchmarks/summarize_run.py runs/prl-paper-seed0

Sums the wall-time increments of the rows of each phase (il = demonstrations,
il_train = imitation epochs, rl = rounds, val = validations) and, where the
log has them, the rollout_s / learn_s split. Prints JSON.
"""

from __future__ import annotations

import csv
import json
import sys
from collections import defaultdict
from pathlib import Path


def summarize(run_dir: Path) -> dict:
    with open(run_dir / "log.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    phases: dict[str, dict[str, float]] = defaultdict(lambda: defaultdict(float))
    prev = 0.0
    for r in rows:
        wall = float(r["wall_time"])
        p = phases[r["phase"]]
        p["wall_s"] += wall - prev
        p["rows"] += 1
        for key in ("rollout_s", "learn_s"):
            if r.get(key):
                p[key] += float(r[key])
        prev = wall
    out = {"total_wall_s": prev, "phases": {k: dict(v) for k, v in phases.items()}}
    last_rl = [r for r in rows if r["phase"] == "rl"]
    if last_rl:
        out["rl_episodes"] = int(last_rl[-1]["episode"])
    return out


if __name__ == "__main__":
    print(json.dumps(summarize(Path(sys.argv[1])), indent=2))

"""How far each module of a trained network moved from its initialization.

A module whose weights are still where the seed put them took no part in what
the network learned, whatever the architecture says it is for (P-RL's frame
attention after the paper's schedule moved 0.1% of its norm, its encoder
24%: docs/RESULTS.md). The initialization is rebuilt from the run's training
seed, as the trainer builds it (``torch.manual_seed(train.seed)`` right before
``make_network``; tested), so the figures are exact while the network code is
that of the run's commit.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import torch

from prl_rs.policies.networks import make_network


def initial_network(policy: str, network_cfg: dict[str, Any], seed: int,
                    env_config: dict[str, Any] | None = None) -> torch.nn.Module:
    """The network the trainer starts from for this policy, config table, seed and env
    config (torch's global random state is left as it was)."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(int(seed))
        return make_network(policy, network_cfg, env_config)


def module_drift(run_dir: str | Path) -> list[dict[str, Any]]:
    """Per top-level module of RUN/model.pt, in definition order: parameter count,
    the initial weights' norm, the norm of (trained - initial) and their ratio."""
    run_dir = Path(run_dir)
    model, config = run_dir / "model.pt", run_dir / "config.toml"
    for path in (model, config):
        if not path.is_file():
            raise FileNotFoundError(f"{path} not found: --weight-drift needs a training run dir")
    with config.open("rb") as f:
        seed = tomllib.load(f).get("train", {}).get("seed")
    if not isinstance(seed, int):
        raise ValueError(f"{config} has no integer [train] seed to rebuild the initialization")
    payload = torch.load(model, map_location="cpu", weights_only=False)
    init = initial_network(payload["policy"], payload["network"], seed,
                           payload.get("env")).state_dict()
    trained = payload["state_dict"]
    if trained.keys() != init.keys() or any(trained[k].shape != w.shape for k, w in init.items()):
        raise ValueError(f"{model}: its parameters are not those this code builds for "
                         f"{payload['policy']!r} (the network code changed since the run)")
    rows: dict[str, dict[str, float]] = {}
    for key, w0 in init.items():
        row = rows.setdefault(key.split(".")[0], {"params": 0, "init": 0.0, "change": 0.0})
        row["params"] += w0.numel()
        row["init"] += float(w0.double().pow(2).sum())
        row["change"] += float((trained[key].double() - w0.double()).pow(2).sum())
    return [{"module": name, "params": int(r["params"]), "init_norm": math.sqrt(r["init"]),
             "change_norm": math.sqrt(r["change"]),
             "relative": math.sqrt(r["change"] / r["init"]) if r["init"] else math.nan}
            for name, r in rows.items()]

"""Load a trained agent from a run directory (or its model.pt)."""

from __future__ import annotations

from pathlib import Path

import torch

from prl_rs.policies.agent import ValueAgent
from prl_rs.policies.networks import make_network

MODEL_FORMAT = 1


def load_agent(run_dir: str | Path, predictor: str | None = None) -> ValueAgent:
    """A greedy ``ValueAgent`` from ``run_dir/model.pt`` (``run_dir`` may also be the file).

    The agent's API (stable): ``reset(num_envs)``, ``reset_envs(indices)``,
    ``act(env, obs) -> np.ndarray[int64] (N,)`` with ``obs`` a dict
    ``{"robot": (N, 9), "humans": (N, H, D)}`` (or a tuple, or None to read the
    env), ``last_attention`` ((N, k) frame weights for P-RL, else None),
    ``env_config`` (the simulator config used in training: build the test
    envs with the same observability, kinematics and time step), ``policy``.
    ``predictor`` overrides the lookahead predictor the run was trained with
    (``"learned"`` only for a run that holds a learned predictor).
    """
    path = Path(run_dir)
    if path.is_dir():
        path = path / "model.pt"
    if not path.exists():
        raise FileNotFoundError(f"{path} not found (has the training run finished?)")
    payload = torch.load(path, map_location="cpu", weights_only=False)
    if not isinstance(payload, dict) or payload.get("format") != MODEL_FORMAT:
        raise ValueError(f"{path} is not a prl_rs model file (format {MODEL_FORMAT})")
    network = make_network(payload["policy"], payload["network"], payload["env"])
    network.load_state_dict(payload["state_dict"])
    network.eval()
    predictor = predictor or payload["predictor"]
    track = payload.get("track_predictor")
    if predictor == "learned" and track is None:
        raise ValueError(f"{path} holds no learned predictor (it was trained with "
                         f"rl.predictor = {payload['predictor']!r})")
    from prl_rs.predict.model import from_payload

    return ValueAgent(network, payload["env"], payload["gamma"], predictor, payload["policy"],
                      from_payload(track, f"{path}: track_predictor") if track else None,
                      payload.get("value_states", "observed"))

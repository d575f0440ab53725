"""The learned track predictor: each human's next position from its observed track.

Input per human: its observed positions over the last ``history`` frames,
oldest first, expressed relative to its newest position (metres, divided by
the time step), and its observed radius. Nothing else: no velocity (the full
observation's velocity columns are not read), goal, preferred speed or
orientation, and nothing of the other humans or the robot. Output: the next
displacement, as constant velocity's finite difference ``p_t - p_{t-1}`` plus
a learned correction (an MLP whose last layer starts at zero, so an untrained
predictor is exactly constant velocity).

``predict_next`` works in float64 on the caller's arrays: the correction is
computed in float32 and added to ``p_t + (p_t - p_{t-1})``, the constant
velocity extrapolation of the simulator (``2p - p_prev``) bit for bit.

A predictor file (``predictor.pt``; also stored inside a run's checkpoint and
``model.pt``) is ``payload(model)``: its settings, weights and, where they were
measured, its errors on held-out episodes.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from prl_rs.policies.common import mlp

PREDICTOR_FORMAT = 1


class TrackPredictor(nn.Module):
    """MLP [(history - 1) * 2 offsets / dt, radius] -> correction rate (m/s) of the next step."""

    def __init__(self, history: int = 4, hidden_dims: Sequence[int] = (64, 64),
                 time_step: float = 0.25):
        super().__init__()
        if int(history) < 2:
            raise ValueError(f"history must be >= 2 (a track needs two frames), got {history}")
        if not float(time_step) > 0.0:
            raise ValueError(f"time_step must be > 0, got {time_step}")
        self.history = int(history)
        self.hidden_dims = [int(d) for d in hidden_dims]
        self.time_step = float(time_step)
        self.net = mlp(2 * (self.history - 1) + 1, [*self.hidden_dims, 2])
        last = self.net[-1]
        nn.init.zeros_(last.weight)
        nn.init.zeros_(last.bias)

    def settings(self) -> dict[str, Any]:
        return {"history": self.history, "hidden_dims": list(self.hidden_dims),
                "time_step": self.time_step}

    def forward(self, offsets: torch.Tensor, radius: torch.Tensor) -> torch.Tensor:
        """offsets (..., history-1, 2) = p_{t-j} - p_t in metres (oldest first), radius (...)
        -> correction rate (..., 2) in m/s (the correction in metres is rate * time_step)."""
        x = torch.cat([offsets.flatten(-2) / self.time_step, radius[..., None]], dim=-1)
        return self.net(x)

    @torch.no_grad()
    def correction(self, track: np.ndarray, radius: np.ndarray) -> np.ndarray:
        """Learned part (..., 2) float64 of the next displacement of tracks (..., history, 2)."""
        track = np.asarray(track, dtype=np.float64)
        offsets = track[..., :-1, :] - track[..., -1:, :]
        rate = self(torch.as_tensor(offsets, dtype=torch.float32),
                    torch.as_tensor(np.asarray(radius), dtype=torch.float32))
        return rate.numpy().astype(np.float64) * self.time_step

    def predict_next(self, track: np.ndarray, radius: np.ndarray) -> np.ndarray:
        """Next positions (..., 2) float64 from tracks (..., history, 2), oldest first."""
        track = np.asarray(track, dtype=np.float64)
        p, prev = track[..., -1, :], track[..., -2, :]
        return (p + (p - prev)) + self.correction(track, radius)


def constant_velocity_next(track: np.ndarray) -> np.ndarray:
    """The simulator's constant-velocity prediction 2p - p_prev (as p + (p - p_prev))."""
    p, prev = track[..., -1, :], track[..., -2, :]
    return p + (p - prev)


def static_next(track: np.ndarray) -> np.ndarray:
    return np.array(track[..., -1, :], dtype=np.float64)


def build(settings: dict[str, Any], seed: int) -> TrackPredictor:
    """A fresh predictor, initialised from ``seed`` without touching torch's global stream."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(int(seed))
        return TrackPredictor(**settings)


def payload(model: TrackPredictor, errors: dict[str, Any] | None = None) -> dict[str, Any]:
    return {"format": PREDICTOR_FORMAT, "kind": "track_predictor",
            "settings": model.settings(), "state_dict": model.state_dict(),
            "errors": errors or {}}


def from_payload(data: Any, where: str = "predictor") -> TrackPredictor:
    if (not isinstance(data, dict) or data.get("format") != PREDICTOR_FORMAT
            or data.get("kind") != "track_predictor"):
        raise ValueError(f"{where} is not a prl_rs track predictor (format {PREDICTOR_FORMAT})")
    model = TrackPredictor(**data["settings"])
    model.load_state_dict(data["state_dict"])
    model.eval()
    return model


def load(path: str | Path) -> tuple[TrackPredictor, dict[str, Any]]:
    """A predictor file (or a directory holding ``predictor.pt``) -> (model, its payload)."""
    path = Path(path)
    if path.is_dir():
        path = path / "predictor.pt"
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found (train one with python -m prl_rs.predict)")
    data = torch.load(path, map_location="cpu", weights_only=False)
    return from_payload(data, str(path)), data

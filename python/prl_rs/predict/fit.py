"""Fit the track predictor (Adam, MSE on the next position) and measure its error.

Deterministic given the seed: the initialisation comes from a forked torch
stream, the sample order from a numpy PCG64 generator; torch's global stream
and the caller's generators are not touched.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from prl_rs.predict.data import Samples
from prl_rs.predict.model import TrackPredictor, build, constant_velocity_next, static_next


def fit(samples: Samples, settings: dict[str, Any], epochs: int, lr: float, batch_size: int,
        seed: int) -> tuple[TrackPredictor, list[float]]:
    """A predictor fitted to ``samples``; returns it and its mean loss per epoch.

    The loss is the mean squared error of the correction rate (m/s): of the next
    position's error divided by the time step."""
    model = build(settings, seed)
    rng = np.random.default_rng(seed)
    dt = model.time_step
    track = samples.track
    offsets = torch.as_tensor(track[:, :-1] - track[:, -1:], dtype=torch.float32)
    radius = torch.as_tensor(samples.radius, dtype=torch.float32)
    want = (samples.target - constant_velocity_next(track)) / dt
    want = torch.as_tensor(want, dtype=torch.float32)
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    losses = []
    model.train()
    m = len(samples)
    for _ in range(epochs if m else 0):
        perm = torch.as_tensor(rng.permutation(m), dtype=torch.long)
        total = 0.0
        for s in range(0, m, batch_size):
            idx = perm[s : s + batch_size]
            loss = torch.nn.functional.mse_loss(model(offsets[idx], radius[idx]), want[idx])
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
        losses.append(total / m)
    model.eval()
    return model, losses


def summary(err: np.ndarray) -> dict[str, float]:
    """Mean and 95th percentile of position errors (metres)."""
    if err.size == 0:
        return {"mean": float("nan"), "p95": float("nan")}
    return {"mean": float(err.mean()), "p95": float(np.percentile(err, 95))}


def errors(model: TrackPredictor | None, samples: Samples, chunk: int = 65536) -> dict[str, Any]:
    """One-step position errors (metres) of the learned predictor (if given), constant
    velocity and static on ``samples``: {name: {mean, p95}, "samples": M}."""
    out: dict[str, Any] = {}
    if model is not None:
        pred = np.concatenate([model.predict_next(samples.track[s : s + chunk],
                                                  samples.radius[s : s + chunk])
                               for s in range(0, len(samples), chunk)] or [np.zeros((0, 2))])
        out["learned"] = summary(np.linalg.norm(pred - samples.target, axis=-1))
    for name, f in (("constant_velocity", constant_velocity_next), ("static", static_next)):
        out[name] = summary(np.linalg.norm(f(samples.track) - samples.target, axis=-1))
    out["samples"] = len(samples)
    return out


def table(errs: dict[str, Any]) -> str:
    """A markdown table of ``errors``' result."""
    rows = ["| predictor | mean error (m) | 95th percentile (m) |", "|---|---|---|"]
    for name in ("learned", "constant_velocity", "static"):
        if name in errs:
            e = errs[name]
            rows.append(f"| {name} | {e['mean']:.4f} | {e['p95']:.4f} |")
    return "\n".join(rows)

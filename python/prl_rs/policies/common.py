"""Small building blocks shared by the value networks."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn


def mlp(input_dim: int, dims: Sequence[int], last_relu: bool = False) -> nn.Sequential:
    """Linear layers of the given widths with ReLU between them (CrowdNav's ``mlp``)."""
    if not dims:
        raise ValueError("an MLP needs at least one layer")
    layers: list[nn.Module] = []
    prev = input_dim
    for i, width in enumerate(dims):
        layers.append(nn.Linear(prev, int(width)))
        if i < len(dims) - 1 or last_relu:
            # In place: saves a pass over the widest activations; autograd-safe after Linear.
            layers.append(nn.ReLU(inplace=True))
        prev = int(width)
    return nn.Sequential(*layers)


class ValueNetwork(nn.Module):
    """Interface of every value network.

    ``history`` is the number of frames a state holds (1 for the single-frame
    baselines). ``forward(features)`` takes pair features of shape
    (B, history, H, 13) and returns values (B,).
    ``value_candidates(history_feats, candidate_feats)`` scores A candidate next
    frames per env: history_feats (N, history-1, H, 13) are the frames every
    candidate shares, candidate_feats (N, A, H, 13); it returns (N, A). The
    default concatenates and calls ``forward``; P-RL overrides it to reuse the
    shared frames' work.
    """

    history: int = 1

    def value_candidates(self, history_feats: torch.Tensor, cand: torch.Tensor) -> torch.Tensor:
        n, a = cand.shape[:2]
        if self.history == 1:
            return self.forward(cand.reshape(n * a, 1, *cand.shape[2:])).reshape(n, a)
        hist = history_feats[:, None].expand(n, a, *history_feats.shape[1:])
        seq = torch.cat([hist, cand[:, :, None]], dim=2)
        return self.forward(seq.reshape(n * a, *seq.shape[2:])).reshape(n, a)


def last_frame(features: torch.Tensor) -> torch.Tensor:
    """(B, k, H, F) -> (B, H, F): the newest frame (single-frame networks use only it)."""
    if features.dim() != 4:
        shape = tuple(features.shape)
        raise ValueError(f"features must be (batch, frames, humans, 13), got {shape}")
    return features[:, -1]


class MeanContextScore(nn.Module):
    """An MLP on [x_i, mean_j x_j] scoring each element (SARL's attention with the global state).

    The first layer is split into W_x x_i + W_m mean(x): the same function as the
    MLP on the concatenation, but the mean's product is computed once per set.
    Returns scores (..., n) for x of shape (..., n, d).
    """

    def __init__(self, input_dim: int, dims: Sequence[int]):
        super().__init__()
        if not dims or dims[-1] != 1:
            raise ValueError("attention dims must end with 1 (the score)")
        width = int(dims[0])
        self.first = nn.Linear(input_dim, width)
        self.first_mean = nn.Linear(input_dim, width, bias=False)
        rest = list(dims[1:])
        self.rest = mlp(width, rest) if rest else None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = self.first(x) + self.first_mean(x.mean(dim=-2, keepdim=True))
        if self.rest is not None:
            h = self.rest(torch.relu_(h))
        return h.squeeze(-1)

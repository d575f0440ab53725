"""P-RL value network (paper section 4.2).

* Feature module (MLP1): each robot-human pair of a frame goes through a
  per-human MLP; the embeddings are pooled over humans, so eps_t does not
  depend on the order of the humans. ``pooling = "attention"`` (default)
  weights the embeddings by a softmax over an attention MLP of
  [embedding, mean embedding] (as SARL does within a frame); ``"mean"``
  averages them.
* Belief module: an LSTM over the last ``history`` frames (oldest first) gives
  h_t; an attention MLP scores each h_t and b = sum softmax(alpha_t) h_t.
* Decision module (MLP2): [robot features, eps of the newest frame, b] -> value
  (``decision_input = "joint"``, the paper's Q = V(S_t, b_t)), or [robot
  features, b] (``"belief"``, ours: the crowd reaches the value only through
  the LSTM and the frame attention, which "joint" lets the value head bypass:
  after the paper's schedule its LSTM and attention have barely left their
  initialization, docs/RESULTS.md "Does the memory matter?").

Each frame is expressed in its own robot-centric frame (the robot's pose at
that time), so the encoding of a past frame does not depend on the candidate
action. ``value_candidates`` uses that: it encodes the shared history frames
and runs the LSTM over them once per env, then takes one LSTM step per
candidate frame. ``last_attention`` holds the frame weights of the latest
forward pass (batch, history), oldest frame first.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from prl_rs.policies.common import MeanContextScore, ValueNetwork, mlp
from prl_rs.policies.state import PAIR_FEATURES, ROBOT_FEATURES

POOLINGS = ("attention", "mean")
DECISION_INPUTS = ("joint", "belief")


class FrameEncoder(nn.Module):
    """MLP1: pair features (..., H, 13) -> eps (..., D), invariant to human order."""

    def __init__(self, dims: Sequence[int], pooling: str, attention_dims: Sequence[int]):
        super().__init__()
        if pooling not in POOLINGS:
            raise ValueError(f"prl.pooling must be one of {POOLINGS}, got {pooling!r}")
        self.pooling = pooling
        self.embed = mlp(PAIR_FEATURES, dims, last_relu=True)
        self.out_dim = int(dims[-1])
        if pooling == "attention":
            if attention_dims[-1] != 1:
                raise ValueError("prl.pool_attention_dims must end with 1")
            self.score = MeanContextScore(self.out_dim, attention_dims)

    def forward(self, pairs: torch.Tensor) -> torch.Tensor:
        emb = self.embed(pairs)
        if self.pooling == "mean":
            return emb.mean(dim=-2)
        weights = torch.softmax(self.score(emb), dim=-1)
        return (weights[..., None] * emb).sum(dim=-2)


class PRL(ValueNetwork):
    def __init__(
        self,
        history: int = 4,
        encoder_dims: Sequence[int] = (150, 100),
        pooling: str = "attention",
        pool_attention_dims: Sequence[int] = (100, 1),
        lstm_hidden: int = 64,
        attention_dims: Sequence[int] = (64, 1),
        decision_dims: Sequence[int] = (150, 100, 100, 1),
        decision_input: str = "joint",
    ):
        super().__init__()
        if history < 1:
            raise ValueError(f"prl.history must be >= 1, got {history}")
        if decision_input not in DECISION_INPUTS:
            raise ValueError(f"prl.decision_input must be one of {DECISION_INPUTS}, "
                             f"got {decision_input!r}")
        self.joint = decision_input == "joint"
        if attention_dims[-1] != 1 or decision_dims[-1] != 1:
            raise ValueError("prl.attention_dims and prl.decision_dims must end with 1")
        self.history = int(history)
        self.encoder = FrameEncoder(encoder_dims, pooling, pool_attention_dims)
        self.lstm = nn.LSTM(self.encoder.out_dim, lstm_hidden, batch_first=True)
        self.attention = mlp(lstm_hidden, attention_dims)
        newest = self.encoder.out_dim if self.joint else 0
        self.decision = mlp(ROBOT_FEATURES + newest + lstm_hidden, decision_dims)
        self.last_attention: torch.Tensor | None = None

    def _check(self, features: torch.Tensor) -> None:
        if features.dim() != 4 or features.shape[1] != self.history:
            raise ValueError(
                f"P-RL needs features (batch, {self.history}, humans, 13), "
                f"got {tuple(features.shape)}"
            )

    def _decide(self, newest: torch.Tensor, eps_new: torch.Tensor, hs: torch.Tensor,
                scores: torch.Tensor | None = None):
        """Attention over frames hs (..., k, hidden) and the value head."""
        if scores is None:
            scores = self.attention(hs).squeeze(-1)
        weights = torch.softmax(scores, dim=-1)
        belief = (weights[..., None] * hs).sum(dim=-2)
        robot = newest[..., 0, :ROBOT_FEATURES]
        parts = [robot, eps_new, belief] if self.joint else [robot, belief]
        value = self.decision(torch.cat(parts, dim=-1)).squeeze(-1)
        return value, weights

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        self._check(features)
        eps = self.encoder(features)  # (B, k, D)
        hs, _ = self.lstm(eps)
        value, weights = self._decide(features[:, -1], eps[:, -1], hs)
        self.last_attention = weights.detach()
        return value

    def value_candidates(self, history_feats: torch.Tensor, cand: torch.Tensor) -> torch.Tensor:
        n, a = cand.shape[:2]
        k = self.history
        if history_feats.shape[1] != k - 1:
            raise ValueError(f"P-RL needs {k - 1} history frames, got {history_feats.shape[1]}")
        eps_c = self.encoder(cand)  # (N, A, D)
        if k > 1:
            eps_h = self.encoder(history_feats)  # (N, k-1, D)
            hs_h, (h, c) = self.lstm(eps_h)
            h = h.repeat_interleave(a, dim=1)
            c = c.repeat_interleave(a, dim=1)
            hs_c, _ = self.lstm(eps_c.reshape(n * a, 1, -1), (h, c))
            hs_c = hs_c.reshape(n, a, 1, -1)
            hs = torch.cat([hs_h[:, None].expand(n, a, k - 1, hs_h.shape[-1]), hs_c], dim=2)
            # The shared frames are scored once per env, the candidate frame per candidate.
            s_h = self.attention(hs_h).squeeze(-1)[:, None].expand(n, a, k - 1)
            scores = torch.cat([s_h, self.attention(hs_c).squeeze(-1)], dim=-1)
        else:
            hs, _ = self.lstm(eps_c.reshape(n * a, 1, -1))
            hs = hs.reshape(n, a, 1, -1)
            scores = None
        value, weights = self._decide(cand, eps_c, hs, scores)
        self.last_attention = weights.detach()  # (N, A, k)
        return value

"""SARL value network (CrowdNav's ``sarl``, with the global mean state).

mlp1 embeds each pair, mlp2 turns embeddings into features, an attention MLP
scores [embedding, mean embedding] and a softmax over humans weights the
features; the weighted sum and the robot features go through mlp3.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from prl_rs.policies.common import MeanContextScore, ValueNetwork, last_frame, mlp
from prl_rs.policies.state import PAIR_FEATURES, ROBOT_FEATURES


class SARL(ValueNetwork):
    def __init__(
        self,
        mlp1_dims: Sequence[int] = (150, 100),
        mlp2_dims: Sequence[int] = (100, 50),
        attention_dims: Sequence[int] = (100, 100, 1),
        mlp3_dims: Sequence[int] = (150, 100, 100, 1),
    ):
        super().__init__()
        if mlp3_dims[-1] != 1:
            raise ValueError("sarl.mlp3_dims must end with 1 (the value)")
        self.mlp1 = mlp(PAIR_FEATURES, mlp1_dims, last_relu=True)
        self.mlp2 = mlp(mlp1_dims[-1], mlp2_dims)
        self.attention = MeanContextScore(mlp1_dims[-1], attention_dims)
        self.mlp3 = mlp(ROBOT_FEATURES + mlp2_dims[-1], mlp3_dims)
        self.last_weights: torch.Tensor | None = None

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        pairs = last_frame(features)  # (B, H, 13)
        emb = self.mlp1(pairs)
        feat = self.mlp2(emb)
        weights = torch.softmax(self.attention(emb), dim=1)
        self.last_weights = weights.detach()
        crowd = (weights[..., None] * feat).sum(dim=1)
        joint = torch.cat([pairs[:, 0, :ROBOT_FEATURES], crowd], dim=-1)
        return self.mlp3(joint).squeeze(-1)

"""LSTM-RL value network (CrowdNav's ``lstm_rl``).

An LSTM reads the robot-human pairs sorted by distance, farthest first, so
that the nearest human is read last; its final hidden state and the 6 robot
features go through an MLP. The value depends on that order by design.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from prl_rs.policies.common import ValueNetwork, last_frame, mlp
from prl_rs.policies.state import PAIR_FEATURES, ROBOT_FEATURES

DIST_COLUMN = ROBOT_FEATURES + 5  # `d` in the pair features


class LSTMRL(ValueNetwork):
    def __init__(self, lstm_hidden: int = 50, mlp_dims: Sequence[int] = (150, 100, 100, 1)):
        super().__init__()
        if mlp_dims[-1] != 1:
            raise ValueError("lstm_rl.mlp_dims must end with 1 (the value)")
        self.lstm = nn.LSTM(PAIR_FEATURES, lstm_hidden, batch_first=True)
        self.mlp = mlp(ROBOT_FEATURES + lstm_hidden, mlp_dims)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        pairs = last_frame(features)  # (B, H, 13)
        order = torch.argsort(pairs[..., DIST_COLUMN], dim=1, descending=True, stable=True)
        pairs = torch.gather(pairs, 1, order[..., None].expand_as(pairs))
        _, (h_n, _) = self.lstm(pairs)
        joint = torch.cat([pairs[:, 0, :ROBOT_FEATURES], h_n[-1]], dim=-1)
        return self.mlp(joint).squeeze(-1)

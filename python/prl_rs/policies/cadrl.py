"""CADRL value network: one MLP per robot-human pair, minimum over humans.

CrowdNav trains CADRL against a single human; with several humans the
pessimistic minimum over pairs is the usual extension.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from prl_rs.policies.common import ValueNetwork, last_frame, mlp
from prl_rs.policies.state import PAIR_FEATURES


class CADRL(ValueNetwork):
    def __init__(self, mlp_dims: Sequence[int] = (150, 100, 100, 1)):
        super().__init__()
        if mlp_dims[-1] != 1:
            raise ValueError("cadrl.mlp_dims must end with 1 (the value)")
        self.mlp = mlp(PAIR_FEATURES, mlp_dims)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        pairs = last_frame(features)  # (B, H, 13)
        return self.mlp(pairs).squeeze(-1).amin(dim=1)

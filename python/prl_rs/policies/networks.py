"""Build a value network from its policy name and config section."""

from __future__ import annotations

from typing import Any

from prl_rs.policies.belief import BeliefRL
from prl_rs.policies.cadrl import CADRL
from prl_rs.policies.common import ValueNetwork
from prl_rs.policies.lstm_rl import LSTMRL
from prl_rs.policies.prl import PRL
from prl_rs.policies.sarl import SARL

NETWORKS = {"cadrl": CADRL, "lstm_rl": LSTMRL, "sarl": SARL, "prl": PRL, "belief": BeliefRL}
POLICIES = tuple(NETWORKS)


def make_network(policy: str, params: dict[str, Any] | None = None) -> ValueNetwork:
    """``params`` are the keyword arguments of the network class (a config section)."""
    try:
        cls = NETWORKS[policy]
    except KeyError:
        raise ValueError(f"policy must be one of {POLICIES}, got {policy!r}") from None
    params = dict(params or {})
    try:
        return cls(**params)
    except TypeError as exc:
        raise ValueError(f"bad [{policy}] network settings {params}: {exc}") from None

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


def make_network(policy: str, params: dict[str, Any] | None = None,
                 env_config: dict[str, Any] | None = None) -> ValueNetwork:
    """``params`` are the keyword arguments of the network class (a config section);
    ``env_config`` gives what a network takes from the simulator (Belief-RL's tracks in
    their last frame's axes need the time step)."""
    try:
        cls = NETWORKS[policy]
    except KeyError:
        raise ValueError(f"policy must be one of {POLICIES}, got {policy!r}") from None
    params = dict(params or {})
    if policy == "belief" and params.get("track_axes") == "last":
        params["time_step"] = (env_config or {}).get("time_step")
    try:
        return cls(**params)
    except TypeError as exc:
        raise ValueError(f"bad [{policy}] network settings {params}: {exc}") from None

"""Value networks (CADRL, LSTM-RL, SARL, P-RL, Belief-RL), the lookahead agent and its loader."""

from prl_rs.policies.agent import ValueAgent
from prl_rs.policies.loading import load_agent
from prl_rs.policies.networks import POLICIES, make_network
from prl_rs.policies.state import StateTransform, transform

__all__ = ["POLICIES", "StateTransform", "ValueAgent", "load_agent", "make_network", "transform"]

"""Gymnasium environments over the Rust simulator.

* :class:`CrowdNavEnv` (id ``prl_rs/CrowdNav-v0``): one episode.
* :class:`CrowdNavVectorEnv`: N episodes in one Rust batch (gymnasium ``VectorEnv``).
* :func:`resolve_config` / :func:`default_config`: the validated config dict.
"""

from prl_rs.envs.config import EVENT_NAMES, default_config, resolve_config
from prl_rs.envs.crowdnav_env import CrowdNavEnv
from prl_rs.envs.vector_env import CrowdNavVectorEnv

__all__ = ["EVENT_NAMES", "CrowdNavEnv", "CrowdNavVectorEnv", "default_config", "resolve_config"]

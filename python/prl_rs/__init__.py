"""prl_rs: crowd navigation with P-RL on a Rust simulator.

Importing the package registers the gymnasium environment
``prl_rs/CrowdNav-v0`` (see :mod:`prl_rs.envs`). ``from prl_rs import rvo2``
gives a drop-in for the Python-RVO2 bindings.
"""

import gymnasium

from prl_rs import _crowdsim

__version__ = _crowdsim.__version__

# The entry point is a string so that registering costs nothing until make().
if "prl_rs/CrowdNav-v0" not in gymnasium.registry:
    gymnasium.register(
        id="prl_rs/CrowdNav-v0",
        entry_point="prl_rs.envs.crowdnav_env:CrowdNavEnv",
        vector_entry_point="prl_rs.envs.vector_env:CrowdNavVectorEnv",
        disable_env_checker=False,
    )

__all__ = ["__version__"]

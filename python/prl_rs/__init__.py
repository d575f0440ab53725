"""prl_rs: crowd navigation with P-RL on a Rust simulator."""

from prl_rs import _crowdsim

__version__ = _crowdsim.__version__

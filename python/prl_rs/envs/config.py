"""Keyword arguments -> the Rust ``EnvConfig`` (as JSON), and the gymnasium spaces it implies.

Rust owns the defaults and the validation: unknown keys and bad values are
rejected by ``EnvConfig`` with the field name, and the bindings raise
``ValueError``/``TypeError`` naming it. Python only separates the keywords that
belong to the Python wrapper (``action_type``, ``render_mode``) and turns numpy
values into plain JSON.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from prl_rs import _crowdsim

ACTION_TYPES = ("discrete", "continuous")
ROBOT_DIM = 9
EVENT_NAMES = ("running", "success", "collision", "timeout")
EVENT_RUNNING, EVENT_SUCCESS, EVENT_COLLISION, EVENT_TIMEOUT = range(4)


def _plain(value: Any) -> Any:
    """json.dumps ``default`` hook: numpy scalars and arrays become Python values."""
    if isinstance(value, np.generic | np.ndarray):
        return value.tolist()
    if isinstance(value, tuple | set | frozenset):
        return list(value)
    raise TypeError(
        f"config value {value!r} of type {type(value).__name__} is not JSON-serialisable"
    )


def config_to_json(config: dict[str, Any]) -> str:
    """JSON text of a config dict (numpy values allowed); NaN/inf are refused by field name."""
    if not isinstance(config, dict):
        raise TypeError(f"config must be a dict, got {type(config).__name__}")
    parts = []
    for key, value in config.items():
        if not isinstance(key, str):
            raise TypeError(f"config keys must be strings, got {key!r}")
        try:
            parts.append(f"{json.dumps(key)}: {json.dumps(value, default=_plain, allow_nan=False)}")
        except ValueError:
            # JSON has no NaN/inf; say which field instead of failing in the parser.
            raise ValueError(
                f"invalid config field `{key}`: must be finite, got {value!r}"
            ) from None
        except TypeError as e:
            raise TypeError(f"invalid config field `{key}`: {e}") from None
    return "{" + ", ".join(parts) + "}"


def resolve_config(config: dict[str, Any] | None = None) -> dict[str, Any]:
    """The full, validated config: defaults filled in by Rust. Raises ValueError naming a bad field."""
    return json.loads(_crowdsim.normalize_config(config_to_json(config or {})))


def default_config() -> dict[str, Any]:
    """Every config field with its default value (from Rust)."""
    return json.loads(_crowdsim.default_config())


@dataclass(frozen=True)
class EnvSettings:
    """A validated config plus the Python-only choices."""

    config: dict[str, Any]
    action_type: str

    @classmethod
    def from_kwargs(cls, action_type: str = "discrete", **config: Any) -> EnvSettings:
        if action_type not in ACTION_TYPES:
            raise ValueError(f"action_type must be one of {ACTION_TYPES}, got {action_type!r}")
        return cls(resolve_config(config), action_type)

    @property
    def json(self) -> str:
        return json.dumps(self.config)

    @property
    def num_humans(self) -> int:
        return int(self.config["num_humans"])

    @property
    def human_dim(self) -> int:
        return 4 if self.config["observability"] == "partial" else 5

    @property
    def time_step(self) -> float:
        return float(self.config["time_step"])


def observation_space(settings: EnvSettings) -> spaces.Dict:
    """Dict space of one env: robot full state (9,) and observed humans (H, D), float64."""
    return spaces.Dict(
        {
            "robot": spaces.Box(-np.inf, np.inf, shape=(ROBOT_DIM,), dtype=np.float64),
            "humans": spaces.Box(
                -np.inf, np.inf, shape=(settings.num_humans, settings.human_dim), dtype=np.float64
            ),
        }
    )


def action_space(settings: EnvSettings, num_actions: int) -> spaces.Space:
    """Discrete(num_actions) or the continuous Box(2) of the robot's kinematics."""
    if settings.action_type == "discrete":
        return spaces.Discrete(num_actions)
    v_pref = float(settings.config["robot_v_pref"])
    if settings.config["kinematics"] == "holonomic":
        # [vx, vy]; the simulator caps the speed at v_pref.
        low, high = [-v_pref, -v_pref], [v_pref, v_pref]
    else:
        # [v, rotation]
        limit = float(settings.config["rotation_limit"])
        low, high = [0.0, -limit], [v_pref, limit]
    return spaces.Box(np.array(low), np.array(high), dtype=np.float64)

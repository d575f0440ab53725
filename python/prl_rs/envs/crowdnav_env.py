"""``prl_rs/CrowdNav-v0``: one crowd-navigation episode as a gymnasium ``Env``.

A thin wrapper over a Rust ``BatchEnv`` of size 1 (single thread). Observations
are ``{"robot": (9,), "humans": (H, D)}`` float64 (docs/interfaces.md);
``terminated`` is success or collision, ``truncated`` is the timeout.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np

from prl_rs import _crowdsim
from prl_rs.envs.config import (
    EVENT_NAMES,
    EVENT_RUNNING,
    EnvSettings,
    action_space,
    observation_space,
)
from prl_rs.envs.render import render_frame

SEED_HIGH = 2**63  # seeds drawn from np_random lie in [0, 2**63)


class CrowdNavEnv(gymnasium.Env):
    """A robot crossing an ORCA crowd to its goal.

    Keyword arguments are the config fields of docs/interfaces.md (``num_humans``,
    ``scenario``, ``observability``, ``kinematics``, reward constants,
    ``robot_visible``, ``obstacles``, ...) plus ``action_type`` ("discrete":
    Discrete(81), CrowdNav's action set; "continuous": Box(2), ``[vx, vy]``
    holonomic or ``[v, rotation]`` unicycle) and ``render_mode`` ("rgb_array").
    An unknown keyword or a bad value raises ``ValueError`` naming it.

    ``reset(seed=s)`` plays the episode of seed ``s`` (CrowdNav's test case i is
    seed 1000 + i); ``reset()`` draws the seed from ``np_random``.

    ``info``: ``event`` ("running", "success", "collision", "timeout"),
    ``time`` (s elapsed in the episode), ``dmin`` (closest robot-human
    separation over the step, minus radii), ``discomfort`` (dmin below
    ``discomfort_dist``), ``seed``; at the end also ``episode`` (the episode
    record: time, path_length, min_separation, discomfort_steps, steps,
    discounted_return).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self, render_mode: str | None = None, action_type: str = "discrete", **config: Any
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.settings = EnvSettings.from_kwargs(action_type, **config)
        self.render_mode = render_mode
        self._sim = _crowdsim.BatchEnv(self.settings.json, 1, 1)
        self.observation_space = observation_space(self.settings)
        self.action_space = action_space(self.settings, self._sim.num_actions)
        self._discrete = action_type == "discrete"
        self._num_actions = self._sim.num_actions
        self._discomfort_dist = float(self.settings.config["discomfort_dist"])
        # Reused input buffers: one small array per step instead of a new one.
        self._act_index = np.zeros(1, dtype=np.int64)
        self._act_cont = np.zeros((1, 2), dtype=np.float64)
        self._seed: int | None = None
        self._ended = True
        self._obs: dict[str, np.ndarray] | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if options:
            raise ValueError(f"reset() takes no options, got {sorted(options)}")
        if seed is None:
            seed = int(self.np_random.integers(0, SEED_HIGH))
        self._sim.reset([seed])
        self._seed = int(seed)
        self._ended = False
        robot, humans = self._sim.robot_obs(), self._sim.human_obs()
        self._obs = {"robot": robot[0], "humans": humans[0]}
        return self._obs, {"seed": self._seed, "event": EVENT_NAMES[EVENT_RUNNING], "time": 0.0}

    def step(self, action: Any):
        if self._ended:
            raise RuntimeError(
                "step() called on an ended (or never reset) episode; call reset() first"
            )
        if self._discrete:
            self._act_index[0] = _action_index(action, self._num_actions)
            self._sim.step_discrete(self._act_index)
        else:
            self._act_cont[0] = _continuous_action(action)
            self._sim.step_continuous(self._act_cont)
        robot, humans, reward, terminated, truncated, event, dmin = self._sim.step_outputs()
        term, trunc = bool(terminated[0]), bool(truncated[0])
        d = float(dmin[0])
        info = {
            "event": EVENT_NAMES[event[0]],
            "time": float(self._sim.time()[0]),
            "dmin": d,
            "discomfort": d < self._discomfort_dist,
            "seed": self._seed,
        }
        if term or trunc:
            self._ended = True
            records = self._sim.take_finished()
            if len(records["seed"]):
                info["episode"] = {k: v[-1].item() for k, v in records.items()}
        self._obs = {"robot": robot[0], "humans": humans[0]}
        return self._obs, float(reward[0]), term, trunc, info

    def render(self):
        if self.render_mode != "rgb_array" or self._obs is None:
            return None
        return render_frame(self._obs, self.settings.config)

    def close(self):
        self._obs = None


def _action_index(action: Any, num_actions: int) -> int:
    """A discrete action as a Python int, or ValueError/TypeError naming ``action``."""
    if isinstance(action, np.ndarray):
        if action.shape not in ((), (1,)):
            raise ValueError(f"action must be a scalar index, got an array of shape {action.shape}")
        action = action.reshape(())[()]
    if isinstance(action, bool | np.bool_) or not isinstance(action, int | np.integer):
        raise TypeError(
            f"action must be an integer index, got {action!r} ({type(action).__name__})"
        )
    index = int(action)
    if not 0 <= index < num_actions:
        raise ValueError(f"action = {index} is out of range: action indices are 0..{num_actions - 1}")
    return index


def _continuous_action(action: Any) -> np.ndarray:
    """A continuous action as a finite float64 (2,) array, or ValueError/TypeError naming ``action``."""
    arr = np.asarray(action)
    if arr.dtype.kind not in "fiu":
        raise TypeError(f"action must be numeric, got dtype {arr.dtype}")
    if arr.shape != (2,):
        raise ValueError(f"action must have shape (2,), got {arr.shape}")
    arr = arr.astype(np.float64, copy=False)
    if not np.isfinite(arr).all():
        raise ValueError(f"action = {arr.tolist()} is not finite")
    return arr

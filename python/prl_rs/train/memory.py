"""Replay memory of transitions over raw frames, with their features cached.

A frame is one observation flattened: robot (9) then humans (H*D), float32.
An entry holds the state's k frames (oldest first), the next frame (the next
state is ``state[1:] + next``), the reward, the bootstrap discount
(gamma^(dt*v_pref), 0 at a terminal step) and, for imitation entries, a fixed
value target (the discounted return) that replaces the TD target.

The raw frames are what a checkpoint stores (100000 P-RL entries with 5
humans: about 60 MB). With a ``featurize`` function the memory also keeps the
state transform of every entry's k + 1 frames (state and next frame), computed
once when the entry is pushed: the transform of a frame depends on that frame
alone, so a gradient step can gather the features of a batch instead of
recomputing them for the state and again for the next state. The cache is
derived data: it is rebuilt from the frames on load, never saved. So is the
cache of motion targets (``motion``, a function of an entry's newest observed
state frame, its next frame and the frame whose robot-centric axes the state's
newest slot is in: ``train/motion.py``), kept only when one is given. The
target is the humans' motion over the step after the state's last observed
crowd: with ``"afterstate"`` the same step as with ``"observed"`` (the one the
robot's move spans), in the axes of the robot after the move.

``value_states`` (``rl.value_states``; docs/design.md, "Learning on the
lookahead's states") chooses the states an entry yields; the raw frames stored
are the same, only the views (and the feature cache) change:

* ``"observed"`` (CrowdNav): state = the k stored frames, next state = the
  newest k - 1 of them + the next frame.
* ``"lookahead"`` (static predictor): the same windows, but in the newest
  frame of each the robot part is that frame's and the human part the frame
  before's (the humans as last observed when the robot chose the move: the
  static candidate's kind of state).
* ``"afterstate"``: each entry also stores the frame after the next one, and
  its state is the lookahead-kind state one step on (robot after the move,
  humans as last observed before it: the candidate the agent scored), its
  next state that of the following move; with the reward of the move itself
  in the TD target, the value is an afterstate value.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from prl_rs.policies.agent import VALUE_STATES

RAW_KEYS = ("states", "next_frames", "rewards", "discounts", "fixed_values", "is_fixed")
ROBOT_DIM = 9  # a frame's robot part; the humans follow


def _window(full: torch.Tensor, start: int, k: int, lagged: bool) -> torch.Tensor:
    """Frames full[:, start : start + k]; ``lagged``: the newest with the human part of
    the frame before it."""
    out = full[:, start : start + k]
    if lagged:
        out = out.clone()
        out[:, -1, ROBOT_DIM:] = full[:, start + k - 2, ROBOT_DIM:]
    return out


def afterstate_frames(states: torch.Tensor, next_frames: torch.Tensor) -> torch.Tensor:
    """The afterstates (M, k, F) of entries' states (M, k, F) and next frames (M, F): the
    state view of ``value_states = "afterstate"`` (the frames one step on, the newest with
    the crowd of the state's newest frame)."""
    full = torch.cat([states, next_frames[:, None]], dim=1)
    return _window(full, 1, states.shape[1], lagged=True)


class ReplayMemory:
    def __init__(self, capacity: int, history: int, frame_dim: int,
                 featurize: Callable[[torch.Tensor], torch.Tensor] | None = None,
                 value_states: str = "observed",
                 motion: Callable[[torch.Tensor, torch.Tensor], torch.Tensor] | None = None):
        self.capacity = int(capacity)
        self.history = int(history)
        if value_states not in VALUE_STATES:
            raise ValueError(f"value_states must be one of {VALUE_STATES}, got {value_states!r}")
        if value_states == "lookahead" and self.history < 2:
            # The state's newest frame would need the humans of a frame it does not hold.
            raise ValueError("rl.value_states = 'lookahead' needs a policy with a history of "
                             f"at least 2 frames (prl, belief; or use 'afterstate'), got "
                             f"{self.history}")
        self.value_states = value_states
        self.lagged = value_states != "observed"
        self.start = 1 if value_states == "afterstate" else 0  # first state frame in `full`
        self.raw_keys = RAW_KEYS + (("after_frames",) if value_states == "afterstate" else ())
        # Lagged cache: slots 0..k-1 are the state; the next state shares the state's real
        # frames 1..k-2, then needs slot k (the frame whose humans the state's newest slot
        # replaced) and slot k + 1 (its own lagged newest frame); k = 1 needs slot 1 only.
        k = self.history
        if k == 1:
            self._next_slots = torch.tensor([1])
        else:
            self._next_slots = torch.cat([torch.arange(1, k - 1), torch.tensor([k, k + 1])])
        self.states = torch.zeros(self.capacity, history, frame_dim)
        self.next_frames = torch.zeros(self.capacity, frame_dim)
        # afterstate only: the frame after the next one (any value at a terminal entry)
        self.after_frames = torch.zeros(self.capacity, frame_dim if value_states == "afterstate"
                                        else 0)
        self.rewards = torch.zeros(self.capacity)
        self.discounts = torch.zeros(self.capacity)
        self.fixed_values = torch.zeros(self.capacity)
        self.is_fixed = torch.zeros(self.capacity, dtype=torch.bool)
        self.featurize = featurize
        self.features: torch.Tensor | None = None  # (capacity, k + 1, H, 13), allocated lazily
        if motion is not None and value_states == "lookahead":
            # Its newest slot shows the crowd of the frame before: the coming step is past.
            raise ValueError("motion targets are defined on observed states and afterstates "
                             f"(rl.value_states = 'observed' or 'afterstate'), got "
                             f"{value_states!r}")
        self.motion = motion
        self.motion_cache: torch.Tensor | None = None  # (capacity, H, 2), allocated lazily
        self.position = 0  # next slot to write
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def push(self, states, next_frames, rewards, discounts, fixed_values=None,
             after_frames=None) -> None:
        """Append a batch (oldest entries are overwritten once full); ``after_frames``
        (the frame after each next frame) is needed with value_states = "afterstate"."""
        n = states.shape[0]
        if n == 0:
            return
        if self.value_states == "afterstate" and after_frames is None:
            raise ValueError("value_states = 'afterstate' needs after_frames")
        if n > self.capacity:  # only the newest `capacity` entries would survive
            cut = n - self.capacity
            states, next_frames = states[cut:], next_frames[cut:]
            rewards, discounts = rewards[cut:], discounts[cut:]
            fixed_values = None if fixed_values is None else fixed_values[cut:]
            after_frames = None if after_frames is None else after_frames[cut:]
            n = self.capacity
        idx = (self.position + torch.arange(n)) % self.capacity
        self.states[idx] = states
        self.next_frames[idx] = next_frames
        if self.value_states == "afterstate":
            self.after_frames[idx] = after_frames
        self.rewards[idx] = rewards
        self.discounts[idx] = discounts
        if fixed_values is None:
            self.is_fixed[idx] = False
            self.fixed_values[idx] = 0.0
        else:
            self.is_fixed[idx] = True
            self.fixed_values[idx] = fixed_values
        self._featurize(idx)
        self.position = int((self.position + n) % self.capacity)
        self.size = min(self.capacity, self.size + n)

    def _featurize(self, idx: torch.Tensor) -> None:
        if self.motion is not None:
            # An afterstate's newest slot is the robot after the move: the next frame's axes.
            axes = self.next_frames[idx] if self.value_states == "afterstate" else None
            targets = self.motion(self.states[idx, -1], self.next_frames[idx], axes)
            if self.motion_cache is None:
                self.motion_cache = torch.zeros(self.capacity, *targets.shape[1:])
            self.motion_cache[idx] = targets
        if self.featurize is None:
            return
        full = self._full(idx)
        if self.lagged:  # the state's k frames, then the next state's frames it lacks
            k, o = self.history, self.start
            extra = (self.next_view(full)[:, -1:] if k == 1 else
                     torch.cat([full[:, o + k - 1 : o + k], self.next_view(full)[:, -1:]], 1))
            frames = torch.cat([self.state_view(full), extra], dim=1)
        else:
            frames = full
        feats = self.featurize(frames)
        if self.features is None:
            self.features = torch.zeros(self.capacity, *feats.shape[1:])
        self.features[idx] = feats

    def sample(self, batch_size: int, rng: np.random.Generator) -> torch.Tensor:
        """Indices of a uniform random batch (with replacement)."""
        return torch.as_tensor(rng.integers(0, self.size, size=batch_size), dtype=torch.long)

    def sample_many(self, steps: int, batch_size: int, rng: np.random.Generator) -> torch.Tensor:
        """(steps, batch_size) indices: the same draws as ``steps`` calls of ``sample``."""
        return torch.as_tensor(rng.integers(0, self.size, size=(steps, batch_size)),
                               dtype=torch.long)

    def _full(self, idx: torch.Tensor) -> torch.Tensor:
        """An entry's raw frames, oldest first: its k state frames, the next frame and, with
        afterstates, the frame after it (B, k + 1 or k + 2, F)."""
        parts = [self.states[idx], self.next_frames[idx, None]]
        if self.value_states == "afterstate":
            parts.append(self.after_frames[idx, None])
        return torch.cat(parts, dim=1)

    def state_view(self, full: torch.Tensor) -> torch.Tensor:
        """The state (B, k, F) of entries' raw frames (``_full``)."""
        return _window(full, self.start, self.history, self.lagged)

    def next_view(self, full: torch.Tensor) -> torch.Tensor:
        """The next state (B, k, F) of entries' raw frames (``_full``)."""
        return _window(full, self.start + 1, self.history, self.lagged)

    def state_frames(self, idx: torch.Tensor) -> torch.Tensor:
        """Raw frames (B, k, F) of the states at idx."""
        return self.state_view(self._full(idx))

    def next_state_frames(self, idx: torch.Tensor) -> torch.Tensor:
        """Raw frames (B, k, F) of the next states at idx."""
        return self.next_view(self._full(idx))

    def state_features(self, idx: torch.Tensor) -> torch.Tensor:
        """Cached features (B, k, H, 13) of the states at idx."""
        return self.features[idx, : self.history]

    def next_state_features(self, idx: torch.Tensor) -> torch.Tensor:
        """Cached features (B, k, H, 13) of the next states at idx."""
        if not self.lagged:
            return self.features[idx, 1:]
        return self.features[idx[:, None], self._next_slots[None, :]]

    def motion_targets(self, idx: torch.Tensor) -> torch.Tensor:
        """Cached motion targets (B, H, 2) of the entries at idx."""
        if self.motion_cache is None:
            raise ValueError("this replay memory keeps no motion targets")
        return self.motion_cache[idx]

    def state_dict(self) -> dict:
        n = self.size
        # Save only the filled part; slot order is kept so resume is exact.
        return {"capacity": self.capacity, "position": self.position, "size": n,
                **{key: getattr(self, key)[:n].clone() for key in self.raw_keys}}

    def load_state_dict(self, state: dict) -> None:
        if state["capacity"] != self.capacity or state["states"].shape[1:] != self.states.shape[1:]:
            raise ValueError("checkpoint replay memory does not match the config (capacity/shape)")
        n = state["size"]
        missing = [key for key in self.raw_keys if key not in state]
        if missing:
            raise ValueError(f"checkpoint replay memory lacks {missing} (another rl.value_states)")
        for key in self.raw_keys:
            getattr(self, key)[:n] = state[key]
        self.position = state["position"]
        self.size = n
        if n:
            # Rebuilt in slot order, in pushes of the same size as training's rounds would not
            # matter: the transform of a frame depends on that frame only.
            for start in range(0, n, 8192):
                self._featurize(torch.arange(start, min(n, start + 8192)))

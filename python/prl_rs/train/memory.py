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
derived data: it is rebuilt from the frames on load, never saved.

With ``lookahead_states`` (``rl.value_states = "lookahead"``, static predictor)
the states an entry yields are the kind the static lookahead scores: in the
newest frame of the state and of the next state, the robot part is that
frame's and the human part is the frame before's (the humans as last observed
when the robot chose the move). The raw frames stored are the same; only the
views (and the feature cache: k + 2 frames) change.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

RAW_KEYS = ("states", "next_frames", "rewards", "discounts", "fixed_values", "is_fixed")
ROBOT_DIM = 9  # a frame's robot part; the humans follow


def _humans_of_previous(frames: torch.Tensor, newest: int, previous: int) -> torch.Tensor:
    """frames (B, j, F) with frame ``newest``'s human part replaced by frame ``previous``'s."""
    out = frames.clone()
    out[:, newest, ROBOT_DIM:] = frames[:, previous, ROBOT_DIM:]
    return out


class ReplayMemory:
    def __init__(self, capacity: int, history: int, frame_dim: int,
                 featurize: Callable[[torch.Tensor], torch.Tensor] | None = None,
                 lookahead_states: bool = False):
        self.capacity = int(capacity)
        self.history = int(history)
        if lookahead_states and self.history < 2:
            # The state's newest frame would need the humans of a frame it does not hold.
            raise ValueError("rl.value_states = 'lookahead' needs a policy with a history of "
                             f"at least 2 frames (prl, belief), got {self.history}")
        self.lookahead_states = bool(lookahead_states)
        self.states = torch.zeros(self.capacity, history, frame_dim)
        self.next_frames = torch.zeros(self.capacity, frame_dim)
        self.rewards = torch.zeros(self.capacity)
        self.discounts = torch.zeros(self.capacity)
        self.fixed_values = torch.zeros(self.capacity)
        self.is_fixed = torch.zeros(self.capacity, dtype=torch.bool)
        self.featurize = featurize
        self.features: torch.Tensor | None = None  # (capacity, k + 1, H, 13), allocated lazily
        self.position = 0  # next slot to write
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def push(self, states, next_frames, rewards, discounts, fixed_values=None) -> None:
        """Append a batch (oldest entries are overwritten once full)."""
        n = states.shape[0]
        if n == 0:
            return
        if n > self.capacity:  # only the newest `capacity` entries would survive
            cut = n - self.capacity
            states, next_frames = states[cut:], next_frames[cut:]
            rewards, discounts = rewards[cut:], discounts[cut:]
            fixed_values = None if fixed_values is None else fixed_values[cut:]
            n = self.capacity
        idx = (self.position + torch.arange(n)) % self.capacity
        self.states[idx] = states
        self.next_frames[idx] = next_frames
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
        if self.featurize is None:
            return
        frames = torch.cat([self.states[idx], self.next_frames[idx, None]], dim=1)
        if self.lookahead_states:  # [g_0 .. g_{k-2}, state's newest, g_{k-1}, next's newest]
            frames = torch.cat([self.state_view(frames), self.next_view(frames)[:, -2:]], dim=1)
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

    def state_view(self, frames: torch.Tensor) -> torch.Tensor:
        """The state (B, k, F) of an entry's k + 1 frames (B, k + 1, F)."""
        k = self.history
        if self.lookahead_states:
            return _humans_of_previous(frames[:, :k], k - 1, k - 2)
        return frames[:, :k]

    def next_view(self, frames: torch.Tensor) -> torch.Tensor:
        """The next state (B, k, F) of an entry's k + 1 frames (B, k + 1, F)."""
        if self.lookahead_states:
            return _humans_of_previous(frames[:, 1:], self.history - 1, self.history - 2)
        return frames[:, 1:]

    def state_frames(self, idx: torch.Tensor) -> torch.Tensor:
        """Raw frames (B, k, F) of the states at idx."""
        return self.state_view(torch.cat([self.states[idx], self.next_frames[idx, None]], 1))

    def next_state_frames(self, idx: torch.Tensor) -> torch.Tensor:
        """Raw frames (B, k, F) of the next states at idx."""
        return self.next_view(torch.cat([self.states[idx], self.next_frames[idx, None]], 1))

    def state_features(self, idx: torch.Tensor) -> torch.Tensor:
        """Cached features (B, k, H, 13) of the states at idx."""
        return self.features[idx, : self.history]

    def next_state_features(self, idx: torch.Tensor) -> torch.Tensor:
        """Cached features (B, k, H, 13) of the next states at idx."""
        if self.lookahead_states:
            k = self.history
            return torch.cat([self.features[idx, 1 : k - 1], self.features[idx, k:]], dim=1)
        return self.features[idx, 1:]

    def state_dict(self) -> dict:
        n = self.size
        # Save only the filled part; slot order is kept so resume is exact.
        return {"capacity": self.capacity, "position": self.position, "size": n,
                **{key: getattr(self, key)[:n].clone() for key in RAW_KEYS}}

    def load_state_dict(self, state: dict) -> None:
        if state["capacity"] != self.capacity or state["states"].shape[1:] != self.states.shape[1:]:
            raise ValueError("checkpoint replay memory does not match the config (capacity/shape)")
        n = state["size"]
        for key in RAW_KEYS:
            getattr(self, key)[:n] = state[key]
        self.position = state["position"]
        self.size = n
        if n:
            # Rebuilt in slot order, in pushes of the same size as training's rounds would not
            # matter: the transform of a frame depends on that frame only.
            for start in range(0, n, 8192):
                self._featurize(torch.arange(start, min(n, start + 8192)))

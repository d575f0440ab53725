"""Replay memory of transitions over raw frames.

A frame is one observation flattened: robot (9) then humans (H*D), float32.
An entry holds the state's k frames (oldest first), the next frame (the next
state is ``state[1:] + next``), the reward, the bootstrap discount
(gamma^(dt*v_pref), 0 at a terminal step) and, for imitation entries, a fixed
value target (the discounted return) that replaces the TD target.
Storing raw frames (not features) keeps the memory small enough to checkpoint
every round (100000 P-RL entries with 5 humans: about 60 MB).
"""

from __future__ import annotations

import numpy as np
import torch


class ReplayMemory:
    def __init__(self, capacity: int, history: int, frame_dim: int):
        self.capacity = int(capacity)
        self.states = torch.zeros(self.capacity, history, frame_dim)
        self.next_frames = torch.zeros(self.capacity, frame_dim)
        self.rewards = torch.zeros(self.capacity)
        self.discounts = torch.zeros(self.capacity)
        self.fixed_values = torch.zeros(self.capacity)
        self.is_fixed = torch.zeros(self.capacity, dtype=torch.bool)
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
        self.position = int((self.position + n) % self.capacity)
        self.size = min(self.capacity, self.size + n)

    def sample(self, batch_size: int, rng: np.random.Generator) -> torch.Tensor:
        """Indices of a uniform random batch (with replacement)."""
        return torch.as_tensor(rng.integers(0, self.size, size=batch_size), dtype=torch.long)

    def state_dict(self) -> dict:
        n = self.size
        # Save only the filled part; slot order is kept so resume is exact.
        return {
            "capacity": self.capacity,
            "position": self.position,
            "size": n,
            "states": self.states[:n].clone(),
            "next_frames": self.next_frames[:n].clone(),
            "rewards": self.rewards[:n].clone(),
            "discounts": self.discounts[:n].clone(),
            "fixed_values": self.fixed_values[:n].clone(),
            "is_fixed": self.is_fixed[:n].clone(),
        }

    def load_state_dict(self, state: dict) -> None:
        if state["capacity"] != self.capacity or state["states"].shape[1:] != self.states.shape[1:]:
            raise ValueError("checkpoint replay memory does not match the config (capacity/shape)")
        n = state["size"]
        for key in ("states", "next_frames", "rewards", "discounts", "fixed_values", "is_fixed"):
            getattr(self, key)[:n] = state[key]
        self.position = state["position"]
        self.size = n

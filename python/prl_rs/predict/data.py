"""Training samples for the track predictor, from observed frames only.

A sample is one human at one step t of one episode: its observed positions at
steps t-history+1 .. t (oldest first; before the episode's first frame the
first frame repeats, as in the agent's frame history), its observed radius,
and its observed position at t+1 (the target). Everything comes from the
robot's observation arrays (``human_obs``), never from the hidden state; row
j of every frame is taken to be the same human (the simulator's stable index,
a tracker's IDs; with ``shuffle_humans`` the rows mix humans, and the tracks
with them).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from prl_rs.train import rollout


@dataclass
class Samples:
    track: np.ndarray  # (M, history, 2) float64, oldest first
    radius: np.ndarray  # (M,)
    target: np.ndarray  # (M, 2) the observed next position

    def __len__(self) -> int:
        return len(self.target)

    def take(self, idx: np.ndarray) -> Samples:
        return Samples(self.track[idx], self.radius[idx], self.target[idx])


def empty(history: int) -> Samples:
    return Samples(np.zeros((0, history, 2)), np.zeros(0), np.zeros((0, 2)))


def concat(parts: Sequence[Samples], history: int) -> Samples:
    if not parts:
        return empty(history)
    return Samples(np.concatenate([p.track for p in parts]),
                   np.concatenate([p.radius for p in parts]),
                   np.concatenate([p.target for p in parts]))


def episode_samples(humans: np.ndarray, history: int) -> Samples:
    """Samples of one episode from its observed human frames (T+1, H, D), T = its steps.

    Positions are columns 0-1 of a row, the radius its last column, in both
    observabilities (docs/interfaces.md)."""
    humans = np.asarray(humans, dtype=np.float64)
    steps = humans.shape[0] - 1
    if steps < 1:
        return empty(history)
    pos = humans[..., :2]
    t = np.arange(steps)[:, None]
    idx = np.maximum(t - (history - 1) + np.arange(history)[None, :], 0)  # (T, k)
    track = pos[idx]  # (T, k, H, 2)
    track = track.transpose(0, 2, 1, 3).reshape(-1, history, 2)  # (T*H, k, 2)
    radius = humans[:steps, :, -1].reshape(-1)
    target = pos[1:].reshape(-1, 2)
    return Samples(track, radius, target)


def round_samples(rnd: rollout.Round, human_dim: int, history: int,
                  episodes: Iterable[int] | None = None) -> Samples:
    """Samples of the episodes (env indices; default all) of a rollout round."""
    which = range(len(rnd.seeds)) if episodes is None else episodes
    parts = []
    for i in which:
        t_len = int(rnd.lengths[i])
        frames = rnd.frames[: t_len + 1, i].numpy()
        _, humans = rollout.unpack(frames, human_dim)
        parts.append(episode_samples(np.asarray(humans), history))
    return concat(parts, history)


def rollout_samples(env_cfg: dict[str, Any], seeds: np.ndarray, history: int, robot: str = "orca",
                    safety_space: float = 0.15, batch: int = 100, threads: int = 1,
                    rng_seed: int = 0) -> Samples:
    """Samples of episodes run with the ORCA robot (finite-difference velocities, the
    imitation demonstrator) or a uniformly random discrete robot (``robot = "random"``,
    its actions from a numpy generator seeded with ``rng_seed``)."""
    from prl_rs import _crowdsim

    if robot not in ("orca", "random"):
        raise ValueError(f"robot must be 'orca' or 'random', got {robot!r}")
    rng = np.random.default_rng(rng_seed)
    max_steps = rollout.max_steps(env_cfg)
    parts = []
    for s in range(0, len(seeds), batch):
        chunk = np.asarray(seeds[s : s + batch], dtype=np.uint64)
        env = _crowdsim.BatchEnv(env_cfg, len(chunk), threads)
        env.reset(chunk)
        frames = [np.asarray(env.human_obs())]  # float64, as observed
        lengths = np.zeros(len(chunk), dtype=np.int64)
        for _ in range(max_steps):
            alive = np.asarray(env.active(), dtype=bool)
            if not alive.any():
                break
            if robot == "orca":
                env.step_continuous(env.orca_actions(safety_space, "finite_difference"))
            else:
                env.step_discrete(rng.integers(0, env.num_actions, size=len(chunk)))
            frames.append(np.asarray(env.human_obs()))
            lengths[alive] += 1
        stacked = np.stack(frames)  # (T+1, N, H, D)
        parts += [episode_samples(stacked[: lengths[i] + 1, i], history)
                  for i in range(len(chunk))]
    return concat(parts, history)

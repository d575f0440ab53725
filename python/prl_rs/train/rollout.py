"""Synchronous rollout rounds on the batched simulator and their transitions.

A round resets ``n`` envs with consecutive seeds, steps them together until
all have ended (ended envs are frozen by the simulator: no autoreset), and
returns the frames, rewards and events. ``transitions`` turns a round into
replay entries, one episode after another (env order), with states padded at
an episode's start by repeating its first frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

# Event codes (docs/interfaces.md), shared with the evaluator.
from prl_rs.evaluate.metrics import COLLISION, RUNNING, SUCCESS, TIMEOUT


def pack(robot: np.ndarray, humans: np.ndarray) -> torch.Tensor:
    """Frames (N, 9 + H*D) float32 from robot (N, 9) and humans (N, H, D)."""
    n = robot.shape[0]
    flat = np.concatenate([robot, humans.reshape(n, -1)], axis=1)
    return torch.as_tensor(flat, dtype=torch.float32)


def unpack(frames: torch.Tensor, human_dim: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Inverse of ``pack`` over any leading dimensions."""
    robot = frames[..., :9]
    humans = frames[..., 9:].reshape(*frames.shape[:-1], -1, human_dim)
    return robot, humans


@dataclass
class Round:
    seeds: np.ndarray
    frames: torch.Tensor  # (T+1, N, F)
    rewards: np.ndarray  # (T, N), 0 after an env ended
    lengths: np.ndarray  # (N,) steps of each episode
    events: np.ndarray  # (N,) final event
    v_pref: np.ndarray  # (N,) robot preferred speed


def run_round(
    env: Any, seeds: np.ndarray, step: Callable[[np.ndarray, np.ndarray], None], max_steps: int
) -> Round:
    """Reset ``env`` with ``seeds`` and call ``step(robot, humans)`` (which must step the env)
    until every episode has ended."""
    n = len(seeds)
    env.reset(np.asarray(seeds, dtype=np.uint64))
    robot, humans = env.robot_obs(), env.human_obs()
    v_pref = robot[:, 8].copy()
    frames = [pack(robot, humans)]
    rewards = []
    alive = np.ones(n, dtype=bool)
    lengths = np.zeros(n, dtype=np.int64)
    events = np.zeros(n, dtype=np.int64)
    for _ in range(max_steps):
        if not alive.any():
            break
        step(robot, humans)
        robot, humans = env.robot_obs(), env.human_obs()
        reward = np.asarray(env.reward(), dtype=np.float64)
        event = np.asarray(env.event(), dtype=np.int64)
        frames.append(pack(robot, humans))
        rewards.append(np.where(alive, reward, 0.0))
        lengths[alive] += 1
        ended = alive & (event != RUNNING)
        events[ended] = event[ended]
        alive &= ~ended
    if alive.any():
        stuck = np.asarray(seeds)[alive][:5].tolist()
        raise RuntimeError(f"episodes with seeds {stuck} did not end within {max_steps} steps")
    return Round(
        seeds=np.asarray(seeds),
        frames=torch.stack(frames),
        rewards=np.asarray(rewards).reshape(-1, n),
        lengths=lengths,
        events=events,
        v_pref=v_pref,
    )


def max_steps(env_config: dict[str, Any]) -> int:
    return math.ceil(env_config["time_limit"] / env_config["time_step"]) + 2


def discounts(rnd: Round, gamma: float, time_step: float) -> np.ndarray:
    """gamma^(dt * v_pref) per env."""
    return np.power(gamma, time_step * rnd.v_pref)


def returns(rewards: np.ndarray, gbar: float) -> np.ndarray:
    """Discounted returns sum_{t>=i} gbar^(t-i) r_t for every step i."""
    out = np.zeros(len(rewards))
    acc = 0.0
    for i in range(len(rewards) - 1, -1, -1):
        acc = rewards[i] + gbar * acc
        out[i] = acc
    return out


@dataclass
class Transitions:
    states: torch.Tensor  # (M, k, F)
    next_frames: torch.Tensor  # (M, F)
    rewards: torch.Tensor  # (M,)
    discounts: torch.Tensor  # (M,) 0 at a terminal step
    values: torch.Tensor  # (M,) discounted returns (imitation targets)
    after_frames: torch.Tensor  # (M, F) the frame after the next one (the last frame at the end)


def transitions(
    rnd: Round,
    history: int,
    gamma: float,
    time_step: float,
    keep: np.ndarray | None = None,
    bootstrap_on_timeout: bool = False,
) -> Transitions:
    """Replay entries of the episodes of a round (``keep``: mask of episodes to use)."""
    gbars = discounts(rnd, gamma, time_step)
    parts: list[tuple] = []
    for i in range(len(rnd.seeds)):
        if keep is not None and not keep[i]:
            continue
        t_len = int(rnd.lengths[i])
        if t_len == 0:
            continue
        frames = rnd.frames[: t_len + 1, i]
        t = np.arange(t_len)[:, None]
        idx = np.maximum(t - (history - 1) + np.arange(history)[None, :], 0)
        states = frames[torch.as_tensor(idx)]
        rew = rnd.rewards[:t_len, i]
        disc = np.full(t_len, gbars[i])
        if not (bootstrap_on_timeout and rnd.events[i] == TIMEOUT):
            disc[-1] = 0.0
        after = frames[torch.as_tensor(np.minimum(np.arange(t_len) + 2, t_len))]
        parts.append((states, frames[1:], rew, disc, returns(rew, gbars[i]), after))
    if not parts:
        f = rnd.frames.shape[-1]
        empty = torch.zeros(0)
        return Transitions(torch.zeros(0, history, f), torch.zeros(0, f), empty, empty, empty,
                           torch.zeros(0, f))
    return Transitions(
        states=torch.cat([p[0] for p in parts]),
        next_frames=torch.cat([p[1] for p in parts]),
        rewards=torch.as_tensor(np.concatenate([p[2] for p in parts]), dtype=torch.float32),
        discounts=torch.as_tensor(np.concatenate([p[3] for p in parts]), dtype=torch.float32),
        values=torch.as_tensor(np.concatenate([p[4] for p in parts]), dtype=torch.float32),
        after_frames=torch.cat([p[5] for p in parts]),
    )


def round_stats(rnd: Round, gamma: float, time_step: float) -> dict[str, float]:
    """Success/collision/timeout rates, mean discounted return and reward, navigation time."""
    n = len(rnd.seeds)
    gbars = discounts(rnd, gamma, time_step)
    steps = np.arange(rnd.rewards.shape[0])[:, None]
    ret = (np.power(gbars[None, :], steps) * rnd.rewards).sum(axis=0)
    success = rnd.events == SUCCESS
    nav = rnd.lengths[success] * time_step
    return {
        "episodes": n,
        "success_rate": float(success.mean()),
        "collision_rate": float((rnd.events == COLLISION).mean()),
        "timeout_rate": float((rnd.events == TIMEOUT).mean()),
        "mean_return": float(ret.mean()),
        "mean_reward": float(rnd.rewards.sum(axis=0).mean()),
        "nav_time": float(nav.mean()) if nav.size else float("nan"),
    }


def merge_stats(parts: list[dict[str, float]]) -> dict[str, float]:
    """Episode-weighted mean of several rounds' stats (navigation time over successes)."""
    total = sum(p["episodes"] for p in parts)
    out: dict[str, float] = {"episodes": total}
    for key in ("success_rate", "collision_rate", "timeout_rate", "mean_return", "mean_reward"):
        out[key] = sum(p[key] * p["episodes"] for p in parts) / total
    succ = [(p["nav_time"], p["success_rate"] * p["episodes"]) for p in parts if p["success_rate"]]
    weight = sum(w for _, w in succ)
    out["nav_time"] = sum(t * w for t, w in succ) / weight if weight else float("nan")
    return out

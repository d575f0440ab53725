"""Targets of Belief-RL's motion head (``belief.motion_loss``): observed velocities.

For a replay entry, each human's velocity over the step after the state's
newest frame, as the robot observed it: (position in the next frame minus
position in the newest) / time_step, in the newest frame's robot-centric axes
(x from the robot to its goal, as ``policies/state.py`` rotates). Positions
only: under partial observability nothing the robot does not see enters, and
the next frame is the one the TD target reads anyway.

The axes come from the goal direction as a unit vector (dx / d, dy / d), not
from atan2 then cos / sin: division and square root round exactly on every
code path, so an entry's target is the same bit for bit whatever batch it is
computed in (the cache is rebuilt on resume in other batches than training's).
"""

from __future__ import annotations

import torch

ROBOT_DIM = 9  # a frame's robot part: [px, py, vx, vy, theta, gx, gy, radius, v_pref]


def observed_velocities(newest: torch.Tensor, following: torch.Tensor, human_dim: int,
                        time_step: float, axes: torch.Tensor | None = None) -> torch.Tensor:
    """Frames (M, F) and the frames after them (M, F) -> velocities (M, H, 2), in the
    robot-centric axes of ``axes`` (frames (M, F); default ``newest``)."""
    axes = newest if axes is None else axes
    if newest.shape != following.shape or newest.shape != axes.shape or newest.dim() != 2:
        raise ValueError(f"frames must be (M, F) tensors of one shape, got "
                         f"{tuple(newest.shape)}, {tuple(following.shape)}, {tuple(axes.shape)}")
    m = newest.shape[0]
    humans_now = newest[:, ROBOT_DIM:].reshape(m, -1, human_dim)[..., :2]
    humans_next = following[:, ROBOT_DIM:].reshape(m, -1, human_dim)[..., :2]
    vel = (humans_next - humans_now) / time_step  # world axes (M, H, 2)
    return into_axes(vel, goal_axis(axes))


def into_axes(vectors: torch.Tensor, axis: torch.Tensor) -> torch.Tensor:
    """World vectors (M, H, 2) -> the robot-centric axes whose x is ``axis`` (M, 2, unit)."""
    cos_r, sin_r = axis[:, None].unbind(-1)
    vx, vy = vectors[..., 0], vectors[..., 1]
    return torch.stack([vx * cos_r + vy * sin_r, vy * cos_r - vx * sin_r], dim=-1)


def out_of_axes(vectors: torch.Tensor, axis: torch.Tensor) -> torch.Tensor:
    """Vectors (M, H, 2) in the robot-centric axes whose x is ``axis`` -> world axes."""
    cos_r, sin_r = axis[:, None].unbind(-1)
    vx, vy = vectors[..., 0], vectors[..., 1]
    return torch.stack([vx * cos_r - vy * sin_r, vx * sin_r + vy * cos_r], dim=-1)


def goal_axis(frames: torch.Tensor) -> torch.Tensor:
    """The robot-centric x axis (M, 2) of frames or robot states (M, >= 7): the unit vector
    from the robot to its goal, the world's x at the goal (the module docstring's rounding)."""
    to_goal = frames[:, 5:7] - frames[:, 0:2]
    gx, gy = to_goal[:, 0:1], to_goal[:, 1:2]
    dist = torch.sqrt(gx * gx + gy * gy)
    at_goal = dist == 0  # no goal direction: world axes
    world_x = torch.tensor([1.0, 0.0], dtype=frames.dtype)
    return torch.where(at_goal, world_x, to_goal / torch.where(at_goal, 1.0, dist))

"""How well Belief-RL's motion head predicts each human's next step (``evaluate --motion-error``).

The agent runs its own greedy episodes on the test cases (its lookahead as
trained, or ``--predictor``'s); the episodes become the trainer's replay
entries (``train/rollout.py``), and each entry's coming step, as the robot
observed it (``train/motion.py``'s target), is scored against four
predictions made from the entry's observed frames alone:

* ``motion_head``: the network's head (what ``rl.predictor = "motion"`` uses);
* ``constant_velocity``: the last observed step (newest minus previous frame);
* ``static``: no motion;
* ``feature_difference``: the change of the human's position between the two
  newest frames' pair features (each frame in its own robot-centric axes, as
  every network reads them) plus the robot's velocity: what a memory reading
  its per-frame features linearly would take for the human's motion. The
  axes turn with the robot's goal direction from frame to frame, and that
  turn, not the humans' motion, dominates the difference.

A head trained on afterstates (``rl.value_states = "afterstate"``) is asked
on the states it learned on: the entry's frames one step on, the newest slot
the robot after its move beside the crowd as last observed (``train/memory.py``).
Its coming step is the same step; every prediction and the target are then in
the moved robot's axes (the feature difference rotated into them).

All velocities are in the newest slot's robot-centric axes, so ``mse``
((m/s)^2, the mean over entries, humans and both axes) is the quantity of the
run's ``motion_loss`` log column. ``step_error_m`` is the mean (and
``p95_step_error_m`` the 95th percentile) distance in metres between a
predicted and the observed next position of a human, the learned track
predictor's measure (``prl_rs.predict``). An episode's first entries repeat its
first frame (the agent's rule), so there constant velocity is static.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from prl_rs.evaluate.runner import _step, make_batch_env
from prl_rs.train.memory import afterstate_frames
from prl_rs.train.motion import goal_axis, into_axes, observed_velocities, out_of_axes
from prl_rs.train.rollout import run_round, transitions, unpack

PREDICTIONS = ("motion_head", "constant_velocity", "static", "feature_difference")
_BATCH = 2048  # entries per forward pass of the head


def check_motion_head(network: Any, where: str = "the network") -> None:
    if getattr(network, "motion", None) is None:
        raise ValueError(f"--motion-error: {where} has no motion head "
                         "(Belief-RL trained with belief.motion_loss > 0)")


def agent_entries(agent: Any, config: dict[str, Any], seeds: Sequence[int],
                  num_threads: int = 1) -> tuple[torch.Tensor, torch.Tensor]:
    """(states (M, k, F), next frames (M, F)) of the agent's greedy episodes on ``seeds``."""
    n = len(seeds)
    env = make_batch_env(config, n, num_threads)
    agent.reset(n)
    dt = float(config.get("time_step", 0.25))
    max_steps = math.ceil(float(config.get("time_limit", 25.0)) / dt) + 2

    def step(robot, humans):
        _step(env, agent.act(env, {"robot": robot, "humans": humans}))

    rnd = run_round(env, np.asarray(seeds, dtype=np.uint64), step, max_steps)
    t = transitions(rnd, agent.history, 1.0, dt)
    return t.states, t.next_frames


@torch.no_grad()
def motion_errors(agent: Any, states: torch.Tensor, next_frames: torch.Tensor,
                  time_step: float) -> dict[str, Any]:
    """The four predictions' errors (module docstring) over replay entries."""
    network = agent.network
    check_motion_head(network)
    if states.shape[1] < 2:
        raise ValueError("--motion-error needs a history of at least 2 frames")
    if states.shape[0] == 0:
        raise ValueError("no entries to score")
    human_dim = agent.transform.human_dim
    newest = states[:, -1]
    afterstates = agent.afterstates
    axes = next_frames if afterstates else newest  # the head's newest slot's robot
    asked = afterstate_frames(states, next_frames) if afterstates else states
    target = observed_velocities(newest, next_frames, human_dim, time_step, axes)
    head, naive = [], []
    for start in range(0, states.shape[0], _BATCH):
        part = slice(start, start + _BATCH)
        head.append(network.motions(agent.transform(*unpack(asked[part], human_dim))))
        feats = agent.transform(*unpack(states[part], human_dim))  # (b, k, H, 13)
        step = (feats[:, -1, :, 6:8] - feats[:, -2, :, 6:8]) / time_step  # [robot 6 | px', py']
        naive.append(step + feats[:, -1, :, 4:6])  # + the robot's (vx', vy')
    feature_difference = torch.cat(naive)
    if afterstates:
        feature_difference = rotate(feature_difference, goal_axis(newest), goal_axis(axes))
    predictions = {
        "motion_head": torch.cat(head),
        "feature_difference": feature_difference,
        "constant_velocity": observed_velocities(states[:, -2], newest, human_dim, time_step,
                                                 axes=axes),
        "static": torch.zeros_like(target),
    }
    out: dict[str, Any] = {"entries": int(states.shape[0]), "humans": int(target.shape[1])}
    for name in PREDICTIONS:
        err = (predictions[name] - target).double()
        step = err.norm(dim=-1) * time_step
        out[name] = {"mse": float(err.square().mean()), "step_error_m": float(step.mean()),
                     "p95_step_error_m": float(np.percentile(step.numpy(), 95))}
    return out


def rotate(vectors: torch.Tensor, from_axis: torch.Tensor, to_axis: torch.Tensor) -> torch.Tensor:
    """Vectors (M, H, 2) in the robot-centric axes whose x is ``from_axis`` (M, 2, unit) ->
    the same vectors in the axes whose x is ``to_axis``."""
    return into_axes(out_of_axes(vectors, from_axis), to_axis)

"""Non-learned baseline robots: straight-to-goal and ORCA.

Both act only on what the robot observes (docs/interfaces.md observation
columns) and return continuous velocity commands ``[vx, vy]`` (holonomic) or
``[v, rotation]`` (unicycle).

ORCA follows CrowdNav's ORCA robot policy: every step an RVO2 simulation with
the robot (radius r + 0.01 + safety_space, max speed v_pref, preferred
velocity towards the goal, slowing within 1 m) and every observed human
(radius r + 0.01 + safety_space, preferred velocity zero, current velocity as
the robot believes it); the robot's new ORCA velocity is the action. The
humans' velocities come from
* ``observed``: the observation's vx, vy columns (full observability; this is
  CrowdNav's ORCA robot, which read the humans' true velocities), or
* ``finite_difference``: (p_t - p_{t-1}) / Δt of observed positions, zero on
  the first frame (the only option under partial observability).
``auto`` picks ``observed`` when the observation has velocity columns.

Two backends compute the same thing: ``env`` calls the simulator's batched
``BatchEnv.orca_actions(safety_space, source)`` (source ``oracle`` for
observed velocities under full observability, ``finite_difference``
otherwise; fast, default), ``rvo2`` builds one ``prl_rs.rvo2`` simulator per
episode from the observations in Python (slow; a cross-check of the first).
``auto`` (default) uses ``env`` when the simulator has ``orca_actions``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

# CrowdNav's ORCA policy parameters (crowdnav-conventions.md, "Humans").
ORCA_NEIGHBOR_DIST = 10.0
ORCA_MAX_NEIGHBORS = 10
ORCA_TIME_HORIZON = 5.0
ORCA_TIME_HORIZON_OBST = 5.0
ORCA_RADIUS_PAD = 0.01
# CrowdNav's test script sets the ORCA robot's safety_space to 0 for both the
# visible and the invisible robot; its measured success 0.43 (invisible) is
# with 0. The imitation demonstrator uses 0.15 (a different role).
DEFAULT_SAFETY_SPACE = 0.0

VELOCITY_SOURCES = ("auto", "observed", "finite_difference")
BACKENDS = ("auto", "env", "rvo2")


def _goal_velocity(robot: np.ndarray, slow_within: float | None) -> np.ndarray:
    """(N, 2) velocity towards the goal at v_pref (optionally slowing near it)."""
    offset = robot[:, 5:7] - robot[:, 0:2]
    dist = np.linalg.norm(offset, axis=1)
    v_pref = robot[:, 8]
    safe = np.where(dist > 0, dist, 1.0)
    vel = offset / safe[:, None] * v_pref[:, None]
    if slow_within is not None:
        near = dist <= slow_within
        vel[near] = offset[near] * v_pref[near, None]
    vel[dist == 0] = 0.0
    return vel


def to_action(robot: np.ndarray, vel: np.ndarray, kinematics: str, rotation_limit: float):
    """Velocity (N, 2) -> continuous action for the configured kinematics."""
    if kinematics == "holonomic":
        return np.ascontiguousarray(vel, dtype=np.float64)
    if kinematics != "unicycle":
        raise ValueError(f"kinematics must be 'holonomic' or 'unicycle', got {kinematics!r}")
    # Unicycle [v, rotation]: turn towards the commanded heading as far as the
    # rotation limit allows, at the commanded speed.
    speed = np.linalg.norm(vel, axis=1)
    heading = np.arctan2(vel[:, 1], vel[:, 0])
    turn = (heading - robot[:, 4] + math.pi) % (2 * math.pi) - math.pi
    turn = np.where(speed > 0, np.clip(turn, -rotation_limit, rotation_limit), 0.0)
    return np.ascontiguousarray(np.stack([speed, turn], axis=1), dtype=np.float64)


class _Baseline:
    name = "baseline"

    def __init__(self, config: Mapping[str, Any]):
        self.kinematics = str(config.get("kinematics", "holonomic"))
        self.rotation_limit = float(config.get("rotation_limit", math.pi / 4))
        self.time_step = float(config.get("time_step", 0.25))
        to_action(np.zeros((1, 9)), np.zeros((1, 2)), self.kinematics, self.rotation_limit)
        self.last_attention = None

    def reset(self, num_envs: int) -> None:
        self.num_envs = int(num_envs)


class StraightPolicy(_Baseline):
    """Heads straight for the goal at v_pref, ignoring everyone."""

    name = "straight"

    def act(self, env, obs):
        robot = obs["robot"]
        return to_action(robot, _goal_velocity(robot, None), self.kinematics, self.rotation_limit)


class OrcaPolicy(_Baseline):
    """CrowdNav's ORCA robot on the robot's own observations (see module doc)."""

    name = "orca"

    def __init__(
        self,
        config: Mapping[str, Any],
        safety_space: float = DEFAULT_SAFETY_SPACE,
        velocities: str = "auto",
        backend: str = "auto",
    ):
        super().__init__(config)
        if not (math.isfinite(safety_space) and safety_space >= 0):
            raise ValueError(f"safety_space must be finite and >= 0, got {safety_space}")
        if velocities not in VELOCITY_SOURCES:
            raise ValueError(f"velocities must be one of {VELOCITY_SOURCES}, got {velocities!r}")
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
        self.backend = backend
        self.safety_space = float(safety_space)
        self.velocities = velocities
        self.obstacles = [list(map(tuple, poly)) for poly in config.get("obstacles", [])]
        self._prev = None
        self._sims: list[Any] = []

    def velocity_source(self, humans: np.ndarray) -> str:
        if self.velocities != "auto":
            if self.velocities == "observed" and humans.shape[-1] != 5:
                raise ValueError(
                    "velocities='observed' needs full observability (human columns "
                    "[px, py, vx, vy, r]); use 'finite_difference' under partial observability"
                )
            return self.velocities
        return "observed" if humans.shape[-1] == 5 else "finite_difference"

    def reset(self, num_envs: int) -> None:
        super().reset(num_envs)
        self._prev = None
        self._sims = [None] * self.num_envs

    def human_velocities(self, humans: np.ndarray) -> np.ndarray:
        pos = humans[:, :, 0:2]
        if self.velocity_source(humans) == "observed":
            vel = humans[:, :, 2:4].copy()
        elif self._prev is None:
            vel = np.zeros_like(pos)
        else:
            vel = (pos - self._prev) / self.time_step
        self._prev = pos.copy()
        return vel

    def _sim(self, i: int, robot: np.ndarray, humans: np.ndarray):
        sim = self._sims[i]
        if sim is None:
            from prl_rs import rvo2

            sim = rvo2.PyRVOSimulator(
                self.time_step,
                ORCA_NEIGHBOR_DIST,
                ORCA_MAX_NEIGHBORS,
                ORCA_TIME_HORIZON,
                ORCA_TIME_HORIZON_OBST,
                float(robot[7]),
                float(robot[8]),
            )
            pad = ORCA_RADIUS_PAD + self.safety_space
            params = (
                ORCA_NEIGHBOR_DIST,
                ORCA_MAX_NEIGHBORS,
                ORCA_TIME_HORIZON,
                ORCA_TIME_HORIZON_OBST,
            )
            sim.addAgent((0.0, 0.0), *params, float(robot[7]) + pad, float(robot[8]), (0.0, 0.0))
            r_col = humans.shape[-1] - 1
            for h in humans:
                # CrowdNav's ORCA gives the other agents max speed 1 (its own default);
                # it does not affect the robot's own velocity.
                sim.addAgent((0.0, 0.0), *params, float(h[r_col]) + pad, 1.0, (0.0, 0.0))
            for poly in self.obstacles:
                sim.addObstacle(poly)
            if self.obstacles:
                sim.processObstacles()
            self._sims[i] = sim
        return sim

    def act(self, env, obs):
        robot, humans = obs["robot"], obs["humans"]
        backend = self.backend
        if backend == "auto":
            backend = "env" if hasattr(env, "orca_actions") else "rvo2"
        if backend == "env":
            source = self.velocity_source(humans)
            vel = np.asarray(
                env.orca_actions(
                    safety_space=self.safety_space,
                    source="oracle" if source == "observed" else "finite_difference",
                ),
                dtype=np.float64,
            ).reshape(-1, 2)
            return to_action(robot, vel, self.kinematics, self.rotation_limit)
        hvel = self.human_velocities(humans)
        pref = _goal_velocity(robot, slow_within=1.0)
        out = np.zeros((robot.shape[0], 2))
        for i in range(robot.shape[0]):
            sim = self._sim(i, robot[i], humans[i])
            sim.setAgentPosition(0, (float(robot[i, 0]), float(robot[i, 1])))
            sim.setAgentVelocity(0, (float(robot[i, 2]), float(robot[i, 3])))
            sim.setAgentPrefVelocity(0, (float(pref[i, 0]), float(pref[i, 1])))
            for j in range(humans.shape[1]):
                sim.setAgentPosition(j + 1, (float(humans[i, j, 0]), float(humans[i, j, 1])))
                sim.setAgentVelocity(j + 1, (float(hvel[i, j, 0]), float(hvel[i, j, 1])))
                sim.setAgentPrefVelocity(j + 1, (0.0, 0.0))
            sim.doStep()
            out[i] = sim.getAgentVelocity(0)
        return to_action(robot, out, self.kinematics, self.rotation_limit)


BASELINES = {"orca": OrcaPolicy, "straight": StraightPolicy}


def make_baseline(name: str, config: Mapping[str, Any], **kwargs) -> _Baseline:
    if name not in BASELINES:
        raise ValueError(f"policy must be one of {sorted(BASELINES)}, got {name!r}")
    if name == "straight":
        return StraightPolicy(config)
    return OrcaPolicy(config, **kwargs)

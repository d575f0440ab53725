"""Value-based agent: one-step lookahead over the discrete actions.

For every env the simulator's batched lookahead (``env.lookahead``) gives each
candidate action's next robot state, reward and done flag, and one predicted
next crowd (constant-velocity predictor by default: it uses only what the
robot observed). The value of a candidate is

    reward + gamma^(dt * v_pref) * V(next joint state)     (reward only when done)

CrowdNav does not mask terminal candidates (it adds the discounted value of a
state after a collision or at the goal); we take the reward only, since no
value follows the end of an episode. All candidates of all envs go through the
value network in one forward pass.

The agent keeps, per env, a tensor of the last ``history`` raw frames
(robot (N, k, 9), humans (N, k, H, D)); at an episode's first frame the buffer
is filled with copies of that frame. A candidate's state is the newest k-1
frames plus the candidate next frame.

``memory = False`` (the evaluator's ``--no-memory``; an ablation, never used
in training) fills the buffer with copies of the newest frame at every step,
as at an episode's first frame: the network then sees no motion but the
lookahead's predicted step, which measures what its memory is worth. The
learned predictor's tracks are kept, so only the network loses its history.

With ``predictor = "learned"`` the agent also keeps each human's observed
positions over the track predictor's history (``track`` (N, k, H, 2), float64,
restarted like the frame history) and passes the predictor's next positions
to the lookahead (``env.lookahead(predicted=...)``) in place of a built-in
prediction.

With ``predictor = "motion"`` (Belief-RL with a motion head only,
``belief.motion_loss`` > 0) the lookahead moves each human from its newest
observed position by the network's own motion head times the time step: the
head reads the same k observed frames as the value, so the prediction comes
from the network's memory and uses only what the robot observed. Under
``memory = False`` the head, too, sees only the newest frame.
"""

from __future__ import annotations

from contextlib import nullcontext
from typing import Any

import numpy as np
import torch

from prl_rs.policies.common import ValueNetwork
from prl_rs.policies.prl import PRL
from prl_rs.policies.state import StateTransform
from prl_rs.train.motion import goal_axis, out_of_axes

PREDICTORS = ("constant_velocity", "static", "oracle", "learned", "motion")
# The states the value was learned on (rl.value_states; train/memory.py has the views).
VALUE_STATES = ("observed", "lookahead", "afterstate")


def split_obs(env: Any, obs: Any) -> tuple[np.ndarray, np.ndarray]:
    """(robot (N, 9), humans (N, H, D)) from a dict/tuple observation or, if None, the env."""
    if obs is None:
        return np.asarray(env.robot_obs()), np.asarray(env.human_obs())
    if isinstance(obs, dict):
        return np.asarray(obs["robot"]), np.asarray(obs["humans"])
    robot, humans = obs
    return np.asarray(robot), np.asarray(humans)


class ValueAgent:
    """Greedy (or epsilon-greedy) lookahead agent over a value network.

    Stable API (used by the evaluator):

    * ``reset(num_envs)``: start new episodes in every env (clears frame history).
    * ``reset_envs(indices)``: those envs start new episodes at the next ``act``.
    * ``act(env, obs=None, episode_start=None) -> np.ndarray[int64] (N,)``: push the observation
      ``obs`` (``{"robot": (N, 9), "humans": (N, H, D)}``, a (robot, humans)
      tuple, or None to read ``env.robot_obs()/human_obs()``) into the frame
      history and choose an action index per env with ``env.lookahead``.
      Call it once per step, before stepping the env. Envs reported inactive by
      ``env.active()`` get action 0 and no network work. ``episode_start``
      (N,) bool marks the envs whose ``obs`` is the first of a new episode
      (their history restarts from it); by default the env's own
      ``episode_start`` attribute is used when it has one
      (``CrowdNavVectorEnv``, whose autoreset starts episodes inside ``step``).
    * ``last_attention``: for P-RL, np.ndarray (N, k) of the belief module's
      weights over the k frames (oldest first, the last one the chosen
      action's predicted next frame) behind the latest decision (rows of
      inactive envs are 0); None for the other policies.
    * ``env_config``: the simulator config the network was trained with.
    * ``memory``: True; False makes every step's frame history the newest frame
      repeated (an evaluation ablation: what the network's memory is worth).
    * ``track_predictor``: with ``predictor = "learned"``, the
      ``prl_rs.predict.model.TrackPredictor`` whose next positions the lookahead uses.
    * ``motion_positions(rows)``: with ``predictor = "motion"``, the next positions
      the lookahead uses (the network's motion head).
    * ``threads``: None (torch's current thread count), or an object whose
      ``timed(units)`` context manager sets torch's threads for one decision's
      scoring (``prl_rs.train.threads.ThreadChooser``; units = active envs).
      It sets only the speed: the actions do not depend on torch's thread count.
    """

    def __init__(
        self,
        network: ValueNetwork,
        env_config: dict[str, Any],
        gamma: float,
        predictor: str = "constant_velocity",
        policy: str = "",
        track_predictor: Any = None,
        value_states: str = "observed",
    ):
        if predictor not in PREDICTORS:
            raise ValueError(f"predictor must be one of {PREDICTORS}, got {predictor!r}")
        if value_states not in VALUE_STATES:
            raise ValueError(f"value_states must be one of {VALUE_STATES}, got {value_states!r}")
        if predictor == "motion" and getattr(network, "motion", None) is None:
            raise ValueError("predictor 'motion' needs a network with a motion head "
                             "(Belief-RL with belief.motion_loss > 0)")
        # "afterstate": the network's value of a candidate already holds the move's reward.
        self.afterstates = value_states == "afterstate"
        self.network = network
        self.policy = policy
        self.env_config = dict(env_config)
        self.gamma = float(gamma)
        self.time_step = float(env_config.get("time_step", 0.25))
        self.predictor = predictor
        self.transform = StateTransform(
            env_config.get("observability", "partial"), env_config.get("kinematics", "holonomic")
        )
        self.history = int(network.history)
        self.track_predictor = track_predictor
        self.track: np.ndarray | None = None  # (N, k, H, 2) observed positions, learned only
        self._radius: np.ndarray | None = None  # (N, H) observed radii of the newest frame
        self._newest: tuple[np.ndarray, np.ndarray] | None = None  # float64 (robot, humans)
        self.last_attention: np.ndarray | None = None
        self.threads: Any = None
        self.robot_hist: torch.Tensor | None = None
        self.human_hist: torch.Tensor | None = None
        self._fresh = np.zeros(0, dtype=bool)
        self.memory = True

    # ---- frame history -------------------------------------------------
    def reset(self, num_envs: int) -> None:
        self.robot_hist = None
        self.human_hist = None
        self.track = None
        self._fresh = np.ones(int(num_envs), dtype=bool)
        self.last_attention = None

    def reset_envs(self, indices) -> None:
        self._fresh[np.asarray(indices, dtype=np.int64)] = True

    def observe(self, robot: np.ndarray, humans: np.ndarray) -> None:
        """Append one observation per env to the frame history."""
        r = torch.as_tensor(robot, dtype=torch.float32)
        h = torch.as_tensor(humans, dtype=torch.float32)
        n = r.shape[0]
        if self._fresh.shape[0] != n:
            raise ValueError(f"agent was reset for {self._fresh.shape[0]} envs, got {n} rows")
        k = self.history
        if self.predictor == "learned":
            self._observe_track(np.asarray(humans, dtype=np.float64))
        if self.predictor == "motion":
            self._newest = (np.asarray(robot, dtype=np.float64),
                            np.asarray(humans, dtype=np.float64))
        if self.robot_hist is None or not self.memory:
            self.robot_hist = r[:, None].repeat(1, k, 1)
            self.human_hist = h[:, None].repeat(1, k, 1, 1)
        else:
            self.robot_hist = torch.cat([self.robot_hist[:, 1:], r[:, None]], dim=1)
            self.human_hist = torch.cat([self.human_hist[:, 1:], h[:, None]], dim=1)
            fresh = torch.as_tensor(self._fresh)
            if fresh.any():
                self.robot_hist[fresh] = r[fresh][:, None]
                self.human_hist[fresh] = h[fresh][:, None]
        self._fresh[:] = False

    def _observe_track(self, humans: np.ndarray) -> None:
        """Append the observed positions (N, H, 2) to the track history (fresh envs restart)."""
        if self.track_predictor is None:
            raise ValueError("predictor 'learned' needs a track predictor (agent.track_predictor)")
        pos = humans[..., :2]
        k = self.track_predictor.history
        if self.track is None:
            self.track = np.repeat(pos[:, None], k, axis=1)
        else:
            self.track = np.concatenate([self.track[:, 1:], pos[:, None]], axis=1)
            self.track[self._fresh] = pos[self._fresh][:, None]
        self._radius = humans[..., -1]

    def predicted_positions(self) -> np.ndarray:
        """(N, H, 2) the track predictor's next position of each human (current row order)."""
        if self.track is None:
            raise ValueError("no observation yet: call act (or observe) first")
        tracks = self.track.transpose(0, 2, 1, 3)  # (N, H, k, 2)
        return np.ascontiguousarray(self.track_predictor.predict_next(tracks, self._radius))

    @torch.no_grad()
    def motion_positions(self, rows: np.ndarray) -> np.ndarray:
        """(N, H, 2) float64 next positions of ``predictor = "motion"``: for the env rows
        ``rows``, each human's newest observed position plus the motion head's velocity
        (turned from the robot-centric axes into the world's) times the time step; the
        other rows' humans stay where they are (no decision is made for them)."""
        if self._newest is None:
            raise ValueError("no observation yet: call act (or observe) first")
        robot, humans = self._newest
        positions = np.array(humans[..., :2], dtype=np.float64)
        if rows.size:
            idx = torch.as_tensor(rows, dtype=torch.long)
            feats = self.transform(self.robot_hist[idx], self.human_hist[idx])
            vel = self.network.motions(feats).double()  # (n, H, 2), the head's axes
            world = out_of_axes(vel, goal_axis(torch.as_tensor(robot[rows])))
            positions[rows] += world.numpy() * self.time_step
        return positions

    def _lookahead(self, env: Any, rows: np.ndarray) -> dict:
        if self.predictor == "learned":
            return env.lookahead(predicted=self.predicted_positions())
        if self.predictor == "motion":
            return env.lookahead(predicted=self.motion_positions(rows))
        return env.lookahead(self.predictor)

    # ---- action choice ---------------------------------------------------
    @torch.no_grad()
    def q_values(self, env: Any, rows: np.ndarray) -> tuple[torch.Tensor, dict]:
        """Lookahead values (len(rows), A) for the given env rows (history already observed)."""
        look = self._lookahead(env, np.asarray(rows))
        idx = torch.as_tensor(rows, dtype=torch.long)
        next_robot = torch.as_tensor(look["next_robot"], dtype=torch.float32)[idx]
        reward = torch.as_tensor(look["reward"], dtype=torch.float32)[idx]
        done = torch.as_tensor(look["done"])[idx]
        humans = torch.as_tensor(look["humans"], dtype=torch.float32)[idx]
        cand = self.transform(next_robot, humans[:, None])  # (n, A, H, 13)
        hist_r = self.robot_hist[idx, 1:]
        hist_h = self.human_hist[idx, 1:]
        hist = self.transform(hist_r, hist_h)  # (n, k-1, H, 13)
        values = self.network.value_candidates(hist, cand)
        v_pref = self.robot_hist[idx, -1, 8]
        gbar = torch.pow(torch.tensor(self.gamma), self.time_step * v_pref)[:, None]
        if self.afterstates:  # the lookahead's sure ends keep their reward
            return torch.where(done, reward, values), look
        q = reward + torch.where(done, torch.zeros_like(values), gbar * values)
        return q, look

    def act(
        self,
        env: Any,
        obs: Any = None,
        epsilon: float | np.ndarray = 0.0,
        rng: np.random.Generator | None = None,
        episode_start: np.ndarray | None = None,
    ) -> np.ndarray:
        robot, humans = split_obs(env, obs)
        n = robot.shape[0]
        if self._fresh.shape[0] != n:
            raise ValueError(f"call reset({n}) before act: agent holds {self._fresh.shape[0]} envs")
        if episode_start is None:
            episode_start = getattr(env, "episode_start", None)
        if episode_start is not None:
            starts = np.asarray(episode_start, dtype=bool)
            if starts.shape != (n,):
                raise ValueError(f"episode_start must be a bool array of shape ({n},), "
                                 f"got shape {starts.shape}")
            self._fresh |= starts
        self.observe(robot, humans)
        has_active = hasattr(env, "active")
        active = np.asarray(env.active(), dtype=bool) if has_active else np.ones(n, bool)
        actions = np.zeros(n, dtype=np.int64)
        if rng is not None:
            # Drawn for every env every step, so the stream does not depend on which are active.
            explore = rng.random(n) < np.broadcast_to(np.asarray(epsilon, dtype=np.float64), (n,))
            random_actions = rng.integers(0, int(env.num_actions), size=n)
        rows = np.flatnonzero(active)
        attention = None
        if rows.size:
            with nullcontext() if self.threads is None else self.threads.timed(int(rows.size)):
                q, _ = self.q_values(env, rows)
            best = torch.argmax(q, dim=1).numpy()
            actions[rows] = best
            if rng is not None:
                actions = np.where(explore & active, random_actions, actions)
            weights = getattr(self.network, "last_attention", None)
            if isinstance(self.network, PRL) and weights is not None:
                attention = np.zeros((n, self.history), dtype=np.float32)
                chosen = torch.as_tensor(actions[rows])
                attention[rows] = weights[torch.arange(rows.size), chosen].numpy()
        self.last_attention = attention
        return actions

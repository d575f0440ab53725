"""``CrowdNavVectorEnv``: N episodes stepped together by the Rust batch (no subprocesses).

Follows gymnasium 1.x ``VectorEnv``. Autoreset is ``AutoresetMode.SAME_STEP``
by default: an env that ends is reset inside the same ``step`` and the returned
observation is the new episode's first one. The terminal observation of those
envs is in ``infos["final_obs"]`` as a *batched* dict of arrays
``{"robot": (N, 9), "humans": (N, H, D)}`` whose rows are meaningful where the
mask ``infos["_final_obs"]`` (N,) is true (gymnasium's own vector envs use an
object array there; batched arrays avoid per-env Python objects). The key is
only present in steps where some env ended.

With ``autoreset=False`` (``AutoresetMode.DISABLED``) an ended env is frozen
until ``reset(options={"reset_mask": mask})`` or a full ``reset``: later steps
ignore its action, reward 0, terminated = truncated = false, and
``infos["active"]`` is false for it.

Every array comes from Rust in one copy; ``infos`` holds only arrays:
``event`` (N,) uint8 codes of this step (0 running, 1 success, 2 collision,
3 timeout; for an env reset by autoreset, how its episode ended), ``dmin``
(N,) of this step, ``time`` (N,) seconds into the current episode (0 for an
env just reset; the ended episode's time is in its record, see
:meth:`CrowdNavVectorEnv.pop_episode_records`).

Episode starts: ``episode_start`` (N,) bool is true for the envs whose latest
observation is the first of an episode: every env after ``reset()``, the
masked ones after ``reset(options={"reset_mask": m})``, and, with autoreset,
those that ended in the last ``step`` (gymnasium's SAME_STEP convention: an
env with ``terminated | truncated`` returns its next episode's first
observation). Agents that keep a history of frames
(``prl_rs.policies.ValueAgent``) read it to restart that env's history.

Seeds: ``reset(seed=s)`` gives env i the seed ``s + i``; with autoreset, env
i's k-th later episode (k = 1, 2, ...) uses ``s + i + k*N``, so no two
episodes of the batch share a seed. ``reset(seed=[s_0, ..., s_{N-1}])`` sets
each env's seed; the autoreset seeds then continue from ``max(seeds) + 1`` in
the same interleaved way.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from prl_rs import _crowdsim
from prl_rs.envs.config import EnvSettings, action_space, observation_space

SEED_HIGH = 2**62  # drawn seeds leave room for the autoreset stream below 2**64


class CrowdNavVectorEnv(gymnasium.vector.VectorEnv):
    """N CrowdNav episodes in one Rust ``BatchEnv``.

    Args:
        num_envs: number of parallel episodes (>= 1).
        seed_start: seed of env 0 at the first ``reset()`` without a seed (None: drawn).
        num_threads: Rust worker threads (0 = all cores); results do not depend on it.
        autoreset: True for ``AutoresetMode.SAME_STEP``, False for ``DISABLED`` (frozen envs).
        action_type: "discrete" (actions int (N,)) or "continuous" (actions float (N, 2)).
        **config: the config fields of docs/interfaces.md.

    Beyond the gymnasium API: :meth:`lookahead`, :meth:`orca_actions`,
    :meth:`pop_episode_records`, :meth:`discrete_action_set`, and ``sim``, the
    underlying ``prl_rs._crowdsim.BatchEnv``.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        *,
        seed_start: int | None = None,
        num_threads: int = 0,
        autoreset: bool = True,
        action_type: str = "discrete",
        render_mode: str | None = None,
        **config: Any,
    ):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer):
            raise TypeError(f"num_envs must be an int, got {num_envs!r}")
        if num_envs <= 0:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if render_mode is not None:
            raise ValueError(
                "CrowdNavVectorEnv does not render; use CrowdNavEnv(render_mode='rgb_array')"
            )
        if seed_start is not None and (
            not isinstance(seed_start, int | np.integer) or seed_start < 0
        ):
            raise ValueError(f"seed_start must be a non-negative int or None, got {seed_start!r}")
        self.settings = EnvSettings.from_kwargs(action_type, **config)
        self.sim = _crowdsim.BatchEnv(self.settings.json, int(num_envs), int(num_threads))
        self.num_envs = int(num_envs)
        self.autoreset = bool(autoreset)
        self.metadata = {
            **self.metadata,
            "autoreset_mode": AutoresetMode.SAME_STEP if autoreset else AutoresetMode.DISABLED,
        }
        self.single_observation_space = observation_space(self.settings)
        self.single_action_space = action_space(self.settings, self.sim.num_actions)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._discrete = action_type == "discrete"
        self._seed_start = seed_start
        self._was_reset = False
        self.num_actions = int(self.sim.num_actions)
        self.episode_start = np.zeros(self.num_envs, dtype=bool)

    # gymnasium API -------------------------------------------------------

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if options:
            raise ValueError(
                f"unknown reset options {sorted(options)}; only 'reset_mask' is accepted"
            )
        int_seed = seed if isinstance(seed, int | np.integer) else None
        if int_seed is not None and int_seed < 0:
            raise ValueError(f"seed must be non-negative, got {seed}")
        # gymnasium's seeding takes Python ints only, and this env accepts numpy ones.
        super().reset(seed=None if int_seed is None else int(int_seed))
        seeds = self._episode_seeds(seed)
        indices = None if mask is None else self._mask_indices(mask)
        if indices is not None and not self._was_reset:
            # A partial first reset would leave envs never reset (and autoreset unset).
            if len(indices) < self.num_envs:
                raise ValueError("reset_mask: the first reset must reset every env")
            mask = indices = None
        if indices is not None:
            self.sim.reset_envs(indices, seeds[indices])
            self.episode_start = np.zeros(self.num_envs, dtype=bool)
            self.episode_start[indices] = True
        else:
            self.sim.reset(seeds)
            self.episode_start = np.ones(self.num_envs, dtype=bool)
        if self.autoreset and mask is None:
            # Later episodes continue above every seed used so far (see the module docs).
            # Modulo 2**64: the Rust seed streams wrap there too.
            self.sim.set_autoreset((int(seeds.max()) + 1) % 2**64, 1)
        elif not self.autoreset:
            self.sim.disable_autoreset()
        self._was_reset = True
        obs = {"robot": self.sim.robot_obs(), "humans": self.sim.human_obs()}
        return obs, {"seed": self.sim.seeds()}

    def step(self, actions: Any):
        if not self._was_reset:
            raise RuntimeError("step() called before reset()")
        if not isinstance(actions, np.ndarray):
            actions = np.asarray(actions)
        if self._discrete:
            self.sim.step_discrete(actions)
        else:
            self.sim.step_continuous(actions)
        robot, humans, reward, terminated, truncated, event, dmin = self.sim.step_outputs()
        infos: dict[str, Any] = {"event": event, "dmin": dmin, "time": self.sim.time()}
        if self.autoreset:
            ended = terminated | truncated
            self.episode_start = np.asarray(ended, dtype=bool).copy()
            if ended.any():
                infos["final_obs"] = {
                    "robot": self.sim.final_robot_obs(),
                    "humans": self.sim.final_human_obs(),
                }
                infos["_final_obs"] = ended
        else:
            self.episode_start = np.zeros(self.num_envs, dtype=bool)
            infos["active"] = self.sim.active()
        return {"robot": robot, "humans": humans}, reward, terminated, truncated, infos

    def close_extras(self, **kwargs: Any) -> None:
        pass

    # Beyond gymnasium ----------------------------------------------------

    def lookahead(
        self, predictor: str | None = None, candidates: np.ndarray | None = None,
        predicted: np.ndarray | None = None,
    ) -> dict[str, np.ndarray]:
        """Simulate every candidate action one step ahead in every env, without changing state.

        predictor: "constant_velocity" (the default: humans keep the velocity estimated from
        the last two observed frames), "static" (humans stand still) or "oracle" (the true
        ORCA step, which uses what the robot cannot observe: a reference only).
        predicted: (N, H, 2) the humans' next positions from the caller instead (a learned
        predictor; row j of env k = the human in row j of env k's current observation);
        leave ``predictor`` out then.
        candidates: None for the discrete action set, or (A, 2) continuous commands.
        Returns ``next_robot`` (N, A, 9), ``reward`` (N, A), ``done`` (N, A) bool and
        ``humans`` (N, H, D) the predicted next human observation (shared by all candidates).
        """
        if candidates is not None and not isinstance(candidates, np.ndarray):
            candidates = np.asarray(candidates, dtype=np.float64)
        return self.sim.lookahead(predictor, candidates, predicted)

    def orca_actions(self, safety_space: float = 0.15, source: str = "finite_difference") -> np.ndarray:
        """(N, 2) continuous commands of the ORCA demonstrator for every env's robot.

        source: "finite_difference" (default) plans with velocities estimated from the
        observed positions; "oracle" with the humans' true velocities (CrowdNav's ORCA
        robot; reference only under partial observability).
        """
        return self.sim.orca_actions(float(safety_space), source)

    def pop_episode_records(self) -> dict[str, np.ndarray]:
        """Columns (equal-length arrays) of the episodes finished since the last call:
        env_index, seed, event, time, path_length, min_separation, discomfort_steps, steps,
        discounted_return. Records wait in Rust (about 64 bytes each) until popped, in a
        bounded buffer that keeps the newest max(4096, num_envs), so a job that never pops
        them keeps flat memory; ``sim.records_dropped`` counts the ones it lost. To keep every
        record between pops, call ``sim.set_record_capacity(None)`` (or pass a larger bound)."""
        return self.sim.take_finished()

    def discrete_action_set(self) -> np.ndarray:
        """(num_actions, 2): the discrete actions as continuous commands."""
        return self.sim.discrete_actions()

    # helpers -------------------------------------------------------------

    def _episode_seeds(self, seed: int | list[int] | np.ndarray | None) -> np.ndarray:
        n = self.num_envs
        if seed is None:
            if self._seed_start is not None and not self._was_reset:
                base = int(self._seed_start)
            else:
                base = int(self.np_random.integers(0, SEED_HIGH))
            return np.arange(base, base + n, dtype=np.uint64)
        if isinstance(seed, bool):
            raise TypeError("seed must be an int, a sequence of ints or None, got a bool")
        if isinstance(seed, int | np.integer):
            if seed < 0:
                raise ValueError(f"seed must be non-negative, got {seed}")
            if int(seed) + n > 2**64:
                raise ValueError(f"seed + num_envs - 1 must be below 2**64, got seed = {seed}")
            return np.arange(int(seed), int(seed) + n, dtype=np.uint64)
        seeds = np.asarray(seed)
        if seeds.dtype.kind not in "iu":
            raise TypeError(f"seed must be an int or a sequence of ints, got dtype {seeds.dtype}")
        if seeds.shape != (n,):
            raise ValueError(
                f"seed must be an int or a sequence of num_envs = {n} ints, got shape {seeds.shape}"
            )
        if (seeds < 0).any():
            raise ValueError("seeds must be non-negative")
        return seeds.astype(np.uint64)

    def _mask_indices(self, mask: Any) -> np.ndarray:
        mask = np.asarray(mask)
        if mask.dtype != np.bool_ or mask.shape != (self.num_envs,):
            raise ValueError(f"reset_mask must be a bool array of shape ({self.num_envs},)")
        return np.flatnonzero(mask)

"""Run a policy over a list of seeded test cases in one batched simulator.

All cases step together in one ``prl_rs._crowdsim.BatchEnv`` (num_envs =
number of cases, or chunks of ``chunk`` cases) with autoreset off: an env that
has ended is frozen (docs/interfaces.md), so the loop steps until no env is
active. Per-episode records are accumulated here in Python from the per-step
buffers (reward, event, dmin, robot position), which gives every metric in
``metrics.py`` including the per-step danger statistics.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from prl_rs.evaluate.metrics import RUNNING

# CrowdNav's test seeds: case i uses seed 1000 + i.
TEST_SEED_OFFSET = 1000
DEFAULT_CASES = 500
DEFAULT_GAMMA = 0.9


class Policy(Protocol):
    """What the runner needs from a policy (learned agent or baseline)."""

    def reset(self, num_envs: int) -> None: ...

    def act(self, env: Any, obs: dict[str, np.ndarray]) -> np.ndarray: ...


def case_seeds(cases: int = DEFAULT_CASES, offset: int = 0) -> list[int]:
    """Seeds of test cases offset .. offset+cases-1 (case i -> seed 1000 + i)."""
    if cases <= 0:
        raise ValueError(f"cases must be positive, got {cases}")
    if offset < 0:
        raise ValueError(f"offset must be non-negative, got {offset}")
    return [TEST_SEED_OFFSET + offset + i for i in range(cases)]


@dataclass
class Trace:
    """Per-step positions of one episode, for animations (frame 0 = reset)."""

    seed: int
    robot: list[np.ndarray] = field(default_factory=list)  # (2,) per frame
    humans: list[np.ndarray] = field(default_factory=list)  # (H, 2) per frame
    attention: list[np.ndarray | None] = field(default_factory=list)  # per decision
    goal: np.ndarray | None = None
    robot_radius: float = 0.3
    human_radii: np.ndarray | None = None
    event: int = RUNNING
    time_step: float = 0.25


def make_batch_env(config: Mapping[str, Any], num_envs: int, num_threads: int = 0):
    from prl_rs import _crowdsim

    if not hasattr(_crowdsim, "BatchEnv"):
        raise RuntimeError(
            "prl_rs._crowdsim has no BatchEnv: rebuild the extension (maturin develop --release)"
        )
    return _crowdsim.BatchEnv(dict(config), num_envs, num_threads)


def observe(env, num_envs: int) -> tuple[np.ndarray, np.ndarray]:
    """(robot (N, 9), humans (N, H, D)) as float64 arrays."""
    robot = np.asarray(env.robot_obs(), dtype=np.float64).reshape(num_envs, 9)
    humans = np.asarray(env.human_obs(), dtype=np.float64)
    if humans.ndim != 3:
        humans = humans.reshape(num_envs, -1, _human_dim(env, humans, num_envs))
    return robot, humans


def _human_dim(env, humans: np.ndarray, num_envs: int) -> int:
    dim = getattr(env, "human_dim", None)
    dim = dim() if callable(dim) else dim
    if dim:
        return int(dim)
    raise ValueError(f"cannot infer human observation width from shape {humans.shape}")


def _human_radius_column(humans: np.ndarray) -> int:
    # partial: [px, py, theta, r]; full: [px, py, vx, vy, r]
    return humans.shape[-1] - 1


def _step(env, actions: np.ndarray) -> None:
    actions = np.asarray(actions)
    if np.issubdtype(actions.dtype, np.integer):
        env.step_discrete(np.ascontiguousarray(actions, dtype=np.uint32))
    else:
        env.step_continuous(np.ascontiguousarray(actions, dtype=np.float64).reshape(-1, 2))


def run_cases(
    policy: Policy,
    config: Mapping[str, Any],
    seeds: Sequence[int],
    *,
    gamma: float = DEFAULT_GAMMA,
    chunk: int | None = None,
    num_threads: int = 0,
    trace_seeds: Sequence[int] = (),
    env_factory=make_batch_env,
) -> tuple[list[dict[str, Any]], dict[int, Trace]]:
    """Run every seed once; return episode records and traces of trace_seeds."""
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds is empty: no test cases to run")
    if not 0.0 < gamma <= 1.0:
        raise ValueError(f"gamma must lie in (0, 1], got {gamma}")
    chunk = len(seeds) if chunk is None else int(chunk)
    if chunk <= 0:
        raise ValueError(f"chunk must be positive, got {chunk}")
    records: list[dict[str, Any]] = []
    traces: dict[int, Trace] = {}
    wanted = set(int(s) for s in trace_seeds)
    for start in range(0, len(seeds), chunk):
        part = seeds[start : start + chunk]
        recs, trs = _run_chunk(policy, config, part, gamma, num_threads, wanted, env_factory)
        records.extend(recs)
        traces.update(trs)
    return records, traces


def _run_chunk(policy, config, seeds, gamma, num_threads, wanted, env_factory):
    n = len(seeds)
    env = env_factory(config, n, num_threads)
    env.reset(np.asarray(seeds, dtype=np.uint64))
    policy.reset(n)
    dt = float(config.get("time_step", 0.25))
    time_limit = float(config.get("time_limit", 25.0))
    discomfort = float(config.get("discomfort_dist", 0.2))
    max_steps = math.ceil(time_limit / dt) + 2

    robot, humans = observe(env, n)
    v_pref = robot[:, 8].copy()
    active = np.ones(n, dtype=bool)
    steps = np.zeros(n, dtype=np.int64)
    event = np.zeros(n, dtype=np.int64)
    ret = np.zeros(n)
    path = np.zeros(n)
    min_sep = np.full(n, np.inf)
    danger = np.zeros(n, dtype=np.int64)
    danger_sum = np.zeros(n)

    traces = {}
    for i, s in enumerate(seeds):
        if s in wanted:
            tr = Trace(
                seed=s, goal=robot[i, 5:7].copy(), robot_radius=float(robot[i, 7]), time_step=dt
            )
            tr.human_radii = humans[i, :, _human_radius_column(humans)].copy()
            tr.robot.append(robot[i, :2].copy())
            tr.humans.append(humans[i, :, :2].copy())
            traces[i] = tr

    for _ in range(max_steps):
        if not active.any():
            break
        actions = policy.act(env, {"robot": robot, "humans": humans})
        attention = getattr(policy, "last_attention", None)
        for i, tr in traces.items():
            if active[i]:
                tr.attention.append(None if attention is None else np.asarray(attention[i]).copy())
        prev_pos = robot[:, :2].copy()
        _step(env, actions)
        robot, humans = observe(env, n)
        reward = np.asarray(env.reward(), dtype=np.float64)
        ev = np.asarray(env.event(), dtype=np.int64)
        dmin = np.asarray(env.dmin(), dtype=np.float64)

        a = active
        # CrowdNav's discount: γ^(t·Δt·v_pref) for the t-th reward (t from 0).
        ret[a] += np.power(gamma, steps[a] * dt * v_pref[a]) * reward[a]
        steps[a] += 1
        path[a] += np.linalg.norm(robot[a, :2] - prev_pos[a], axis=1)
        min_sep[a] = np.minimum(min_sep[a], dmin[a])
        # A danger step is a step that did not end the episode with dmin below the
        # discomfort distance (CrowdNav's Danger info).
        d = a & (ev == RUNNING) & (dmin < discomfort)
        danger[d] += 1
        danger_sum[d] += dmin[d]
        for i, tr in traces.items():
            if a[i]:
                tr.robot.append(robot[i, :2].copy())
                tr.humans.append(humans[i, :, :2].copy())
        ended = a & (ev != RUNNING)
        event[ended] = ev[ended]
        active = a & ~ended
    if active.any():
        stuck = [seeds[i] for i in np.flatnonzero(active)]
        raise RuntimeError(f"episodes with seeds {stuck[:10]} did not end within {max_steps} steps")

    records = []
    for i, s in enumerate(seeds):
        records.append(
            {
                "seed": s,
                "event": int(event[i]),
                "time": float(steps[i] * dt),
                "steps": int(steps[i]),
                "discounted_return": float(ret[i]),
                "path_length": float(path[i]),
                "min_separation": float(min_sep[i]),
                "danger_steps": int(danger[i]),
                "danger_dmin_sum": float(danger_sum[i]),
            }
        )
    out_traces = {}
    for i, tr in traces.items():
        tr.event = int(event[i])
        out_traces[tr.seed] = tr
    return records, out_traces

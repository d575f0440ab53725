"""Environment throughput through the Python API (a script, not a test).

Measures
* ``gymnasium.make("prl_rs/CrowdNav-v0")``: one env with gymnasium's default
  wrappers (order enforcing, passive checker), random discrete actions, reset
  on episode end;
* ``CrowdNavVectorEnv`` with 1, 16, 64, 256 envs (same-step autoreset), random
  discrete actions;
* the raw ``_crowdsim.BatchEnv`` at the same sizes (step + reading all
  outputs, no gymnasium), to separate Rust time from Python overhead.

Actions are drawn up front (numpy, then cycled) so the loop measures the env,
not the sampler. Prints JSON and writes it to ``--out`` if given.

    python benchmarks/bench_env.py --seconds 3 --out bench.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import gymnasium
import numpy as np

import prl_rs
from prl_rs import _crowdsim
from prl_rs.envs import CrowdNavVectorEnv

ACTION_POOL = 4096  # pre-drawn actions, cycled


REPEATS = 3  # measuring windows per case; the median is reported (the machine is shared)


def _window(step, seconds: float, batch: int, offset: int) -> tuple[int, float]:
    calls, start = 0, time.perf_counter()
    while True:
        for _ in range(batch):
            step(offset + calls)
            calls += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return calls, elapsed


def _timed(step, seconds: float, batch: int = 256) -> dict:
    """Warm up, then ``REPEATS`` windows of ``seconds / REPEATS`` each calling ``step(i)``.

    Returns calls per second: the median window and the best one."""
    _window(step, min(0.3, seconds / REPEATS), batch, 0)
    rates, total = [], 0
    for _ in range(REPEATS):
        calls, elapsed = _window(step, seconds / REPEATS, batch, total)
        total += calls
        rates.append(calls / elapsed)
    rates.sort()
    return {"calls": total, "median": rates[len(rates) // 2], "best": rates[-1]}


def _entry(name: str, num_envs: int, timing: dict, **extra) -> dict:
    return {
        "name": name,
        "num_envs": num_envs,
        **extra,
        "steps": timing["calls"],
        "env_steps_per_s": round(timing["median"] * num_envs),
        "env_steps_per_s_best": round(timing["best"] * num_envs),
        "us_per_step": round(1e6 / timing["median"], 2),
    }


def bench_single(seconds: float, seed: int) -> dict:
    env = gymnasium.make("prl_rs/CrowdNav-v0")
    env.reset(seed=seed)
    actions = np.random.default_rng(seed).integers(0, 81, ACTION_POOL).tolist()
    episodes = 0

    def step(i: int) -> None:
        nonlocal episodes
        _, _, terminated, truncated, _ = env.step(actions[i % ACTION_POOL])
        if terminated or truncated:
            episodes += 1
            env.reset()

    timing = _timed(step, seconds)
    return _entry("gymnasium.make single env", 1, timing, episodes=episodes)


def bench_vector(num_envs: int, seconds: float, seed: int, num_threads: int) -> dict:
    env = CrowdNavVectorEnv(num_envs, num_threads=num_threads)
    env.reset(seed=seed)
    pool = max(1, ACTION_POOL // num_envs)
    actions = np.random.default_rng(seed).integers(0, 81, (pool, num_envs))

    def step(i: int) -> None:
        env.step(actions[i % pool])

    timing = _timed(step, seconds, batch=16)
    # The batch keeps only the newest records (issue 13); it counts the ones it dropped.
    episodes = len(env.pop_episode_records()["seed"]) + env.sim.records_dropped
    return _entry(
        "CrowdNavVectorEnv", num_envs, timing, num_threads=env.sim.num_threads, episodes=episodes
    )


def bench_raw(num_envs: int, seconds: float, seed: int, num_threads: int) -> dict:
    sim = _crowdsim.BatchEnv({}, num_envs, num_threads)
    sim.reset(list(range(seed, seed + num_envs)))
    sim.set_autoreset(seed + num_envs, 1)
    pool = max(1, ACTION_POOL // num_envs)
    actions = np.random.default_rng(seed).integers(0, 81, (pool, num_envs))

    def step(i: int) -> None:
        sim.step_discrete(actions[i % pool])
        sim.step_outputs()

    timing = _timed(step, seconds, batch=16)
    return _entry(
        "_crowdsim.BatchEnv (no gymnasium)", num_envs, timing, num_threads=sim.num_threads
    )


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--seconds", type=float, default=3.0, help="measuring time per case, split in 3 windows"
    )
    p.add_argument(
        "--sizes", type=int, nargs="+", default=[1, 16, 64, 256], help="vector env sizes"
    )
    p.add_argument("--num-threads", type=int, default=0, help="Rust threads (0 = all cores)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-raw", action="store_true", help="skip the raw BatchEnv cases")
    p.add_argument("--out", help="also write the JSON here")
    args = p.parse_args(argv)
    if args.seconds <= 0:
        p.error("--seconds must be > 0")
    if any(n <= 0 for n in args.sizes):
        p.error("--sizes must be >= 1")

    results = [bench_single(args.seconds, args.seed)]
    results += [bench_vector(n, args.seconds, args.seed, args.num_threads) for n in args.sizes]
    if not args.no_raw:
        results += [bench_raw(n, args.seconds, args.seed, args.num_threads) for n in args.sizes]
    report = {
        "benchmark": "prl_rs env throughput (default config: 5 humans, circle crossing, partial)",
        "prl_rs": prl_rs.__version__,
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "gymnasium": gymnasium.__version__,
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
        "seconds_per_case": args.seconds,
        "windows_per_case": REPEATS,
        "note": "env_steps_per_s is the median window, env_steps_per_s_best the fastest one",
        "results": results,
    }
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")
    return report


if __name__ == "__main__":
    main()

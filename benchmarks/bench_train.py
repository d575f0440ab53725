"""Training throughput: batched lookahead decisions, RL rollout episodes and gradient steps.

    python benchmarks/bench_train.py [--policies sarl prl] [--envs 32] [--threads 2] [--out FILE]

Prints (and optionally writes) JSON. Decisions: one ``agent.act`` over N envs
(the simulator's lookahead of 81 actions per env, then one value-network
forward pass over N*81 candidates); "decisions_per_s" counts env decisions.
Episodes: synchronous rounds of N episodes at epsilon 0.5 without learning.
Gradient steps: batch 100 from a replay memory filled by those rounds,
with TD targets from the target network.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np
import torch

from prl_rs.train import rollout
from prl_rs.train.config import build_config
from prl_rs.train.trainer import Trainer, make_env


def bench_policy(policy: str, envs: int, threads: int, humans: int, tmp: str) -> dict:
    cfg, _ = build_config("paper", [
        "train.progress=false", f"train.torch_threads={threads}", f"train.sim_threads={threads}",
        f"env.num_humans={humans}", f"train.parallel_envs={envs}",
    ])
    tr = Trainer(policy, cfg, f"{tmp}/{policy}")
    tr.phase = "rl"
    env = make_env(tr.env_cfg, envs, threads)
    agent = tr.agent
    tr.model.eval()

    # Decisions: the first steps of fresh episodes (all envs active).
    env.reset(np.arange(envs) + 10_000)
    agent.reset(envs)
    agent.act(env, None)  # warm-up
    calls, t0 = 0, time.perf_counter()
    look_time = 0.0
    while time.perf_counter() - t0 < 3.0:
        env.reset(np.arange(envs) + 10_000 + calls)
        agent.reset(envs)
        t1 = time.perf_counter()
        env.lookahead(agent.predictor)
        look_time += time.perf_counter() - t1
        agent.act(env, None)
        calls += 1
    dt = time.perf_counter() - t0
    per_call = dt / calls

    # Episodes at epsilon 0.5 (rollout only).
    rng = np.random.default_rng(0)
    rounds, eps_done, steps = 0, 0, 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < 8.0 or rounds == 0:
        def step(robot, humans):
            env.step_discrete(agent.act(env, (robot, humans), epsilon=0.5, rng=rng))
        seeds = 20_000 + rounds * envs + np.arange(envs)
        rnd = rollout.run_round(env, seeds, step, tr.max_steps)
        tr_ = rollout.transitions(rnd, tr.history, tr.gamma, tr.time_step)
        tr.memory.push(tr_.states, tr_.next_frames, tr_.rewards, tr_.discounts)
        rounds += 1
        eps_done += envs
        steps += rnd.frames.shape[0] - 1
    ep_time = time.perf_counter() - t0

    # Gradient steps.
    tr.model.train()
    for _ in range(5):
        tr._gradient_step(tr.memory.sample(100, tr.rng))
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < 3.0:
        tr._gradient_step(tr.memory.sample(100, tr.rng))
        n += 1
    g_time = time.perf_counter() - t0
    return {
        "policy": policy,
        "envs": envs,
        "ms_per_batched_decision": 1e3 * per_call,
        "ms_lookahead_in_sim": 1e3 * look_time / calls,
        "decisions_per_s": envs * calls / dt,
        "rl_episodes_per_s": eps_done / ep_time,
        "rl_round_steps_mean": steps / rounds,
        "gradient_steps_per_s": n / g_time,
        "ms_per_gradient_step": 1e3 * g_time / n,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policies", nargs="+", default=["sarl", "prl"])
    p.add_argument("--envs", type=int, default=32)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--humans", type=int, default=5)
    p.add_argument("--out", default=None)
    args = p.parse_args()
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        results = [bench_policy(pol, args.envs, args.threads, args.humans, tmp)
                   for pol in args.policies]
    report = {
        "machine": platform.processor() or platform.machine(),
        "torch": torch.__version__,
        "threads": args.threads,
        "humans": args.humans,
        "results": results,
    }
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()

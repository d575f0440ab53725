"""Training throughput: batched lookahead decisions, RL rollout episodes, gradient
steps, and the wall time of a cut-down paper schedule.

    python benchmarks/bench_train.py [--policies cadrl lstm_rl sarl prl] [--envs 32]
        [--threads 2] [--schedule] [--fixed-threads] [--schedule-code DIR] [--out FILE]

Prints (and optionally writes) JSON. Decisions: one ``agent.act`` over N envs
(the simulator's lookahead of 81 actions per env, then one value-network
forward pass over N*81 candidates); "decisions_per_s" counts env decisions.
Episodes: synchronous rounds of N episodes at epsilon 0.5 without learning.
Gradient steps: batch 100 from a replay memory filled by those rounds, with
TD targets from the target network, on both update paths: ``fast``
(``train.fast_updates = true``: cached features, a round's targets in one
pass, ``train.grad_workers`` data-parallel workers) and ``per_step`` (the
path before 2026-12-15: features and targets recomputed at every step, torch's
own intra-op threads). ``--schedule`` also times ``python -m prl_rs.train``
on the paper config cut to 200 imitation episodes x 5 epochs + 320 RL
episodes, for each policy, on both paths, and the fast path with
``train.adaptive_threads = false`` ("fast_fixed_threads": rollout scoring and
TD targets always at ``--threads``; ``--fixed-threads`` times only that pair);
``--schedule-code DIR`` runs the
same schedule with another checkout's ``python/`` directory first on the
path (e.g. a worktree of an older commit: ``git worktree add /tmp/old REV``
and copy this build's extension into it), so old and new code are measured
in one sitting.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from prl_rs.train import rollout
from prl_rs.train.config import build_config
from prl_rs.train.identity import environment
from prl_rs.train.trainer import Trainer, make_env

CUT_SCHEDULE = ["il.episodes=200", "il.epochs=5", "rl.episodes=320"]


def gradient_steps_per_s(tr: Trainer, seconds: float = 3.0) -> float:
    """Steps of batch 100 per second on the trainer's update path (targets included)."""
    rc = tr.cfg["rl"]
    tr.model.train()
    with tr._step_threads():
        for _ in range(5):
            tr._gradient_step(tr.memory.sample(100, tr.rng))
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        if tr.fast:  # as in a round: the targets of 32 steps at once, then the steps
            batches = tr.memory.sample_many(32, rc["batch_size"], tr.rng)
            targets = tr._round_targets(batches)
            with tr._step_threads():
                for b, t in zip(batches, targets, strict=True):
                    tr._gradient_step(b, t)
            n += 32
        else:
            tr._gradient_step(tr.memory.sample(100, tr.rng))
            n += 1
    return n / (time.perf_counter() - t0)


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
    rounds, eps_done, steps_total = 0, 0, 0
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
        steps_total += rnd.frames.shape[0] - 1
    ep_time = time.perf_counter() - t0

    # Gradient steps on both paths, over the same replay contents.
    steps = {"fast": gradient_steps_per_s(tr)}
    slow_cfg, _ = build_config("paper", [
        "train.progress=false", f"train.torch_threads={threads}", f"train.sim_threads={threads}",
        f"env.num_humans={humans}", f"train.parallel_envs={envs}", "train.fast_updates=false",
    ])
    slow = Trainer(policy, slow_cfg, f"{tmp}/{policy}-per-step")
    n = len(tr.memory)
    slow.memory.push(tr.memory.states[:n], tr.memory.next_frames[:n], tr.memory.rewards[:n],
                     tr.memory.discounts[:n])
    steps["per_step"] = gradient_steps_per_s(slow)
    return {
        "policy": policy,
        "envs": envs,
        "ms_per_batched_decision": 1e3 * per_call,
        "ms_lookahead_in_sim": 1e3 * look_time / calls,
        "decisions_per_s": envs * calls / dt,
        "rl_episodes_per_s": eps_done / ep_time,
        "rl_round_steps_mean": steps_total / rounds,
        "gradient_steps_per_s": steps,
        "gradient_speedup": steps["fast"] / steps["per_step"],
    }


def schedule_wall_time(policy: str, threads: int, sets: list[str], code: str | None) -> float:
    """Seconds of ``python -m prl_rs.train`` on the cut-down paper schedule."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "prl_rs.train", "--policy", policy, "--config", "paper",
               "--out", f"{tmp}/run", "--no-progress"]
        for item in [*CUT_SCHEDULE, f"train.torch_threads={threads}",
                     f"train.sim_threads={threads}", *sets]:
            cmd += ["--set", item]
        env = dict(os.environ)
        if code:
            env["PYTHONPATH"] = str(Path(code) / "python")
        t0 = time.perf_counter()
        subprocess.run(cmd, env=env, check=True, capture_output=True)
        return time.perf_counter() - t0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policies", nargs="+", default=["cadrl", "lstm_rl", "sarl", "prl"],
                   help="value networks to measure (default: all four)")
    p.add_argument("--envs", type=int, default=32, help="envs per rollout round (default 32)")
    p.add_argument("--threads", type=int, default=2, help="torch and simulator threads")
    p.add_argument("--humans", type=int, default=5, help="humans per episode")
    p.add_argument("--no-steps", action="store_true", help="skip the throughput measurements")
    p.add_argument("--schedule", action="store_true",
                   help="also time the cut-down paper schedule on both update paths")
    p.add_argument("--schedule-code", default=None, metavar="DIR",
                   help="also time the schedule with DIR/python first on PYTHONPATH (old code)")
    p.add_argument("--fixed-threads", action="store_true",
                   help="time the schedule's fast path with and without "
                        "train.adaptive_threads only (implied by --schedule)")
    p.add_argument("--out", default=None, help="write the JSON report here too")
    args = p.parse_args()

    load_at_start = os.getloadavg()
    results = []
    if not args.no_steps:
        with tempfile.TemporaryDirectory() as tmp:
            results = [bench_policy(pol, args.envs, args.threads, args.humans, tmp)
                       for pol in args.policies]
    schedule = {}
    if args.schedule or args.schedule_code or args.fixed_threads:
        for pol in args.policies:
            row = {}
            if args.schedule_code:
                row["old_code"] = schedule_wall_time(pol, args.threads, [], args.schedule_code)
            if args.schedule:
                row["per_step"] = schedule_wall_time(pol, args.threads,
                                                     ["train.fast_updates=false"], None)
                row["fast"] = schedule_wall_time(pol, args.threads, [], None)
            if args.schedule or args.fixed_threads:
                # Rollout scoring and TD targets at torch_threads always (before 2026-12-17).
                row["fast_fixed_threads"] = schedule_wall_time(
                    pol, args.threads, ["train.adaptive_threads=false"], None)
                if not args.schedule:
                    row["fast"] = schedule_wall_time(pol, args.threads, [], None)
            schedule[pol] = row
            print(json.dumps({pol: row}), flush=True)
    report = {
        "machine": platform.processor() or platform.machine(),
        "environment": environment(),  # the same record as a run's run_info.json
        "threads": args.threads,
        "humans": args.humans,
        "load_average_at_start": load_at_start,
        "load_average_at_end": os.getloadavg(),
        "results": results,
        "schedule_s": schedule,
    }
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()

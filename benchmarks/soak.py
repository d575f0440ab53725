"""Soak: resident memory of long runs (a benchmark script, not a timed test).

Runs each case in a fresh Python process, as a user's long job would, and
samples its resident set size (``/proc/self/statm``) and the number of live
Python heap blocks (``sys.getallocatedblocks``) at evenly spaced points:

* ``single``: ``gymnasium.make("prl_rs/CrowdNav-v0")`` (default wrappers),
  random discrete actions, ``reset()`` at each episode end;
* ``vector``: ``CrowdNavVectorEnv(num_envs=64)`` (same-step autoreset), random
  discrete actions, episode records never popped (issue 13: they used to pile
  up in Rust, about 0.7 MiB per million env-steps);
* ``train``: the ``Trainer`` (prl_rs.train.trainer) with a small config for
  many RL rounds (no validation; the replay memory is small so that it is full
  early and its pages do not count as growth).

"start" is the first sample after a tenth of the run (imports, buffers and
allocator pools settle first); "slope" is the least-squares growth over the
samples from there on. Prints a table and writes JSON to ``--out``.

    python benchmarks/soak.py                      # all cases, default lengths
    python benchmarks/soak.py --cases vector --vector-steps 2e6   # quick look
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from prl_rs.train.identity import environment

PAGE = os.sysconf("SC_PAGE_SIZE")
ACTION_POOL = 4096  # pre-drawn random actions, cycled (the sampler is not what is soaked)
WARMUP_FRACTION = 0.1


def rss_mib() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * PAGE / 2**20


class Sampler:
    """Samples (progress, seconds, RSS MiB, Python heap blocks) at `count` even points."""

    def __init__(self, total: float, count: int):
        self.total, self.count = total, count
        self.next = 0
        self.t0 = time.perf_counter()
        self.rows: list[list[float]] = []

    def due(self, done: float) -> bool:
        return done >= self.next * self.total / self.count

    def take(self, done: float) -> None:
        self.rows.append([float(done), round(time.perf_counter() - self.t0, 2),
                          round(rss_mib(), 3), sys.getallocatedblocks()])
        self.next += 1


# ---- the cases (each runs in its own process) ------------------------------------

def soak_single(steps: int, samples: int) -> dict:
    import gymnasium

    import prl_rs  # noqa: F401  (registers the env)

    env = gymnasium.make("prl_rs/CrowdNav-v0")
    actions = [int(a) for a in np.random.default_rng(0).integers(0, 81, ACTION_POOL)]
    env.reset(seed=0)
    s = Sampler(steps, samples)
    episodes = 0
    for i in range(steps):
        if s.due(i):
            s.take(i)
        _, _, term, trunc, _ = env.step(actions[i % ACTION_POOL])
        if term or trunc:
            episodes += 1
            env.reset()
    s.take(steps)
    return {"unit": "env_steps", "samples": s.rows, "episodes": episodes}


def soak_vector(steps: int, samples: int, num_envs: int = 64) -> dict:
    from prl_rs.envs import CrowdNavVectorEnv

    env = CrowdNavVectorEnv(num_envs)
    pool = np.random.default_rng(0).integers(0, 81, (ACTION_POOL, num_envs))
    env.reset(seed=0)
    calls = steps // num_envs
    s = Sampler(calls * num_envs, samples)
    episodes = 0
    for i in range(calls):
        if s.due(i * num_envs):
            s.take(i * num_envs)
        _, _, term, trunc, _ = env.step(pool[i % ACTION_POOL])
        episodes += int((term | trunc).sum())
    s.take(calls * num_envs)
    dropped = getattr(env.sim, "records_dropped", None)  # None on builds before issue 13
    return {"unit": "env_steps", "samples": s.rows, "episodes": episodes, "num_envs": num_envs,
            "records_dropped": dropped}


def soak_train(rounds: int, samples: int, policy: str) -> dict:
    from prl_rs.train.config import build_config
    from prl_rs.train.trainer import Trainer

    envs = 16
    sets = [
        "train.progress=false", "train.torch_threads=1", "train.sim_threads=1",
        f"train.parallel_envs={envs}", "train.checkpoint_every_rounds=25",
        "il.episodes=32", "il.epochs=1",
        f"rl.episodes={rounds * envs}", "rl.updates_per_episode=1", "rl.replay_capacity=4000",
        f"rl.epsilon_decay_episodes={rounds * envs}", "validation.every_episodes=0",
    ]
    cfg, _ = build_config("quick", sets)
    s = Sampler(rounds, samples)

    def callback(trainer) -> None:
        if s.due(trainer.rounds):
            s.take(trainer.rounds)

    with tempfile.TemporaryDirectory() as run_dir:
        trainer = Trainer(policy, cfg, Path(run_dir), callback=callback)
        s.take(0)
        s.next = 1
        trainer.run()
        s.take(trainer.rounds)
    return {"unit": "rounds", "samples": s.rows, "policy": policy, "episodes": rounds * envs,
            "parallel_envs": envs}


# ---- summary ------------------------------------------------------------------------

def summarize(result: dict) -> dict:
    rows = np.asarray(result["samples"], dtype=np.float64)
    total = rows[-1, 0]
    after = rows[rows[:, 0] >= WARMUP_FRACTION * total]
    x, rss = after[:, 0], after[:, 2]
    scale = 1e6 if result["unit"] == "env_steps" else 100.0
    slope = float(np.polyfit(x / scale, rss, 1)[0]) if len(after) >= 2 else float("nan")
    result.update({
        "total": int(total),
        "seconds": float(rows[-1, 1]),
        "rss_first_mib": float(rows[0, 2]),
        "rss_start_mib": float(rss[0]),
        "rss_end_mib": float(rss[-1]),
        "rss_max_mib": float(rss.max()),
        "growth_mib": float(rss[-1] - rss[0]),
        "slope_mib_per": slope,
        "slope_per": "million env-steps" if result["unit"] == "env_steps" else "100 rounds",
        "py_blocks_start": int(after[0, 3]),
        "py_blocks_end": int(after[-1, 3]),
    })
    return result


def run_child(case: str, args) -> dict:
    cmd = [sys.executable, __file__, "--child", case, "--samples", str(args.samples),
           "--single-steps", str(args.single_steps), "--vector-steps", str(args.vector_steps),
           "--train-rounds", str(args.train_rounds), "--train-policy", args.train_policy]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"soak case {case} failed:\n{out.stderr}")
    return summarize(json.loads(out.stdout.strip().splitlines()[-1]))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", default="single,vector,train", help="comma-separated: single,vector,train")
    p.add_argument("--single-steps", type=float, default=20e6)
    p.add_argument("--vector-steps", type=float, default=50e6, help="env-steps (64 per call)")
    p.add_argument("--train-rounds", type=int, default=400)
    p.add_argument("--train-policy", default="sarl")
    p.add_argument("--samples", type=int, default=40, help="RSS samples per case")
    p.add_argument("--out", type=Path, help="write the JSON here")
    p.add_argument("--child", help=argparse.SUPPRESS)
    args = p.parse_args(argv)

    if args.child:
        if args.child == "single":
            r = soak_single(int(args.single_steps), args.samples)
        elif args.child == "vector":
            r = soak_vector(int(args.vector_steps), args.samples)
        else:
            r = soak_train(args.train_rounds, args.samples, args.train_policy)
        print(json.dumps(r))
        return 0

    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    unknown = set(cases) - {"single", "vector", "train"}
    if unknown:
        p.error(f"unknown cases {sorted(unknown)}")
    report = {"machine": {**environment(), "cpus": os.cpu_count(),
                          "load_average": os.getloadavg()},
              "started": time.strftime("%Y-%m-%d %H:%M:%S"), "cases": {}}
    for case in cases:
        r = run_child(case, args)
        report["cases"][case] = r
        print(f"{case}: {r['total']:,} {r['unit']} in {r['seconds']:.0f} s, RSS "
              f"{r['rss_start_mib']:.1f} -> {r['rss_end_mib']:.1f} MiB", file=sys.stderr)
    report["machine"]["load_average_end"] = os.getloadavg()

    print("| case | length | time (s) | RSS first (MiB) | RSS start (MiB) | RSS end (MiB) "
          "| growth (MiB) | slope (MiB per) | Python blocks start -> end |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for case, r in report["cases"].items():
        print(f"| {case} | {r['total']:,} {r['unit']} | {r['seconds']:.0f} | "
              f"{r['rss_first_mib']:.1f} | {r['rss_start_mib']:.1f} | {r['rss_end_mib']:.1f} | "
              f"{r['growth_mib']:+.2f} | {r['slope_mib_per']:+.3f} / {r['slope_per']} | "
              f"{r['py_blocks_start']:,} -> {r['py_blocks_end']:,} |")
    if args.out:
        args.out.write_text(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

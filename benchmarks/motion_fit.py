"""Can a Belief-RL motion head fit each human's coming step when trained for it alone?

    python benchmarks/motion_fit.py --run RUN --out results/motion-fit/motion_fit.json

A pilot, not a training rule: the trained agent of RUN plays greedy episodes on
seeds outside every training, validation and test range (200000 on), which
become replay entries (``evaluate/motion_error.py``); fresh Belief-RL networks
("beside", one per ``--axes`` value) are fitted to the entries' observed
coming steps (``train/motion.py``'s target) with Adam, on the first 70% of the
entries, and scored on the rest beside constant velocity's error there. It
asks whether the trainer's head error (the ``motion_loss`` log column) is
what the inputs allow or what the weight ``belief.motion_loss`` and the
trainer's SGD leave it at. Prints and writes JSON.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch

from prl_rs.evaluate.motion_error import agent_entries
from prl_rs.policies import load_agent
from prl_rs.policies.belief import TRACK_AXES, BeliefRL
from prl_rs.train.motion import observed_velocities
from prl_rs.train.rollout import unpack


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--run", type=Path, required=True,
                   help="training run (or model dir) whose agent plays the episodes")
    p.add_argument("--episodes", type=int, default=400, help="episodes to collect (default 400)")
    p.add_argument("--seed-start", type=int, default=200000,
                   help="first episode seed (default 200000: outside every other range)")
    p.add_argument("--steps", type=int, default=3000, help="Adam steps per network (default 3000)")
    p.add_argument("--batch", type=int, default=256, help="entries per step (default 256)")
    p.add_argument("--lr", type=float, default=1e-3, help="Adam learning rate (default 1e-3)")
    p.add_argument("--axes", nargs="+", default=list(TRACK_AXES), choices=TRACK_AXES,
                   help="belief.track_axes of the networks to fit (default: both)")
    p.add_argument("--seed", type=int, default=0, help="networks' and batches' seed (default 0)")
    p.add_argument("--out", type=Path, help="write the JSON report here")
    return p.parse_args(argv)


def main(argv=None) -> dict:
    args = parse_args(argv)
    torch.set_num_threads(1)
    agent = load_agent(args.run)
    cfg = dict(agent.env_config)
    dt, human_dim = float(cfg["time_step"]), agent.transform.human_dim
    seeds = list(range(args.seed_start, args.seed_start + args.episodes))
    states, following = agent_entries(agent, cfg, seeds, 1)
    target = observed_velocities(states[:, -1], following, human_dim, dt)
    robot, humans = unpack(states, human_dim)
    feats = agent.transform(robot, humans)
    cv = observed_velocities(states[:, -2], states[:, -1], human_dim, dt, axes=states[:, -1])
    cut = int(0.7 * len(feats))

    def held_out(pred):
        return float((pred - target[cut:]).square().mean())

    report = {"run": str(args.run), "episodes": args.episodes, "entries": len(feats),
              "held_out_entries": len(feats) - cut, "steps": args.steps, "lr": args.lr,
              "batch": args.batch, "constant_velocity_mse": held_out(cv[cut:]),
              "static_mse": held_out(torch.zeros_like(target[cut:])), "fits": {}}
    for axes in args.axes:
        torch.manual_seed(args.seed)
        net = BeliefRL(history=agent.history, newest_frame="beside", motion_loss=1.0,
                       track_axes=axes, time_step=dt)
        opt = torch.optim.Adam(net.parameters(), lr=args.lr)
        gen = torch.Generator().manual_seed(args.seed)
        start, curve = time.time(), []
        for step in range(args.steps + 1):
            if step % 500 == 0 or step == args.steps:
                with torch.no_grad():
                    curve.append((step, held_out(net.motions(feats[cut:]))))
                print(f"{axes}: step {step}, held-out MSE {curve[-1][1]:.4f}", flush=True)
            if step == args.steps:
                break
            idx = torch.randint(0, cut, (args.batch,), generator=gen)
            loss = (net.motions(feats[idx]) - target[idx]).square().mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        report["fits"][axes] = {"held_out_mse": curve[-1][1], "curve": curve,
                                "seconds": round(time.time() - start, 1)}
    print(json.dumps({k: v for k, v in report.items() if k != "fits"}, indent=1))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=1) + "\n")
    return report


if __name__ == "__main__":
    main()

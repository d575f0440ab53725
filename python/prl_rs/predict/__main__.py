"""python -m prl_rs.predict: fit the track predictor and report its one-step error.

Training episodes: the imitation demonstrations' seeds of the config
(``train.train_seed_start`` .. + ``il.episodes``) run by the ORCA robot (or a
random robot), their observed frames only. Held-out episodes: the 500 test
cases (seeds 1000..1499) by default, never fitted to. The report gives the
mean and 95th percentile of the one-step position error (metres) of the
learned predictor, constant velocity and static on the held-out episodes.

    python -m prl_rs.predict --out runs/predictor                 # paper config, ORCA robot
    python -m prl_rs.predict --out runs/predictor-rnd --robot random
    python -m prl_rs.train ... --set rl.predictor=learned --set predictor.path=runs/predictor/predictor.pt

Writes OUT/predictor.pt (the predictor, loadable with predictor.path) and
OUT/errors.json (the held-out errors, the command's settings).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch


def parse(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m prl_rs.predict", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--config", default="paper",
                   help="trainer config (shipped name or TOML file): [env], [predictor], seeds")
    p.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE",
                   help="config override, as the trainer's --set (e.g. predictor.epochs=20)")
    p.add_argument("--seed", type=int, default=None, help="fit seed (default train.seed)")
    p.add_argument("--episodes", type=int, default=None,
                   help="training episodes (default il.episodes)")
    p.add_argument("--heldout-seed-start", type=int, default=1000,
                   help="first seed of the held-out episodes (default 1000: the test cases)")
    p.add_argument("--heldout-episodes", type=int, default=500,
                   help="number of held-out episodes (default 500)")
    p.add_argument("--robot", choices=("orca", "random"), default="orca",
                   help="the robot of the rollouts (humans ignore it unless env.robot_visible)")
    p.add_argument("--threads", type=int, default=1, help="torch and simulator threads")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    from prl_rs.predict import data, fit, model
    from prl_rs.train.config import build_config
    from prl_rs.train.trainer import resolve_env_config

    try:
        cfg, label = build_config(args.config, ["rl.predictor=learned", *args.set], args.seed)
        env = resolve_env_config(cfg["env"])
        for name in ("episodes", "heldout_episodes", "threads"):
            value = getattr(args, name)
            if value is not None and value < 1:
                raise ValueError(f"--{name.replace('_', '-')} must be >= 1, got {value}")
    except (TypeError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    torch.set_num_threads(args.threads)
    pc, tc = cfg["predictor"], cfg["train"]
    episodes = args.episodes or cfg["il"]["episodes"]
    train_seeds = tc["train_seed_start"] + np.arange(episodes)
    held_seeds = args.heldout_seed_start + np.arange(args.heldout_episodes)
    if np.intersect1d(train_seeds, held_seeds).size:
        print("error: the held-out seeds overlap the training seeds", file=sys.stderr)
        return 2
    k = pc["history"]
    common = {"history": k, "robot": args.robot, "safety_space": cfg["il"]["safety_space"],
              "threads": args.threads}
    train_set = data.rollout_samples(env, train_seeds, rng_seed=tc["seed"], **common)
    held = data.rollout_samples(env, held_seeds, rng_seed=tc["seed"] + 1, **common)
    settings = {"history": k, "hidden_dims": pc["hidden_dims"], "time_step": env["time_step"]}
    net, losses = fit.fit(train_set, settings, pc["epochs"], pc["lr"], pc["batch_size"],
                          tc["seed"])
    errs = {"heldout": fit.errors(net, held), "fit_samples": len(train_set), "losses": losses,
            "config": label, "sets": args.set, "seed": tc["seed"], "robot": args.robot,
            "train_seeds": [int(train_seeds[0]), int(train_seeds[-1])],
            "heldout_seeds": [int(held_seeds[0]), int(held_seeds[-1])],
            "predictor": pc, "env": env}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    torch.save(model.payload(net, errs), out / "predictor.pt")
    with open(out / "errors.json", "w") as f:
        json.dump(errs, f, indent=1)
    print(f"{len(held)} held-out samples (seeds {held_seeds[0]}..{held_seeds[-1]}, "
          f"{args.robot} robot); fitted to {len(train_set)} samples")
    print(fit.table(errs["heldout"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())

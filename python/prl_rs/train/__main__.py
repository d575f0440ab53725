"""Command line: ``python -m prl_rs.train --policy prl --config paper``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from prl_rs.policies.networks import POLICIES

EPILOG = """\
Every setting of the config file can be overridden with --set table.key=value
(TOML syntax for the value: --set rl.episodes=100 --set env.num_humans=1
--set prl.encoder_dims=[64,64]). Tables: env (the simulator, docs/interfaces.md),
train, il, rl, validation, one per network (cadrl, lstm_rl, sarl, prl, belief)
and predictor (the learned track predictor of rl.predictor="learned"); see
python/prl_rs/train/config.py and docs/design.md for every key.

The run directory receives config.toml (the resolved config), checkpoint.pt
(written atomically at round boundaries), log.csv, tb/ (TensorBoard) and
model.pt (the final model; load it with prl_rs.policies.load_agent(DIR)).
"""


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m prl_rs.train",
        description="Train a crowd-navigation value network (P-RL or a baseline): imitation "
        "learning from the ORCA robot, then temporal-difference RL on the batched simulator.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--policy", required=True, choices=POLICIES, help="value network to train")
    p.add_argument("--config", default="paper",
                   help="'paper' (the paper's protocol, default), 'crowdnav' (the paper's "
                   "with CrowdNav's 100 gradient steps per RL episode), 'quick' (a smoke run "
                   "of a minute or two) or the path of a TOML file")
    p.add_argument("--out", type=Path, default=None,
                   help="run directory (default runs/<policy>-<config>-seed<N>)")
    p.add_argument("--seed", type=int, default=None,
                   help="seed of network initialisation, exploration and batch sampling "
                   "(overrides train.seed; default 0)")
    p.add_argument("--resume", action="store_true",
                   help="continue from the run directory's checkpoint.pt exactly where it "
                   "stopped (the config must match the run's config.toml; without a "
                   "checkpoint the run starts from scratch)")
    p.add_argument("--extend", action="store_true",
                   help="as --resume, but rl.episodes may be raised above the run's (e.g. "
                   "--extend --episodes 10000 on a finished 4000-episode run): RL goes on "
                   "from the checkpoint, the finished model is kept as model-rl<N>.pt, and "
                   "the result is the run trained to the new length from the start when N "
                   "is a multiple of train.parallel_envs")
    p.add_argument("--episodes", type=int, default=None, help="shortcut for --set rl.episodes=N")
    p.add_argument("--il-episodes", type=int, default=None,
                   help="shortcut for --set il.episodes=N")
    p.add_argument("--humans", type=int, default=None, help="shortcut for --set env.num_humans=N")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="TABLE.KEY=VALUE",
                   help="override one config setting (repeatable)")
    p.add_argument("--no-progress", action="store_true", help="no live progress display")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    from prl_rs.train.config import build_config
    from prl_rs.train.trainer import Trainer

    sets = list(args.sets)
    if args.episodes is not None:
        sets.append(f"rl.episodes={args.episodes}")
    if args.il_episodes is not None:
        sets.append(f"il.episodes={args.il_episodes}")
    if args.humans is not None:
        sets.append(f"env.num_humans={args.humans}")
    if args.no_progress:
        sets.append("train.progress=false")
    try:
        cfg, label = build_config(args.config, sets, args.seed)
        out = args.out or Path("runs") / f"{args.policy}-{label}-seed{cfg['train']['seed']}"
        trainer = Trainer(args.policy, cfg, out, resume=args.resume, extend=args.extend)
    except (ValueError, TypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    status = trainer.run()
    print(f"{status}: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

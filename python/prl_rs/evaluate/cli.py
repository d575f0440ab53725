"""``python -m prl_rs.evaluate``: test tables, animations and the Table 1 comparison.

Examples::

    python -m prl_rs.evaluate --run runs/prl-quick          # 500 test cases
    python -m prl_rs.evaluate --run runs/a --run runs/b     # mean ± std over runs
    python -m prl_rs.evaluate --policy orca --observability full
    python -m prl_rs.evaluate --run runs/prl --num-humans 10 --out runs/prl/eval-h10
    python -m prl_rs.evaluate --run runs/prl --render 3 --out case3.gif
    python -m prl_rs.evaluate --compare runs/cadrl runs/sarl runs/prl
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from rich.console import Console

from prl_rs.evaluate import compare as cmp
from prl_rs.evaluate import identity as ident
from prl_rs.evaluate import report
from prl_rs.evaluate.baselines import BACKENDS, BASELINES, DEFAULT_SAFETY_SPACE, make_baseline
from prl_rs.evaluate.config import (
    METHOD_NAMES,
    apply_overrides,
    env_config_of_run,
    gamma_of_run,
    policy_of_run,
    read_run_config,
    resolve_env_config,
)
from prl_rs.evaluate.evaluation import evaluate_policy, gather, run_name
from prl_rs.evaluate.metrics import EVENT_NAMES
from prl_rs.evaluate.runner import DEFAULT_CASES, DEFAULT_GAMMA, TEST_SEED_OFFSET, case_seeds


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m prl_rs.evaluate",
        description="Evaluate navigation policies on the fixed test cases (case i = seed "
        f"{TEST_SEED_OFFSET} + i, as CrowdNav), render episodes, compare with the paper.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=__doc__.split("Examples::", 1)[1],
    )
    what = p.add_argument_group("what to evaluate (one of)")
    what.add_argument(
        "--run",
        action="append",
        type=Path,
        default=[],
        metavar="DIR",
        help="training run dir (agent via prl_rs.policies.load_agent, env config "
        "from DIR/config.toml); repeat to aggregate runs (mean ± std)",
    )
    what.add_argument(
        "--model",
        default=None,
        metavar="NAME",
        help="a trained model shipped with the package (prl, prl-static, sarl, "
        "sarl-static, belief; see --list-models), evaluated like a --run",
    )
    what.add_argument(
        "--list-models",
        action="store_true",
        help="list the shipped models with the test figures they were shipped with",
    )
    what.add_argument(
        "--policy", choices=sorted(BASELINES), help="non-learned baseline robot instead of a run"
    )
    what.add_argument(
        "--weight-drift",
        action="store_true",
        help="instead of evaluating: how far each module of each --run's network moved from "
        "its initialization (rebuilt from the run's training seed), e.g. whether P-RL's "
        "LSTM and frame attention learned at all; writes weight_drift.json to --out if given",
    )
    what.add_argument(
        "--motion-error",
        action="store_true",
        help="instead of the metrics: run each --run's agent (Belief-RL with a motion head) on "
        "the test cases and score its motion head's prediction of each human's next step "
        "against constant velocity's, static's and the per-frame features' difference's, "
        "from the same observed frames (MSE in "
        "(m/s)^2 as log.csv's motion_loss, and the step error in m); writes "
        "motion_error.json to --out if given",
    )
    what.add_argument(
        "--compare",
        nargs="+",
        type=Path,
        metavar="DIR",
        help="print Table 1 from eval output dirs or run dirs (their eval/)",
    )

    cases = p.add_argument_group("test cases")
    cases.add_argument(
        "--cases",
        type=int,
        default=DEFAULT_CASES,
        help=f"number of test cases (default {DEFAULT_CASES})",
    )
    cases.add_argument(
        "--offset", type=int, default=0, help="first case index (case i uses seed 1000 + i)"
    )
    cases.add_argument(
        "--seeds",
        type=str,
        default=None,
        help="explicit comma-separated seed list (overrides --cases/--offset)",
    )

    env = p.add_argument_group("environment overrides (generalisation tests)")
    env.add_argument("--scenario", choices=["circle_crossing", "square_crossing", "mixed"])
    env.add_argument("--num-humans", type=int)
    env.add_argument("--observability", choices=["partial", "full"])
    env.add_argument(
        "--robot-visible",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="humans avoid the robot (--no-robot-visible: they ignore it)",
    )
    env.add_argument("--kinematics", choices=["holonomic", "unicycle"])
    env.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="any env config field, value in TOML syntax (repeatable)",
    )

    abl = p.add_argument_group("test-time ablations (trained agents)")
    abl.add_argument(
        "--no-memory",
        action="store_true",
        help="the network's frame history is the newest frame repeated at every step, as at "
        "an episode's start: it sees no motion but the lookahead's predicted step (P-RL, "
        "Belief-RL; a one-frame policy such as CADRL, LSTM-RL or SARL is refused). "
        "Measures what its memory is worth; the table labels say [no memory]",
    )
    abl.add_argument(
        "--predictor",
        choices=list(ident.PREDICTOR_LABELS),
        help="the lookahead's predictor at test time instead of the one the run was trained "
        "with (rl.predictor): e.g. static for a run trained with const. vel., or motion "
        "(Belief-RL with a motion head only), learned (runs that hold a learned predictor "
        "only). Measures what the predictor is worth to a trained value; the table labels "
        "say [lookahead NAME]",
    )

    base = p.add_argument_group("baselines")
    base.add_argument(
        "--safety-space",
        type=float,
        default=DEFAULT_SAFETY_SPACE,
        help="ORCA robot safety space in m (default 0: CrowdNav's test setting)",
    )
    base.add_argument(
        "--orca-velocities",
        choices=["auto", "observed", "finite_difference"],
        default="auto",
        help="how ORCA gets human velocities: auto = observed "
        "(oracle) under full observability, finite differences under partial",
    )
    base.add_argument(
        "--orca-backend",
        choices=BACKENDS,
        default="auto",
        help="env: the simulator's batched ORCA; rvo2: Python over prl_rs.rvo2 "
        "(a cross-check); auto: env when available",
    )

    out = p.add_argument_group("output")
    out.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output dir (default RUN/eval or runs/eval-POLICY); with --render "
        "the animation file (.gif, or .mp4 with ffmpeg)",
    )
    out.add_argument("--label", default=None, help="name shown in tables")
    out.add_argument(
        "--gamma",
        type=float,
        default=None,
        help="discount of the reported return (default: the run's [train] gamma, "
        f"else the env config's, else {DEFAULT_GAMMA})",
    )
    out.add_argument(
        "--render",
        type=int,
        default=None,
        metavar="CASE",
        help="animate test case CASE (seed 1000 + CASE) instead of a table",
    )
    out.add_argument(
        "--fps",
        type=float,
        default=None,
        help="animation frames per second (default real time, 1/time_step)",
    )
    out.add_argument(
        "--trajectory-png",
        type=str,
        default=None,
        metavar="CASES",
        help="also write trajectory PNGs of these comma-separated cases",
    )
    out.add_argument(
        "--chunk",
        type=int,
        default=None,
        help="episodes per batch (default all cases in one batch)",
    )
    out.add_argument("--threads", type=int, default=0, help="simulator threads (0 = all)")
    out.add_argument(
        "--torch-threads",
        type=int,
        default=0,
        help="torch threads for a trained agent's decisions (0 = torch's default); each "
        "decision runs at 1 or this many, whichever is faster under the machine's current "
        "load (two threads collapse on a busy machine); the actions are the same either way",
    )
    out.add_argument(
        "--fixed-threads",
        action="store_true",
        help="always --torch-threads threads, without timing (train.adaptive_threads = false)",
    )
    return p


def _thread_chooser(args):
    """What sets torch's threads for each decision of a trained agent (train/threads.py)."""
    import torch

    from prl_rs.train.threads import decision_chooser

    return decision_chooser(args.torch_threads or torch.get_num_threads(),
                            adaptive=not args.fixed_threads)


def _int_list(text: str, name: str) -> list[int]:
    try:
        vals = [int(x) for x in text.replace(" ", "").split(",") if x]
    except ValueError:
        raise ValueError(
            f"{name} must be a comma-separated list of integers, got {text!r}"
        ) from None
    if not vals or min(vals) < 0:
        raise ValueError(f"{name} must list non-negative integers, got {text!r}")
    return vals


def _seeds(args) -> list[int]:
    if args.seeds is not None:
        return _int_list(args.seeds, "--seeds")
    return case_seeds(args.cases, args.offset)


class _Source:
    """One thing to evaluate: a run dir or a baseline, with its env config."""

    def __init__(
        self,
        name: str,
        source: str,
        method: str,
        base_config: dict[str, Any],
        gamma: float,
        make_policy,
        run_cfg: dict[str, Any] | None = None,
        identity: dict[str, Any] | None = None,
    ):
        self.name, self.source, self.method = name, source, method
        self.base_config, self.gamma, self.make_policy = base_config, gamma, make_policy
        self.run_cfg = run_cfg  # None for a baseline
        self.identity = identity  # None for a baseline until its env config is known


def _sources(args) -> list[_Source]:
    if args.run and args.policy:
        raise ValueError("give either --run or --policy, not both")
    if args.no_memory and args.policy:
        raise ValueError(f"--no-memory ablates a trained network's frame history; "
                         f"--policy {args.policy} has none (give --run or --model)")
    if args.predictor and args.policy:
        raise ValueError(f"--predictor sets a trained agent's lookahead; --policy "
                         f"{args.policy} has none (give --run or --model)")
    if not args.run and not args.policy:
        raise ValueError("nothing to evaluate: give --run DIR, --policy NAME or --compare DIRS")
    out = []
    if args.policy:
        gamma = args.gamma  # None: the env config's gamma (resolved later)

        def make(cfg, name=args.policy):
            return make_baseline(
                name,
                cfg,
                **(
                    {}
                    if name == "straight"
                    else {
                        "safety_space": args.safety_space,
                        "velocities": args.orca_velocities,
                        "backend": args.orca_backend,
                    }
                ),
            )

        out.append(
            _Source(
                args.policy, f"baseline:{args.policy}", METHOD_NAMES[args.policy], {}, gamma, make
            )
        )
        return out
    for run_dir in args.run:
        run_cfg = read_run_config(run_dir)
        gamma = gamma_of_run(run_cfg, DEFAULT_GAMMA) if args.gamma is None else args.gamma
        policy = policy_of_run(run_cfg)

        def make(cfg, run_dir=run_dir):
            from prl_rs.policies import load_agent

            agent = _check_agent(load_agent(run_dir, args.predictor), cfg, run_dir)
            agent.threads = _thread_chooser(args)
            if args.no_memory:
                _drop_memory(agent, run_dir)
            return agent

        out.append(
            _Source(
                run_name(run_dir),
                str(run_dir),
                METHOD_NAMES.get(policy, policy or run_name(run_dir)),
                env_config_of_run(run_cfg),
                gamma,
                make,
                run_cfg=run_cfg,
                identity=ident.run_identity(run_dir, run_cfg, policy),
            )
        )
    return out


def _check_seeds(src: _Source, seeds: list[int]) -> None:
    """A run is never tested on the seeds it learned from."""
    if src.run_cfg is None:
        return
    from prl_rs.train.config import training_seeds

    try:
        trained = training_seeds(src.run_cfg)
    except (KeyError, TypeError):  # config.toml of another tool: nothing to check against
        return
    used = sorted(set(seeds).intersection(trained))
    if used:
        raise ValueError(
            f"{src.source} trained on seeds {trained.start}..{trained.stop - 1}; the evaluation "
            f"would test it on {len(used)} of them (first {used[0]}): choose --offset/--cases/"
            "--seeds outside that range")


# Fields a trained agent cannot honour with another value: the observation
# layout its network reads, the motion model its lookahead candidates follow,
# and the step its discount gamma^(dt * v_pref) and frame history assume.
LAYOUT_FIELDS = ("observability", "kinematics", "time_step")


def _check_agent(agent, cfg: dict[str, Any], run_dir: Path):
    trained = getattr(agent, "env_config", None) or {}
    for key in LAYOUT_FIELDS:
        if key in trained and key in cfg and trained[key] != cfg[key]:
            raise ValueError(
                f"{run_dir} was trained with {key}={trained[key]!r}; the trained agent cannot "
                f"act under {key}={cfg[key]!r} (drop the override)"
            )
    return agent


def _drop_memory(agent, run_dir: Path) -> None:
    if agent.history < 2:
        raise ValueError(f"--no-memory: {run_dir}'s network reads one frame (history 1), "
                         "so it has no memory to drop")
    agent.memory = False


def _config_for(src: _Source, args) -> dict[str, Any]:
    cfg = resolve_env_config(apply_overrides(src.base_config, args))
    if src.gamma is None:
        src.gamma = float(cfg.get("gamma", DEFAULT_GAMMA))
    return cfg


def _default_out(args, sources: list[_Source]) -> Path:
    if args.model:  # never inside the installed package
        return Path("runs") / f"eval-model-{args.model}"
    if args.run:
        if len(args.run) == 1:
            return Path(args.run[0]) / "eval"
        return Path(args.run[0]).parent / ("eval-" + "+".join(s.name for s in sources))
    return Path("runs") / f"eval-{args.policy}"


def cmd_compare(args, console: Console) -> int:
    rows = cmp.comparison_rows(cmp.load_results(args.compare))
    cmp.print_comparison(rows, console)
    out = args.out or Path("runs") / "compare"
    out.mkdir(parents=True, exist_ok=True)
    md = out / "table1.md"
    md.write_text(cmp.to_markdown(rows))
    console.print(f"wrote {md}")
    return 0


def cmd_render(args, console: Console) -> int:
    from prl_rs.evaluate import render

    sources = _sources(args)
    if len(sources) != 1:
        raise ValueError("--render takes one --run or --policy")
    src = sources[0]
    seed = TEST_SEED_OFFSET + args.render
    if args.render < 0:
        raise ValueError(f"--render case must be non-negative, got {args.render}")
    _check_seeds(src, [seed])
    cfg = _config_for(src, args)
    out = args.out or _default_out(args, sources) / f"case{args.render:04d}.gif"
    if out.suffix == "":
        out = out / f"case{args.render:04d}.gif"
    if out.suffix.lower() not in (".gif", ".mp4"):
        raise ValueError(f"--out for --render must end in .gif or .mp4, got {out}")
    render._writer(out, 1.0)  # fail fast (e.g. .mp4 without ffmpeg) before simulating
    _, traces = evaluate_policy(
        src.make_policy(cfg),
        cfg,
        [seed],
        name=src.name,
        source=src.source,
        gamma=src.gamma,
        num_threads=args.threads,
        trace_seeds=[seed],
    )
    trace = traces[seed]
    label = args.label or src.method
    render.animate(trace, out, label=label, fps=args.fps)
    png = render.trajectory_png(trace, out.with_suffix(".png"), label=label)
    console.print(
        f"case {args.render} (seed {seed}): {len(trace.robot)} frames, "
        f"{EVENT_NAMES.get(trace.event, trace.event)}; wrote {out} "
        f"and {png}"
    )
    return 0


def cmd_evaluate(args, console: Console) -> int:
    sources = _sources(args)
    seeds = _seeds(args)
    traj_cases = _int_list(args.trajectory_png, "--trajectory-png") if args.trajectory_png else []
    traj_seeds = [TEST_SEED_OFFSET + c for c in traj_cases]
    missing = [s for s in traj_seeds if s not in seeds]
    if missing:
        raise ValueError(
            f"--trajectory-png cases {[s - TEST_SEED_OFFSET for s in missing]} "
            "are not among the evaluated cases"
        )
    out = args.out or _default_out(args, sources)
    for src in sources:
        _check_seeds(src, seeds)
    if len(sources) > 1:
        ident.check_poolable([s.identity for s in sources], [s.source for s in sources])
    runs, cfg = [], None
    for src in sources:
        cfg_i = _config_for(src, args)
        if cfg is not None and cfg_i != cfg:
            raise ValueError(f"runs to aggregate must share one env config; {src.source} differs")
        cfg = cfg_i
        with console.status(f"evaluating {src.name} on {len(seeds)} cases"):
            run, traces = evaluate_policy(
                src.make_policy(cfg),
                cfg,
                seeds,
                name=src.name,
                source=src.source,
                gamma=src.gamma,
                chunk=args.chunk,
                num_threads=args.threads,
                trace_seeds=traj_seeds,
            )
        runs.append(run)
        if traces:
            from prl_rs.evaluate import render

            for seed, tr in traces.items():
                stem = f"traj-{src.name}-case{seed - TEST_SEED_OFFSET:04d}.png"
                render.trajectory_png(tr, out / "trajectories" / stem, label=src.method)
    gammas = {s.gamma for s in sources}
    identity = sources[0].identity or ident.baseline_identity(args.policy, cfg)
    if len(sources) > 1:
        identity = {**identity, "train_seed": [s.identity["train_seed"] for s in sources]}
    extra = (
        {
            "policy_args": {
                "safety_space": args.safety_space,
                "orca_velocities": args.orca_velocities,
            }
        }
        if args.policy == "orca"
        else {}
    )
    if args.no_memory:
        extra[cmp.MEMORY_KEY] = False
    if args.predictor and args.predictor != identity.get("predictor"):
        extra[cmp.LOOKAHEAD_KEY] = args.predictor
    label = args.label or cmp.eval_label(ident.label(identity), extra)
    result = gather(
        runs,
        label=label,
        method=sources[0].method,
        config=cfg,
        seeds=seeds,
        gamma=gammas.pop() if len(gammas) == 1 else None,
        extra={**identity, **extra},
    )
    report.print_result(result, console)
    paths = report.write_outputs(result, out)
    console.print("wrote " + ", ".join(str(p) for p in paths))
    return 0


def cmd_list_models(console: Console) -> int:
    from rich.table import Table

    from prl_rs.evaluate import models

    shipped = models.list_models()
    if not shipped:
        console.print("no shipped models are installed")
        return 0
    table = Table(title="shipped models (python -m prl_rs.evaluate --model NAME)")
    for col in ("name", "method", "updates/ep", "seed", "success", "collision", "time (s)",
                "commit"):
        table.add_column(col, no_wrap=col == "name")  # the name is what --model takes
    for name, path in shipped.items():
        info = models.shipped_metrics(path)
        ident, test = info.get("identity", {}), info.get("test", {})

        def num(key, test=test):
            return "-" if test.get(key) is None else f"{test[key]:.3f}"

        table.add_row(name, str(ident.get("label", "?")), str(models.updates_per_episode(path) or "-"),
                      str(ident.get("train_seed", "?")),
                      num("success_rate"), num("collision_rate"), num("nav_time_mean"),
                      str(ident.get("git_commit", "?"))[:7])
    console.print(table)
    return 0


def cmd_weight_drift(args, console: Console) -> int:


    from prl_rs.policies.drift import module_drift

    if not args.run:
        raise ValueError("--weight-drift needs --run DIR (or --model NAME)")
    report_ = {}
    for run_dir in args.run:
        rows = module_drift(run_dir)
        report_[str(run_dir)] = rows
        table = _table(f"{run_dir}: change from the initialization",
                       ("module", "parameters", "|initial|", "|trained - initial|", "relative"))
        for r in rows:
            table.add_row(r["module"], str(r["params"]), f"{r['init_norm']:.3f}",
                          f"{r['change_norm']:.4f}", f"{r['relative']:.4f}")
        console.print(table)
    _write_report(args, console, "weight_drift.json", report_)
    return 0


def cmd_motion_error(args, console: Console) -> int:


    from prl_rs.evaluate.motion_error import (
        PREDICTIONS,
        agent_entries,
        check_motion_head,
        motion_errors,
    )

    if not args.run:
        raise ValueError("--motion-error needs --run DIR (or --model NAME)")
    if args.no_memory:
        # The head is scored on the episodes' observed frames, whatever the agent saw.
        raise ValueError("--motion-error scores the head on the episodes' observed frames: "
                         "drop --no-memory")
    seeds = _seeds(args)
    report_ = {}
    for src in _sources(args):
        _check_seeds(src, seeds)
        cfg = _config_for(src, args)
        agent = src.make_policy(cfg)
        check_motion_head(agent.network, src.source)  # before running any episode
        with console.status(f"{src.name}: {len(seeds)} episodes"):
            states, next_frames = agent_entries(agent, cfg, seeds, args.threads)
        errors = motion_errors(agent, states, next_frames, float(cfg["time_step"]))
        scored = "afterstate" if agent.afterstates else "observed"  # motion_error.py
        report_[src.source] = {"cases": len(seeds), "lookahead": agent.predictor,
                               "states_scored": scored, **errors}
        table = _table(f"{src.name}: each human's next step, {errors['entries']} states "
                       f"of {len(seeds)} episodes ({agent.predictor} lookahead)",
                       ("prediction", "MSE (m/s)^2", "step error (m)", "p95 (m)"))
        for name in PREDICTIONS:
            e = errors[name]
            table.add_row(name, f"{e['mse']:.4f}", f"{e['step_error_m']:.4f}",
                          f"{e['p95_step_error_m']:.4f}")
        console.print(table)
    _write_report(args, console, "motion_error.json", report_)
    return 0


def _table(title: str, columns: tuple[str, ...]):
    """A rich table whose first column is left-aligned and the others right-aligned."""
    from rich.table import Table

    table = Table(title=title)
    for i, col in enumerate(columns):
        table.add_column(col, justify="left" if i == 0 else "right")
    return table


def _write_report(args, console: Console, name: str, report_: dict) -> None:
    """Write a report as JSON to --out/name, if --out was given."""
    if args.out:
        import json

        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / name).write_text(json.dumps(report_, indent=1) + "\n")
        console.print(f"wrote {args.out / name}")


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    console = Console()
    try:
        if args.torch_threads < 0:
            raise ValueError(f"--torch-threads must be >= 0, got {args.torch_threads}")
        if args.list_models:
            return cmd_list_models(console)
        if args.model:
            if args.run or args.policy:
                raise ValueError("give one of --model, --run, --policy")
            from prl_rs.evaluate.models import model_dir

            args.run = [model_dir(args.model)]
        if args.weight_drift:
            return cmd_weight_drift(args, console)
        if args.motion_error:
            return cmd_motion_error(args, console)
        if args.compare:
            if args.run or args.policy:
                raise ValueError("--compare takes eval/run dirs only; drop --run/--policy")
            return cmd_compare(args, console)
        if args.render is not None:
            return cmd_render(args, console)
        return cmd_evaluate(args, console)
    except (ValueError, TypeError, FileNotFoundError, RuntimeError) as e:
        console.print(f"[red]error:[/red] {e}")
        return 2


if __name__ == "__main__":
    sys.exit(main())

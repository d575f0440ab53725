"""Command line: ``python -m prl_rs.sweep run SWEEP`` and ``... summary DIR``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rich.console import Console

EPILOG = """\
examples:
  python -m prl_rs.sweep run table1 --parallel 2          # the shipped Table 1 sweep
  python -m prl_rs.sweep run my.toml --out runs/my --dry-run
  python -m prl_rs.sweep run belief --only '*-seed1' --parallel 2   # seed 1 of every row first
  python -m prl_rs.sweep run table1 --backend ray --address auto --parallel 8
  python -m prl_rs.sweep summary runs/sweep-table1

A sweep file lists a trainer config, training seeds, [[grid]] blocks
(policies x predictors x observability x seeds x overrides) and [eval] sets
(name = [evaluator flags]); see docs/sweeps.md. Each trial trains with
`python -m prl_rs.train ... --resume` into SWEEP_DIR/trials/<id>/ and is then
evaluated with `python -m prl_rs.evaluate --run ... --out .../eval-<set>`.
Killed or interrupted, the same command continues where it stopped. A trial
that only trains longer (rl.episodes) than a finished trial of the sweep
starts from a copy of that trial's run (--extend; see --no-warm-start).
"""


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m prl_rs.sweep",
        description="Train and evaluate a grid of settings, resumably, on this machine or a "
        "Ray cluster, and summarise it as Table 1 (mean ± std over training seeds).",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True, metavar="{run,summary,export}")

    r = sub.add_parser("run", help="run (or continue) a sweep",
                       description="Run what is left of a sweep, then write its summary.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("sweep", help="sweep file (TOML), or the name of a shipped one (table1)")
    r.add_argument("--out", type=Path, default=None,
                   help="sweep dir (default runs/sweep-<name>); rerun with the same dir to "
                   "continue, a dir made by a different sweep file is refused")
    r.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="local: subprocesses on this machine (default); ray: one Ray task "
                   "per trial (needs pip install \".[sweep]\")")
    r.add_argument("--parallel", type=int, default=1,
                   help="trials at a time (default 1); the CPUs are split between them")
    r.add_argument("--cpus", type=int, default=None,
                   help="CPUs the sweep may use (default: all of this machine's; with "
                   "--address, the Ray cluster's)")
    r.add_argument("--cpus-per-trial", type=int, default=None,
                   help="each trial's CPU share, i.e. its torch and simulator threads "
                   "(default cpus // parallel)")
    r.add_argument("--address", default=None,
                   help="Ray cluster to join (e.g. auto or ray://HOST:10001; --backend ray "
                   "only; default: start Ray on this machine)")
    r.add_argument("--no-progress", action="store_true",
                   help="one line per trial event instead of a live display")
    r.add_argument("--dry-run", action="store_true",
                   help="print each trial's commands and whether it is done; run nothing")
    r.add_argument("--amend", action="store_true",
                   help="accept a sweep file that adds, removes or changes trials that "
                   "have not started in this dir (no trials/<id>/ yet); started trials, "
                   "the config and the eval sets must stay as they were")
    r.add_argument("--only", action="append", metavar="GLOB", default=None,
                   help="run only the trials whose id matches this glob (repeatable; "
                   "e.g. --only 'belief-constant_velocity-partial-seed[12]'), in the "
                   "order of the patterns; the summary still covers every finished trial")
    r.add_argument("--no-warm-start", dest="warm_start", action="store_false",
                   help="start no warm start: trials not yet begun train from the start. By "
                   "default a trial that differs from a trial of the sweep only in a larger "
                   "rl.episodes waits for that trial's training, then starts from a copy of "
                   "its run and trains the rest (train --extend: the same result, bit for "
                   "bit, in less time). A trial already warm-started goes on from its copy; "
                   "delete trials/<id>/ to train it from the start")

    s = sub.add_parser("summary", help="write and print the summary of a sweep dir",
                       description="Table 1 rows per eval set from a sweep dir (finished "
                       "trials only): summary.md, summary.csv, summary.json in the dir.")
    s.add_argument("dir", type=Path, help="sweep dir")

    e = sub.add_parser("export", help="copy a sweep's results without its checkpoints",
                       description="Copy sweep.toml, the summary and every finished trial's "
                       "config, run_info, log.csv, model.pt and eval metrics to DEST (no "
                       "checkpoints or TensorBoard events): the part of a sweep to commit. "
                       "An exported trial is a run dir that evaluate --run accepts.")
    e.add_argument("dir", type=Path, help="sweep dir")
    e.add_argument("dest", type=Path, help="destination dir (e.g. results/sweep-table1)")
    e.add_argument("--no-models", dest="models", action="store_false",
                   help="leave each trial's model.pt (0.4-0.6 MB) behind")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    console = Console()
    from prl_rs.sweep import summary
    from prl_rs.sweep.run import default_out, plan, run_sweep, share_of
    from prl_rs.sweep.spec import load

    try:
        if args.command == "export":
            from prl_rs.sweep.export import export

            done = export(args.dir, args.dest, models=args.models)
            console.print(f"exported {len(done)} finished trials to {args.dest}")
            return 0
        if args.command == "summary":
            s = summary.build(args.dir)
            paths = summary.write(s, args.dir)
            summary.print_summary(s, console)
            console.print("wrote " + ", ".join(str(p) for p in paths), highlight=False,
                          soft_wrap=True)
            return 0
        sweep = load(args.sweep)
        out = args.out or default_out(sweep)
        if args.dry_run:
            from prl_rs.sweep.backends import available_cpus

            share = share_of(args.cpus or available_cpus(), args.parallel, args.cpus_per_trial)
            plan(sweep, out.resolve(), share, console, args.only, args.warm_start)
            return 0
        return run_sweep(sweep, out, backend=args.backend, parallel=args.parallel,
                         cpus=args.cpus, cpus_per_trial=args.cpus_per_trial,
                         address=args.address, live=not args.no_progress, console=console,
                         amend=args.amend, only=args.only, warm_start=args.warm_start)
    except (ValueError, FileNotFoundError) as exc:
        console.print(f"[red]error:[/red] {exc}", highlight=False, soft_wrap=True)
        return 2
    except KeyboardInterrupt:
        console.print("interrupted: rerun the same command to continue (finished trials are "
                      "kept, unfinished ones resume from their checkpoints)")
        return 130


if __name__ == "__main__":
    sys.exit(main())

"""A sweep, top to bottom: claim the sweep dir, plan, run the trials, summarise.

The sweep dir holds ``sweep.json`` (the trials and eval sets it was made
for), ``trials/<id>/`` (a trainer run dir with ``eval-<set>/`` outputs, logs
and the ``trial.json`` manifest) and the summary. Rerunning the same command
continues: finished trials are skipped, unfinished ones resume.
"""

from __future__ import annotations

import contextlib
import fnmatch
import json
import os
import shlex
import signal
import threading
from pathlib import Path

from rich.console import Console

from prl_rs.sweep import spec as spec_mod
from prl_rs.sweep import summary
from prl_rs.sweep.backends import make_backend
from prl_rs.sweep.display import Display
from prl_rs.sweep.spec import Sweep, Trial
from prl_rs.sweep.trial import Job, eval_command, holds_shorter_run, is_done, train_command


@contextlib.contextmanager
def _claim(out: Path):
    """One sweep per dir at a time (an OS lock: a killed sweep releases it)."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        yield
        return
    with (out / ".lock").open("w") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ValueError(f"{out} is in use by another running sweep") from None
        yield


def _record_or_check(sweep: Sweep, out: Path, amend: bool = False) -> None:
    """A new sweep dir records its sweep; an existing one must have been made by
    the same sweep (comments and layout of the file may change, trials may not),
    or, with ``amend``, differ only in trials that have not started."""
    path = out / summary.SPEC
    new = json.loads(json.dumps(sweep.record()))
    if path.exists():
        stored = json.loads(path.read_text())
        diff = spec_mod.differences(stored, new)
        if not diff:
            return
        if not amend:
            raise ValueError(
                f"{out} was made by a different sweep ({'; '.join(diff)}). A sweep dir "
                "belongs to one sweep: restore the sweep file, give a new --out, or "
                "--amend when only trials that have not started differ"
            )
        started = [t for t in spec_mod.touched_trials(stored, new)
                   if (out / "trials" / t).exists()]
        shared = [k for k in ("config", "config_sha256", "eval") if stored.get(k) != new.get(k)]
        if started or shared:
            what = ([f"started trials {', '.join(started)}"] if started else []) + shared
            raise ValueError(
                f"--amend changes only trials that have not started; {out} differs in "
                f"{'; '.join(what)}"
            )
    tmp = out / f".{summary.SPEC}.tmp"
    tmp.write_text(json.dumps(new, indent=2) + "\n")
    os.replace(tmp, path)
    (out / "sweep.toml").write_text(sweep.source)  # for reference


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """SIGTERM stops the sweep like Ctrl-C: running steps are stopped and stay resumable."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    before = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, before)


def share_of(cpus: int, parallel: int, cpus_per_trial: int | None) -> int:
    """Each trial's CPU share (its torch and simulator threads)."""
    return cpus_per_trial or max(1, cpus // parallel)


def select(trials: list[Trial], only: list[str] | None) -> list[Trial]:
    """The trials matching ``only``'s glob patterns (``fnmatch`` on trial ids), in
    the patterns' order, each once: a way to put some trials first (a row's
    missing seeds) without another sweep file. None: all, in the sweep's order."""
    if not only:
        return list(trials)
    picked: dict[str, Trial] = {}
    for pattern in only:
        hits = [t for t in trials if fnmatch.fnmatchcase(t.id, pattern)]
        if not hits:
            raise ValueError(f"--only {pattern!r} matches no trial of this sweep "
                             "(--dry-run lists their ids)")
        for t in hits:
            picked.setdefault(t.id, t)
    return list(picked.values())


def plan(sweep: Sweep, out: Path, share: int, console: Console,
         only: list[str] | None = None, warm_start: bool = True) -> None:
    """--dry-run: each trial's commands, nothing run or written."""
    for t in select(sweep.trials, only):
        run_dir = out / "trials" / t.id
        state = "done" if is_done(run_dir, sweep.evals) else "to run"
        console.print(f"[bold]{t.id}[/] ({state})", highlight=False)
        console.print("  " + shlex.join(train_command(t, run_dir, share, share,
                                                      holds_shorter_run(run_dir, t))),
                      highlight=False, soft_wrap=True)
        sources = spec_mod.warm_start_sources(t, sweep.trials) if warm_start else []
        if sources and not (run_dir / "checkpoint.pt").exists():
            names = " or ".join(s.id for s in sources)
            console.print(f"  (warm start: after {names} has trained, from a copy of its run, "
                          "with --extend for --resume)", highlight=False, soft_wrap=True)
        for name, flags in sweep.evals.items():
            console.print("  " + shlex.join(eval_command(run_dir, name, flags, share)),
                          highlight=False, soft_wrap=True)


def run_sweep(sweep: Sweep, out: Path, *, backend: str = "local", parallel: int = 1,
              cpus: int | None = None, cpus_per_trial: int | None = None,
              address: str | None = None, live: bool = True,
              console: Console | None = None, amend: bool = False,
              only: list[str] | None = None, warm_start: bool = True) -> int:
    """Run what is left of a sweep (of its trials matching ``only``, in that
    order); 0 when every trial run is done, 1 when some failed. ``warm_start``:
    a trial that only trains longer than another may start from its finished run."""
    console = console or Console()
    out = Path(out).resolve()
    if parallel < 1 or (cpus is not None and cpus < 1) or (cpus_per_trial or 1) < 1:
        raise ValueError("--parallel, --cpus and --cpus-per-trial must be >= 1")
    chosen = select(sweep.trials, only)  # before anything is written: a typo writes nothing
    out.mkdir(parents=True, exist_ok=True)
    with _claim(out):
        # 1. The sweep dir belongs to this sweep.
        _record_or_check(sweep, out, amend)

        # 2. Plan: trials marked done are not run again.
        todo = [t for t in chosen if not is_done(out / "trials" / t.id, sweep.evals)]
        n_done = len(chosen) - len(todo)

        # 3. Run the rest, each with its CPU share.
        results: dict[str, dict] = {}
        with make_backend(backend, parallel, cpus, address) as runner:
            share = share_of(runner.cpus, parallel, cpus_per_trial)
            jobs = [Job(t, str(out / "trials" / t.id), share, sweep.evals,
                        _warm_from(t, sweep, out) if warm_start else ()) for t in todo]
            by_only = f" ({len(chosen)} chosen by --only)" if only else ""
            console.print(f"sweep {sweep.name}: {len(sweep.trials)} trials{by_only}, {n_done} already "
                          f"done; {runner.name} backend, {parallel} at a time, "
                          f"{share} CPU(s) each; {out}", highlight=False, soft_wrap=True)

            def on_result(job: Job, m: dict) -> None:
                results[job.trial.id] = m
                display.result(job, m)

            # (after the backend: ray.init installs its own SIGTERM handler)
            with _sigterm_as_interrupt(), \
                    Display(len(chosen), n_done, console, live) as display:
                runner.run(jobs, display.start, on_result, display.tick, display.hold)

        # 4. The summary of everything finished so far.
        s = summary.build(out)
        paths = summary.write(s, out)
        summary.print_summary(s, console)
        console.print("wrote " + ", ".join(str(p) for p in paths), highlight=False,
                      soft_wrap=True)
        failed = [tid for tid, m in results.items() if m.get("status") != "done"]
        if failed:
            console.print(f"[red]{len(failed)} trial(s) did not finish[/]: {', '.join(failed)} "
                          "(logs in their trial dirs; rerun the same command to retry them)",
                          soft_wrap=True)
            return 1
        return 0


def _warm_from(trial: Trial, sweep: Sweep, out: Path) -> tuple[tuple[str, str], ...]:
    return tuple((t.id, str(out / "trials" / t.id))
                 for t in spec_mod.warm_start_sources(trial, sweep.trials))


def default_out(sweep: Sweep) -> Path:
    return Path("runs") / f"sweep-{sweep.name}"


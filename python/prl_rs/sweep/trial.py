"""One trial: train (resumably), then evaluate on each eval set, as subprocesses.

Both backends run :func:`run_trial` (the Ray one inside a task). The trial's
``trial.json`` manifest, rewritten atomically after every step, says where
it stands; ``status == "done"`` is the done-marker a rerun skips. A killed
trial resumes: training with the trainer's own ``--resume`` from its last
checkpoint, evaluation from the first eval set not marked done.

A trial that is another finished trial of the sweep trained for more RL
episodes (``spec.warm_start_sources``) starts from a copy of that trial's run
and trains the rest with the trainer's ``--extend``: the same model, log and
metrics as training it from the start (tests/python/test_sweep.py), minus the
episodes already trained. ``trial.json`` says so under ``warm_start``.
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from prl_rs.sweep.spec import Trial

MANIFEST = "trial.json"
THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS",
               "RAYON_NUM_THREADS")

# Set to stop between steps (the local backend on Ctrl-C / SIGTERM); the live
# subprocesses are in LIVE so that they can be terminated.
STOP = threading.Event()
LIVE: set[subprocess.Popen] = set()
_LIVE_LOCK = threading.Lock()

# Run a command so that it dies with the process that started it (Linux
# PR_SET_PDEATHSIG, kept across exec): a SIGKILLed sweep must not leave a
# trainer behind that a rerun would race on the same run dir.
_GUARD = (
    "import ctypes, os, signal, sys\n"
    "ctypes.CDLL(None).prctl(1, signal.SIGTERM)\n"
    "if os.getppid() != int(sys.argv[1]):\n"
    "    sys.exit(143)\n"  # the parent died before prctl took effect
    "os.execv(sys.argv[2], sys.argv[2:])\n"
)


@dataclass(frozen=True)
class Job:
    """What a backend runs: a trial, its run dir, its CPU share, the eval sets."""

    trial: Trial
    run_dir: str
    threads: int
    evals: dict[str, list[str]]
    # (trial id, run dir) of the trials it may warm-start from, longest first
    warm_from: tuple[tuple[str, str], ...] = ()


def read_manifest(run_dir: Path) -> dict[str, Any] | None:
    path = Path(run_dir) / MANIFEST
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError:
        return None  # written atomically, so only a foreign file; start it over


def write_manifest(run_dir: Path, m: dict[str, Any]) -> None:
    m["updated"] = time.time()
    path = Path(run_dir) / MANIFEST
    tmp = path.with_name(f".{MANIFEST}.{os.getpid()}.{threading.get_ident()}.tmp")
    tmp.write_text(json.dumps(m, indent=2) + "\n")
    os.replace(tmp, path)


def is_done(run_dir: Path, evals: dict[str, list[str]]) -> bool:
    m = read_manifest(run_dir)
    return bool(m) and m.get("status") == "done" and all(
        m.get("evals", {}).get(name, {}).get("done") for name in evals)


def thread_env(n: int) -> dict[str, str]:
    env = dict(os.environ)
    env.update({var: str(n) for var in THREAD_VARS})
    env["PYTHONUNBUFFERED"] = "1"  # logs in order, up to the moment a trial is killed
    return env


def train_threads(run_dir: Path, share: int) -> tuple[int, int]:
    """(torch, sim) threads: the share, or those a run to be resumed started with
    (the trainer's --resume refuses a config that differs in them)."""
    cfg_path = run_dir / "config.toml"
    if (run_dir / "checkpoint.pt").exists() and cfg_path.exists():
        with cfg_path.open("rb") as f:
            train = tomllib.load(f).get("train", {})
        return int(train.get("torch_threads", share)), int(train.get("sim_threads", share))
    return share, share


def train_command(trial: Trial, run_dir: Path, torch_threads: int, sim_threads: int,
                  extend: bool = False) -> list[str]:
    """``extend``: the run dir holds a shorter sibling's run (a warm start); --extend
    gives it this trial's rl.episodes and otherwise resumes like --resume."""
    cmd = [sys.executable, "-m", "prl_rs.train", "--policy", trial.policy,
           "--config", trial.config, "--seed", str(trial.seed), "--out", str(run_dir),
           "--extend" if extend else "--resume", "--no-progress"]
    sets = [*trial.train_sets(), f"train.torch_threads={torch_threads}",
            f"train.sim_threads={sim_threads}"]
    for item in sets:
        cmd += ["--set", item]
    return cmd


def _trained(run_dir: Path) -> bool:
    """A trial whose training has finished and left its checkpoint (a warm start's source)."""
    m = read_manifest(run_dir)
    return bool(m and m.get("train", {}).get("done") and (run_dir / "checkpoint.pt").is_file()
                and (run_dir / "config.toml").is_file())


def _waiting_for(job: Job, active: set[str]) -> str | None:
    """The warm start's source a job should wait for, or None: it has no run of its own
    yet, and its longest source that has trained or will train in this run has not
    trained yet."""
    if not job.warm_from:
        return None
    run_dir = Path(job.run_dir)
    m = read_manifest(run_dir)
    if (run_dir / "checkpoint.pt").exists() or (m and m.get("train", {}).get("done")):
        return None  # it resumes (or evaluates) its own run
    for source_id, source_dir in job.warm_from:  # longest first
        if _trained(Path(source_dir)):
            return None
        if source_id in active:
            return source_id
    return None


def _active(pending: Iterable[Job], running: Iterable[Job]) -> set[str]:
    return {j.trial.id for j in (*pending, *running)}


def next_job(pending: list[Job], running: Iterable[Job]) -> Job | None:
    """Take the first pending job that is not waiting for a warm start, or None. A job
    waits while the source it would copy is a job of this run (pending or running) that has
    not finished training: started now it would train the shared episodes again, while
    the wait is for a part of the very work the copy saves."""
    running = list(running)
    active = _active(pending, running)
    for i, job in enumerate(pending):
        if _waiting_for(job, active) is None:
            return pending.pop(i)
    # Sources only run ahead of what waits for them, so something runs; if not, never stall.
    return None if running or not pending else pending.pop(0)


def held_jobs(pending: list[Job], running: Iterable[Job]) -> list[tuple[Job, str]]:
    """The pending jobs that wait for a warm start's source, each with that source's id
    (what the display names, so that an idle slot is explained)."""
    active = _active(pending, running)
    held = [(job, _waiting_for(job, active)) for job in pending]
    return [(job, source) for job, source in held if source is not None]


def _config_differences(trial: Trial, saved: dict[str, Any]) -> list[str]:
    """Keys in which a run's config.toml differs from the config this trial trains with,
    but for rl.episodes, the thread counts (a warm start keeps the source's) and what
    --resume ignores: a source trained before a config or default changed shows here."""
    from prl_rs.evaluate.config import resolve_env_config
    from prl_rs.train.config import build_config, resume_differences

    cfg, _ = build_config(trial.config, trial.train_sets(), trial.seed)
    cfg["env"] = resolve_env_config(cfg["env"])
    saved = dict(saved)
    policy = saved.pop("policy", {}).get("name")
    threads = {"train.torch_threads", "train.sim_threads"}
    return (["policy"] if policy != trial.policy else []) + resume_differences(saved, cfg, threads)


def warm_start_source(job: Job) -> tuple[dict[str, Any] | None, list[str]]:
    """(The longest of ``job.warm_from`` that has finished training and can be extended
    into this trial, as trial.json's ``warm_start`` entry, or None; why others could not).
    Only a run that ended on a whole round qualifies (one with a short last round would
    not continue as the longer run does), and only one whose config is this trial's but
    for rl.episodes (the trainer's --extend would refuse any other difference)."""
    skipped = []
    for source_id, source_dir in job.warm_from:
        src = Path(source_dir)
        if not _trained(src):
            continue
        with (src / "config.toml").open("rb") as f:
            cfg = tomllib.load(f)
        episodes = cfg.get("rl", {}).get("episodes")
        round_size = cfg.get("train", {}).get("parallel_envs")
        if not (isinstance(episodes, int) and isinstance(round_size, int) and round_size > 0
                and episodes < job.trial.rl_episodes):
            skipped.append(f"{source_id}: rl.episodes = {episodes!r} is not below "
                           f"{job.trial.rl_episodes}")
        elif episodes % round_size:
            skipped.append(f"{source_id}: its last round was short ({episodes} episodes, "
                           f"rounds of {round_size})")
        elif diff := _config_differences(job.trial, cfg):
            skipped.append(f"{source_id}: its config.toml differs in {diff} (trained "
                           "before a config or default changed?)")
        else:
            info = src / "run_info.json"
            run_info = json.loads(info.read_text()) if info.is_file() else {}
            return {"from": source_id, "rl_episodes": episodes,
                    "commits": run_info.get("commits"),
                    "environments": run_info.get("environments")}, skipped
    return None, skipped


def holds_shorter_run(run_dir: Path, trial: Trial) -> bool:
    """run_dir holds a warm start's copy (its manifest names the source) with fewer RL
    episodes than the trial's (or its extension, killed before the new length was
    written). A trial's own run with fewer episodes (a shipped config changed under the
    sweep dir) is resumed, and the trainer's --resume says how its config differs."""
    cfg_path = run_dir / "config.toml"
    if not ((run_dir / "checkpoint.pt").is_file() and cfg_path.is_file()):
        return False
    if "warm_start" not in (read_manifest(run_dir) or {}):
        return False
    with cfg_path.open("rb") as f:
        episodes = tomllib.load(f).get("rl", {}).get("episodes")
    return isinstance(episodes, int) and episodes < trial.rl_episodes


# What a warm start leaves behind of the source's run dir: its manifest, logs and evaluations.
def _not_copied(name: str) -> bool:
    return name == MANIFEST or name.startswith(("eval-", ".")) or name.endswith(".log")


def clear_run(run_dir: Path) -> None:
    """Remove a trainer run's files (and a warm start's staging dir) from a trial dir,
    keeping the trial's manifest, logs and evaluations."""
    shutil.rmtree(run_dir / ".warm-start", ignore_errors=True)
    for p in run_dir.iterdir():
        if not _not_copied(p.name):
            shutil.rmtree(p) if p.is_dir() else p.unlink()


def copy_run(src: Path, dst: Path) -> None:
    """Copy a trainer run dir's files into dst via a staging dir, checkpoint.pt last:
    until it is in place, dst holds no run to resume (a kill means a fresh copy)."""
    stage = dst / ".warm-start"
    shutil.rmtree(stage, ignore_errors=True)
    stage.mkdir()
    for p in src.iterdir():
        if _not_copied(p.name) or p.name.endswith(".tmp"):  # .tmp: a save cut short
            continue
        if p.is_dir():
            shutil.copytree(p, stage / p.name)
        else:
            shutil.copy2(p, stage / p.name)
    for p in sorted(stage.iterdir(), key=lambda p: p.name == "checkpoint.pt"):
        target = dst / p.name
        if target.is_dir():
            shutil.rmtree(target)  # e.g. tb/ of an attempt that died before its first checkpoint
        os.replace(p, target)
    stage.rmdir()


def eval_command(run_dir: Path, name: str, flags: list[str], threads: int) -> list[str]:
    return [sys.executable, "-m", "prl_rs.evaluate", "--run", str(run_dir),
            "--out", str(run_dir / f"eval-{name}"), "--threads", str(threads), *flags]


def _guarded(cmd: list[str]) -> list[str]:
    if not sys.platform.startswith("linux"):
        return cmd
    return [sys.executable, "-c", _GUARD, str(os.getpid()), *cmd]


def _wait(proc: subprocess.Popen) -> tuple[int, float | None]:
    """Wait for proc: (exit code, CPU seconds, user + system, of the step's process
    and the children it waited for). CPU time leaves out time the step was
    stopped (SIGSTOP) or waited for a core, which its wall time counts; None
    where the OS has no wait4 or another thread reaped the process first."""
    if not hasattr(os, "wait4"):
        return proc.wait(), None
    try:
        _, status, usage = os.wait4(proc.pid, 0)
    except ChildProcessError:  # reaped by Popen.poll (terminate_live) in the meantime
        return proc.wait(), None
    proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, usage.ru_utime + usage.ru_stime


def _run(cmd: list[str], log_path: Path, threads: int,
         on_start) -> tuple[int, float, float | None]:
    """Run one step with its output appended to log_path; (exit code, wall
    seconds, CPU seconds or None)."""
    t0 = time.time()
    with log_path.open("ab") as log:
        log.write(f"\n$ {shlex.join(cmd)}\n".encode())
        log.flush()
        proc = subprocess.Popen(_guarded(cmd), stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, env=thread_env(threads))
        with _LIVE_LOCK:
            LIVE.add(proc)
        if STOP.is_set():  # stopped while it started: terminate_live may have missed it
            proc.terminate()
        try:
            on_start(proc.pid)
            rc, cpu = _wait(proc)
        finally:
            with _LIVE_LOCK:
                LIVE.discard(proc)
    return rc, time.time() - t0, cpu


def terminate_live(timeout: float = 10.0) -> None:
    """SIGTERM every running step (they resume from their checkpoints), then SIGKILL."""
    with _LIVE_LOCK:
        procs = list(LIVE)
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    deadline = time.time() + timeout
    for p in procs:
        try:
            p.wait(max(0.0, deadline - time.time()))
        except subprocess.TimeoutExpired:
            p.kill()


def _add_cpu(entry: dict[str, Any], cpu: float | None) -> None:
    """Add a step's CPU seconds to entry["cpu_seconds"] (call it before adding
    the wall seconds). None once any attempt's figure is missing (no wait4, the
    process reaped elsewhere, attempts made before CPU time was recorded), so
    that a partial sum never poses as the whole."""
    before = entry.get("cpu_seconds", None if entry.get("seconds") else 0.0)
    entry["cpu_seconds"] = None if before is None or cpu is None else before + cpu


def run_trial(job: Job) -> dict[str, Any]:
    """Run what is left of a trial; returns its final manifest (status done,
    failed or interrupted). Steps that fail do not raise: the manifest says why."""
    trial, run_dir = job.trial, Path(job.run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    m = read_manifest(run_dir) or {
        "id": trial.id, "point": trial.record(), "train": {"done": False, "seconds": 0.0},
        "evals": {}, "attempts": 0, "started": time.time(),
    }
    m.update(status="running", error=None, host=socket.gethostname(), threads=job.threads,
             attempts=m["attempts"] + 1, attempt_started=time.time())

    def step(stage: str, cmd: list[str], log_name: str,
             threads: int) -> tuple[bool, float, float | None]:
        if STOP.is_set():
            m.update(status="interrupted", stage=None, pid=None)
            write_manifest(run_dir, m)
            return False, 0.0, 0.0

        def started(pid: int) -> None:
            m.update(stage=stage, pid=pid)
            write_manifest(run_dir, m)

        rc, seconds, cpu = _run(cmd, run_dir / log_name, threads, started)
        m["pid"] = None
        if rc != 0:
            status = "interrupted" if STOP.is_set() else "failed"
            m.update(status=status, error=f"{stage} exited with code {rc}; see "
                     f"{run_dir / log_name}")
            write_manifest(run_dir, m)
        return rc == 0, seconds, cpu

    # 1. Train (or continue training) unless the model is already there.
    if not (m["train"]["done"] and (run_dir / "model.pt").is_file()):
        if not (run_dir / "checkpoint.pt").exists():
            # Nothing to resume: start from a finished shorter sibling where there is one.
            if m.pop("warm_start", None) is not None:
                clear_run(run_dir)  # a copy cut short: none of the source's files may stay
            if STOP.is_set():
                m.update(status="interrupted", stage=None, pid=None)
                write_manifest(run_dir, m)
                return m
            source, skipped = warm_start_source(job)
            notes = [f"warm start: not from {why}" for why in skipped]
            if source is not None:
                # Named in the manifest (training not done) before the copy begins, so that
                # a copy cut short is cleared on the next attempt.
                m["warm_start"] = source
                m["train"]["done"] = False
                write_manifest(run_dir, m)
                try:
                    copy_run(Path(dict(job.warm_from)[source["from"]]), run_dir)
                except OSError as exc:
                    m.update(status="failed", error=f"warm start from {source['from']}: {exc}")
                    write_manifest(run_dir, m)
                    return m
                notes.append(f"warm start: copied {source['from']}'s run "
                             f"({source['rl_episodes']} RL episodes); --extend trains the rest")
            if notes:
                with (run_dir / "train.log").open("a") as log:
                    log.write("".join(f"\n{n}" for n in notes) + "\n")
        torch_threads, sim_threads = train_threads(run_dir, job.threads)
        cmd = train_command(trial, run_dir, torch_threads, sim_threads,
                            extend=holds_shorter_run(run_dir, trial))
        ok, seconds, cpu = step("train", cmd, "train.log", torch_threads)
        _add_cpu(m["train"], cpu)
        m["train"]["seconds"] += seconds
        if not ok:
            write_manifest(run_dir, m)
            return m
        m["train"].update(done=True, torch_threads=torch_threads, sim_threads=sim_threads)
        write_manifest(run_dir, m)

    # 2. Evaluate on every eval set not done yet.
    for name, flags in job.evals.items():
        if m["evals"].get(name, {}).get("done"):
            continue
        ok, seconds, cpu = step(f"eval {name}", eval_command(run_dir, name, flags, job.threads),
                                f"eval-{name}.log", job.threads)
        if not ok:
            return m
        m["evals"][name] = {"done": True, "seconds": seconds, "cpu_seconds": cpu,
                            "flags": flags}
        write_manifest(run_dir, m)

    # 3. The done-marker: only now will a rerun skip this trial.
    m.update(status="done", stage=None, finished=time.time())
    write_manifest(run_dir, m)
    return m

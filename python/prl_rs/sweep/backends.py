"""Where trials run: ``local`` (subprocesses on this machine, N at a time) or
``ray`` (one Ray task per trial, reserving its CPU share with ``num_cpus``).

A backend knows how many CPUs it has (``cpus``) and runs jobs with
``run(jobs, on_start, on_result, tick, on_hold)``: ``on_start(job)`` when a
trial is handed out, ``on_result(job, manifest)`` as each one ends, ``tick()``
about once a second (the progress display), ``on_hold(job, source_id)`` for
each pending trial held back for its warm start's source. Both run the same
:func:`prl_rs.sweep.trial.run_trial`, and both hand jobs out in order but for
those that wait for a warm start's source (:func:`prl_rs.sweep.trial.next_job`).
"""

from __future__ import annotations

import os
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from typing import Any

from prl_rs.sweep import trial as trial_mod
from prl_rs.sweep.trial import Job, held_jobs, next_job, read_manifest, run_trial

RAY_MISSING = ('the ray backend needs Ray, an optional dependency: pip install ".[sweep]" '
               '(or pip install "ray>=2.9")')


def available_cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _crashed(job: Job, error: str) -> dict[str, Any]:
    m = read_manifest(job.run_dir) or {"id": job.trial.id}
    m.update(status="failed", error=error)
    return m


def _report_held(pending: list[Job], running, on_hold) -> None:
    if on_hold is not None and pending:
        for job, source_id in held_jobs(pending, running):
            on_hold(job, source_id)


class LocalBackend:
    """Trials in threads of this process, each waiting on its subprocesses."""

    name = "local"

    def __init__(self, parallel: int, cpus: int | None = None):
        self.parallel = parallel
        self.cpus = cpus or available_cpus()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def run(self, jobs: list[Job], on_start, on_result, tick, on_hold=None) -> None:
        pending = list(jobs)
        trial_mod.STOP.clear()
        with ThreadPoolExecutor(max_workers=self.parallel) as pool:
            running = {}
            try:
                while pending or running:
                    while pending and len(running) < self.parallel:
                        job = next_job(pending, running.values())
                        if job is None:  # the rest wait for a warm start's source
                            break
                        on_start(job)
                        running[pool.submit(run_trial, job)] = job
                    _report_held(pending, running.values(), on_hold)
                    done, _ = wait(running, timeout=1.0, return_when=FIRST_COMPLETED)
                    for fut in done:
                        job = running.pop(fut)
                        try:
                            result = fut.result()
                        except Exception as exc:  # a bug, not a failed step: keep going
                            result = _crashed(job, f"{type(exc).__name__}: {exc}")
                        on_result(job, result)
                    tick()
            except BaseException:
                # Ctrl-C / SIGTERM: no new steps; running ones stop and stay resumable.
                trial_mod.STOP.set()
                trial_mod.terminate_live()
                raise


class RayBackend:
    """Ray core tasks; ``address`` None starts a local Ray instance with ``cpus``."""

    name = "ray"

    def __init__(self, parallel: int, cpus: int | None = None, address: str | None = None):
        try:
            import ray
        except ImportError:
            raise ValueError(RAY_MISSING) from None
        self.ray = ray
        self.parallel = parallel
        self._owned = False
        if not ray.is_initialized():  # a caller (e.g. a test) may have started Ray already
            if address:
                ray.init(address=address)
            else:
                ray.init(address="local", num_cpus=cpus or available_cpus(),
                         include_dashboard=False)
            self._owned = True
        self.cpus = cpus or int(ray.cluster_resources().get("CPU", 1))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self._owned:
            self.ray.shutdown()
        return False

    def run(self, jobs: list[Job], on_start, on_result, tick, on_hold=None) -> None:
        ray = self.ray
        remote = ray.remote(run_trial)
        pending = list(jobs)
        running: dict[Any, Job] = {}
        try:
            while pending or running:
                while pending and len(running) < self.parallel:
                    job = next_job(pending, running.values())
                    if job is None:  # the rest wait for a warm start's source
                        break
                    on_start(job)
                    running[remote.options(num_cpus=job.threads).remote(job)] = job
                _report_held(pending, running.values(), on_hold)
                done, _ = ray.wait(list(running), num_returns=1, timeout=1.0)
                for ref in done:
                    job = running.pop(ref)
                    try:
                        result = ray.get(ref)
                    except ray.exceptions.RayError as exc:
                        result = _crashed(job, f"ray task failed: {exc}")
                    on_result(job, result)
                tick()
        except BaseException:
            # Killing a task's worker kills its subprocesses too (their death signal).
            for ref in running:
                ray.cancel(ref, force=True)
            raise


def make_backend(name: str, parallel: int, cpus: int | None, address: str | None):
    if name == "local":
        if address:
            raise ValueError("--address is for --backend ray")
        return LocalBackend(parallel, cpus)
    if name == "ray":
        return RayBackend(parallel, cpus, address)
    raise ValueError(f"--backend must be 'local' or 'ray', got {name!r}")


"""P-RL imitation gradient steps on the fast and the per-step update path, at a small
and at the full replay size (paper config, 2 torch threads; run with nothing else on
the machine). Prints ms per step."""

import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from prl_rs.train.config import build_config
from prl_rs.train.progress import Display
from prl_rs.train.trainer import Trainer

torch.set_num_threads(2)


def make(sets: list[str]) -> Trainer:
    cfg, _ = build_config("paper", ["train.progress=false", *sets], 0)
    trainer = Trainer("prl", cfg, Path(tempfile.mkdtemp()) / "r")
    trainer._demonstrations(Display(False))
    return trainer


def ms_per_step(trainer: Trainer, n: int, rng: np.random.Generator, steps: int = 200) -> float:
    batches = [torch.as_tensor(rng.integers(0, n, 100)) for _ in range(steps)]
    with trainer._step_threads():
        for idx in batches[:20]:  # warm-up
            trainer._gradient_step(idx)
        t0 = time.perf_counter()
        for idx in batches[20:]:
            trainer._gradient_step(idx)
    return (time.perf_counter() - t0) / (steps - 20) * 1e3


trainers = {"fast": make([]), "perstep": make(["train.fast_updates=false"])}
rng = np.random.default_rng(0)
for rep in range(2):
    for name, trainer in trainers.items():
        for n in (10_000, len(trainer.memory)):
            print(rep, name, n, f"{ms_per_step(trainer, n, rng):.2f} ms/step", flush=True)

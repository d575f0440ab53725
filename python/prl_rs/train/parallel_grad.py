"""Data-parallel gradient steps on the threads of one process.

A batch is cut into ``workers`` contiguous slices; each worker thread runs the
forward and backward pass of its slice (``torch.autograd.grad``, so workers
never write the same ``.grad``) while torch runs every op on one thread; the
slices' gradients are then summed in slice order and the optimizer steps once.
The result is the full batch's mean-squared-error gradient, summed in another
order than one pass would: deterministic, and the same whatever the load or
the number of cores, for a given ``workers``. With ``motion`` targets (Belief-RL's
``belief.motion_loss``) the loss adds the weighted mean squared error of the
network's motion head (``value_and_motion``), slice by slice in the same way.

Why not torch's own intra-op threads: this network's ops are small (a few
hundred microseconds), and OpenMP's per-op fork/join costs a third of the
second core on an idle machine and, on a busy one, spin-waits for a thread
that lost its core (10-30x slower steps, docs/benchmarks.md). Whole slices per
thread need no synchronisation until the end of the step, and a worker that
waits for a core just finishes later.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from itertools import pairwise

import torch


class ParallelGrad:
    def __init__(self, model: torch.nn.Module, workers: int):
        self.params = [p for p in model.parameters() if p.requires_grad]
        self.model = model
        self.workers = int(workers)
        self.pool = ThreadPoolExecutor(self.workers) if self.workers > 1 else None
        self.last_motion_loss: torch.Tensor | None = None

    def _slice_grad(self, features: torch.Tensor, target: torch.Tensor, total: int,
                    motion: torch.Tensor | None, weight: float):
        if motion is None:
            value = self.model(features)
            sq_sum = (value - target).square().sum()
            objective = sq_sum / total
            motion_sq = None
        else:
            value, predicted = self.model.value_and_motion(features)
            sq_sum = (value - target).square().sum()
            motion_sq = (predicted - motion).square().sum()
            objective = sq_sum / total + weight * motion_sq / (total * motion[0].numel())
        grads = torch.autograd.grad(objective, self.params, allow_unused=True)
        return grads, sq_sum.detach(), None if motion_sq is None else motion_sq.detach()

    def step(self, features: torch.Tensor, target: torch.Tensor,
             optimizer: torch.optim.Optimizer, motion: torch.Tensor | None = None,
             motion_weight: float = 0.0) -> torch.Tensor:
        """One SGD step on the batch's MSE (plus ``motion_weight`` times the motion head's
        MSE against ``motion`` (B, H, 2), when given); returns the value MSE (detached).
        ``last_motion_loss`` holds the motion head's MSE of the step (None without)."""
        total = target.shape[0]
        if self.pool is None or total < 2 * self.workers:
            parts = [self._slice_grad(features, target, total, motion, motion_weight)]
        else:
            bounds = [round(i * total / self.workers) for i in range(self.workers + 1)]
            futures = [self.pool.submit(self._slice_grad, features[a:b], target[a:b], total,
                                        None if motion is None else motion[a:b], motion_weight)
                       for a, b in pairwise(bounds)]
            parts = [f.result() for f in futures]
        for i, p in enumerate(self.params):
            g = None
            for grads, _, _ in parts:  # slice order: the sum does not depend on scheduling
                if grads[i] is not None:
                    g = grads[i] if g is None else g + grads[i]
            p.grad = g if g is not None else torch.zeros_like(p)
        optimizer.step()
        loss = parts[0][1]
        for _, sq, _ in parts[1:]:
            loss = loss + sq
        self.last_motion_loss = None
        if motion is not None:
            motion_sq = parts[0][2]
            for _, _, sq in parts[1:]:
                motion_sq = motion_sq + sq
            self.last_motion_loss = motion_sq / motion.numel()
        return loss / total

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True)

"""Data-parallel gradient steps on the threads of one process.

A batch is cut into ``workers`` contiguous slices; each worker thread runs the
forward and backward pass of its slice (``torch.autograd.grad``, so workers
never write the same ``.grad``) while torch runs every op on one thread; the
slices' gradients are then summed in slice order and the optimizer steps once.
The result is the full batch's mean-squared-error gradient, summed in another
order than one pass would: deterministic, and the same whatever the load or
the number of cores, for a given ``workers``.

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

    def _slice_grad(self, features: torch.Tensor, target: torch.Tensor, total: int):
        value = self.model(features)
        sq_sum = (value - target).square().sum()
        grads = torch.autograd.grad(sq_sum / total, self.params, allow_unused=True)
        return grads, sq_sum.detach()

    def step(self, features: torch.Tensor, target: torch.Tensor,
             optimizer: torch.optim.Optimizer) -> torch.Tensor:
        """One SGD step on the batch's MSE; returns the loss (detached)."""
        total = target.shape[0]
        if self.pool is None or total < 2 * self.workers:
            parts = [self._slice_grad(features, target, total)]
        else:
            bounds = [round(i * total / self.workers) for i in range(self.workers + 1)]
            futures = [self.pool.submit(self._slice_grad, features[a:b], target[a:b], total)
                       for a, b in pairwise(bounds)]
            parts = [f.result() for f in futures]
        for i, p in enumerate(self.params):
            g = None
            for grads, _ in parts:  # slice order: the sum does not depend on scheduling
                if grads[i] is not None:
                    g = grads[i] if g is None else g + grads[i]
            p.grad = g if g is not None else torch.zeros_like(p)
        optimizer.step()
        loss = parts[0][1]
        for _, sq in parts[1:]:
            loss = loss + sq
        return loss / total

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True)

import time, torch, tempfile, numpy as np, sys
from pathlib import Path
from prl_rs.train.config import build_config
from prl_rs.train.trainer import Trainer
from prl_rs.train.progress import Display
torch.set_num_threads(2)
def make(sets):
    cfg, _ = build_config("paper", ["train.progress=false", *sets], 0)
    tr = Trainer("prl", cfg, Path(tempfile.mkdtemp()) / "r")
    tr._demonstrations(Display(False))
    return tr
trs = {"fast": make([]), "perstep": make(["train.fast_updates=false"])}
rng = np.random.default_rng(0)
def run(tr, n, steps=200):
    idxs = [torch.as_tensor(rng.integers(0, n, 100)) for _ in range(steps)]
    with tr._step_threads():
        for i in idxs[:20]: tr._gradient_step(i)
        t = time.perf_counter()
        for i in idxs[20:]: tr._gradient_step(i)
    return (time.perf_counter() - t) / (steps - 20) * 1e3
for rep in range(2):
    for name, tr in trs.items():
        for n in (10_000, len(tr.memory)):
            print(rep, name, n, f"{run(tr, n):.2f} ms/step", flush=True)

"""A training killed with SIGKILL anywhere loses nothing: resumed with --resume,
it ends with the model and log of a run that was never interrupted.

Each kill is a real SIGKILL of a real training subprocess. The fault points
(``prl_rs.train.faults``) choose the instant, so that every kill lands between
two checkpoints: during the demonstrations (before the first checkpoint),
inside an imitation epoch, between imitation checkpoints, after an RL rollout
and inside an RL round's gradient steps.
"""

import os
import signal
import subprocess
import sys

import torch

from runlogs import read_log

SETS = [
    "train.progress=false", "train.torch_threads=1", "train.sim_threads=1",
    "env.num_humans=2", "il.episodes=24", "il.parallel_envs=8", "il.epochs=4",
    "il.checkpoint_every_epochs=2", "rl.episodes=24", "train.parallel_envs=8",
    "rl.updates_per_episode=2", "rl.target_update_episodes=8", "rl.epsilon_decay_episodes=24",
    "validation.every_episodes=8", "validation.episodes=4",
]
KILLS = ["demo_round:2", "il_epoch_step:3", "il_epoch:3", "rl_rollout:2", "rl_step:20"]


def train(out, kill_at=None):
    cmd = [sys.executable, "-m", "prl_rs.train", "--policy", "prl", "--config", "quick",
           "--out", str(out), "--resume", "--no-progress"]
    for item in SETS:
        cmd += ["--set", item]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    env.pop("PRL_RS_KILL_AT", None)
    if kill_at:
        env["PRL_RS_KILL_AT"] = kill_at
    return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)


def test_sigkill_anywhere_then_resume_gives_the_uninterrupted_run(tmp_path):
    ref, crashed = tmp_path / "ref", tmp_path / "crashed"
    done = train(ref)
    assert done.returncode == 0, done.stderr
    for point in KILLS:
        killed = train(crashed, point)
        assert killed.returncode == -signal.SIGKILL, (point, killed.returncode, killed.stderr)
        assert not (crashed / "model.pt").exists()
    resumed = train(crashed)
    assert resumed.returncode == 0, resumed.stderr
    a = torch.load(ref / "model.pt", weights_only=False)["state_dict"]
    b = torch.load(crashed / "model.pt", weights_only=False)["state_dict"]
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert read_log(ref) == read_log(crashed)
    phases = [r["phase"] for r in read_log(crashed)]
    assert phases.count("il") == 3 and phases.count("il_train") == 4 and phases.count("rl") == 3

"""The weight-drift diagnostic: the initialization it rebuilds is the trainer's."""

from __future__ import annotations

import json

import pytest
import torch

from prl_rs.evaluate.cli import main as evaluate_main
from prl_rs.policies.drift import initial_network, module_drift
from prl_rs.train.config import build_config
from prl_rs.train.trainer import Trainer

BASE = ["train.progress=false", "train.torch_threads=1", "train.sim_threads=1",
        "validation.every_episodes=0", "env.num_humans=2", "il.episodes=8", "il.epochs=1",
        "rl.episodes=8", "train.parallel_envs=4", "rl.updates_per_episode=1"]


@pytest.mark.parametrize("policy", ["cadrl", "lstm_rl", "sarl", "prl", "belief"])
def test_the_rebuilt_initialization_is_the_trainer_s(policy, tmp_path):
    cfg, _ = build_config("quick", [*BASE, "train.seed=3"])
    trainer = Trainer(policy, cfg, tmp_path)
    rebuilt = initial_network(policy, cfg[policy], 3).state_dict()
    started = trainer.model.state_dict()
    assert started.keys() == rebuilt.keys()
    assert all(torch.equal(started[k], rebuilt[k]) for k in started)
    other = initial_network(policy, cfg[policy], 4).state_dict()  # the seed matters
    assert not all(torch.equal(started[k], other[k]) for k in started)
    torch.manual_seed(7)
    expected = torch.rand(3)
    torch.manual_seed(7)
    initial_network(policy, cfg[policy], 3)
    assert torch.equal(torch.rand(3), expected)  # the caller's random state is untouched


def test_drift_of_a_trained_run_and_of_its_initialization(tmp_path):
    cfg, _ = build_config("quick", [*BASE, "train.seed=1"])
    run = tmp_path / "run"
    assert Trainer("prl", cfg, run).run() == "done"
    rows = module_drift(run)
    assert [r["module"] for r in rows] == ["encoder", "lstm", "attention", "decision"]
    params = sum(p.numel() for p in initial_network("prl", cfg["prl"], 1).parameters())
    assert sum(r["params"] for r in rows) == params
    assert all(r["change_norm"] > 0 and r["relative"] == pytest.approx(
        r["change_norm"] / r["init_norm"]) for r in rows)
    # The same file holding the initial weights has moved nowhere.
    payload = torch.load(run / "model.pt", weights_only=False)
    payload["state_dict"] = initial_network("prl", cfg["prl"], 1).state_dict()
    torch.save(payload, run / "model.pt")
    assert all(r["change_norm"] == 0 for r in module_drift(run))
    payload["state_dict"].pop("lstm.weight_hh_l0")  # a network of other code
    torch.save(payload, run / "model.pt")
    with pytest.raises(ValueError, match="network code changed"):
        module_drift(run)
    payload["state_dict"] = initial_network("prl", cfg["prl"], 1).state_dict()
    torch.save(payload, run / "model.pt")
    # The CLI writes the same figures.
    assert evaluate_main(["--weight-drift", "--run", str(run), "--out", str(tmp_path / "o")]) == 0
    written = json.loads((tmp_path / "o" / "weight_drift.json").read_text())
    assert written == {str(run): module_drift(run)}


def test_drift_needs_a_run_dir(tmp_path, capsys):
    with pytest.raises(FileNotFoundError, match=r"model\.pt"):
        module_drift(tmp_path)
    assert evaluate_main(["--weight-drift", "--policy", "orca"]) == 2
    assert "--weight-drift needs --run" in capsys.readouterr().out

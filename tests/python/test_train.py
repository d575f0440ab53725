"""Trainer tests on the real batched simulator, with tiny configs (CPU, seconds each)."""

import csv
import subprocess
import sys

import numpy as np
import pytest
import torch

from prl_rs.policies import load_agent
from prl_rs.policies.networks import make_network
from prl_rs.train import rollout
from prl_rs.train.__main__ import main
from prl_rs.train.config import build_config
from prl_rs.train.trainer import Trainer, epsilon_at, evaluate_agent, make_env
from runlogs import read_log

BASE = [
    "train.progress=false", "train.torch_threads=1", "train.sim_threads=1",
    "env.num_humans=1", "validation.every_episodes=0",
]


def tiny(*sets):
    cfg, _ = build_config("quick", BASE + list(sets))
    return cfg


# ---- config and CLI ------------------------------------------------------------

def test_cli_help_explains_flags():
    out = subprocess.run([sys.executable, "-m", "prl_rs.train", "--help"],
                         capture_output=True, text=True, check=True).stdout
    for flag in ("--policy", "--config", "--out", "--seed", "--resume", "--extend", "--set"):
        assert flag in out
    assert "rl.episodes" in out


@pytest.mark.parametrize(("item", "message"), [
    ("rl.episodez=3", "unknown config key 'rl.episodez'"),
    ("rl.episodes=1.5", "rl.episodes must be of type int"),
    ("nosuch.key=1", r"unknown config table \[nosuch\]"),
    ("rl.epsilon_start=2.0", "rl.epsilon_start must be in"),
    ("train.gamma=0", "train.gamma must be in"),
    ("rl.predictor=psychic", "rl.predictor must be one of"),
    ("rl", "expected table.key=value"),
])
def test_bad_config_names_the_key(item, message):
    with pytest.raises(ValueError, match=message):
        build_config("quick", [item])


def test_bad_env_config_names_the_field(tmp_path):
    with pytest.raises(ValueError, match="num_humanz"):
        Trainer("sarl", tiny("env.num_humanz=3"), tmp_path)


def test_cli_bad_config_is_a_clear_error(tmp_path, capsys):
    rc = main(["--policy", "prl", "--config", "quick", "--out", str(tmp_path / "r"),
               "--set", "il.epochz=3"])
    assert rc == 2
    assert "il.epochz" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--policy", "dqn"])


def test_config_file_and_missing_file(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[rl]\nepisodes = 7\n[prl]\nhistory = 2\n")
    cfg, label = build_config(str(path), ["prl.lstm_hidden=8"])
    assert (cfg["rl"]["episodes"], cfg["prl"]["history"], cfg["prl"]["lstm_hidden"]) == (7, 2, 8)
    assert label == "c" and cfg["rl"]["lr"] == 0.001
    with pytest.raises(ValueError, match="neither a shipped config"):
        build_config(str(tmp_path / "missing.toml"))


def test_epsilon_schedule():
    rl = {"epsilon_start": 0.5, "epsilon_end": 0.01, "epsilon_decay_episodes": 4000}
    eps = epsilon_at(rl, np.array([0, 2000, 4000, 9000]))
    assert np.allclose(eps, [0.5, 0.255, 0.01, 0.01])


# ---- transitions -------------------------------------------------------------

def test_transitions_pad_history_and_discount():
    frames = torch.arange(5, dtype=torch.float32)[:, None, None].expand(5, 2, 10).clone()
    rnd = rollout.Round(
        seeds=np.array([0, 1]), frames=frames,
        rewards=np.array([[0.0, 0.0], [0.0, -0.1], [1.0, 0.0], [0.0, 0.0]]),
        lengths=np.array([3, 4]), events=np.array([rollout.SUCCESS, rollout.TIMEOUT]),
        v_pref=np.array([1.0, 1.0]),
    )
    tr = rollout.transitions(rnd, history=3, gamma=0.9, time_step=0.25)
    assert tr.states.shape == (7, 3, 10)
    # Episode 0, step 0: the first frame repeated; step 2: frames 0, 1, 2.
    assert tr.states[0, :, 0].tolist() == [0, 0, 0]
    assert tr.states[2, :, 0].tolist() == [0, 1, 2]
    assert tr.next_frames[:3, 0].tolist() == [1, 2, 3]
    g = 0.9 ** 0.25
    assert np.allclose(tr.values[:3], [g * g, g, 1.0])
    assert np.allclose(tr.discounts[:3], [g, g, 0.0])
    assert tr.discounts[6] == 0.0  # timeout is terminal unless bootstrap_on_timeout
    tr2 = rollout.transitions(rnd, 3, 0.9, 0.25, bootstrap_on_timeout=True)
    assert np.isclose(tr2.discounts[6], g)
    kept = rollout.transitions(rnd, 3, 0.9, 0.25, keep=np.array([False, True]))
    assert kept.states.shape[0] == 4


# ---- the ORCA demonstrator -------------------------------------------------------

def run_demos(tmp_path, humans, safety, episodes=200):
    cfg = tiny(f"env.num_humans={humans}", f"il.episodes={episodes}", f"il.safety_space={safety}",
               "il.epochs=0", "rl.episodes=0")
    tr = Trainer("sarl", cfg, tmp_path)
    tr.run()
    rows = [r for r in csv.DictReader(open(tmp_path / "log.csv")) if r["phase"] == "il"]
    n = sum(int(r["episodes"]) for r in rows)
    rate = {k: sum(float(r[k]) * int(r["episodes"]) for r in rows) / n
            for k in ("success_rate", "collision_rate", "timeout_rate")}
    return tr, rate


def test_orca_demonstrator_matches_crowdnav_rate(tmp_path):
    # CrowdNav measured 0.43 success for the ORCA robot (safety space 0) among 5
    # humans that do not see it; 200 episodes give a standard error of ~0.035.
    tr, rate = run_demos(tmp_path, humans=5, safety=0.0)
    assert 0.3 <= rate["success_rate"] <= 0.6, rate
    # Imitation keeps success and collision episodes only, with fixed targets.
    m = tr.memory
    assert len(m) > 0 and bool(m.is_fixed[: len(m)].all())
    assert float(m.fixed_values[: len(m)].max()) <= 1.0


def test_orca_demonstrator_one_human(tmp_path):
    _, rate = run_demos(tmp_path, humans=1, safety=0.15, episodes=100)
    assert rate["success_rate"] >= 0.85, rate


# ---- agent ------------------------------------------------------------------------

def test_agent_acts_and_masks_terminal_candidates(tmp_path):
    cfg = tiny()
    env = make_env(Trainer("prl", cfg, tmp_path).env_cfg, 3, 1)
    env.reset([5, 6, 7])
    tr = Trainer("prl", cfg, tmp_path / "b")
    agent = tr.agent
    agent.reset(3)
    actions = agent.act(env, {"robot": env.robot_obs(), "humans": env.human_obs()})
    assert actions.dtype == np.int64 and actions.shape == (3,)
    assert ((actions >= 0) & (actions < 81)).all()
    assert agent.last_attention.shape == (3, cfg["prl"]["history"])
    assert np.allclose(agent.last_attention.sum(1), 1.0, atol=1e-5)
    # The first frame fills the whole history.
    assert torch.equal(agent.robot_hist[:, 0], agent.robot_hist[:, -1])
    q, look = agent.q_values(env, np.arange(3))
    done = torch.as_tensor(look["done"])
    assert torch.equal(q[done], torch.as_tensor(look["reward"], dtype=torch.float32)[done])
    # Epsilon 1 draws the actions from the seeded generator.
    a1 = agent.act(env, None, epsilon=1.0, rng=np.random.default_rng(3))
    a2 = agent.act(env, None, epsilon=1.0, rng=np.random.default_rng(3))
    assert np.array_equal(a1, a2)


# ---- training -----------------------------------------------------------------------

@pytest.mark.parametrize("policy", ["cadrl", "lstm_rl", "sarl", "prl"])
def test_every_policy_trains_and_loads(tmp_path, policy):
    cfg = tiny("il.episodes=8", "il.epochs=1", "rl.episodes=8", "train.parallel_envs=4",
               "rl.updates_per_episode=1", "validation.every_episodes=4",
               "validation.episodes=4")
    assert Trainer(policy, cfg, tmp_path).run() == "done"
    for name in ("config.toml", "checkpoint.pt", "log.csv", "model.pt"):
        assert (tmp_path / name).exists()
    assert list((tmp_path / "tb").iterdir())
    phases = [r["phase"] for r in read_log(tmp_path)]
    assert phases.count("rl") == 2 and phases.count("val") == 2 and "il_train" in phases
    agent = load_agent(tmp_path)
    env = make_env(agent.env_config, 2, 1)
    env.reset([1, 2])
    agent.reset(2)
    assert agent.act(env, None).shape == (2,)
    assert (agent.last_attention is None) == (policy != "prl")


@pytest.mark.parametrize("value_states", [[], ["rl.predictor=static", "rl.value_states=afterstate"]])
def test_resume_gives_the_uninterrupted_result(tmp_path, value_states):
    sets = ["il.episodes=16", "il.epochs=2", "rl.episodes=32", "train.parallel_envs=8",
            "rl.updates_per_episode=2", "rl.target_update_episodes=8",
            "validation.every_episodes=16", "validation.episodes=8", *value_states]
    full, part = tmp_path / "full", tmp_path / "part"
    assert Trainer("prl", tiny(*sets), full).run() == "done"
    assert Trainer("prl", tiny(*sets, "train.stop_after_rounds=2"), part).run() == "stopped"
    assert not (part / "model.pt").exists()
    assert Trainer("prl", tiny(*sets), part, resume=True).run() == "done"
    a = torch.load(full / "model.pt", weights_only=False)["state_dict"]
    b = torch.load(part / "model.pt", weights_only=False)["state_dict"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert read_log(full) == read_log(part)
    # Starting afresh over a run is refused; a changed setting on resume names the key.
    with pytest.raises(ValueError, match="--resume"):
        Trainer("prl", tiny(*sets), part)
    with pytest.raises(ValueError, match=r"rl\.lr"):
        Trainer("prl", tiny(*sets, "rl.lr=0.5"), part, resume=True)


@pytest.mark.parametrize("policy", ["prl", "belief"])
def test_extend_gives_the_run_trained_to_the_new_length(tmp_path, policy):
    import json

    sets = ["il.episodes=16", "il.epochs=2", "train.parallel_envs=8",
            "rl.updates_per_episode=2", "rl.target_update_episodes=8",
            "validation.every_episodes=16", "validation.episodes=8"]
    long, short = tmp_path / "long", tmp_path / "short"
    assert Trainer(policy, tiny(*sets, "rl.episodes=32"), long).run() == "done"
    assert Trainer(policy, tiny(*sets, "rl.episodes=16"), short).run() == "done"
    finished = torch.load(short / "model.pt", weights_only=False)["state_dict"]
    with pytest.raises(ValueError, match="16 there, 32 here; pass --extend"):
        Trainer(policy, tiny(*sets, "rl.episodes=32"), short, resume=True)
    assert Trainer(policy, tiny(*sets, "rl.episodes=32"), short, extend=True).run() == "done"
    a = torch.load(long / "model.pt", weights_only=False)["state_dict"]
    b = torch.load(short / "model.pt", weights_only=False)["state_dict"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert read_log(long) == read_log(short)
    kept = torch.load(short / "model-rl16.pt", weights_only=False)["state_dict"]
    assert all(torch.equal(finished[k], kept[k]) for k in kept)
    assert not all(torch.equal(kept[k], b[k]) for k in kept)
    info = json.loads((short / "run_info.json").read_text())
    assert info["extensions"] == [{"rl_episodes_from": 16, "rl_episodes_to": 32}]
    assert "episodes = 32" in (short / "config.toml").read_text()
    # Only more episodes, only rl.episodes, and only a run that exists.
    with pytest.raises(ValueError, match="below the run's 32"):
        Trainer(policy, tiny(*sets, "rl.episodes=16"), short, extend=True)
    with pytest.raises(ValueError, match=r"rl\.lr"):
        Trainer(policy, tiny(*sets, "rl.episodes=48", "rl.lr=0.5"), short, extend=True)
    with pytest.raises(ValueError, match="nothing to extend"):
        Trainer(policy, tiny(*sets, "rl.episodes=32"), tmp_path / "none", extend=True)


@pytest.mark.parametrize("killed_in", ["record_run_info", "_write_config"])
def test_extend_killed_before_it_names_the_new_length_goes_on_alike(tmp_path, monkeypatch,
                                                                   killed_in):
    import json

    import prl_rs.train.trainer as trainer_mod

    sets = ["il.episodes=8", "il.epochs=1", "train.parallel_envs=8", "rl.updates_per_episode=1"]
    long, short = tmp_path / "long", tmp_path / "short"
    assert Trainer("prl", tiny(*sets, "rl.episodes=16"), long).run() == "done"
    assert Trainer("prl", tiny(*sets, "rl.episodes=8"), short).run() == "done"

    def killed(*args, **kwargs):
        raise KeyboardInterrupt

    with monkeypatch.context() as m:
        if killed_in == "record_run_info":
            m.setattr(trainer_mod, "record_run_info", killed)
        else:
            m.setattr(Trainer, "_write_config", killed)
        with pytest.raises(KeyboardInterrupt):
            Trainer("prl", tiny(*sets, "rl.episodes=16"), short, extend=True)
    assert Trainer("prl", tiny(*sets, "rl.episodes=16"), short, extend=True).run() == "done"
    a = torch.load(long / "model.pt", weights_only=False)["state_dict"]
    b = torch.load(short / "model.pt", weights_only=False)["state_dict"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert read_log(long) == read_log(short)
    assert (short / "model-rl8.pt").is_file()
    info = json.loads((short / "run_info.json").read_text())
    assert info["extensions"] == [{"rl_episodes_from": 8, "rl_episodes_to": 16}]


def test_extend_after_a_short_last_round_warns(tmp_path):
    sets = ["il.episodes=8", "il.epochs=1", "train.parallel_envs=8", "rl.updates_per_episode=1"]
    assert Trainer("prl", tiny(*sets, "rl.episodes=12"), tmp_path).run() == "done"
    with pytest.warns(UserWarning, match="last round was short"):
        Trainer("prl", tiny(*sets, "rl.episodes=16"), tmp_path, extend=True)


def test_quick_training_beats_untrained(tmp_path):
    # Easy scenario (1 human): short imitation and a little RL, judged on 100 held-out
    # (validation) seeds. With the lookahead even a random value network sometimes
    # walks to the goal (success 0 to 1 depending on the initialisation), so "untrained"
    # is the mean over six initialisations.
    sets = ["il.episodes=200", "il.epochs=20", "rl.episodes=32", "train.parallel_envs=16",
            "rl.updates_per_episode=4", "rl.epsilon_decay_episodes=32"]
    seeds = np.arange(100)
    untrained = []
    for init in range(6):
        t = Trainer("prl", tiny(*sets, f"train.seed={init}"), tmp_path / f"u{init}")
        untrained.append(evaluate_agent(t.agent, t.env_cfg, seeds, 0.9, 50, 1)["success_rate"])
    trainer = Trainer("prl", tiny(*sets), tmp_path / "run")
    assert trainer.run() == "done"
    trained = evaluate_agent(load_agent(tmp_path / "run"), trainer.env_cfg, seeds, 0.9, 50, 1)
    assert trained["success_rate"] >= 0.85, trained
    assert trained["success_rate"] >= np.mean(untrained) + 0.25, (untrained, trained)


def test_network_factory_matches_config_defaults():
    cfg = tiny()
    for policy in ("cadrl", "lstm_rl", "sarl", "prl"):
        make_network(policy, cfg[policy])


def test_full_observability_and_unicycle_train(tmp_path):
    cfg = tiny("env.num_humans=2", "env.observability=full", "env.kinematics=unicycle",
               "il.episodes=8", "il.epochs=1", "rl.episodes=4", "train.parallel_envs=4",
               "rl.updates_per_episode=1")
    assert Trainer("prl", cfg, tmp_path).run() == "done"
    agent = load_agent(tmp_path)
    assert agent.transform.human_dim == 5 and not agent.transform.holonomic


def test_run_info_records_each_environment_that_trained_the_run(tmp_path, monkeypatch):
    import json

    from prl_rs.train import identity

    first = identity.record_run_info(tmp_path, resumed=False)
    assert first["environments"] == [identity.environment()]
    assert first["environments"][0]["torch"] == torch.__version__
    # A resume on the same machine adds nothing; one under another torch is listed after it.
    assert identity.record_run_info(tmp_path, resumed=True) == first
    other = {**identity.environment(), "torch": "0.0.0"}
    monkeypatch.setattr(identity, "environment", lambda: other)
    again = identity.record_run_info(tmp_path, resumed=True)
    assert again["environments"] == [*first["environments"], other]
    assert json.loads((tmp_path / "run_info.json").read_text()) == again

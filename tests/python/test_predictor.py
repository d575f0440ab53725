"""The learned track predictor (rl.predictor = "learned"): what it reads, how well
it predicts, the lookahead with given positions, its config, and a training run
that uses it, resumes bit for bit and evaluates."""

import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest
import torch

from prl_rs import _crowdsim
from prl_rs.envs.config import resolve_config
from prl_rs.evaluate.cli import main as evaluate_main
from prl_rs.policies import load_agent
from prl_rs.policies.agent import ValueAgent
from prl_rs.policies.sarl import SARL
from prl_rs.predict import data, fit
from prl_rs.predict.__main__ import main as predict_main
from prl_rs.predict.model import TrackPredictor, build, constant_velocity_next
from prl_rs.train import faults
from prl_rs.train.config import build_config, read_toml
from prl_rs.train.trainer import Trainer
from runlogs import read_log

BASE = [
    "train.progress=false", "train.torch_threads=1", "train.sim_threads=1",
    "env.num_humans=2", "validation.every_episodes=0",
]
RUN = ["rl.predictor=learned", "il.episodes=16", "il.parallel_envs=8", "il.epochs=2",
       "il.checkpoint_every_epochs=1", "rl.episodes=24", "train.parallel_envs=8",
       "rl.updates_per_episode=2", "rl.target_update_episodes=8",
       "rl.epsilon_decay_episodes=24", "validation.every_episodes=16", "validation.episodes=4",
       "predictor.epochs=2", "predictor.heldout=0.25"]


def tiny(*sets):
    cfg, _ = build_config("quick", BASE + list(sets))
    return cfg


def random_predictor(seed=0, history=4):
    """A predictor whose correction is not zero (an untrained one is constant velocity)."""
    model = build({"history": history, "hidden_dims": [16, 16], "time_step": 0.25}, seed)
    with torch.no_grad():
        for p in model.parameters():
            p.copy_(torch.randn(p.shape, generator=torch.Generator().manual_seed(seed)) * 0.3)
    return model


def stepped_env(cfg, seeds, steps, actions=None):
    env = _crowdsim.BatchEnv(cfg, len(seeds), 1)
    env.reset(np.asarray(seeds, dtype=np.uint64))
    for t in range(steps):
        a = np.full(len(seeds), (7 * t) % 81) if actions is None else actions[t]
        env.step_discrete(np.asarray(a, dtype=np.uint32))
    return env


# ---- what it reads -----------------------------------------------------------------

def test_predictions_and_lookahead_values_carry_no_hidden_state():
    # Partial observability: after a few steps give every human another velocity, goal and
    # preferred speed (position, orientation, radius kept). The learned predictor's next
    # positions and the candidates' values must not move; the oracle's must (so the test
    # can fail).
    cfg = resolve_config({"num_humans": 4})
    env = _crowdsim.BatchEnv(cfg, 2, 1)
    env.reset(np.array([7, 8], dtype=np.uint64))
    agent = ValueAgent(SARL(), cfg, 0.9, "learned", track_predictor=random_predictor())
    agent.reset(2)
    for _ in range(5):  # humans under way, tracks of distinct frames
        env.step_discrete(agent.act(env).astype(np.uint32))
    rows = np.arange(2)
    before = (agent.predicted_positions(), agent.q_values(env, rows)[0])
    agent.predictor = "oracle"
    oracle_before = agent.q_values(env, rows)[0]
    rng = np.random.default_rng(0)
    for i in range(2):
        for h in range(4):
            env.oracle_set_human_hidden(i, h, tuple(rng.uniform(-2, 2, 2)),
                                        tuple(rng.uniform(-4, 4, 2)), float(rng.uniform(0.5, 2)))
    assert not torch.equal(oracle_before, agent.q_values(env, rows)[0])
    agent.predictor = "learned"
    after = (agent.predicted_positions(), agent.q_values(env, rows)[0])
    assert np.array_equal(before[0], after[0])
    assert torch.equal(before[1], after[1])


def test_full_observation_velocity_columns_are_not_read():
    # Under full observability the rows carry velocities: the predictor must ignore them.
    model = random_predictor(1)
    agent = ValueAgent(SARL(), {"observability": "full"}, 0.9, "learned", track_predictor=model)
    rng = np.random.default_rng(1)
    humans = rng.normal(size=(3, 5, 5))
    agent.reset(3)
    agent.observe(np.zeros((3, 9)), humans)
    first = agent.predicted_positions()
    humans[..., 2:4] = rng.normal(size=(3, 5, 2)) * 10
    agent.reset(3)
    agent.observe(np.zeros((3, 9)), humans)
    assert np.array_equal(first, agent.predicted_positions())


def test_samples_come_from_the_observed_rows():
    cfg = resolve_config({"num_humans": 3})
    env = _crowdsim.BatchEnv(cfg, 1, 1)
    env.reset(np.array([3], dtype=np.uint64))
    frames = [env.human_obs()[0]]
    for t in range(6):
        env.step_discrete(np.array([t], dtype=np.uint32))
        frames.append(env.human_obs()[0])
    s = data.episode_samples(np.stack(frames), history=3)
    assert len(s) == 6 * 3
    # Step 4, human 2: positions of steps 2, 3, 4 (oldest first), radius, position at 5.
    j = 4 * 3 + 2
    assert np.array_equal(s.track[j], np.stack([frames[t][2, :2] for t in (2, 3, 4)]))
    assert s.radius[j] == frames[4][2, 3] and np.array_equal(s.target[j], frames[5][2, :2])
    # Before the first frame the first frame repeats.
    assert np.array_equal(s.track[1], np.stack([frames[0][1, :2]] * 3))


# ---- how well it predicts ----------------------------------------------------------

def test_untrained_predictor_is_constant_velocity_bit_for_bit():
    model = TrackPredictor(history=3)
    track = np.random.default_rng(2).normal(size=(7, 4, 3, 2)) * 3
    assert np.array_equal(model.predict_next(track, np.full((7, 4), 0.3)),
                          constant_velocity_next(track))


def test_trained_predictor_beats_static_on_held_out_episodes():
    cfg = resolve_config({"num_humans": 3})
    train = data.rollout_samples(cfg, np.arange(2000, 2060), history=4)
    held = data.rollout_samples(cfg, np.arange(3000, 3020), history=4)
    settings = {"history": 4, "hidden_dims": [32, 32], "time_step": 0.25}
    model, losses = fit.fit(train, settings, epochs=4, lr=1e-3, batch_size=256, seed=0)
    assert losses[-1] < losses[0]
    errs = fit.errors(model, held)
    assert errs["samples"] == len(held) > 1000
    assert errs["learned"]["mean"] < 0.5 * errs["static"]["mean"], errs
    assert errs["learned"]["p95"] < errs["static"]["p95"], errs
    # The same seed gives the same predictor, bit for bit.
    again, _ = fit.fit(train, settings, epochs=4, lr=1e-3, batch_size=256, seed=0)
    a, b = model.state_dict(), again.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_cli_writes_the_predictor_and_its_error_table(tmp_path, capsys):
    out = tmp_path / "pred"
    assert predict_main(["--out", str(out), "--config", "quick", "--set", "env.num_humans=2",
                         "--episodes", "12", "--heldout-episodes", "4",
                         "--set", "predictor.epochs=1"]) == 0
    text = capsys.readouterr().out
    assert "| learned |" in text and "| constant_velocity |" in text and "| static |" in text
    errs = json.loads((out / "errors.json").read_text())
    assert errs["heldout_seeds"] == [1000, 1003] and errs["train_seeds"] == [2000, 2011]
    assert set(errs["heldout"]) >= {"learned", "constant_velocity", "static"}
    # The file serves as predictor.path for a training run.
    build_config("quick", ["rl.predictor=learned", f"predictor.path={out / 'predictor.pt'}"])
    assert predict_main(["--out", str(out), "--heldout-seed-start", "2000"]) == 2
    assert "overlap" in capsys.readouterr().err


# ---- the lookahead with given positions ------------------------------------------

@pytest.mark.parametrize("env_cfg", [{}, {"observability": "full", "kinematics": "unicycle"}])
def test_lookahead_given_constant_velocity_positions_equals_the_builtin(env_cfg):
    # An untrained predictor is constant velocity on the agent's track of observed rows:
    # the robot rows, rewards, done flags and predicted positions are the built-in
    # predictor's bit for bit, the orientation / velocity columns ((end - p) / dt against
    # (p - p_prev) / dt) to rounding.
    cfg = resolve_config({"num_humans": 4, **env_cfg})
    env = _crowdsim.BatchEnv(cfg, 3, 1)
    env.reset(np.array([11, 12, 13], dtype=np.uint64))
    agent = ValueAgent(SARL(), cfg, 0.9, "learned", track_predictor=TrackPredictor(history=2))
    agent.reset(3)
    for t in range(12):
        agent.observe(env.robot_obs(), env.human_obs())
        cv = env.lookahead("constant_velocity")
        given = env.lookahead(predicted=agent.predicted_positions())
        for key in ("next_robot", "reward", "done"):
            assert np.array_equal(cv[key], given[key]), (t, key)
        assert np.array_equal(cv["humans"][..., :2], given["humans"][..., :2]), t
        assert np.allclose(cv["humans"], given["humans"], rtol=0, atol=1e-9), t
        env.step_discrete(np.array([t, 40, 80], dtype=np.uint32))


def test_shuffled_rows_are_mapped_to_their_humans():
    # The same episodes with and without shuffled rows: constant velocity computed by
    # index in the plain env and given in the shuffled env's current row order is the
    # shuffled env's own constant-velocity lookahead.
    seeds = np.array([21, 22], dtype=np.uint64)
    plain = _crowdsim.BatchEnv(resolve_config({"num_humans": 5}), 2, 1)
    shuf = _crowdsim.BatchEnv(resolve_config({"num_humans": 5, "shuffle_humans": True}), 2, 1)
    plain.reset(seeds)
    shuf.reset(seeds)
    prev = plain.human_obs()[..., :2]
    for t in range(8):
        now = plain.human_obs()[..., :2]
        cv_by_index = now + (now - prev)
        rows = shuf.human_obs()[..., :2]
        # row j of the shuffled observation shows the human whose position it holds
        perm = np.array([[int(np.flatnonzero((now[k] == r).all(axis=1))[0]) for r in rows[k]]
                         for k in range(2)])
        assert (perm != np.arange(5)).any() or t == 0
        given = shuf.lookahead(predicted=np.take_along_axis(cv_by_index, perm[..., None], 1))
        builtin = shuf.lookahead("constant_velocity")
        for key in ("next_robot", "reward", "done"):
            assert np.array_equal(builtin[key], given[key]), (t, key)
        assert np.array_equal(builtin["humans"][..., :2], given["humans"][..., :2]), t
        prev = now
        for env in (plain, shuf):
            env.step_discrete(np.array([3 * t, 60], dtype=np.uint32))


@pytest.mark.parametrize(("value", "error", "message"), [
    (np.zeros((2, 3, 2)), ValueError, r"predicted must have shape \(2, 5, 2\)"),
    (np.full((2, 5, 2), np.nan), ValueError, r"predicted\[0, 0, 0\] = NaN is not finite"),
    ([[0.0, 0.0]], TypeError, "predicted must be a numpy array"),
    (np.zeros((2, 5, 2), dtype=np.int64), TypeError, "predicted must have dtype float64"),
])
def test_bad_predicted_positions_name_the_argument(value, error, message):
    env = stepped_env(resolve_config({"num_humans": 5}), [1, 2], 1)
    with pytest.raises(error, match=message):
        env.lookahead(predicted=value)


def test_predictor_and_predicted_together_are_refused():
    env = stepped_env(resolve_config({"num_humans": 5}), [1, 2], 1)
    with pytest.raises(ValueError, match="either predictor"):
        env.lookahead("static", None, np.zeros((2, 5, 2)))


# ---- config --------------------------------------------------------------------------

@pytest.mark.parametrize(("sets", "message"), [
    (["rl.predictor=learned", "predictor.history=1"], r"predictor\.history must be >= 2"),
    (["rl.predictor=learned", "predictor.hidden_dims=[]"], r"predictor\.hidden_dims"),
    (["rl.predictor=learned", "predictor.epochs=0"], r"predictor\.epochs must be > 0"),
    (["rl.predictor=learned", "predictor.heldout=1.0"], r"predictor\.heldout must be in"),
    (["rl.predictor=learned", "predictor.path=/no/such/predictor.pt"], r"predictor\.path"),
    (["rl.predictor=learned", "il.episodes=0"], r"il\.episodes must be >= 1"),
    (["predictor.epochs=3"], r"predictor\.epochs: the \[predictor\] table is used only with"),
    (["predictor.lr=oops"], r"predictor\.lr must be of type float"),
])
def test_bad_predictor_config_names_the_key(sets, message):
    with pytest.raises(ValueError, match=message):
        build_config("quick", sets)


def test_agent_without_a_track_predictor_is_a_clear_error():
    env = stepped_env(resolve_config({"num_humans": 2}), [1], 0)
    agent = ValueAgent(SARL(), {}, 0.9, "learned")
    agent.reset(1)
    with pytest.raises(ValueError, match="needs a track predictor"):
        agent.act(env)


# ---- training, resume, evaluation -------------------------------------------------

def test_config_toml_holds_the_predictor_table_only_when_learned(tmp_path):
    Trainer("sarl", tiny("il.episodes=0", "rl.episodes=0"), tmp_path / "cv")
    assert "predictor" not in read_toml(tmp_path / "cv" / "config.toml")
    Trainer("sarl", tiny(*RUN), tmp_path / "learned")
    assert read_toml(tmp_path / "learned" / "config.toml")["predictor"]["epochs"] == 2


def test_trains_with_the_learned_predictor_resumes_bit_for_bit_and_evaluates(tmp_path,
                                                                              monkeypatch):
    full, part = tmp_path / "full", tmp_path / "part"
    assert Trainer("sarl", tiny(*RUN), full).run() == "done"
    errs = json.loads((full / "predictor.json").read_text())
    assert errs["heldout"]["samples"] > 0 and "learned" in errs["heldout"]
    payload = torch.load(full / "model.pt", weights_only=False)
    assert payload["predictor"] == "learned" and "track_predictor" in payload

    # Interrupted in the first imitation epoch (after the checkpoint that holds the
    # predictor), then in the RL rounds; resumed each time.
    def stop_in_imitation(point):
        if point == "il_epoch":
            raise RuntimeError("stop")

    monkeypatch.setattr(faults, "reached", stop_in_imitation)
    with pytest.raises(RuntimeError, match="stop"):
        Trainer("sarl", tiny(*RUN), part).run()
    monkeypatch.undo()
    assert Trainer("sarl", tiny(*RUN, "train.stop_after_rounds=1"), part,
                   resume=True).run() == "stopped"
    assert Trainer("sarl", tiny(*RUN), part, resume=True).run() == "done"
    a = torch.load(full / "model.pt", weights_only=False)
    b = torch.load(part / "model.pt", weights_only=False)
    for sa, sb in ((a["state_dict"], b["state_dict"]),
                   (a["track_predictor"]["state_dict"], b["track_predictor"]["state_dict"])):
        assert sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)
    assert read_log(full) == read_log(part)

    agent = load_agent(full)
    assert agent.predictor == "learned" and agent.track_predictor.history == 4
    assert evaluate_main(["--run", str(full), "--cases", "3", "--out", str(tmp_path / "e")]) == 0
    result = json.loads((tmp_path / "e" / "metrics.json").read_text())
    assert result["predictor"] == "learned" and result["runs"][0]["metrics"]["num_cases"] == 3


def test_a_run_without_a_learned_predictor_cannot_plan_with_one(tmp_path):
    cfg = tiny("il.episodes=4", "il.parallel_envs=4", "il.epochs=1", "rl.episodes=0")
    assert Trainer("sarl", cfg, tmp_path).run() == "done"
    with pytest.raises(ValueError, match="holds no learned predictor"):
        load_agent(tmp_path, predictor="learned")


def test_belief_sweep_ablates_the_learned_predictor():
    from prl_rs.sweep.spec import load

    sweep = load("belief")
    learned = [t for t in sweep.trials if t.predictor == "learned"]
    assert {t.policy for t in learned} == {"belief"} and {t.seed for t in learned} == {0, 1, 2}
    # The learned row without and (added 2026-12-22, --amend) with timeouts replayed, and
    # (2026-12-23, --amend) with them replayed at belief history k = 1.
    assert {t.id for t in learned} == {
        f"belief-learned-partial{o}-seed{s}" for s in (0, 1, 2)
        for o in ("", "-rl.replay_timeouts=true", "-belief.history=1+rl.replay_timeouts=true")}
    # 50 trials: Belief-RL rows on 3 seeds, P-RL on seed 0 only (its 3 seeds are Table 1's);
    # the replay-rule row was added on 2026-12-18 (--amend), three seeds, and on 2026-12-19
    # the identity and history ablations moved onto it (the history rows had not started);
    # the learned and static predictors with the rule followed on 2026-12-22, the learned
    # predictor at k = 1 and the afterstate values with the rule on 2026-12-23.
    assert len(sweep.trials) == 50
    replayed = [t.id for t in sweep.trials
                if t.overrides.get("rl.replay_timeouts") is True and t.seed == 0]
    assert replayed == ["belief-constant_velocity-partial-rl.replay_timeouts=true-seed0",
                        "belief-learned-partial-rl.replay_timeouts=true-seed0",
                        "belief-static-partial-rl.replay_timeouts=true-seed0",
                        "belief-constant_velocity-partial-env.shuffle_humans=true"
                        "+rl.replay_timeouts=true-seed0",
                        *(f"belief-constant_velocity-partial-belief.history={k}"
                          "+rl.replay_timeouts=true-seed0" for k in (1, 2, 8)),
                        "belief-learned-partial-belief.history=1+rl.replay_timeouts=true-seed0",
                        "belief-static-partial-o549e4314-seed0"]
    assert not [t for t in sweep.trials
                if "belief.history" in t.overrides and "rl.replay_timeouts" not in t.overrides]
    assert {t.seed for t in sweep.trials if t.policy == "prl"} == {0}


def test_fitting_the_predictor_leaves_the_rest_of_the_run_unchanged(tmp_path):
    # The fit draws from its own streams: after imitation, the value network of a run with
    # the learned predictor is that of the same run with constant velocity, bit for bit.
    sets = [s for s in RUN if not s.startswith(("rl.predictor", "predictor."))]
    sets = [*sets, "rl.episodes=0"]
    Trainer("sarl", tiny(*sets), tmp_path / "cv").run()
    Trainer("sarl", tiny(*sets, "rl.predictor=learned"), tmp_path / "learned").run()
    a = torch.load(tmp_path / "cv" / "model.pt", weights_only=False)["state_dict"]
    b = torch.load(tmp_path / "learned" / "model.pt", weights_only=False)["state_dict"]
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_sigkill_before_and_after_the_fit_then_resume_gives_the_uninterrupted_run(tmp_path):
    # Real SIGKILLs of `python -m prl_rs.train` (tests/python/test_crash.py): during the
    # demonstrations (the fit is redone), in an imitation epoch and after an RL rollout
    # (the checkpoint's predictor is used).
    def train(out, kill_at=None):
        cmd = [sys.executable, "-m", "prl_rs.train", "--policy", "sarl", "--config", "quick",
               "--out", str(out), "--resume", "--no-progress"]
        for item in BASE + RUN:
            cmd += ["--set", item]
        env = {**os.environ, "OMP_NUM_THREADS": "1"}
        env.pop(faults.ENV_VAR, None)
        if kill_at:
            env[faults.ENV_VAR] = kill_at
        return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)

    ref, crashed = tmp_path / "ref", tmp_path / "crashed"
    assert train(ref).returncode == 0
    for point in ("demo_round:2", "il_epoch:1", "rl_rollout:2"):
        killed = train(crashed, point)
        assert killed.returncode == -signal.SIGKILL, (point, killed.stderr)
    resumed = train(crashed)
    assert resumed.returncode == 0, resumed.stderr
    a = torch.load(ref / "model.pt", weights_only=False)
    b = torch.load(crashed / "model.pt", weights_only=False)
    for sa, sb in ((a["state_dict"], b["state_dict"]),
                   (a["track_predictor"]["state_dict"], b["track_predictor"]["state_dict"])):
        assert sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)
    assert read_log(ref) == read_log(crashed)

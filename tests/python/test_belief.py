"""Belief-RL (a belief per human) and the env's shuffle_humans option."""

import json

import numpy as np
import pytest
import torch

from prl_rs import _crowdsim
from prl_rs.envs.config import resolve_config
from prl_rs.evaluate.cli import main as evaluate_main
from prl_rs.policies import load_agent
from prl_rs.policies.agent import ValueAgent
from prl_rs.policies.belief import BeliefRL, in_last_axes
from prl_rs.policies.networks import make_network
from prl_rs.policies.prl import PRL
from prl_rs.policies.state import PAIR_FEATURES, ROBOT_FEATURES, transform
from prl_rs.train.config import DEFAULTS, build_config, stored
from prl_rs.train.trainer import Trainer, make_env

torch.manual_seed(0)


def feats(batch=3, k=4, humans=5, seed=0):
    g = torch.Generator().manual_seed(seed)
    robot = torch.randn(batch * k, 9, generator=g)
    robot[:, 7], robot[:, 8] = 0.3, 1.0
    hum = torch.randn(batch * k, humans, 4, generator=g) * 2
    hum[..., -1] = 0.3
    return transform(robot, hum).reshape(batch, k, humans, PAIR_FEATURES)


def tiny(*sets):
    base = ["train.progress=false", "train.torch_threads=1", "train.sim_threads=1",
            "validation.every_episodes=0", "env.num_humans=2", "il.episodes=8", "il.epochs=1",
            "rl.episodes=8", "train.parallel_envs=4", "rl.updates_per_episode=1"]
    cfg, _ = build_config("quick", base + list(sets))
    return cfg


# ---- the network -------------------------------------------------------------------

@pytest.mark.parametrize("newest_frame", ["track", "beside"])
@pytest.mark.parametrize("cell", ["gru", "lstm"])
def test_shapes_and_gradients_reach_every_parameter(cell, newest_frame):
    model = BeliefRL(history=4, cell=cell, newest_frame=newest_frame)
    assert (model.combine is not None) == (newest_frame == "beside")
    v = model(feats(batch=6))
    assert v.shape == (6,) and model.last_weights.shape == (6, 5)
    v.sum().backward()
    for name, p in model.named_parameters():
        # the attention score's last bias shifts every score of the softmax alike: its
        # gradient is zero up to rounding
        shift_only = name == "attention.rest.2.bias"
        assert p.grad is not None and (shift_only or p.grad.abs().sum() > 0), name


@pytest.mark.parametrize("newest_frame", ["track", "beside"])
def test_value_is_invariant_to_one_order_of_the_humans_across_frames(newest_frame):
    model = BeliefRL(newest_frame=newest_frame)
    x = feats(batch=4, seed=1)
    perm = torch.tensor([3, 0, 4, 1, 2])
    assert torch.allclose(model(x), model(x[:, :, perm]), atol=1e-5)


@pytest.mark.parametrize("newest_frame", ["track", "beside"])
def test_value_reads_identity_where_prl_does_not(newest_frame):
    # Another order of the humans in each frame breaks every track: Belief-RL's value
    # changes, while P-RL, which pools each frame before its memory, cannot tell.
    # An untrained value head is nearly flat (values ~0.08, the change ~1e-5), so the
    # tolerance sits between that change and float32 round-off (~1e-8).
    torch.manual_seed(0)
    x = feats(batch=4, seed=2)
    orders = [torch.tensor(o) for o in ([0, 1, 2, 3, 4], [4, 2, 0, 1, 3], [1, 3, 4, 0, 2],
                                        [2, 0, 3, 4, 1])]
    shuffled = torch.stack([x[:, t, orders[t]] for t in range(4)], dim=1)
    belief, prl = BeliefRL(newest_frame=newest_frame), PRL(history=4)
    assert not torch.allclose(belief(x), belief(shuffled), rtol=0, atol=1e-7)
    assert torch.allclose(prl(x), prl(shuffled), rtol=0, atol=1e-7)


@pytest.mark.parametrize(("cell", "history", "newest_frame", "track_axes"), [
    ("gru", 4, "track", "frame"), ("lstm", 4, "track", "frame"), ("gru", 2, "track", "frame"),
    ("gru", 1, "track", "frame"), ("gru", 4, "beside", "frame"), ("lstm", 4, "beside", "frame"),
    ("gru", 2, "beside", "frame"), ("gru", 4, "beside", "last"), ("gru", 2, "beside", "last")])
def test_candidates_match_full_forward(cell, history, newest_frame, track_axes):
    model = BeliefRL(history=history, cell=cell, newest_frame=newest_frame,
                     track_axes=track_axes, time_step=0.25)
    n, a, h = 3, 7, 5
    hist = feats(batch=n, k=history - 1, seed=3)
    cand = feats(batch=n * a, k=1, seed=4).reshape(n, a, h, PAIR_FEATURES)
    fast = model.value_candidates(hist, cand)
    weights = model.last_weights
    seq = torch.cat([hist[:, None].expand(n, a, history - 1, h, PAIR_FEATURES),
                     cand[:, :, None]], dim=2)
    slow = model(seq.reshape(n * a, history, h, PAIR_FEATURES)).reshape(n, a)
    assert fast.shape == (n, a)
    assert torch.allclose(fast, slow, atol=1e-5)
    assert weights.shape == (n, a, h)
    assert torch.allclose(weights.reshape(n * a, h), model.last_weights, atol=1e-5)


@pytest.mark.parametrize("cell", ["gru", "lstm"])
def test_beside_the_memory_holds_observed_frames_only(cell):
    # "beside": the recurrent cell reads the k-1 frames before the newest, never the
    # newest (a lookahead's candidate frame), which enters after it.
    model = BeliefRL(history=4, cell=cell, newest_frame="beside")
    seen = []
    model.rnn.register_forward_hook(lambda mod, args, out: seen.append(args[0].shape[1]))
    x = feats(batch=3, seed=5)
    v = model(x)
    hist, cand = x[:, :-1], x[:, -1:]
    model.value_candidates(hist, cand)
    assert seen == [3, 3]
    # The newest frame still moves the value, through the combine MLP.
    moved = x.clone()
    moved[:, -1, :, ROBOT_FEATURES] += 0.5  # every human's x in the newest frame
    assert not torch.allclose(model(moved), v, rtol=0, atol=1e-7)
    assert torch.equal(model(x), v)


def test_wrong_history_is_a_clear_error():
    model = BeliefRL(history=4)
    with pytest.raises(ValueError, match=r"Belief-RL needs features \(batch, 4"):
        model(feats(k=3))
    with pytest.raises(ValueError, match="Belief-RL needs 3 history frames"):
        model.value_candidates(feats(k=2), feats(k=1).reshape(3, 1, 5, PAIR_FEATURES))


def test_a_network_built_for_five_humans_accepts_ten():
    # Trained (here: built) with 5 humans, run with 10 and with the mixed scenario.
    model = make_network("belief", DEFAULTS["belief"])
    assert model(feats(humans=5)).shape == (3,)
    assert model(feats(humans=10)).shape == (3,)
    cand = feats(batch=2 * 81, k=1, humans=10).reshape(2, 81, 10, PAIR_FEATURES)
    assert model.value_candidates(feats(batch=2, k=3, humans=10), cand).shape == (2, 81)
    for env_cfg in ({"num_humans": 10}, {"num_humans": 10, "scenario": "mixed"}):
        cfg = resolve_config(env_cfg)
        env = _crowdsim.BatchEnv(cfg, 2, 1)
        env.reset(np.array([1, 2], dtype=np.uint64))
        agent = ValueAgent(model, cfg, 0.9)
        agent.reset(2)
        for _ in range(5):
            env.step_discrete(agent.act(env).astype(np.uint32))
        assert agent.human_hist.shape == (2, 4, 10, 4)


@pytest.mark.parametrize(("item", "message"), [
    ("belief.cell=rnn", "belief.cell must be one of"),
    ("belief.history=0", "belief.history must be > 0"),
    ("belief.hidden=0", "belief.hidden must be > 0"),
    ("belief.hiden=8", "unknown config key 'belief.hiden'"),
    ("belief.newest_frame=middle", "belief.newest_frame must be one of"),
])
def test_bad_config_names_the_key(item, message):
    with pytest.raises(ValueError, match=message):
        build_config("quick", [item])


def test_beside_needs_a_frame_before_the_newest():
    with pytest.raises(ValueError, match=r"belief\.history must be >= 2 with belief\.newest_frame"):
        build_config("quick", ["belief.newest_frame=beside", "belief.history=1"])
    with pytest.raises(ValueError, match=r"belief\.history must be >= 2"):
        BeliefRL(history=1, newest_frame="beside")


def test_newest_frame_is_written_to_a_run_config_only_beside(tmp_path):
    # A "track" run's config.toml (and so its identity digest) reads as before the key.
    for sets, written in (((), False), (("belief.newest_frame=beside",), True)):
        cfg, _ = build_config("quick", list(sets))
        table = stored(cfg)["belief"]
        assert ("newest_frame" in table, "combine_dims" in table) == (written, written)


def test_bad_network_settings_name_the_key():
    with pytest.raises(ValueError, match=r"belief\.cell"):
        make_network("belief", {"cell": "rnn"})
    with pytest.raises(ValueError, match=r"belief\.decision_dims"):
        make_network("belief", {"decision_dims": [10, 2]})
    with pytest.raises(ValueError, match=r"\[belief\]"):
        make_network("belief", {"width": 3})


def test_network_factory_matches_config_defaults():
    model = make_network("belief", tiny()["belief"])
    assert isinstance(model, BeliefRL) and model.history == DEFAULTS["belief"]["history"]


# ---- tracks in their last frame's axes (belief.track_axes = "last") -------------------------

def env_frames(steps=6, seeds=(5, 6, 7), dtype=torch.float64):
    """Raw robot (N, steps, 9) and humans (N, steps, 5, 4) of random-action episodes."""
    cfg = resolve_config({"num_humans": 5})
    env = _crowdsim.BatchEnv(cfg, len(seeds), 1)
    env.reset(np.array(seeds, dtype=np.uint64))
    rng = np.random.default_rng(0)
    robot, humans = [], []
    for _ in range(steps):
        robot.append(np.asarray(env.robot_obs()).copy())
        humans.append(np.asarray(env.human_obs()).copy())
        env.step_discrete(rng.integers(0, env.num_actions, len(seeds)).astype(np.uint32))
    return (torch.tensor(np.stack(robot, 1), dtype=dtype),
            torch.tensor(np.stack(humans, 1), dtype=dtype))


def test_tracks_in_last_axes_are_the_humans_seen_from_the_last_robot():
    # From the features alone, each frame's humans as the transform shows them from the
    # last frame's robot (position, orientation, distance); the robot parts are kept.
    robot, humans = env_frames()
    own = transform(robot, humans)
    aligned = in_last_axes(own, 0.25)
    from_last = transform(robot[:, -1:].expand_as(robot), humans)
    assert torch.allclose(aligned[..., ROBOT_FEATURES:], from_last[..., ROBOT_FEATURES:],
                          rtol=0, atol=1e-9)
    assert torch.equal(aligned[..., :ROBOT_FEATURES], own[..., :ROBOT_FEATURES])
    assert torch.equal(aligned[:, -1], own[:, -1])
    # Without the turn the frames' own axes are far off (so the test can fail).
    assert (own[..., ROBOT_FEATURES:] - from_last[..., ROBOT_FEATURES:]).abs().max() > 0.1


def test_repeated_frames_do_not_turn():
    # An episode's start and --no-memory repeat a frame whose robot may be moving.
    robot, humans = env_frames()
    newest = transform(robot[:, -1:], humans[:, -1:]).expand(-1, 4, -1, -1)
    assert robot[:, -1, 2:4].abs().sum() > 0  # the robot is moving
    assert torch.allclose(in_last_axes(newest, 0.25), newest, rtol=0, atol=1e-12)
    # Frames that differ at all are turned by the robot's step (so the test can fail).
    nudged = newest.clone()
    nudged[:, :-1, :, 10] += 1e-9  # the humans' radius, which does not enter the turn
    assert not torch.allclose(in_last_axes(nudged, 0.25)[..., 6:8], newest[..., 6:8], atol=1e-3)


def test_last_axes_need_beside_and_a_time_step():
    with pytest.raises(ValueError, match=r"track_axes = 'last' needs belief\.newest_frame"):
        BeliefRL(track_axes="last", time_step=0.25)
    with pytest.raises(ValueError, match="time_step"):
        BeliefRL(newest_frame="beside", track_axes="last")
    with pytest.raises(ValueError, match=r"belief\.track_axes must be one of"):
        BeliefRL(track_axes="newest")
    with pytest.raises(ValueError, match=r"belief\.track_axes = 'last' needs"):
        build_config("quick", ["belief.track_axes=last"])
    with pytest.raises(ValueError, match=r"belief\.track_axes must be one of"):
        build_config("quick", ["belief.track_axes=world"])
    model = make_network("belief", {"newest_frame": "beside", "track_axes": "last"},
                         {"time_step": 0.1})
    assert model.align and model.time_step == 0.1
    on, _ = build_config("quick", ["belief.newest_frame=beside", "belief.track_axes=last"])
    off, _ = build_config("quick", ["belief.newest_frame=beside"])
    assert stored(on)["belief"]["track_axes"] == "last" and "track_axes" not in stored(off)["belief"]


def test_last_axes_keep_the_value_invariant_to_one_order_of_the_humans():
    model = BeliefRL(newest_frame="beside", track_axes="last", time_step=0.25)
    robot, humans = env_frames(steps=4)
    x = transform(robot, humans).float()
    perm = torch.tensor([3, 0, 4, 1, 2])
    assert torch.allclose(model(x), model(x[:, :, perm]), atol=1e-5)


def train_whole_and_resumed(tmp_path, *sets):
    """A tiny Belief-RL run trained in one go and one stopped after a round, then resumed:
    (the run dirs, their model.pt payloads), the weights checked equal bit for bit."""
    full, part = tmp_path / "full", tmp_path / "part"
    assert Trainer("belief", tiny(*sets), full).run() == "done"
    assert Trainer("belief", tiny(*sets, "train.stop_after_rounds=1"), part).run() == "stopped"
    assert Trainer("belief", tiny(*sets), part, resume=True).run() == "done"
    a = torch.load(full / "model.pt", weights_only=False)
    b = torch.load(part / "model.pt", weights_only=False)
    assert all(torch.equal(a["state_dict"][k], b["state_dict"][k]) for k in a["state_dict"])
    return full, part, a


def test_trains_in_last_axes_resumes_loads_and_measures_drift(tmp_path):
    from prl_rs.policies.drift import module_drift

    full, _, _ = train_whole_and_resumed(tmp_path, "belief.newest_frame=beside",
                                         "belief.track_axes=last")
    agent = load_agent(full)  # the time step comes from the run's env config
    assert agent.network.align and agent.network.time_step == agent.env_config["time_step"]
    assert {r["module"] for r in module_drift(full)} >= {"embed", "rnn", "combine"}
    assert evaluate_main(["--run", str(full), "--cases", "2", "--out", str(tmp_path / "e")]) == 0
    label = json.loads((tmp_path / "e" / "metrics.json").read_text())["label"]
    assert "tracks in last frame's axes" in label


# ---- what it observes ----------------------------------------------------------------

def test_lookahead_values_carry_no_hidden_state():
    # Partial observability: give every human another velocity, goal and preferred
    # speed after a few steps (position, orientation, radius kept). The values of
    # every candidate must not move with the predictors that use observations only;
    # with the oracle predictor (hidden state) they must.
    cfg = resolve_config({"num_humans": 5})
    env = _crowdsim.BatchEnv(cfg, 2, 1)
    env.reset(np.array([7, 8], dtype=np.uint64))
    agent = ValueAgent(BeliefRL(), cfg, 0.9)
    agent.reset(2)
    for _ in range(4):  # humans under way, history filled with distinct frames
        env.step_discrete(agent.act(env).astype(np.uint32))
    rows = np.arange(2)

    def values():
        out = {}
        for predictor in ("constant_velocity", "static", "oracle"):
            agent.predictor = predictor
            out[predictor] = agent.q_values(env, rows)[0]
        return out

    before = values()
    rng = np.random.default_rng(0)
    for i in range(2):
        for h in range(5):
            env.oracle_set_human_hidden(i, h, tuple(rng.uniform(-2, 2, 2)),
                                        tuple(rng.uniform(-4, 4, 2)), float(rng.uniform(0.5, 2)))
    after = values()
    assert torch.equal(before["constant_velocity"], after["constant_velocity"])
    assert torch.equal(before["static"], after["static"])
    assert not torch.equal(before["oracle"], after["oracle"])


# ---- shuffle_humans --------------------------------------------------------------------

def test_shuffle_humans_is_off_by_default_and_written_only_when_on():
    assert "shuffle_humans" not in resolve_config({})
    assert resolve_config({"shuffle_humans": True})["shuffle_humans"] is True
    with pytest.raises(TypeError, match="shuffle_humans"):  # wrong types: TypeError naming it
        resolve_config({"shuffle_humans": "yes"})


def test_shuffled_frames_hold_the_same_humans_in_other_rows():
    # What the agent stacks: the same humans each frame, in rows that change between
    # frames, so the tracks Belief-RL reads mix humans (the identity ablation).
    envs, agents = [], []
    for shuffle in (False, True):
        cfg = resolve_config({"num_humans": 5, "shuffle_humans": shuffle})
        env = _crowdsim.BatchEnv(cfg, 2, 1)
        env.reset(np.array([3, 4], dtype=np.uint64))
        agent = ValueAgent(BeliefRL(), cfg, 0.9)
        agent.reset(2)
        envs.append(env)
        agents.append(agent)
    for _ in range(6):
        actions = agents[0].act(envs[0]).astype(np.uint32)
        agents[1].observe(envs[1].robot_obs(), envs[1].human_obs())
        for env in envs:
            env.step_discrete(actions)
    plain, shuf = agents[0].human_hist, agents[1].human_hist  # (2, 4, 5, 4)
    assert torch.equal(agents[0].robot_hist, agents[1].robot_hist)

    def positions(frames):  # each frame's humans by x, whatever their rows
        return torch.sort(frames[..., 0], dim=-1).values

    assert torch.equal(positions(plain), positions(shuf))  # the same humans in every frame
    assert not torch.equal(plain, shuf)  # in other rows


# ---- training, loading, evaluation -------------------------------------------------------

def test_trains_loads_and_evaluates(tmp_path):
    run = tmp_path / "belief"
    assert Trainer("belief", tiny(), run).run() == "done"
    agent = load_agent(run)
    assert isinstance(agent.network, BeliefRL) and agent.policy == "belief"
    env = make_env(agent.env_config, 2, 1)
    env.reset([1, 2])
    agent.reset(2)
    assert agent.act(env, None).shape == (2,)
    assert agent.last_attention is None  # the frame weights are P-RL's
    # Trained with 2 humans; tested on 2 cases as trained, then with 10 in the mixed scenario.
    assert evaluate_main(["--run", str(run), "--cases", "2", "--out", str(tmp_path / "e")]) == 0
    data = json.loads((tmp_path / "e" / "metrics.json").read_text())
    assert data["method"] == "Belief-RL" and data["policy"] == "belief"
    assert data["runs"][0]["metrics"]["num_cases"] == 2
    assert evaluate_main(["--run", str(run), "--cases", "2", "--num-humans", "10",
                          "--scenario", "mixed", "--out", str(tmp_path / "h10")]) == 0
    data = json.loads((tmp_path / "h10" / "metrics.json").read_text())
    assert data["env_config"]["num_humans"] == 10 and data["env_config"]["scenario"] == "mixed"


def test_trains_beside_resumes_and_evaluates(tmp_path):
    run = tmp_path / "beside"
    cfg = tiny("belief.newest_frame=beside", "train.stop_after_rounds=1")
    assert Trainer("belief", cfg, run).run() == "stopped"
    cfg = tiny("belief.newest_frame=beside")
    assert Trainer("belief", cfg, run, resume=True).run() == "done"
    agent = load_agent(run)
    assert agent.network.beside and agent.network.combine is not None
    assert evaluate_main(["--run", str(run), "--cases", "2", "--num-humans", "5",
                          "--out", str(tmp_path / "e")]) == 0


def test_trains_with_shuffled_humans(tmp_path):
    cfg = tiny("env.shuffle_humans=true")
    assert Trainer("belief", cfg, tmp_path).run() == "done"
    assert load_agent(tmp_path).env_config["shuffle_humans"] is True


def test_ratio_sweep_runs_crowdnav_s_replay_ratio_on_the_goal_rows():
    from prl_rs.sweep.spec import load

    sweep = load("belief_ratio")
    # seven rows x 3 seeds, every trial at 100 gradient steps per RL episode
    assert len(sweep.trials) == 21
    assert all(t.policy == "belief" and t.overrides["rl.updates_per_episode"] == 100
               for t in sweep.trials)
    rows = {(t.predictor, tuple(sorted((k, v) for k, v in t.overrides.items()
                                       if k != "rl.updates_per_episode")))
            for t in sweep.trials}
    assert rows == {("learned", (("rl.replay_timeouts", True),)),
                    ("static", (("rl.value_states", "afterstate"),)),
                    ("constant_velocity", (("rl.replay_timeouts", True),)),
                    ("motion", (("belief.motion_loss", 1.0), ("belief.newest_frame", "beside"),
                                ("rl.replay_timeouts", True))),
                    # goal 1: the static lookahead, the motion head as an auxiliary loss only
                    ("static", (("belief.motion_loss", 1.0), ("belief.newest_frame", "beside"),
                                ("rl.replay_timeouts", True), ("rl.value_states", "afterstate"))),
                    ("static", (("belief.motion_loss", 1.0), ("belief.newest_frame", "beside"),
                                ("rl.value_states", "afterstate"))),
                    # goal 1: the afterstate row at CrowdNav's RL length
                    ("static", (("rl.episodes", 10000), ("rl.value_states", "afterstate")))}
    assert sorted(t.seed for t in sweep.trials) == [0] * 7 + [1] * 7 + [2] * 7


def test_beside_sweep_runs_belief_beside_on_every_row():
    from prl_rs.sweep.spec import load

    sweep = load("belief_beside")
    # 3 predictors x 3 seeds, identity ablation x 2 on seed 0, replay rule x 3 seeds
    # for constant velocity and x 3 for the learned predictor
    assert len(sweep.trials) == 17
    assert all(t.policy == "belief" and t.overrides["belief.newest_frame"] == "beside"
               for t in sweep.trials)
    assert {t.predictor for t in sweep.trials} == {"static", "constant_velocity", "learned"}
    shuffled = [t for t in sweep.trials if t.overrides.get("env.shuffle_humans")]
    assert len(shuffled) == 2 and {t.seed for t in shuffled} == {0}
    replay = [t for t in sweep.trials if t.overrides.get("rl.replay_timeouts")]
    assert sorted((t.predictor, t.seed) for t in replay) == [
        (p, s) for p in ("constant_velocity", "learned") for s in (0, 1, 2)]

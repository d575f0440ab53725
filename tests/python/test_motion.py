"""Belief-RL's motion head (belief.motion_loss): targets, network, loss, training."""

import csv
import json
import math

import numpy as np
import pytest
import torch

from prl_rs import _crowdsim
from prl_rs.envs.config import resolve_config
from prl_rs.policies import load_agent
from prl_rs.policies.agent import ValueAgent
from prl_rs.policies.belief import BeliefRL
from prl_rs.policies.state import transform
from prl_rs.train import rollout
from prl_rs.train.config import build_config, stored
from prl_rs.train.motion import observed_velocities
from prl_rs.train.parallel_grad import ParallelGrad
from prl_rs.train.trainer import Trainer, make_env
from test_belief import feats, tiny, train_whole_and_resumed  # Belief-RL's test helpers


def frame(robot_xy, goal_xy, humans_xy, theta=0.0, radius=0.3):
    """A raw frame: robot (9) then humans [px, py, theta, radius]."""
    robot = [*robot_xy, 0.0, 0.0, 0.0, *goal_xy, 0.3, 1.0]
    humans = [v for x, y in humans_xy for v in (x, y, theta, radius)]
    return torch.tensor([robot + humans])


# ---- the targets -------------------------------------------------------------------

def test_velocity_is_the_observed_step_in_the_robots_goal_axes():
    # Goal straight up (+y world): the robot frame's x is world +y, its y world -x.
    now = frame((0, 0), (0, 4), [(1, 0), (-2, 1)])
    nxt = frame((0, 0.1), (0, 4), [(1, 0.25), (-1.75, 1)])  # up 0.25 m, right 0.25 m
    v = observed_velocities(now, nxt, 4, 0.25)
    assert v.shape == (1, 2, 2)
    assert torch.allclose(v[0], torch.tensor([[1.0, 0.0], [0.0, -1.0]]), atol=1e-6)


def test_velocity_is_the_change_of_the_features_positions_when_the_robot_stands():
    # The state transform's (px', py') of a human moves by velocity * dt between the two
    # frames when the robot keeps its place and goal: the head learns in the features' axes.
    g = torch.Generator().manual_seed(3)
    m, h = 64, 5
    now = torch.randn(m, 9 + 4 * h, generator=g) * 3
    nxt = now.clone()
    nxt[:, 9:] += torch.randn(m, 4 * h, generator=g) * 0.3
    v = observed_velocities(now, nxt, 4, 0.25)
    robot = now[:, :9]
    pos = [transform(robot, f[:, 9:].reshape(m, h, 4))[..., 6:8] for f in (now, nxt)]
    assert torch.allclose((pos[1] - pos[0]) / 0.25, v, atol=1e-4)


def test_velocity_at_the_goal_is_finite_and_in_world_axes():
    now = frame((1, 1), (1, 1), [(0, 0)])
    nxt = frame((1, 1), (1, 1), [(0.5, -0.25)])
    assert torch.equal(observed_velocities(now, nxt, 4, 0.5)[0], torch.tensor([[1.0, -0.5]]))


def test_an_entrys_target_does_not_depend_on_its_batch():
    # The cache is rebuilt on resume in other batches than training's: bit for bit.
    g = torch.Generator().manual_seed(0)
    now, nxt = torch.randn(300, 29, generator=g) * 4, torch.randn(300, 29, generator=g) * 4
    full = observed_velocities(now, nxt, 4, 0.25)
    for a, b in ((0, 1), (5, 38), (100, 300)):
        assert torch.equal(observed_velocities(now[a:b], nxt[a:b], 4, 0.25), full[a:b])


def test_velocity_in_another_frames_axes():
    # The previous step, seen in the newest frame's axes (constant velocity's prediction).
    prev = frame((0, 0), (4, 0), [(1, 0)])  # goal along +x: world axes
    now = frame((0, 0), (0, 4), [(1, 0.25)])  # goal along +y
    own = observed_velocities(prev, now, 4, 0.25)
    turned = observed_velocities(prev, now, 4, 0.25, axes=now)
    assert torch.allclose(own[0], torch.tensor([[0.0, 1.0]]), atol=1e-6)
    assert torch.allclose(turned[0], torch.tensor([[1.0, 0.0]]), atol=1e-6)


def test_an_afterstates_target_is_the_same_step_in_the_axes_after_the_move():
    # An afterstate's newest slot is the robot after its move beside the crowd as last
    # observed: the head is asked for that crowd's coming step, in the moved robot's axes.
    from prl_rs.train.memory import ReplayMemory

    def target(newest, following, axes):
        return observed_velocities(newest, following, 4, 0.25, axes)

    frames = [frame((0, 0), (0, 4), [(1, 0)]), frame((0.25, 0), (0, 4), [(1, 0.25)]),
              frame((1.0, 0), (0, 4), [(1, 0.5)]), frame((1.5, 0), (0, 4), [(1, 0.75)])]
    args = (torch.cat(frames[:2])[None], frames[2], torch.zeros(1), torch.zeros(1))
    after = ReplayMemory(4, 2, 13, value_states="afterstate", motion=target)
    after.push(*args, after_frames=frames[3])
    observed = ReplayMemory(4, 2, 13, motion=target)
    observed.push(*args)
    idx = torch.tensor([0])
    assert torch.equal(after.motion_targets(idx), target(frames[1], frames[2], frames[2]))
    assert torch.equal(observed.motion_targets(idx), target(frames[1], frames[2], None))
    # The robot's move turned its goal axes: the two targets differ.
    assert not torch.allclose(after.motion_targets(idx), observed.motion_targets(idx), atol=0.1)
    with pytest.raises(ValueError, match="observed states and afterstates"):
        ReplayMemory(4, 2, 13, value_states="lookahead", motion=target)


def test_targets_refuse_frames_of_other_shapes():
    with pytest.raises(ValueError, match="frames"):
        observed_velocities(torch.zeros(2, 13), torch.zeros(3, 13), 4, 0.25)


# ---- the network -------------------------------------------------------------------

def test_the_default_network_has_no_motion_head():
    model = BeliefRL()
    assert model.motion is None and not any(n.startswith("motion") for n in model.state_dict())
    with pytest.raises(ValueError, match="no motion head"):
        model.value_and_motion(feats())


@pytest.mark.parametrize("newest_frame", ["track", "beside"])
def test_motion_head_shapes_value_and_gradients(newest_frame):
    torch.manual_seed(0)
    model = BeliefRL(newest_frame=newest_frame, motion_loss=1.0)
    x = feats(batch=6)
    value, motion = model.value_and_motion(x)
    assert value.shape == (6,) and motion.shape == (6, 5, 2)
    assert torch.equal(value, model(x))  # the head adds nothing to the value
    (value.sum() + motion.square().sum()).backward()
    for name, p in model.named_parameters():
        shift_only = name == "attention.rest.2.bias"  # shifts every softmax score alike
        assert p.grad is not None and (shift_only or p.grad.abs().sum() > 0), name


@pytest.mark.parametrize("newest_frame", ["track", "beside"])
def test_motion_follows_each_human_when_the_humans_are_reordered(newest_frame):
    model = BeliefRL(newest_frame=newest_frame, motion_loss=1.0)
    x = feats(batch=2)
    perm = torch.tensor([3, 0, 4, 1, 2])
    _, motion = model.value_and_motion(x)
    _, permuted = model.value_and_motion(x[:, :, perm])
    assert torch.allclose(permuted, motion[:, perm], atol=1e-6)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"motion_loss": -1.0}, r"belief\.motion_loss"),
    ({"motion_loss": float("nan")}, r"belief\.motion_loss"),
    ({"motion_loss": 1.0, "motion_dims": [10, 3]}, r"belief\.motion_dims"),
])
def test_network_refuses_bad_motion_settings(kwargs, message):
    with pytest.raises(ValueError, match=message):
        BeliefRL(**kwargs)


# ---- the config ----------------------------------------------------------------------

@pytest.mark.parametrize(("sets", "message"), [
    (["belief.motion_loss=-0.5"], r"belief\.motion_loss must be"),
    (["belief.motion_loss=nan"], r"belief\.motion_loss must be"),
    (["belief.motion_loss=1.0", "belief.motion_dims=[64, 3]"], r"belief\.motion_dims must"),
    (["belief.motion_loss=1.0", "belief.motion_dims=[]"], r"belief\.motion_dims must"),
    (["belief.motion_loss=1.0", "rl.predictor=static", "rl.value_states=lookahead"],
     r"belief\.motion_loss > 0 needs rl\.value_states = 'observed' or 'afterstate'"),
    (["belief.motion_loss=1.0", "env.shuffle_humans=true"],
     r"belief\.motion_loss > 0 needs the humans' rows kept"),
])
def test_config_refuses_bad_motion_settings(sets, message):
    with pytest.raises(ValueError, match=message):
        build_config("quick", sets)


def test_motion_settings_are_written_only_when_on():
    off, _ = build_config("quick")
    on, _ = build_config("quick", ["belief.motion_loss=0.5"])
    assert "motion_loss" not in stored(off)["belief"] and "motion_dims" not in stored(off)["belief"]
    assert stored(on)["belief"]["motion_loss"] == 0.5 and stored(on)["belief"]["motion_dims"]


# ---- the loss and the update paths --------------------------------------------------------

def test_parallel_slices_give_the_full_batch_loss_and_gradient():
    torch.manual_seed(1)
    x, target = feats(batch=10), torch.randn(10)
    motion = torch.randn(10, 5, 2)
    base = BeliefRL(newest_frame="beside", motion_loss=0.7).state_dict()
    grads, losses = [], []
    for workers in (1, 3):
        model = BeliefRL(newest_frame="beside", motion_loss=0.7)
        model.load_state_dict(base)
        opt = torch.optim.SGD(model.parameters(), lr=0.0)  # gradients only
        pg = ParallelGrad(model, workers)
        losses.append((pg.step(x, target, opt, motion, 0.7), pg.last_motion_loss))
        grads.append([p.grad.clone() for p in model.parameters()])
        pg.close()
    # The objective by hand: value MSE + weight * motion MSE.
    model.load_state_dict(base)
    value, predicted = model.value_and_motion(x)
    value_mse = (value - target).square().mean()
    motion_mse = (predicted - motion).square().mean()
    model.zero_grad()
    (value_mse + 0.7 * motion_mse).backward()
    for (loss, motion_loss) in losses:
        assert torch.allclose(loss, value_mse.detach(), rtol=1e-5)
        assert torch.allclose(motion_loss, motion_mse.detach(), rtol=1e-5)
    for one, three, p in zip(grads[0], grads[1], model.parameters(), strict=True):
        assert torch.allclose(one, p.grad, atol=1e-6) and torch.allclose(three, p.grad, atol=1e-6)


# Both update paths with the motion loss: test_learning_rules.py, test_fast_and_per_step_updates_agree.


def test_the_motion_loss_moves_the_belief_and_the_plain_loss_does_not_see_the_head(tmp_path):
    # The same step with weight 0.5 and with the plain TD loss: the encoder's gradient
    # differs (the motion error reaches it), the value loss reported is the same.
    base = Trainer("belief", tiny(), tmp_path / "plain")
    aux = Trainer("belief", tiny("belief.motion_loss=0.5"), tmp_path / "aux")
    aux.model.load_state_dict(base.model.state_dict(), strict=False)  # all but the head
    env = make_env(base.env_cfg, 4, 1)
    rng = np.random.default_rng(0)
    rnd = rollout.run_round(env, np.arange(3000, 3004),
                            lambda r, h: env.step_discrete(rng.integers(0, env.num_actions, 4)),
                            200)
    t = rollout.transitions(rnd, base.history, 0.9, 0.25)
    idx = torch.arange(len(t.rewards))
    for tr in (base, aux):
        tr.memory.push(t.states, t.next_frames, t.rewards, t.discounts)
        tr.phase = "rl"
        tr.optimizer = tr._optimizer("rl")
    before = base.model.embed[0].weight.clone()
    assert torch.allclose(base._gradient_step(idx), aux._gradient_step(idx), rtol=1e-5)
    moved = [(tr.model.embed[0].weight - before).abs().sum() for tr in (base, aux)]
    assert not torch.allclose(moved[0], moved[1])


# ---- the head as the lookahead's predictor (rl.predictor = "motion") ---------------------

def walking(head_bias=None, seed=0):
    """A Belief-RL agent with a motion head ("beside") after four steps of two envs; with
    ``head_bias`` the head says that velocity (robot-centric axes) for every human."""
    torch.manual_seed(seed)
    cfg = resolve_config({"num_humans": 5})
    env = _crowdsim.BatchEnv(cfg, 2, 1)
    env.reset(np.array([7, 8], dtype=np.uint64))
    model = BeliefRL(newest_frame="beside", motion_loss=0.1)
    if head_bias is not None:
        torch.nn.init.zeros_(model.motion[-1].weight)
        with torch.no_grad():
            model.motion[-1].bias.copy_(torch.tensor(head_bias))
    agent = ValueAgent(model, cfg, 0.9, predictor="motion")
    agent.reset(2)
    for _ in range(4):  # humans under way, distinct frames in the history
        env.step_discrete(agent.act(env).astype(np.uint32))
    agent.observe(np.asarray(env.robot_obs()), np.asarray(env.human_obs()))
    return env, agent


def test_motion_predictor_steps_each_human_by_the_head_in_world_axes():
    # The head says 1 m/s toward the goal and 0.5 m/s to its left (the robot frame's y).
    env, agent = walking(head_bias=[1.0, 0.5])
    robot, humans = np.asarray(env.robot_obs()), np.asarray(env.human_obs())
    to_goal = robot[:, 5:7] - robot[:, 0:2]
    x_axis = to_goal / np.linalg.norm(to_goal, axis=1, keepdims=True)
    y_axis = np.stack([-x_axis[:, 1], x_axis[:, 0]], axis=1)  # x turned a quarter left
    step = 0.25 * (1.0 * x_axis + 0.5 * y_axis)
    expected = humans[..., :2] + step[:, None]
    assert np.allclose(agent.motion_positions(np.arange(2)), expected, atol=1e-6)
    # Rows without a decision keep their humans where they were seen.
    only_first = agent.motion_positions(np.array([0]))
    assert np.allclose(only_first[0], expected[0], atol=1e-6)
    assert np.array_equal(only_first[1], humans[1, :, :2])


def test_the_lookahead_uses_the_heads_positions():
    env, agent = walking()
    rows = np.arange(2)
    _, look = agent.q_values(env, rows)
    given = env.lookahead(predicted=agent.motion_positions(rows))
    assert np.array_equal(np.asarray(look["humans"]), np.asarray(given["humans"]))
    assert not np.array_equal(np.asarray(look["humans"]),
                              np.asarray(env.lookahead("static")["humans"]))
    # A head that says "standing still" is the static predictor, bit for bit.
    env, still = walking(head_bias=[0.0, 0.0])
    motion_q = still.q_values(env, rows)[0]
    still.predictor = "static"
    assert torch.equal(motion_q, still.q_values(env, rows)[0])


def test_motion_predictor_values_carry_no_hidden_state():
    # As test_belief's test for the other predictors: other hidden velocities, goals and
    # preferred speeds, the same positions, orientations and radii -> the same values.
    env, agent = walking()
    rows = np.arange(2)
    before = agent.q_values(env, rows)[0]
    rng = np.random.default_rng(0)
    for i in range(2):
        for h in range(5):
            env.oracle_set_human_hidden(i, h, tuple(rng.uniform(-2, 2, 2)),
                                        tuple(rng.uniform(-4, 4, 2)), float(rng.uniform(0.5, 2)))
    assert torch.equal(before, agent.q_values(env, rows)[0])


def test_motion_predictor_needs_a_motion_head(tmp_path):
    cfg = resolve_config({"num_humans": 5})
    with pytest.raises(ValueError, match="needs a network with a motion head"):
        ValueAgent(BeliefRL(), cfg, 0.9, predictor="motion")
    with pytest.raises(ValueError, match=r"rl\.predictor = 'motion' .* belief\.motion_loss > 0"):
        build_config("quick", ["rl.predictor=motion"])
    with pytest.raises(ValueError, match="needs a network with a motion head"):
        Trainer("prl", tiny("rl.predictor=motion", "belief.motion_loss=0.1"), tmp_path)


def test_motion_error_scores_the_head_against_the_observed_step():
    from prl_rs.evaluate.motion_error import agent_entries, motion_errors

    _, agent = walking(head_bias=[0.0, 0.0])
    cfg = agent.env_config
    states, nxt = agent_entries(agent, cfg, [1000, 1001, 1002], 1)
    assert states.shape[1] == agent.history and len(states) == len(nxt) > 3
    errors = motion_errors(agent, states, nxt, 0.25)
    # A head that says "standing still" is the static prediction, bit for bit.
    assert errors["motion_head"] == errors["static"]
    # Constant velocity knows the humans walk: far below static's error, above zero.
    cv, static = errors["constant_velocity"], errors["static"]
    assert 0 < cv["mse"] < 0.5 * static["mse"] and cv["step_error_m"] < static["step_error_m"]
    # The per-frame features' difference: turning axes, worse than constant velocity.
    assert errors["feature_difference"]["mse"] > cv["mse"]
    # By hand, for static: the MSE of the observed velocities themselves.
    target = observed_velocities(states[:, -1], nxt, 4, 0.25)
    assert math.isclose(static["mse"], float(target.double().square().mean()), rel_tol=1e-9)
    with pytest.raises(ValueError, match="motion head"):
        motion_errors(ValueAgent(BeliefRL(), cfg, 0.9), states, nxt, 0.25)


def test_motion_error_asks_an_afterstate_head_on_afterstates_in_the_moved_axes():
    from prl_rs.evaluate.motion_error import afterstate_frames, agent_entries, motion_errors, rotate
    from prl_rs.train.memory import ReplayMemory

    _, agent = walking(head_bias=[0.0, 0.0])
    states, nxt = agent_entries(agent, agent.env_config, [1000, 1001], 1)
    # The frames it is asked on are the replay's afterstate view of the same entries.
    memory = ReplayMemory(len(states), agent.history, states.shape[-1], value_states="afterstate")
    memory.push(states, nxt, torch.zeros(len(states)), torch.zeros(len(states)),
                after_frames=nxt)
    assert torch.equal(memory.state_frames(torch.arange(len(states))),
                       afterstate_frames(states, nxt))
    observed = motion_errors(agent, states, nxt, 0.25)
    agent.afterstates = True
    after = motion_errors(agent, states, nxt, 0.25)
    assert after["motion_head"] == after["static"]
    target = observed_velocities(states[:, -1], nxt, 4, 0.25, axes=nxt)
    assert math.isclose(after["static"]["mse"], float(target.double().square().mean()),
                        rel_tol=1e-9)
    # A rotation keeps lengths: static's step error is the same in either axes, while the
    # constant-velocity and feature-difference errors move with the axes only slightly.
    assert math.isclose(after["static"]["step_error_m"], observed["static"]["step_error_m"],
                        rel_tol=1e-6)
    for name in ("constant_velocity", "feature_difference"):
        assert math.isclose(after[name]["step_error_m"], observed[name]["step_error_m"],
                            rel_tol=1e-5)
    axis = torch.tensor([[0.0, 1.0]])  # goal straight up: x' = world y
    v = torch.tensor([[[1.0, 2.0]]])
    assert torch.allclose(rotate(v, axis, axis), v)
    assert torch.allclose(rotate(v, torch.tensor([[1.0, 0.0]]), axis), torch.tensor([[[2.0, -1.0]]]))


def test_motion_error_cli_writes_the_three_predictions(tmp_path, capsys):
    from prl_rs.evaluate.cli import main as evaluate_main

    run = tmp_path / "run"
    assert Trainer("belief", tiny("belief.motion_loss=0.5", "belief.newest_frame=beside"),
                   run).run() == "done"
    out = tmp_path / "me"
    assert evaluate_main(["--run", str(run), "--motion-error", "--cases", "4", "--threads", "1",
                          "--out", str(out)]) == 0
    report = json.loads((out / "motion_error.json").read_text())[str(run)]
    assert report["cases"] == 4 and report["lookahead"] == "constant_velocity"
    assert report["states_scored"] == "observed"
    assert all(report[k]["mse"] >= 0 for k in ("motion_head", "constant_velocity", "static",
                                                 "feature_difference"))
    plain = tmp_path / "plain"
    assert Trainer("belief", tiny(), plain).run() == "done"
    assert evaluate_main(["--run", str(plain), "--motion-error", "--cases", "2"]) == 2
    assert evaluate_main(["--run", str(run), "--motion-error", "--no-memory"]) == 2
    err = " ".join(capsys.readouterr().out.split())
    assert "has no motion head" in err and "drop --no-memory" in err


# ---- training ------------------------------------------------------------------------------

def read_rows(path):
    with open(path / "log.csv", newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize(("predictor", "value_states"), [
    ("constant_velocity", "observed"), ("motion", "observed"), ("static", "afterstate")])
def test_trains_logs_the_motion_loss_and_resumes_bit_for_bit(tmp_path, predictor, value_states):
    sets = ["belief.motion_loss=0.5", "belief.newest_frame=beside", "il.episodes=16",
            "il.epochs=4", "rl.episodes=16", f"rl.predictor={predictor}",
            f"rl.value_states={value_states}"]
    full, part, a = train_whole_and_resumed(tmp_path, *sets)
    assert any(k.startswith("motion.") for k in a["state_dict"])
    assert a["network"]["motion_loss"] == 0.5
    rows = read_rows(full)
    timing = ("wall_time", "rollout_s", "learn_s")
    strip = [{k: v for k, v in r.items() if k not in timing} for r in rows]
    assert strip == [{k: v for k, v in r.items() if k not in timing} for r in read_rows(part)]
    fitted = [float(r["motion_loss"]) for r in rows if r["phase"] in ("il_train", "rl")]
    assert len(fitted) == 4 + 4 and all(math.isfinite(v) and v > 0 for v in fitted)
    # Imitation epochs fit the head to fixed data: its error falls.
    assert fitted[3] < fitted[0], fitted
    agent = load_agent(full)  # evaluates like any Belief-RL model
    assert agent.network.motion is not None and agent.predictor == predictor


def test_a_run_without_the_motion_loss_logs_no_motion_column(tmp_path):
    assert Trainer("belief", tiny(), tmp_path).run() == "done"
    assert "motion_loss" not in read_rows(tmp_path)[0]
    payload = torch.load(tmp_path / "model.pt", weights_only=False)
    assert "motion_loss" not in payload["network"]


def test_motion_fit_pilot_fits_both_axes_and_reports_constant_velocity(tmp_path):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "motion_fit.py"
    spec = importlib.util.spec_from_file_location("motion_fit", path)
    pilot = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(pilot)
    run = tmp_path / "run"
    assert Trainer("belief", tiny("belief.motion_loss=0.5", "belief.newest_frame=beside"),
                   run).run() == "done"
    report = pilot.main(["--run", str(run), "--episodes", "6", "--steps", "40",
                         "--out", str(tmp_path / "fit.json")])
    assert set(report["fits"]) == {"frame", "last"}
    assert 0 < report["constant_velocity_mse"] < report["static_mse"]
    for fit in report["fits"].values():
        first, last = fit["curve"][0][1], fit["curve"][-1][1]
        assert last < first  # 40 Adam steps already fit some of the motion
    assert json.loads((tmp_path / "fit.json").read_text())["entries"] == report["entries"]

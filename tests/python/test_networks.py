"""Unit tests of the state transform and the four value networks."""

import math

import pytest
import torch

from prl_rs.policies.networks import POLICIES, make_network
from prl_rs.policies.prl import PRL
from prl_rs.policies.state import PAIR_FEATURES, transform

torch.manual_seed(0)


def raw_state(batch=3, humans=5, observability="partial", seed=0):
    g = torch.Generator().manual_seed(seed)
    robot = torch.randn(batch, 9, generator=g)
    robot[:, 7] = 0.3
    robot[:, 8] = 1.0
    d = 4 if observability == "partial" else 5
    hum = torch.randn(batch, humans, d, generator=g) * 2
    hum[..., -1] = 0.3
    return robot, hum


def feats(batch=3, k=1, humans=5, seed=0):
    robot, hum = raw_state(batch * k, humans, seed=seed)
    return transform(robot, hum).reshape(batch, k, humans, PAIR_FEATURES)


def test_transform_matches_crowdnav_rotate():
    # Robot at (1, 1) heading to goal (1, 5): the goal direction is +y (90°).
    robot = torch.tensor([[1.0, 1.0, 0.5, 0.2, 0.0, 1.0, 5.0, 0.3, 1.0]])
    hum = torch.tensor([[[3.0, 1.0, 0.3, -0.4, 0.25]]])
    f = transform(robot, hum, "full", holonomic=True)[0, 0]
    expect = [4.0, 1.0, 0.0, 0.3, 0.2, -0.5, 0.0, -2.0, -0.4, -0.3, 0.25, 2.0, 0.55]
    assert torch.allclose(f, torch.tensor(expect), atol=1e-6)
    # Partial: orientation 0 (facing +x) is -90° in the robot frame.
    hp = torch.tensor([[[3.0, 1.0, 0.0, 0.25]]])
    fp = transform(robot, hp, "partial", holonomic=True)[0, 0]
    assert torch.allclose(fp[8:10], torch.tensor([0.0, -1.0]), atol=1e-6)
    # Unicycle keeps the robot heading relative to the goal direction.
    fu = transform(robot, hum, "full", holonomic=False)[0, 0]
    assert math.isclose(fu[2].item(), -math.pi / 2, abs_tol=1e-6)


def test_transform_rejects_wrong_columns():
    robot, hum = raw_state(observability="full")
    with pytest.raises(ValueError, match="partial observability needs 4"):
        transform(robot, hum, "partial")
    with pytest.raises(ValueError, match="observability"):
        transform(robot, hum, "none")


def test_partial_features_carry_no_velocity():
    # From the simulator's own observation: give every human another velocity, goal and
    # preferred speed (keeping position, orientation and radius). The partial
    # observation and its features must not move; the full ones must.
    import numpy as np

    from prl_rs import _crowdsim

    for observability, should_change in (("partial", False), ("full", True)):
        env = _crowdsim.BatchEnv({"observability": observability, "num_humans": 5}, 2, 1)
        env.reset(np.array([7, 8], dtype=np.uint64))
        for _ in range(3):  # humans under way, not at their initial rest
            env.step_discrete(np.zeros(2, dtype=np.uint32))
        before = (env.robot_obs().copy(), env.human_obs().copy())
        rng = np.random.default_rng(0)
        for i in range(2):
            for h in range(5):
                env.oracle_set_human_hidden(i, h, tuple(rng.uniform(-2, 2, 2)),
                                            tuple(rng.uniform(-4, 4, 2)), float(rng.uniform(0.5, 2)))
        after = (env.robot_obs(), env.human_obs())
        f = [transform(torch.as_tensor(r), torch.as_tensor(h), observability)
             for r, h in (before, after)]
        assert torch.equal(f[0], f[1]) != should_change, observability
        assert np.array_equal(before[1], after[1]) != should_change


def net(policy):
    return make_network(policy, {"history": 4} if policy == "prl" else {})


def shift_only(name: str, p: torch.Tensor) -> bool:
    """The last bias of an attention score: it adds the same to every score of a softmax,
    so its gradient is zero up to rounding."""
    return name.endswith("bias") and p.numel() == 1 and ("score" in name or "attention" in name)


@pytest.mark.parametrize("policy", POLICIES)
def test_output_shape_and_gradients(policy):
    model = net(policy)
    x = feats(batch=6, k=model.history)
    v = model(x)
    assert v.shape == (6,)
    v.sum().backward()
    for name, p in model.named_parameters():
        assert p.grad is not None and (shift_only(name, p) or p.grad.abs().sum() > 0), name


@pytest.mark.parametrize("policy", ["cadrl", "sarl", "prl"])
def test_permutation_invariance(policy):
    model = net(policy)
    x = feats(batch=4, k=model.history)
    perm = torch.tensor([3, 0, 4, 1, 2])
    assert torch.allclose(model(x), model(x[:, :, perm]), atol=1e-5)


def test_lstm_rl_reads_the_farthest_human_first():
    # The value is the MLP of [robot features, last LSTM state] over the pairs sorted by
    # distance, farthest first (the nearest is read last): rebuild it by hand.
    model = net("lstm_rl")
    x = feats(batch=4)
    dist = x[:, 0, :, 11]
    order = torch.argsort(dist, dim=1, descending=True)
    pairs = torch.stack([x[b, 0, order[b]] for b in range(4)])
    assert (pairs[:, :-1, 11] >= pairs[:, 1:, 11]).all()
    _, (h, _) = model.lstm(pairs)
    want = model.mlp(torch.cat([pairs[:, 0, :6], h[-1]], dim=-1)).squeeze(-1)
    assert torch.allclose(model(x), want, atol=1e-6)
    # Any other order gives another value: the order is what the network reads.
    _, (h_near, _) = model.lstm(pairs.flip(1))
    other = model.mlp(torch.cat([pairs[:, 0, :6], h_near[-1]], dim=-1)).squeeze(-1)
    assert not torch.allclose(other, want, atol=1e-4)
    # The input order of the humans does not matter.
    perm = torch.tensor([3, 0, 4, 1, 2])
    assert torch.allclose(model(x), model(x[:, :, perm]), atol=1e-6)


def test_prl_candidates_match_full_forward():
    model = PRL(history=4)
    hist = feats(batch=3, k=3, seed=1)
    cand = feats(batch=3 * 7, k=1, seed=2).reshape(3, 7, 5, PAIR_FEATURES)
    fast = model.value_candidates(hist, cand)
    weights = model.last_attention
    seq = torch.cat([hist[:, None].expand(3, 7, 3, 5, PAIR_FEATURES), cand[:, :, None]], 2)
    slow = model(seq.reshape(21, 4, 5, PAIR_FEATURES)).reshape(3, 7)
    assert torch.allclose(fast, slow, atol=1e-5)
    assert weights.shape == (3, 7, 4)
    assert torch.allclose(weights.sum(-1), torch.ones(3, 7), atol=1e-5)
    assert torch.allclose(weights.reshape(21, 4), model.last_attention, atol=1e-5)


@pytest.mark.parametrize("policy", ["cadrl", "lstm_rl", "sarl"])
def test_single_frame_candidates_match_forward(policy):
    model = net(policy)
    cand = feats(batch=10, seed=3).reshape(2, 5, 5, PAIR_FEATURES)
    fast = model.value_candidates(cand[:, :0], cand)
    slow = model(cand.reshape(10, 1, 5, PAIR_FEATURES)).reshape(2, 5)
    assert torch.allclose(fast, slow, atol=1e-6)


@pytest.mark.parametrize("decision_input", ["joint", "belief"])
def test_prl_decision_input(decision_input):
    model = PRL(history=4, decision_input=decision_input)
    width = model.decision[0].in_features
    assert width == 6 + (100 if decision_input == "joint" else 0) + 64
    hist = feats(batch=2, k=3, seed=5)
    cand = feats(batch=2 * 3, k=1, seed=6).reshape(2, 3, 5, PAIR_FEATURES)
    seq = torch.cat([hist[:, None].expand(2, 3, 3, 5, PAIR_FEATURES), cand[:, :, None]], 2)
    slow = model(seq.reshape(6, 4, 5, PAIR_FEATURES))
    assert torch.allclose(model.value_candidates(hist, cand), slow.reshape(2, 3), atol=1e-5)
    slow.sum().backward()
    for name, p in model.named_parameters():
        assert p.grad is not None and (shift_only(name, p) or p.grad.abs().sum() > 0), name
    # The newest frame reaches a "belief" value through the LSTM only.
    with torch.no_grad():
        model.lstm.weight_ih_l0.zero_()
    x = feats(batch=2, k=4, seed=7)
    y = x.clone()
    y[:, -1, :, 6:] += 1.0  # another crowd in the newest frame, the same robot
    assert torch.allclose(model(x), model(y)) == (decision_input == "belief")


def test_prl_history_one():
    model = PRL(history=1, pooling="mean")
    cand = feats(batch=6, seed=4).reshape(2, 3, 5, PAIR_FEATURES)
    fast = model.value_candidates(cand[:, :0, :, :], cand)
    slow = model(cand.reshape(6, 1, 5, PAIR_FEATURES)).reshape(2, 3)
    assert torch.allclose(fast, slow, atol=1e-6)


def test_bad_network_settings():
    with pytest.raises(ValueError, match="policy must be one of"):
        make_network("dqn")
    with pytest.raises(ValueError, match="pooling"):
        make_network("prl", {"pooling": "max"})
    with pytest.raises(ValueError, match=r"prl\.decision_input must be one of"):
        make_network("prl", {"decision_input": "eps"})
    with pytest.raises(ValueError, match=r"\[sarl\]"):
        make_network("sarl", {"width": 3})


def test_mean_context_score_is_the_mlp_on_the_concatenation():
    from prl_rs.policies.common import MeanContextScore, mlp

    score = MeanContextScore(6, [8, 1])
    full = mlp(12, [8, 1])
    with torch.no_grad():
        full[0].weight.copy_(torch.cat([score.first.weight, score.first_mean.weight], dim=1))
        full[0].bias.copy_(score.first.bias)
        full[2].weight.copy_(score.rest[0].weight)
        full[2].bias.copy_(score.rest[0].bias)
    x = torch.randn(3, 5, 6)
    cat = torch.cat([x, x.mean(dim=1, keepdim=True).expand_as(x)], dim=-1)
    assert torch.allclose(score(x), full(cat).squeeze(-1), atol=1e-6)


def test_prl_decision_input_reaches_the_run_and_its_label(tmp_path):
    import tomllib

    from prl_rs.evaluate import identity as ident
    from prl_rs.policies import load_agent
    from prl_rs.train.config import build_config, stored
    from prl_rs.train.trainer import Trainer

    base = ["train.progress=false", "train.torch_threads=1", "train.sim_threads=1",
            "validation.every_episodes=0", "env.num_humans=2", "il.episodes=4", "il.epochs=1",
            "rl.episodes=4", "train.parallel_envs=4", "rl.updates_per_episode=1"]
    cfg, _ = build_config("quick", base)
    assert "decision_input" not in stored(cfg)["prl"]  # the default: configs read as before
    with pytest.raises(ValueError, match=r"prl\.decision_input must be one of"):
        build_config("quick", ["prl.decision_input=eps"])
    cfg, _ = build_config("quick", [*base, "prl.decision_input=belief"])
    assert stored(cfg)["prl"]["decision_input"] == "belief"
    assert Trainer("prl", cfg, tmp_path).run() == "done"
    assert load_agent(tmp_path).network.joint is False
    with open(tmp_path / "config.toml", "rb") as f:
        run_cfg = tomllib.load(f)
    assert ident.label(ident.run_identity(tmp_path, run_cfg, "prl")) == (
        "P-RL (const. vel., value head on belief)")

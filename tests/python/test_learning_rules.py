"""The learning rules the results rest on: which episodes reach the replay memory,
the TD target, the target network's period, greedy and epsilon-greedy actions,
the agreement of the states the agent scores with the states it learns from,
the seed ranges, and the fast update path against the per-step one."""

import math

import numpy as np
import pytest
import torch

from prl_rs.train import rollout
from prl_rs.train.config import build_config
from prl_rs.train.motion import observed_velocities
from prl_rs.train.trainer import Trainer, make_env

BASE = [
    "train.progress=false", "train.torch_threads=1", "train.sim_threads=1",
    "env.num_humans=2", "validation.every_episodes=0",
]


def tiny(*sets):
    cfg, _ = build_config("quick", BASE + list(sets))
    return cfg


class Constant(torch.nn.Module):
    """A stand-in target network with a known value."""

    def __init__(self, value):
        super().__init__()
        self.value = value

    def forward(self, features):
        return torch.full((features.shape[0],), self.value)


def capture_rounds(monkeypatch):
    rounds = []
    real = rollout.run_round

    def spy(*args, **kwargs):
        rnd = real(*args, **kwargs)
        rounds.append(rnd)
        return rnd

    monkeypatch.setattr(rollout, "run_round", spy)
    return rounds


# ---- which episodes are stored ---------------------------------------------------

@pytest.mark.parametrize("replay_timeouts", [False, True])
def test_rl_replay_stores_timeouts_only_when_asked(tmp_path, monkeypatch, replay_timeouts):
    cfg = tiny("il.episodes=0", "rl.episodes=4", "train.parallel_envs=4",
               "rl.updates_per_episode=0", f"rl.replay_timeouts={str(replay_timeouts).lower()}")
    tr = Trainer("sarl", cfg, tmp_path)
    f = tr.memory.states.shape[-1]
    events = np.array([rollout.SUCCESS, rollout.TIMEOUT, rollout.COLLISION, rollout.TIMEOUT])
    lengths = np.array([3, 5, 2, 5])
    frames = torch.rand(6, 4, f)
    frames[..., 8] = 1.0
    rewards = np.zeros((5, 4))
    rewards[2, 0], rewards[1, 2] = 1.0, -0.25

    def fake_round(env, seeds, step, max_steps):  # one round with known endings
        return rollout.Round(seeds=np.asarray(seeds), frames=frames, rewards=rewards,
                             lengths=lengths, events=events, v_pref=np.ones(4))

    monkeypatch.setattr(rollout, "run_round", fake_round)
    assert tr.run() == "done"
    kept = lengths.sum() if replay_timeouts else lengths[events != rollout.TIMEOUT].sum()
    assert len(tr.memory) == kept
    # The stored rewards are those of the kept episodes, in env order.
    stored = tr.memory.rewards[: len(tr.memory)].tolist()
    assert stored.count(1.0) == 1 and stored.count(-0.25) == 1


def test_imitation_keeps_only_success_and_collision(tmp_path, monkeypatch):
    cfg = tiny("env.time_limit=4.0", "il.episodes=24", "il.parallel_envs=24", "il.epochs=0",
               "rl.episodes=0")
    rounds = capture_rounds(monkeypatch)
    tr = Trainer("sarl", cfg, tmp_path)
    tr.run()
    (rnd,) = rounds
    ended = np.isin(rnd.events, (rollout.SUCCESS, rollout.COLLISION))
    assert (~ended).any()
    assert len(tr.memory) == rnd.lengths[ended].sum()


def test_bootstrap_on_timeout_needs_timeouts_in_the_replay():
    with pytest.raises(ValueError, match=r"rl\.replay_timeouts"):
        tiny("train.bootstrap_on_timeout=true")
    tiny("train.bootstrap_on_timeout=true", "rl.replay_timeouts=true")


# ---- the TD target -----------------------------------------------------------------

def test_discount_is_gamma_to_the_dt_times_v_pref():
    frames = torch.zeros(3, 2, 10)
    rnd = rollout.Round(seeds=np.array([0, 1]), frames=frames,
                        rewards=np.array([[0.0, 0.0], [1.0, -0.25]]),
                        lengths=np.array([2, 2]),
                        events=np.array([rollout.SUCCESS, rollout.COLLISION]),
                        v_pref=np.array([1.0, 0.5]))
    tr = rollout.transitions(rnd, history=1, gamma=0.9, time_step=0.25)
    assert np.allclose(tr.discounts.numpy(), [0.9 ** 0.25, 0.0, 0.9 ** 0.125, 0.0])
    assert np.allclose(tr.values.numpy(), [0.9 ** 0.25, 1.0, -0.25 * 0.9 ** 0.125, -0.25])


@pytest.mark.parametrize("fast", [True, False])
def test_td_target_is_reward_plus_discounted_target_value(tmp_path, fast):
    tr = Trainer("sarl", tiny(f"train.fast_updates={str(fast).lower()}"), tmp_path)
    f = tr.memory.states.shape[-1]
    states = torch.rand(4, tr.history, f)
    states[..., 7:9] = torch.tensor([0.3, 1.0])  # radius, v_pref
    tr.memory.push(states[:3], states[:3, -1], torch.tensor([0.5, -0.25, 1.0]),
                   torch.tensor([0.8, 0.8, 0.0]))  # the last one terminal
    tr.memory.push(states[3:], states[3:, -1], torch.tensor([0.0]), torch.tensor([0.8]),
                   torch.tensor([7.0]))  # an imitation entry: its fixed target
    tr.target = Constant(2.0)
    idx = torch.tensor([0, 1, 2, 3, 0])
    want = torch.tensor([0.5 + 0.8 * 2.0, -0.25 + 0.8 * 2.0, 1.0, 7.0, 0.5 + 0.8 * 2.0])
    got = tr._round_targets(idx[None])[0] if fast else tr._targets(idx)
    assert torch.allclose(got, want)


def test_target_network_follows_its_period(tmp_path):
    cfg = tiny("il.episodes=8", "il.epochs=1", "rl.episodes=16", "train.parallel_envs=4",
               "rl.updates_per_episode=2", "rl.target_update_episodes=8")
    synced = []

    def same(trainer):
        a, b = trainer.model.state_dict(), trainer.target.state_dict()
        synced.append(all(torch.equal(a[k], b[k]) for k in a))

    Trainer("sarl", cfg, tmp_path, callback=same).run()
    # Updated after the rounds that reach episodes 8 and 16 only.
    assert synced == [False, True, False, True]


# ---- actions ---------------------------------------------------------------------

def test_greedy_action_is_the_argmax_and_epsilon_explores(tmp_path):
    tr = Trainer("prl", tiny(), tmp_path)
    env = make_env(tr.env_cfg, 64, 1)
    env.reset(np.arange(100, 164, dtype=np.uint64))
    agent = tr.agent
    agent.reset(64)
    greedy = agent.act(env, None)
    agent.reset(64)
    agent.observe(env.robot_obs(), env.human_obs())
    q, _ = agent.q_values(env, np.arange(64))
    assert np.array_equal(greedy, torch.argmax(q, dim=1).numpy())
    # epsilon 0 with a generator is greedy; epsilon 1 is the generator's uniform draw.
    agent.reset(64)
    assert np.array_equal(agent.act(env, None, epsilon=0.0, rng=np.random.default_rng(1)),
                          greedy)
    agent.reset(64)
    explored = agent.act(env, None, epsilon=1.0, rng=np.random.default_rng(1))
    rng = np.random.default_rng(1)
    rng.random(64)
    assert np.array_equal(explored, rng.integers(0, env.num_actions, size=64))
    assert (explored != greedy).mean() > 0.5
    # Per-env epsilon: only the envs with epsilon 1 explore.
    agent.reset(64)
    eps = np.where(np.arange(64) % 2 == 0, 1.0, 0.0)
    mixed = agent.act(env, None, epsilon=eps, rng=np.random.default_rng(1))
    assert np.array_equal(mixed[1::2], greedy[1::2])
    assert np.array_equal(mixed[::2], explored[::2])


def chosen_candidate_states(tr, monkeypatch):
    """Spy on the agent: per env, the features of the state it scored for each move it
    made (its k - 1 newest frames + the chosen candidate's frame)."""
    scored = {0: [], 1: []}
    net = tr.model
    real = net.value_candidates
    calls = []

    def spy(hist, cand):
        calls.append((hist.clone(), cand.clone()))
        return real(hist, cand)

    monkeypatch.setattr(net, "value_candidates", spy)
    real_act = tr.agent.act

    def act(env, obs=None, **kw):
        active = np.flatnonzero(np.asarray(env.active()))
        actions = real_act(env, obs, **kw)
        hist, cand = calls[-1]
        for row, i in enumerate(active):
            scored[int(i)].append(torch.cat([hist[row], cand[row, actions[i]][None]]))
        return actions

    monkeypatch.setattr(tr.agent, "act", act)
    return scored


def scored_and_stored(tr, monkeypatch, fast=True):
    """Run the trainer's one round; the states the agent scored for its moves (episodes
    in replay order), the replay's (state, next state) features, and where env 0's
    episode ends in them."""
    scored = chosen_candidate_states(tr, monkeypatch)
    rounds = capture_rounds(monkeypatch)
    tr.run()
    (rnd,) = rounds
    every = torch.arange(len(tr.memory))
    if fast:
        state, nxt = tr.memory.state_features(every), tr.memory.next_state_features(every)
    else:
        state = tr.features(tr.memory.state_frames(every))
        nxt = tr.features(tr.memory.next_state_frames(every))
    expected = torch.stack(scored[0][: rnd.lengths[0]] + scored[1][: rnd.lengths[1]])
    return expected, state, nxt, int(rnd.lengths[0])


def follows(nxt, state, first_len):
    """The next state of every entry is the state of the entry after it (same episode)."""
    same_episode = torch.ones(len(nxt) - 1, dtype=torch.bool)
    same_episode[first_len - 1] = False
    return torch.allclose(nxt[:-1][same_episode], state[1:][same_episode], atol=1e-6)


AGREEMENT_RUN = ("il.episodes=0", "rl.episodes=2", "train.parallel_envs=2",
                 "rl.updates_per_episode=0", "rl.epsilon_start=0.0", "rl.epsilon_end=0.0",
                 "env.time_limit=6.0", "rl.replay_timeouts=true")


@pytest.mark.parametrize(("policy", "sets"), [
    # The oracle candidate of the chosen action is the true next frame.
    ("prl", ["rl.predictor=oracle"]),
    # The static candidate holds the humans as last observed: the replay's next states are
    # that kind of state only with rl.value_states = "lookahead".
    ("prl", ["rl.predictor=static", "rl.value_states=lookahead"]),
    ("belief", ["rl.predictor=static", "rl.value_states=lookahead"]),
])
@pytest.mark.parametrize("fast", [True, False])
def test_agent_scores_the_states_it_learns_from(tmp_path, monkeypatch, policy, sets, fast):
    cfg = tiny(*AGREEMENT_RUN, *sets, f"train.fast_updates={str(fast).lower()}")
    expected, state, nxt, first_len = scored_and_stored(Trainer(policy, cfg, tmp_path),
                                                        monkeypatch, fast)
    assert nxt.shape == expected.shape
    assert torch.allclose(nxt, expected, atol=1e-5)
    assert follows(nxt, state, first_len)


def test_static_candidates_are_not_the_observed_next_states(tmp_path, monkeypatch):
    # The control: CrowdNav's rule (the default) learns on observed next states, which
    # the static candidates are not, so the agreement test above can fail.
    tr = Trainer("prl", tiny(*AGREEMENT_RUN, "rl.predictor=static"), tmp_path)
    expected, _, nxt, _ = scored_and_stored(tr, monkeypatch)
    assert not torch.allclose(nxt, expected, atol=1e-3)


@pytest.mark.parametrize("policy", ["prl", "belief", "sarl"])
@pytest.mark.parametrize("fast", [True, False])
def test_afterstates_are_the_candidates_the_agent_scored(tmp_path, monkeypatch, policy, fast):
    # rl.value_states = "afterstate": an entry's state is the candidate the agent scored
    # for its move (robot after it, humans as observed before it), its next state the one
    # scored for the following move; SARL (k = 1) too.
    cfg = tiny(*AGREEMENT_RUN, "rl.predictor=static", "rl.value_states=afterstate",
               f"train.fast_updates={str(fast).lower()}")
    tr = Trainer(policy, cfg, tmp_path)
    expected, state, nxt, first_len = scored_and_stored(tr, monkeypatch, fast)
    assert state.shape == expected.shape
    assert torch.allclose(state, expected, atol=1e-5)
    assert follows(nxt, state, first_len)
    # The TD target of an entry: its move's reward + the discounted value of the next move's
    # afterstate (0 at the end); imitation targets are the returns from the move on.
    tr.target = Constant(2.0)
    every = torch.arange(len(tr.memory))
    want = tr.memory.rewards[every] + tr.memory.discounts[every] * 2.0
    got = tr._round_targets(every[None])[0] if fast else tr._targets(every)
    assert torch.allclose(got, want)


def test_afterstate_agent_scores_candidates_without_adding_the_reward(tmp_path, monkeypatch):
    tr = Trainer("prl", tiny("rl.predictor=static", "rl.value_states=afterstate"), tmp_path)
    env = make_env(tr.env_cfg, 4, 1)
    env.reset(np.arange(3000, 3004))
    tr.agent.reset(4)
    tr.agent.observe(env.robot_obs(), env.human_obs())
    monkeypatch.setattr(tr.model, "value_candidates",
                        lambda hist, cand: torch.full(cand.shape[:2], 0.5))
    q, look = tr.agent.q_values(env, np.arange(4))
    done = torch.as_tensor(look["done"])
    reward = torch.as_tensor(look["reward"], dtype=torch.float32)
    assert torch.equal(q, torch.where(done, reward, torch.full_like(q, 0.5)))
    # The default adds the lookahead's reward to the discounted value.
    tr.agent.afterstates = False
    q_default, _ = tr.agent.q_values(env, np.arange(4))
    assert not torch.equal(q_default, q)


def test_model_file_carries_value_states(tmp_path):
    from prl_rs.policies import load_agent

    short = ["il.episodes=4", "il.epochs=1", "rl.episodes=2", "train.parallel_envs=2"]
    Trainer("sarl", tiny(*short, "rl.predictor=static", "rl.value_states=afterstate"),
            tmp_path / "after").run()
    Trainer("sarl", tiny(*short), tmp_path / "default").run()
    assert load_agent(tmp_path / "after").afterstates
    assert not load_agent(tmp_path / "default").afterstates
    payload = torch.load(tmp_path / "default" / "model.pt", weights_only=False)
    assert "value_states" not in payload  # model files of CrowdNav's rule read as before


@pytest.mark.parametrize(("policy", "sets", "message"), [
    ("prl", ["rl.value_states=lookahead"], r"rl\.value_states = 'lookahead' needs rl\.predictor"),
    ("prl", ["rl.value_states=afterstate"], r"rl\.value_states = 'afterstate' needs rl\.predictor"),
    ("prl", ["rl.value_states=next"], r"rl\.value_states must be one of"),
    ("sarl", ["rl.predictor=static", "rl.value_states=lookahead"], "history of at least 2"),
    ("prl", ["rl.predictor=static", "rl.value_states=afterstate", "rl.replay_timeouts=true",
             "train.bootstrap_on_timeout=true"], "cannot bootstrap timeouts"),
])
def test_value_states_are_checked(tmp_path, policy, sets, message):
    with pytest.raises(ValueError, match=message):
        Trainer(policy, tiny(*sets), tmp_path)


def test_value_states_is_stored_only_when_set(tmp_path):
    Trainer("prl", tiny("rl.predictor=static"), tmp_path / "observed")
    Trainer("prl", tiny("rl.predictor=static", "rl.value_states=lookahead"), tmp_path / "la")
    assert "value_states" not in (tmp_path / "observed" / "config.toml").read_text()
    assert 'value_states = "lookahead"' in (tmp_path / "la" / "config.toml").read_text()


# ---- seeds -----------------------------------------------------------------------

@pytest.mark.parametrize(("sets", "message"), [
    (["train.train_seed_start=900"], r"train\.train_seed_start \+ il\.episodes covers"),
    (["train.train_seed_start=800", "il.episodes=100"],
     r"train\.train_seed_start \+ il\.episodes \+ rl\.episodes covers"),
    (["validation.every_episodes=64", "validation.seed_start=1450"],
     r"validation\.seed_start \+ validation\.episodes covers"),
    (["validation.every_episodes=64", "validation.seed_start=2300"],
     "overlap the training seeds"),
])
def test_seed_ranges_never_touch_the_test_cases(sets, message):
    with pytest.raises(ValueError, match=message):
        tiny(*sets)


def test_shipped_configs_keep_clear_of_the_test_cases():
    for name in ("paper", "quick"):
        build_config(name)


# ---- the fast path computes the per-step path's function ---------------------------------

MOTION = ["belief.motion_loss=0.5"]  # Belief-RL's motion head (tests/python/test_motion.py)


@pytest.mark.parametrize(("policy", "sets"), [
    ("cadrl", []), ("lstm_rl", []), ("sarl", []), ("prl", []),
    ("belief", MOTION), ("belief", [*MOTION, "belief.newest_frame=beside"]),
    ("belief", [*MOTION, "rl.predictor=static", "rl.value_states=afterstate"]),
])
def test_fast_and_per_step_updates_agree(tmp_path, policy, sets):
    trainers = {fast: Trainer(policy, tiny(*sets, f"train.fast_updates={str(fast).lower()}"),
                              tmp_path / str(fast)) for fast in (True, False)}
    env = make_env(trainers[True].env_cfg, 8, 1)
    rng = np.random.default_rng(0)

    def step(robot, humans):
        env.step_discrete(rng.integers(0, env.num_actions, size=8))

    rnd = rollout.run_round(env, np.arange(3000, 3008), step, 200)
    t = rollout.transitions(rnd, trainers[True].history, 0.9, 0.25)
    for tr in trainers.values():
        tr.memory.push(t.states, t.next_frames, t.rewards, t.discounts,
                       after_frames=t.after_frames)
        tr.phase = "rl"
        tr.optimizer = tr._optimizer("rl")
    idx = torch.as_tensor(np.random.default_rng(1).integers(0, len(t.rewards), size=100))
    fast, slow = trainers[True], trainers[False]
    assert torch.allclose(fast._round_targets(idx[None])[0], slow._targets(idx), atol=1e-5)
    assert torch.allclose(fast.memory.state_features(idx),
                          slow.features(slow.memory.state_frames(idx)), atol=1e-6)
    if sets:  # the motion targets are what the raw frames say: the step after each state's
        # last observed crowd, in the axes of its newest slot (an afterstate's: after the move)
        axes = t.next_frames[idx] if "rl.value_states=afterstate" in sets else None
        expected = observed_velocities(t.states[idx, -1], t.next_frames[idx], 4, 0.25, axes)
        assert torch.equal(fast.memory.motion_targets(idx), expected)
        assert torch.equal(slow.memory.motion_targets(idx), expected)
    losses = [fast._gradient_step(idx), slow._gradient_step(idx)]
    assert torch.allclose(losses[0], losses[1], rtol=1e-4)
    if sets:
        motion = [fast._motion_loss()["motion_loss"], slow._motion_loss()["motion_loss"]]
        assert math.isclose(*motion, rel_tol=1e-4) and motion[0] > 0
    for a, b in zip(fast.model.parameters(), slow.model.parameters(), strict=True):
        assert torch.allclose(a, b, atol=1e-6)

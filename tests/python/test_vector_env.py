"""CrowdNavVectorEnv: gymnasium VectorEnv API, equivalence with single envs,
same-step autoreset, frozen envs, determinism across thread counts, lookahead,
ORCA demonstrator and episode records."""

import ast

import gymnasium
import numpy as np
import torch
from gymnasium.vector import AutoresetMode

import prl_rs  # noqa: F401
from prl_rs import _crowdsim
from prl_rs.envs import CrowdNavEnv, CrowdNavVectorEnv

NORTH_FULL = 1 + 4 * 5 + 4


def test_spaces_and_metadata():
    env = CrowdNavVectorEnv(4, num_humans=6)
    assert env.num_envs == 4
    assert env.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    assert env.single_observation_space["humans"].shape == (6, 4)
    assert env.observation_space["robot"].shape == (4, 9)
    assert env.observation_space["humans"].shape == (4, 6, 4)
    assert env.single_action_space == gymnasium.spaces.Discrete(81)
    assert env.action_space.shape == (4,)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    cont = CrowdNavVectorEnv(2, action_type="continuous", autoreset=False)
    assert cont.action_space.shape == (2, 2)
    assert cont.metadata["autoreset_mode"] == AutoresetMode.DISABLED


def test_make_vec_uses_native_vector_env():
    env = gymnasium.make_vec("prl_rs/CrowdNav-v0", num_envs=3, num_humans=2)
    assert isinstance(env, CrowdNavVectorEnv)
    obs, _ = env.reset(seed=1)
    assert obs["humans"].shape == (3, 2, 4)


def test_matches_single_envs_step_by_step():
    n, seed = 4, 100
    vec = CrowdNavVectorEnv(n, autoreset=False)
    singles = [CrowdNavEnv() for _ in range(n)]
    obs, _ = vec.reset(seed=seed)
    for i, env in enumerate(singles):
        o, _ = env.reset(seed=seed + i)
        np.testing.assert_array_equal(obs["robot"][i], o["robot"])
        np.testing.assert_array_equal(obs["humans"][i], o["humans"])
    rng = np.random.default_rng(0)
    live = [True] * n
    for _ in range(40):
        actions = rng.integers(0, 81, n)
        obs, reward, term, trunc, infos = vec.step(actions)
        for i, env in enumerate(singles):
            if not live[i]:
                assert not infos["active"][i] and reward[i] == 0.0
                continue
            o, r, te, tr, info = env.step(int(actions[i]))
            np.testing.assert_array_equal(obs["robot"][i], o["robot"])
            np.testing.assert_array_equal(obs["humans"][i], o["humans"])
            assert (reward[i], term[i], trunc[i]) == (r, te, tr)
            assert infos["dmin"][i] == info["dmin"]
            live[i] = not (te or tr)


def test_same_step_autoreset_and_records():
    n, seed = 3, 40
    env = CrowdNavVectorEnv(n, time_limit=1.0)
    env.reset(seed=seed)
    for k in range(4):
        obs, _reward, term, trunc, infos = env.step(np.zeros(n, dtype=np.int64))
        if k < 3:
            assert "final_obs" not in infos
    # Every env timed out on step 4 and was reset in the same step.
    assert trunc.all() and not term.any()
    assert infos["_final_obs"].all()
    np.testing.assert_array_equal(infos["event"], [3] * n)
    np.testing.assert_allclose(obs["robot"][:, :2], [[0.0, -4.0]] * n)
    np.testing.assert_allclose(infos["final_obs"]["robot"][:, :2], [[0.0, -4.0]] * n)  # it stopped
    assert (infos["time"] == 0.0).all()  # the new episodes just started
    # The terminal observation is the one a single env would have given.
    single = CrowdNavEnv(time_limit=1.0)
    single.reset(seed=seed + 1)
    for _ in range(4):
        o, *_ = single.step(0)
    np.testing.assert_array_equal(infos["final_obs"]["humans"][1], o["humans"])
    # The new episodes use fresh seeds: seed + i + N.
    fresh = CrowdNavEnv()
    o, _ = fresh.reset(seed=seed + 2 + n)
    np.testing.assert_array_equal(obs["humans"][2], o["humans"])
    rec = env.pop_episode_records()
    assert sorted(rec["seed"].tolist()) == [seed, seed + 1, seed + 2]
    assert (rec["event"] == 3).all() and (rec["steps"] == 4).all()
    np.testing.assert_allclose(rec["time"], 1.0)
    assert set(rec) == {
        "env_index",
        "seed",
        "event",
        "time",
        "path_length",
        "min_separation",
        "discomfort_steps",
        "steps",
        "discounted_return",
    }
    assert len(env.pop_episode_records()["seed"]) == 0


def test_frozen_envs_and_reset_mask():
    env = CrowdNavVectorEnv(2, autoreset=False, time_limit=1.0)
    env.reset(seed=0)
    for _ in range(4):
        obs, *_, infos = env.step(np.zeros(2, dtype=np.int64))
    frozen_obs = obs
    obs, reward, term, trunc, infos = env.step(np.array([5, 5]))
    assert not infos["active"].any()
    assert (reward == 0).all() and not term.any() and not trunc.any()
    np.testing.assert_array_equal(obs["robot"], frozen_obs["robot"])
    obs, _ = env.reset(seed=[7, 8], options={"reset_mask": np.array([False, True])})
    _, _, _, _, infos = env.step(np.zeros(2, dtype=np.int64))
    np.testing.assert_array_equal(infos["active"], [False, True])


def test_results_do_not_depend_on_thread_count():
    runs = []
    for threads in (1, 2):
        env = CrowdNavVectorEnv(16, num_threads=threads)
        env.reset(seed=11)
        rng = np.random.default_rng(3)
        trace = []
        for _ in range(120):
            obs, reward, *_ = env.step(rng.integers(0, 81, 16))
            trace.append(np.concatenate([obs["robot"].ravel(), obs["humans"].ravel(), reward]))
        runs.append(np.array(trace))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_seed_lists_and_default_seed_start():
    env = CrowdNavVectorEnv(2, seed_start=1000)
    obs, info = env.reset()
    np.testing.assert_array_equal(info["seed"], [1000, 1001])
    obs2, _info2 = env.reset(seed=[1001, 1000])
    np.testing.assert_array_equal(obs2["humans"][0], obs["humans"][1])


def test_lookahead_oracle_matches_the_true_step():
    env = CrowdNavVectorEnv(2, autoreset=False)
    env.reset(seed=5)
    for _ in range(3):
        env.step(np.array([NORTH_FULL, 7]))
    look = env.lookahead("oracle")
    assert look["next_robot"].shape == (2, 81, 9)
    assert look["reward"].shape == (2, 81) and look["done"].dtype == np.bool_
    assert look["humans"].shape == (2, 5, 4)
    actions = np.array([12, 60])
    obs, reward, term, *_ = env.step(actions)
    # The oracle row of the action taken is the real step, bit for bit.
    for i, a in enumerate(actions):
        np.testing.assert_array_equal(look["next_robot"][i, a], obs["robot"][i])
        np.testing.assert_array_equal(look["humans"][i], obs["humans"][i])
        assert look["reward"][i, a] == reward[i]
        assert look["done"][i, a] == term[i]


def test_lookahead_candidates_and_predictors():
    env = CrowdNavVectorEnv(3)
    obs, _ = env.reset(seed=9)
    cands = np.array([[0.0, 1.0], [0.0, 0.0]])
    look = env.lookahead("static", cands)
    assert look["next_robot"].shape == (3, 2, 9)
    np.testing.assert_allclose(look["next_robot"][:, 0, 1], obs["robot"][:, 1] + 0.25)
    np.testing.assert_allclose(look["next_robot"][:, 1, :2], obs["robot"][:, :2])
    # Static: humans predicted where they are now.
    np.testing.assert_allclose(look["humans"][..., :2], obs["humans"][..., :2])
    # Constant velocity on the first frame = zero velocity = static.
    cv = env.lookahead("constant_velocity", cands)
    np.testing.assert_allclose(cv["humans"][..., :2], obs["humans"][..., :2])
    # Discrete candidates equal the discrete action set as continuous commands.
    a = env.discrete_action_set()
    assert a.shape == (81, 2)
    np.testing.assert_allclose(
        env.lookahead("static")["next_robot"], env.lookahead("static", a)["next_robot"]
    )


def test_orca_demonstrator_reaches_goal_with_visible_robot():
    env = CrowdNavVectorEnv(8, action_type="continuous", robot_visible=True, autoreset=False)
    env.reset(seed=1000)
    for _ in range(120):
        v = env.orca_actions(0.15, "oracle")
        assert v.shape == (8, 2) and np.isfinite(v).all()
        env.step(v)
    rec = env.pop_episode_records()
    assert len(rec["seed"]) == 8
    assert (rec["event"] == 1).mean() >= 0.75  # CrowdNav's visible ORCA robot: 1.00
    fd = env.orca_actions(0.0, "finite_difference")
    assert fd.shape == (8, 2)


def test_returned_arrays_are_owned_copies():
    env = CrowdNavVectorEnv(2)
    obs, _ = env.reset(seed=0)
    keep = obs["humans"].copy()
    obs2, _reward, *_ = env.step(np.array([NORTH_FULL, NORTH_FULL]))
    np.testing.assert_array_equal(obs["humans"], keep)
    assert obs2["humans"].flags.owndata or obs2["humans"].base is not obs["humans"].base
    assert obs2["robot"].flags.writeable


def test_stub_lists_every_binding(repo_root):
    """python/prl_rs/_crowdsim.pyi documents exactly what the extension exports."""
    tree = ast.parse((repo_root / "python/prl_rs/_crowdsim.pyi").read_text())
    stub = {"<module>": set()}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            stub[node.name] = {n.name for n in node.body if isinstance(n, ast.FunctionDef)}
        elif isinstance(node, ast.FunctionDef):
            stub["<module>"].add(node.name)
    for cls in ("BatchEnv", "PyRVOSimulator"):
        runtime = {n for n in dir(getattr(_crowdsim, cls)) if not n.startswith("__")}
        assert runtime == stub[cls] - {"__init__"}, cls
    functions = {
        n
        for n in dir(_crowdsim)
        if not n.startswith("__")
        and callable(getattr(_crowdsim, n))
        and not isinstance(getattr(_crowdsim, n), type)
    }
    assert functions == stub["<module>"]


def test_episode_start_follows_resets_and_autoreset():
    venv = CrowdNavVectorEnv(num_envs=3, time_limit=1.0)
    venv.reset(seed=10)
    assert venv.episode_start.tolist() == [True, True, True]
    ends = []
    for _ in range(6):
        _, _, terminated, truncated, _ = venv.step(np.zeros(3, dtype=np.int64))
        assert np.array_equal(venv.episode_start, terminated | truncated)
        ends.append(venv.episode_start.copy())
    assert np.any(ends)  # a 1 s limit: every env restarts within a few steps
    frozen = CrowdNavVectorEnv(num_envs=2, autoreset=False, time_limit=1.0)
    frozen.reset(seed=0)
    frozen.step(np.zeros(2, dtype=np.int64))
    assert not frozen.episode_start.any()
    frozen.reset(options={"reset_mask": np.array([False, True])})
    assert frozen.episode_start.tolist() == [False, True]


def test_agent_history_restarts_at_autoreset():
    # A P-RL agent stepping the vector env must not carry the previous episode's frames
    # into the next one: after an autoreset its whole history is the new first frame.
    from prl_rs.policies.agent import ValueAgent
    from prl_rs.policies.networks import make_network

    venv = CrowdNavVectorEnv(num_envs=2, time_limit=1.0)
    agent = ValueAgent(make_network("prl", {"history": 4}), {"observability": "partial"}, 0.9,
                       "constant_velocity", "prl")
    obs, _ = venv.reset(seed=3)
    agent.reset(2)
    restarted = 0
    for _ in range(12):
        actions = agent.act(venv, obs)
        robot = torch.as_tensor(obs["robot"], dtype=torch.float32)
        for i in np.flatnonzero(venv.episode_start):
            assert torch.equal(agent.robot_hist[i], robot[i].expand(4, -1))
            restarted += 1
        obs, _, _, _, _ = venv.step(actions)
    assert restarted > 2
    # Without the signal the first frames of the new episode would follow the old ones.
    agent.reset(2)
    obs, _ = venv.reset(seed=3)
    for _ in range(12):
        actions = agent.act(venv, obs, episode_start=np.zeros(2, dtype=bool))
        obs, _, terminated, truncated, _ = venv.step(actions)
        if (terminated | truncated).any():
            i = int(np.flatnonzero(terminated | truncated)[0])
            agent.act(venv, obs, episode_start=np.zeros(2, dtype=bool))
            assert not torch.equal(agent.robot_hist[i, 0], agent.robot_hist[i, -1])
            break
    else:
        raise AssertionError("no episode ended")

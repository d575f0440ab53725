"""prl_rs/CrowdNav-v0: registration, spaces, seeding, episode semantics, check_env."""

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import prl_rs  # noqa: F401  (registers the env)
from prl_rs.envs import CrowdNavEnv

STOP = 0
# Discrete index 1 + r*5 + s: heading r = 4 (90 degrees, +y: towards the goal), full speed s = 4.
NORTH_FULL = 1 + 4 * 5 + 4


def test_make_after_import():
    env = gymnasium.make("prl_rs/CrowdNav-v0")
    assert isinstance(env.unwrapped, CrowdNavEnv)
    assert env.spec.id == "prl_rs/CrowdNav-v0"


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"action_type": "continuous"},
        {"observability": "full", "kinematics": "unicycle"},
        {"observability": "full", "kinematics": "unicycle", "action_type": "continuous"},
        {"scenario": "square_crossing", "num_humans": 3, "robot_visible": True},
        {"obstacles": [[[-1.0, 0.0], [1.0, 0.0], [1.0, 0.5], [-1.0, 0.5]]]},
    ],
)
def test_check_env_passes(kwargs):
    env = gymnasium.make("prl_rs/CrowdNav-v0", render_mode="rgb_array", **kwargs)
    with warnings.catch_warnings():
        # Unbounded Box observations are intended (positions are not bounded).
        warnings.filterwarnings("ignore", message=".*Box observation space m.*")
        check_env(env.unwrapped)


def test_spaces_follow_config():
    env = CrowdNavEnv(num_humans=7, observability="full")
    assert env.observation_space["robot"].shape == (9,)
    assert env.observation_space["humans"].shape == (7, 5)
    assert env.observation_space["humans"].dtype == np.float64
    assert env.action_space == gymnasium.spaces.Discrete(81)
    env = CrowdNavEnv(action_type="continuous")
    assert env.observation_space["humans"].shape == (5, 4)
    assert env.action_space.shape == (2,)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)


def test_reset_seed_is_deterministic():
    env = CrowdNavEnv()
    a, info = env.reset(seed=1000)
    assert info["seed"] == 1000
    b, _ = env.reset(seed=1000)
    c, _ = env.reset(seed=1001)
    np.testing.assert_array_equal(a["humans"], b["humans"])
    assert not np.array_equal(a["humans"], c["humans"])
    # Unseeded resets continue deterministically from the last seed.
    env.reset(seed=5)
    first = [env.reset()[0]["humans"] for _ in range(3)]
    env.reset(seed=5)
    second = [env.reset()[0]["humans"] for _ in range(3)]
    for x, y in zip(first, second, strict=True):
        np.testing.assert_array_equal(x, y)


def test_initial_observation_layout():
    env = CrowdNavEnv()
    obs, _ = env.reset(seed=3)
    robot = obs["robot"]
    # [px, py, vx, vy, theta, gx, gy, radius, v_pref]: CrowdNav's start, goal, radius and speed.
    np.testing.assert_allclose(robot, [0, -4, 0, 0, np.pi / 2, 0, 4, 0.3, 1.0])
    humans = obs["humans"]
    np.testing.assert_allclose(humans[:, 3], 0.3)  # radius column (partial: px, py, theta, r)
    assert (np.hypot(humans[:, 0], humans[:, 1]) > 2.5).all()  # on the circle, noise <= 0.5


def _run_episode(env, seed, action):
    env.reset(seed=seed)
    steps, total = 0, 0.0
    while True:
        _obs, reward, terminated, truncated, info = env.step(action)
        steps += 1
        total += reward
        if terminated or truncated:
            return steps, reward, terminated, truncated, info


@pytest.mark.parametrize("robot_visible", [False, True])
def test_episode_end_semantics(robot_visible):
    env = CrowdNavEnv(robot_visible=robot_visible)
    events = set()
    for seed in range(20):
        steps, reward, terminated, truncated, info = _run_episode(env, seed, NORTH_FULL)
        event = info["event"]
        events.add(event)
        assert terminated == (event in ("success", "collision"))
        assert truncated == (event == "timeout")
        if event == "success":
            assert reward == pytest.approx(1.0)
        elif event == "collision":
            assert reward == pytest.approx(-0.25)
            assert info["dmin"] < 0
        record = info["episode"]
        assert record["steps"] == steps
        assert record["event"] == ["running", "success", "collision", "timeout"].index(event)
        assert record["seed"] == seed
        assert info["time"] == pytest.approx(steps * 0.25)
        with pytest.raises(RuntimeError, match="reset"):
            env.step(NORTH_FULL)
    # Straight to the goal at full speed: humans crossing the centre at the robot's
    # speed hit an invisible robot almost always and avoid a visible one almost always.
    assert ("collision" if not robot_visible else "success") in events


def test_timeout_is_truncation():
    env = CrowdNavEnv(time_limit=1.0)
    steps, reward, terminated, truncated, info = _run_episode(env, 0, STOP)
    assert (terminated, truncated, info["event"], steps) == (False, True, "timeout", 4)
    assert reward == 0.0


def test_discomfort_info_matches_dmin():
    env = CrowdNavEnv(discomfort_dist=0.2)
    for seed in range(5):
        env.reset(seed=seed)
        while True:
            _, reward, te, tr, info = env.step(NORTH_FULL)
            assert info["discomfort"] == (info["dmin"] < 0.2)
            if info["event"] == "running" and info["discomfort"]:
                assert reward == pytest.approx((info["dmin"] - 0.2) * 0.5)
            if te or tr:
                break


def test_continuous_action_moves_robot():
    env = CrowdNavEnv(action_type="continuous", num_humans=1)
    env.reset(seed=0)
    obs, *_ = env.step(np.array([0.0, 1.0]))
    np.testing.assert_allclose(obs["robot"][:4], [0.0, -3.75, 0.0, 1.0], atol=1e-12)


def test_observations_are_not_overwritten():
    env = CrowdNavEnv()
    obs0, _ = env.reset(seed=1)
    keep = obs0["humans"].copy()
    env.step(NORTH_FULL)
    np.testing.assert_array_equal(obs0["humans"], keep)


def test_render_rgb_array():
    env = gymnasium.make("prl_rs/CrowdNav-v0", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (320, 320, 3) and frame.dtype == np.uint8
    assert (frame != 255).any()

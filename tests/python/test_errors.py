"""Bad input gives a clear Exception naming the argument or field, never a
PanicException (a BaseException that ``except Exception`` would miss)."""

import math

import numpy as np
import pytest

from prl_rs import _crowdsim
from prl_rs.envs import CrowdNavEnv, CrowdNavVectorEnv


def raises(exc, match, fn, *args, **kwargs):
    """Like pytest.raises, but also fails on any non-Exception (e.g. PanicException)."""
    try:
        fn(*args, **kwargs)
    except BaseException as e:
        assert isinstance(e, Exception), f"{type(e).__name__} is not an Exception: {e}"
        assert type(e).__name__ != "PanicException", str(e)
        assert isinstance(e, exc), f"expected {exc.__name__}, got {type(e).__name__}: {e}"
        if match is not None:
            assert match in str(e), f"{match!r} not in {e}"
        return e
    pytest.fail(f"{fn} did not raise {exc.__name__}")


# --- config -----------------------------------------------------------------


@pytest.mark.parametrize("make", [CrowdNavEnv, lambda **kw: CrowdNavVectorEnv(2, **kw)])
def test_unknown_keyword_names_it(make):
    raises(ValueError, "num_humanz", make, num_humanz=3)


@pytest.mark.parametrize(
    ("kwargs", "exc", "field"),
    [
        ({"num_humans": 0}, ValueError, "num_humans"),
        ({"num_humans": 1000}, ValueError, "num_humans"),
        ({"time_step": -0.1}, ValueError, "time_step"),
        ({"time_step": math.nan}, ValueError, "time_step"),
        ({"scenario": "spiral"}, ValueError, "scenario"),
        ({"observability": "psychic"}, ValueError, "observability"),
        ({"num_humans": "five"}, TypeError, "num_humans"),
        ({"robot_visible": "yes"}, TypeError, "robot_visible"),
        ({"robot_start": [0.0]}, ValueError, "robot_start"),
        ({"obstacles": [[[0.0, 0.0]]]}, ValueError, "obstacles[0]"),
        ({"gamma": 1.5}, ValueError, "gamma"),
        ({"action_type": "telepathic"}, ValueError, "action_type"),
    ],
)
def test_invalid_config_names_the_field(kwargs, exc, field):
    raises(exc, field, CrowdNavEnv, **kwargs)


def test_numpy_config_values_are_accepted():
    env = CrowdNavEnv(num_humans=np.int64(3), robot_goal=np.array([0.0, 3.0]))
    assert env.observation_space["humans"].shape == (3, 4)


def test_raw_batch_config_errors():
    raises(ValueError, "bogus", _crowdsim.BatchEnv, {"bogus": 1}, 1)
    raises(ValueError, "<json>", _crowdsim.BatchEnv, "not json", 1)
    raises(TypeError, "config", _crowdsim.BatchEnv, 42, 1)
    raises(ValueError, "finite", _crowdsim.BatchEnv, {"time_step": float("nan")}, 1)
    raises(TypeError, "JSON", _crowdsim.BatchEnv, {"num_humans": object()}, 1)
    raises(ValueError, "num_threads", _crowdsim.BatchEnv, {}, 1, -1)


@pytest.mark.parametrize("n", [0, -3])
def test_num_envs_must_be_positive(n):
    raises(ValueError, "num_envs", CrowdNavVectorEnv, n)
    raises(ValueError, "num_envs", _crowdsim.BatchEnv, {}, n)


def test_num_envs_type():
    raises(TypeError, "num_envs", CrowdNavVectorEnv, 2.5)


# --- vector env actions ------------------------------------------------------


@pytest.fixture
def vec():
    env = CrowdNavVectorEnv(3)
    env.reset(seed=0)
    return env


@pytest.fixture
def vec_cont():
    env = CrowdNavVectorEnv(3, action_type="continuous")
    env.reset(seed=0)
    return env


def test_discrete_action_errors(vec):
    raises(ValueError, "actions", vec.step, np.zeros(4, dtype=np.int64))
    raises(ValueError, "actions", vec.step, np.zeros((3, 1), dtype=np.int64))
    raises(TypeError, "actions", vec.step, np.zeros(3, dtype=np.float64))
    raises(TypeError, "actions", vec.step, np.zeros(3, dtype=bool))
    raises(ValueError, "actions[1] = 81", vec.step, np.array([0, 81, 0]))
    raises(ValueError, "actions[2] = -1", vec.step, np.array([0, 0, -1]))
    raises(TypeError, "actions", vec.step, ["a", "b", "c"])
    # Plain lists of ints and other integer dtypes work.
    vec.step([0, 1, 2])
    vec.step(np.array([3, 4, 5], dtype=np.uint8))


def test_continuous_action_errors(vec_cont):
    raises(ValueError, "actions", vec_cont.step, np.zeros((3,)))
    raises(ValueError, "actions", vec_cont.step, np.zeros((3, 3)))
    raises(TypeError, "actions", vec_cont.step, np.zeros((3, 2), dtype=np.int64))
    bad = np.zeros((3, 2))
    bad[1, 0] = np.nan
    raises(ValueError, "actions[1, 0] = NaN", vec_cont.step, bad)
    bad[1, 0] = np.inf
    raises(ValueError, "not finite", vec_cont.step, bad)
    vec_cont.step(np.zeros((3, 2), dtype=np.float32))


def test_seed_errors(vec):
    raises(ValueError, "seed", vec.reset, seed=-1)
    raises(ValueError, "seed", vec.reset, seed=[1, 2])
    raises(TypeError, "seed", vec.reset, seed=[1.5, 2.5, 3.5])
    raises(ValueError, "reset_mask", vec.reset, options={"reset_mask": [1, 0, 1]})
    raises(ValueError, "options", vec.reset, options={"colour": "red"})
    raw = _crowdsim.BatchEnv({}, 2)
    raises(ValueError, "seeds[0]", raw.reset, [-1, 0])
    raises(ValueError, "seeds", raw.reset, [1, 2, 3])
    raises(IndexError, "indices", raw.reset_envs, [5], [1])


def test_lookahead_and_orca_errors(vec):
    raises(ValueError, "predictor", vec.lookahead, "crystal_ball")
    raises(ValueError, "candidates", vec.lookahead, "static", np.zeros((4, 3)))
    raises(ValueError, "candidates", vec.lookahead, "static", np.zeros((0, 2)))
    raises(ValueError, "candidates", vec.lookahead, "static", np.array([[np.nan, 0.0]]))
    raises(ValueError, "safety_space", vec.orca_actions, -1.0)
    raises(ValueError, "source", vec.orca_actions, 0.1, "telepathy")


def test_crowded_scenario_is_a_value_error():
    env = CrowdNavVectorEnv(1, num_humans=40, circle_radius=0.5)
    e = raises(ValueError, "could not place human", env.reset, seed=0)
    assert "crowded" in str(e)


def test_not_reset_is_a_clear_error():
    raw = _crowdsim.BatchEnv({}, 2)
    raises(RuntimeError, "reset", raw.step_discrete, np.zeros(2, dtype=np.int64))
    raises(RuntimeError, "reset", raw.lookahead)
    raises(RuntimeError, "before reset", CrowdNavVectorEnv(2).step, [0, 0])


# --- single env actions ------------------------------------------------------


def test_single_env_action_errors():
    env = CrowdNavEnv()
    env.reset(seed=0)
    raises(ValueError, "action = 81", env.step, 81)
    raises(ValueError, "action = -1", env.step, -1)
    raises(TypeError, "action", env.step, 1.5)
    raises(TypeError, "action", env.step, "up")
    raises(TypeError, "action", env.step, True)
    raises(ValueError, "action", env.step, np.array([1, 2]))
    env.step(np.int64(3))
    env.step(np.array(4))
    cont = CrowdNavEnv(action_type="continuous")
    cont.reset(seed=0)
    raises(ValueError, "action", cont.step, [1.0, 2.0, 3.0])
    raises(ValueError, "not finite", cont.step, [math.nan, 0.0])
    raises(TypeError, "action", cont.step, ["a", "b"])
    raises(ValueError, "render_mode", CrowdNavEnv, render_mode="human")
    raises(ValueError, "options", env.reset, options={"x": 1})


# --- panics ------------------------------------------------------------------


def test_rust_panic_becomes_runtime_error():
    e = raises(RuntimeError, "internal error", _crowdsim._debug_panic)
    assert "deliberate panic" in str(e)


def test_garbage_inputs_never_panic(vec, vec_cont):
    garbage = [
        None,
        object(),
        "x",
        b"y",
        3,
        2.5,
        [],
        [[1, 2]],
        {"a": 1},
        np.array("s"),
        np.zeros((3,), dtype=object),
        np.zeros((3,), dtype=np.complex128),
        np.full(3, 2**40, dtype=np.int64),
        np.full((3, 2), np.inf),
    ]
    for env in (vec, vec_cont):
        for g in garbage:
            try:
                env.step(g)
            except Exception:
                pass
    for g in garbage:
        for fn in (
            vec.lookahead,
            lambda x: vec.lookahead("static", x),
            vec.sim.reset,
            lambda x: vec.sim.reset_envs(x, x),
            vec.orca_actions,
        ):
            try:
                fn(g)
            except Exception:
                pass

"""Finished-episode records stay bounded when nobody pops them (issue 13)."""

import numpy as np
import pytest

from prl_rs.envs import CrowdNavVectorEnv

CAPACITY = 4096  # crowdsim::records::DEFAULT_RECORD_CAPACITY


def run(env, steps):
    """Step with random actions; the number of episodes that ended."""
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    ended = 0
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(rng.integers(0, 81, env.num_envs))
        ended += int((term | trunc).sum())
    return ended


def test_issue_13_undrained_vector_env_keeps_a_bounded_record_list():
    # 1 s episodes (4 steps at most): 64 envs x 400 steps end > 6,400 episodes.
    env = CrowdNavVectorEnv(64, time_limit=1.0, num_threads=1)
    ended = run(env, 400)
    assert ended > CAPACITY
    assert env.sim.records_dropped == ended - CAPACITY
    records = env.pop_episode_records()
    assert len(records["seed"]) == CAPACITY
    assert len(env.pop_episode_records()["seed"]) == 0


def test_unbounded_records_on_request():
    env = CrowdNavVectorEnv(16, time_limit=1.0, num_threads=1)
    env.sim.set_record_capacity(None)
    assert env.sim.record_capacity is None
    ended = run(env, 400)
    assert len(env.pop_episode_records()["seed"]) == ended
    assert env.sim.records_dropped == 0


def test_default_capacity_holds_every_env_of_a_big_batch():
    env = CrowdNavVectorEnv(CAPACITY + 3, num_threads=1)
    assert env.sim.record_capacity == CAPACITY + 3


@pytest.mark.parametrize(("value", "error"), [(-1, ValueError), ("x", TypeError), (1.5, TypeError)])
def test_bad_capacity_names_the_argument(value, error):
    env = CrowdNavVectorEnv(2)
    with pytest.raises(error, match="capacity"):
        env.sim.set_record_capacity(value)

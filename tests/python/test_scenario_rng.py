"""Env config `scenario_rng`: "crowdnav" makes seed s CrowdNav's scene of seed s."""

import json

import numpy as np
import pytest

from prl_rs.envs import CrowdNavEnv
from prl_rs.envs.config import default_config, resolve_config


def test_default_is_pcg64_and_crowdnav_is_accepted():
    assert default_config()["scenario_rng"] == "pcg64"
    assert resolve_config({"scenario_rng": "crowdnav"})["scenario_rng"] == "crowdnav"


def test_unknown_or_mixed_names_scenario_rng():
    with pytest.raises(ValueError, match="scenario_rng"):
        resolve_config({"scenario_rng": "numpy"})
    with pytest.raises(ValueError, match="scenario_rng"):
        resolve_config({"scenario_rng": "crowdnav", "scenario": "mixed"})


def test_reset_seed_1118_is_crowdnav_test_case_118(repo_root):
    data = json.loads((repo_root / "crates/crowdsim/tests/data/crowdnav_scenarios.json").read_text())
    case = data["sets"][0]["cases"][118]
    assert case["seed"] == 1118
    want = np.array(case["humans"])[:, :2]
    env = CrowdNavEnv(scenario_rng="crowdnav")
    obs, _ = env.reset(seed=1118)
    np.testing.assert_allclose(obs["humans"][:, :2], want, rtol=0, atol=1e-9)
    # The default generator gives a different scene for the same seed.
    obs, _ = CrowdNavEnv().reset(seed=1118)
    assert np.abs(obs["humans"][:, :2] - want).max() > 0.1


def test_seed_numpy_refuses_names_the_seed():
    env = CrowdNavEnv(scenario_rng="crowdnav")
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=2**32)

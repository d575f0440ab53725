"""Property-based fuzzing of every input surface (issue 13).

Properties, for arbitrary (mostly hostile) arguments:

* the only exceptions are ValueError / TypeError / IndexError, and their
  message names the argument (or config key) that was bad: never a Rust
  panic (RuntimeError from the guard, or PanicException), never a hang;
* whatever is accepted gives finite observations, rewards and infos;
* an env that raised is still usable after ``reset``.

Surfaces: ``gym.make("prl_rs/CrowdNav-v0", ...)`` and ``CrowdNavVectorEnv``
(config keywords, seeds, reset options, actions), the raw ``BatchEnv``
extras (lookahead, orca_actions, reset_envs, record capacity), ``prl_rs.rvo2``
(positional calls with arbitrary arguments; keywords tolerated), and the
``--set`` parsers of the trainer and the evaluator (the functions, not
subprocesses).

Profiles (env var ``PRL_FUZZ_PROFILE``): ``ci`` (default) runs a few thousand
cases in seconds; ``long`` runs about 1.08 million (see docs/benchmarks.md,
"Fuzzing", for the command and the last result). ``PRL_FUZZ_EXAMPLES=N``
overrides the examples per test. ``ci`` draws the same cases on every run
(hypothesis's ``derandomize``), so that a test run is the same on every
machine; ``long`` draws new ones.
"""

from __future__ import annotations

import inspect
import json
import math
import os
import warnings
from argparse import Namespace

import gymnasium
import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import prl_rs  # noqa: F401  (registers prl_rs/CrowdNav-v0)
from prl_rs import _crowdsim, rvo2
from prl_rs.envs import CrowdNavVectorEnv, default_config

# ---- profiles ------------------------------------------------------------------------

PROFILES = {"ci": 300, "long": 150_000}  # examples per test, times its weight (sum 7.2)
_profile = os.environ.get("PRL_FUZZ_PROFILE", "ci")
if _profile not in PROFILES:
    raise ValueError(f"PRL_FUZZ_PROFILE must be one of {sorted(PROFILES)}, got {_profile!r}")
EXAMPLES = int(os.environ.get("PRL_FUZZ_EXAMPLES", PROFILES[_profile]))



def fuzz(weight: float = 1.0) -> settings:
    """Settings applied per test (not a global profile, so other hypothesis tests keep
    theirs); ``weight`` scales the examples: fewer for costly tests, more for cheap ones."""
    return settings(
        max_examples=max(1, int(EXAMPLES * weight)),
        derandomize=_profile == "ci",
        deadline=None,
        database=None,
        print_blob=True,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                               HealthCheck.data_too_large],
    )

ALLOWED = (ValueError, TypeError, IndexError)

DEFAULTS = default_config()
ENUMS = {
    "scenario": ["circle_crossing", "square_crossing", "mixed"],
    "kinematics": ["holonomic", "unicycle"],
    "observability": ["partial", "full"],
    "scenario_rng": ["pcg64", "crowdnav"],
}


def check_error(exc: BaseException, names) -> None:
    """``exc`` is a clear error: an allowed type whose message names one of ``names``."""
    assert isinstance(exc, ALLOWED), f"{type(exc).__name__}: {exc}"
    # pyo3 names the argument of a failed conversion in a note ("while processing 'x'"),
    # which the traceback shows under the message.
    msg = " ".join([str(exc), *getattr(exc, "__notes__", [])])
    assert "internal error" not in msg, msg
    assert any(n in msg for n in names), f"{type(exc).__name__} names none of {sorted(names)}: {msg}"


def assert_finite(value, where: str) -> None:
    """Every number inside ``value`` (arrays, dicts, scalars) is finite."""
    if isinstance(value, dict):
        for k, v in value.items():
            assert_finite(v, f"{where}[{k!r}]")
    elif isinstance(value, np.ndarray):
        if value.dtype.kind in "fc":
            assert np.isfinite(value).all(), f"{where} not finite: {value}"
    elif isinstance(value, float):
        assert math.isfinite(value), f"{where} = {value}"


# ---- strategies --------------------------------------------------------------------

HOSTILE_FLOATS = st.sampled_from([
    0.0, -0.0, -1.0, 1e308, -1e308, 5e-324, 1e-300, 1e6, 1.000001e6, 1e3, 1.000001e3, 1e-3,
    0.999e-3, 1e-9, math.nan, math.inf, -math.inf, 2.0**63, 1e20, math.pi,
])
NUMBERS = st.one_of(
    HOSTILE_FLOATS,
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-20, max_value=20),
    st.integers(min_value=-5, max_value=80),
    st.integers(min_value=-(2**70), max_value=2**70),
)
JUNK = st.one_of(
    st.none(), st.booleans(), st.text(max_size=6), st.lists(NUMBERS, max_size=3),
    st.dictionaries(st.text(max_size=3), NUMBERS, max_size=2), st.just(object()),
    st.builds(np.float64, st.floats()), st.builds(np.int64, st.integers(-10, 10)),
    st.builds(lambda n: np.zeros(n), st.integers(0, 3)),
)


@st.composite
def scaled(draw, default: float):
    """A value around ``default``: a log-scale factor over 10 decades, sometimes negated."""
    base = default if default != 0 else 0.1
    factor = 10.0 ** draw(st.floats(min_value=-4, max_value=7))
    return base * factor * (-1 if draw(st.integers(0, 9)) == 0 else 1)


def field_value(key: str, default):
    """A strategy for one config field: mostly plausible, sometimes hostile."""
    if key in ENUMS:
        plausible = st.sampled_from(ENUMS[key])
    elif key == "obstacles":
        point = st.tuples(st.floats(-8, 8), st.floats(-8, 8)).map(list)
        plausible = st.lists(st.lists(point, min_size=2, max_size=5), max_size=3)
    elif isinstance(default, bool):
        plausible = st.booleans()
    elif isinstance(default, int):
        plausible = st.integers(min_value=-1, max_value=70)
    elif isinstance(default, float):
        plausible = st.one_of(st.just(default), scaled(default))
    elif isinstance(default, list):
        plausible = st.tuples(*(st.one_of(st.just(float(d)), scaled(float(d))) for d in default)).map(list)
    else:
        plausible = st.text(max_size=10)
    return st.one_of(plausible, plausible, plausible, NUMBERS, JUNK)


@st.composite
def env_configs(draw, max_fields: int = 5):
    """A config keyword dict: a few fields (plausible or hostile), rarely an unknown key."""
    keys = draw(st.lists(st.sampled_from(sorted(DEFAULTS)), max_size=max_fields, unique=True))
    cfg = {k: draw(field_value(k, DEFAULTS[k])) for k in keys}
    if draw(st.integers(0, 19)) == 0:
        cfg[draw(st.text(min_size=1, max_size=8))] = draw(NUMBERS)
    # Keep stepping cheap: long crowded episodes are exercised by the bounds tests.
    if isinstance(cfg.get("num_humans"), int) and cfg["num_humans"] > 20:
        cfg["num_humans"] = draw(st.sampled_from([20, 64, 65, 1000]))
    return cfg


DISCRETE_ACTIONS = st.one_of(
    st.integers(min_value=0, max_value=80), st.integers(min_value=0, max_value=80),
    st.integers(min_value=-(2**65), max_value=2**65), NUMBERS, JUNK,
    st.builds(np.int64, st.integers(-100, 100)), st.builds(np.uint8, st.integers(0, 255)),
    st.builds(lambda a: np.array([a]), st.integers(-3, 90)),
)
CONTINUOUS_ACTIONS = st.one_of(
    st.tuples(st.floats(-2, 2), st.floats(-2, 2)).map(np.array),
    st.tuples(NUMBERS, NUMBERS).map(list), NUMBERS, JUNK,
    st.lists(st.floats(), min_size=0, max_size=4).map(np.array),
)
SEEDS = st.one_of(
    st.integers(min_value=0, max_value=2**32), st.integers(min_value=0, max_value=2**32),
    st.integers(min_value=-(2**65), max_value=2**65), st.none(), NUMBERS, JUNK,
)
CONFIG_KEY_NAMES = set(DEFAULTS) | {"config", "action_type", "render_mode"}


def make_env(make, cfg: dict, **kwargs):
    """(env, None) or (None, the clear error it raised)."""
    try:
        env = make(**kwargs, **cfg)
    except Exception as exc:
        check_error(exc, set(cfg) | set(kwargs) | {"config"})
        event(f"refused: {type(exc).__name__}")
        return None, exc
    event("built")
    return env, None


def valid_action(env, rng: np.random.Generator):
    space = env.action_space
    if isinstance(space, gymnasium.spaces.Discrete):
        return int(rng.integers(0, space.n))
    return rng.uniform(space.low, space.high)


# ---- the single env -------------------------------------------------------------------

@fuzz()
@given(cfg=env_configs(), action_type=st.sampled_from(["discrete", "continuous", "discrete", "x"]),
       seed=SEEDS, actions=st.lists(st.one_of(DISCRETE_ACTIONS, CONTINUOUS_ACTIONS), max_size=12))
def test_single_env_configs_seeds_and_actions(cfg, action_type, seed, actions):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gymnasium's passive checker warns about bad actions
        make = lambda **kw: gymnasium.make("prl_rs/CrowdNav-v0", **kw)  # noqa: E731
        env, _ = make_env(make, cfg, action_type=action_type)
        if env is None:
            return
        rng = np.random.default_rng(0)
        try:
            obs, info = env.reset(seed=seed)
        except gymnasium.error.Error as exc:
            # gymnasium's own seed check (Env.reset) runs first, with its own exception type.
            assert "Seed" in str(exc), exc
            obs, info = None, None
        except Exception as exc:
            # A crowded scenario names the seed; an out-of-range seed names it too.
            check_error(exc, {"seed"})
            obs, info = None, None
        if obs is None:
            # gymnasium 1.4's PassiveEnvChecker cannot step after a failed first reset
            # (test_gymnasium_checker_after_a_failed_first_reset): recover with a new one.
            env = make(action_type=action_type, **cfg)
            try:
                obs, info = env.reset(seed=1)
            except Exception as exc:
                check_error(exc, {"seed"})  # this config cannot place its humans at all
                return
        assert_finite(obs, "obs")
        assert_finite(info, "info")
        for a in actions:
            try:
                obs, reward, term, trunc, info = env.step(a)
            except Exception as exc:
                check_error(exc, {"action"})
                # Still usable: a reset and a valid step work.
                obs, info = env.reset(seed=2)
                obs, reward, term, trunc, info = env.step(valid_action(env, rng))
            assert_finite(obs, "obs")
            assert math.isfinite(reward), reward
            assert_finite(info, "info")
            if term or trunc:
                assert_finite(info["episode"], "episode record")
                env.reset(seed=3)
        env.close()


# ---- the vector env ------------------------------------------------------------------

VECTOR_SEEDS = st.one_of(
    SEEDS,
    st.lists(st.integers(min_value=0, max_value=2**64 - 1), min_size=1, max_size=5),
    st.lists(st.integers(min_value=-(2**65), max_value=2**65), min_size=1, max_size=5),
    st.lists(NUMBERS, max_size=4),
)
RESET_OPTIONS = st.one_of(
    st.none(), st.just({}),
    st.builds(lambda m: {"reset_mask": np.array(m, dtype=bool)}, st.lists(st.booleans(), max_size=5)),
    st.dictionaries(st.text(max_size=10), JUNK, max_size=2),
    st.builds(lambda m: {"reset_mask": m}, JUNK),
)


@st.composite
def batch_actions(draw, n: int):
    kind = draw(st.integers(0, 5))
    if kind == 0:
        return draw(st.lists(st.integers(0, 80), min_size=n, max_size=n))
    if kind == 1:
        return np.array(draw(st.lists(st.floats(-2, 2), min_size=2 * n, max_size=2 * n))).reshape(n, 2)
    if kind == 2:
        return draw(st.lists(NUMBERS, max_size=n + 2))
    if kind == 3:
        shape = draw(st.lists(st.integers(0, n + 1), min_size=0, max_size=3))
        return np.asarray(draw(st.lists(NUMBERS, min_size=int(np.prod(shape)),
                                        max_size=int(np.prod(shape)))),
                          dtype=np.float64).reshape(shape) if np.prod(shape) < 50 else np.zeros(3)
    if kind == 4:
        return draw(JUNK)
    return np.array(draw(st.lists(st.integers(-(2**40), 2**40), min_size=n, max_size=n)))


@fuzz(0.4)
@given(data=st.data(), cfg=env_configs(max_fields=3), n=st.integers(1, 6),
       autoreset=st.booleans(), action_type=st.sampled_from(["discrete", "continuous"]),
       seed=VECTOR_SEEDS, options=RESET_OPTIONS)
def test_vector_env_configs_seeds_options_and_actions(data, cfg, n, autoreset, action_type,
                                                       seed, options):
    env, _ = make_env(CrowdNavVectorEnv, cfg, num_envs=n, autoreset=autoreset,
                      action_type=action_type, num_threads=1)
    if env is None:
        return
    rng = np.random.default_rng(0)
    try:
        obs, info = env.reset(seed=seed, options=options)
    except Exception as exc:
        check_error(exc, {"seed", "reset_mask", "options", "step"})
        try:
            obs, info = env.reset(seed=1)
        except Exception as exc2:
            check_error(exc2, {"seed"})  # a crowded scenario
            return
    assert_finite(obs, "obs")
    for _ in range(data.draw(st.integers(0, 8))):
        actions = data.draw(batch_actions(n))
        try:
            obs, reward, _term, _trunc, info = env.step(actions)
        except Exception as exc:
            check_error(exc, {"action"})
            env.reset(seed=5)
            acts = (rng.integers(0, 81, n) if action_type == "discrete"
                    else rng.uniform(-1, 1, (n, 2)))
            obs, reward, _term, _trunc, info = env.step(acts)
        assert_finite(obs, "obs")
        assert np.isfinite(reward).all(), reward
        active = info.get("active", np.ones(n, dtype=bool))
        assert np.isfinite(info["dmin"][active]).all(), info["dmin"]
        assert np.isfinite(info["time"]).all()
        if "final_obs" in info:
            assert_finite(info["final_obs"], "final_obs")
    rec = env.pop_episode_records()
    assert_finite(rec, "records")
    env.close()


# ---- the raw BatchEnv extras -------------------------------------------------------

@fuzz(1.2)
@given(cfg=env_configs(max_fields=3), n=st.integers(1, 4), predictor=st.one_of(
           st.sampled_from(["constant_velocity", "static", "oracle"]), JUNK),
       candidates=st.one_of(st.none(), CONTINUOUS_ACTIONS,
                            st.lists(st.tuples(NUMBERS, NUMBERS), max_size=4).map(np.array)),
       safety=st.one_of(st.floats(0, 1), NUMBERS, JUNK),
       source=st.one_of(st.sampled_from(["oracle", "finite_difference"]), JUNK),
       indices=st.one_of(st.lists(st.integers(-2, 6), max_size=4), JUNK),
       idx_seeds=st.one_of(st.lists(st.integers(-2, 2**64), max_size=4), JUNK),
       capacity=st.one_of(st.none(), st.integers(-3, 10), JUNK))
def test_batch_env_extras(cfg, n, predictor, candidates, safety, source, indices, idx_seeds,
                          capacity):
    sim, _ = make_env(lambda **kw: _crowdsim.BatchEnv(kw, n, 1), cfg)
    if sim is None:
        return
    try:
        sim.reset(list(range(n)))
    except ValueError as exc:
        check_error(exc, {"seed"})  # a crowded scenario
        return

    def call(names, f, *args):
        try:
            return f(*args)
        except Exception as exc:
            check_error(exc, names)
            return None

    out = call({"predictor", "candidates"}, sim.lookahead, predictor, candidates)
    if out is not None:
        assert_finite(out, "lookahead")
    out = call({"safety_space", "source", "argument"}, sim.orca_actions, safety, source)
    if out is not None:
        assert np.isfinite(out).all(), (safety, out)
    call({"indices", "seeds"}, sim.reset_envs, indices, idx_seeds)
    call({"capacity"}, sim.set_record_capacity, capacity)
    # Still usable.
    sim.reset(list(range(n)))
    sim.step_discrete(np.zeros(n, dtype=np.int64))
    for out in sim.step_outputs():
        assert_finite(out, "step_outputs")


# ---- prl_rs.rvo2 ---------------------------------------------------------------------

SIM_METHODS = sorted(
    name for name in dir(rvo2.PyRVOSimulator)
    if not name.startswith("_") and callable(getattr(rvo2.PyRVOSimulator, name))
)


def parameters(func) -> list[str]:
    try:
        params = list(inspect.signature(func).parameters)
    except (TypeError, ValueError):
        return []
    return [p for p in params if p not in ("self", "$self")]


CTOR_PARAMS = parameters(rvo2.PyRVOSimulator)
# No dicts: a length-2 dict as a point raises KeyError (pinned below, in rvo.rs, outside
# this issue's files: test_rvo2_dict_as_a_point_is_a_type_error).
RVO_ARG = st.one_of(
    st.integers(min_value=-2, max_value=6), st.integers(min_value=-2, max_value=6),
    st.floats(min_value=-10, max_value=10), NUMBERS, JUNK.filter(lambda v: not isinstance(v, dict)),
    st.tuples(NUMBERS, NUMBERS), st.tuples(st.floats(-10, 10), st.floats(-10, 10)),
    st.lists(st.tuples(st.floats(-10, 10), st.floats(-10, 10)), max_size=5),
)
SANE_CTOR = st.tuples(
    st.floats(0.01, 1), st.floats(0, 20), st.integers(0, 10), st.floats(0.01, 10),
    st.floats(0.01, 10), st.floats(0.01, 2), st.floats(0, 3),
)


def rvo_names(func_name: str) -> set[str]:
    """What a clear error of a call to ``func_name`` may name: its parameters (either
    spelling: keyword names are being aligned with Python-RVO2), the method, or arity."""
    func = getattr(rvo2.PyRVOSimulator, func_name, rvo2.PyRVOSimulator)
    names = set(parameters(func)) | {func_name, "argument", "id", "agent", "vertex", "line"}
    return names | {n.lower() for n in names} | {
        "agentNo", "neighborNo", "vertexNo", "lineNo", "obstacle", "pos", "velocity",
        "point1", "point2", "radius", "vertices", "processObstacles",
    }


@fuzz()
@given(data=st.data(),
       ctor=st.one_of(SANE_CTOR, st.lists(RVO_ARG, min_size=6, max_size=9).map(tuple)),
       calls=st.lists(st.sampled_from(SIM_METHODS), max_size=14),
       keywords=st.dictionaries(st.sampled_from([*CTOR_PARAMS, "velocity", "bogus"]), RVO_ARG,
                                max_size=2))
def test_rvo2_arbitrary_positional_calls(data, ctor, calls, keywords):
    try:
        sim = rvo2.PyRVOSimulator(*ctor)
    except Exception as exc:
        check_error(exc, rvo_names("__init__") | set(CTOR_PARAMS))
        return
    # Keywords: tolerant (names are being aligned with Python-RVO2); only the type is checked.
    try:
        rvo2.PyRVOSimulator(*ctor[: max(0, len(ctor) - len(keywords))], **keywords)
    except Exception as exc:
        assert isinstance(exc, ALLOWED), f"{type(exc).__name__}: {exc}"
    for name in calls:
        method = getattr(sim, name)
        n = len(parameters(getattr(rvo2.PyRVOSimulator, name)))
        # Mostly the right number of arguments, so that values (not arity) are fuzzed.
        count = data.draw(st.one_of(st.just(n), st.just(n), st.just(n), st.integers(0, 8)))
        args = data.draw(st.lists(RVO_ARG, min_size=count, max_size=count))
        try:
            method(*args)
        except Exception as exc:
            check_error(exc, rvo_names(name))


@fuzz()
@given(ctor=SANE_CTOR,
       agents=st.lists(st.tuples(st.floats(-20, 20), st.floats(-20, 20)), min_size=1, max_size=12),
       prefs=st.lists(st.tuples(st.floats(-3, 3), st.floats(-3, 3)), min_size=1, max_size=12),
       obstacle=st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5)), max_size=6),
       steps=st.integers(1, 10))
def test_rvo2_sane_simulations_stay_finite(ctor, agents, prefs, obstacle, steps):
    sim = rvo2.PyRVOSimulator(*ctor)
    for p in agents:
        sim.addAgent(p)
    if len(obstacle) >= 2:
        try:
            sim.addObstacle(obstacle)
        except ValueError as exc:  # e.g. a clockwise polygon or coincident vertices
            check_error(exc, {"obstacle", "vertices", "vertex"})
    sim.processObstacles()
    for _ in range(steps):
        for i in range(len(agents)):
            sim.setAgentPrefVelocity(i, prefs[i % len(prefs)])
        sim.doStep()
    for i in range(len(agents)):
        assert all(map(math.isfinite, sim.getAgentPosition(i) + sim.getAgentVelocity(i)))
        for k in range(sim.getAgentNumORCALines(i)):
            assert all(map(math.isfinite, sim.getAgentORCALine(i, k)))


# ---- --set values of the trainer and the evaluator ----------------------------------------

from prl_rs.evaluate.config import apply_overrides, parse_sets  # noqa: E402
from prl_rs.evaluate.config import resolve_env_config as eval_resolve  # noqa: E402
from prl_rs.train.config import DEFAULTS as TRAIN_DEFAULTS  # noqa: E402
from prl_rs.train.config import build_config  # noqa: E402
from prl_rs.train.trainer import resolve_env_config as train_resolve  # noqa: E402

# TOML-ish value texts, TOML dates and over-deep nesting included (both were findings, now
# fixed in the trainer/evaluator config code; pinned below too).
VALUE_TEXT = st.one_of(
    NUMBERS.map(lambda v: repr(v) if not isinstance(v, float) or math.isfinite(v) else
                {math.inf: "inf", -math.inf: "-inf"}.get(v, "nan")),
    st.sampled_from(["true", "false", "inf", "-inf", "nan", "1e400", "[1, 2]", "[]", "[[0, 0], [1, 0]]",
                     '"circle_crossing"', "unicycle", "full", "{a = 1}", "[1, 'x']", "0x10",
                     "1_000", '""', "[[[1]]]", "9" * 40, "-0", "+5", "1979-05-27",
                     "07:32:00", "1979-05-27T07:32:00Z", "[" * 2000 + "]" * 2000]),
    st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=12)
      .filter(lambda t: not any(c.isdigit() for c in t[:1]) or "-" not in t),
)


def _train_key():
    table = st.sampled_from([*sorted(TRAIN_DEFAULTS), "nosuch"])
    return table.flatmap(lambda t: st.tuples(st.just(t), st.sampled_from(
        [*sorted(TRAIN_DEFAULTS.get(t) or DEFAULTS), "bogus"])))


@fuzz()
@given(items=st.lists(st.one_of(
    st.tuples(_train_key(), VALUE_TEXT).map(lambda kv: f"{kv[0][0]}.{kv[0][1]}={kv[1]}"),
    st.text(max_size=15)), max_size=4))
def test_trainer_set_values(items):
    try:
        cfg, _ = build_config("quick", items)
    except Exception as exc:
        names = {i.split("=", 1)[0].strip() for i in items} | {"--set", "seed"}
        check_error(exc, names | {i for i in items})
        return
    try:
        train_resolve(cfg["env"])
    except Exception as exc:
        check_error(exc, set(cfg["env"]) | {"num_humans"})


@fuzz(1.6)
@given(items=st.lists(st.one_of(
    st.tuples(st.sampled_from([*sorted(DEFAULTS), "bogus"]), VALUE_TEXT).map("=".join),
    st.text(max_size=15)), max_size=4),
    scenario=st.one_of(st.none(), st.sampled_from(ENUMS["scenario"])),
    num_humans=st.one_of(st.none(), st.integers(-2, 100)),
    observability=st.one_of(st.none(), st.sampled_from(ENUMS["observability"])),
    kinematics=st.one_of(st.none(), st.sampled_from(ENUMS["kinematics"])),
    robot_visible=st.one_of(st.none(), st.booleans()))
def test_evaluator_set_values(items, scenario, num_humans, observability, kinematics, robot_visible):
    args = Namespace(set=items, scenario=scenario, num_humans=num_humans,
                     observability=observability, kinematics=kinematics,
                     robot_visible=robot_visible)
    try:
        cfg = eval_resolve(apply_overrides({}, args))
    except Exception as exc:
        given_names = {i.split("=", 1)[0].strip() for i in items}
        check_error(exc, given_names | {"--set", "num_humans", "scenario", "config"})
        return
    assert_finite({k: v for k, v in cfg.items() if isinstance(v, float)}, "config")
    parse_sets([i for i in items if "=" in i and i.split("=", 1)[0].strip()])


# ---- findings: pinned (outside this issue's files: strict xfails until fixed) ----------------

def test_deeply_nested_set_value_is_a_value_error():
    with pytest.raises(ValueError):
        parse_sets(["obstacles=" + "[" * 2000 + "]" * 2000])


def test_trainer_date_value_names_the_key():
    cfg, _ = build_config("quick", ["env.time_step=1979-05-27"])
    with pytest.raises(TypeError, match="time_step"):
        train_resolve(cfg["env"])


@pytest.mark.xfail(strict=True, reason="crates/crowdsim-py/src/rvo.rs vec2: get_item errors "
                   "propagate, so a length-2 dict raises KeyError(0) naming no argument")
def test_rvo2_dict_as_a_point_is_a_type_error():
    sim = rvo2.PyRVOSimulator(0.25, 5.0, 5, 2.0, 2.0, 0.3, 1.0)
    with pytest.raises(TypeError, match="pos"):
        sim.addAgent({"a": 1.0, "b": 2.0})


@pytest.mark.xfail(strict=True, reason="gymnasium 1.4 PassiveEnvChecker: after a first reset "
                   "that raised, the first step fails in env_data_reuse_passive_checker (upstream)")
def test_gymnasium_checker_after_a_failed_first_reset():
    env = gymnasium.make("prl_rs/CrowdNav-v0")
    with pytest.raises(gymnasium.error.Error):
        env.reset(seed=-1)
    env.reset(seed=1)
    env.step(0)


def test_issue_13_huge_finite_circle_radius_is_refused():
    with pytest.raises(ValueError, match=r"circle_radius.*MAX_LENGTH"):
        gymnasium.make("prl_rs/CrowdNav-v0", circle_radius=1e308)


def test_non_finite_env_value_through_json_names_the_field():
    # Python's json writes Infinity, which JSON lacks: the error names the key anyway.
    with pytest.raises(ValueError, match="circle_radius"):
        _crowdsim.normalize_config(json.dumps({"circle_radius": math.inf}))


# Found by the long profile (2026-12-15, 1.08M cases): vertices 1e-225 apart, whose edge
# length underflows, gave NaN agent positions in prl_rs.rvo2 (as in RVO2). Now refused.
UNDERFLOWING_POLYGON = [(0.0, -1.0), (0.0, -1.9446459605326587e-225),
                        (-1.951897644830838e-292, 0.0)]


def test_obstacle_edge_whose_length_underflows_is_refused():
    sim = rvo2.PyRVOSimulator(1.0, 0.0, 0, 1.0, 1.0, 1.0, 1.0)
    sim.addAgent((1.0, 0.0))
    with pytest.raises(ValueError, match="too close to the next vertex"):
        sim.addObstacle(UNDERFLOWING_POLYGON)
    sim.processObstacles()
    for _ in range(3):
        sim.setAgentPrefVelocity(0, (-1.0, 1.0))
        sim.doStep()
    assert all(map(math.isfinite, sim.getAgentPosition(0) + sim.getAgentVelocity(0)))
    with pytest.raises(ValueError, match=r"obstacles\[0\].*too close"):
        _crowdsim.normalize_config(json.dumps({"obstacles": [[list(v) for v in UNDERFLOWING_POLYGON]]}))

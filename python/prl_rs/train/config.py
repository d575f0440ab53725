"""Trainer configuration: defaults, TOML files, ``--set`` overrides, validation.

A config is a dict of tables. ``[env]`` is the simulator's EnvConfig
(docs/interfaces.md) and is validated by Rust; every other table is defined
here by its defaults, and a key that is not in the defaults is rejected with
its dotted name. Values must have the type of their default (an int is
accepted where a float is expected).
"""

from __future__ import annotations

import copy
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from prl_rs.evaluate.config import parse_value  # the evaluator's --set reads values alike
from prl_rs.evaluate.runner import DEFAULT_CASES, TEST_SEED_OFFSET
from prl_rs.policies.agent import VALUE_STATES

# The paper's protocol where it speaks, CrowdNav's where it is silent
# (docs/design.md, "Training protocol").
DEFAULTS: dict[str, Any] = {
    "env": {},
    "train": {
        "seed": 0,
        "gamma": 0.9,
        "parallel_envs": 32,  # episodes per synchronous rollout round
        "train_seed_start": 2000,  # CrowdNav: training episodes use seeds 2000, 2001, ...
        "torch_threads": 2,
        "sim_threads": 2,
        # Candidate scoring (rollouts, validation) and TD-target passes run at 1 or
        # torch_threads threads, whichever a running timing finds faster
        # (train/threads.py): two OpenMP threads collapse on a busy machine. Speed
        # only: the result is the same either way.
        "adaptive_threads": True,
        # Only with rl.replay_timeouts: bootstrap a timeout's last step from V(next)
        # instead of treating it as terminal (CrowdNav never stores timeouts at all).
        "bootstrap_on_timeout": False,
        "checkpoint_every_rounds": 1,
        # Cached replay features and per-round TD targets (the same function as the
        # per-step path, in another floating-point order; docs/benchmarks.md).
        "fast_updates": True,
        # fast_updates: threads that each take a slice of every batch (one torch thread
        # each); part of the result (the gradient is summed in slice order), unlike
        # torch_threads, which only sets the speed of rollouts.
        "grad_workers": 2,
        "stop_after_rounds": 0,  # > 0: stop (with a checkpoint) after this many RL rounds
        "progress": True,
    },
    "il": {
        "episodes": 2000,  # paper (CrowdNav 3000)
        "parallel_envs": 100,
        "safety_space": 0.15,  # CrowdNav's ORCA demonstrator
        # The demonstrator sees human velocities only as finite differences of the
        # observed positions (partial observability); "oracle" = CrowdNav's true ones.
        "source": "finite_difference",
        "epochs": 50,
        "lr": 0.01,
        "momentum": 0.9,
        "batch_size": 100,
        "checkpoint_every_epochs": 5,  # also one right after the demonstrations
    },
    "rl": {
        "episodes": 4000,  # paper (CrowdNav 10000)
        "lr": 0.001,
        "momentum": 0.9,
        "batch_size": 100,
        "updates_per_episode": 10,  # CrowdNav 100; see docs/design.md
        "replay_capacity": 100000,
        "target_update_episodes": 50,
        "epsilon_start": 0.5,
        "epsilon_end": 0.01,  # paper (CrowdNav 0.1)
        "epsilon_decay_episodes": 4000,
        "predictor": "constant_velocity",
        # CrowdNav's explorer stores an episode only if it ended in success or
        # collision (imitation and RL alike); true also stores timeouts (our
        # rule before 2026-12-15, kept measurable; docs/design.md).
        "replay_timeouts": False,
        # The states the value is learned on (docs/design.md, "Learning on the lookahead's
        # states"): "observed" (CrowdNav) learns V on observed next states and queries it
        # on the lookahead's candidates; "lookahead" learns it on the candidate kind of
        # state; "afterstate" learns the candidates' values with the move's own reward
        # in them (both rl.predictor = "static" only; stored in config.toml only when set).
        "value_states": "observed",
    },
    "validation": {
        "every_episodes": 1000,
        "episodes": 100,
        "seed_start": 0,  # CrowdNav: validation case j uses seed j
    },
    "cadrl": {"mlp_dims": [150, 100, 100, 1]},
    "lstm_rl": {"lstm_hidden": 50, "mlp_dims": [150, 100, 100, 1]},
    "sarl": {
        "mlp1_dims": [150, 100],
        "mlp2_dims": [100, 50],
        "attention_dims": [100, 100, 1],
        "mlp3_dims": [150, 100, 100, 1],
    },
    "prl": {
        "history": 4,
        "encoder_dims": [150, 100],
        "pooling": "attention",
        "pool_attention_dims": [100, 1],
        "lstm_hidden": 64,
        "attention_dims": [64, 1],
        "decision_dims": [150, 100, 100, 1],
        # What the value head reads besides the belief: "joint", the newest frame's
        # encoding too (the paper's Q = V(S_t, b_t)), or "belief" (ours: policies/prl.py).
        # Written to a run's config.toml only with "belief".
        "decision_input": "joint",
    },
    # Ours, beyond the paper: a belief per human (docs/design.md, "A per-human belief").
    # history and hidden as P-RL's history and lstm_hidden, embed_dims as its MLP1
    # (= SARL's mlp1), attention_dims and decision_dims as SARL's attention and mlp3.
    "belief": {
        "history": 4,
        "embed_dims": [150, 100],
        "cell": "gru",
        "hidden": 64,
        "attention_dims": [100, 100, 1],
        "decision_dims": [150, 100, 100, 1],
        # Where a state's newest frame (a lookahead's candidate) goes: "track", the
        # last step of every human's track, or "beside": tracks of the k-1 frames before
        # it, joined to its pair features by the combine_dims MLP (policies/belief.py).
        # Both written to a run's config.toml only with "beside".
        "newest_frame": "track",
        "combine_dims": [150, 100],
        # Weight of the motion head's loss (each human's observed velocity over the
        # coming step, from its per-human vector; policies/belief.py, train/motion.py)
        # beside the TD error; 0: no head. Both written to config.toml only when > 0.
        "motion_loss": 0.0,
        "motion_dims": [100, 2],
        # The axes a track's frames show the humans in: "frame" (each its own), or
        # "last" (the track's last frame's; "beside" only; policies/belief.py).
        # Written to config.toml only when "last".
        "track_axes": "frame",
    },
    # Ours: the learned track predictor of rl.predictor = "learned" (docs/design.md,
    # "A learned predictor"), fitted to the imitation demonstrations' observed frames
    # after they are recorded (or read from `path`, a file of python -m prl_rs.predict).
    # Written to a run's config.toml only with rl.predictor = "learned".
    "predictor": {
        "history": 4,  # frames of each human's track (P-RL's history)
        "hidden_dims": [64, 64],
        "epochs": 10,
        "lr": 0.001,  # Adam
        "batch_size": 256,
        "heldout": 0.1,  # fraction of the demonstrations (the last ones) kept out of the fit
        "path": "",  # a trained predictor file instead of fitting one
    },
}

# Settings that only steer a run, not its result: they may differ on --resume.
RUN_CONTROL = {"train.stop_after_rounds", "train.progress", "train.checkpoint_every_rounds",
               "il.checkpoint_every_epochs", "train.adaptive_threads"}

SHIPPED = ("paper", "quick", "crowdnav")
PREDICTORS = ("constant_velocity", "static", "oracle", "learned", "motion")
BELIEF_CELLS = ("gru", "lstm")  # prl_rs.policies.belief.CELLS (not imported: it needs torch)
BELIEF_NEWEST_FRAME = ("track", "beside")  # prl_rs.policies.belief.NEWEST_FRAME
BELIEF_TRACK_AXES = ("frame", "last")  # prl_rs.policies.belief.TRACK_AXES
PRL_DECISION_INPUTS = ("joint", "belief")  # prl_rs.policies.prl.DECISION_INPUTS


def _type_ok(value: Any, default: Any) -> bool:
    if isinstance(default, bool):
        return isinstance(value, bool)
    if isinstance(default, int):
        return isinstance(value, int) and not isinstance(value, bool)
    if isinstance(default, float):
        return isinstance(value, int | float) and not isinstance(value, bool)
    if isinstance(default, str):
        return isinstance(value, str)
    if isinstance(default, list):
        return isinstance(value, list) and all(
            isinstance(v, int) and not isinstance(v, bool) for v in value
        )
    return False


def merge(base: dict[str, Any], update: dict[str, Any], source: str) -> dict[str, Any]:
    """Deep-merge ``update`` into a copy of ``base``, rejecting unknown keys and bad types."""
    out = copy.deepcopy(base)
    for table, values in update.items():
        if table not in DEFAULTS:
            known = sorted(DEFAULTS)
            raise ValueError(f"{source}: unknown config table [{table}] (known: {known})")
        if not isinstance(values, dict):
            raise ValueError(f"{source}: [{table}] must be a table")
        for key, value in values.items():
            name = f"{table}.{key}"
            if table != "env":
                if key not in DEFAULTS[table]:
                    raise ValueError(f"{source}: unknown config key {name!r}")
                default = DEFAULTS[table][key]
                if not _type_ok(value, default):
                    raise ValueError(
                        f"{source}: {name} must be of type {type(default).__name__} "
                        f"(like {default!r}), got {value!r}"
                    )
                if isinstance(default, float):
                    value = float(value)
            out[table][key] = copy.deepcopy(value)
    return out


def read_toml(path: str | Path) -> dict[str, Any]:
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: invalid TOML: {exc}") from None


def load_named(name: str) -> tuple[dict[str, Any], str]:
    """A shipped config by name (``paper``, ``quick``) or a TOML file path."""
    if name in SHIPPED:
        text = resources.files("prl_rs.configs").joinpath(f"{name}.toml").read_text()
        return tomllib.loads(text), name
    path = Path(name)
    if not path.is_file():
        raise ValueError(f"--config: {name!r} is neither a shipped config {SHIPPED} nor a file")
    return read_toml(path), path.stem


def parse_set(item: str) -> dict[str, Any]:
    """``table.key=value`` (value in TOML syntax; a bare word is a string) -> nested dict."""
    if "=" not in item:
        raise ValueError(f"--set {item!r}: expected table.key=value")
    name, text = item.split("=", 1)
    parts = name.strip().split(".")
    if len(parts) != 2 or not all(parts):
        raise ValueError(f"--set {item!r}: the key must be table.key, e.g. rl.episodes")
    return {parts[0]: {parts[1]: parse_value(text.strip())}}


def validate(cfg: dict[str, Any]) -> None:
    """Range checks that types alone do not catch; raises ValueError naming the key."""

    def positive(name: str) -> None:
        table, key = name.split(".")
        if not cfg[table][key] > 0:
            raise ValueError(f"{name} must be > 0, got {cfg[table][key]!r}")

    def non_negative(name: str) -> None:
        table, key = name.split(".")
        if cfg[table][key] < 0:
            raise ValueError(f"{name} must be >= 0, got {cfg[table][key]!r}")

    for name in (
        "train.parallel_envs", "train.torch_threads", "train.checkpoint_every_rounds",
        "train.grad_workers",
        "il.parallel_envs", "il.checkpoint_every_epochs", "il.lr", "il.batch_size", "rl.lr", "rl.batch_size",
        "rl.replay_capacity", "rl.target_update_episodes", "validation.episodes",
        "prl.history", "prl.lstm_hidden", "lstm_rl.lstm_hidden", "belief.history", "belief.hidden",
    ):
        positive(name)
    for name in (
        "train.seed", "train.train_seed_start", "train.sim_threads", "train.stop_after_rounds",
        "il.episodes", "il.epochs", "il.safety_space", "rl.episodes", "rl.updates_per_episode",
        "rl.epsilon_decay_episodes", "validation.every_episodes", "validation.seed_start",
        "il.momentum", "rl.momentum",
    ):
        non_negative(name)
    if not 0.0 < cfg["train"]["gamma"] <= 1.0:
        raise ValueError(f"train.gamma must be in (0, 1], got {cfg['train']['gamma']!r}")
    for key in ("epsilon_start", "epsilon_end"):
        if not 0.0 <= cfg["rl"][key] <= 1.0:
            raise ValueError(f"rl.{key} must be in [0, 1], got {cfg['rl'][key]!r}")
    if cfg["rl"]["predictor"] not in PREDICTORS:
        got = cfg["rl"]["predictor"]
        raise ValueError(f"rl.predictor must be one of {PREDICTORS}, got {got!r}")
    check_predictor(cfg)
    check_value_states(cfg)
    if cfg["belief"]["cell"] not in BELIEF_CELLS:
        got = cfg["belief"]["cell"]
        raise ValueError(f"belief.cell must be one of {BELIEF_CELLS}, got {got!r}")
    if cfg["prl"]["decision_input"] not in PRL_DECISION_INPUTS:
        got = cfg["prl"]["decision_input"]
        raise ValueError(f"prl.decision_input must be one of {PRL_DECISION_INPUTS}, got {got!r}")
    if cfg["belief"]["newest_frame"] not in BELIEF_NEWEST_FRAME:
        got = cfg["belief"]["newest_frame"]
        raise ValueError(f"belief.newest_frame must be one of {BELIEF_NEWEST_FRAME}, "
                         f"got {got!r}")
    if cfg["belief"]["newest_frame"] == "beside" and cfg["belief"]["history"] < 2:
        raise ValueError("belief.history must be >= 2 with belief.newest_frame = 'beside', "
                         f"got {cfg['belief']['history']}")
    check_motion_loss(cfg)
    if cfg["belief"]["track_axes"] not in BELIEF_TRACK_AXES:
        got = cfg["belief"]["track_axes"]
        raise ValueError(f"belief.track_axes must be one of {BELIEF_TRACK_AXES}, got {got!r}")
    if cfg["belief"]["track_axes"] == "last" and cfg["belief"]["newest_frame"] != "beside":
        raise ValueError("belief.track_axes = 'last' needs belief.newest_frame = 'beside' "
                         "(with 'track' a track's last frame is each candidate's own)")
    if cfg["il"]["source"] not in ("oracle", "finite_difference"):
        got = cfg["il"]["source"]
        raise ValueError(f"il.source must be 'oracle' or 'finite_difference', got {got!r}")
    if cfg["train"]["bootstrap_on_timeout"] and not cfg["rl"]["replay_timeouts"]:
        raise ValueError("train.bootstrap_on_timeout = true needs rl.replay_timeouts = true "
                         "(under CrowdNav's rule no timeout reaches the replay memory)")
    check_seed_ranges(cfg)


def check_motion_loss(cfg: dict[str, Any]) -> None:
    weight = cfg["belief"]["motion_loss"]
    if not (weight >= 0 and math.isfinite(weight)):
        raise ValueError(f"belief.motion_loss must be a finite number >= 0, got {weight!r}")
    if weight == 0:
        if cfg["rl"]["predictor"] == "motion":
            raise ValueError("rl.predictor = 'motion' moves the humans by Belief-RL's motion "
                             "head: it needs belief.motion_loss > 0 (got 0)")
        return
    dims = cfg["belief"]["motion_dims"]
    if not dims or dims[-1] != 2 or any(d < 1 for d in dims):
        raise ValueError(f"belief.motion_dims must be positive widths ending with 2 (a velocity), "
                         f"got {dims!r}")
    if cfg["env"].get("shuffle_humans", False):
        # A target differences row i of two frames: with shuffled rows, two humans.
        raise ValueError("belief.motion_loss > 0 needs the humans' rows kept "
                         "(env.shuffle_humans = false): a target pairs row i of two frames")
    if cfg["rl"]["value_states"] == "lookahead":
        # The targets are the velocities after a state's last observed crowd; a lookahead
        # state's newest slot shows the crowd of the frame before, so its coming step is past.
        raise ValueError("belief.motion_loss > 0 needs rl.value_states = 'observed' or "
                         f"'afterstate', got {cfg['rl']['value_states']!r}")


def check_value_states(cfg: dict[str, Any]) -> None:
    got = cfg["rl"]["value_states"]
    if got not in VALUE_STATES:
        raise ValueError(f"rl.value_states must be one of {VALUE_STATES}, got {got!r}")
    if got != "observed" and cfg["rl"]["predictor"] != "static":
        # Only the static candidate (the robot's next state, the humans as last observed)
        # can be rebuilt exactly from the replay's frames.
        raise ValueError(f"rl.value_states = {got!r} needs rl.predictor = 'static', got "
                         f"{cfg['rl']['predictor']!r}")
    if got == "afterstate" and cfg["train"]["bootstrap_on_timeout"]:
        # A timeout's last afterstate would bootstrap from a move never made.
        raise ValueError("rl.value_states = 'afterstate' cannot bootstrap timeouts "
                         "(train.bootstrap_on_timeout = true)")


def check_predictor(cfg: dict[str, Any]) -> None:
    """The [predictor] table: used only by rl.predictor = "learned", which needs either
    demonstrations to fit it to or a predictor file."""
    pc, defaults = cfg["predictor"], DEFAULTS["predictor"]
    if cfg["rl"]["predictor"] != "learned":
        changed = [f"predictor.{k}" for k in defaults if pc[k] != defaults[k]]
        if changed:
            raise ValueError(f"{', '.join(changed)}: the [predictor] table is used only with "
                             f"rl.predictor = 'learned', got {cfg['rl']['predictor']!r}")
        return
    if pc["history"] < 2:
        raise ValueError(f"predictor.history must be >= 2 (a track needs two frames), "
                         f"got {pc['history']!r}")
    if not pc["hidden_dims"] or min(pc["hidden_dims"]) < 1:
        raise ValueError(f"predictor.hidden_dims must be a non-empty list of widths >= 1, "
                         f"got {pc['hidden_dims']!r}")
    for key in ("epochs", "lr", "batch_size"):
        if not pc[key] > 0:
            raise ValueError(f"predictor.{key} must be > 0, got {pc[key]!r}")
    if not 0.0 <= pc["heldout"] < 1.0:
        raise ValueError(f"predictor.heldout must be in [0, 1), got {pc['heldout']!r}")
    if pc["path"]:
        if not Path(pc["path"]).is_file():
            raise ValueError(f"predictor.path: {pc['path']!r} is not a file "
                             "(train one with python -m prl_rs.predict)")
    elif cfg["il"]["episodes"] < 1:
        raise ValueError("rl.predictor = 'learned' is fitted to the imitation demonstrations: "
                         "il.episodes must be >= 1, or give predictor.path")


def stored(cfg: dict[str, Any]) -> dict[str, Any]:
    """The config as a run's config.toml holds it: without the [predictor] table unless
    rl.predictor = "learned", without rl.value_states while "observed", without
    belief.newest_frame and belief.combine_dims while "track", without
    belief.motion_loss and belief.motion_dims while 0, without belief.track_axes
    while "frame" and without
    prl.decision_input while "joint", so that every other run's config (and identity
    digest) reads as it did before they existed."""
    out = dict(cfg)
    if out.get("prl", {}).get("decision_input") == "joint":
        out["prl"] = {k: v for k, v in out["prl"].items() if k != "decision_input"}
    if out.get("rl", {}).get("value_states") == "observed":
        out["rl"] = {k: v for k, v in out["rl"].items() if k != "value_states"}
    if out.get("belief", {}).get("newest_frame") == "track":
        out["belief"] = {k: v for k, v in out["belief"].items()
                         if k not in ("newest_frame", "combine_dims")}
    if out.get("belief", {}).get("track_axes") == "frame":
        out["belief"] = {k: v for k, v in out["belief"].items() if k != "track_axes"}
    if out.get("belief", {}).get("motion_loss") == 0:
        out["belief"] = {k: v for k, v in out["belief"].items()
                         if k not in ("motion_loss", "motion_dims")}
    if out.get("rl", {}).get("predictor") != "learned":
        out.pop("predictor", None)
    return out


def seed_ranges(cfg: dict[str, Any]) -> dict[str, range]:
    """The seeds a run draws its episodes from, by the config keys that set them."""
    tc, il, rl, val = cfg["train"], cfg["il"], cfg["rl"], cfg["validation"]
    start = tc["train_seed_start"]
    ranges = {
        "train.train_seed_start + il.episodes": range(start, start + il["episodes"]),
        "train.train_seed_start + il.episodes + rl.episodes": range(
            start + il["episodes"], start + il["episodes"] + rl["episodes"]),
    }
    if val["every_episodes"]:
        ranges["validation.seed_start + validation.episodes"] = range(
            val["seed_start"], val["seed_start"] + val["episodes"])
    return ranges


def training_seeds(cfg: dict[str, Any]) -> range:
    """Seeds of the episodes a run learned from (imitation, then RL)."""
    start = cfg["train"]["train_seed_start"]
    return range(start, start + cfg["il"]["episodes"] + cfg["rl"]["episodes"])


TEST_SEEDS = range(TEST_SEED_OFFSET, TEST_SEED_OFFSET + DEFAULT_CASES)


def _overlap(a: range, b: range) -> range:
    return range(max(a.start, b.start), min(a.stop, b.stop))


def check_seed_ranges(cfg: dict[str, Any]) -> None:
    """No training or validation episode may use a test seed (1000..1499), and
    validation may not reuse training seeds: a ValueError names the keys."""
    ranges = seed_ranges(cfg)
    for name, seeds in ranges.items():
        both = _overlap(seeds, TEST_SEEDS)
        if len(both):
            raise ValueError(
                f"{name} covers seeds {seeds.start}..{seeds.stop - 1}, which overlap the test "
                f"cases' seeds {TEST_SEEDS.start}..{TEST_SEEDS.stop - 1} (at "
                f"{both.start}..{both.stop - 1}): move it (CrowdNav: training from 2000, "
                "validation from 0)")
    val = ranges.get("validation.seed_start + validation.episodes")
    if val is not None:
        both = _overlap(val, training_seeds(cfg))
        if len(both):
            raise ValueError(
                f"validation.seed_start + validation.episodes covers seeds "
                f"{val.start}..{val.stop - 1}, which overlap the training seeds "
                f"(train.train_seed_start + il.episodes + rl.episodes) at "
                f"{both.start}..{both.stop - 1}")


def build_config(
    name: str = "paper", sets: list[str] | None = None, seed: int | None = None
) -> tuple[dict[str, Any], str]:
    """Defaults <- config file <- --set overrides <- --seed. Returns (config, config name)."""
    data, label = load_named(name)
    cfg = merge(DEFAULTS, data, label)
    for item in sets or []:
        cfg = merge(cfg, parse_set(item), f"--set {item}")
    if seed is not None:
        cfg = merge(cfg, {"train": {"seed": seed}}, "--seed")
    validate(cfg)
    return cfg, label


def resume_differences(saved: dict[str, Any], cfg: dict[str, Any],
                       ignore: set[str] = frozenset()) -> list[str]:
    """Keys in which a run's config.toml (``saved``, without its [policy]) differs from what
    the trainer writes for ``cfg`` (its env resolved) that --resume refuses, less ``ignore``:
    all but RUN_CONTROL and rl.episodes (which only --extend may raise, checked on its own)."""
    return differences(saved, stored(cfg), RUN_CONTROL | {"rl.episodes"} | set(ignore))


def differences(a: dict[str, Any], b: dict[str, Any], ignore: set[str]) -> list[str]:
    """Dotted keys whose values differ between two configs."""
    out = []
    for table in sorted(set(a) | set(b)):
        ta, tb = a.get(table, {}), b.get(table, {})
        for key in sorted(set(ta) | set(tb)):
            name = f"{table}.{key}"
            if name not in ignore and ta.get(key) != tb.get(key):
                out.append(name)
    return out

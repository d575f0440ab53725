"""A sweep file (TOML) -> the list of trials and the evaluation sets.

A sweep file has a shared trainer config, training seeds, config overrides
for every trial, one or more ``[[grid]]`` blocks (each the product of its
policies x predictors x observability x seeds x overrides; the sweep is the
union of the blocks) and named evaluation sets (``[eval]``: name -> list of
``python -m prl_rs.evaluate`` flags). docs/sweeps.md describes every key.

Everything is checked here, before any training starts: a bad key, value or
evaluator flag is a ValueError naming it, not a failure hours into a sweep.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import itertools
import json
import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

SHIPPED_DIR = "prl_rs.sweeps"
TOP_KEYS = ("name", "config", "seeds", "order", "overrides", "grid", "eval")
# The order trials run in: the blocks' order (seeds innermost), or every block's
# lowest seed before any block's next one, so that a sweep spread over sessions
# gives each row a first seed early. Run order only: sweep.json does not keep it.
ORDERS = ("blocks", "seeds")
GRID_KEYS = ("policies", "predictors", "observability", "seeds", "overrides")
# Keys a sweep sets itself: an override may not set them.
RESERVED = {
    "rl.predictor": "a grid axis: use predictors = [...] in [[grid]]",
    "env.observability": "a grid axis: use observability = [...] in [[grid]]",
    "train.seed": "a grid axis: use seeds = [...]",
    "train.torch_threads": "set by the sweep from each trial's CPU share",
    "train.sim_threads": "set by the sweep from each trial's CPU share",
    "train.progress": "set by the sweep (trials run without a live display)",
    "train.stop_after_rounds": "a trial must train to the end before it is evaluated",
}
# Evaluator flags the sweep passes itself (namespace attribute -> its default).
EVAL_OWNED = {"run": None, "policy": None, "compare": None, "render": None, "out": None,
              "threads": 0, "torch_threads": 0}
NAME_RE = re.compile(r"^[A-Za-z0-9_-][A-Za-z0-9._-]*$")  # names a directory


@dataclass(frozen=True)
class Trial:
    """One grid point: a training run and its evaluations."""

    id: str
    policy: str
    predictor: str
    observability: str
    seed: int
    overrides: dict[str, Any]  # dotted config key -> value (shared + grid-block overrides)
    label: str  # the grid block's overrides, as shown in tables ("" for none)
    config: str  # a shipped config name or an absolute path
    il_source: str
    rl_episodes: int = 0  # the trainer's rl.episodes for this trial (config or override)
    parallel_envs: int = 0  # its train.parallel_envs: episodes per RL round

    @property
    def group(self) -> tuple[str, str, str, str]:
        """The grid point without the seed: the rows that pool seeds."""
        return (self.policy, self.predictor, self.observability, self.label)

    def warm_start_key(self) -> tuple:
        """Everything that shapes the run but rl.episodes: trials with the same key
        train alike up to the shorter one's length (``warm_start_sources``)."""
        rest = {k: v for k, v in self.overrides.items() if k != "rl.episodes"}
        return (self.policy, self.predictor, self.observability, self.seed, self.config,
                self.il_source, json.dumps(rest, sort_keys=True, default=str))

    def train_sets(self) -> list[str]:
        """--set items of the training command (the thread counts are added per run)."""
        items = {"rl.predictor": self.predictor, "env.observability": self.observability,
                 **self.overrides}
        return [f"{k}={toml_value(v)}" for k, v in items.items()]

    def record(self) -> dict[str, Any]:
        return {"policy": self.policy, "predictor": self.predictor,
                "observability": self.observability, "seed": self.seed,
                "overrides": self.overrides, "label": self.label, "config": self.config,
                "il_source": self.il_source}


@dataclass
class Sweep:
    name: str
    config: str
    trials: list[Trial]
    evals: dict[str, list[str]]
    source: str = ""  # the sweep file's text, copied into the sweep dir for reference
    config_sha256: str | None = None  # of a config given as a file (None: shipped)

    def record(self) -> dict[str, Any]:
        """What sweep.json keeps: a rerun must plan exactly this."""
        return {
            "format": 1,
            "name": self.name,
            "config": self.config,
            "config_sha256": self.config_sha256,
            "eval": self.evals,
            "trials": {t.id: t.record() for t in self.trials},
        }


def trainable_policies() -> tuple[str, ...]:
    """Policies with a network table in the trainer's config: prl_rs.policies.POLICIES
    says the same but imports torch, seconds at every sweep start."""
    from prl_rs.evaluate.config import METHOD_NAMES
    from prl_rs.train.config import DEFAULTS

    return tuple(p for p in DEFAULTS if p in METHOD_NAMES)


def toml_value(v: Any) -> str:
    """A value in TOML syntax, as the trainer's --set reads it back."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)  # a JSON string is a TOML basic string
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        inner = ", ".join(f"{json.dumps(k)} = {toml_value(x)}" for k, x in v.items())
        return "{ " + inner + " }"
    raise ValueError(f"cannot pass {v!r} ({type(v).__name__}) as a config value")


def locate(name: str) -> Path:
    """A sweep file path, or the name of a shipped one (python/prl_rs/sweeps/NAME.toml)."""
    path = Path(name)
    if path.is_file():
        return path
    shipped = resources.files(SHIPPED_DIR).joinpath(f"{name}.toml")
    if path.suffix == "" and shipped.is_file():
        return Path(str(shipped))
    names = sorted(p.name.removesuffix(".toml") for p in resources.files(SHIPPED_DIR).iterdir()
                   if p.name.endswith(".toml"))
    raise ValueError(f"sweep {name!r} is neither a file nor a shipped sweep {names}")


def load(name: str) -> Sweep:
    path = locate(name)
    text = path.read_text()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: invalid TOML: {exc}") from None
    sweep = parse(data, base_dir=path.parent, default_name=path.stem)
    sweep.source = text
    return sweep


def _unknown(keys, known, where: str) -> None:
    bad = sorted(set(keys) - set(known))
    if bad:
        raise ValueError(f"{where}: unknown key(s) {bad} (known: {list(known)})")


def _str_list(value: Any, where: str, allowed: tuple[str, ...] | None = None) -> list[str]:
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise ValueError(f"{where} must be a non-empty list of strings, got {value!r}")
    if allowed is not None:
        bad = [v for v in value if v not in allowed]
        if bad:
            raise ValueError(f"{where}: {bad} not among {list(allowed)}")
    return list(dict.fromkeys(value))


def _seeds(value: Any, where: str) -> list[int]:
    ok = isinstance(value, list) and value and all(
        isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in value)
    if not ok:
        raise ValueError(f"{where} must be a non-empty list of non-negative integers, "
                         f"got {value!r}")
    return list(dict.fromkeys(value))


def flatten_overrides(value: Any, where: str) -> dict[str, Any]:
    """``{rl = {lr = 0.01}}`` or ``{"rl.lr" = 0.01}`` -> ``{"rl.lr": 0.01}``."""
    if not isinstance(value, dict):
        raise ValueError(f"{where} must be a table of config overrides, got {value!r}")
    out: dict[str, Any] = {}
    for key, v in value.items():
        if "." in key:
            items = [(key, v)]
        elif isinstance(v, dict):
            items = [(f"{key}.{k}", x) for k, x in v.items()]
        else:
            raise ValueError(f"{where}: {key!r} must be table.key (e.g. \"rl.lr\") or a table")
        for name, x in items:
            if name.count(".") != 1 or not all(name.split(".")):
                raise ValueError(f"{where}: {name!r} must be table.key, e.g. rl.lr")
            if name in RESERVED:
                raise ValueError(f"{where}: {name!r} cannot be overridden: {RESERVED[name]}")
            out[name] = x
    return dict(sorted(out.items()))


def _label(overrides: dict[str, Any]) -> str:
    return ", ".join(f"{k}={toml_value(v)}" for k, v in overrides.items())


def _slug(overrides: dict[str, Any]) -> str:
    """A dir-name-safe form of a grid block's overrides (a hash when it would be long)."""
    if not overrides:
        return ""
    text = "+".join(f"{k}={v if isinstance(v, str) else toml_value(v)}"
                    for k, v in overrides.items())
    slug = re.sub(r"[^A-Za-z0-9.=+_-]", "", text)
    if len(slug) > 48 or slug != text:  # lists, spaces, long: a short hash instead
        slug = "o" + hashlib.sha1(text.encode()).hexdigest()[:8]
    return "-" + slug


def _check_eval_flags(name: str, flags: list[str]) -> None:
    """Parse them as the evaluator will, so a typo fails now rather than after training."""
    from prl_rs.evaluate.cli import build_parser

    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            ns = build_parser().parse_args(["--run", "RUN", *flags])
    except SystemExit:
        lines = err.getvalue().strip().splitlines()
        raise ValueError(f"eval.{name}: {lines[-1] if lines else 'bad flags'} "
                         f"(flags {flags})") from None
    for attr, default in EVAL_OWNED.items():
        value = getattr(ns, attr, default)  # an evaluator of before a flag lacks it
        if (value != [Path("RUN")]) if attr == "run" else (value != default):
            flag = "--" + attr.replace("_", "-")
            raise ValueError(f"eval.{name}: {flag} is set by the sweep; drop it from {flags}")


def _evals(value: Any) -> dict[str, list[str]]:
    if value is None:
        return {"test": []}
    if not isinstance(value, dict) or not value:
        raise ValueError("[eval] must be a table: set name -> list of evaluator flags")
    out = {}
    for name, flags in value.items():
        if not NAME_RE.match(name):
            raise ValueError(f"eval set name {name!r}: use letters, digits, '.', '_' and '-' "
                             "only (it names the eval-<set> dir)")
        if not isinstance(flags, list) or not all(isinstance(f, str) for f in flags):
            raise ValueError(f"eval.{name} must be a list of evaluator flags (strings), "
                             f"e.g. [\"--num-humans\", \"10\"]; got {flags!r}")
        _check_eval_flags(name, flags)
        out[name] = list(flags)
    return out


def parse(data: dict[str, Any], base_dir: Path = Path("."), default_name: str = "sweep") -> Sweep:
    from prl_rs.evaluate.config import resolve_env_config
    from prl_rs.train.config import PREDICTORS, SHIPPED, build_config

    policies_known = trainable_policies()

    _unknown(data, TOP_KEYS, "sweep file")
    name = data.get("name", default_name)
    if not isinstance(name, str) or not NAME_RE.match(name):
        raise ValueError(f"name {name!r}: use letters, digits, '.', '_' and '-' only (it "
                         "names the sweep dir)")
    config = data.get("config", "paper")
    if not isinstance(config, str):
        raise ValueError(f"config must be a shipped config name {SHIPPED} or a path, "
                         f"got {config!r}")
    config_sha = None
    if config not in SHIPPED:
        path = (base_dir / config).resolve()
        if not path.is_file():
            raise ValueError(f"config: {config!r} is neither a shipped config {SHIPPED} "
                             f"nor a file (relative to {base_dir})")
        config, config_sha = str(path), hashlib.sha256(path.read_bytes()).hexdigest()
    seeds = _seeds(data.get("seeds", [0]), "seeds")
    shared = flatten_overrides(data.get("overrides", {}), "[overrides]")
    blocks = data.get("grid")
    if not isinstance(blocks, list) or not blocks:
        raise ValueError("the sweep needs at least one [[grid]] block "
                         "(policies = [...], predictors = [...], ...)")
    evals = _evals(data.get("eval"))

    trials: dict[str, Trial] = {}
    for i, block in enumerate(blocks):
        where = f"grid[{i}]"
        if not isinstance(block, dict):
            raise ValueError(f"{where} must be a table")
        _unknown(block, GRID_KEYS, where)
        if "policies" not in block:
            raise ValueError(f"{where}: policies = [...] is required "
                             f"(one of {list(policies_known)})")
        policies = _str_list(block["policies"], f"{where}.policies", policies_known)
        # Omitted axes take the config's value (None here, resolved below).
        predictors = (_str_list(block["predictors"], f"{where}.predictors", PREDICTORS)
                      if "predictors" in block else [None])
        observabilities = (_str_list(block["observability"], f"{where}.observability",
                                     ("partial", "full"))
                           if "observability" in block else [None])
        block_seeds = _seeds(block["seeds"], f"{where}.seeds") if "seeds" in block else seeds
        variants = block.get("overrides", [{}])
        if not isinstance(variants, list) or not variants:
            raise ValueError(f"{where}.overrides must be a non-empty list of tables, "
                             f"e.g. [{{}}, {{\"rl.lr\" = 0.01}}]")
        variants = [flatten_overrides(v, f"{where}.overrides[{j}]")
                    for j, v in enumerate(variants)]
        for policy, predictor, obs, own, seed in itertools.product(
                policies, predictors, observabilities, variants, block_seeds):
            t = _trial(config, policy, predictor, obs, seed, shared, own, build_config,
                       resolve_env_config, where)
            if trials.get(t.id, t) != t:
                raise ValueError(f"{where}: two different trials are both named {t.id!r}; "
                                 "rename an override")
            trials[t.id] = t
    order = data.get("order", "blocks")
    if order not in ORDERS:
        raise ValueError(f"order must be one of {ORDERS}, got {order!r}")
    ordered = list(trials.values())
    if order == "seeds":
        ordered.sort(key=lambda t: t.seed)  # stable: block order within a seed
    return Sweep(name=name, config=config, trials=ordered, evals=evals,
                 config_sha256=config_sha)


def _trial(config, policy, predictor, obs, seed, shared, own, build_config, resolve_env,
           where) -> Trial:
    overrides = {**shared, **own}
    sets = [f"{k}={toml_value(v)}" for k, v in overrides.items()]
    if predictor is not None:
        sets.append(f"rl.predictor={toml_value(predictor)}")
    if obs is not None:
        sets.append(f"env.observability={toml_value(obs)}")
    try:
        cfg, _ = build_config(config, sets, seed)
        env = resolve_env(cfg["env"])
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    predictor, obs = cfg["rl"]["predictor"], env["observability"]
    tid = f"{policy}-{predictor}-{obs}{_slug(own)}-seed{seed}"
    return Trial(id=tid, policy=policy, predictor=predictor, observability=obs, seed=seed,
                 overrides=dict(sorted(overrides.items())), label=_label(own), config=config,
                 il_source=cfg["il"]["source"], rl_episodes=cfg["rl"]["episodes"],
                 parallel_envs=cfg["train"]["parallel_envs"])


def warm_start_sources(trial: Trial, trials: list[Trial]) -> list[Trial]:
    """The trials a run of ``trial`` could continue from: the same run but for fewer RL
    episodes, longest first (the trainer's ``--extend`` gives a finished one the rest).
    Only those that end on a whole round: one with a short last round would not go on
    as the longer run does."""
    key = trial.warm_start_key()
    shorter = [t for t in trials
               if t.rl_episodes < trial.rl_episodes and t.warm_start_key() == key
               and t.parallel_envs > 0 and t.rl_episodes % t.parallel_envs == 0]
    return sorted(shorter, key=lambda t: -t.rl_episodes)


def touched_trials(stored: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """Ids of the trials a re-read sweep file removes, changes or adds."""
    old_t, new_t = stored.get("trials", {}), new["trials"]
    return [t for t in old_t if t not in new_t or old_t[t] != new_t[t]] + [
        t for t in new_t if t not in old_t]


def differences(stored: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """How a re-read sweep file differs from the one the sweep dir was made with."""
    out = []
    old_t, new_t = stored.get("trials", {}), new["trials"]
    added = [t for t in new_t if t not in old_t]
    removed = [t for t in old_t if t not in new_t]
    changed = [t for t in new_t if t in old_t and old_t[t] != new_t[t]]
    for what, ids in (("trials added", added), ("trials removed", removed),
                      ("trials changed", changed)):
        if ids:
            shown = ", ".join(ids[:6]) + (f", ... ({len(ids)} in all)" if len(ids) > 6 else "")
            out.append(f"{what}: {shown}")
    for key in ("config", "config_sha256", "eval"):
        if stored.get(key) != new.get(key):
            out.append(f"{key}: {stored.get(key)!r} -> {new.get(key)!r}")
    return out

"""Environment config for an evaluation: a run's config.toml or the defaults,
then the command line's generalisation overrides."""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

# Display names for Table 1 (trainer policy ids -> paper names).
METHOD_NAMES = {
    "prl": "P-RL",
    "belief": "Belief-RL",  # ours, beyond the paper (docs/design.md, "A per-human belief")
    "sarl": "SARL",
    "lstm_rl": "LSTM-RL",
    "cadrl": "CADRL",
    "orca": "ORCA",
    "straight": "Straight",
}


def parse_value(text: str) -> Any:
    """A --set value as TOML (numbers, booleans, arrays, quoted strings); a
    bare word that is not valid TOML is taken as a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
    except RecursionError:  # tomllib recurses once per nesting level
        raise ValueError(f"--set value nested too deeply: {text[:40]}...") from None


def parse_sets(items: Sequence[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--set expects key=value, got {item!r}")
        out[key] = parse_value(value.strip())
    return out


def read_run_config(run_dir: Path) -> dict[str, Any]:
    path = Path(run_dir) / "config.toml"
    if not path.is_file():
        raise FileNotFoundError(f"run directory {run_dir} has no config.toml")
    with path.open("rb") as f:
        return tomllib.load(f)


def env_config_of_run(run_cfg: Mapping[str, Any]) -> dict[str, Any]:
    """The env table of a run's config (the trainer writes it as [env])."""
    env = run_cfg.get("env", {})
    if not isinstance(env, Mapping):
        raise ValueError("config.toml: [env] must be a table")
    return dict(env)


def _find(cfg: Mapping[str, Any], key: str) -> Any:
    """First value of key at the top level or one table down."""
    if key in cfg:
        return cfg[key]
    for v in cfg.values():
        if isinstance(v, Mapping) and key in v:
            return v[key]
    return None


def gamma_of_run(run_cfg: Mapping[str, Any], default: float) -> float:
    """The learner's discount ([train] gamma), else the env's, else default."""
    for table in ("train", "env"):
        t = run_cfg.get(table)
        if isinstance(t, Mapping) and "gamma" in t:
            return float(t["gamma"])
    g = _find(run_cfg, "gamma")
    return float(g) if g is not None else default


def policy_of_run(run_cfg: Mapping[str, Any]) -> str | None:
    """The trainer writes ``[policy] name = "prl"``; accept a plain key too."""
    p = run_cfg.get("policy")
    if isinstance(p, Mapping):
        p = p.get("name")
    if p is None:
        p = _find(run_cfg, "policy")
    return str(p) if p is not None and not isinstance(p, Mapping) else None


def resolve_env_config(config: Mapping[str, Any]) -> dict[str, Any]:
    """Fill in defaults and validate through the bindings when available
    (ValueError names a bad field); otherwise return the config as given."""
    try:
        from prl_rs.envs.config import resolve_config
    except ImportError:
        return dict(config)
    try:
        return resolve_config(dict(config))
    except AttributeError:  # bindings built without normalize_config
        return dict(config)


def apply_overrides(base: Mapping[str, Any], args) -> dict[str, Any]:
    cfg = dict(base)
    for attr, key in (
        ("scenario", "scenario"),
        ("num_humans", "num_humans"),
        ("observability", "observability"),
        ("robot_visible", "robot_visible"),
        ("kinematics", "kinematics"),
    ):
        value = getattr(args, attr, None)
        if value is not None:
            cfg[key] = value
    cfg.update(parse_sets(getattr(args, "set", None) or []))
    for k, v in cfg.items():
        if isinstance(v, float) and not math.isfinite(v):
            raise ValueError(f"config field {k} must be finite, got {v}")
    return cfg

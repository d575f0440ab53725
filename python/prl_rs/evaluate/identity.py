"""What an evaluated agent is, so that unlike runs are never pooled.

Every metrics.json records its agent's identity at the top level (the keys of
``IDENTITY_KEYS``): the method and its policy id, the lookahead predictor,
the observability it was trained under, the demonstrator's velocity source,
the training seed, the training scenario and crowd size, and the git commit
of the code that trained it. Two evaluations may be averaged only when their
identities differ in ``train_seed`` alone (and they were evaluated on the same
cases under the same env settings).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from prl_rs.evaluate.config import METHOD_NAMES

IDENTITY_KEYS = ("method", "policy", "predictor", "observability", "il_source", "train_seed",
                 "scenario", "num_humans", "git_commit")
# Also recorded (since 2026-12-15, after the keys above): a digest of every other
# setting that shapes the result, so that runs differing in, say, rl.lr or the
# replay rule are never pooled either. Files without it pool on the keys above.
DIGEST_KEY = "config_digest"
# Settings that do not change what a run learns (or are identity keys already).
_NOT_RESULT = {("train", "seed"), ("train", "torch_threads"), ("train", "sim_threads"),
               ("train", "progress"), ("train", "stop_after_rounds"),
               ("train", "checkpoint_every_rounds"), ("il", "checkpoint_every_epochs"),
               ("train", "adaptive_threads")}
# The trainer's default where a run's config.toml predates the key.
_TRAIN_DEFAULTS = {"predictor": "constant_velocity"}
# Also recorded (since 2026-12-17): the settings of the docs' ablations that make
# another agent of the same method and predictor, as tags for its table label
# (the digest keeps such runs apart in any case): (policy or None for any, table,
# key, default, tag).
VARIANT_KEY = "variant"
_VARIANTS = (
    (None, "rl", "value_states", "observed", "{} values"),
    (None, "rl", "replay_timeouts", False, "timeouts replayed"),
    (None, "env", "shuffle_humans", False, "shuffled rows"),
    ("belief", "belief", "newest_frame", "track", "newest frame {}"),
    ("belief", "belief", "motion_loss", 0.0, "motion loss {}"),
    ("belief", "belief", "track_axes", "frame", "tracks in {} frame's axes"),
    ("prl", "prl", "decision_input", "joint", "value head on {}"),
)

PREDICTOR_LABELS = {"static": "static", "constant_velocity": "const. vel.", "oracle": "oracle",
                    "learned": "learned", "motion": "motion head"}


def run_identity(run_dir: Path, run_cfg: Mapping[str, Any], policy: str | None) -> dict[str, Any]:
    """Identity of a training run from its config.toml and run_info.json."""
    from prl_rs.train.identity import read_run_info

    env = run_cfg.get("env", {})
    rl = run_cfg.get("rl", {})
    il = run_cfg.get("il", {})
    train = run_cfg.get("train", {})
    info = read_run_info(run_dir)
    settings = {t: {k: v for k, v in sorted(vals.items()) if (t, k) not in _NOT_RESULT}
                for t, vals in sorted(run_cfg.items()) if isinstance(vals, Mapping)}
    digest = hashlib.sha256(json.dumps(settings, sort_keys=True, default=str).encode())
    return {
        "method": METHOD_NAMES.get(policy or "", policy),
        "policy": policy,
        "predictor": rl.get("predictor", _TRAIN_DEFAULTS["predictor"]),
        "observability": env.get("observability", "partial"),
        "il_source": il.get("source", "unknown"),
        "train_seed": train.get("seed"),
        "scenario": env.get("scenario"),
        "num_humans": env.get("num_humans"),
        "git_commit": info.get("git_commit", "unknown"),
        DIGEST_KEY: digest.hexdigest()[:16],
        VARIANT_KEY: variant_tags(run_cfg, policy),
    }


def variant_tags(run_cfg: Mapping[str, Any], policy: str | None) -> list[str]:
    """Label tags of the ablation settings a run's config.toml sets off their default."""
    tags = []
    for only, table, key, default, tag in _VARIANTS:
        value = run_cfg.get(table, {}).get(key, default)
        if (only is None or only == policy) and value != default:
            tags.append(tag.format(value))
    return tags


def baseline_identity(policy: str, env_cfg: Mapping[str, Any]) -> dict[str, Any]:
    """A non-learned robot: nothing trained, so only the setting it ran in."""
    return {
        "method": METHOD_NAMES.get(policy, policy),
        "policy": policy,
        "predictor": None,
        "observability": env_cfg.get("observability"),
        "il_source": None,
        "train_seed": None,
        "scenario": env_cfg.get("scenario"),
        "num_humans": env_cfg.get("num_humans"),
        "git_commit": None,
    }


def identity_of(result: Mapping[str, Any]) -> dict[str, Any] | None:
    """The identity a metrics.json records, or None for files written before it did."""
    if not all(k in result for k in IDENTITY_KEYS):
        return None
    return {k: result.get(k) for k in (*IDENTITY_KEYS, DIGEST_KEY, VARIANT_KEY)}


def pool_key(identity: Mapping[str, Any]) -> tuple:
    """Everything but the training seed."""
    return tuple((k, identity.get(k)) for k in (*IDENTITY_KEYS, DIGEST_KEY) if k != "train_seed")


def label(identity: Mapping[str, Any]) -> str:
    """Table name: the method, then what sets it apart (predictor, full observability,
    oracle demonstrations); anything that used hidden state says (oracle)."""
    name = str(identity["method"])
    if identity.get("predictor") is None:  # a baseline
        return name
    tags = [PREDICTOR_LABELS.get(identity["predictor"], str(identity["predictor"]))]
    if identity.get("observability") == "full":
        tags.append("full obs.")
    if identity.get("il_source") == "oracle" and identity.get("observability") == "partial":
        tags.append("oracle demos")
    tags.extend(identity.get(VARIANT_KEY) or ())  # absent from files before 2026-12-17
    return f"{name} ({', '.join(tags)})"


def uses_hidden_state(identity: Mapping[str, Any]) -> bool:
    """Partial observability, but the learner's lookahead or demonstrator saw hidden state."""
    return identity.get("observability") == "partial" and (
        identity.get("predictor") == "oracle" or identity.get("il_source") == "oracle")


def check_poolable(identities: list[Mapping[str, Any]], sources: list[str]) -> None:
    """ValueError unless all identities differ in train_seed alone (and no seed twice)."""
    first = pool_key(identities[0])
    for ident, src in zip(identities[1:], sources[1:], strict=True):
        key = pool_key(ident)
        if key != first:
            diff = [k if k != DIGEST_KEY else "other trainer settings (their config.toml)"
                    for (k, a), (_, b) in zip(first, key, strict=True) if a != b]
            raise ValueError(
                f"{src} differs from {sources[0]} in {', '.join(diff)}: runs are averaged only "
                "when they differ in their training seed alone (evaluate them separately and "
                "use --compare)")
    seeds = [i["train_seed"] for i in identities]
    if len(identities) > 1 and len(set(seeds)) != len(seeds):
        raise ValueError(f"runs {sources} share a training seed: averaging them would count "
                         "one setting twice")

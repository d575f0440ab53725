"""Imitation learning from the ORCA robot, then TD learning on synchronous rounds.

Phases (docs/design.md, "Training protocol"):

1. Imitation: ``il.episodes`` demonstrations by the ORCA robot, in rounds of
   ``il.parallel_envs`` envs; success and collision episodes are kept, with
   discounted returns as value targets; with ``rl.predictor = "learned"`` the
   track predictor is fitted to every demonstration's observed human frames
   (or read from ``predictor.path``); ``il.epochs`` epochs of SGD over them.
2. RL: rounds of ``train.parallel_envs`` episodes started together with the
   next training seeds and stepped until all have ended with the
   epsilon-greedy lookahead agent; success and collision episodes go to the
   replay memory (CrowdNav's rule; ``rl.replay_timeouts`` adds timeouts);
   then ``rl.updates_per_episode * n`` gradient steps on random batches with
   TD targets from a target network updated every
   ``rl.target_update_episodes`` episodes (on observed states; with
   ``rl.value_states = "lookahead"`` on the static candidates' kind of state,
   with ``"afterstate"`` on the candidates themselves, the step's reward
   included: ``memory.py``); validation every
   ``validation.every_episodes`` episodes.

Belief-RL with ``belief.motion_loss`` > 0 adds, to every gradient step of both
phases, that weight times the mean squared error of its motion head against
the humans' observed velocities over the step after each state
(``train/motion.py``); ``log.csv`` then has a ``motion_loss`` column.

Gradient steps (``train.fast_updates``, default on): the replay memory caches
every entry's features, and the TD targets of all the batches of an RL round
are computed before its first step in a few large target-network passes (the
target network and the memory do not change within a round). Off, every step
transforms its batch and runs the target network on it, as before 2026-12-15;
both compute the same function, in a different floating-point order.

A checkpoint is written after the demonstrations, every
``il.checkpoint_every_epochs`` imitation epochs, at the end of imitation and
every ``train.checkpoint_every_rounds`` RL rounds: resuming from it replays the
same computation as an uninterrupted run, bit for bit.
"""

from __future__ import annotations

import copy
import json
import os
import random
import time
import warnings
from contextlib import nullcontext
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w
import torch

from prl_rs.policies.agent import ValueAgent
from prl_rs.policies.common import ValueNetwork
from prl_rs.policies.loading import MODEL_FORMAT  # model.pt is read there
from prl_rs.policies.networks import make_network
from prl_rs.policies.state import StateTransform, transform_canonical
from prl_rs.predict import data as predict_data
from prl_rs.predict import fit as predict_fit
from prl_rs.predict import model as predict_model
from prl_rs.train import faults, rollout
from prl_rs.train.config import read_toml, resume_differences, stored
from prl_rs.train.identity import record_run_info
from prl_rs.train.memory import ReplayMemory
from prl_rs.train.motion import observed_velocities
from prl_rs.train.parallel_grad import ParallelGrad
from prl_rs.train.progress import Display
from prl_rs.train.runlog import RunLog
from prl_rs.train.threads import ThreadChooser, decision_chooser, torch_threads


class StopTraining(Exception):
    """Raised by a callback to interrupt a run (tests of resume)."""


def resolve_env_config(env_cfg: dict[str, Any]) -> dict[str, Any]:
    """The full simulator config (Rust fills defaults and validates, naming a bad field)."""
    from prl_rs import _crowdsim

    for key, value in env_cfg.items():
        try:
            json.dumps(value)
        except (TypeError, ValueError):  # e.g. a TOML date: no simulator field takes one
            raise TypeError(f"env.{key} must be a number, string, boolean or array, "
                            f"got {type(value).__name__} {value!r}") from None
    full = json.loads(_crowdsim.normalize_config(json.dumps(env_cfg)))
    if full["num_humans"] < 1:
        raise ValueError("env.num_humans must be >= 1 for the learned policies")
    return full


def make_env(env_cfg: dict[str, Any], num_envs: int, threads: int):
    from prl_rs import _crowdsim

    return _crowdsim.BatchEnv(env_cfg, num_envs, threads)


def epsilon_at(rl_cfg: dict[str, Any], episodes: np.ndarray) -> np.ndarray:
    """Linear decay from epsilon_start to epsilon_end over epsilon_decay_episodes (CrowdNav)."""
    start, end = rl_cfg["epsilon_start"], rl_cfg["epsilon_end"]
    decay = rl_cfg["epsilon_decay_episodes"]
    if decay == 0:
        return np.full(len(episodes), end)
    frac = np.minimum(np.asarray(episodes, dtype=np.float64) / decay, 1.0)
    return start + (end - start) * frac


# Rows per target-network pass when a round's TD targets are computed at once.
TARGET_CHUNK = 4096


def hidden_state_warnings(cfg: dict[str, Any]) -> list[str]:
    """Settings that let the learner use what partial observability hides."""
    if cfg["env"]["observability"] != "partial":
        return []
    out = []
    if cfg["rl"]["predictor"] == "oracle":
        out.append("rl.predictor = 'oracle' under partial observability: the lookahead uses the "
                   "humans' true next states (hidden from the robot); its results are a "
                   "reference, marked (oracle) in every table")
    if cfg["il"]["source"] == "oracle":
        out.append("il.source = 'oracle' under partial observability: the demonstrator plans "
                   "with the humans' true velocities (hidden from the robot)")
    return out


def _atomic_save(obj: Any, path: Path) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


class Trainer:
    def __init__(self, policy: str, cfg: dict[str, Any], run_dir: Path, resume: bool = False,
                 callback=None, extend: bool = False):
        self.policy = policy
        self.cfg = copy.deepcopy(cfg)
        self.cfg["env"] = resolve_env_config(cfg["env"])
        self.run_dir = Path(run_dir)
        self.callback = callback  # called as callback(trainer) after every RL round
        tc = self.cfg["train"]
        torch.set_num_threads(tc["torch_threads"])
        self.env_cfg = self.cfg["env"]
        self.time_step = float(self.env_cfg["time_step"])
        self.gamma = tc["gamma"]
        self.transform = StateTransform(self.env_cfg["observability"], self.env_cfg["kinematics"])
        self.human_dim = self.transform.human_dim
        self.max_steps = rollout.max_steps(self.env_cfg)
        self._env_cache: tuple[int | None, object] = (None, None)

        self.run_dir.mkdir(parents=True, exist_ok=True)
        ckpt_path = self.run_dir / "checkpoint.pt"
        # extend: resume with more RL episodes than the run was given (it may have finished)
        self.resumed = (resume or extend) and ckpt_path.exists()
        if extend and not self.resumed:
            raise ValueError(f"--extend: {ckpt_path} is missing (nothing to extend)")
        # The run's rl.episodes where --extend raised it, else None.
        self.extended_from = self._check_resume_config(extend) if self.resumed else None
        if not self.resumed and ckpt_path.exists():
            raise ValueError(f"{self.run_dir} already holds a run (checkpoint.pt): pass --resume "
                             "to continue it or choose another --out")
        torch.manual_seed(tc["seed"])
        self.model = make_network(policy, self.cfg[policy], self.env_cfg)
        self.target = copy.deepcopy(self.model)
        self.history = self.model.history
        frame_dim = 9 + self.env_cfg["num_humans"] * self.human_dim
        self.fast = tc["fast_updates"]
        self.grad = ParallelGrad(self.model, tc["grad_workers"]) if self.fast else None
        # Candidate scoring (rollouts, validation) and TD-target passes: 1 or torch_threads
        # threads, whichever is faster under the machine's load (train/threads.py; the
        # result is the same).
        adaptive = tc["adaptive_threads"]
        self.act_threads = decision_chooser(tc["torch_threads"], adaptive)
        self.target_threads = ThreadChooser(tc["torch_threads"], min_units=TARGET_CHUNK // 2,
                                            adaptive=adaptive)
        # Belief-RL's motion head: its loss weight (0: no head, no targets)
        self.motion_weight = float(self.cfg[policy].get("motion_loss", 0.0))
        self._motion_losses: list[torch.Tensor] = []  # of the steps since the last log row
        self.memory = ReplayMemory(self.cfg["rl"]["replay_capacity"], self.history, frame_dim,
                                   self.frame_features if self.fast else None,
                                   self.cfg["rl"]["value_states"],
                                   self._motion_targets if self.motion_weight else None)
        self.rng = np.random.default_rng(tc["seed"])
        self.optimizer = self._optimizer("il")
        self.phase = "il"  # "il" until imitation is done, then "rl", then "done"
        self.il_demos_done = False
        self.il_epochs = 0
        # rl.predictor = "learned": fitted after the demonstrations (payload of prl_rs.predict)
        self.track_predictor: dict | None = None
        self.rl_episodes = 0
        self.rounds = 0
        self.elapsed = 0.0
        log_rows = None
        if self.resumed:
            log_rows = self._load_checkpoint(torch.load(ckpt_path, weights_only=False))
            if self.extended_from is not None:
                self._reopen_finished_run()
        self.log = RunLog(self.run_dir, log_rows,
                          extra_columns=("motion_loss",) if self.motion_weight else ())
        self.agent = ValueAgent(self.model, self.env_cfg, self.gamma,
                                self.cfg["rl"]["predictor"], policy,
                                value_states=self.cfg["rl"]["value_states"])
        self.agent.threads = self.act_threads  # rollouts and validation alike
        if self.track_predictor is not None:
            self.agent.track_predictor = predict_model.from_payload(self.track_predictor)
        extension = None if self.extended_from is None else {
            "rl_episodes_from": self.extended_from, "rl_episodes_to": self.cfg["rl"]["episodes"]}
        if extension is not None:
            # The reopened run (phase "rl") is saved before run_info.json records the
            # extension and config.toml names the new length: killed anywhere in between,
            # the next --extend finds it reopened and records the extension once.
            self.start = time.perf_counter()
            self.checkpoint()
        self.run_info = record_run_info(self.run_dir, self.resumed, extension)
        self._write_config()
        self.warnings = hidden_state_warnings(self.cfg)
        for message in self.warnings:
            warnings.warn(message, stacklevel=2)
        self.start = time.perf_counter()

    # ---- config, checkpoint -------------------------------------------
    def _write_config(self) -> None:
        out = {"policy": {"name": self.policy}, **stored(self.cfg)}
        with open(self.run_dir / "config.toml", "wb") as f:
            tomli_w.dump(out, f)

    def _check_resume_config(self, extend: bool) -> int | None:
        """Refuse a config the run cannot resume with; the run's rl.episodes where
        ``extend`` raises it, else None."""
        path = self.run_dir / "config.toml"
        if not path.exists():
            raise ValueError(f"--resume: {path} is missing")
        saved = read_toml(path)
        saved_policy = saved.pop("policy", {}).get("name")
        if saved_policy != self.policy:
            raise ValueError(
                f"--resume: the run dir holds policy {saved_policy!r}, not {self.policy!r}"
            )
        diff = resume_differences(saved, self.cfg)
        if diff:
            raise ValueError(f"--resume: config differs from the run's config.toml in {diff}")
        before, now = saved.get("rl", {}).get("episodes"), self.cfg["rl"]["episodes"]
        if not isinstance(before, int):
            raise ValueError(f"--resume: {path} holds no integer rl.episodes")
        if before == now:
            return None
        if not extend:
            hint = "; pass --extend to give the run more RL episodes" if now > before else ""
            raise ValueError("--resume: config differs from the run's config.toml in "
                             f"['rl.episodes'] ({before} there, {now} here{hint})")
        if now < before:
            raise ValueError(f"--extend: rl.episodes = {now} is below the run's {before} "
                             "(a run can only be given more RL episodes)")
        return before

    def _reopen_finished_run(self) -> None:
        """--extend on a finished run: keep its model as model-rl<N>.pt and go on with RL.

        Nothing a round does depends on rl.episodes except the size of the last round, so the
        extended run is the run trained to the new length from the start, when the old length
        is a whole number of rounds (train.parallel_envs)."""
        if self.phase != "done":
            return
        model = self.run_dir / "model.pt"
        if model.exists():
            os.replace(model, self.run_dir / f"model-rl{self.rl_episodes}.pt")
        round_size = self.cfg["train"]["parallel_envs"]
        if self.rl_episodes % round_size:
            warnings.warn(f"--extend: the run's last round was short ({self.rl_episodes} "
                          f"episodes are not a multiple of train.parallel_envs = {round_size}), "
                          "so the extended run differs from one trained to "
                          f"{self.cfg['rl']['episodes']} episodes from the start", stacklevel=3)
        self.phase = "rl"

    def _optimizer(self, phase: str) -> torch.optim.Optimizer:
        c = self.cfg[phase]
        return torch.optim.SGD(self.model.parameters(), lr=c["lr"], momentum=c["momentum"])

    def checkpoint(self) -> None:
        state = {
            "format": MODEL_FORMAT,
            "policy": self.policy,
            "phase": self.phase,
            "il_demos_done": self.il_demos_done,
            "il_epochs": self.il_epochs,
            "track_predictor": self.track_predictor,
            "model": self.model.state_dict(),
            "target": self.target.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "memory": self.memory.state_dict(),
            "rl_episodes": self.rl_episodes,
            "rounds": self.rounds,
            "log_rows": self.log.rows,
            "elapsed": self.elapsed + time.perf_counter() - self.start,
            "rng_numpy": self.rng.bit_generator.state,
            "rng_torch": torch.get_rng_state(),
            "rng_python": random.getstate(),
        }
        _atomic_save(state, self.run_dir / "checkpoint.pt")
        self.log.flush()

    def _load_checkpoint(self, state: dict) -> int:
        if state.get("format") != MODEL_FORMAT or state.get("policy") != self.policy:
            raise ValueError("checkpoint.pt does not belong to this policy/format")
        self.phase = state["phase"]
        self.il_demos_done = state.get("il_demos_done", self.phase != "il")
        self.il_epochs = state.get("il_epochs", self.cfg["il"]["epochs"] if self.phase != "il" else 0)
        self.track_predictor = state.get("track_predictor")
        self.model.load_state_dict(state["model"])
        self.target.load_state_dict(state["target"])
        self.optimizer = self._optimizer("il" if self.phase == "il" else "rl")
        self.optimizer.load_state_dict(state["optimizer"])
        self.memory.load_state_dict(state["memory"])
        self.rl_episodes = state["rl_episodes"]
        self.rounds = state["rounds"]
        self.elapsed = state["elapsed"]
        self.rng.bit_generator.state = state["rng_numpy"]
        torch.set_rng_state(state["rng_torch"])
        random.setstate(state["rng_python"])
        return state["log_rows"]

    def save_model(self) -> None:
        payload = model_payload(self.policy, self.model, self.cfg, self.track_predictor)
        payload["git_commit"] = self.run_info["git_commit"]
        _atomic_save(payload, self.run_dir / "model.pt")

    # ---- learning -------------------------------------------------------
    def features(self, frames: torch.Tensor) -> torch.Tensor:
        robot, humans = rollout.unpack(frames, self.human_dim)
        return self.transform(robot, humans)

    def frame_features(self, frames: torch.Tensor) -> torch.Tensor:
        """Features of frames (M, j, F) -> (M, j, H, 13), the same per frame whatever M."""
        m, j = frames.shape[:2]
        robot, humans = rollout.unpack(frames.reshape(m * j, -1), self.human_dim)
        feats = transform_canonical(self.transform, robot, humans)
        return feats.reshape(m, j, *feats.shape[1:])

    def _motion_targets(self, newest: torch.Tensor, following: torch.Tensor,
                        axes: torch.Tensor | None) -> torch.Tensor:
        return observed_velocities(newest, following, self.human_dim, self.time_step, axes)

    def _targets(self, idx: torch.Tensor) -> torch.Tensor:
        """TD targets of one batch from raw frames (the path of fast_updates = false)."""
        m = self.memory
        fixed = m.is_fixed[idx]
        if bool(fixed.all()):
            return m.fixed_values[idx]
        with torch.no_grad():
            v = self.target(self.features(m.next_state_frames(idx)))
        td = m.rewards[idx] + m.discounts[idx] * v
        return torch.where(fixed, m.fixed_values[idx], td)

    def _round_targets(self, batches: torch.Tensor) -> torch.Tensor:
        """TD targets (S, B) of all batches of a round from cached features: each distinct
        entry's next state goes through the target network once, in large passes."""
        m = self.memory
        flat = batches.reshape(-1)
        out = m.fixed_values[flat].clone()
        learn = ~m.is_fixed[flat]
        if bool(learn.any()):
            entries, where = torch.unique(flat[learn], return_inverse=True)
            parts = []
            with torch.no_grad():
                for s in range(0, len(entries), TARGET_CHUNK):
                    chunk = entries[s : s + TARGET_CHUNK]
                    with self.target_threads.timed(len(chunk)):
                        parts.append(self.target(m.next_state_features(chunk)))
            v = torch.cat(parts)
            td = m.rewards[entries] + m.discounts[entries] * v
            out[learn] = td[where]
        return out.reshape(batches.shape)

    def _step_threads(self):
        """Gradient steps of the fast path run one torch thread per worker."""
        return torch_threads(1) if self.fast else nullcontext()

    def _gradient_step(self, idx: torch.Tensor, target: torch.Tensor | None = None) -> torch.Tensor:
        motion = self.memory.motion_targets(idx) if self.motion_weight else None
        if self.fast:
            if target is None:
                target = self._round_targets(idx[None])[0]
            loss = self.grad.step(self.memory.state_features(idx), target, self.optimizer,
                                  motion, self.motion_weight)
            if motion is not None:
                self._motion_losses.append(self.grad.last_motion_loss)
            return loss
        target = self._targets(idx)
        features = self.features(self.memory.state_frames(idx))
        if motion is None:
            value = self.model(features)
            loss = torch.nn.functional.mse_loss(value, target)
            objective = loss
        else:
            value, predicted = self.model.value_and_motion(features)
            loss = torch.nn.functional.mse_loss(value, target)
            motion_loss = torch.nn.functional.mse_loss(predicted, motion)
            objective = loss + self.motion_weight * motion_loss
            self._motion_losses.append(motion_loss.detach())
        self.optimizer.zero_grad(set_to_none=True)
        objective.backward()
        self.optimizer.step()
        return loss.detach()

    def _motion_loss(self) -> dict:
        """The motion head's mean loss over the steps since the last call, for a log row."""
        if not self.motion_weight:
            return {}
        losses, self._motion_losses = self._motion_losses, []
        return {"motion_loss": float(torch.stack(losses).mean()) if losses else float("nan")}

    def _stats_row(self, phase: str, episode: int, stats: dict, loss: float,
                   epsilon: float, rollout_s: float = 0.0, learn_s: float = 0.0) -> dict:
        motion = self._motion_loss() if phase in ("il_train", "rl") else {}
        return {"phase": phase, "round": self.rounds, "episode": episode, **stats,
                "loss": loss, **motion, "epsilon": epsilon,
                "wall_time": round(self.elapsed + time.perf_counter() - self.start, 3),
                "rollout_s": round(rollout_s, 3), "learn_s": round(learn_s, 3)}

    # ---- phases -----------------------------------------------------------
    def imitation(self, display: Display) -> None:
        ic = self.cfg["il"]
        if not self.il_demos_done:
            samples = self._demonstrations(display)
            if self.cfg["rl"]["predictor"] == "learned":
                self._track_predictor(samples, display)
            self.il_demos_done = True
            self.checkpoint()
        display.task("imitation epochs", ic["epochs"], self.il_epochs)
        size = len(self.memory)
        while size and self.il_epochs < ic["epochs"]:
            t0 = time.perf_counter()
            perm = torch.as_tensor(self.rng.permutation(size), dtype=torch.long)
            losses = []
            with self._step_threads():
                for s in range(0, size, ic["batch_size"]):
                    losses.append(self._gradient_step(perm[s : s + ic["batch_size"]]))
                    faults.reached("il_epoch_step")
            loss = float(torch.stack(losses).mean())
            self.il_epochs += 1
            self.log.write(self._stats_row("il_train", ic["episodes"], {}, loss, 0.0, 0.0,
                                           time.perf_counter() - t0))
            display.update("imitation epochs", 1, loss=loss)
            faults.reached("il_epoch")
            if self.il_epochs % ic["checkpoint_every_epochs"] == 0:
                self.checkpoint()
        self.phase = "rl"
        self.optimizer = self._optimizer("rl")
        self.target.load_state_dict(self.model.state_dict())

    def _demonstrations(self, display: Display) -> tuple[list, list]:
        """ORCA-robot episodes; success and collision ones go to the memory with fixed targets.
        With rl.predictor = "learned" (and no predictor.path), returns the track samples of
        every demonstration (observed frames), split into (fit, held out) by episode: the
        last predictor.heldout of them are held out."""
        ic, tc, pc = self.cfg["il"], self.cfg["train"], self.cfg["predictor"]
        total = ic["episodes"]
        collect = self.cfg["rl"]["predictor"] == "learned" and not pc["path"]
        fit_episodes = total - round(pc["heldout"] * total)
        samples: tuple[list, list] = ([], [])
        display.task("imitation demos", total)
        done = 0
        while done < total:
            n = min(ic["parallel_envs"], total - done)
            seeds = tc["train_seed_start"] + done + np.arange(n)
            env = self._env(n)

            def demo_step(robot, humans, env=env):
                env.step_continuous(env.orca_actions(ic["safety_space"], ic["source"]))

            t0 = time.perf_counter()
            rnd = rollout.run_round(env, seeds, demo_step, self.max_steps)
            t_roll = time.perf_counter() - t0
            keep = np.isin(rnd.events, (rollout.SUCCESS, rollout.COLLISION))
            tr = rollout.transitions(rnd, self.history, self.gamma, self.time_step, keep)
            self.memory.push(tr.states, tr.next_frames, tr.rewards, tr.discounts, tr.values,
                             tr.after_frames)
            if collect:
                first = range(min(n, max(fit_episodes - done, 0)))
                samples[0].append(predict_data.round_samples(rnd, self.human_dim,
                                                             pc["history"], first))
                samples[1].append(predict_data.round_samples(rnd, self.human_dim,
                                                             pc["history"], range(len(first), n)))
            done += n
            stats = rollout.round_stats(rnd, self.gamma, self.time_step)
            self.log.write(self._stats_row("il", done, stats, float("nan"), 0.0, t_roll))
            display.update("imitation demos", n, stats)
            faults.reached("demo_round")
        return samples

    def _track_predictor(self, samples: tuple[list, list], display: Display) -> None:
        """The learned predictor: read from predictor.path, or fitted (seed train.seed) to the
        demonstrations' tracks; its one-step errors on the held-out demonstrations beside
        constant velocity's and static's go to predictor.json (and the payload)."""
        pc = self.cfg["predictor"]
        if pc["path"]:
            model, data = predict_model.load(pc["path"])
            self.track_predictor = predict_model.payload(model, data.get("errors"))
        else:
            k = pc["history"]
            fit_set = predict_data.concat(samples[0], k)
            held = predict_data.concat(samples[1], k)
            settings = {"history": k, "hidden_dims": pc["hidden_dims"],
                        "time_step": self.time_step}
            model, losses = predict_fit.fit(fit_set, settings, pc["epochs"], pc["lr"],
                                            pc["batch_size"], self.cfg["train"]["seed"])
            errs = {"fit_samples": len(fit_set), "losses": losses,
                    "heldout": predict_fit.errors(model, held)}
            self.track_predictor = predict_model.payload(model, errs)
            with open(self.run_dir / "predictor.json", "w") as f:
                json.dump(errs, f, indent=1)
            e = errs["heldout"]
            if e["samples"]:
                display.log(f"track predictor: held-out error {e['learned']['mean']:.4f} m "
                            f"(constant velocity {e['constant_velocity']['mean']:.4f} m, "
                            f"static {e['static']['mean']:.4f} m; {e['samples']} samples)")
        self.agent.track_predictor = predict_model.from_payload(self.track_predictor)

    def _rl_round(self) -> tuple[dict, float, float, float, float]:
        rc, tc = self.cfg["rl"], self.cfg["train"]
        n = min(tc["parallel_envs"], rc["episodes"] - self.rl_episodes)
        first = tc["train_seed_start"] + self.cfg["il"]["episodes"] + self.rl_episodes
        seeds = first + np.arange(n)
        eps = epsilon_at(rc, self.rl_episodes + np.arange(n))
        env = self._env(n)
        self.agent.reset(n)
        self.model.eval()

        def act_step(robot, humans):
            env.step_discrete(self.agent.act(env, (robot, humans), epsilon=eps, rng=self.rng))

        t0 = time.perf_counter()
        rnd = rollout.run_round(env, seeds, act_step, self.max_steps)
        t_roll = time.perf_counter() - t0
        faults.reached("rl_rollout")
        self.model.train()
        # CrowdNav's explorer stores only episodes that ended in success or collision.
        keep = None if rc["replay_timeouts"] else rnd.events != rollout.TIMEOUT
        tr = rollout.transitions(rnd, self.history, self.gamma, self.time_step, keep,
                                 bootstrap_on_timeout=tc["bootstrap_on_timeout"])
        self.memory.push(tr.states, tr.next_frames, tr.rewards, tr.discounts,
                         after_frames=tr.after_frames)
        loss = float("nan")
        t0 = time.perf_counter()
        steps = rc["updates_per_episode"] * n
        if len(self.memory) and steps:
            if self.fast:
                batches = self.memory.sample_many(steps, rc["batch_size"], self.rng)
                targets = self._round_targets(batches)
                losses = []
                with self._step_threads():
                    for b, t in zip(batches, targets, strict=True):
                        losses.append(self._gradient_step(b, t))
                        faults.reached("rl_step")
            else:
                losses = []
                for _ in range(steps):
                    losses.append(self._gradient_step(self.memory.sample(rc["batch_size"],
                                                                         self.rng)))
                    faults.reached("rl_step")
            loss = float(torch.stack(losses).mean())
        t_learn = time.perf_counter() - t0
        before = self.rl_episodes
        self.rl_episodes += n
        self.rounds += 1
        period = rc["target_update_episodes"]
        if before // period != self.rl_episodes // period:
            self.target.load_state_dict(self.model.state_dict())
        stats = rollout.round_stats(rnd, self.gamma, self.time_step)
        return stats, loss, float(eps.mean()), t_roll, t_learn

    def _env(self, n: int):
        """The rollout env for rounds of n episodes (rebuilt only when n changes)."""
        if self._env_cache[0] != n:
            self._env_cache = (n, make_env(self.env_cfg, n, self.cfg["train"]["sim_threads"]))
        return self._env_cache[1]

    def validate(self) -> dict:
        vc = self.cfg["validation"]
        seeds = vc["seed_start"] + np.arange(vc["episodes"])
        tc = self.cfg["train"]
        return evaluate_agent(self.agent, self.env_cfg, seeds, self.gamma,
                              tc["parallel_envs"], tc["sim_threads"])

    def run(self, progress: bool | None = None) -> str:
        """Train to the end (or to train.stop_after_rounds); returns "done" or "stopped"."""
        tc, rc, vc = self.cfg["train"], self.cfg["rl"], self.cfg["validation"]
        show = tc["progress"] if progress is None else progress
        try:
            with Display(show) as display:
                for message in self.warnings if show else ():  # else warnings.warn's alone
                    display.log(f"warning: {message}")
                if self.phase == "il":
                    self.imitation(display)
                    self.checkpoint()
                display.task("RL episodes", rc["episodes"], self.rl_episodes)
                while self.rl_episodes < rc["episodes"]:
                    before = self.rl_episodes
                    stats, loss, eps, t_roll, t_learn = self._rl_round()
                    self.log.write(self._stats_row("rl", self.rl_episodes, stats, loss, eps,
                                                   t_roll, t_learn))
                    display.update("RL episodes", self.rl_episodes - before, stats, eps, loss)
                    every = vc["every_episodes"]
                    if every and before // every != self.rl_episodes // every:
                        t0 = time.perf_counter()
                        val = self.validate()
                        self.log.write(self._stats_row("val", self.rl_episodes, val,
                                                       float("nan"), 0.0,
                                                       time.perf_counter() - t0))
                        display.log(f"validation after {self.rl_episodes} episodes: "
                                    f"success {val['success_rate']:.2f} "
                                    f"collision {val['collision_rate']:.2f}")
                    stop = tc["stop_after_rounds"] and self.rounds >= tc["stop_after_rounds"]
                    if stop or self.rounds % tc["checkpoint_every_rounds"] == 0:
                        self.checkpoint()
                    faults.reached("rl_round")
                    if self.callback is not None:
                        self.callback(self)
                    if stop and self.rl_episodes < rc["episodes"]:
                        return "stopped"
                self.phase = "done"
                self.save_model()
                self.checkpoint()
                if len(self.act_threads.options) > 1:
                    display.log("torch threads (train.adaptive_threads), calls at "
                                f"{self.act_threads.options[0]} / 1: "
                                f"candidate scoring {self.act_threads.summary()}, "
                                f"TD targets {self.target_threads.summary()}")
                return "done"
        finally:
            self.log.close()
            if self.grad is not None:
                self.grad.close()


def model_payload(policy: str, model: ValueNetwork, cfg: dict[str, Any],
                  track_predictor: dict | None = None) -> dict:
    """What model.pt holds: enough to rebuild the agent without the run dir
    (``track_predictor``, the learned predictor's payload, with rl.predictor = "learned")."""
    out = {
        "format": MODEL_FORMAT,
        "policy": policy,
        # As config.toml holds it: a setting's keys only where it is not the default.
        "network": stored(cfg)[policy],
        "state_dict": model.state_dict(),
        "env": cfg["env"],
        "gamma": cfg["train"]["gamma"],
        "predictor": cfg["rl"]["predictor"],
    }
    if cfg["rl"]["value_states"] != "observed":  # absent: CrowdNav's rule, as before the key
        out["value_states"] = cfg["rl"]["value_states"]
    if track_predictor is not None:
        out["track_predictor"] = track_predictor
    return out


def evaluate_agent(agent: ValueAgent, env_cfg: dict, seeds: np.ndarray, gamma: float,
                   batch: int, threads: int) -> dict:
    """Greedy episodes on the given seeds; merged round stats."""
    parts = []
    dt = float(env_cfg["time_step"])
    steps = rollout.max_steps(env_cfg)
    was_training = agent.network.training
    agent.network.eval()
    for s in range(0, len(seeds), batch):
        chunk = seeds[s : s + batch]
        env = make_env(env_cfg, len(chunk), threads)
        agent.reset(len(chunk))

        def greedy(robot, humans, env=env):
            env.step_discrete(agent.act(env, (robot, humans)))

        parts.append(rollout.round_stats(rollout.run_round(env, chunk, greedy, steps), gamma, dt))
    agent.network.train(was_training)
    return rollout.merge_stats(parts)

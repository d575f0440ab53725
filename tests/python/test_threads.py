"""train.adaptive_threads: the thread chooser's rule, and that the chosen counts
change only the speed of a run, never its result."""

import hashlib

import pytest
import torch

from prl_rs.evaluate.cli import main as evaluate_main
from prl_rs.train import threads as threads_mod
from prl_rs.train.config import build_config
from prl_rs.train.threads import PROBE_CALLS, WINDOW, ThreadChooser
from prl_rs.train.trainer import Trainer


def drive(chooser, cost, calls, units=32):
    """Simulated calls: cost(threads, call) seconds per unit. Returns the counts used."""
    used = []
    for i in range(calls):
        n, measured = chooser._threads_for(units)
        if measured:
            chooser._record(n, cost(n, i))
        chooser.calls[n] += 1
        used.append(n)
    return used


def test_busy_machine_switches_to_one_thread_and_probes_ever_more_rarely():
    c = ThreadChooser(2)
    # A paper run's decisions; two threads spin-wait, 8x slower.
    used = drive(c, lambda n, i: {2: 8.0, 1: 1.0}[n], 12500)
    first_one = used.index(1)
    assert first_one == c.first_interval  # the first probe, after first_interval calls at 2
    assert all(n == 1 for n in used[first_one + PROBE_CALLS:][:c.first_interval])
    later = used[first_one + PROBE_CALLS:]
    assert later.count(2) / len(later) < 0.01  # probes back off to max_interval
    assert c.best == 1


def test_idle_machine_keeps_two_threads_at_a_small_probing_cost():
    c = ThreadChooser(2)
    used = drive(c, lambda n, i: {2: 0.55, 1: 1.0}[n], 10000)
    assert c.best == 2
    assert used.count(1) / len(used) < 0.01


def test_a_change_of_load_is_followed_within_one_probe_interval():
    c = ThreadChooser(2, max_interval=64)
    drive(c, lambda n, i: {2: 8.0, 1: 1.0}[n], 3000)  # busy: settles on 1
    assert c.best == 1
    used = drive(c, lambda n, i: {2: 0.55, 1: 1.0}[n], 1000)  # the load has gone
    back = next(i for i in range(len(used)) if all(n == 2 for n in used[i:i + 50]))
    assert back <= 64 + PROBE_CALLS


def test_a_load_that_rises_after_a_long_idle_spell_is_followed_within_a_window():
    c = ThreadChooser(2)
    drive(c, lambda n, i: {2: 0.55, 1: 1.0}[n], 20000)  # idle: probes backed off
    assert c.best == 2 and c.interval == c.max_interval
    used = drive(c, lambda n, i: {2: 8.0, 1: 1.0}[n], 100)  # two threads lose a core
    # The slow call, a window at the new level, then a probe that wins: no wait of
    # max_interval calls at 8x the cost.
    assert used.index(1) == WINDOW and all(n == 1 for n in used[WINDOW:])
    assert c.best == 1


def test_a_single_slow_call_costs_one_probe_and_keeps_the_count():
    c = ThreadChooser(2)
    costs = {2: 0.55, 1: 1.0}
    drive(c, lambda n, i: costs[n], 5000)
    used = drive(c, lambda n, i: 5.0 if i == 0 else costs[n], 200)  # one hiccup
    assert used.count(1) == PROBE_CALLS and c.best == 2


def test_noise_within_the_margin_does_not_switch():
    c = ThreadChooser(2)
    drive(c, lambda n, i: {2: 1.0, 1: 0.95}[n], 2000)  # 5 % is inside the switch margin
    assert c.best == 2


def test_small_calls_and_a_single_thread_are_not_timed():
    c = ThreadChooser(2, min_units=8)
    assert c._threads_for(3) == (2, False)
    one = ThreadChooser(1)
    assert one.options == (1,) and one._threads_for(100) == (1, False)
    with one.timed(100) as n:
        assert n == 1 and torch.get_num_threads() == 1


def test_timed_restores_the_thread_count():
    before = torch.get_num_threads()
    c = ThreadChooser(2)
    c.best = 1
    with c.timed(32) as n:
        assert n == 1 and torch.get_num_threads() == 1
    assert torch.get_num_threads() == before


def run_hash(tmp_path, policy, *sets):
    cfg, _ = build_config("quick", ["train.progress=false", "train.sim_threads=1",
                                    "il.episodes=8", "il.epochs=1", "rl.episodes=24",
                                    "rl.updates_per_episode=2",
                                    "train.parallel_envs=12", "rl.target_update_episodes=12",
                                    "validation.every_episodes=12", "validation.episodes=10",
                                    *sets])
    Trainer(policy, cfg, tmp_path).run()
    sd = torch.load(tmp_path / "model.pt", weights_only=False)["state_dict"]
    log = [",".join(line.split(",")[:12]) for line in
           (tmp_path / "log.csv").read_text().splitlines()]  # without the wall-time columns
    assert sum(line.startswith("val,") for line in log) == 2  # validations ran
    return hashlib.sha256(b"".join(v.numpy().tobytes() for v in sd.values())).hexdigest(), log


def flip_every_call(monkeypatch):
    """Make every ThreadChooser switch between 1 and 2 threads at every call: the worst
    case for a result that depended on the thread count or on the schedule of choices.
    Returns the iterator of calls (next() tells how many ran)."""
    flips = iter(range(10**9))
    monkeypatch.setattr(threads_mod.ThreadChooser, "_threads_for",
                        lambda self, units: ((1, 2)[next(flips) % 2], False))
    return flips


# Belief-RL whose lookahead steps the humans by its own motion head (rl.predictor = "motion").
MOTION_LOOKAHEAD = ("belief.motion_loss=0.1", "belief.newest_frame=beside", "rl.predictor=motion")


@pytest.mark.parametrize(("policy", "sets"), [
    ("prl", ()), ("sarl", ()), ("lstm_rl", ()), ("cadrl", ()), ("belief", ()),
    ("belief", MOTION_LOOKAHEAD),
    ("belief", ("belief.newest_frame=beside", "belief.track_axes=last")),
], ids=["prl", "sarl", "lstm_rl", "cadrl", "belief", "belief-motion-lookahead",
        "belief-last-axes"])
def test_the_thread_counts_change_only_the_speed(tmp_path, monkeypatch, capsys, policy, sets):
    one = run_hash(tmp_path / "t1", policy, "train.torch_threads=1",
                   "train.adaptive_threads=false", *sets)
    flips = flip_every_call(monkeypatch)
    flipping = run_hash(tmp_path / "flip", policy, "train.torch_threads=2", *sets)
    assert next(flips) > 100  # the chooser did run the rollouts, validations and targets
    assert one == flipping
    # Without a live display (train.progress = false) the log lines go to stderr.
    err = capsys.readouterr().err
    assert "validation after 12 episodes" in err and "candidate scoring" in err


def evaluated_episodes(run, out, *flags):
    assert evaluate_main(["--run", str(run), "--cases", "12", "--threads", "1",
                          "--out", str(out), *flags]) == 0
    return (out / "episodes.csv").read_text()


def test_the_evaluator_s_thread_counts_change_only_the_speed(tmp_path, monkeypatch):
    run = tmp_path / "run"
    run_hash(run, "prl", "train.torch_threads=1")
    fixed = evaluated_episodes(run, tmp_path / "e1", "--torch-threads", "1", "--fixed-threads")
    flips = flip_every_call(monkeypatch)
    flipping = evaluated_episodes(run, tmp_path / "e2", "--torch-threads", "2")
    assert next(flips) > 20  # every decision went through the chooser
    assert fixed == flipping
    assert evaluate_main(["--run", str(run), "--torch-threads", "-1"]) == 2

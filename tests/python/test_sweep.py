"""python -m prl_rs.sweep: sweep files, both backends, resumption after a kill, the summary.

The trials here are tiny (1 human, a few episodes, 4 test cases); most of
their time is the start-up of the trainer and evaluator subprocesses.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest
import tomli_w
import torch

from prl_rs.evaluate.config import parse_value
from prl_rs.evaluate.metrics import wilson_interval
from prl_rs.policies import POLICIES
from prl_rs.sweep import backends, summary
from prl_rs.sweep.cli import main
from prl_rs.sweep.run import _record_or_check, select
from prl_rs.sweep.spec import load, parse, toml_value, trainable_policies, warm_start_sources
from prl_rs.sweep.trial import (
    Job,
    _add_cpu,
    _run,
    clear_run,
    copy_run,
    held_jobs,
    holds_shorter_run,
    next_job,
    read_manifest,
    thread_env,
    warm_start_source,
)
from runlogs import read_log

TINY = """
name = "tiny"
config = "quick"
seeds = [0]

[overrides]
env = { num_humans = 1 }
il = { episodes = 4, epochs = 1, parallel_envs = 4 }
rl = { episodes = 16, updates_per_episode = 1 }
train = { parallel_envs = 4, checkpoint_every_rounds = 1 }
validation = { every_episodes = 0 }

[[grid]]
policies = ["prl", "cadrl"]
predictors = ["static"]

[eval]
test = ["--cases", "4"]
"""
IDS = ["prl-static-partial-seed0", "cadrl-static-partial-seed0"]


def write_sweep(tmp_path, text=TINY, name="tiny.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def wait_until(cond, timeout, what):
    deadline = time.time() + timeout
    while not cond():
        if time.time() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.1)


def alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(") ")[1][0] != "Z"  # a zombie has exited
    except FileNotFoundError:
        return False


def eval_metrics(sweep_dir, tid):
    data = json.loads((sweep_dir / "trials" / tid / "eval-test" / "metrics.json").read_text())
    return data["runs"][0]["metrics"]


def summary_rows(sweep_dir):
    """summary.json's rows without the git commits (others may commit meanwhile)."""
    sets = json.loads((sweep_dir / "summary.json").read_text())["eval_sets"]
    return {name: [{k: v for k, v in row.items() if k != "git_commits"} for row in es["rows"]]
            for name, es in sets.items()}


def weights(sweep_dir, tid):
    return torch.load(sweep_dir / "trials" / tid / "model.pt", weights_only=False)["state_dict"]


# ---- sweep files: checked before anything runs ---------------------------------------

def test_help_explains_every_flag(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    out = capsys.readouterr().out
    for flag in ("--out", "--backend", "--parallel", "--cpus", "--cpus-per-trial", "--address",
                 "--no-progress", "--dry-run"):
        assert flag in out


def test_shipped_table1_sweep_has_the_seven_rows_on_three_seeds_and_4_eval_sets():
    sweep = load("table1")
    assert list(sweep.evals) == ["test", "square", "h10", "visible"]
    seeds: dict[tuple, set] = {}
    for t in sweep.trials:
        seeds.setdefault(t.group, set()).add(t.seed)
    table1 = {(p, pred, "partial", "") for p in ("prl", "sarl") for pred in
              ("static", "constant_velocity")}
    table1 |= {("lstm_rl", "static", "partial", ""), ("cadrl", "static", "partial", ""),
               ("sarl", "constant_velocity", "full", "")}
    assert table1 <= set(seeds)  # (ablation rows may come on top)
    assert all(seeds[row] == {0, 1, 2} for row in table1)
    assert all(t.config == "paper" for t in sweep.trials)


def test_shipped_memory_sweep_runs_p_rl_without_the_shortcut_and_without_memory():
    sweep = load("memory")
    assert sweep.evals["nomemory"] == ["--no-memory"] and "test" in sweep.evals
    assert len(sweep.trials) == 6  # 2 predictors x 3 seeds
    assert all(t.policy == "prl" and t.overrides == {"prl.decision_input": "belief"}
               for t in sweep.trials)
    assert {(t.predictor, t.seed) for t in sweep.trials} == {
        (p, s) for p in ("static", "constant_velocity") for s in (0, 1, 2)}


def test_shipped_motion_sweep_pairs_the_motion_loss_with_its_absence_on_static():
    sweep = load("motion")
    assert sweep.evals["nomemory"] == ["--no-memory"] and "test" in sweep.evals
    assert len(sweep.trials) == 6  # 2 rows x 3 seeds
    base = {"belief.newest_frame": "beside", "rl.replay_timeouts": True}
    assert all(t.policy == "belief" and t.predictor == "static" for t in sweep.trials)
    rows = {tuple(sorted(t.overrides.items())) for t in sweep.trials}
    assert rows == {tuple(sorted(base.items())),
                    tuple(sorted({**base, "belief.motion_loss": 0.1}.items()))}
    assert [t.seed for t in sweep.trials[:2]] == [0, 0]  # the pair first, seed by seed


def test_shipped_axes_sweep_is_motions_rows_with_tracks_in_their_last_frames_axes():
    sweep, motion = load("axes"), load("motion")
    assert {k: v for k, v in sweep.evals.items() if k != "cvlookahead"} == motion.evals
    assert sweep.evals["cvlookahead"] == ["--predictor", "constant_velocity"]
    assert [t.seed for t in sweep.trials] == [t.seed for t in motion.trials]
    for axes, base in zip(sweep.trials, motion.trials, strict=True):
        assert axes.overrides == {**base.overrides, "belief.track_axes": "last"}
        assert (axes.policy, axes.predictor) == (base.policy, base.predictor)


def test_shipped_motion_weight_sweep_is_motions_head_row_at_weight_one():
    sweep, motion = load("motion_weight"), load("motion")
    extra = {"cvlookahead": ["--predictor", "constant_velocity"],
             "motionlookahead": ["--predictor", "motion"]}
    assert sweep.evals == {**motion.evals, **extra}
    with_head = next(t.overrides for t in motion.trials if "belief.motion_loss" in t.overrides)
    assert [(t.predictor, t.seed, t.overrides) for t in sweep.trials] == [
        ("static", s, {**with_head, "belief.motion_loss": 1.0}) for s in (0, 1, 2)]


def test_shipped_motion_lookahead_sweep_is_motions_first_row_with_the_heads_lookahead():
    sweep, motion = load("motion_lookahead"), load("motion")
    assert sweep.evals == motion.evals
    assert [(t.policy, t.predictor, t.seed) for t in sweep.trials] == [
        ("belief", "motion", s) for s in (0, 1, 2)]
    with_head = [t.overrides for t in motion.trials if "belief.motion_loss" in t.overrides]
    assert all(t.overrides == with_head[0] for t in sweep.trials)


def test_shipped_motion_lookahead_weight_sweep_is_motion_lookaheads_row_at_weight_one():
    sweep, base = load("motion_lookahead_weight"), load("motion_lookahead")
    assert sweep.evals == {**base.evals, "cvlookahead": ["--predictor", "constant_velocity"]}
    assert [(t.policy, t.predictor, t.seed, t.overrides) for t in sweep.trials] == [
        (t.policy, t.predictor, t.seed, {**t.overrides, "belief.motion_loss": 1.0})
        for t in base.trials]


def test_shipped_afterstate_motion_sweep_is_beliefs_afterstate_row_with_the_head():
    sweep, belief = load("afterstate_motion"), load("belief")
    assert sweep.evals == {**belief.evals, "nomemory": ["--no-memory"],
                           "cvlookahead": ["--predictor", "constant_velocity"]}
    after = [t for t in belief.trials if t.overrides == {"rl.value_states": "afterstate"}]
    assert [(t.policy, t.predictor, t.seed, t.overrides) for t in sweep.trials] == [
        (t.policy, t.predictor, t.seed, {**t.overrides, "belief.motion_loss": 1.0})
        for t in after]


def test_shipped_table1_ratio_sweep_is_table1_s_fastest_rows_at_belief_ratio_s_ratio():
    sweep, table1, ratio = load("table1_ratio"), load("table1"), load("belief_ratio")
    assert sweep.evals == ratio.evals  # the Belief-RL rows it is compared with
    plain = {(t.policy, t.predictor, t.observability, t.seed) for t in table1.trials
             if not t.overrides}
    rows = {(t.policy, t.predictor, t.observability, t.seed) for t in sweep.trials}
    assert rows == {(p, "constant_velocity", "partial", s)
                    for p in ("prl", "sarl") for s in (0, 1, 2)} and rows <= plain
    # the same ratio as belief_ratio's, named in each id so table1's ids stay apart
    assert {r.overrides["rl.updates_per_episode"] for r in ratio.trials} == {100}
    assert all(t.overrides == {"rl.updates_per_episode": 100} for t in sweep.trials)
    assert not {t.id for t in sweep.trials} & {t.id for t in table1.trials}


@pytest.mark.parametrize(("edit", "message"), [
    ('bogus = 1\n', r"unknown key\(s\) \['bogus'\]"),
    ("[[grid]]\npolicies = ['dqn']\n", r"grid\[1\]\.policies: \['dqn'\]"),
    ("[[grid]]\npolicies = ['prl']\npredictor = ['static']\n", "unknown key.*'predictor'"),
    ("[[grid]]\npolicies = ['prl']\noverrides = [{ 'rl.episodez' = 3 }]\n",
     "unknown config key 'rl.episodez'"),
    ("[[grid]]\npolicies = ['prl']\noverrides = [{ 'rl.predictor' = 'static' }]\n",
     "'rl.predictor' cannot be overridden"),
    ("[[grid]]\npolicies = ['prl']\noverrides = [{ 'env.num_humanz' = 3 }]\n", "num_humanz"),
])
def test_bad_sweep_file_names_the_key(tmp_path, edit, message):
    with pytest.raises(ValueError, match=message):
        load(write_sweep(tmp_path, edit + TINY if "grid" not in edit else TINY + edit))


@pytest.mark.parametrize(("flags", "message"), [
    ('["--num-humanz", "3"]', "unrecognized arguments: --num-humanz"),
    ('["--out", "x"]', "--out is set by the sweep"),
    ('["--torch-threads", "2"]', "--torch-threads is set by the sweep"),
    ('"--robot-visible"', "must be a list of evaluator flags"),
])
def test_bad_eval_set_names_the_set(tmp_path, flags, message):
    text = TINY.replace('test = ["--cases", "4"]', f"bad = {flags}")
    with pytest.raises(ValueError, match=f"eval.bad.*{message}|{message}"):
        load(write_sweep(tmp_path, text))


def test_sweep_knows_every_trainable_policy():
    assert set(trainable_policies()) == set(POLICIES)


@pytest.mark.parametrize("value", [3, 0.5, True, "static", [64, 64], "a \"quoted\" = b"])
def test_override_values_reach_the_trainer_unchanged(value):
    assert parse_value(toml_value(value)) == value


def test_grid_blocks_are_a_product_and_overrides_name_their_trials():
    sweep = parse(tomllib.loads(TINY + """
[[grid]]
policies = ["sarl"]
observability = ["partial", "full"]
seeds = [1, 2]
overrides = [{}, { rl = { lr = 0.01 } }]
"""))
    ids = [t.id for t in sweep.trials]
    assert len(ids) == 2 + 2 * 2 * 2
    assert "sarl-constant_velocity-full-rl.lr=0.01-seed2" in ids  # the config's predictor
    labels = {t.label for t in sweep.trials}
    assert labels == {"", "rl.lr=0.01"}


def test_seeds_order_runs_every_block_s_first_seed_first_and_keeps_the_sweep(tmp_path):
    text = TINY.replace("seeds = [0]", "seeds = [0, 1]") + """
[[grid]]
policies = ["sarl"]
predictors = ["static"]
"""
    blocks = load(write_sweep(tmp_path, text))
    seeds = load(write_sweep(tmp_path, 'order = "seeds"\n' + text, "s.toml"))
    assert [t.id for t in blocks.trials][:2] == ["prl-static-partial-seed0",
                                                 "prl-static-partial-seed1"]
    assert [t.id for t in seeds.trials] == [
        "prl-static-partial-seed0", "cadrl-static-partial-seed0", "sarl-static-partial-seed0",
        "prl-static-partial-seed1", "cadrl-static-partial-seed1", "sarl-static-partial-seed1"]
    # The order is how the trials run, not which: a sweep dir accepts either file.
    out = tmp_path / "out"
    out.mkdir()
    _record_or_check(blocks, out)
    _record_or_check(seeds, out)
    with pytest.raises(ValueError, match="order must be one of"):
        load(write_sweep(tmp_path, 'order = "seed"\n' + text, "bad.toml"))


def test_dry_run_splits_the_cpus_between_parallel_trials(tmp_path, capsys):
    f = write_sweep(tmp_path)
    assert main(["run", str(f), "--out", str(tmp_path / "s"), "--dry-run", "--cpus", "4",
                 "--parallel", "2"]) == 0
    out = capsys.readouterr().out
    assert "train.torch_threads=2" in out and "train.sim_threads=2" in out
    assert "--threads 2" in out and not (tmp_path / "s").exists()
    assert thread_env(2)["OMP_NUM_THREADS"] == "2" and thread_env(2)["MKL_NUM_THREADS"] == "2"


def test_only_runs_the_matching_trials_in_the_patterns_order(tmp_path, capsys):
    f = write_sweep(tmp_path, TINY.replace("seeds = [0]", "seeds = [0, 1]"))
    trials = load(f).trials
    assert [t.id for t in select(trials, None)] == [t.id for t in trials]
    # the patterns' order, each trial once, the sweep's order within a pattern
    assert [t.id for t in select(trials, ["*-seed1", "prl-*"])] == [
        "prl-static-partial-seed1", "cadrl-static-partial-seed1", "prl-static-partial-seed0"]
    assert main(["run", str(f), "--out", str(tmp_path / "s"), "--dry-run",
                 "--only", "cadrl-*-seed[1]"]) == 0
    out = capsys.readouterr().out
    assert "cadrl-static-partial-seed1 (to run)" in out and "seed0" not in out
    assert "prl-static" not in out
    # a pattern that matches nothing is a typo: refused before the dir is made
    assert main(["run", str(f), "--out", str(tmp_path / "s"), "--only", "sarl-*",
                 "--no-progress"]) == 2
    assert "--only 'sarl-*' matches no trial" in capsys.readouterr().out
    assert not (tmp_path / "s").exists()


@pytest.mark.skipif(not hasattr(os, "wait4"), reason="CPU time comes from wait4")
def test_a_step_s_cpu_seconds_leave_out_the_time_it_was_stopped(tmp_path):
    # 0.4 s of CPU, then 0.2 s asleep; stopped for 1.5 s on the way
    busy = ("import time\nt = time.process_time()\nwhile time.process_time() - t < 0.4: pass\n"
            "time.sleep(0.2)")
    rc, wall, cpu = _run([sys.executable, "-c", busy], tmp_path / "step.log", 1,
                         lambda p: (os.kill(p, signal.SIGSTOP), time.sleep(1.5),
                                    os.kill(p, signal.SIGCONT)))
    assert rc == 0 and wall >= 1.5 + 0.6
    assert 0.4 <= cpu < 1.5  # the busy loop and the interpreter's start-up, not the pause
    rc, _, _ = _run([sys.executable, "-c", "raise SystemExit(3)"], tmp_path / "s.log", 1,
                    lambda p: None)
    assert rc == 3  # the exit code still comes through
    # attempts add up; one without a figure (or from before it was recorded) voids the sum
    entry = {"seconds": 0.0}
    _add_cpu(entry, 2.0)
    _add_cpu(entry, 1.5)
    assert entry["cpu_seconds"] == 3.5
    _add_cpu(entry, None)
    _add_cpu(entry, 1.0)
    assert entry["cpu_seconds"] is None
    old = {"seconds": 100.0}  # a manifest written before cpu_seconds existed
    _add_cpu(old, 1.0)
    assert old["cpu_seconds"] is None


def test_ray_backend_without_ray_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(ValueError, match=r'pip install "\.\[sweep\]"'):
        backends.make_backend("ray", 1, 2, None)


def test_changed_sweep_file_is_refused(tmp_path, capsys):
    out = tmp_path / "s"
    out.mkdir()
    _record_or_check(load(write_sweep(tmp_path)), out)
    _record_or_check(load(write_sweep(tmp_path, "# a comment\n" + TINY)), out)  # same trials
    changed = write_sweep(tmp_path, TINY.replace("seeds = [0]", "seeds = [0, 1]"), "t2.toml")
    assert main(["run", str(changed), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().out
    assert "made by a different sweep" in err and "trials added" in err and "seed1" in err


def test_amend_changes_only_unstarted_trials(tmp_path):
    out = tmp_path / "s"
    out.mkdir()
    _record_or_check(load(write_sweep(tmp_path)), out)
    (out / "trials" / "prl-static-partial-seed0").mkdir(parents=True)  # started
    # cadrl (not started) -> sarl, and a seed added: allowed with amend, recorded
    amended = TINY.replace('["prl", "cadrl"]', '["prl", "sarl"]').replace(
        "seeds = [0]", "seeds = [0, 1]")
    with pytest.raises(ValueError, match="--amend when only trials that have not started"):
        _record_or_check(load(write_sweep(tmp_path, amended, "a.toml")), out)
    _record_or_check(load(write_sweep(tmp_path, amended, "a.toml")), out, amend=True)
    stored = json.loads((out / "sweep.json").read_text())
    assert "sarl-static-partial-seed1" in stored["trials"]
    assert "cadrl-static-partial-seed0" not in stored["trials"]
    assert "sarl" in (out / "sweep.toml").read_text()
    _record_or_check(load(write_sweep(tmp_path, amended, "a.toml")), out)  # now the same sweep
    # a started trial may not be removed or changed, nor the eval sets
    dropped = amended.replace('["prl", "sarl"]', '["sarl"]')
    with pytest.raises(ValueError, match="started trials prl-static-partial-seed0"):
        _record_or_check(load(write_sweep(tmp_path, dropped, "b.toml")), out, amend=True)
    # an added trial whose dir is already there (left by another sweep) is not "not started"
    (out / "trials" / "lstm_rl-static-partial-seed0").mkdir()
    added = amended.replace('["prl", "sarl"]', '["prl", "sarl", "lstm_rl"]')
    with pytest.raises(ValueError, match="started trials lstm_rl-static-partial-seed0"):
        _record_or_check(load(write_sweep(tmp_path, added, "d.toml")), out, amend=True)
    evals = amended.replace('test = ["--cases", "4"]', 'test = ["--cases", "5"]')
    with pytest.raises(ValueError, match="eval"):
        _record_or_check(load(write_sweep(tmp_path, evals, "c.toml")), out, amend=True)


# ---- the summary, on a made-up sweep dir ----------------------------------------------

SUMMARY_SWEEP = TINY.replace('policies = ["prl", "cadrl"]', 'policies = ["prl"]').replace(
    "seeds = [0]", "seeds = [0, 1, 2]")


def fake_trial(sweep_dir, tid, successes, n, nav, done=True, **meta):
    """A finished trial: its manifest and an evaluator metrics.json."""
    run = sweep_dir / "trials" / tid
    (run / "eval-test").mkdir(parents=True)
    (run / "trial.json").write_text(json.dumps(
        {"status": "done" if done else "running", "evals": {"test": {"done": done}}}))
    collisions = n - successes
    metrics = {"num_cases": n, "success_count": successes, "success_rate": successes / n,
               "collision_count": collisions, "collision_rate": collisions / n,
               "timeout_count": 0, "timeout_rate": 0.0, "nav_time_mean": nav,
               "nav_time_std": 1.0, "success_ci95": list(wilson_interval(successes, n))}
    result = {"method": "P-RL", "env_config": {"observability": "partial", "num_humans": 1,
                                              "scenario": "circle_crossing"},
              "runs": [{"name": tid, "metrics": metrics}], **meta}
    (run / "eval-test" / "metrics.json").write_text(json.dumps(result))


@pytest.fixture
def made_up_sweep(tmp_path):
    out = tmp_path / "s"
    out.mkdir()
    _record_or_check(load(write_sweep(tmp_path, SUMMARY_SWEEP)), out)
    return out


def test_summary_pools_seeds_with_a_wilson_interval(made_up_sweep):
    for seed, (k, nav) in enumerate([(90, 11.0), (80, 12.0), (85, 13.0)]):
        fake_trial(made_up_sweep, f"prl-static-partial-seed{seed}", k, 100, nav,
                   policy="prl", predictor="static", train_seed=seed)
    assert main(["summary", str(made_up_sweep)]) == 0
    s = json.loads((made_up_sweep / "summary.json").read_text())
    (row,) = s["eval_sets"]["test"]["rows"]
    assert row["seeds_done"] == 3 and [r["seed"] for r in row["per_seed"]] == [0, 1, 2]
    assert row["mean"]["success_rate"]["mean"] == pytest.approx(0.85)
    assert row["mean"]["success_rate"]["std"] == pytest.approx(0.05)  # sample std
    assert row["mean"]["nav_time_mean"]["mean"] == pytest.approx(12.0)
    assert row["pooled_success"]["ci95"] == pytest.approx(list(wilson_interval(255, 300)))
    md = (made_up_sweep / "summary.md").read_text()
    assert "| P-RL | static | partial | - | 3/3 | 0.850 ± 0.050 |" in md
    csv_rows = (made_up_sweep / "summary.csv").read_text().splitlines()
    assert len(csv_rows) == 1 + 1 + 3  # header, the pooled row, one per seed


def test_summary_shows_unfinished_seeds_as_missing(made_up_sweep):
    fake_trial(made_up_sweep, "prl-static-partial-seed0", 90, 100, 11.0)
    fake_trial(made_up_sweep, "prl-static-partial-seed1", 10, 100, 11.0, done=False)
    s = summary.build(made_up_sweep)
    (row,) = s["eval_sets"]["test"]["rows"]
    assert (row["seeds_done"], row["seeds_planned"]) == (1, 3)
    assert s["trials"]["done"] == 1 and s["trials"]["running"] == 1


@pytest.mark.parametrize(("meta", "message"), [
    ({"predictor": "constant_velocity"}, "predictor = 'constant_velocity'"),
    ({"train_seed": 7}, "train_seed = 7"),
    ({"method": "SARL"}, "method = 'SARL'"),
])
def test_summary_refuses_to_pool_a_mismatched_run(made_up_sweep, meta, message):
    fake_trial(made_up_sweep, "prl-static-partial-seed0", 90, 100, 11.0, **meta)
    with pytest.raises(ValueError, match=message):
        summary.build(made_up_sweep)


def test_summary_refuses_seeds_tested_on_different_crowds(made_up_sweep):
    fake_trial(made_up_sweep, "prl-static-partial-seed0", 90, 100, 11.0, num_humans=1)
    fake_trial(made_up_sweep, "prl-static-partial-seed1", 90, 100, 11.0, num_humans=10)
    with pytest.raises(ValueError, match="differs from the other seeds"):
        summary.build(made_up_sweep)


# ---- real trials ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted run of the tiny sweep: on Ray (its local mode) where it is
    installed, else on the local backend. One CPU per trial, as in the kill test."""
    tmp = tmp_path_factory.mktemp("reference")
    f = write_sweep(tmp)
    out = tmp / "sweep"
    try:
        import ray
    except ImportError:
        assert main(["run", str(f), "--out", str(out), "--cpus", "1", "--no-progress"]) == 0
        return out, "local"
    ray.init(num_cpus=2, include_dashboard=False)
    try:
        rc = main(["run", str(f), "--out", str(out), "--backend", "ray", "--parallel", "2",
                   "--cpus-per-trial", "1", "--no-progress"])
    finally:
        ray.shutdown()
    assert rc == 0
    return out, "ray"


def test_ray_backend_runs_the_sweep(reference):
    out, backend = reference
    if backend != "ray":
        pytest.skip("ray is not installed (pip install '.[sweep]')")
    for tid in IDS:
        m = read_manifest(out / "trials" / tid)
        assert m["status"] == "done" and m["threads"] == 1
        with open(out / "trials" / tid / "config.toml", "rb") as f:
            train = tomllib.load(f)["train"]
        assert (train["torch_threads"], train["sim_threads"]) == (1, 1)
    rows = json.loads((out / "summary.json").read_text())["eval_sets"]["test"]["rows"]
    assert [r["method"] for r in rows] == ["P-RL", "CADRL"]
    assert all(r["seeds_done"] == 1 and r["pooled_success"]["episodes"] == 4 for r in rows)
    assert (out / "summary.md").is_file() and (out / "summary.csv").is_file()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_killed_sweep_resumes_without_redoing_finished_trials(tmp_path, reference):
    ref, _ = reference
    f = write_sweep(tmp_path)
    out = tmp_path / "sweep"
    first, second = out / "trials" / IDS[0], out / "trials" / IDS[1]
    # A sweep dir as the tiny sweep leaves it when stopped right after its first
    # trial (copied from the reference run, which saves a training here).
    shutil.copytree(ref, out)
    shutil.rmtree(second)
    finished = (first / "trial.json").read_text(), (first / "model.pt").stat().st_mtime_ns
    cmd = [sys.executable, "-m", "prl_rs.sweep", "run", str(f), "--out", str(out), "--cpus",
           "1", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        # SIGKILL while the second trial trains (it has written a checkpoint).
        wait_until(lambda: (second / "checkpoint.pt").exists() or proc.poll() is not None,
                   600, "the second trial's first checkpoint")
        assert proc.poll() is None, "the sweep ended before it could be killed"
        trainer = read_manifest(second)["pid"]
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    finally:
        if proc.poll() is None:
            proc.kill()
    wait_until(lambda: not alive(trainer), 30, "the orphaned trainer to die with the sweep")
    assert read_manifest(second)["status"] == "running"
    mid_training = not (second / "model.pt").exists()  # else it was killed while evaluating

    assert subprocess.run(cmd, capture_output=True).returncode == 0
    assert ((first / "trial.json").read_text(), (first / "model.pt").stat().st_mtime_ns) == \
        finished  # the finished trial was not run again
    assert read_manifest(second)["attempts"] == 2 and read_manifest(second)["status"] == "done"
    for m in (read_manifest(first), read_manifest(second)):  # CPU time of every step
        assert 0 < m["train"]["cpu_seconds"] and all(
            0 < e["cpu_seconds"] for e in m["evals"].values())
    if mid_training:  # the trainer was run again, with --resume
        assert (second / "train.log").read_text().count("-m prl_rs.train") == 2
    # The same result as the uninterrupted sweep.
    assert eval_metrics(out, IDS[1]) == eval_metrics(ref, IDS[1])
    a, b = weights(out, IDS[1]), weights(ref, IDS[1])
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert summary_rows(out) == summary_rows(ref)


def test_only_leaves_the_other_trials_unstarted(tmp_path, reference):
    ref, _ = reference
    f = write_sweep(tmp_path)
    out = tmp_path / "sweep"
    shutil.copytree(ref, out)
    shutil.rmtree(out / "trials" / IDS[1])  # not started
    assert main(["run", str(f), "--out", str(out), "--cpus", "1", "--no-progress",
                 "--only", IDS[0]]) == 0  # done already: nothing to run
    assert not (out / "trials" / IDS[1]).exists()
    rows = summary_rows(out)["test"]  # the finished trial, the other one missing
    assert [(r["method"], r["seeds_done"]) for r in rows] == [("P-RL", 1), ("CADRL", 0)]


WARM = TINY.replace('policies = ["prl", "cadrl"]', 'policies = ["prl"]').replace(
    'predictors = ["static"]', 'predictors = ["static"]\noverrides = [{}, { "rl.episodes" = 32 }]')
SHORT, LONG = "prl-static-partial-seed0", "prl-static-partial-rl.episodes=32-seed0"


def test_warm_start_sources_are_the_same_trial_trained_for_fewer_episodes(tmp_path):
    sweep = load(write_sweep(tmp_path, WARM.replace("seeds = [0]", "seeds = [0, 1]") + """
[[grid]]
policies = ["prl"]
predictors = ["static"]
overrides = [{ "rl.episodes" = 8 }, { "rl.episodes" = 8, "rl.lr" = 0.5 }]
"""))
    trials = {t.id: t for t in sweep.trials}
    assert [t.id for t in warm_start_sources(trials[LONG], sweep.trials)] == [
        SHORT, "prl-static-partial-rl.episodes=8-seed0"]  # longest first; not seed 1, not rl.lr
    assert warm_start_sources(trials[SHORT], sweep.trials) == [trials[
        "prl-static-partial-rl.episodes=8-seed0"]]
    assert warm_start_sources(trials["prl-static-partial-rl.episodes=8-seed0"],
                              sweep.trials) == []
    # A source whose last round is short (10 episodes, rounds of 4) is never one.
    other = load(write_sweep(tmp_path, WARM.replace("{}", '{ "rl.episodes" = 10 }'), "b.toml"))
    assert warm_start_sources(other.trials[1], other.trials) == []


def _finished_run(run_dir, trial, episodes, *sets, done=True):
    """A trial dir as a finished training of ``trial`` at ``episodes`` leaves it."""
    from prl_rs.evaluate.config import resolve_env_config
    from prl_rs.train.config import build_config, stored

    cfg, _ = build_config(trial.config, [*trial.train_sets(), f"rl.episodes={episodes}", *sets],
                          trial.seed)
    cfg["env"] = resolve_env_config(cfg["env"])
    run_dir.mkdir(parents=True)
    (run_dir / "trial.json").write_text(json.dumps({"train": {"done": done}}))
    with (run_dir / "config.toml").open("wb") as f:
        tomli_w.dump({"policy": {"name": trial.policy}, **stored(cfg)}, f)
    (run_dir / "run_info.json").write_text(json.dumps({"commits": ["abc"]}))
    (run_dir / "checkpoint.pt").write_text("x")
    return str(run_dir)


def test_a_warm_start_needs_a_finished_source_with_the_trial_s_config(tmp_path):
    trial = next(t for t in load(write_sweep(tmp_path, WARM)).trials if t.id == LONG)
    assert trial.parallel_envs == 4
    sources = (("running", _finished_run(tmp_path / "a", trial, 16, done=False)),
               ("short-round", _finished_run(tmp_path / "b", trial, 14)),
               ("drifted", _finished_run(tmp_path / "c", trial, 12, "rl.lr=0.5")),
               ("whole", _finished_run(tmp_path / "d", trial, 8)))
    source, skipped = warm_start_source(Job(trial, str(tmp_path / "t"), 1, {}, sources))
    assert source == {"from": "whole", "rl_episodes": 8, "commits": ["abc"], "environments": None}
    assert len(skipped) == 2 and "last round was short" in skipped[0]
    assert "differs in ['rl.lr']" in skipped[1]
    assert warm_start_source(Job(trial, str(tmp_path / "t"), 1, {}, sources[:3]))[0] is None
    # A run dir holding the copy is extended; one at the trial's own length is resumed, and
    # so is the trial's own shorter run (no warm start named: --resume refuses it, clearly).
    assert not holds_shorter_run(tmp_path / "d", trial)
    (tmp_path / "d" / "trial.json").write_text(json.dumps({"warm_start": source}))
    assert holds_shorter_run(tmp_path / "d", trial)
    assert not holds_shorter_run(tmp_path / "t", trial)
    longer = Path(_finished_run(tmp_path / "e", trial, 32))
    (longer / "trial.json").write_text(json.dumps({"warm_start": source}))
    assert not holds_shorter_run(longer, trial)


def test_a_job_waits_for_its_warm_start_source_to_finish_training(tmp_path):
    trials = {t.id: t for t in load(write_sweep(tmp_path, WARM)).trials}
    source = tmp_path / "short"
    short = Job(trials[SHORT], str(source), 1, {})
    long = Job(trials[LONG], str(tmp_path / "long"), 1, {}, ((SHORT, str(source)),))
    pending = [long]
    assert next_job(pending, [short]) is None and pending == [long]  # the source trains
    assert held_jobs(pending, [short]) == [(long, SHORT)]  # what the display names
    pending = [long, short]
    assert next_job(pending, []) is short and pending == [long]  # sources go first
    source.mkdir()
    (source / "trial.json").write_text(json.dumps({"train": {"done": True}}))
    (source / "config.toml").write_text("")
    (source / "checkpoint.pt").write_text("")
    assert held_jobs(pending, [short]) == []
    assert next_job(pending, [short]) is long  # trained, now evaluating: go
    pending = [Job(trials[LONG], str(tmp_path / "long"), 1, {}, ((SHORT, str(tmp_path / "x")),))]
    assert next_job(pending, []) is not None  # a source not in this run: nothing to wait for
    # No wait for a job that has a run of its own, or whose longer source has trained.
    busy = Job(trials[SHORT], str(tmp_path / "busy"), 1, {})
    waiting = Job(trials[LONG], str(tmp_path / "long"), 1, {}, ((SHORT, str(tmp_path / "busy")),))
    assert next_job([waiting], [busy]) is None
    (tmp_path / "long").mkdir()
    (tmp_path / "long" / "checkpoint.pt").write_text("")
    assert next_job([waiting], [busy]) is waiting
    fresh = Job(trials[LONG], str(tmp_path / "fresh"), 1, {},
                (("longer-source", str(source)), (SHORT, str(tmp_path / "busy"))))
    assert next_job([fresh], [busy]) is fresh


def test_a_warm_started_trial_equals_the_trial_trained_from_the_start(tmp_path, capsys):
    f = write_sweep(tmp_path, WARM)
    warm, cold = tmp_path / "warm", tmp_path / "cold"
    # Two at a time: the 32-episode trial waits for the 16-episode one to finish training.
    assert main(["run", str(f), "--out", str(warm), "--parallel", "2", "--cpus-per-trial", "1",
                 "--no-progress"]) == 0
    # The held trial is named once, with what it waits for (the slot it leaves is idle).
    said = capsys.readouterr().out.replace("\n", "")
    assert said.count(f"hold {LONG}: it warm-starts from {SHORT}") == 1
    assert main(["run", str(f), "--out", str(cold), "--cpus", "1", "--no-progress",
                 "--only", LONG, "--no-warm-start"]) == 0
    m = read_manifest(warm / "trials" / LONG)
    assert m["status"] == "done" and m["warm_start"]["from"] == SHORT
    assert m["warm_start"]["rl_episodes"] == 16 and m["warm_start"]["commits"]
    assert m["warm_start"]["environments"]
    assert "warm_start" not in read_manifest(cold / "trials" / LONG)
    log = (warm / "trials" / LONG / "train.log").read_text()
    assert "--extend" in log and "--resume" not in log
    info = json.loads((warm / "trials" / LONG / "run_info.json").read_text())
    assert info["extensions"] == [{"rl_episodes_from": 16, "rl_episodes_to": 32}]
    # Its own evaluation, not the source's copied
    assert (warm / "trials" / LONG / "eval-test.log").read_text().count("prl_rs.evaluate") == 1
    # The same model, training log and test figures as training it from the start.
    a, b = weights(warm, LONG), weights(cold, LONG)
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert read_log(warm / "trials" / LONG) == read_log(cold / "trials" / LONG)
    assert eval_metrics(warm, LONG) == eval_metrics(cold, LONG)
    # The source is untouched.
    assert read_manifest(warm / "trials" / SHORT)["status"] == "done"
    assert "episodes = 16" in (warm / "trials" / SHORT / "config.toml").read_text()


def test_clear_run_removes_a_cut_short_copy_but_not_the_trial_s_own_files(tmp_path):
    for name in ("model.pt", "tb/events", ".warm-start/checkpoint.pt", "trial.json",
                 "train.log", "eval-test/metrics.json"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(name)
    clear_run(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["eval-test", "train.log", "trial.json"]


def test_copy_run_leaves_the_source_s_manifest_logs_and_evaluations(tmp_path):
    src, dst = tmp_path / "src", tmp_path / "dst"
    for name in ("checkpoint.pt", "config.toml", "log.csv", "model.pt", "trial.json",
                 "train.log", "eval-test.log", "eval-test/metrics.json", "tb/events"):
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        (src / name).write_text(name)
    (dst / "tb").mkdir(parents=True)
    (dst / "tb" / "stale").write_text("an attempt that died before its first checkpoint")
    (dst / "train.log").write_text("mine")
    copy_run(src, dst)
    assert sorted(p.name for p in dst.iterdir()) == [
        "checkpoint.pt", "config.toml", "log.csv", "model.pt", "tb", "train.log"]
    assert (dst / "train.log").read_text() == "mine"
    assert [p.name for p in (dst / "tb").iterdir()] == ["events"]


def test_an_exported_trial_re_evaluates_to_the_sweep_s_figures(tmp_path, reference):
    from prl_rs.evaluate.cli import main as evaluate
    from prl_rs.sweep.export import export

    ref, _ = reference
    export(ref, tmp_path / "out")
    trial = tmp_path / "out" / "trials" / IDS[0]
    assert evaluate(["--run", str(trial), "--cases", "4", "--out", str(tmp_path / "again"),
                     "--threads", "1"]) == 0
    again = json.loads((tmp_path / "again" / "metrics.json").read_text())["runs"][0]["metrics"]
    assert again == eval_metrics(ref, IDS[0])


def test_export_copies_finished_trials_and_models_without_checkpoints(tmp_path, made_up_sweep):
    from prl_rs.sweep.export import export

    sweep = made_up_sweep
    for seed in (0, 1, 2):
        fake_trial(sweep, f"prl-static-partial-seed{seed}", 80 + seed, 100, 11.0,
                   policy="prl", predictor="static", train_seed=seed)
        d = sweep / "trials" / f"prl-static-partial-seed{seed}"
        for name in ("config.toml", "log.csv", "checkpoint.pt", "model.pt", "predictor.json",
                     "eval-test.log"):
            (d / name).write_text("x")
    # Seed 2 is still running, though its test evaluation is done: the sweep dir's own
    # summary counts it, the export (its trials and its summary) must not.
    running = sweep / "trials" / "prl-static-partial-seed2" / "trial.json"
    running.write_text(json.dumps({"status": "running", "evals": {"test": {"done": True}}}))
    assert main(["summary", str(sweep)]) == 0
    assert json.loads((sweep / "summary.json").read_text())[
        "eval_sets"]["test"]["rows"][0]["seeds_done"] == 3
    assert export(sweep, tmp_path / "out") == ["prl-static-partial-seed0",
                                               "prl-static-partial-seed1"]
    out = tmp_path / "out"
    assert (out / "summary.md").is_file() and (out / "sweep.json").is_file()
    (row,) = json.loads((out / "summary.json").read_text())["eval_sets"]["test"]["rows"]
    assert row["seeds_done"] == 2 and row["pooled_success"]["count"] == 80 + 81
    trial = out / "trials" / "prl-static-partial-seed0"
    assert (trial / "eval-test" / "metrics.json").is_file() and (trial / "log.csv").is_file()
    assert (trial / "predictor.json").is_file()  # a learned predictor's held-out error
    assert not (trial / "checkpoint.pt").exists()
    assert (trial / "model.pt").read_text() == "x"  # the trained network, for --run
    assert not (trial / "eval-test.log").exists()  # a subprocess log, not an eval set
    assert not (out / "trials" / "prl-static-partial-seed2").exists()
    with pytest.raises(ValueError, match="not a sweep dir"):
        export(tmp_path / "out" / "trials", tmp_path / "x")
    assert main(["export", str(sweep), str(tmp_path / "light"), "--no-models"]) == 0
    light = tmp_path / "light" / "trials" / "prl-static-partial-seed0"
    assert (light / "log.csv").is_file() and not (light / "model.pt").exists()

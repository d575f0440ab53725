"""The evaluation runner, reports, Table 1 comparison and the CLI end to end.

The runner's bookkeeping is checked against a scripted fake batch env with
known answers; the CLI runs for real on the Rust simulator (a few cases)."""

import csv
import json
import math
import shutil

import numpy as np
import pytest

from prl_rs import _crowdsim
from prl_rs.evaluate import compare as cmp
from prl_rs.evaluate import identity as ident
from prl_rs.evaluate import report
from prl_rs.evaluate.cli import main
from prl_rs.evaluate.config import resolve_env_config
from prl_rs.evaluate.evaluation import evaluate_policy, gather
from prl_rs.evaluate.runner import case_seeds, run_cases

DT = 0.25
GAMMA = 0.9

needs_env = pytest.mark.skipif(
    not hasattr(_crowdsim, "BatchEnv"), reason="extension built without BatchEnv"
)


def script(seed):
    """Fake episode of a seed: length, final event, per-step dmin."""
    length = seed % 4 + 2
    event = 1 + seed % 3
    dmin = [0.1 if t % 2 else 0.5 for t in range(length)]
    return length, event, dmin


class FakeBatch:
    """Robot walks +y by 0.25 per step whatever the action; episodes end as scripted;
    ended envs are frozen (no autoreset), as docs/interfaces.md specifies."""

    def __init__(self, config, n, threads):
        self.n = n

    def reset(self, seeds):
        self.seeds = [int(s) for s in seeds]
        self.t = np.zeros(self.n, dtype=int)
        self.alive = np.ones(self.n, dtype=bool)
        self.pos = np.tile([0.0, -4.0], (self.n, 1))
        self._rew = np.zeros(self.n)
        self._ev = np.zeros(self.n, dtype=np.uint8)
        self._dmin = np.full(self.n, np.inf)

    def step_continuous(self, actions):
        assert actions.shape == (self.n, 2)
        self._rew[:] = 0.0
        for i, s in enumerate(self.seeds):
            if not self.alive[i]:
                continue
            length, event, dmin = script(s)
            t = self.t[i]
            self.pos[i, 1] += 0.25
            self._dmin[i] = dmin[t]
            self.t[i] += 1
            if self.t[i] == length:
                self._ev[i] = event
                self._rew[i] = {1: 1.0, 2: -0.25, 3: 0.0}[event]
                self.alive[i] = False
            else:
                self._rew[i] = -0.05 if dmin[t] < 0.2 else 0.0

    def robot_obs(self):
        o = np.zeros((self.n, 9))
        o[:, :2] = self.pos
        o[:, 5:7] = [0.0, 4.0]
        o[:, 7] = 0.3
        o[:, 8] = 1.0
        return o

    def human_obs(self):
        return np.zeros((self.n, 1, 4))

    def reward(self):
        return self._rew.copy()

    def event(self):
        return self._ev.copy()

    def dmin(self):
        return self._dmin.copy()


class StillPolicy:
    def __init__(self):
        self.calls = 0

    def reset(self, n):
        self.n = n

    def act(self, env, obs):
        self.calls += 1
        assert obs["robot"].shape == (self.n, 9)
        return np.zeros((self.n, 2))


def expected(seed):
    length, event, dmin = script(seed)
    rewards = [(-0.05 if d < 0.2 else 0.0) for d in dmin[:-1]]
    rewards.append({1: 1.0, 2: -0.25, 3: 0.0}[event])
    ret = sum(GAMMA ** (t * DT * 1.0) * r for t, r in enumerate(rewards))
    danger = [d for d in dmin[:-1] if d < 0.2]
    return {
        "steps": length,
        "event": event,
        "ret": ret,
        "danger": len(danger),
        "danger_sum": sum(danger),
        "min_sep": min(dmin),
    }


def test_case_seeds_follow_crowdnav():
    assert case_seeds(3) == [1000, 1001, 1002]
    assert case_seeds(2, offset=10) == [1010, 1011]
    with pytest.raises(ValueError, match="cases"):
        case_seeds(0)


@pytest.mark.parametrize("chunk", [None, 3])
def test_runner_bookkeeping_against_scripted_episodes(chunk):
    seeds = list(range(1000, 1010))
    policy = StillPolicy()
    records, _ = run_cases(
        policy, {"time_step": DT}, seeds, gamma=GAMMA, chunk=chunk, env_factory=FakeBatch
    )
    assert [r["seed"] for r in records] == seeds
    for r in records:
        e = expected(r["seed"])
        assert r["steps"] == e["steps"] and r["event"] == e["event"]
        assert r["time"] == pytest.approx(e["steps"] * DT)
        assert r["discounted_return"] == pytest.approx(e["ret"])
        assert r["path_length"] == pytest.approx(0.25 * e["steps"])
        assert r["danger_steps"] == e["danger"]
        assert r["danger_dmin_sum"] == pytest.approx(e["danger_sum"])
        assert r["min_separation"] == pytest.approx(e["min_sep"])
    # the loop stops as soon as every env has ended
    longest = max(script(s)[0] for s in seeds)
    assert policy.calls == (
        longest
        if chunk is None
        else sum(max(script(s)[0] for s in seeds[i : i + 3]) for i in range(0, 10, 3))
    )


def test_runner_traces_have_steps_plus_one_frames():
    _, traces = run_cases(
        StillPolicy(), {"time_step": DT}, [1001, 1003], trace_seeds=[1003], env_factory=FakeBatch
    )
    tr = traces[1003]
    assert len(tr.robot) == script(1003)[0] + 1 == len(tr.humans)
    assert tr.event == script(1003)[1]
    assert np.allclose(tr.robot[-1], [0.0, -4.0 + 0.25 * script(1003)[0]])


def test_runner_rejects_bad_arguments():
    with pytest.raises(ValueError, match="seeds"):
        run_cases(StillPolicy(), {}, [], env_factory=FakeBatch)
    with pytest.raises(ValueError, match="gamma"):
        run_cases(StillPolicy(), {}, [1], gamma=1.5, env_factory=FakeBatch)


def _identity(method, predictor="static", seed=0, observability="partial", il_source="finite_difference"):
    from prl_rs.evaluate.identity import baseline_identity

    if method == "ORCA":
        return baseline_identity("orca", {"observability": "partial", "scenario": "circle_crossing",
                                          "num_humans": 5})
    return {"method": method, "policy": method.lower(), "predictor": predictor,
            "observability": observability, "il_source": il_source, "train_seed": seed,
            "scenario": "circle_crossing", "num_humans": 5, "git_commit": "abc"}


def _result(tmp_path, name, method, seeds, identity=None):
    run, _ = evaluate_policy(
        StillPolicy(),
        {"time_step": DT},
        seeds,
        name=name,
        source="fake",
        gamma=GAMMA,
        env_factory=FakeBatch,
    )
    return gather(
        [run], label=method, method=method, config={"time_step": DT}, seeds=seeds, gamma=GAMMA,
        extra=identity,
    )


def test_outputs_json_csv_and_aggregate(tmp_path):
    seeds = case_seeds(12)
    runs = []
    for k in range(3):
        run, _ = evaluate_policy(
            StillPolicy(),
            {"time_step": DT},
            seeds[k:],
            name=f"s{k}",
            source="fake",
            gamma=GAMMA,
            env_factory=FakeBatch,
        )
        runs.append(run)
    result = gather(
        runs, label="P-RL", method="P-RL", config={"time_step": DT}, seeds=seeds, gamma=GAMMA
    )
    report.print_result(result)
    paths = report.write_outputs(result, tmp_path)
    data = json.loads(paths[0].read_text())
    rates = [r["metrics"]["success_rate"] for r in data["runs"]]
    assert data["aggregate"]["success_rate"]["mean"] == pytest.approx(np.mean(rates))
    assert data["aggregate"]["success_rate"]["std"] == pytest.approx(np.std(rates, ddof=1))
    assert data["runs"][0]["metrics"]["collision_seeds"] == [s for s in seeds if script(s)[1] == 2]
    with paths[1].open() as f:
        rows = list(csv.DictReader(f))
    assert [r["run"] for r in rows] == ["s0", "s1", "s2", "mean", "std"]
    with paths[2].open() as f:
        episodes = list(csv.DictReader(f))
    assert len(episodes) == 12 + 11 + 10
    # records are kept in memory after writing
    assert result["runs"][0]["records"]


def test_compare_table_has_ours_beside_the_paper(tmp_path):
    for name, method, seed in (("a", "P-RL", 0), ("b", "P-RL", 1), ("c", "ORCA", None)):
        report.write_outputs(_result(tmp_path, name, method, case_seeds(8),
                                     _identity(method, seed=seed)), tmp_path / name)
    rows = cmp.comparison_rows(cmp.load_results([tmp_path / "a", tmp_path / "b", tmp_path / "c"]))
    assert [r["method"] for r in rows] == ["P-RL (static)", "ORCA"]
    assert rows[0]["runs"] == 2 and rows[0]["train_seeds"] == [0, 1]
    assert rows[0]["paper"] == (0.90, 0.05, 12.21)
    assert rows[1]["paper"] is None
    md = cmp.to_markdown(rows)
    assert "| P-RL (static), 2 seeds |" in md and "0.90" in md and "12.21" in md
    assert "reported in the P-RL paper" in md
    assert (
        main(
            ["--compare", str(tmp_path / "a"), str(tmp_path / "c"), "--out", str(tmp_path / "cmp")]
        )
        == 0
    )
    assert "ORCA" in (tmp_path / "cmp" / "table1.md").read_text()


def test_compare_pools_only_runs_that_differ_in_the_training_seed(tmp_path):
    dirs = {
        "static0": _identity("P-RL", "static", 0),
        "static1": _identity("P-RL", "static", 1),
        "cv0": _identity("P-RL", "constant_velocity", 0),
        "oracle0": _identity("P-RL", "oracle", 0),
        "full0": _identity("SARL", "constant_velocity", 0, observability="full"),
        "demos0": _identity("P-RL", "static", 0, il_source="oracle"),
    }
    other_commit = {**_identity("P-RL", "static", 2), "git_commit": "def"}
    dirs["static2_other_code"] = other_commit
    for name, identity in dirs.items():
        report.write_outputs(_result(tmp_path, name, identity["method"], case_seeds(8), identity),
                             tmp_path / name)
    # The same agent evaluated on other cases is not pooled either.
    report.write_outputs(_result(tmp_path, "static0_h", "P-RL", case_seeds(6),
                                 _identity("P-RL", "static", 0)), tmp_path / "static0_h")
    rows = cmp.comparison_rows(cmp.load_results([tmp_path / n for n in [*dirs, "static0_h"]]))
    labels = [r["method"] for r in rows]
    assert labels[0] == "P-RL (static) [static0]" and rows[0]["runs"] == 2
    assert "P-RL (const. vel.)" in labels and "P-RL (oracle)" in labels
    assert "SARL (const. vel., full obs.)" in labels
    assert "P-RL (static, oracle demos)" in labels
    assert len(rows) == 7  # static{0,1}; cv; oracle; full; demos; other commit; other cases
    by_label = {r["method"]: r for r in rows}
    assert by_label["P-RL (oracle)"]["paper"] is None  # hidden state: not the paper's setting
    assert by_label["P-RL (static, oracle demos)"]["paper"] is None
    assert by_label["SARL (const. vel., full obs.)"]["paper"] is None


def test_labels_name_the_ablation_settings_a_run_was_trained_with(tmp_path):
    base = {"env": {"observability": "partial"}, "rl": {"predictor": "static"},
            "train": {"seed": 0}}

    def label(policy, **tables):
        cfg = {t: {**base.get(t, {}), **tables.get(t, {})} for t in {*base, *tables}}
        return ident.label(ident.run_identity(tmp_path, cfg, policy))

    assert label("belief") == "Belief-RL (static)"
    assert label("belief", rl={"value_states": "afterstate"}, belief={"newest_frame": "beside"}
                 ) == "Belief-RL (static, afterstate values, newest frame beside)"
    assert label("belief", belief={"newest_frame": "beside", "motion_loss": 0.1}
                 ) == "Belief-RL (static, newest frame beside, motion loss 0.1)"
    assert label("belief", rl={"predictor": "motion"}, belief={"motion_loss": 0.1}
                 ) == "Belief-RL (motion head, motion loss 0.1)"
    # A setting of another policy's table names nothing.
    assert label("prl", env={"shuffle_humans": True}, rl={"replay_timeouts": True},
                 belief={"newest_frame": "beside"}
                 ) == "P-RL (static, timeouts replayed, shuffled rows)"


def test_compare_refuses_one_training_seed_twice(tmp_path):
    for name in ("a", "b"):
        report.write_outputs(_result(tmp_path, name, "P-RL", case_seeds(8),
                                     _identity("P-RL", seed=0)), tmp_path / name)
    with pytest.raises(ValueError, match="training seed 0"):
        cmp.load_results([tmp_path / "a", tmp_path / "b"])


def test_compare_never_pools_files_without_identity(tmp_path):
    for name in ("a", "b"):
        report.write_outputs(_result(tmp_path, name, "P-RL", case_seeds(8)), tmp_path / name)
    rows = cmp.comparison_rows(cmp.load_results([tmp_path / "a", tmp_path / "b"]))
    assert [r["method"] for r in rows] == ["P-RL [a]", "P-RL [b]"]
    assert all(r["paper"] is None for r in rows)


def test_compare_missing_metrics_is_a_clear_error(tmp_path, capsys):
    assert main(["--compare", str(tmp_path)]) == 2
    assert "metrics.json" in capsys.readouterr().out


def test_cli_rejects_bad_input(tmp_path, capsys):
    assert main(["--cases", "3"]) == 2
    assert "nothing to evaluate" in capsys.readouterr().out
    assert main(["--policy", "orca", "--run", str(tmp_path)]) == 2
    assert main(["--policy", "orca", "--set", "oops"]) == 2
    assert "key=value" in capsys.readouterr().out
    assert main(["--run", str(tmp_path)]) == 2
    assert "config.toml" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["--policy", "nonsense"])


@needs_env
@pytest.mark.parametrize("policy", ["orca", "straight"])
def test_cli_baseline_end_to_end(tmp_path, policy):
    out = tmp_path / policy
    assert (
        main(
            [
                "--policy",
                policy,
                "--cases",
                "12",
                "--offset",
                "5",
                "--out",
                str(out),
                "--trajectory-png",
                "6",
            ]
        )
        == 0
    )
    data = json.loads((out / "metrics.json").read_text())
    m = data["runs"][0]["metrics"]
    assert m["num_cases"] == 12 and data["seeds"] == {"first": 1005, "count": 12}
    assert m["success_count"] + m["collision_count"] + m["timeout_count"] == 12
    assert (out / "trajectories" / f"traj-{policy}-case0006.png").is_file()
    if m["success_count"]:
        assert 8.0 <= m["nav_time_mean"] <= 25.0  # 8 m at <= 1 m/s


@needs_env
def test_runner_agrees_with_simulator_records():
    from prl_rs.evaluate.baselines import make_baseline
    from prl_rs.evaluate.runner import make_batch_env

    seeds = case_seeds(6)
    made = []

    def factory(cfg, n, threads):
        made.append(make_batch_env(cfg, n, threads))
        return made[-1]

    records, _ = run_cases(make_baseline("orca", {}), {}, seeds, env_factory=factory)
    fin = made[0].take_finished()
    by_seed = {int(s): i for i, s in enumerate(fin["seed"])}
    assert sorted(by_seed) == seeds
    for r in records:
        i = by_seed[r["seed"]]
        assert r["event"] == int(fin["event"][i])
        assert r["steps"] == int(fin["steps"][i])
        assert r["danger_steps"] == int(fin["discomfort_steps"][i])
        assert r["path_length"] == pytest.approx(float(fin["path_length"][i]), abs=1e-9)
        assert r["discounted_return"] == pytest.approx(float(fin["discounted_return"][i]))
        if math.isfinite(fin["min_separation"][i]):
            assert r["min_separation"] == pytest.approx(float(fin["min_separation"][i]))


@pytest.mark.skipif(
    not hasattr(getattr(_crowdsim, "BatchEnv", None), "orca_actions"),
    reason="extension built without BatchEnv.orca_actions",
)
def test_orca_backends_agree():
    """The simulator's batched ORCA robot and the Python one over prl_rs.rvo2
    give the same episodes (full observability: observed = oracle velocities)."""
    from prl_rs.evaluate.baselines import OrcaPolicy

    cfg = {"observability": "full"}
    seeds = case_seeds(8)
    a, _ = run_cases(OrcaPolicy(cfg, backend="env"), cfg, seeds)
    b, _ = run_cases(OrcaPolicy(cfg, backend="rvo2"), cfg, seeds)
    for ra, rb in zip(a, b, strict=True):
        assert ra["event"] == rb["event"] and ra["steps"] == rb["steps"]
        assert ra["path_length"] == pytest.approx(rb["path_length"], abs=1e-6)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A P-RL run from `python -m prl_rs.train --config quick` cut to a few episodes."""
    train = pytest.importorskip("prl_rs.train.__main__")
    run = tmp_path_factory.mktemp("runs") / "prl-tiny"
    rc = train.main(
        [
            "--policy",
            "prl",
            "--config",
            "quick",
            "--out",
            str(run),
            "--il-episodes",
            "4",
            "--episodes",
            "4",
            "--no-progress",
            "--set",
            "il.epochs=1",
            "--set",
            "il.parallel_envs=4",
            "--set",
            "train.parallel_envs=4",
            "--set",
            "rl.updates_per_episode=1",
            "--set",
            "validation.episodes=2",
            "--set",
            "validation.every_episodes=4",
        ]
    )
    assert rc in (0, None) and (run / "model.pt").is_file()
    return run


@needs_env
def test_cli_on_a_tiny_training_run(tiny_run, tmp_path):
    assert main(["--run", str(tiny_run), "--cases", "6"]) == 0
    data = json.loads((tiny_run / "eval" / "metrics.json").read_text())
    assert data["method"] == "P-RL" and data["gamma"] == pytest.approx(0.9)
    assert data["runs"][0]["metrics"]["num_cases"] == 6
    assert data["env_config"]["observability"] == "partial"
    # the run's identity, at the top level
    assert (data["policy"], data["predictor"], data["observability"]) == (
        "prl", "constant_velocity", "partial")
    assert (data["il_source"], data["train_seed"]) == ("finite_difference", 0)
    assert (data["scenario"], data["num_humans"]) == ("circle_crossing", 5)
    assert data["git_commit"] and data["label"] == "P-RL (const. vel.)"
    # two seeds of one setting aggregate: a copy of the run with another train.seed
    # (the same network: spread 0)
    twin = tmp_path / "twin"
    shutil.copytree(tiny_run, twin, ignore=shutil.ignore_patterns("eval", "tb"))
    cfg = (twin / "config.toml").read_text()
    (twin / "config.toml").write_text(cfg.replace("seed = 0\n", "seed = 1\n", 1))
    out = tmp_path / "agg"
    assert main(["--run", str(tiny_run), "--run", str(twin), "--cases", "4", "--out", str(out)]) == 0
    data = json.loads((out / "metrics.json").read_text())
    assert data["aggregate"]["success_rate"]["std"] == 0.0
    assert data["aggregate"]["success_rate"]["n"] == 2 and data["train_seed"] == [0, 1]
    # the same seed twice, or runs that differ in more than the seed, are refused
    assert main(["--run", str(tiny_run), "--run", str(tiny_run), "--cases", "4",
                 "--out", str(tmp_path / "x")]) == 2
    (twin / "config.toml").write_text(cfg.replace("seed = 0\n", "seed = 1\n", 1).replace(
        'predictor = "constant_velocity"', 'predictor = "static"'))
    assert main(["--run", str(tiny_run), "--run", str(twin), "--cases", "4",
                 "--out", str(tmp_path / "y")]) == 2
    (twin / "config.toml").write_text(cfg.replace("seed = 0\n", "seed = 1\n", 1).replace(
        "lr = 0.001", "lr = 0.002"))
    assert main(["--run", str(tiny_run), "--run", str(twin), "--cases", "4",
                 "--out", str(tmp_path / "z")]) == 2
    # the comparison table finds RUN/eval/metrics.json
    assert main(["--compare", str(tiny_run), "--out", str(tmp_path / "cmp")]) == 0
    assert "| P-RL (const. vel.) |" in (tmp_path / "cmp" / "table1.md").read_text()


@needs_env
def test_no_memory_shows_the_network_only_the_newest_frame(tiny_run, tmp_path, capsys):
    from prl_rs.policies import load_agent

    # The agent's buffer: the newest frame k times at every step, not only at the start.
    agent = load_agent(tiny_run)
    env = _crowdsim.BatchEnv(resolve_env_config({}), 2, 1)
    for memory in (True, False):
        agent.memory = memory
        env.reset(np.array([1000, 1001], dtype=np.uint64))
        agent.reset(2)
        for _ in range(4):
            env.step_discrete(agent.act(env).astype(np.uint32))
        agent.act(env)
        newest = np.asarray(env.robot_obs(), dtype=np.float32)
        frames = agent.robot_hist.numpy()
        # with memory the frames differ (the robot moved); without, all are the newest
        assert np.array_equal(frames, np.repeat(newest[:, None], agent.history, 1)) != memory
        assert np.array_equal(frames[:, -1], newest)
    # The evaluation: its own row, never pooled with the same run's evaluation with memory.
    out = tmp_path / "nomem"
    assert main(["--run", str(tiny_run), "--cases", "4", "--no-memory", "--out", str(out)]) == 0
    data = json.loads((out / "metrics.json").read_text())
    assert data["memory"] is False and data["label"] == "P-RL (const. vel.) [no memory]"
    assert main(["--run", str(tiny_run), "--cases", "4", "--out", str(tmp_path / "mem")]) == 0
    assert "memory" not in json.loads((tmp_path / "mem" / "metrics.json").read_text())
    rows = cmp.comparison_rows(cmp.load_results([tmp_path / "mem", out]))
    assert [(r["method"], r["runs"]) for r in rows] == [
        ("P-RL (const. vel.)", 1), ("P-RL (const. vel.) [no memory]", 1)]
    # Nothing to drop for a baseline or a one-frame network.
    assert main(["--policy", "orca", "--cases", "2", "--no-memory",
                 "--out", str(tmp_path / "o")]) == 2
    assert "--no-memory" in capsys.readouterr().out
    from types import SimpleNamespace

    from prl_rs.evaluate.cli import _drop_memory

    with pytest.raises(ValueError, match="history 1"):
        _drop_memory(SimpleNamespace(history=1, memory=True), tmp_path / "sarl")


@needs_env
def test_predictor_sets_the_lookahead_at_test_time_in_a_row_of_its_own(tiny_run, tmp_path,
                                                                        capsys):
    from prl_rs.policies.agent import PREDICTORS

    assert set(ident.PREDICTOR_LABELS) == set(PREDICTORS)  # the CLI's choices: the agent's
    runs = {}
    for name, flags in (("cv", []), ("static", ["--predictor", "static"]),
                        ("same", ["--predictor", "constant_velocity"])):
        out = tmp_path / name
        assert main(["--run", str(tiny_run), "--cases", "6", *flags, "--out", str(out)]) == 0
        runs[name] = json.loads((out / "metrics.json").read_text())
    assert runs["static"]["test_predictor"] == "static"
    assert runs["static"]["label"] == "P-RL (const. vel.) [lookahead static]"
    # The trained predictor named again is no ablation: the same episodes, the same row.
    assert "test_predictor" not in runs["same"] and "test_predictor" not in runs["cv"]
    assert runs["same"]["runs"] == runs["cv"]["runs"]
    assert runs["static"]["runs"] != runs["cv"]["runs"]  # the static lookahead acts otherwise
    rows = cmp.comparison_rows(cmp.load_results([tmp_path / "cv", tmp_path / "static"]))
    assert [(r["method"], r["runs"]) for r in rows] == [
        ("P-RL (const. vel.)", 1), ("P-RL (const. vel.) [lookahead static]", 1)]
    # Refused where the agent cannot follow it: a baseline, no motion head, no learned model.
    for flags in (["--policy", "orca", "--predictor", "static"],
                  ["--run", str(tiny_run), "--predictor", "motion"],
                  ["--run", str(tiny_run), "--predictor", "learned"]):
        assert main([*flags, "--cases", "2", "--out", str(tmp_path / "bad")]) == 2
    err = " ".join(capsys.readouterr().out.split())  # rich wraps long messages
    assert "motion head" in err and "holds no learned predictor" in err and "--predictor" in err


@needs_env
@pytest.mark.parametrize("override", [
    ["--observability", "full"], ["--kinematics", "unicycle"], ["--set", "time_step=0.1"],
])
def test_cli_refuses_settings_the_agent_cannot_honour(tiny_run, tmp_path, override, capsys):
    assert main(["--run", str(tiny_run), "--cases", "2", *override,
                 "--out", str(tmp_path / "o")]) == 2
    assert "cannot act under" in capsys.readouterr().out


@needs_env
@pytest.mark.parametrize("cases", [
    ["--offset", "1000", "--cases", "5"],  # seeds 2000..2004: its imitation episodes
    ["--seeds", "1003,2005"],
])
def test_cli_refuses_to_test_a_run_on_its_training_seeds(tiny_run, tmp_path, cases, capsys):
    assert main(["--run", str(tiny_run), *cases, "--out", str(tmp_path / "o")]) == 2
    assert "trained on seeds 2000..2007" in capsys.readouterr().out


@needs_env
def test_render_a_tiny_prl_run_with_attention(tiny_run, tmp_path):
    from PIL import Image

    from prl_rs.policies import load_agent

    out = tmp_path / "case0.gif"
    # a 3 s time limit keeps the GIF short (at most 13 frames)
    assert (
        main(
            ["--run", str(tiny_run), "--render", "0", "--out", str(out), "--set", "time_limit=3.0"]
        )
        == 0
    )
    records, traces = run_cases(
        load_agent(tiny_run), {"time_limit": 3.0}, [1000], trace_seeds=[1000]
    )
    assert all(a is not None and a.shape == (4,) for a in traces[1000].attention)
    with Image.open(out) as im:
        assert im.n_frames == records[0]["steps"] + 1


@needs_env
@pytest.mark.parametrize(
    ("args", "crowdnav"),
    [([], 0.43), (["--robot-visible"], 1.00), (["--scenario", "square_crossing"], 0.74)],
)
def test_orca_baseline_matches_crowdnav_on_500_cases(tmp_path, args, crowdnav):
    """CrowdNav's measured ORCA-robot success rates (crowdnav-conventions.md) on
    the 500 test seeds: ours must lie within sampling error (±0.05)."""
    out = tmp_path / "orca"
    assert main(["--policy", "orca", "--observability", "full", *args, "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())["runs"][0]["metrics"]
    assert m["num_cases"] == 500
    assert abs(m["success_rate"] - crowdnav) <= 0.05


@needs_env
def test_ship_copies_a_run_with_its_figures_and_a_label_from_its_config(tiny_run, tmp_path):
    from prl_rs.evaluate.models import ship, shipped_metrics

    ev = tmp_path / "ev"
    assert main(["--run", str(tiny_run), "--out", str(ev)]) == 0
    result = json.loads((ev / "metrics.json").read_text())
    short = tmp_path / "short"
    assert main(["--run", str(tiny_run), "--cases", "3", "--out", str(short)]) == 0
    with pytest.raises(ValueError, match="500 test cases"):
        ship(tiny_run, "x", metrics=short, root=tmp_path / "models")
    # An evaluation whose label predates a tag: the shipped label comes from the config.
    result["label"] = "stale"
    (ev / "metrics.json").write_text(json.dumps(result))
    out = ship(tiny_run, "tiny", metrics=ev, root=tmp_path / "models")
    assert sorted(p.name for p in out.iterdir()) == [
        "config.toml", "model.pt", "run_info.json", "shipped_metrics.json"]
    info = shipped_metrics(out)
    metrics = result["runs"][0]["metrics"]
    assert info["test"]["success_rate"] == metrics["success_rate"]
    assert info["test"]["num_cases"] == 500 and info["source"] == tiny_run.name
    assert info["identity"]["label"] == "P-RL (const. vel.)"
    assert info["sweep"] is None  # not a sweep trial
    trial = tmp_path / "sweep-x" / "trials" / "prl-seed0"
    shutil.copytree(tiny_run, trial)
    assert shipped_metrics(ship(trial, "t", metrics=ev, root=tmp_path / "models"))["sweep"] == "sweep-x"


@needs_env
def test_shipped_models_list_and_evaluate(tmp_path, capsys):
    from prl_rs.evaluate.models import list_models, shipped_metrics

    shipped = list_models()
    assert shipped, "the package ships trained models (python/prl_rs/models/)"
    assert main(["--list-models"]) == 0
    listed = capsys.readouterr().out
    assert "shipped models" in listed and all(name[:3] in listed for name in shipped)
    name, path = next(iter(shipped.items()))
    info = shipped_metrics(path)
    assert info["identity"]["train_seed"] == 0 and info["test"]["num_cases"] == 500
    out = tmp_path / "m"
    assert main(["--model", name, "--cases", "3", "--out", str(out)]) == 0
    data = json.loads((out / "metrics.json").read_text())
    assert data["predictor"] == info["identity"]["predictor"] and data["train_seed"] == 0
    assert main(["--model", "no-such-model"]) == 2
    assert "no such shipped model" in capsys.readouterr().out


def _shipped_names():
    from prl_rs.evaluate.models import list_models

    return sorted(list_models())


@needs_env
@pytest.mark.parametrize("name", _shipped_names())
def test_a_shipped_model_replays_its_sweep_trials_test_episodes(name, repo_root, tmp_path):
    """A shipped model is the sweep trial it names: its config and shipped figures are
    that trial's committed ones, and with today's code its first test cases end exactly
    as the trial's committed evaluation recorded them (every episodes.csv field; the
    discounted return, a float sum whose order numpy picks by batch size, to 1e-12)."""
    from prl_rs.evaluate.models import list_models, shipped_metrics

    path = list_models()[name]
    info = shipped_metrics(path)
    trial = repo_root / "results" / info["sweep"] / "trials" / info["source"]
    committed = json.loads((trial / "eval-test" / "metrics.json").read_text())
    figures = committed["runs"][0]["metrics"]
    for key in ("success_rate", "collision_rate", "timeout_rate", "nav_time_mean", "num_cases"):
        assert info["test"][key] == figures[key], key
    assert (path / "config.toml").read_bytes() == (trial / "config.toml").read_bytes()
    if (trial / "model.pt").is_file():  # the Table 1 export left the shipped ones out
        assert (path / "model.pt").read_bytes() == (trial / "model.pt").read_bytes()
    out = tmp_path / "m"
    assert main(["--model", name, "--cases", "4", "--threads", "1", "--out", str(out)]) == 0
    with open(trial / "eval-test" / "episodes.csv") as f:
        recorded = {r["seed"]: r for r in csv.DictReader(f)}
    with open(out / "episodes.csv") as f:
        replayed = list(csv.DictReader(f))
    assert len(replayed) == 4
    for row in replayed:
        want = recorded[row["seed"]]
        assert math.isclose(float(row.pop("discounted_return")),
                            float(want.pop("discounted_return")), rel_tol=1e-12), row["seed"]
        assert {k: v for k, v in row.items() if k != "run"} == \
            {k: v for k, v in want.items() if k != "run"}, row["seed"]

"""docs/RESULTS.md's tables against the committed sweeps.

Table 1 and the generalisation table are written by hand from
results/sweep-table1/summary.json, the Belief-RL table from
results/sweep-<name>/summary.json for each name in BELIEF_SWEEPS; this catches a figure mistyped or
left stale when a sweep gains trials.
"""

from __future__ import annotations

import csv
import json
import math
import statistics
import tomllib
from pathlib import Path

import pytest

# SUCCESS: an episode's event in episodes.csv
from prl_rs.evaluate.metrics import SUCCESS, aggregate_runs
from prl_rs.sweep.summary import _ci, _pm

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "docs" / "RESULTS.md"
SUMMARY = ROOT / "results" / "sweep-table1" / "summary.json"
# Table 1's two fastest methods at CrowdNav's replay ratio; goal 2's time bar counts its
# three-seed rows
TABLE1_RATIO_SUMMARY = ROOT / "results" / "sweep-table1_ratio" / "summary.json"
# the generalisation table's columns, left to right, as eval set names
GENERALISATION_SETS = ["test", "square", "h10", "visible"]
BELIEF_HEADING = "### Belief-RL: every finished row"
BELIEF_SWEEPS = ["belief", "belief_beside", "motion", "motion_lookahead", "motion_weight",
                 "motion_lookahead_weight", "afterstate_motion", "belief_ratio"]  # results/sweep-<name>, in the table's order
BELIEF_OTHER_SETS = ["h10", "mixed", "square", "shuffled"]  # after the test set's columns
# Sweeps whose shared [overrides] (belief_ratio's replay ratio) are not in their trial ids, so
# their ids repeat another sweep's: an ablation of one of their trials is named SWEEP--ID.
PREFIXED_SWEEPS = {"belief_ratio"}


def table_after(heading: str) -> list[list[str]]:
    """The cells of the first markdown table after a heading (header and rule left out)."""
    lines = RESULTS.read_text().splitlines()
    start = lines.index(heading)
    rows, seen = [], False
    for line in lines[start + 1:]:
        if line.startswith("|"):
            seen = True
            rows.append([c.strip() for c in line.strip().strip("|").split("|")])
        elif seen:
            break
        elif line.startswith("#"):
            break
    return rows[2:]


def finished_rows(set_name: str, summary: Path = SUMMARY) -> list[dict]:
    s = json.loads(summary.read_text())
    return [r for r in s["eval_sets"][set_name]["rows"] if r["seeds_done"]]


def figure_cells(r: dict) -> list[str]:
    """A summary row's seeds, rates ± std, time ± std and pooled interval, as the tables show
    them."""
    n, m, p = r["seeds_done"], r["mean"], r["pooled_success"]
    return [f"{n}/{r['seeds_planned']}", _pm(m["success_rate"], n), _pm(m["collision_rate"], n),
            _pm(m["timeout_rate"], n), _pm(m["nav_time_mean"], n, 2), _ci(p["ci95"], p["rate"])]


def success_cell(r: dict) -> str:
    """A summary row's mean success (collision), as the tables of other eval sets show it."""
    return f"{r['mean']['success_rate']['mean']:.3f} ({r['mean']['collision_rate']['mean']:.3f})"


def sweep_summary(sweep: str) -> Path:
    """An exported sweep's summary.json."""
    return ROOT / "results" / f"sweep-{sweep}" / "summary.json"


def sweep_trial(sweep: str, trial: str) -> Path:
    """A trial's exported dir in results/sweep-<sweep>/."""
    return ROOT / "results" / f"sweep-{sweep}" / "trials" / trial


def trial_dir(name: str) -> Path:
    """The exported sweep trial an ablation's dir name ``ID`` or ``SWEEP--ID`` names."""
    if "--" in name:
        sweep, tid = name.split("--", 1)
        d = sweep_trial(sweep, tid)
        assert sweep in PREFIXED_SWEEPS and d.is_dir(), name
        return d
    (d,) = (p for p in (ROOT / "results").glob(f"sweep-*/trials/{name}")
            if p.parent.parent.name.removeprefix("sweep-") not in PREFIXED_SWEEPS)
    return d


def belief_table_rows() -> list[list[str]]:
    """The cells RESULTS.md's Belief-RL table must hold, from the summaries of BELIEF_SWEEPS."""
    rows = []
    for sweep in BELIEF_SWEEPS:
        summary = sweep_summary(sweep)
        test = finished_rows("test", summary)
        others = {name: finished_rows(name, summary) for name in BELIEF_OTHER_SETS}
        for i, r in enumerate(test):
            cells = [r["method"], r["predictor"], sweep, r["overrides"] or "-", *figure_cells(r)]
            for name in BELIEF_OTHER_SETS:
                o = others[name][i]
                assert (o["predictor"], o["overrides"]) == (r["predictor"], r["overrides"])
                cells.append(success_cell(o))
            rows.append(cells)
    return rows


@pytest.fixture(scope="module")
def available():
    if not (RESULTS.is_file() and SUMMARY.is_file()):
        pytest.skip("not a source checkout")


def test_table1_has_the_sweep_s_figures_row_by_row(available):
    doc = table_after("## Table 1 (test set)")
    rows = finished_rows("test")
    assert len(doc) == len(rows), "a row is missing from or extra in RESULTS.md's Table 1"
    for cells, r in zip(doc, rows, strict=True):
        want = figure_cells(r)
        assert cells[0].startswith(r["method"]), (cells, r["method"])
        assert cells[2:8] == want, f"{cells[0]} ({cells[1]}): RESULTS.md {cells[2:8]}, sweep {want}"


def test_generalisation_table_has_the_sweep_s_figures_row_by_row(available):
    doc = table_after("## Generalisation (trained on circle crossing, 5 humans, invisible robot)")
    per_set = {name: finished_rows(name) for name in GENERALISATION_SETS}
    assert len(doc) == len(per_set["test"])
    for i, cells in enumerate(doc):
        test_row = per_set["test"][i]
        assert cells[0].startswith(test_row["method"]) and cells[2] == str(test_row["seeds_done"])
        for col, name in enumerate(GENERALISATION_SETS, start=3):
            want = success_cell(per_set[name][i])
            assert cells[col] == want, f"{cells[0]} ({cells[1]}), {name}: {cells[col]} != {want}"


RATIO_HEADING = "## The replay ratio: Table 1's fastest methods at 100 updates per episode"
RATIO_SETS = ["h10", "square"]  # after the test set's columns: the sets both sweeps evaluate


def _updates_per_episode(row: dict, sweep: str) -> str:
    """The replay ratio a row trained at, as its first trial's saved config says."""
    config = sweep_trial(sweep, row["per_seed"][0]["trial"]) / "config.toml"
    return str(tomllib.loads(config.read_text())["rl"]["updates_per_episode"])


def ratio_table_rows() -> list[list[str]]:
    """Each table1_ratio row with a finished seed, after the Table 1 row it reruns (same
    method, predictor and observability, no override): test figures, then success (collision)
    on RATIO_SETS."""
    key = lambda r: (r["method"], r["predictor"], r["observability"], r["overrides"])  # noqa: E731

    def cells(summary: Path, sweep: str, i: int) -> list[str]:
        r = finished_rows("test", summary)[i]
        others = [finished_rows(name, summary)[i] for name in RATIO_SETS]
        assert all(key(o) == key(r) for o in others)
        return [r["method"], PREDICTOR_LABEL[r["predictor"]], _updates_per_episode(r, sweep),
                *figure_cells(r), *map(success_cell, others)]

    table1 = [key(r) for r in finished_rows("test")]
    rows = []
    for i, r in enumerate(finished_rows("test", TABLE1_RATIO_SUMMARY)):
        rows.append(cells(SUMMARY, "table1", table1.index((*key(r)[:3], ""))))
        rows.append(cells(TABLE1_RATIO_SUMMARY, "table1_ratio", i))
    return rows


def test_ratio_table_has_both_sweeps_figures(available):
    assert_table_is(RATIO_HEADING, ratio_table_rows())


ROUTE_HEADING = "### Where the time goes: route length, speed and comfort (test set)"
# (sweep, policy, predictor, observability, overrides) of each row, in the table's order: goal 2's
# rivals at both replay ratios, then Belief-RL's goal rows and its const. vel. row at both
ROUTE_ROWS = [
    ("table1", "prl", "constant_velocity", "partial", ""),
    ("table1_ratio", "prl", "constant_velocity", "partial", "rl.updates_per_episode=100"),
    ("table1", "sarl", "constant_velocity", "partial", ""),
    ("table1_ratio", "sarl", "constant_velocity", "partial", "rl.updates_per_episode=100"),
    ("belief", "belief", "learned", "partial", "rl.replay_timeouts=true"),
    ("belief_ratio", "belief", "learned", "partial", "rl.replay_timeouts=true"),
    ("belief", "belief", "constant_velocity", "partial", "rl.replay_timeouts=true"),
    ("belief_ratio", "belief", "constant_velocity", "partial", "rl.replay_timeouts=true"),
    ("belief", "belief", "static", "partial", "rl.value_states=\"afterstate\""),
    ("belief_ratio", "belief", "static", "partial", "rl.value_states=\"afterstate\""),
]


# the per-seed figure of each column after the seeds, and its decimals
ROUTE_FIGURES = [
    (lambda m: m["nav_time_mean"], 2),
    (lambda m: m["path_length_success_mean"], 2),
    (lambda m: m["path_length_success_mean"] / m["nav_time_mean"], 3),  # the speed
    (lambda m: m["danger_frequency"], 3),
    (lambda m: m["min_separation_mean"], 3),
]


def _summary_row(sweep: str, policy: str, predictor: str, observability: str,
                 overrides: str) -> dict:
    """The test-set summary row of one ROUTE_ROWS entry."""
    (r,) = (r for r in finished_rows("test", sweep_summary(sweep))
            if (r["policy"], r["predictor"], r["observability"], r["overrides"])
            == (policy, predictor, observability, overrides))
    return r


def route_rows() -> list[list[str]]:
    """Per ROUTE_ROWS row, the means over its finished seeds of each seed's test evaluation:
    navigation time and path length over successes, their ratio (the speed), the fraction of
    steps within the discomfort distance, and the mean over episodes of the closest approach."""
    rows = []
    for sweep, policy, predictor, observability, overrides in ROUTE_ROWS:
        r = _summary_row(sweep, policy, predictor, observability, overrides)
        seeds = [_metrics(sweep_trial(sweep, s["trial"]) / "eval-test" / "metrics.json")
                 for s in r["per_seed"]]
        rows.append([r["method"], PREDICTOR_LABEL[predictor], sweep, overrides or "-",
                     _updates_per_episode(r, sweep), f"{len(seeds)}/{r['seeds_planned']}",
                     *(f"{sum(map(f, seeds)) / len(seeds):.{digits}f}"
                       for f, digits in ROUTE_FIGURES)])
    return rows


def test_route_table_has_the_evaluations_figures(available):
    assert_table_is(ROUTE_HEADING, route_rows())


SHARED_HEADING = "### Navigation time on the cases every ratio-100 row finishes (test set)"
# the route table's rows at CrowdNav's replay ratio
SHARED_ROWS = [row for row in ROUTE_ROWS if row[0] in ("table1_ratio", "belief_ratio")]


def _episodes(trial: Path) -> dict[int, tuple[int, float]]:
    """A trial's test evaluation, case by case: test seed -> (event, navigation time)."""
    with (trial / "eval-test" / "episodes.csv").open() as f:
        return {int(e["seed"]): (int(e["event"]), float(e["time"])) for e in csv.DictReader(f)}


def shared_success_rows() -> list[list[str]]:
    """Per SHARED_ROWS row: its time over its own successes, then over the test cases that every
    finished seed of every row succeeds on (so no row's time leaves out cases it failed that the
    others count), as mean ± std over seeds and per seed."""
    rows = [_summary_row(*row) for row in SHARED_ROWS]
    trials = [[_episodes(sweep_trial(row[0], s["trial"])) for s in r["per_seed"]]
              for row, r in zip(SHARED_ROWS, rows, strict=True)]
    shared = set.intersection(*({c for c, (event, _) in t.items() if event == SUCCESS}
                                for seeds in trials for t in seeds))
    cells = []
    for (sweep, _, predictor, _, overrides), r, seeds in zip(SHARED_ROWS, rows, trials,
                                                             strict=True):
        times = [statistics.mean(t[c][1] for c in shared) for t in seeds]
        over_seeds = aggregate_runs({"nav_time_mean": t} for t in times)["nav_time_mean"]
        n = len(times)
        cells.append([r["method"], PREDICTOR_LABEL[predictor], sweep, overrides or "-",
                      f"{n}/{r['seeds_planned']}", _pm(r["mean"]["nav_time_mean"], n, 2),
                      str(len(shared)), _pm(over_seeds, n, 2),
                      ", ".join(f"{t:.2f}" for t in times)])
    return cells


def test_shared_success_table_has_the_episodes_figures(available):
    assert_table_is(SHARED_HEADING, shared_success_rows())


MEMORY_HEADING = "### What the memory is worth at test time (`evaluate --no-memory`)"
MEMORY = ROOT / "results" / "memory-ablation"


def _metrics(path: Path) -> dict:
    """The test figures of an evaluation's metrics.json (one run per file here)."""
    return json.loads(path.read_text())["runs"][0]["metrics"]


def _rates(path: Path) -> str:
    m = _metrics(path)
    return (f"{m['success_rate']:.3f} / {m['collision_rate']:.3f} / {m['timeout_rate']:.3f}, "
            f"{m['nav_time_mean']:.2f} s")


def memory_table_rows() -> list[list[str]]:
    """Per evaluated model: its test-set figures with and without memory, and the change."""
    rows = []
    for d in sorted(p for p in MEMORY.iterdir() if p.is_dir() and not p.name.endswith("-mem")):
        if d.name.endswith("-nomem"):  # a shipped model: both evaluations are here
            name, with_memory = d.name[:-len("-nomem")], MEMORY / f"{d.name[:-6]}-mem"
        else:  # a sweep trial: its own test evaluation
            name = d.name
            with_memory = trial_dir(name) / "eval-test"
        data = json.loads((d / "metrics.json").read_text())
        assert data["memory"] is False, d
        ref = json.loads((with_memory / "metrics.json").read_text())
        assert ref.get("memory", True) and ref["seeds"] == data["seeds"], with_memory
        change = (data["runs"][0]["metrics"]["success_rate"]
                  - ref["runs"][0]["metrics"]["success_rate"])
        label = data["label"].removesuffix(" [no memory]")  # main's labels name every variant
        rows.append([name, label, _rates(with_memory / "metrics.json"),
                     _rates(d / "metrics.json"), f"{change:+.3f}"])
    return rows


def assert_table_is(heading: str, want: list[list[str]]) -> None:
    """The table after ``heading`` holds exactly ``want``'s cells (code marks aside)."""
    doc = table_after(heading)
    assert len(doc) == len(want), f"{heading}: {len(doc)} rows in RESULTS.md, {len(want)} in files"
    for cells, w in zip(doc, want, strict=True):
        assert [c.strip("`") for c in cells] == w, f"RESULTS.md {cells}, files {w}"


def test_memory_table_has_the_evaluations_figures(available):
    assert_table_is(MEMORY_HEADING, memory_table_rows())


LOOKAHEAD_HEADING = "### What the lookahead is worth at test time (`evaluate --predictor`)"
LOOKAHEAD = ROOT / "results" / "lookahead-ablation"


def _own_evaluation(name: str) -> Path:
    """A model's evaluation with its trained lookahead: its sweep trial's eval-test (a
    shipped model is its Table 1 trial's seed 0: ``shipped_metrics.json`` names it)."""
    return trial_dir(name) / "eval-test" / "metrics.json"


def lookahead_table_rows() -> list[list[str]]:
    """Per evaluation with another lookahead: the model, its label, its own figures, the
    other lookahead's, and the change in success."""
    rows = []
    for d in sorted(p for p in LOOKAHEAD.iterdir() if (p / "metrics.json").is_file()):
        data = json.loads((d / "metrics.json").read_text())
        predictor = data["test_predictor"]
        name = d.name.removesuffix(f"-{predictor}")
        own = _own_evaluation(name)
        ref = json.loads(own.read_text())
        assert "test_predictor" not in ref and ref["seeds"] == data["seeds"], own
        assert ref.get("memory", True) and data.get("memory", True), d
        change = (data["runs"][0]["metrics"]["success_rate"]
                  - ref["runs"][0]["metrics"]["success_rate"])
        label = data["label"].split(" [lookahead ")[0]
        rows.append([name, label, _rates(own), predictor, _rates(d / "metrics.json"),
                     f"{change:+.3f}"])
    return rows


STATIC_MEMORY_HEADING = ("#### Where the motion comes from under a static lookahead "
                         "(`evaluate --predictor static --no-memory`)")
STATIC_MEMORY = ROOT / "results" / "static-memory-ablation"


def static_memory_rows() -> list[list[str]]:
    """Per model run with the static lookahead at test time both with and without its
    memory: its own figures, both static ones, and what the memory adds under static."""
    rows = []
    for d in sorted(p for p in STATIC_MEMORY.iterdir() if (p / "metrics.json").is_file()):
        name = d.name.removesuffix("-static-no-memory")
        data = json.loads((d / "metrics.json").read_text())
        assert data["memory"] is False and data["test_predictor"] == "static", d
        with_memory = LOOKAHEAD / f"{name}-static" / "metrics.json"
        ref = json.loads(with_memory.read_text())
        assert ref.get("memory", True) and ref["test_predictor"] == "static", with_memory
        assert ref["seeds"] == data["seeds"], d
        added = (_metrics(with_memory)["success_rate"]
                 - _metrics(d / "metrics.json")["success_rate"])
        label = data["label"].split(" [lookahead ")[0]
        rows.append([name, label, _rates(_own_evaluation(name)), _rates(with_memory),
                     _rates(d / "metrics.json"), f"{added:+.3f}"])
    return rows


def test_static_memory_table_has_the_evaluations_figures(available):
    assert_table_is(STATIC_MEMORY_HEADING, static_memory_rows())


MOTION_ERROR_HEADING = "#### How well the motion head predicts (`evaluate --motion-error`)"


def motion_error_rows() -> list[list[str]]:
    """Per scored model: its lookahead, the states scored, and each prediction's MSE and
    mean step error."""
    rows = []
    for f in sorted(LOOKAHEAD.glob("*-motion-error/motion_error.json")):
        # Named by its dir, ID or SWEEP--ID: a trial id repeats across sweeps (the
        # motion head's ratio-10 and ratio-100 rows share one).
        name = f.parent.name.removesuffix("-motion-error")
        for run, r in json.loads(f.read_text()).items():
            assert Path(run).name == trial_dir(name).name, (f, run)
            rows.append([name, r["lookahead"], str(r["entries"]),
                         *(f"{r[k]['mse']:.4f} / {r[k]['step_error_m']:.4f} m"
                           for k in ("motion_head", "constant_velocity", "static",
                                     "feature_difference"))])
    return rows


def test_motion_error_table_has_the_files_figures(available):
    assert_table_is(MOTION_ERROR_HEADING, motion_error_rows())


def test_lookahead_table_has_the_evaluations_figures(available):
    assert_table_is(LOOKAHEAD_HEADING, lookahead_table_rows())


def test_belief_table_has_the_two_sweeps_figures_row_by_row(available):
    doc = table_after(BELIEF_HEADING)
    want = belief_table_rows()
    assert len(doc) == len(want), "a row is missing from or extra in RESULTS.md's Belief-RL table"
    for cells, w in zip(doc, want, strict=True):
        assert [c.strip("`") for c in cells] == w, f"RESULTS.md {cells}, sweeps {w}"


ABLATION_HEADING = "### The identity and history ablations"
# The base row of the ablations with timeouts replayed (const. vel., k = 4, identity kept)
REPLAYED_BASE = "belief-constant_velocity-partial-rl.replay_timeouts=true-seed0"
# (ablation, setting, trial of results/sweep-belief): seed 0 of each row, beside its base row
ABLATION_TRIALS = [
    ("predictor", "static", "belief-static-partial-seed0"),
    ("predictor", "const. vel.", "belief-constant_velocity-partial-seed0"),
    ("predictor", "learned", "belief-learned-partial-seed0"),
    ("predictor", "static + timeouts replayed",
     "belief-static-partial-rl.replay_timeouts=true-seed0"),
    ("predictor", "const. vel. + timeouts replayed", REPLAYED_BASE),
    ("predictor", "learned + timeouts replayed",
     "belief-learned-partial-rl.replay_timeouts=true-seed0"),
    ("identity", "static, kept", "belief-static-partial-seed0"),
    ("identity", "static, shuffled", "belief-static-partial-env.shuffle_humans=true-seed0"),
    ("identity", "const. vel., kept", "belief-constant_velocity-partial-seed0"),
    ("identity", "const. vel., shuffled",
     "belief-constant_velocity-partial-env.shuffle_humans=true-seed0"),
    ("identity", "const. vel. + timeouts replayed, kept", REPLAYED_BASE),
    ("identity", "const. vel. + timeouts replayed, shuffled",
     "belief-constant_velocity-partial-env.shuffle_humans=true+rl.replay_timeouts=true-seed0"),
    *(("history", f"k = {k}, const. vel. + timeouts replayed",
       f"belief-constant_velocity-partial-belief.history={k}+rl.replay_timeouts=true-seed0")
      for k in (1, 2)),
    ("history", "k = 4 (default), const. vel. + timeouts replayed", REPLAYED_BASE),
    ("history", "k = 8, const. vel. + timeouts replayed",
     "belief-constant_velocity-partial-belief.history=8+rl.replay_timeouts=true-seed0"),
]


def _success(path: Path) -> str:
    m = _metrics(path)
    return f"{m['success_rate']:.3f} ({m['collision_rate']:.3f})"


def ablation_rows() -> list[list[str]]:
    """Per exported ablation trial: its test-set figures, 10 humans and rows shuffled at test
    (success (collision)), and its test-set success without memory where evaluated."""
    rows = []
    for ablation, setting, trial in ABLATION_TRIALS:
        d = ROOT / "results" / "sweep-belief" / "trials" / trial
        if not (d / "eval-test" / "metrics.json").is_file():
            continue  # not run yet (RESULTS.md says which are running)
        nomemory = MEMORY / trial / "metrics.json"
        rows.append([ablation, setting, trial, _rates(d / "eval-test" / "metrics.json"),
                     _success(d / "eval-h10" / "metrics.json"),
                     _success(d / "eval-shuffled" / "metrics.json"),
                     _success(nomemory) if nomemory.is_file() else "-"])
    return rows


def test_ablation_table_has_the_trials_figures(available):
    assert_table_is(ABLATION_HEADING, ablation_rows())


GOALS_HEADING = "### Where the issue's goals stand"
PREDICTOR_LABEL = {"static": "static", "constant_velocity": "const. vel.", "learned": "learned",
                   "motion": "motion head"}
# goal 2's reference: SARL const. vel.'s one seed as the issue quotes it (success, collision, s)
SARL_REFERENCE = (0.998, 0.002, 11.06)


def _three_seed_rows(set_name: str) -> list[tuple[str, dict]]:
    """(sweep, row) for every Belief-RL row with all three seeds finished on an eval set."""
    return [(sweep, r) for sweep in BELIEF_SWEEPS
            for r in finished_rows(set_name, sweep_summary(sweep))
            if r["seeds_done"] >= 3]


def _fastest_table1_row() -> tuple[str, float]:
    """The Table 1 row (three seeds, at either replay ratio) with the shortest mean navigation
    time: its label and time."""
    rows = [r for s in (SUMMARY, TABLE1_RATIO_SUMMARY) for r in finished_rows("test", s) if r["seeds_done"] >= 3]
    r = min(rows, key=lambda r: r["mean"]["nav_time_mean"]["mean"])
    obs = ", full obs." if r["observability"] == "full" else ""
    setting = f", {r['overrides']}" if r["overrides"] else ""
    return (f"{r['method']}{obs} {PREDICTOR_LABEL[r['predictor']]}{setting}",
            r["mean"]["nav_time_mean"]["mean"])


def _means(r: dict) -> tuple[float, float, float]:
    """Success, collision and time means. Rates are means of counts over 500 cases, so they
    are rounded to 6 decimals: (0.996 + 0.998 + 1.0) / 3 is 1497 / 1500 = 0.998, not the
    float sum's 0.99799999..."""
    m = r["mean"]
    return (round(m["success_rate"]["mean"], 6), round(m["collision_rate"]["mean"], 6),
            m["nav_time_mean"]["mean"])


def _mean_rates(r: dict) -> str:
    """Success / collision / time means, as a cell."""
    s, c, t = _means(r)
    return f"{s:.3f} / {c:.3f} / {t:.2f} s"


def _shortfalls(r: dict, success: float, collision: float, time: float) -> list[str]:
    """Each limit the row's three-seed means miss, said with both numbers."""
    s, c, t = _means(r)
    return ([f"success {s:.3f} < {success}"] * (s < success)
            + [f"collision {c:.3f} > {collision}"] * (c > collision)
            + [f"time {t:.2f} s > {time} s"] * (t > time))


def _pick_goal_row(rows: list[tuple[str, dict]], misses) -> tuple[str, dict]:
    """A row that meets every limit if there is one (a goal asks whether any row does), else
    the best by success, then time. ``misses(sweep, row)`` lists the limits a row misses."""
    return max(rows, key=lambda wr: (not misses(*wr), _means(wr[1])[0], -_means(wr[1])[2]))


def memory_ablation(sweep: str, trial: str) -> Path:
    """A sweep trial's ``evaluate --no-memory`` dir in results/memory-ablation/."""
    return MEMORY / (f"{sweep}--{trial}" if sweep in PREFIXED_SWEEPS else trial)


def _without_memory(sweep: str, r: dict) -> dict | None:
    """The row's test means over its seeds under ``--no-memory``, shaped like a summary row's
    "mean" (so that _shortfalls reads it); None unless every seed was evaluated so."""
    paths = [memory_ablation(sweep, p["trial"]) / "metrics.json" for p in r["per_seed"]]
    if not all(p.is_file() for p in paths):
        return None
    runs = [_metrics(p) for p in paths]
    return {"mean": {k: {"mean": sum(m[k] for m in runs) / len(runs)}
                     for k in ("success_rate", "collision_rate", "nav_time_mean")}}


def _goal1_shortfalls(r: dict, without_memory: dict | None) -> list[str]:
    """Goal 1's limits on the row's means; then, as the goal says the motion comes from the
    network's memory, the row must miss a limit once its memory is taken away (else the
    figures are met without it and say nothing of the memory)."""
    miss = _shortfalls(r, 0.99, 0.01, 10.8)
    if miss:
        return miss
    if without_memory is None:
        return ["not evaluated with --no-memory on every seed"]
    if not _shortfalls(without_memory, 0.99, 0.01, 10.8):
        return ["inside every limit without its memory too, so the motion is not from it"]
    return []


def _goal_row(goal: str, asked: str, sweep: str, r: dict, figures: str, per_seed: str,
              shortfalls: list[str], margin: str = "", without_memory: str = "-") -> list[str]:
    met = ("yes" + (f", {margin}" if margin else "")) if not shortfalls else "no: " + "; ".join(shortfalls)
    return [goal, asked, sweep, PREDICTOR_LABEL[r["predictor"]], r["overrides"] or "-",
            figures, per_seed, without_memory, met]


def goal_rows() -> list[list[str]]:
    """Each of the issue's three goals against its best Belief-RL row with three seeds (goal 1
    among the static rows, and its limits again among the motion-head lookahead's rows; goal 3
    on the 10-human set): a row that meets the goal if any does, else the best by success
    (then time); and whether the three-seed means meet it (goal 1 also under --no-memory)."""
    test = _three_seed_rows("test")
    rates = lambda r: " / ".join(_pm(r["mean"][k], 3, d) for k, d in  # noqa: E731
                                 (("success_rate", 3), ("collision_rate", 3), ("nav_time_mean", 2))) + " s"
    seeds = lambda r: (", ".join(f"{p['success_rate']:.3f}" for p in r["per_seed"]) + " success; "  # noqa: E731
                       + ", ".join(f"{p['nav_time_mean']:.2f}" for p in r["per_seed"]) + " s")
    rows = []
    goal1_misses = lambda w, r: _goal1_shortfalls(r, _without_memory(w, r))  # noqa: E731
    # 1b: goal 1's limits on the one lookahead whose motion the network's memory supplies:
    # not the goal as written (it names the static predictor), shown beside it for the steerer.
    for label, predictor in (("1. static lookahead, motion from memory", "static"),
                             ("1b. goal 1's limits, motion head as the lookahead (not as written)",
                              "motion")):
        candidates = [(w, r) for w, r in test if r["predictor"] == predictor]
        if candidates:
            sweep, r = _pick_goal_row(candidates, goal1_misses)
            nomem = _without_memory(sweep, r)
            rows.append(_goal_row(label, ">= 0.99 / <= 0.01 / <= 10.8 s, and missed without memory",
                                  sweep, r, rates(r), seeds(r), goal1_misses(sweep, r),
                                  without_memory=_mean_rates(nomem) if nomem else "not evaluated"))
    fastest, fastest_time = _fastest_table1_row()
    if test:
        s, c, t = SARL_REFERENCE
        # "a shorter navigation time than every other method": the fastest Table 1 row
        # binds whenever it is faster than the reference seed
        limit, by = min((t, "SARL const. vel., one seed"), (fastest_time, fastest))

        def goal2_misses(r: dict) -> list[str]:
            miss = _shortfalls(r, s, c, math.inf)
            if _means(r)[2] >= limit:
                miss.append(f"time {_means(r)[2]:.2f} s >= {limit:.2f} s ({by})")
            return miss

        sweep, r = _pick_goal_row(test, lambda w, r: goal2_misses(r))
        miss = goal2_misses(r)
        # the time bar is met by a margin that the seeds' spread may swamp: say both
        margin = (f"{limit - _means(r)[2]:.2f} s under {limit:.2f} s on the mean time "
                  f"(seed std {r['mean']['nav_time_mean']['std']:.2f} s)")
        rows.append(_goal_row("2. best honest predictor",
                              f">= {s} / <= {c} / <= {t} s (SARL const. vel., one seed) and "
                              f"faster than every Table 1 row (fastest: {fastest}, "
                              f"{fastest_time:.2f} s)", sweep, r, rates(r), seeds(r), miss, margin))
    h10 = _three_seed_rows("h10")
    if h10:
        goal3_misses = lambda r: [f"success {_means(r)[0]:.3f} < 0.95"] * (_means(r)[0] < 0.95)  # noqa: E731
        sweep, r = _pick_goal_row(h10, lambda w, r: goal3_misses(r))
        rows.append(_goal_row("3. 10 humans, trained on 5", ">= 0.95 success", sweep, r,
                              f"{_means(r)[0]:.3f} success",
                              ", ".join(f"{p['success_rate']:.3f}" for p in r["per_seed"]),
                              goal3_misses(r)))
    return rows


def test_goals_table_has_the_best_three_seed_rows(available):
    assert_table_is(GOALS_HEADING, goal_rows())


def test_goal_rows_judge_a_row_by_its_three_seed_means():
    row = {"mean": {"success_rate": {"mean": 0.995}, "collision_rate": {"mean": 0.002},
                    "nav_time_mean": {"mean": 10.9}}}
    assert _shortfalls(row, 0.99, 0.01, 10.8) == ["time 10.90 s > 10.8 s"]
    assert _shortfalls(row, 0.998, 0.002, 11.06) == ["success 0.995 < 0.998"]
    assert _shortfalls(row, 0.99, 0.002, 11.0) == []
    at_bar = {"mean": {"success_rate": {"mean": (0.996 + 0.998 + 1.0) / 3},
                       "collision_rate": {"mean": 0.0},
                       "nav_time_mean": {"mean": 10.0}}}
    assert _shortfalls(at_bar, 0.998, 0.002, 11.06) == []


def test_a_goal_takes_a_row_that_meets_it_over_a_more_successful_one():
    def row(success, time):
        return {"mean": {"success_rate": {"mean": success}, "collision_rate": {"mean": 0.0},
                         "nav_time_mean": {"mean": time}}}
    rows = [("a", row(1.0, 10.8)), ("b", row(0.998, 10.6)), ("c", row(0.998, 10.5))]
    by_time = lambda r: ["slow"] * (_means(r)[2] >= 10.7)  # noqa: E731
    assert _pick_goal_row(rows, lambda w, r: by_time(r))[0] == "c"
    assert _pick_goal_row(rows, lambda w, r: ["missed"])[0] == "a"


def test_goal_1_is_met_only_if_the_row_misses_it_without_its_memory():
    def row(success, time):
        return {"mean": {"success_rate": {"mean": success}, "collision_rate": {"mean": 0.0},
                         "nav_time_mean": {"mean": time}}}
    fast = row(0.996, 10.69)
    assert _goal1_shortfalls(fast, row(0.66, 12.7)) == []
    assert _goal1_shortfalls(fast, row(0.99, 10.71)) == [
        "inside every limit without its memory too, so the motion is not from it"]
    assert _goal1_shortfalls(fast, None) == ["not evaluated with --no-memory on every seed"]
    # a row that misses the figures is judged on them alone
    assert _goal1_shortfalls(row(0.993, 11.05), row(0.993, 11.10)) == ["time 11.05 s > 10.8 s"]


def _markdown(cells: list[str], code: set[int]) -> str:
    """One table row, the cells at ``code`` in code marks (a "-", nothing set, stays plain)."""
    return "| " + " | ".join(f"`{c}`" if i in code and c != "-" else c
                             for i, c in enumerate(cells)) + " |"


# each generated table: its heading, its rows and the columns shown as code
GENERATED = [
    (GOALS_HEADING, goal_rows, {4}),
    (BELIEF_HEADING, belief_table_rows, {3}),
    (MEMORY_HEADING, memory_table_rows, {0}),
    (LOOKAHEAD_HEADING, lookahead_table_rows, {0, 3}),
    (STATIC_MEMORY_HEADING, static_memory_rows, {0}),
    (MOTION_ERROR_HEADING, motion_error_rows, {0}),
    (ABLATION_HEADING, ablation_rows, {2}),
    (RATIO_HEADING, ratio_table_rows, set()),
    (ROUTE_HEADING, route_rows, {3}),
    (SHARED_HEADING, shared_success_rows, {3}),
]


def rewrite_generated_tables() -> None:
    """Replace the body of each generated table in RESULTS.md by the files' rows (the
    header, the rule and every other line stay as written)."""
    lines = RESULTS.read_text().splitlines()
    for heading, rows, code in GENERATED:
        first = next(i for i in range(lines.index(heading) + 1, len(lines))
                     if lines[i].startswith("|"))
        end = first
        while end < len(lines) and lines[end].startswith("|"):
            end += 1
        lines[first + 2:end] = [_markdown(cells, code) for cells in rows()]
    RESULTS.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":  # python tests/python/test_results_doc.py [--write]
    import sys

    if sys.argv[1:] == ["--write"]:
        rewrite_generated_tables()
    else:  # print the generated tables' rows, to paste into RESULTS.md
        for heading, rows, code in GENERATED:
            print(heading)
            for cells in rows():
                print(_markdown(cells, code))
            print()

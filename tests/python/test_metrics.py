"""Evaluation metrics on hand-made episode records with known answers."""

import math

import pytest

from prl_rs.evaluate.metrics import aggregate_runs, episode_metrics, wilson_interval


def rec(seed, event, time, **kw):
    steps = kw.pop("steps", round(time / 0.25))
    return {"seed": seed, "event": event, "time": time, "steps": steps, **kw}


@pytest.mark.parametrize(
    ("k", "n", "lo", "hi"),
    [
        # Reference values of the Wilson score interval (z = 1.959964), as given by
        # statsmodels.stats.proportion.proportion_confint(k, n, method="wilson").
        (0, 100, 0.0, 0.036993),
        (100, 100, 0.963007, 1.0),
        (43, 100, 0.337333, 0.527846),
        (5, 10, 0.236593, 0.763407),
        (213, 500, 0.383383, 0.469746),
        (1, 1, 0.206549, 1.0),
    ],
)
def test_wilson_known_values(k, n, lo, hi):
    got = wilson_interval(k, n)
    assert got[0] == pytest.approx(lo, abs=1e-6)
    assert got[1] == pytest.approx(hi, abs=1e-6)


def test_wilson_edges_exact_and_symmetric():
    assert wilson_interval(0, 7)[0] == 0.0
    assert wilson_interval(7, 7)[1] == 1.0
    lo, hi = wilson_interval(3, 10)
    lo2, hi2 = wilson_interval(7, 10)
    assert lo == pytest.approx(1 - hi2) and hi == pytest.approx(1 - lo2)


@pytest.mark.parametrize(("k", "n"), [(0, 0), (-1, 10), (11, 10)])
def test_wilson_rejects_bad_counts(k, n):
    with pytest.raises(ValueError, match=r"^(n|successes) must"):
        wilson_interval(k, n)


def test_counts_rates_and_failed_seeds():
    records = [
        rec(1000, 1, 10.0),
        rec(1001, 1, 12.0),
        rec(1002, 2, 3.0),
        rec(1003, 3, 25.0),
        rec(1004, 1, 14.0),
        rec(1005, 2, 5.5),
    ]
    m = episode_metrics(records)
    assert m["num_cases"] == 6
    assert (m["success_count"], m["collision_count"], m["timeout_count"]) == (3, 2, 1)
    assert m["success_rate"] == pytest.approx(0.5)
    assert m["collision_rate"] == pytest.approx(1 / 3)
    assert m["timeout_rate"] == pytest.approx(1 / 6)
    assert m["success_ci95"] == pytest.approx(list(wilson_interval(3, 6)))
    assert m["collision_seeds"] == [1002, 1005]
    assert m["timeout_seeds"] == [1003]
    assert m["success_seeds"] == [1000, 1001, 1004]


def test_navigation_time_over_successes_only():
    # The timeout (25 s) and the collision (1 s) must not enter the mean.
    records = [rec(0, 1, 10.0), rec(1, 1, 12.0), rec(2, 3, 25.0), rec(3, 2, 1.0)]
    m = episode_metrics(records)
    assert m["nav_time_mean"] == pytest.approx(11.0)
    assert m["nav_time_std"] == pytest.approx(1.0)  # population std of (10, 12)


def test_no_success_gives_nan_navigation_time():
    m = episode_metrics([rec(0, 2, 2.0), rec(1, 3, 25.0)])
    assert math.isnan(m["nav_time_mean"])
    assert m["success_rate"] == 0.0


def test_danger_frequency_and_mean_dmin():
    records = [
        rec(0, 1, 2.5, steps=10, danger_steps=2, danger_dmin_sum=0.1 + 0.15),
        rec(1, 2, 7.5, steps=30, danger_steps=3, danger_dmin_sum=0.05 * 3),
    ]
    m = episode_metrics(records)
    assert m["total_steps"] == 40 and m["danger_steps"] == 5
    assert m["danger_frequency"] == pytest.approx(5 / 40)
    assert m["danger_mean_dmin"] == pytest.approx((0.25 + 0.15) / 5)


def test_means_of_return_path_and_separation():
    records = [
        rec(0, 1, 10.0, discounted_return=0.5, path_length=8.0, min_separation=0.3),
        rec(1, 2, 4.0, discounted_return=-0.25, path_length=4.0, min_separation=-0.1),
        rec(2, 1, 9.0, discounted_return=0.6, path_length=8.2, min_separation=math.inf),
    ]
    m = episode_metrics(records)
    assert m["discounted_return_mean"] == pytest.approx(0.85 / 3)
    assert m["path_length_mean"] == pytest.approx(20.2 / 3)
    assert m["path_length_success_mean"] == pytest.approx(8.1)
    # inf (no humans) is left out of the separation statistics
    assert m["min_separation_mean"] == pytest.approx(0.1)
    assert m["min_separation_min"] == pytest.approx(-0.1)


def test_bad_records_are_rejected():
    with pytest.raises(ValueError, match="empty"):
        episode_metrics([])
    with pytest.raises(ValueError, match="event"):
        episode_metrics([rec(0, 0, 3.0)])  # still running is not a finished episode


def test_aggregate_mean_and_std_across_runs():
    runs = [
        {"success_rate": 0.8, "collision_rate": 0.2, "nav_time_mean": 11.0},
        {"success_rate": 0.9, "collision_rate": 0.1, "nav_time_mean": math.nan},
        {"success_rate": 1.0, "collision_rate": 0.0, "nav_time_mean": 13.0},
    ]
    agg = aggregate_runs(runs)
    assert agg["success_rate"]["mean"] == pytest.approx(0.9)
    assert agg["success_rate"]["std"] == pytest.approx(0.1)  # sample std, ddof = 1
    assert agg["collision_rate"]["mean"] == pytest.approx(0.1)
    # a run without successes has no navigation time: averaged over the other two
    assert agg["nav_time_mean"]["mean"] == pytest.approx(12.0)
    assert agg["nav_time_mean"]["n"] == 2
    assert aggregate_runs(runs[:1])["success_rate"]["std"] == 0.0
    with pytest.raises(ValueError):
        aggregate_runs([])

"""Episode animations, trajectory PNGs and training-curve plots (headless)."""

import csv
import shutil

import numpy as np
import pytest
from PIL import Image, ImageSequence

from prl_rs import _crowdsim, plot
from prl_rs.evaluate import render
from prl_rs.evaluate.runner import Trace


def make_trace(steps=6, humans=3, attention=True):
    tr = Trace(
        seed=1007,
        goal=np.array([0.0, 4.0]),
        robot_radius=0.3,
        human_radii=np.full(humans, 0.3),
        event=1,
        time_step=0.25,
    )
    for t in range(steps + 1):
        tr.robot.append(np.array([0.0, -4.0 + t]))
        tr.humans.append(
            np.stack(
                [
                    np.array([np.cos(a), np.sin(a)]) * (4 - t * 0.5)
                    for a in np.linspace(0, 2, humans)
                ]
            )
        )
    for t in range(steps):
        w = np.exp(np.arange(4) * (t + 1) / steps)
        tr.attention.append(w / w.sum() if attention else None)
    return tr


def frames(path):
    with Image.open(path) as im:
        return sum(1 for _ in ImageSequence.Iterator(im))


@pytest.mark.parametrize("attention", [True, False])
def test_gif_has_one_frame_per_state(tmp_path, attention):
    tr = make_trace(steps=6, attention=attention)
    out = render.animate(tr, tmp_path / "ep.gif", label="P-RL")
    assert frames(out) == 6 + 1


def test_trajectory_png(tmp_path):
    out = render.trajectory_png(make_trace(), tmp_path / "sub" / "traj.png")
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size[0] > 200


def test_bad_animation_outputs(tmp_path, monkeypatch):
    with pytest.raises(ValueError, match=r"\.gif or \.mp4"):
        render.animate(make_trace(), tmp_path / "ep.avi")
    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(RuntimeError, match="ffmpeg"):
        render.animate(make_trace(), tmp_path / "ep.mp4")


@pytest.mark.skipif(not hasattr(_crowdsim, "BatchEnv"), reason="extension without BatchEnv")
def test_cli_render_orca_case(tmp_path):
    from prl_rs.evaluate.cli import main

    out = tmp_path / "case3.gif"
    assert main(["--policy", "orca", "--render", "3", "--out", str(out)]) == 0
    assert out.is_file() and out.with_suffix(".png").is_file()
    from prl_rs.evaluate.baselines import make_baseline
    from prl_rs.evaluate.runner import run_cases

    records, _ = run_cases(make_baseline("orca", {}), {}, [1003])
    assert frames(out) == records[0]["steps"] + 1


def write_log(path, rows, columns):
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns)
        w.writeheader()
        for r in rows:
            w.writerow(r)


def test_plot_runs_png_and_svg(tmp_path):
    cols = [
        "phase",
        "episode",
        "success_rate",
        "collision_rate",
        "timeout_rate",
        "reward",
        "nav_time",
        "loss",
        "epsilon",
    ]
    for k, name in enumerate(("seed0", "seed1")):
        d = tmp_path / name
        d.mkdir()
        rows = [{"phase": "il", "episode": 0, "success_rate": 0.4}]
        rows += [
            {
                "phase": "train",
                "episode": 10 * (i + 1),
                "success_rate": i / 20,
                "collision_rate": 1 - i / 20,
                "timeout_rate": 0,
                "reward": 0.1 * i + k,
                "nav_time": "" if i == 0 else 12 - i / 10,
                "loss": 0.1,
                "epsilon": 0.5,
            }
            for i in range(20)
        ]
        write_log(d / "log.csv", rows, cols)
    # a log without reward and navigation time columns still plots
    d = tmp_path / "sparse"
    d.mkdir()
    write_log(
        d / "log.csv",
        [{"episode": i, "success_rate": 0.5} for i in range(5)],
        ["episode", "success_rate"],
    )
    assert (
        plot.main(
            [
                str(tmp_path / "seed0"),
                str(tmp_path / "seed1"),
                str(d),
                "--out",
                str(tmp_path / "fig" / "curves"),
                "--smooth",
                "5",
            ]
        )
        == 0
    )
    for ext in (".png", ".svg"):
        assert (tmp_path / "fig" / f"curves{ext}").stat().st_size > 1000


def test_plot_series_and_smoothing():
    rows = [{"phase": "il", "episode": "0", "reward": "9"}] + [
        {"phase": "train", "episode": str(i), "reward": str(i)} for i in range(1, 5)
    ]
    x, y = plot.series(rows, ("reward",))
    assert x.tolist() == [1, 2, 3, 4] and y.tolist() == [1, 2, 3, 4]
    assert plot.series(rows, ("nav_time",)) is None
    assert plot.smooth(np.array([1.0, 2, 3, 4]), 2).tolist() == [1.0, 1.5, 2.5, 3.5]
    with pytest.raises(ValueError):
        plot.smooth(np.ones(3), 0)


def test_plot_errors(tmp_path):
    assert plot.main([str(tmp_path), "--out", str(tmp_path / "x")]) == 2
    with pytest.raises(ValueError, match="labels"):
        plot.plot_runs([tmp_path], tmp_path / "x", labels=["a", "b"])


def test_plot_band_over_seeds():
    a = (np.array([0.0, 10, 20, 30]), np.array([0.0, 1, 2, 3]))
    b = (np.array([10.0, 20, 30, 40]), np.array([3.0, 3, 3, 3]))
    x, mean, lo, hi, n = plot.band([a, b])
    # cut to the range both cover, on the first curve's grid
    assert x.tolist() == [10, 20, 30] and n == 2
    assert mean.tolist() == [2.0, 2.5, 3.0]
    assert lo.tolist() == [1, 2, 3] and hi.tolist() == [3, 3, 3]
    # curves that share no x range give no band
    assert plot.band([a, (np.array([50.0, 60]), np.array([1.0, 1]))]) is None
    # a grid between the other curve's points is interpolated
    c = (np.array([0.0, 30]), np.array([0.0, 30]))
    assert plot.band([a, c])[1].tolist() == [0.0, 5.5, 11.0, 16.5]


def test_plot_bands_group_by_seed_suffix(tmp_path):
    dirs = []
    for name in ("prl-static-partial-seed0", "prl-static-partial-seed1", "sarl-static-partial-seed0"):
        d = tmp_path / name
        d.mkdir()
        write_log(d / "log.csv", [{"episode": 10 * i, "success_rate": i / 10} for i in range(10)],
                  ["episode", "success_rate"])
        dirs.append(d)
    assert plot.group_labels(dirs, None) == ["prl-static-partial"] * 2 + ["sarl-static-partial"]
    assert plot.group_labels(dirs, ["a", "b", "a"]) == ["a", "b", "a"]
    out = tmp_path / "bands"
    assert plot.main([*map(str, dirs), "--bands", "--out", str(out)]) == 0
    assert out.with_suffix(".png").stat().st_size > 1000

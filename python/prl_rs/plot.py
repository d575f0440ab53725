"""``python -m prl_rs.plot RUN_DIR [RUN_DIR ...] --out FILE_STEM``: training curves.

Four panels like the paper's Fig. 2 (success rate, collision rate, reward,
navigation time against training episodes), one line per run, smoothed with a
trailing moving average, written as FILE_STEM.png and FILE_STEM.svg (Agg).

``--bands`` draws one line per *group* of runs instead: the mean over the
group's runs (training seeds, typically) with a shaded band from their
minimum to their maximum. Runs with the same ``--labels`` name form a group;
without ``--labels`` the group is the run dir's name less a trailing
``-seedN`` (the sweep's trial names), so ``trials/prl-*-seed*`` plots one
band per setting.

Reads each run's ``log.csv`` (written by ``python -m prl_rs.train``). Tolerant
of the log's exact layout: the x axis is the first present of ``episode``,
``episodes``; a ``phase`` column, when present, selects the rows of
``--phase`` (default: the training rows, ``all`` keeps every row); missing or empty
cells are skipped and a panel without data says so.
"""

from __future__ import annotations

import argparse
import csv
import math
import re
import sys
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

# (panel title, candidate column names in the log, y label)
PANELS = (
    ("Success rate", ("success_rate", "success"), "success rate"),
    ("Collision rate", ("collision_rate", "collision"), "collision rate"),
    ("Reward", ("reward", "mean_return", "mean_reward", "discounted_return"), "discounted return"),
    ("Navigation time", ("nav_time", "navigation_time", "nav_time_mean"), "time (s)"),
)
X_COLUMNS = ("episode", "episodes", "episode_count")
SPARSE_POINTS = 30
SEED_SUFFIX = re.compile(r"-seed\d+$")


def read_log(path: Path) -> list[dict[str, str]]:
    path = Path(path)
    if path.is_dir():
        path = path / "log.csv"
    if not path.is_file():
        raise FileNotFoundError(f"no training log at {path}")
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def _float(text: str | None) -> float:
    try:
        return float(text) if text not in (None, "") else math.nan
    except ValueError:
        return math.nan


TRAIN_PHASES = ("train", "rl")


def select_phase(rows: Sequence[dict[str, str]], phase: str) -> Sequence[dict[str, str]]:
    """Rows of one phase. 'auto': the first of TRAIN_PHASES present, else all."""
    if not rows or "phase" not in rows[0] or phase == "all":
        return rows
    if phase == "auto":
        present = {r.get("phase") for r in rows}
        phase = next((p for p in TRAIN_PHASES if p in present), None)
        if phase is None:
            return rows
    return [r for r in rows if r.get("phase") == phase]


def series(rows: Sequence[dict[str, str]], names: Sequence[str], phase: str = "auto"):
    """(x, y) arrays of the first present column in names (NaNs dropped)."""
    if not rows:
        return None
    cols = rows[0].keys()
    xcol = next((c for c in X_COLUMNS if c in cols), None)
    ycol = next((c for c in names if c in cols), None)
    if ycol is None:
        return None
    rows = select_phase(rows, phase)
    x = np.array([_float(r[xcol]) if xcol else i for i, r in enumerate(rows)], dtype=float)
    y = np.array([_float(r[ycol]) for r in rows], dtype=float)
    keep = np.isfinite(x) & np.isfinite(y)
    if not keep.any():
        return None
    return x[keep], y[keep]


def smooth(y: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average over up to `window` points (shorter at the start)."""
    if window < 1:
        raise ValueError(f"smoothing window must be >= 1, got {window}")
    if window == 1 or y.size == 0:
        return y.copy()
    c = np.cumsum(np.insert(y, 0, 0.0))
    idx = np.arange(1, y.size + 1)
    lo = np.maximum(0, idx - window)
    return (c[idx] - c[lo]) / (idx - lo)


def band(curves: Sequence[tuple[np.ndarray, np.ndarray]]):
    """(x, mean, min, max, n) of curves on the first curve's x grid, cut to the x
    range every curve covers (seeds of one schedule log the same x; others are
    interpolated linearly)."""
    lo = max(x[0] for x, _ in curves)
    hi = min(x[-1] for x, _ in curves)
    grid = curves[0][0]
    grid = grid[(grid >= lo) & (grid <= hi)]
    if grid.size == 0:
        return None
    ys = np.stack([np.interp(grid, x, y) for x, y in curves])
    return grid, ys.mean(axis=0), ys.min(axis=0), ys.max(axis=0), len(curves)


def group_labels(run_dirs: Sequence[Path], labels: Sequence[str] | None) -> list[str]:
    if labels:
        return list(labels)
    return [SEED_SUFFIX.sub("", Path(d).resolve().name) for d in run_dirs]


def plot_runs(
    run_dirs: Sequence[Path],
    out_stem: Path,
    labels: Sequence[str] | None = None,
    window: int = 1,
    phase: str = "auto",
    bands: bool = False,
) -> list[Path]:
    if not run_dirs:
        raise ValueError("no run directories given")
    if labels is not None and len(labels) != len(run_dirs):
        raise ValueError(f"--labels has {len(labels)} names for {len(run_dirs)} runs")
    if bands:
        labels = group_labels(run_dirs, labels)
    else:
        labels = list(labels) if labels else [Path(d).resolve().name for d in run_dirs]
    logs = [read_log(d) for d in run_dirs]
    # (label, logs) per line: a group of runs with --bands, else each run alone
    lines: list[tuple[str, list[list[dict[str, str]]]]] = []
    for rows, label in zip(logs, labels, strict=True):
        same = [members for name, members in lines if name == label] if bands else []
        if same:
            same[0].append(rows)
        else:
            lines.append((label, [rows]))
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    try:
        for ax, (title, names, ylabel) in zip(axes.flat, PANELS, strict=True):
            drawn = False
            for k, (label, members) in enumerate(lines):
                curves = [s for s in (series(rows, names, phase) for rows in members) if s]
                if not curves:
                    continue
                curves = [(x, smooth(y, window)) for x, y in curves]
                color = f"C{k % 10}"  # one colour per line across panels
                if bands:
                    b = band(curves)
                    if b is None:
                        continue
                    x, y, y_lo, y_hi, n = b
                    label = f"{label} (n={n})"
                    if n > 1:
                        ax.fill_between(x, y_lo, y_hi, color=color, alpha=0.2, lw=0)
                else:
                    x, y = curves[0]
                # Markers so that short logs (a single logged window) still show.
                marker = "o" if x.size <= SPARSE_POINTS else None
                ax.plot(x, y, label=label, lw=1.5, color=color, marker=marker, markersize=4)
                drawn = True
            ax.set_title(title)
            ax.set_xlabel("episodes")
            ax.set_ylabel(ylabel)
            ax.grid(alpha=0.3)
            if drawn:
                ax.legend(fontsize=8)
            else:
                ax.text(
                    0.5,
                    0.5,
                    f"no {names[0]} in the logs",
                    ha="center",
                    va="center",
                    transform=ax.transAxes,
                    color="gray",
                )
        note = f" (moving average over {window} log rows)" if window > 1 else ""
        if bands:
            note += "; mean over runs, band min to max"
        fig.suptitle(f"Training curves{note}")
        fig.tight_layout()
        out_stem = Path(out_stem)
        if out_stem.suffix.lower() in (".png", ".svg"):
            out_stem = out_stem.with_suffix("")
        out_stem.parent.mkdir(parents=True, exist_ok=True)
        paths = [out_stem.with_name(out_stem.name + ext) for ext in (".png", ".svg")]
        for p in paths:
            fig.savefig(p, dpi=110)
    finally:
        plt.close(fig)
    return paths


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m prl_rs.plot", description=__doc__.split("\n")[0])
    p.add_argument(
        "runs",
        nargs="+",
        type=Path,
        metavar="RUN_DIR",
        help="training run dirs (or their log.csv files)",
    )
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        metavar="FILE_STEM",
        help="output path without extension (.png and .svg are written)",
    )
    p.add_argument(
        "--labels",
        nargs="+",
        default=None,
        help="legend names, one per run (with --bands, runs of one name form a group)",
    )
    p.add_argument(
        "--bands",
        action="store_true",
        help="one line per group of runs (mean, band min to max; e.g. the training "
        "seeds of one setting); groups by --labels, else by the dir name less a "
        "trailing -seedN",
    )
    p.add_argument(
        "--smooth",
        type=int,
        default=1,
        metavar="WINDOW",
        help="moving-average window in log rows (default 1: raw)",
    )
    p.add_argument(
        "--phase",
        default="auto",
        help="rows whose phase column has this value (default auto: 'train' or "
        "'rl' rows when the log has them; 'all' for every row)",
    )
    args = p.parse_args(argv)
    try:
        paths = plot_runs(args.runs, args.out, args.labels, args.smooth, args.phase,
                          bands=args.bands)
    except (ValueError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print("wrote " + ", ".join(str(x) for x in paths))
    return 0


if __name__ == "__main__":
    sys.exit(main())

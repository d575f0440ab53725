"""Episode animations (GIF, or MP4 with ffmpeg) and static trajectory PNGs.

Headless: the Agg backend is selected before pyplot is imported. One frame per
recorded state (frame 0 = the reset state, so an episode of T steps gives
T + 1 frames). For policies that expose ``last_attention`` (P-RL: weights over
its k frames) a bar inset shows the weights of the decision taken in that
frame (the last frame repeats the final decision's weights).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import animation
from matplotlib.patches import Circle

from prl_rs.evaluate.metrics import EVENT_NAMES
from prl_rs.evaluate.runner import Trace

ROBOT_COLOR = "gold"
GOAL_COLOR = "red"
HUMAN_CMAP = "tab10"


def _arrays(trace: Trace) -> tuple[np.ndarray, np.ndarray]:
    if not trace.robot:
        raise ValueError(f"trace of seed {trace.seed} has no frames")
    return np.asarray(trace.robot), np.asarray(trace.humans)  # (F, 2), (F, H, 2)


def _limits(robot: np.ndarray, humans: np.ndarray, goal, margin: float = 1.0):
    pts = [robot.reshape(-1, 2), humans.reshape(-1, 2)]
    if goal is not None:
        pts.append(np.asarray(goal).reshape(1, 2))
    allp = np.concatenate(pts)
    lo, hi = allp.min(axis=0) - margin, allp.max(axis=0) + margin
    # Square view so circles look round; centre on the data.
    half = float(max(hi - lo)) / 2
    mid = (lo + hi) / 2
    return (mid[0] - half, mid[0] + half), (mid[1] - half, mid[1] + half)


def _setup_axes(ax, trace: Trace, robot, humans):
    xl, yl = _limits(robot, humans, trace.goal)
    ax.set_xlim(*xl)
    ax.set_ylim(*yl)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if trace.goal is not None:
        ax.plot(
            *trace.goal,
            marker="*",
            color=GOAL_COLOR,
            markersize=16,
            linestyle="None",
            label="goal",
            zorder=4,
        )


def _radii(trace: Trace, num: int) -> np.ndarray:
    return trace.human_radii if trace.human_radii is not None else np.full(num, 0.3)


def _human_colors(num: int):
    cmap = plt.get_cmap(HUMAN_CMAP)
    return [cmap(j % 10) for j in range(num)]


def _title(trace: Trace, label: str | None) -> str:
    ev = EVENT_NAMES.get(trace.event, str(trace.event))
    steps = len(trace.robot) - 1
    head = f"{label}: " if label else ""
    return f"{head}seed {trace.seed} - {ev} after {steps * trace.time_step:.2f} s"


def trajectory_png(trace: Trace, path: Path, label: str | None = None, every: float = 1.0) -> Path:
    """Static picture: full paths, and agent discs every `every` seconds with
    the time written beside the robot (CrowdNav's trajectory plot)."""
    robot, humans = _arrays(trace)
    fig, ax = plt.subplots(figsize=(6.4, 6.4))
    try:
        _setup_axes(ax, trace, robot, humans)
        colors = _human_colors(humans.shape[1])
        stride = max(1, round(every / trace.time_step))
        frames = list(range(0, len(robot), stride))
        if frames[-1] != len(robot) - 1:
            frames.append(len(robot) - 1)
        radii = _radii(trace, humans.shape[1])
        for j in range(humans.shape[1]):
            ax.plot(humans[:, j, 0], humans[:, j, 1], color=colors[j], lw=1, alpha=0.6)
        ax.plot(robot[:, 0], robot[:, 1], color="black", lw=1.5, alpha=0.8, label="robot path")
        for n, f in enumerate(frames):
            alpha = 0.25 + 0.75 * (n + 1) / len(frames)
            for j in range(humans.shape[1]):
                ax.add_patch(
                    Circle(humans[f, j], radii[j], fc=colors[j], ec="black", lw=0.5, alpha=alpha)
                )
            ax.add_patch(
                Circle(
                    robot[f],
                    trace.robot_radius,
                    fc=ROBOT_COLOR,
                    ec="black",
                    lw=0.8,
                    alpha=alpha,
                    zorder=3,
                )
            )
            ax.text(
                robot[f, 0],
                robot[f, 1],
                f"{f * trace.time_step:g}",
                fontsize=7,
                ha="center",
                va="center",
                zorder=5,
            )
        ax.set_title(_title(trace, label), fontsize=10)
        ax.legend(loc="upper right", fontsize=8)
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110, bbox_inches="tight")
    finally:
        plt.close(fig)
    return path


def _frame_labels(width: int) -> list[str]:
    # P-RL's k frames: the k-1 newest observed ones (t-k+2 .. t) and the chosen
    # action's predicted next frame (t+1), oldest first.
    labels = [f"t-{width - 2 - i}" if i < width - 2 else "t" for i in range(width - 1)]
    return [*labels, "t+1"]


def _writer(path: Path, fps: float):
    suffix = path.suffix.lower()
    if suffix == ".gif":
        return animation.PillowWriter(fps=fps)
    if suffix == ".mp4":
        if shutil.which("ffmpeg") is None:
            raise RuntimeError(
                f"cannot write {path}: MP4 needs ffmpeg on the PATH and none was found; "
                "install ffmpeg or ask for a .gif"
            )
        return animation.FFMpegWriter(fps=fps)
    raise ValueError(f"animation output must end in .gif or .mp4, got {path.name!r}")


def animate(
    trace: Trace, path: Path, label: str | None = None, fps: float | None = None, trail: int = 8
) -> Path:
    """Write the episode as GIF/MP4: one frame per state (steps + 1 frames)."""
    path = Path(path)
    fps = fps if fps is not None else 1.0 / trace.time_step
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    writer = _writer(path, fps)
    robot, humans = _arrays(trace)
    num_frames = len(robot)
    att = [a for a in trace.attention]
    has_att = any(a is not None for a in att)

    fig, ax = plt.subplots(figsize=(6.4, 6.4))
    try:
        _setup_axes(ax, trace, robot, humans)
        colors = _human_colors(humans.shape[1])
        radii = _radii(trace, humans.shape[1])
        human_discs = [
            ax.add_patch(
                Circle(humans[0, j], radii[j], fc=colors[j], ec="black", lw=0.5, alpha=0.8)
            )
            for j in range(humans.shape[1])
        ]
        labels = [
            ax.text(*humans[0, j], str(j), fontsize=7, ha="center", va="center")
            for j in range(humans.shape[1])
        ]
        human_trails = [
            ax.plot([], [], color=colors[j], lw=1, alpha=0.5)[0] for j in range(humans.shape[1])
        ]
        robot_disc = ax.add_patch(
            Circle(robot[0], trace.robot_radius, fc=ROBOT_COLOR, ec="black", lw=1, zorder=3)
        )
        robot_trail = ax.plot([], [], color="black", lw=1.5, alpha=0.7)[0]
        clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=10)
        ax.set_title(_title(trace, label), fontsize=10)

        bars = None
        if has_att:
            width = len(next(a for a in att if a is not None))
            inset = fig.add_axes((0.68, 0.72, 0.2, 0.12))
            bars = inset.bar(range(width), np.zeros(width), color="tab:blue")
            inset.set_ylim(0, 1)
            inset.set_xticks(range(width))
            inset.set_xticklabels(_frame_labels(width), fontsize=6)
            inset.tick_params(axis="y", labelsize=6)
            inset.set_title("attention over frames (t+1: predicted)", fontsize=7)

        def draw(f: int):
            lo = max(0, f - trail) if trail > 0 else 0
            for j, disc in enumerate(human_discs):
                disc.center = tuple(humans[f, j])
                labels[j].set_position(tuple(humans[f, j]))
                human_trails[j].set_data(humans[lo : f + 1, j, 0], humans[lo : f + 1, j, 1])
            robot_disc.center = tuple(robot[f])
            robot_trail.set_data(robot[: f + 1, 0], robot[: f + 1, 1])
            text = f"t = {f * trace.time_step:.2f} s"
            if f == num_frames - 1:
                text += f"  ({EVENT_NAMES.get(trace.event, trace.event)})"
            clock.set_text(text)
            if bars is not None:
                a = att[min(f, len(att) - 1)] if att else None
                for b, h in zip(bars, a if a is not None else np.zeros(len(bars)), strict=True):
                    b.set_height(float(h))
            return []

        anim = animation.FuncAnimation(fig, draw, frames=num_frames, blit=False, repeat=False)
        path.parent.mkdir(parents=True, exist_ok=True)
        anim.save(str(path), writer=writer, dpi=80)
    finally:
        plt.close(fig)
    return path

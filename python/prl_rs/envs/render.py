"""A minimal ``rgb_array`` frame (numpy only): humans, robot and goal as discs.

Animations and plots with matplotlib live in ``prl_rs.plot``; this is the
cheap frame that gymnasium's ``render()`` returns.
"""

from __future__ import annotations

from typing import Any

import numpy as np

SIZE = 320  # pixels per side
BACKGROUND = (255, 255, 255)
ROBOT = (220, 40, 40)
GOAL = (40, 160, 40)
HUMAN = (40, 90, 220)


def _disc(frame: np.ndarray, center: np.ndarray, radius_px: float, color: tuple[int, int, int]):
    ys, xs = np.ogrid[: frame.shape[0], : frame.shape[1]]
    mask = (xs - center[0]) ** 2 + (ys - center[1]) ** 2 <= max(radius_px, 1.0) ** 2
    frame[mask] = color


def render_frame(obs: dict[str, np.ndarray], config: dict[str, Any]) -> np.ndarray:
    """(SIZE, SIZE, 3) uint8 image of one observation; the world square is sized to the scenario."""
    half = max(float(config["circle_radius"]), float(config["square_width"]) / 2) + 1.0
    scale = SIZE / (2 * half)

    def to_px(p: np.ndarray) -> np.ndarray:
        return np.array([(p[0] + half) * scale, (half - p[1]) * scale])

    frame = np.empty((SIZE, SIZE, 3), dtype=np.uint8)
    frame[:] = BACKGROUND
    robot = obs["robot"]
    _disc(frame, to_px(robot[5:7]), 0.1 * scale, GOAL)
    radius_col = obs["humans"].shape[1] - 1  # radius is the last column in both layouts
    for human in obs["humans"]:
        _disc(frame, to_px(human[:2]), human[radius_col] * scale, HUMAN)
    _disc(frame, to_px(robot[:2]), robot[7] * scale, ROBOT)
    return frame

"""Robot-centric state transform shared by every value network.

Raw observations follow docs/interfaces.md:

* robot, 9 columns ``[px, py, vx, vy, theta, gx, gy, radius, v_pref]``
* human, partial observability, 4 columns ``[px, py, theta, radius]``
* human, full observability, 5 columns ``[px, py, vx, vy, radius]``

CrowdNav's ``rotate``: the x axis points from the robot to its goal. Each
robot-human pair becomes 13 features,

* robot part (6): ``[dg, v_pref, theta', radius, vx', vy']``
  (``theta'`` = theta minus the goal direction for unicycle, 0 for holonomic),
* human part (7), full: ``[px', py', vx', vy', radius, d, radius_sum]``;
  partial: ``[px', py', cos(theta_h'), sin(theta_h'), radius, d, radius_sum]``
  with ``theta_h'`` the human's body orientation in the robot frame.

Under partial observability the features therefore hold the same count (13)
but no velocity: the orientation enters as a unit vector so that the network
sees no wrap-around at ±π. Everything is vectorised over any leading batch
dimensions and the humans; no Python loops.
"""

from __future__ import annotations

import torch

ROBOT_DIM = 9
ROBOT_FEATURES = 6
HUMAN_FEATURES = 7
PAIR_FEATURES = ROBOT_FEATURES + HUMAN_FEATURES  # 13

OBSERVABILITY_DIMS = {"partial": 4, "full": 5}


def human_dim(observability: str) -> int:
    """Number of raw human columns for an observability mode."""
    try:
        return OBSERVABILITY_DIMS[observability]
    except KeyError:
        raise ValueError(
            f"observability must be one of {sorted(OBSERVABILITY_DIMS)}, got {observability!r}"
        ) from None


def robot_features(robot: torch.Tensor, holonomic: bool) -> tuple[torch.Tensor, torch.Tensor]:
    """Return (features (..., 6), goal direction angle (...,)) of raw robot states (..., 9)."""
    if robot.shape[-1] != ROBOT_DIM:
        raise ValueError(f"robot state needs {ROBOT_DIM} columns, got shape {tuple(robot.shape)}")
    px, py, vx, vy, theta, gx, gy, radius, v_pref = robot.unbind(-1)
    dx = gx - px
    dy = gy - py
    rot = torch.atan2(dy, dx)
    cos_r = torch.cos(rot)
    sin_r = torch.sin(rot)
    dg = torch.sqrt(dx * dx + dy * dy)
    vx_r = vx * cos_r + vy * sin_r
    vy_r = vy * cos_r - vx * sin_r
    theta_r = torch.zeros_like(theta) if holonomic else theta - rot
    feats = torch.stack([dg, v_pref, theta_r, radius, vx_r, vy_r], dim=-1)
    return feats, rot


def transform(
    robot: torch.Tensor,
    humans: torch.Tensor,
    observability: str = "partial",
    holonomic: bool = True,
) -> torch.Tensor:
    """Pair features (..., H, 13) from raw robot (..., 9) and humans (..., H, D).

    ``humans`` may broadcast against ``robot`` in the leading dimensions (for
    example one predicted crowd (N, 1, H, D) against 81 candidate robot states
    (N, 81, 9)).
    """
    d = human_dim(observability)
    if humans.shape[-1] != d:
        raise ValueError(
            f"{observability} observability needs {d} human columns, "
            f"got shape {tuple(humans.shape)}"
        )
    if humans.shape[-2] < 1:
        raise ValueError("the state transform needs at least one human")
    rfeat, rot = robot_features(robot, holonomic)
    cos_r = torch.cos(rot)[..., None]
    sin_r = torch.sin(rot)[..., None]
    rpx = robot[..., 0:1]
    rpy = robot[..., 1:2]
    rrad = robot[..., 7:8]
    hpx = humans[..., 0]
    hpy = humans[..., 1]
    dx = hpx - rpx
    dy = hpy - rpy
    px_r = dx * cos_r + dy * sin_r
    py_r = dy * cos_r - dx * sin_r
    if observability == "full":
        hvx = humans[..., 2]
        hvy = humans[..., 3]
        c1 = hvx * cos_r + hvy * sin_r
        c2 = hvy * cos_r - hvx * sin_r
    else:
        # Orientation relative to the robot frame, as a unit vector.
        rel = humans[..., 2] - rot[..., None]
        c1 = torch.cos(rel)
        c2 = torch.sin(rel)
    hrad = humans[..., -1]
    dist = torch.sqrt(dx * dx + dy * dy)
    rsum = hrad + rrad
    cols = torch.broadcast_tensors(px_r, py_r, c1, c2, hrad, dist, rsum)
    hfeat = torch.stack(cols, dim=-1)
    lead = hfeat.shape[:-1]
    rfeat = rfeat[..., None, :].expand(*lead, ROBOT_FEATURES)
    return torch.cat([rfeat, hfeat], dim=-1)


class StateTransform:
    """The transform bound to one env configuration (observability, kinematics)."""

    def __init__(self, observability: str = "partial", kinematics: str = "holonomic"):
        self.human_dim = human_dim(observability)
        if kinematics not in ("holonomic", "unicycle"):
            raise ValueError(f"kinematics must be 'holonomic' or 'unicycle', got {kinematics!r}")
        self.observability = observability
        self.holonomic = kinematics == "holonomic"

    def __call__(self, robot: torch.Tensor, humans: torch.Tensor) -> torch.Tensor:
        return transform(robot, humans, self.observability, self.holonomic)


# torch's elementwise CPU kernels run whole SIMD vectors and finish a tensor's
# tail with scalar code, and split tensors of more than 32768 elements between
# threads: sin/cos/atan2 of one frame can differ in the last bit with the
# batch it is computed in. Blocks of a fixed frame count (a multiple of 32,
# under 32768 elements per op) put every frame on the vector path alone, so
# its features are the same whatever batch, resume or thread count.
_GRAIN = 32768
_LANES = 32


def block_frames(num_humans: int) -> int:
    """Frames per canonical block for ``num_humans`` humans."""
    return _LANES * max(1, _GRAIN // (_LANES * max(1, num_humans)))


def transform_canonical(transform_fn, robot: torch.Tensor, humans: torch.Tensor) -> torch.Tensor:
    """``transform_fn(robot, humans)`` over frames (M, 9), (M, H, D) in fixed-size blocks,
    bit-identical per frame whatever M and the neighbouring frames (see above)."""
    m, h = robot.shape[0], humans.shape[1]
    block = block_frames(h)
    out = []
    for start in range(0, m, block):
        r, hu = robot[start : start + block], humans[start : start + block]
        n = r.shape[0]
        if n < block:  # pad with copies of the first frame (valid states, discarded)
            r = torch.cat([r, r[:1].expand(block - n, -1)])
            hu = torch.cat([hu, hu[:1].expand(block - n, -1, -1)])
        out.append(transform_fn(r.contiguous(), hu.contiguous())[:n])
    return torch.cat(out) if out else transform_fn(robot, humans)

"""Belief-RL: a belief per human (ours, beyond the paper; docs/design.md, "A per-human belief").

P-RL pools the humans of a frame into one vector before its LSTM, so its
memory holds the crowd, not any one human. Here each human keeps its own:

* Track encoder: a human's pair features over the last ``history`` frames
  (oldest first, each frame in its own robot-centric frame as in P-RL; under
  partial observability position, orientation and radius, no velocity) go
  through an MLP and a recurrent cell (GRU or LSTM) whose weights every human
  shares; the cell's last state is that human's belief b_i.
* Attention over humans: SARL's score of [b_i, mean_j b_j]
  (``MeanContextScore``), a softmax over the humans, the weighted sum of the
  beliefs.
* Value head (MLP): [robot features of the newest frame, pooled belief] -> value.

``newest_frame`` says where the newest frame of a state goes (in the lookahead,
the candidate's frame: the robot's next state beside the predicted crowd):

* ``"track"`` (default): it is the last step of every human's track, as above.
* ``"beside"``: the tracks hold only the k-1 frames before it, all observed,
  and each human's belief is joined to that human's pair features of the
  newest frame by an MLP (``combine_dims``) before the attention. A static
  lookahead then never feeds the recurrent memory a frame in which the humans
  stood still, which no observed track shows; the memory says how each human
  moved, the newest frame where the robot would be beside them.

``track_axes`` says in which axes a track's frames show the humans:

* ``"frame"`` (default): each frame in its own robot-centric axes, as the
  state transform gives them (and P-RL reads them). Those axes turn with the
  direction to the goal from frame to frame, so a human's apparent motion
  along its track mixes its own step with the robot's turn
  (``evaluate --motion-error``'s feature difference).
* ``"last"`` (``"beside"`` only): every track frame's human part (position,
  orientation, distance) re-expressed in the axes of the track's last frame,
  so that a human's step is the difference of two of its rows. The turn
  between two frames follows from their features alone: the robot's previous
  position relative to the goal is (-dg, 0) in the previous frame's axes and
  (-dg - vx' dt, -vy' dt) in the next one's (``time_step`` = dt, the env's
  step). Identical consecutive frames (an episode's start, ``--no-memory``)
  do not turn. With ``"beside"`` the track's last frame is observed, so the
  candidates still share one encoding of it.

Row i of every frame must be the same human: the simulator's stable index,
which is what a tracker's IDs give a real robot (the env's ``shuffle_humans``
breaks this on purpose, to measure what identity is worth). Shared weights
and set pooling make the value invariant to one permutation of the humans
applied to every frame alike, and let a network trained with 5 humans run
with any number.

``motion_loss`` > 0 (ours; docs/design.md, "Teaching the belief motion") adds a
motion head: an MLP from each human's pooled-over vector (the belief, after
``combine`` with "beside") to that human's velocity over the coming step, in
the newest frame's robot-centric axes. The trainer fits it to the velocity
the next observed frame shows (``train/motion.py``), weighted by
``motion_loss`` beside the TD error: the value head then reads vectors that
are made to carry each human's motion, which a static lookahead needs and
cannot supply. The head adds nothing to the value; with ``motion_loss = 0``
(default) it does not exist. With ``rl.predictor = "motion"`` the lookahead
also moves each human by the head's velocity (``policies/agent.py``).

``value_candidates`` runs the track encoder over the k-1 frames all
candidates share once per env, then one recurrent step per candidate frame
from that state ("beside": no step per candidate; each env's beliefs serve
all its candidates). ``last_weights`` holds the attention over humans of the latest
pass: (B, H) from ``forward``, (N, A, H) from ``value_candidates``.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from prl_rs.policies.common import MeanContextScore, ValueNetwork, mlp
from prl_rs.policies.state import PAIR_FEATURES, ROBOT_FEATURES

CELLS = {"gru": nn.GRU, "lstm": nn.LSTM}
NEWEST_FRAME = ("track", "beside")
TRACK_AXES = ("frame", "last")


def _map_state(state, fn):
    """Apply fn to a recurrent state: h (GRU) or (h, c) (LSTM)."""
    return tuple(fn(s) for s in state) if isinstance(state, tuple) else fn(state)


class BeliefRL(ValueNetwork):
    def __init__(
        self,
        history: int = 4,
        embed_dims: Sequence[int] = (150, 100),
        cell: str = "gru",
        hidden: int = 64,
        attention_dims: Sequence[int] = (100, 100, 1),
        decision_dims: Sequence[int] = (150, 100, 100, 1),
        newest_frame: str = "track",
        combine_dims: Sequence[int] = (150, 100),
        motion_loss: float = 0.0,
        motion_dims: Sequence[int] = (100, 2),
        track_axes: str = "frame",
        time_step: float | None = None,
    ):
        super().__init__()
        if history < 1:
            raise ValueError(f"belief.history must be >= 1, got {history}")
        if newest_frame not in NEWEST_FRAME:
            raise ValueError(f"belief.newest_frame must be one of {NEWEST_FRAME}, "
                             f"got {newest_frame!r}")
        if newest_frame == "beside" and history < 2:
            raise ValueError("belief.history must be >= 2 with belief.newest_frame = 'beside' "
                             f"(the tracks are the frames before the newest), got {history}")
        if newest_frame == "beside" and not combine_dims:
            raise ValueError("belief.combine_dims needs at least one layer")
        if hidden < 1:
            raise ValueError(f"belief.hidden must be >= 1, got {hidden}")
        if cell not in CELLS:
            raise ValueError(f"belief.cell must be one of {tuple(CELLS)}, got {cell!r}")
        if not attention_dims or attention_dims[-1] != 1:
            raise ValueError("belief.attention_dims must end with 1 (the score)")
        if not decision_dims or decision_dims[-1] != 1:
            raise ValueError("belief.decision_dims must end with 1 (the value)")
        if not motion_loss >= 0.0:  # also refuses NaN
            raise ValueError(f"belief.motion_loss must be >= 0, got {motion_loss}")
        if motion_loss > 0 and (not motion_dims or motion_dims[-1] != 2):
            raise ValueError("belief.motion_dims must end with 2 (a velocity)")
        if track_axes not in TRACK_AXES:
            raise ValueError(f"belief.track_axes must be one of {TRACK_AXES}, got {track_axes!r}")
        if track_axes == "last" and newest_frame != "beside":
            # With "track" the last frame is the candidate's: every candidate's own axes.
            raise ValueError("belief.track_axes = 'last' needs belief.newest_frame = 'beside'")
        if track_axes == "last" and not (time_step is not None and time_step > 0):
            raise ValueError("belief.track_axes = 'last' needs the env's time_step > 0 "
                             f"(from the env config), got {time_step!r}")
        self.history = int(history)
        self.align = track_axes == "last"
        self.time_step = float(time_step) if self.align else None
        self.motion_loss = float(motion_loss)
        self.beside = newest_frame == "beside"
        self.embed = mlp(PAIR_FEATURES, embed_dims, last_relu=True)
        self.rnn = CELLS[cell](int(embed_dims[-1]), int(hidden), batch_first=True)
        width = int(hidden)  # of what the attention pools per human
        # Created only "beside", so that a "track" network's parameters are as before.
        self.combine = None
        if self.beside:
            self.combine = mlp(width + PAIR_FEATURES, combine_dims, last_relu=True)
            width = int(combine_dims[-1])
        self.attention = MeanContextScore(width, attention_dims)
        self.decision = mlp(ROBOT_FEATURES + width, decision_dims)
        # Created only with motion_loss > 0: other networks' parameters stay as before.
        self.motion = mlp(width, motion_dims) if self.motion_loss > 0 else None
        self.last_weights: torch.Tensor | None = None

    def _tracks(self, frames: torch.Tensor) -> torch.Tensor:
        """Frames (M, j, H, 13) -> per-human embedded tracks (M * H, j, E)."""
        m, j, h = frames.shape[:3]
        if self.align:
            frames = in_last_axes(frames, self.time_step)
        return self.embed(frames).transpose(1, 2).reshape(m * h, j, -1)

    def _per_human(self, newest: torch.Tensor, beliefs: torch.Tensor) -> torch.Tensor:
        """What the attention pools per human (..., H, width): the beliefs (..., H, hidden),
        joined to the newest frame's pair features (..., H, 13) with "beside"."""
        if self.combine is not None:
            return self.combine(torch.cat([beliefs, newest], dim=-1))
        return beliefs

    def _decide(self, newest: torch.Tensor, per_human: torch.Tensor) -> torch.Tensor:
        """Attention over humans of ``_per_human``'s vectors and the value head."""
        robot = newest[..., 0, :ROBOT_FEATURES]
        weights = torch.softmax(self.attention(per_human), dim=-1)
        self.last_weights = weights.detach()
        pooled = (weights[..., None] * per_human).sum(dim=-2)
        return self.decision(torch.cat([robot, pooled], dim=-1)).squeeze(-1)

    def _check(self, features: torch.Tensor) -> None:
        if features.dim() != 4 or features.shape[1] != self.history:
            raise ValueError(
                f"Belief-RL needs features (batch, {self.history}, humans, 13), "
                f"got {tuple(features.shape)}"
            )

    def _states(self, features: torch.Tensor) -> torch.Tensor:
        """Per-human vectors (B, H, width) of states (B, k, H, 13)."""
        b, _, h = features.shape[:3]
        out, _ = self.rnn(self._tracks(features[:, :-1] if self.beside else features))
        return self._per_human(features[:, -1], out[:, -1].reshape(b, h, -1))

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        self._check(features)
        return self._decide(features[:, -1], self._states(features))

    def value_and_motion(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Values (B,) and the motion head's velocities (B, H, 2) of states (B, k, H, 13)."""
        per_human = self._motion_states(features)
        return self._decide(features[:, -1], per_human), self.motion(per_human)

    def motions(self, features: torch.Tensor) -> torch.Tensor:
        """The motion head's velocities (B, H, 2) of states (B, k, H, 13), in the newest
        frame's robot-centric axes (what ``rl.predictor = "motion"`` steps the humans by)."""
        return self.motion(self._motion_states(features))

    def _motion_states(self, features: torch.Tensor) -> torch.Tensor:
        if self.motion is None:
            raise ValueError("this Belief-RL network has no motion head (belief.motion_loss = 0)")
        self._check(features)
        return self._states(features)

    def value_candidates(self, history_feats: torch.Tensor, cand: torch.Tensor) -> torch.Tensor:
        n, a, h = cand.shape[:3]
        k = self.history
        if history_feats.shape[1] != k - 1 or history_feats.shape[2] != h:
            raise ValueError(
                f"Belief-RL needs {k - 1} history frames of the candidates' {h} humans, "
                f"got {tuple(history_feats.shape)}"
            )
        if self.beside:  # one belief per env and human, the same for every candidate
            out, _ = self.rnn(self._tracks(history_feats))
            beliefs = out[:, -1].reshape(n, 1, h, -1).expand(n, a, h, out.shape[-1])
            return self._decide(cand, self._per_human(cand, beliefs))
        # One step per (candidate, human), batched; each candidate's humans stay together.
        steps = self.embed(cand).reshape(n * a * h, 1, -1)
        if k > 1:
            _, state = self.rnn(self._tracks(history_feats))  # (1, N * H, hidden) per tensor
            # The shared state of env e, human i, repeated for each of the A candidates.
            state = _map_state(state, lambda s: s.reshape(1, n, 1, h, -1)
                               .expand(1, n, a, h, s.shape[-1]).reshape(1, n * a * h, -1))
            out, _ = self.rnn(steps, state)
        else:
            out, _ = self.rnn(steps)
        beliefs = out[:, -1].reshape(n, a, h, -1)
        return self._decide(cand, self._per_human(cand, beliefs))


def _turns(frames: torch.Tensor, time_step: float) -> torch.Tensor:
    """Angle (M, j - 1) by which the robot-centric axes turn from frame j - 1 to frame j:
    a vector's coordinates in frame j are those in frame j - 1 rotated by it."""
    dg = frames[:, 1:, 0, 0]  # the robot's distance to its goal (feature 0)
    vx, vy = frames[:, 1:, 0, 4], frames[:, 1:, 0, 5]  # its velocity, frame j's axes
    # The robot's previous position relative to the goal: (-dg_{j-1}, 0) in frame j-1's
    # axes, (-dg_j - vx dt, -vy dt) in frame j's; the angle between them is the turn.
    turn = torch.atan2(vy * time_step, dg + vx * time_step)
    same = (frames[:, 1:] == frames[:, :-1]).flatten(2).all(dim=2)  # a repeated frame
    return torch.where(same, torch.zeros_like(turn), turn)


def in_last_axes(frames: torch.Tensor, time_step: float) -> torch.Tensor:
    """Pair features (M, j, H, 13) with every frame's human part (position, orientation,
    distance) in the robot-centric axes of the last frame; robot parts unchanged."""
    j = frames.shape[1]
    if j == 1:
        return frames
    turns = _turns(frames, time_step)
    # Frame i's coordinates reach the last frame's by the turns after it.
    to_last = torch.flip(torch.cumsum(torch.flip(turns, [1]), 1), [1])[..., None]
    cos_a, sin_a = torch.cos(to_last), torch.sin(to_last)  # (M, j - 1, 1), over humans

    def rotate(x, y):
        return x * cos_a - y * sin_a, x * sin_a + y * cos_a

    rest = frames[:, :-1]  # the last frame is in its own axes already: kept bit for bit
    dg = rest[..., 0]  # (M, j - 1, H): the same for every human of a frame
    # Relative to the goal (fixed in the world), turned, then relative to the last robot.
    gx, gy = rotate(rest[..., 6] - dg, rest[..., 7])
    px, py = gx + frames[:, -1:, :, 0], gy
    ox, oy = rotate(rest[..., 8], rest[..., 9])
    dist = torch.sqrt(px * px + py * py)
    human = torch.stack([px, py, ox, oy, rest[..., 10], dist, rest[..., 12]], dim=-1)
    moved = torch.cat([rest[..., :ROBOT_FEATURES], human], dim=-1)
    return torch.cat([moved, frames[:, -1:]], dim=1)

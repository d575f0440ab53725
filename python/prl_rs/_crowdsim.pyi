"""Type stubs of the Rust extension ``prl_rs._crowdsim`` (crates/crowdsim-py).

The extension only converts types and errors; the simulation lives in the
``crowdsim`` crate. Arrays are returned as fresh numpy arrays that own their
memory (one copy of the Rust buffer per call; lookahead and episode-record
arrays are moved, not copied). Rust runs with the GIL released. A Rust panic
surfaces as ``RuntimeError`` ("internal error ... please report"), never as
``PanicException``.

Layouts (docs/interfaces.md): robot rows ``[px, py, vx, vy, theta, gx, gy,
radius, v_pref]``; human rows ``[px, py, theta, radius]`` (partial) or
``[px, py, vx, vy, radius]`` (full); events ``0 running, 1 success,
2 collision, 3 timeout``.
"""

from collections.abc import Sequence
from typing import Literal

import numpy as np
import numpy.typing as npt

__version__: str

F64 = npt.NDArray[np.float64]
Bool = npt.NDArray[np.bool_]
U8 = npt.NDArray[np.uint8]
I64 = npt.NDArray[np.int64]
U64 = npt.NDArray[np.uint64]
Predictor = Literal["constant_velocity", "static", "oracle"]
# PyRVOSimulator's (x, y): any length-2 sequence of numbers (tuple, list, array).
Point = tuple[float, float] | Sequence[float] | npt.NDArray[np.floating]

def default_config() -> str:
    """Every EnvConfig field with its default, as JSON."""

def _debug_panic() -> None:
    """Test hook: panics inside Rust; must raise RuntimeError (never PanicException)."""

def normalize_config(config_json: str) -> str:
    """Parse and validate a config (JSON object, missing keys = defaults); return the full config
    as JSON. Raises ValueError (TypeError for a wrong JSON type) naming the field."""

class BatchEnv:
    """N independent crowd-navigation episodes stepped in parallel (crowdsim::batch::BatchEnv).

    ``config``: a dict of EnvConfig fields or its JSON text. ``num_threads`` 0 = all cores.
    Results are bit-identical for any ``num_threads``. Call ``reset`` before stepping.
    """

    def __init__(
        self, config: dict | str | None = None, num_envs: int = 1, num_threads: int = 0
    ) -> None: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def num_humans(self) -> int: ...
    @property
    def human_dim(self) -> int:
        """Columns per human: 4 (partial observability) or 5 (full)."""
    @property
    def num_actions(self) -> int:
        """Size of the discrete action set (81)."""
    @property
    def num_threads(self) -> int:
        """Threads of this batch's pool (1 = steps run serially on the caller's thread)."""
    @property
    def time_step(self) -> float: ...
    @property
    def config_json(self) -> str:
        """The full validated config as JSON."""
    def discrete_actions(self) -> F64:
        """(num_actions, 2): the discrete action set as continuous commands
        ([vx, vy] holonomic, [v, rotation] unicycle), CrowdNav's order."""
    def reset(self, seeds: Sequence[int] | U64 | I64) -> None:
        """Reset every env; ``seeds`` has length num_envs (non-negative ints)."""
    def reset_envs(self, indices: Sequence[int] | I64, seeds: Sequence[int] | U64 | I64) -> None:
        """Reset a subset of envs (equal-length ``indices`` and ``seeds``)."""
    def set_autoreset(self, seed_start: int, seed_stride: int) -> None:
        """Enable same-step autoreset: an env that ends is reset in that step with the next seed
        of its stream; its terminal observation goes to ``final_robot_obs``/``final_human_obs``."""
    def disable_autoreset(self) -> None:
        """Envs that end are frozen until reset (``active`` false)."""
    def step_discrete(self, actions: npt.NDArray[np.integer]) -> None:
        """Step every env; ``actions`` is an integer array (N,) of indices in 0..num_actions."""
    def step_continuous(self, actions: npt.NDArray[np.floating]) -> None:
        """Step every env; ``actions`` is a finite float array (N, 2)."""
    def robot_obs(self) -> F64:
        """(N, 9)."""
    def human_obs(self) -> F64:
        """(N, H, D)."""
    def reward(self) -> F64:
        """(N,) this step's reward."""
    def event(self) -> U8:
        """(N,) this step's event code."""
    def terminated(self) -> Bool:
        """(N,) success or collision this step."""
    def truncated(self) -> Bool:
        """(N,) timeout this step."""
    def active(self) -> Bool:
        """(N,) false for an env that ended and is frozen (no autoreset)."""
    def dmin(self) -> F64:
        """(N,) minimum robot-human separation over this step (inf without humans)."""
    def time(self) -> F64:
        """(N,) elapsed simulated time of each env's current episode."""
    def seeds(self) -> U64:
        """(N,) seed of each env's current episode."""
    def final_robot_obs(self) -> F64:
        """(N, 9) terminal robot observation of envs that ended this step (autoreset)."""
    def final_human_obs(self) -> F64:
        """(N, H, D) terminal human observation of envs that ended this step (autoreset)."""
    def step_outputs(self) -> tuple[F64, F64, F64, Bool, Bool, U8, F64]:
        """All per-step buffers at once: (robot_obs, human_obs, reward, terminated, truncated,
        event, dmin); one call instead of seven."""
    def take_finished(self) -> dict[str, npt.NDArray]:
        """Records of the episodes finished since the last call, as columns of equal length:
        env_index, seed, event, time, path_length, min_separation, discomfort_steps, steps,
        discounted_return. Only the newest ``record_capacity`` are kept between calls."""
    def set_record_capacity(self, capacity: int | None) -> None:
        """Keep at most ``capacity`` records (the newest; None = all, for a caller that drains
        them). Default max(4096, num_envs): an undrained batch keeps flat memory."""
    @property
    def record_capacity(self) -> int | None: ...
    @property
    def records_dropped(self) -> int:
        """Records dropped because the buffer was full, since construction."""
    def lookahead(
        self, predictor: Predictor | None = None, candidates: F64 | None = None,
        predicted: F64 | None = None,
    ) -> dict[str, npt.NDArray]:
        """One-step lookahead of every candidate action in every env without changing state.

        ``predictor``: a built-in prediction of the humans' next positions (default
        ``constant_velocity``). ``predicted``: (N, H, 2) finite next positions from the
        caller instead (row j of env k = the human in row j of env k's current observation;
        ``predictor`` must then be left out); the predicted rows' velocity is
        (predicted - position) / time_step.
        ``candidates``: (A, 2) continuous commands, or None for the discrete set (A = num_actions).
        Returns ``next_robot`` (N, A, 9), ``reward`` (N, A), ``done`` (N, A) bool and
        ``humans`` (N, H, D), the predicted next human observation. ``oracle`` runs the true
        ORCA step (reference only: it uses what the robot cannot observe)."""
    def orca_actions(
        self, safety_space: float = 0.15, source: Literal["oracle", "finite_difference"] = "finite_difference"
    ) -> F64:
        """(N, 2) the ORCA demonstrator's continuous command for each env's robot."""
    def oracle_set_human_hidden(
        self, index: int, human: int, velocity: tuple[float, float], goal: tuple[float, float],
        v_pref: float
    ) -> None:
        """Tests only: change a human's hidden velocity, goal and preferred speed (position,
        orientation and radius kept) and rewrite the env's observation."""

class PyRVOSimulator:
    """Drop-in for Python-RVO2's ``rvo2.PyRVOSimulator`` (see ``prl_rs.rvo2``).

    Parameter names are Python-RVO2's, inconsistencies included. ``int``
    parameters (RVO2's ``size_t``) also take integral floats such as ``10.0``.
    """

    def __init__(
        self,
        timeStep: float,
        neighborDist: float,
        maxNeighbors: int,
        timeHorizon: float,
        timeHorizonObst: float,
        radius: float,
        maxSpeed: float,
        velocity: Point | None = None,
    ) -> None: ...
    def addAgent(
        self,
        pos: Point,
        neighborDist: float | None = None,
        maxNeighbors: int | None = None,
        timeHorizon: float | None = None,
        timeHorizonObst: float | None = None,
        radius: float | None = None,
        maxSpeed: float | None = None,
        velocity: Point | None = None,
    ) -> int: ...
    def addObstacle(self, vertices: Sequence[Point]) -> int: ...
    def processObstacles(self) -> None: ...
    def doStep(self) -> None: ...
    def getGlobalTime(self) -> float: ...
    def getTimeStep(self) -> float: ...
    def setTimeStep(self, time_step: float) -> None: ...
    def getNumAgents(self) -> int: ...
    def getNumObstacleVertices(self) -> int: ...
    def setAgentDefaults(
        self,
        neighbor_dist: float,
        max_neighbors: int,
        time_horizon: float,
        time_horizon_obst: float,
        radius: float,
        max_speed: float,
        velocity: Point | None = None,
    ) -> None: ...
    def getAgentPosition(self, agent_no: int) -> tuple[float, float]: ...
    def getAgentVelocity(self, agent_no: int) -> tuple[float, float]: ...
    def getAgentPrefVelocity(self, agent_no: int) -> tuple[float, float]: ...
    def getAgentRadius(self, agent_no: int) -> float: ...
    def getAgentMaxSpeed(self, agent_no: int) -> float: ...
    def getAgentNeighborDist(self, agent_no: int) -> float: ...
    def getAgentMaxNeighbors(self, agent_no: int) -> int: ...
    def getAgentTimeHorizon(self, agent_no: int) -> float: ...
    def getAgentTimeHorizonObst(self, agent_no: int) -> float: ...
    def setAgentPosition(self, agent_no: int, position: Point) -> None: ...
    def setAgentVelocity(self, agent_no: int, velocity: Point) -> None: ...
    def setAgentPrefVelocity(self, agent_no: int, velocity: Point) -> None: ...
    def setAgentRadius(self, agent_no: int, radius: float) -> None: ...
    def setAgentMaxSpeed(self, agent_no: int, max_speed: float) -> None: ...
    def setAgentNeighborDist(self, agent_no: int, neighbor_dist: float) -> None: ...
    def setAgentMaxNeighbors(self, agent_no: int, max_neighbors: int) -> None: ...
    def setAgentTimeHorizon(self, agent_no: int, time_horizon: float) -> None: ...
    def setAgentTimeHorizonObst(self, agent_no: int, timeHorizonObst: float) -> None: ...
    def getAgentNumAgentNeighbors(self, agent_no: int) -> int: ...
    def getAgentAgentNeighbor(self, agent_no: int, neighbor_no: int) -> int: ...
    def getAgentNumObstacleNeighbors(self, agent_no: int) -> int: ...
    def getAgentObstacleNeighbor(self, agent_no: int, obstacle_no: int) -> int: ...
    def getAgentNumORCALines(self, agent_no: int) -> int: ...
    def getAgentORCALine(self, agent_no: int, line_no: int) -> tuple[float, float, float, float]:
        """(point_x, point_y, direction_x, direction_y), as Python-RVO2 returns it."""
    def getObstacleVertex(self, vertex_no: int) -> tuple[float, float]: ...
    def getNextObstacleVertexNo(self, vertex_no: int) -> int: ...
    def getPrevObstacleVertexNo(self, vertex_no: int) -> int: ...
    def queryVisibility(self, point1: Point, point2: Point, radius: float = 0.0) -> bool: ...

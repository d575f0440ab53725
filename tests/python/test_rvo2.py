"""prl_rs.rvo2: the Python-RVO2 drop-in.

The replay follows /work/shared/reference/README.md: every recorded case is
built through the Python API, stepped once from the recorded state, and
compared with RVO2's own output. RVO2 computes in float32, so the criterion is
at least 99.5% of velocities and positions within 1e-3 (the Rust test's).
"""

import inspect
import json
import math
import threading
import time

import numpy as np
import pytest

from prl_rs import rvo2

TOL = 1e-3
DATA = "crates/crowdsim/tests/data/orca_rvo2_public.json"


def _build(case):
    s = case["sim"]
    sim = rvo2.PyRVOSimulator(
        s["time_step"],
        s["neighbor_dist"],
        s["max_neighbors"],
        s["time_horizon"],
        s["time_horizon_obst"],
        s["radius"],
        s["max_speed"],
    )
    for a in case["agents"]:
        i = sim.addAgent(
            tuple(a["position"]),
            a["neighbor_dist"],
            a["max_neighbors"],
            a["time_horizon"],
            a["time_horizon_obst"],
            a["radius"],
            a["max_speed"],
            tuple(a["velocity"]),
        )
        sim.setAgentPrefVelocity(i, tuple(a["pref_velocity"]))
    for poly in case["obstacles"]:
        sim.addObstacle([tuple(v) for v in poly])
    sim.processObstacles()
    return sim


def _close(a, b):
    return math.dist(a, b) <= TOL


class Tally:
    def __init__(self):
        self.total = self.matched = 0

    def add(self, ok):
        self.total += 1
        self.matched += bool(ok)

    @property
    def rate(self):
        return self.matched / max(self.total, 1)

    def __str__(self):
        return f"{self.matched}/{self.total} ({100 * self.rate:.3f}%)"


def _replay_onestep(case, vel, pos, line_count, line_value):
    sim = _build(case)
    sim.doStep()
    e = case["expected"]
    for i in range(sim.getNumAgents()):
        vel.add(_close(sim.getAgentVelocity(i), e["velocity"][i]))
        pos.add(_close(sim.getAgentPosition(i), e["position"][i]))
        want = e["orca_lines"][i]
        n = sim.getAgentNumORCALines(i)
        line_count.add(n == len(want))
        for k, w in enumerate(want[:n]):
            px, py, dx, dy = sim.getAgentORCALine(i, k)
            line_value.add(_close((px, py), w[:2]) and _close((dx, dy), w[2:]))


def _replay_trajectory(case, vel, pos):
    assert case["pref_rule"] == "goal_unit"
    sim = _build(case)
    n = sim.getNumAgents()
    state = [(sim.getAgentPosition(i), sim.getAgentVelocity(i)) for i in range(n)]
    for step in case["expected"]["steps"]:
        for i, (p, v) in enumerate(state):
            sim.setAgentPosition(i, p)
            sim.setAgentVelocity(i, v)
            gx, gy = case["goals"][i]
            dx, dy = gx - p[0], gy - p[1]
            dist = math.hypot(dx, dy)
            speed = sim.getAgentMaxSpeed(i)
            scale = speed / dist if dist > 1.0 else speed
            sim.setAgentPrefVelocity(i, (scale * dx, scale * dy))
        sim.doStep()
        for i in range(n):
            vel.add(_close(sim.getAgentVelocity(i), step["velocity"][i]))
            pos.add(_close(sim.getAgentPosition(i), step["position"][i]))
        state = [(tuple(step["position"][i]), tuple(step["velocity"][i])) for i in range(n)]


def test_replay_matches_rvo2_recordings(repo_root):
    data = json.loads((repo_root / DATA).read_text())
    vel, pos, line_count, line_value = Tally(), Tally(), Tally(), Tally()
    kinds = set()
    for case in data["cases"]:
        kinds.add(case["kind"])
        if case["kind"] == "onestep":
            _replay_onestep(case, vel, pos, line_count, line_value)
        elif case["kind"] == "trajectory":
            _replay_trajectory(case, vel, pos)
        else:
            pytest.fail(f"unknown case kind {case['kind']}")
    print(f"\nRVO2 replay via prl_rs.rvo2: velocities {vel}, positions {pos} within {TOL}")
    print(f"ORCA lines (onestep): counts {line_count}, values {line_value}")
    assert kinds == {"onestep", "trajectory"}
    assert vel.total > 1000 and pos.total > 1000
    assert vel.rate >= 0.995
    assert pos.rate >= 0.995
    assert line_count.rate >= 0.995
    assert line_value.rate >= 0.995


def _sim():
    return rvo2.PyRVOSimulator(0.25, 10.0, 10, 5.0, 5.0, 0.3, 1.0)


def test_api_returns_python_types_like_rvo2():
    sim = _sim()
    a = sim.addAgent((0.0, 0.0))
    b = sim.addAgent((2.0, 0.0), 5.0, 3, 2.0, 1.0, 0.4, 1.5, (0.1, -0.1))
    assert (a, b) == (0, 1)
    assert sim.getNumAgents() == 2
    assert sim.getAgentPosition(b) == (2.0, 0.0)
    assert sim.getAgentVelocity(b) == (0.1, -0.1)
    assert sim.getAgentNeighborDist(b) == 5.0
    assert sim.getAgentMaxNeighbors(b) == 3
    assert sim.getAgentTimeHorizon(b) == 2.0
    assert sim.getAgentTimeHorizonObst(b) == 1.0
    assert sim.getAgentRadius(b) == 0.4
    assert sim.getAgentMaxSpeed(b) == 1.5
    assert sim.getAgentRadius(a) == 0.3  # constructor defaults
    sim.setAgentPrefVelocity(a, (1.0, 0.0))
    sim.setAgentPrefVelocity(b, [-1.0, 0.0])  # lists work too
    assert sim.getAgentPrefVelocity(b) == (-1.0, 0.0)
    sim.doStep()
    assert sim.getGlobalTime() == pytest.approx(0.25)
    assert isinstance(sim.getAgentPosition(a), tuple)
    assert sim.getAgentNumAgentNeighbors(a) == 1
    assert sim.getAgentAgentNeighbor(a, 0) == b
    n = sim.getAgentNumORCALines(a)
    assert n == 1
    line = sim.getAgentORCALine(a, 0)
    assert isinstance(line, tuple) and len(line) == 4
    assert all(isinstance(x, float) for x in line)
    assert math.hypot(line[2], line[3]) == pytest.approx(1.0)


def test_setters_round_trip():
    sim = _sim()
    i = sim.addAgent((0.0, 0.0))
    sim.setAgentPosition(i, (1.0, 2.0))
    sim.setAgentVelocity(i, (0.5, 0.0))
    sim.setAgentRadius(i, 0.5)
    sim.setAgentMaxSpeed(i, 2.0)
    sim.setAgentNeighborDist(i, 3.0)
    sim.setAgentMaxNeighbors(i, 4)
    sim.setAgentTimeHorizon(i, 6.0)
    sim.setAgentTimeHorizonObst(i, 7.0)
    assert sim.getAgentPosition(i) == (1.0, 2.0)
    assert sim.getAgentVelocity(i) == (0.5, 0.0)
    assert (sim.getAgentRadius(i), sim.getAgentMaxSpeed(i)) == (0.5, 2.0)
    assert (sim.getAgentNeighborDist(i), sim.getAgentMaxNeighbors(i)) == (3.0, 4)
    assert (sim.getAgentTimeHorizon(i), sim.getAgentTimeHorizonObst(i)) == (6.0, 7.0)
    sim.setTimeStep(0.1)
    assert sim.getTimeStep() == 0.1
    sim.setAgentDefaults(2.0, 2, 1.0, 1.0, 0.2, 0.5)
    j = sim.addAgent((5.0, 5.0))
    assert (sim.getAgentRadius(j), sim.getAgentMaxSpeed(j), sim.getAgentMaxNeighbors(j)) == (
        0.2,
        0.5,
        2,
    )


def test_obstacles_and_visibility():
    sim = _sim()
    first = sim.addObstacle([(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)])
    assert first == 0
    sim.processObstacles()
    assert sim.getNumObstacleVertices() == 4
    assert sim.getObstacleVertex(1) == (1.0, -1.0)
    assert sim.getNextObstacleVertexNo(0) == 1
    assert sim.getPrevObstacleVertexNo(0) == 3
    assert sim.queryVisibility((-3.0, 0.0), (3.0, 0.0)) is False
    assert sim.queryVisibility((-3.0, 2.0), (3.0, 2.0)) is True
    assert sim.queryVisibility((-3.0, 2.0), (3.0, 2.0), 1.5) is False
    i = sim.addAgent((-2.0, 0.0))
    sim.setAgentPrefVelocity(i, (1.0, 0.0))
    sim.doStep()
    assert sim.getAgentNumObstacleNeighbors(i) >= 1
    assert 0 <= sim.getAgentObstacleNeighbor(i, 0) < 4


def test_bad_ids_raise_index_error():
    sim = _sim()
    sim.addAgent((0.0, 0.0))
    for call in (
        lambda: sim.getAgentPosition(1),
        lambda: sim.getAgentPosition(-1),
        lambda: sim.setAgentPrefVelocity(7, (0.0, 0.0)),
        lambda: sim.getAgentORCALine(0, 0),
        lambda: sim.getAgentAgentNeighbor(0, 3),
        lambda: sim.getObstacleVertex(0),
        lambda: sim.getNextObstacleVertexNo(2),
    ):
        with pytest.raises(IndexError):
            call()


def test_bad_values_name_the_argument():
    with pytest.raises(ValueError, match="timeStep"):
        rvo2.PyRVOSimulator(0.0, 10.0, 10, 5.0, 5.0, 0.3, 1.0)
    with pytest.raises(ValueError, match="maxNeighbors"):
        rvo2.PyRVOSimulator(0.25, 10.0, -1, 5.0, 5.0, 0.3, 1.0)
    sim = _sim()
    with pytest.raises(ValueError, match="pass all parameters"):
        sim.addAgent((0.0, 0.0), 10.0)
    with pytest.raises(TypeError, match="pos"):
        sim.addAgent((0.0,))
    with pytest.raises(TypeError, match="pos"):
        sim.addAgent("ab")
    with pytest.raises(ValueError, match=r"invalid pos\b"):
        sim.addAgent((math.nan, 0.0))
    i = sim.addAgent((0.0, 0.0))
    with pytest.raises(ValueError, match="radius"):
        sim.setAgentRadius(i, -1.0)
    with pytest.raises(ValueError, match=r"invalid time_horizon\b"):
        sim.setAgentTimeHorizon(i, 0.0)
    with pytest.raises(ValueError, match="invalid velocity"):
        sim.setAgentPrefVelocity(i, (math.inf, 0.0))
    with pytest.raises(ValueError, match="obstacle"):
        sim.addObstacle([(0.0, 0.0)])
    with pytest.raises(TypeError, match=r"vertices\[1\]"):
        sim.addObstacle([(0.0, 0.0), "x"])


def test_do_step_releases_the_gil():
    """While one thread is inside a long doStep, another thread keeps running Python.

    With the GIL held no bytecode could run in the main thread during the call, so
    the count of main-thread timestamps strictly inside it would be zero."""
    sim = rvo2.PyRVOSimulator(0.25, 5.0, 10, 5.0, 5.0, 0.3, 1.0)
    for i in range(20000):  # about 40 ms per doStep on the 2-core machine
        sim.addAgent((float(i % 141), float(i // 141)))
        sim.setAgentPrefVelocity(i, (1.0 if i % 2 else -1.0, 0.0))
    spans = []

    def work():
        for _ in range(3):
            start = time.perf_counter()
            sim.doStep()
            spans.append((start, time.perf_counter()))

    stamps = []
    worker = threading.Thread(target=work)
    worker.start()
    while worker.is_alive():
        stamps.append(time.perf_counter())
    worker.join()
    t = np.array(stamps)
    inside = sum(int(((t > a + 0.002) & (t < b - 0.002)).sum()) for a, b in spans)
    assert inside > 0, "no Python ran in the main thread while doStep ran"


# Python-RVO2's rvo2.pyx, the contract: every method's parameters, names
# exactly as there (they mix camelCase and snake_case; a drop-in keeps both).
# fmt: off
RVO2_PARAMETERS = {
    "__init__": (
        "timeStep", "neighborDist", "maxNeighbors", "timeHorizon",
        "timeHorizonObst", "radius", "maxSpeed", "velocity",
    ),
    "addAgent": (
        "pos", "neighborDist", "maxNeighbors", "timeHorizon",
        "timeHorizonObst", "radius", "maxSpeed", "velocity",
    ),
    "addObstacle": ("vertices",),
    "processObstacles": (),
    "doStep": (),
    "queryVisibility": ("point1", "point2", "radius"),
    "setAgentDefaults": (
        "neighbor_dist", "max_neighbors", "time_horizon", "time_horizon_obst",
        "radius", "max_speed", "velocity",
    ),
    "getGlobalTime": (),
    "getTimeStep": (),
    "getNumAgents": (),
    "getNumObstacleVertices": (),
    "getAgentAgentNeighbor": ("agent_no", "neighbor_no"),
    "getAgentMaxNeighbors": ("agent_no",),
    "getAgentMaxSpeed": ("agent_no",),
    "getAgentNeighborDist": ("agent_no",),
    "getAgentNumAgentNeighbors": ("agent_no",),
    "getAgentNumObstacleNeighbors": ("agent_no",),
    "getAgentNumORCALines": ("agent_no",),
    "getAgentObstacleNeighbor": ("agent_no", "obstacle_no"),
    "getAgentORCALine": ("agent_no", "line_no"),
    "getAgentPosition": ("agent_no",),
    "getAgentPrefVelocity": ("agent_no",),
    "getAgentRadius": ("agent_no",),
    "getAgentTimeHorizon": ("agent_no",),
    "getAgentTimeHorizonObst": ("agent_no",),
    "getAgentVelocity": ("agent_no",),
    "getObstacleVertex": ("vertex_no",),
    "getNextObstacleVertexNo": ("vertex_no",),
    "getPrevObstacleVertexNo": ("vertex_no",),
    "setAgentMaxNeighbors": ("agent_no", "max_neighbors"),
    "setAgentMaxSpeed": ("agent_no", "max_speed"),
    "setAgentNeighborDist": ("agent_no", "neighbor_dist"),
    "setAgentPosition": ("agent_no", "position"),
    "setAgentPrefVelocity": ("agent_no", "velocity"),
    "setAgentRadius": ("agent_no", "radius"),
    "setAgentTimeHorizon": ("agent_no", "time_horizon"),
    "setAgentTimeHorizonObst": ("agent_no", "timeHorizonObst"),
    "setAgentVelocity": ("agent_no", "velocity"),
    "setTimeStep": ("time_step",),
}
# fmt: on


def _parameters(method):
    target = rvo2.PyRVOSimulator if method == "__init__" else getattr(rvo2.PyRVOSimulator, method)
    names = tuple(inspect.signature(target).parameters)
    return names[1:] if names[:1] == ("self",) else names


@pytest.mark.parametrize("method", sorted(RVO2_PARAMETERS))
def test_parameter_names_are_python_rvo2s(method):
    assert _parameters(method) == RVO2_PARAMETERS[method]


def _scene():
    """Two agents heading at each other beside a box, after one step (so every
    agent has agent and obstacle neighbours and ORCA lines)."""
    sim = rvo2.PyRVOSimulator(0.25, 10.0, 10, 5.0, 5.0, 0.3, 1.0)
    sim.addAgent((0.0, 0.0))
    sim.addAgent((2.0, 0.0))
    sim.addObstacle([(-1.0, -2.0), (1.0, -2.0), (1.0, -1.5), (-1.0, -1.5)])
    sim.processObstacles()
    sim.setAgentPrefVelocity(0, (1.0, 0.0))
    sim.setAgentPrefVelocity(1, (-1.0, 0.0))
    sim.doStep()
    return sim


def _agent_params(sim, i):
    return (
        sim.getAgentNeighborDist(i),
        sim.getAgentMaxNeighbors(i),
        sim.getAgentTimeHorizon(i),
        sim.getAgentTimeHorizonObst(i),
        sim.getAgentRadius(i),
        sim.getAgentMaxSpeed(i),
        sim.getAgentVelocity(i),
    )


PARAMS = (4.0, 3, 2.0, 1.5, 0.4, 1.2, (0.5, 0.0))
BOX = [(3.0, 3.0), (4.0, 3.0), (4.0, 4.0)]

# (method, positional args, the same by keyword, what the call must do).
# fmt: off
CALLS = [
    ("addAgent", ((3.0, 3.0), *PARAMS),
     dict(pos=(3.0, 3.0), neighborDist=4.0, maxNeighbors=3, timeHorizon=2.0,
          timeHorizonObst=1.5, radius=0.4, maxSpeed=1.2, velocity=(0.5, 0.0)),
     lambda s, r: r == 2 and _agent_params(s, r) == PARAMS),
    ("addObstacle", (BOX,), dict(vertices=BOX), lambda s, r: r == 4),
    ("queryVisibility", ((0.0, 0.0), (0.0, -3.0), 0.1),
     dict(point1=(0.0, 0.0), point2=(0.0, -3.0), radius=0.1), lambda s, r: r is False),
    ("setAgentDefaults", PARAMS,
     dict(neighbor_dist=4.0, max_neighbors=3, time_horizon=2.0, time_horizon_obst=1.5,
          radius=0.4, max_speed=1.2, velocity=(0.5, 0.0)),
     lambda s, r: _agent_params(s, s.addAgent((9.0, 9.0))) == PARAMS),
    ("getAgentAgentNeighbor", (0, 0), dict(agent_no=0, neighbor_no=0), lambda s, r: r == 1),
    ("getAgentMaxNeighbors", (0,), dict(agent_no=0), lambda s, r: r == 10),
    ("getAgentMaxSpeed", (0,), dict(agent_no=0), lambda s, r: r == 1.0),
    ("getAgentNeighborDist", (0,), dict(agent_no=0), lambda s, r: r == 10.0),
    ("getAgentNumAgentNeighbors", (0,), dict(agent_no=0), lambda s, r: r == 1),
    ("getAgentNumObstacleNeighbors", (0,), dict(agent_no=0), lambda s, r: r >= 1),
    ("getAgentNumORCALines", (0,), dict(agent_no=0), lambda s, r: r >= 2),
    ("getAgentObstacleNeighbor", (0, 0), dict(agent_no=0, obstacle_no=0),
     lambda s, r: 0 <= r < 4),
    ("getAgentORCALine", (0, 1), dict(agent_no=0, line_no=1),
     lambda s, r: len(r) == 4 and math.hypot(r[2], r[3]) == pytest.approx(1.0)),
    ("getAgentPosition", (1,), dict(agent_no=1), lambda s, r: r[0] < 2.0 and r[1] == 0.0),
    ("getAgentPrefVelocity", (1,), dict(agent_no=1), lambda s, r: r == (-1.0, 0.0)),
    ("getAgentRadius", (0,), dict(agent_no=0), lambda s, r: r == 0.3),
    ("getAgentTimeHorizon", (0,), dict(agent_no=0), lambda s, r: r == 5.0),
    ("getAgentTimeHorizonObst", (0,), dict(agent_no=0), lambda s, r: r == 5.0),
    ("getAgentVelocity", (0,), dict(agent_no=0), lambda s, r: r[0] > 0.0),
    ("getObstacleVertex", (1,), dict(vertex_no=1), lambda s, r: r == (1.0, -2.0)),
    ("getNextObstacleVertexNo", (3,), dict(vertex_no=3), lambda s, r: r == 0),
    ("getPrevObstacleVertexNo", (0,), dict(vertex_no=0), lambda s, r: r == 3),
    ("setAgentMaxNeighbors", (0, 4), dict(agent_no=0, max_neighbors=4),
     lambda s, r: s.getAgentMaxNeighbors(0) == 4),
    ("setAgentMaxSpeed", (0, 2.0), dict(agent_no=0, max_speed=2.0),
     lambda s, r: s.getAgentMaxSpeed(0) == 2.0),
    ("setAgentNeighborDist", (0, 3.0), dict(agent_no=0, neighbor_dist=3.0),
     lambda s, r: s.getAgentNeighborDist(0) == 3.0),
    ("setAgentPosition", (0, (5.0, 6.0)), dict(agent_no=0, position=(5.0, 6.0)),
     lambda s, r: s.getAgentPosition(0) == (5.0, 6.0)),
    ("setAgentPrefVelocity", (0, (0.0, 1.0)), dict(agent_no=0, velocity=(0.0, 1.0)),
     lambda s, r: s.getAgentPrefVelocity(0) == (0.0, 1.0)),
    ("setAgentRadius", (0, 0.5), dict(agent_no=0, radius=0.5),
     lambda s, r: s.getAgentRadius(0) == 0.5),
    ("setAgentTimeHorizon", (0, 6.0), dict(agent_no=0, time_horizon=6.0),
     lambda s, r: s.getAgentTimeHorizon(0) == 6.0),
    ("setAgentTimeHorizonObst", (0, 7.0), dict(agent_no=0, timeHorizonObst=7.0),
     lambda s, r: s.getAgentTimeHorizonObst(0) == 7.0),
    ("setAgentVelocity", (0, (0.2, 0.3)), dict(agent_no=0, velocity=(0.2, 0.3)),
     lambda s, r: s.getAgentVelocity(0) == (0.2, 0.3)),
    ("setTimeStep", (0.1,), dict(time_step=0.1), lambda s, r: s.getTimeStep() == 0.1),
]
# fmt: on


def test_calls_cover_every_method_with_parameters():
    with_parameters = {m for m, names in RVO2_PARAMETERS.items() if names} - {"__init__"}
    assert {c[0] for c in CALLS} == with_parameters
    for method, _, kwargs, _ in CALLS:
        assert set(kwargs) <= set(RVO2_PARAMETERS[method]), method


@pytest.mark.parametrize("method, args, kwargs, check", CALLS, ids=[c[0] for c in CALLS])
@pytest.mark.parametrize("style", ["position", "keyword"])
def test_every_method_by_position_and_by_keyword(method, args, kwargs, check, style):
    sim = _scene()
    call = getattr(sim, method)
    result = call(*args) if style == "position" else call(**kwargs)
    assert check(sim, result)


@pytest.mark.parametrize("style", ["position", "keyword"])
def test_constructor_by_position_and_by_keyword(style):
    if style == "position":
        sim = rvo2.PyRVOSimulator(0.1, *PARAMS)
    else:
        sim = rvo2.PyRVOSimulator(
            timeStep=0.1,
            neighborDist=4.0,
            maxNeighbors=3,
            timeHorizon=2.0,
            timeHorizonObst=1.5,
            radius=0.4,
            maxSpeed=1.2,
            velocity=(0.5, 0.0),
        )
    assert sim.getTimeStep() == 0.1
    assert _agent_params(sim, sim.addAgent((0.0, 0.0))) == PARAMS


def test_issue_11_calls_written_for_python_rvo2():
    """The calls of the issue, verbatim: keywords mixed with positions, ints for floats."""
    sim = rvo2.PyRVOSimulator(0.25, 10, 10.0, 5, 5, 0.3, 1)
    sim.addAgent((0, 0))
    sim.setAgentPrefVelocity(0, velocity=(1, 0))
    sim.setAgentDefaults(
        neighbor_dist=10,
        max_neighbors=10,
        time_horizon=5,
        time_horizon_obst=5,
        radius=0.3,
        max_speed=1,
    )
    sim.doStep()
    x, y = sim.getAgentPosition(agent_no=0)
    assert (x, y) == pytest.approx((0.25, 0.0))
    assert sim.getAgentMaxNeighbors(0) == 10 and isinstance(sim.getAgentMaxNeighbors(0), int)


@pytest.mark.parametrize(
    "value",
    [1, 1.0, np.int64(1), np.uint8(1), np.float64(1.0), np.float32(1.0), True],
    ids=repr,
)
def test_size_t_arguments_take_integral_numbers(value):
    sim = _scene()
    assert sim.getAgentPosition(value) == sim.getAgentPosition(1)
    sim.setAgentMaxNeighbors(agent_no=value, max_neighbors=value)
    assert sim.getAgentMaxNeighbors(1) == 1


def test_points_take_tuples_lists_and_arrays_by_keyword():
    sim = _sim()
    i = sim.addAgent(pos=np.array([1.0, 2.0]))
    sim.setAgentVelocity(agent_no=i, velocity=[0.5, 0.25])
    sim.setAgentPrefVelocity(agent_no=i, velocity=np.array([0.0, 1.0], dtype=np.float32))
    assert sim.getAgentPosition(i) == (1.0, 2.0)
    assert sim.getAgentVelocity(i) == (0.5, 0.25)
    assert sim.getAgentPrefVelocity(i) == (0.0, 1.0)


def _with_agent():
    sim = _sim()
    sim.addAgent((0.0, 0.0))
    return sim


# (the call, the argument its error must name)
NOT_WHOLE = [
    (lambda s: rvo2.PyRVOSimulator(0.25, 10.0, 10.5, 5.0, 5.0, 0.3, 1.0), "maxNeighbors"),
    (lambda s: s.addAgent((1.0, 1.0), 1.0, 2.5, 1.0, 1.0, 0.3, 1.0, (0.0, 0.0)), "maxNeighbors"),
    (lambda s: s.setAgentDefaults(1.0, 2.5, 1.0, 1.0, 0.3, 1.0), "max_neighbors"),
    (lambda s: s.getAgentPosition(0.5), "agent_no"),
    (lambda s: s.setAgentMaxNeighbors(0, 2.5), "max_neighbors"),
    (lambda s: s.getAgentAgentNeighbor(0, math.inf), "neighbor_no"),
    (lambda s: s.getAgentObstacleNeighbor(0, 1.5), "obstacle_no"),
    (lambda s: s.getAgentORCALine(0, math.nan), "line_no"),
    (lambda s: s.getObstacleVertex(np.float64(0.25)), "vertex_no"),
]


@pytest.mark.parametrize("call, name", NOT_WHOLE, ids=[n for _, n in NOT_WHOLE])
def test_fractional_size_t_is_a_value_error_naming_the_argument(call, name):
    with pytest.raises(ValueError, match=rf"\b{name}\b.*whole number"):
        call(_with_agent())


NOT_NUMBERS = [
    (lambda s: s.getAgentPosition("0"), "agent_no"),
    (lambda s: s.getAgentPosition(None), "agent_no"),
    (lambda s: s.setAgentMaxNeighbors(0, "4"), "max_neighbors"),
    (lambda s: s.getNextObstacleVertexNo([0]), "vertex_no"),
    (lambda s: s.addAgent((1.0, 1.0), 1.0, "2", 1.0, 1.0, 0.3, 1.0, (0.0, 0.0)), "maxNeighbors"),
    # Floats: pyo3 names the argument in a note ("while processing 'radius'"),
    # which tracebacks print and pytest's match searches.
    (lambda s: rvo2.PyRVOSimulator("x", 10.0, 10, 5.0, 5.0, 0.3, 1.0), "timeStep"),
    (lambda s: s.setAgentRadius(0, "x"), "radius"),
    (lambda s: s.setAgentTimeHorizonObst(agent_no=0, timeHorizonObst=None), "timeHorizonObst"),
    (lambda s: s.setAgentDefaults(1.0, 2, "1", 1.0, 0.3, 1.0), "time_horizon"),
    (lambda s: s.queryVisibility((0.0, 0.0), (1.0, 1.0), "r"), "radius"),
]


@pytest.mark.parametrize("call, name", NOT_NUMBERS, ids=[n for _, n in NOT_NUMBERS])
def test_non_numeric_size_t_is_a_type_error_naming_the_argument(call, name):
    with pytest.raises(TypeError, match=rf"\b{name}\b"):
        call(_with_agent())


def test_negative_ids_are_index_errors_and_negative_counts_value_errors():
    sim = _with_agent()
    with pytest.raises(IndexError, match="agent_no"):
        sim.getAgentPosition(-1.0)
    with pytest.raises(IndexError, match="line_no"):
        sim.getAgentORCALine(0, -(2**70))
    with pytest.raises(IndexError):
        sim.getAgentPosition(2**70)  # no such agent
    with pytest.raises(ValueError, match="max_neighbors"):
        sim.setAgentMaxNeighbors(0, -1)


# (the call, the argument its error must name): the name the call was given.
BAD_VALUES = [
    (lambda s: rvo2.PyRVOSimulator(0.25, -1.0, 10, 5.0, 5.0, 0.3, 1.0), "neighborDist"),
    (lambda s: rvo2.PyRVOSimulator(0.25, 10.0, 10, 5.0, 0.0, 0.3, 1.0), "timeHorizonObst"),
    (lambda s: rvo2.PyRVOSimulator(0.25, 10.0, 10, 5.0, 5.0, 0.3, math.nan), "maxSpeed"),
    (lambda s: s.addAgent(pos=(math.nan, 0.0)), "pos"),
    (lambda s: s.addAgent((1.0, 1.0), 1.0, 2, 0.0, 1.0, 0.3, 1.0, (0.0, 0.0)), "timeHorizon"),
    (lambda s: s.setAgentDefaults(1.0, 2, 1.0, 1.0, 0.3, -1.0), "max_speed"),
    (lambda s: s.setAgentDefaults(1.0, 2, 1.0, 0.0, 0.3, 1.0), "time_horizon_obst"),
    (lambda s: s.setAgentDefaults(1.0, 2, 1.0, 1.0, 0.3, 1.0, (0.0, math.inf)), "velocity"),
    (lambda s: s.setAgentTimeHorizonObst(0, 0.0), "timeHorizonObst"),
    (lambda s: s.setAgentTimeHorizon(0, math.nan), "time_horizon"),
    (lambda s: s.setAgentNeighborDist(0, -2.0), "neighbor_dist"),
    (lambda s: s.setAgentMaxSpeed(0, math.inf), "max_speed"),
    (lambda s: s.setAgentPrefVelocity(0, velocity=(math.inf, 0.0)), "velocity"),
    (lambda s: s.setAgentPosition(0, (0.0, math.nan)), "position"),
    (lambda s: s.setTimeStep(0.0), "time_step"),
]


@pytest.mark.parametrize("call, name", BAD_VALUES, ids=[n for _, n in BAD_VALUES])
def test_bad_values_name_the_python_rvo2_argument(call, name):
    with pytest.raises(ValueError, match=rf"invalid {name}\b"):
        call(_with_agent())

"""prl_rs.rvo2: the Python-RVO2 drop-in.

The replay follows /work/shared/reference/README.md: every recorded case is
built through the Python API, stepped once from the recorded state, and
compared with RVO2's own output. RVO2 computes in float32, so the criterion is
at least 99.5% of velocities and positions within 1e-3 (the Rust test's).
"""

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
    with pytest.raises(ValueError, match="position"):
        sim.addAgent((math.nan, 0.0))
    i = sim.addAgent((0.0, 0.0))
    with pytest.raises(ValueError, match="radius"):
        sim.setAgentRadius(i, -1.0)
    with pytest.raises(ValueError, match="timeHorizon"):
        sim.setAgentTimeHorizon(i, 0.0)
    with pytest.raises(ValueError, match="prefVelocity"):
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

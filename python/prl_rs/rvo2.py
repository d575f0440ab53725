"""A drop-in for the Python-RVO2 bindings (``import rvo2``), which CrowdNav needs.

``from prl_rs import rvo2`` then ``rvo2.PyRVOSimulator(timeStep, neighborDist,
maxNeighbors, timeHorizon, timeHorizonObst, radius, maxSpeed, velocity=(0, 0))``
with the same method names, argument order and keyword names as
Python-RVO2's ``rvo2.pyx`` (``addAgent``, ``addObstacle``,
``processObstacles``, ``doStep``, the ``getAgent*`` / ``setAgent*``
accessors, ``getAgentORCALine`` -> ``(px, py, dx, dy)``, ``queryVisibility``,
...), returning tuples of floats like the original.

Keyword names are RVO2's, inconsistencies kept so that code written for it
runs unchanged: camelCase in the constructor and ``addAgent``
(``maxNeighbors=``), snake_case in ``setAgentDefaults`` and the per-agent
calls (``getAgentPosition(agent_no=0)``, ``setAgentPrefVelocity(agent_no,
velocity)``, ``getAgentORCALine(agent_no, line_no)``,
``getObstacleVertex(vertex_no)``), but ``setAgentTimeHorizonObst(agent_no,
timeHorizonObst)``. Where RVO2 declares ``size_t`` (ids, ``maxNeighbors``) an
integral float such as ``10.0`` is accepted; ``10.5`` is a ``ValueError``.

Differences: the simulation is a float64 port of RVO2 in Rust (RVO2 uses
float32, so results agree to about 1e-3 per step); positions and velocities
may be any length-2 sequence; a bad agent/vertex/line id raises
``IndexError`` and a bad value (NaN, out of range) ``ValueError``/``TypeError``
naming the argument (Python-RVO2 crashes or reads garbage); ``addAgent``
refuses a partial set of parameters, which RVO2 ignores when ``neighborDist``
is missing.
"""

from prl_rs._crowdsim import PyRVOSimulator

__all__ = ["PyRVOSimulator"]

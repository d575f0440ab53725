"""A drop-in for the Python-RVO2 bindings (``import rvo2``), which CrowdNav needs.

``from prl_rs import rvo2`` then ``rvo2.PyRVOSimulator(timeStep, neighborDist,
maxNeighbors, timeHorizon, timeHorizonObst, radius, maxSpeed, velocity=(0, 0))``
with the same method names and argument order as Python-RVO2 (``addAgent``,
``addObstacle``, ``processObstacles``, ``doStep``, the ``getAgent*`` /
``setAgent*`` accessors, ``getAgentORCALine`` -> ``(px, py, dx, dy)``,
``queryVisibility``, ...), returning tuples of floats like the original.

Differences: the simulation is a float64 port of RVO2 in Rust (RVO2 uses
float32, so results agree to about 1e-3 per step); positions and velocities
may be any length-2 sequence; a bad agent/vertex/line id raises
``IndexError`` and a bad value ``ValueError``/``TypeError`` naming the
argument (Python-RVO2 crashes or reads garbage).
"""

from prl_rs._crowdsim import PyRVOSimulator

__all__ = ["PyRVOSimulator"]

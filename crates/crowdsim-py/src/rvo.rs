//! `PyRVOSimulator`: the Python-RVO2 API (camelCase names, tuples of floats)
//! over `crowdsim::orca::RvoSimulator`. Bad ids raise `IndexError`, bad values
//! `ValueError`/`TypeError` naming the argument (Python-RVO2 would crash or
//! silently misbehave).

#![allow(non_snake_case)]

use crowdsim::orca::{AgentParams, OrcaError, RvoSimulator};
use crowdsim::Vec2;
use pyo3::exceptions::{PyIndexError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::guard::{run, run_held};

/// RVO2's camelCase argument name of a crowdsim field name.
fn arg_name(field: &str) -> &str {
    match field {
        "time_step" => "timeStep",
        "neighbor_dist" => "neighborDist",
        "max_neighbors" => "maxNeighbors",
        "time_horizon" => "timeHorizon",
        "time_horizon_obst" => "timeHorizonObst",
        "max_speed" => "maxSpeed",
        "pref_velocity" => "prefVelocity",
        "global_time" => "globalTime",
        other => other,
    }
}

fn orca_error(e: OrcaError) -> PyErr {
    match e {
        OrcaError::UnknownAgent(_)
        | OrcaError::UnknownObstacleVertex(_)
        | OrcaError::IndexOutOfRange { .. } => PyIndexError::new_err(e.to_string()),
        OrcaError::InvalidParameter { field, message } => {
            PyValueError::new_err(format!("invalid {}: {message}", arg_name(field)))
        }
        OrcaError::InvalidObstacle(_) => PyValueError::new_err(e.to_string()),
    }
}

/// A point/velocity from any length-2 sequence of numbers (tuple, list, ndarray).
fn vec2(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec2> {
    let bad = || {
        PyTypeError::new_err(format!(
            "{name} must be a pair of numbers (x, y), got {}",
            obj.repr().map(|r| r.to_string()).unwrap_or_default()
        ))
    };
    let (x, y): (f64, f64) = if let Ok(t) = obj.cast::<PyTuple>() {
        if t.len() != 2 {
            return Err(bad());
        }
        (
            t.get_item(0)?.extract().map_err(|_| bad())?,
            t.get_item(1)?.extract().map_err(|_| bad())?,
        )
    } else {
        if obj.is_instance_of::<pyo3::types::PyString>() || obj.len().map_err(|_| bad())? != 2 {
            return Err(bad());
        }
        (
            obj.get_item(0)?.extract().map_err(|_| bad())?,
            obj.get_item(1)?.extract().map_err(|_| bad())?,
        )
    };
    Ok(Vec2::new(x, y))
}

/// An optional pair (zero when not given).
fn optional_vec2(obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Vec2> {
    obj.map_or(Ok(Vec2::zeros()), |v| vec2(v, name))
}

/// A non-negative id (agent, vertex, line); negative ids are `IndexError`.
fn index(value: i64, name: &str) -> PyResult<usize> {
    usize::try_from(value)
        .map_err(|_| PyIndexError::new_err(format!("{name} = {value} is negative")))
}

/// A non-negative count (maxNeighbors).
fn count(value: i64, name: &str) -> PyResult<usize> {
    usize::try_from(value)
        .map_err(|_| PyValueError::new_err(format!("invalid {name}: must be >= 0, got {value}")))
}

fn pair(v: Vec2) -> (f64, f64) {
    (v.x, v.y)
}

/// Drop-in for Python-RVO2's ``rvo2.PyRVOSimulator`` (same constructor, method
/// names and argument order; tuples of floats back). Computes in float64
/// where RVO2 uses float32.
#[pyclass(name = "PyRVOSimulator", module = "prl_rs.rvo2")]
pub struct PyRvoSimulator {
    sim: RvoSimulator,
}

impl PyRvoSimulator {
    fn get<T>(
        &self,
        what: &str,
        f: impl FnOnce(&RvoSimulator) -> Result<T, OrcaError>,
    ) -> PyResult<T> {
        run_held(what, || f(&self.sim))?.map_err(orca_error)
    }

    fn set<T>(
        &mut self,
        what: &str,
        f: impl FnOnce(&mut RvoSimulator) -> Result<T, OrcaError>,
    ) -> PyResult<T> {
        let sim = &mut self.sim;
        run_held(what, || f(sim))?.map_err(orca_error)
    }
}

#[pymethods]
impl PyRvoSimulator {
    #[new]
    #[pyo3(signature = (timeStep, neighborDist, maxNeighbors, timeHorizon, timeHorizonObst, radius, maxSpeed, velocity = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        timeStep: f64,
        neighborDist: f64,
        maxNeighbors: i64,
        timeHorizon: f64,
        timeHorizonObst: f64,
        radius: f64,
        maxSpeed: f64,
        velocity: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let velocity = optional_vec2(velocity, "velocity")?;
        let max_neighbors = count(maxNeighbors, "maxNeighbors")?;
        let sim = run_held("PyRVOSimulator()", || {
            RvoSimulator::new(
                timeStep,
                neighborDist,
                max_neighbors,
                timeHorizon,
                timeHorizonObst,
                radius,
                maxSpeed,
                velocity,
            )
        })?
        .map_err(orca_error)?;
        Ok(PyRvoSimulator { sim })
    }

    /// Adds an agent at ``pos``; either only ``pos`` (the defaults) or every
    /// parameter, as in RVO2. Returns the agent id.
    #[pyo3(signature = (pos, neighborDist = None, maxNeighbors = None, timeHorizon = None, timeHorizonObst = None, radius = None, maxSpeed = None, velocity = None))]
    #[allow(clippy::too_many_arguments)]
    fn addAgent(
        &mut self,
        pos: &Bound<'_, PyAny>,
        neighborDist: Option<f64>,
        maxNeighbors: Option<i64>,
        timeHorizon: Option<f64>,
        timeHorizonObst: Option<f64>,
        radius: Option<f64>,
        maxSpeed: Option<f64>,
        velocity: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<usize> {
        let position = vec2(pos, "pos")?;
        let given = [
            ("neighborDist", neighborDist.is_some()),
            ("maxNeighbors", maxNeighbors.is_some()),
            ("timeHorizon", timeHorizon.is_some()),
            ("timeHorizonObst", timeHorizonObst.is_some()),
            ("radius", radius.is_some()),
            ("maxSpeed", maxSpeed.is_some()),
            ("velocity", velocity.is_some()),
        ];
        if given.iter().all(|(_, g)| !g) {
            return self.set("addAgent", |s| s.add_agent(position));
        }
        let missing: Vec<&str> = given.iter().filter(|(_, g)| !g).map(|(n, _)| *n).collect();
        if !missing.is_empty() {
            return Err(PyValueError::new_err(format!(
                "addAgent: pass only 'pos', or pass all parameters (missing: {})",
                missing.join(", ")
            )));
        }
        let params = AgentParams {
            neighbor_dist: neighborDist.unwrap_or_default(),
            max_neighbors: count(maxNeighbors.unwrap_or_default(), "maxNeighbors")?,
            time_horizon: timeHorizon.unwrap_or_default(),
            time_horizon_obst: timeHorizonObst.unwrap_or_default(),
            radius: radius.unwrap_or_default(),
            max_speed: maxSpeed.unwrap_or_default(),
            velocity: optional_vec2(velocity, "velocity")?,
        };
        self.set("addAgent", |s| s.add_agent_with(position, &params))
    }

    /// Adds a polygon obstacle (counter-clockwise vertex list; two vertices =
    /// a segment). Returns the id of its first vertex. Call
    /// ``processObstacles`` before stepping.
    fn addObstacle(&mut self, vertices: &Bound<'_, PyAny>) -> PyResult<usize> {
        let items: Vec<Bound<'_, PyAny>> = vertices
            .try_iter()
            .map_err(|_| PyTypeError::new_err("vertices must be a list of (x, y) pairs"))?
            .collect::<PyResult<_>>()?;
        let points = items
            .iter()
            .enumerate()
            .map(|(i, v)| vec2(v, &format!("vertices[{i}]")))
            .collect::<PyResult<Vec<Vec2>>>()?;
        self.set("addObstacle", |s| s.add_obstacle(&points))
    }

    fn processObstacles(&mut self, py: Python<'_>) -> PyResult<()> {
        let sim = &mut self.sim;
        run(py, "processObstacles", || sim.process_obstacles())
    }

    fn doStep(&mut self, py: Python<'_>) -> PyResult<()> {
        let sim = &mut self.sim;
        run(py, "doStep", || sim.do_step())
    }

    fn getGlobalTime(&self) -> f64 {
        self.sim.global_time()
    }

    fn getTimeStep(&self) -> f64 {
        self.sim.time_step()
    }

    fn setTimeStep(&mut self, timeStep: f64) -> PyResult<()> {
        self.set("setTimeStep", |s| s.set_time_step(timeStep))
    }

    fn getNumAgents(&self) -> usize {
        self.sim.num_agents()
    }

    fn getNumObstacleVertices(&self) -> usize {
        self.sim.num_obstacle_vertices()
    }

    #[pyo3(signature = (neighborDist, maxNeighbors, timeHorizon, timeHorizonObst, radius, maxSpeed, velocity = None))]
    #[allow(clippy::too_many_arguments)]
    fn setAgentDefaults(
        &mut self,
        neighborDist: f64,
        maxNeighbors: i64,
        timeHorizon: f64,
        timeHorizonObst: f64,
        radius: f64,
        maxSpeed: f64,
        velocity: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let params = AgentParams {
            neighbor_dist: neighborDist,
            max_neighbors: count(maxNeighbors, "maxNeighbors")?,
            time_horizon: timeHorizon,
            time_horizon_obst: timeHorizonObst,
            radius,
            max_speed: maxSpeed,
            velocity: optional_vec2(velocity, "velocity")?,
        };
        self.set("setAgentDefaults", |s| s.set_agent_defaults(params))
    }

    fn getAgentPosition(&self, agentNo: i64) -> PyResult<(f64, f64)> {
        let id = index(agentNo, "agentNo")?;
        self.get("getAgentPosition", |s| s.agent_position(id))
            .map(pair)
    }

    fn getAgentVelocity(&self, agentNo: i64) -> PyResult<(f64, f64)> {
        let id = index(agentNo, "agentNo")?;
        self.get("getAgentVelocity", |s| s.agent_velocity(id))
            .map(pair)
    }

    fn getAgentPrefVelocity(&self, agentNo: i64) -> PyResult<(f64, f64)> {
        let id = index(agentNo, "agentNo")?;
        self.get("getAgentPrefVelocity", |s| s.agent_pref_velocity(id))
            .map(pair)
    }

    fn getAgentRadius(&self, agentNo: i64) -> PyResult<f64> {
        let id = index(agentNo, "agentNo")?;
        self.get("getAgentRadius", |s| s.agent_radius(id))
    }

    fn getAgentMaxSpeed(&self, agentNo: i64) -> PyResult<f64> {
        let id = index(agentNo, "agentNo")?;
        self.get("getAgentMaxSpeed", |s| s.agent_max_speed(id))
    }

    fn getAgentNeighborDist(&self, agentNo: i64) -> PyResult<f64> {
        let id = index(agentNo, "agentNo")?;
        self.get("getAgentNeighborDist", |s| s.agent_neighbor_dist(id))
    }

    fn getAgentMaxNeighbors(&self, agentNo: i64) -> PyResult<usize> {
        let id = index(agentNo, "agentNo")?;
        self.get("getAgentMaxNeighbors", |s| s.agent_max_neighbors(id))
    }

    fn getAgentTimeHorizon(&self, agentNo: i64) -> PyResult<f64> {
        let id = index(agentNo, "agentNo")?;
        self.get("getAgentTimeHorizon", |s| s.agent_time_horizon(id))
    }

    fn getAgentTimeHorizonObst(&self, agentNo: i64) -> PyResult<f64> {
        let id = index(agentNo, "agentNo")?;
        self.get("getAgentTimeHorizonObst", |s| s.agent_time_horizon_obst(id))
    }

    fn setAgentPosition(&mut self, agentNo: i64, position: &Bound<'_, PyAny>) -> PyResult<()> {
        let id = index(agentNo, "agentNo")?;
        let v = vec2(position, "position")?;
        self.set("setAgentPosition", |s| s.set_agent_position(id, v))
    }

    fn setAgentVelocity(&mut self, agentNo: i64, velocity: &Bound<'_, PyAny>) -> PyResult<()> {
        let id = index(agentNo, "agentNo")?;
        let v = vec2(velocity, "velocity")?;
        self.set("setAgentVelocity", |s| s.set_agent_velocity(id, v))
    }

    fn setAgentPrefVelocity(
        &mut self,
        agentNo: i64,
        prefVelocity: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let id = index(agentNo, "agentNo")?;
        let v = vec2(prefVelocity, "prefVelocity")?;
        self.set("setAgentPrefVelocity", |s| s.set_agent_pref_velocity(id, v))
    }

    fn setAgentRadius(&mut self, agentNo: i64, radius: f64) -> PyResult<()> {
        let id = index(agentNo, "agentNo")?;
        self.set("setAgentRadius", |s| s.set_agent_radius(id, radius))
    }

    fn setAgentMaxSpeed(&mut self, agentNo: i64, maxSpeed: f64) -> PyResult<()> {
        let id = index(agentNo, "agentNo")?;
        self.set("setAgentMaxSpeed", |s| s.set_agent_max_speed(id, maxSpeed))
    }

    fn setAgentNeighborDist(&mut self, agentNo: i64, neighborDist: f64) -> PyResult<()> {
        let id = index(agentNo, "agentNo")?;
        self.set("setAgentNeighborDist", |s| {
            s.set_agent_neighbor_dist(id, neighborDist)
        })
    }

    fn setAgentMaxNeighbors(&mut self, agentNo: i64, maxNeighbors: i64) -> PyResult<()> {
        let id = index(agentNo, "agentNo")?;
        let n = count(maxNeighbors, "maxNeighbors")?;
        self.set("setAgentMaxNeighbors", |s| s.set_agent_max_neighbors(id, n))
    }

    fn setAgentTimeHorizon(&mut self, agentNo: i64, timeHorizon: f64) -> PyResult<()> {
        let id = index(agentNo, "agentNo")?;
        self.set("setAgentTimeHorizon", |s| {
            s.set_agent_time_horizon(id, timeHorizon)
        })
    }

    fn setAgentTimeHorizonObst(&mut self, agentNo: i64, timeHorizonObst: f64) -> PyResult<()> {
        let id = index(agentNo, "agentNo")?;
        self.set("setAgentTimeHorizonObst", |s| {
            s.set_agent_time_horizon_obst(id, timeHorizonObst)
        })
    }

    fn getAgentNumAgentNeighbors(&self, agentNo: i64) -> PyResult<usize> {
        let id = index(agentNo, "agentNo")?;
        self.get("getAgentNumAgentNeighbors", |s| {
            s.agent_num_agent_neighbors(id)
        })
    }

    fn getAgentAgentNeighbor(&self, agentNo: i64, neighborNo: i64) -> PyResult<usize> {
        let id = index(agentNo, "agentNo")?;
        let k = index(neighborNo, "neighborNo")?;
        self.get("getAgentAgentNeighbor", |s| s.agent_agent_neighbor(id, k))
    }

    fn getAgentNumObstacleNeighbors(&self, agentNo: i64) -> PyResult<usize> {
        let id = index(agentNo, "agentNo")?;
        self.get("getAgentNumObstacleNeighbors", |s| {
            s.agent_num_obstacle_neighbors(id)
        })
    }

    fn getAgentObstacleNeighbor(&self, agentNo: i64, neighborNo: i64) -> PyResult<usize> {
        let id = index(agentNo, "agentNo")?;
        let k = index(neighborNo, "neighborNo")?;
        self.get("getAgentObstacleNeighbor", |s| {
            s.agent_obstacle_neighbor(id, k)
        })
    }

    fn getAgentNumORCALines(&self, agentNo: i64) -> PyResult<usize> {
        let id = index(agentNo, "agentNo")?;
        self.get("getAgentNumORCALines", |s| s.agent_num_orca_lines(id))
    }

    /// ``(point_x, point_y, direction_x, direction_y)`` of the agent's
    /// ``lineNo``-th ORCA line of the last step (obstacle lines first), as
    /// Python-RVO2 returns it.
    fn getAgentORCALine(&self, agentNo: i64, lineNo: i64) -> PyResult<(f64, f64, f64, f64)> {
        let id = index(agentNo, "agentNo")?;
        let k = index(lineNo, "lineNo")?;
        self.get("getAgentORCALine", |s| s.agent_orca_line(id, k))
            .map(|l| (l.point.x, l.point.y, l.direction.x, l.direction.y))
    }

    fn getObstacleVertex(&self, vertexNo: i64) -> PyResult<(f64, f64)> {
        let id = index(vertexNo, "vertexNo")?;
        self.get("getObstacleVertex", |s| s.obstacle_vertex(id))
            .map(pair)
    }

    fn getNextObstacleVertexNo(&self, vertexNo: i64) -> PyResult<usize> {
        let id = index(vertexNo, "vertexNo")?;
        self.get("getNextObstacleVertexNo", |s| s.next_obstacle_vertex_no(id))
    }

    fn getPrevObstacleVertexNo(&self, vertexNo: i64) -> PyResult<usize> {
        let id = index(vertexNo, "vertexNo")?;
        self.get("getPrevObstacleVertexNo", |s| s.prev_obstacle_vertex_no(id))
    }

    /// Can a disc of ``radius`` travel straight from ``point1`` to ``point2``
    /// without crossing a processed obstacle?
    #[pyo3(signature = (point1, point2, radius = 0.0))]
    fn queryVisibility(
        &self,
        py: Python<'_>,
        point1: &Bound<'_, PyAny>,
        point2: &Bound<'_, PyAny>,
        radius: f64,
    ) -> PyResult<bool> {
        let p1 = vec2(point1, "point1")?;
        let p2 = vec2(point2, "point2")?;
        if !(radius.is_finite() && radius >= 0.0) {
            return Err(PyValueError::new_err(format!(
                "invalid radius: must be finite and >= 0, got {radius}"
            )));
        }
        let sim = &self.sim;
        run(py, "queryVisibility", || {
            sim.query_visibility(p1, p2, radius)
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "PyRVOSimulator(num_agents={}, num_obstacle_vertices={}, global_time={})",
            self.sim.num_agents(),
            self.sim.num_obstacle_vertices(),
            self.sim.global_time()
        )
    }
}

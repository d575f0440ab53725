//! `PyRVOSimulator`: the Python-RVO2 API over `crowdsim::orca::RvoSimulator`.
//!
//! Python-RVO2's `rvo2.pyx` is the contract, keyword names included, and they
//! are not consistent: camelCase in the constructor and `addAgent`, snake_case
//! in `setAgentDefaults` and the per-agent calls (`agent_no`), except
//! `setAgentTimeHorizonObst(agent_no, timeHorizonObst)`. A drop-in keeps them
//! as they are, so the Rust parameter names below are exactly RVO2's.
//!
//! Bad ids raise `IndexError`, bad values `ValueError`/`TypeError` naming the
//! argument (Python-RVO2 would crash or silently misbehave).

#![allow(non_snake_case)]

use crowdsim::orca::{AgentParams, OrcaError, RvoSimulator};
use crowdsim::Vec2;
use pyo3::exceptions::{PyIndexError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyInt, PyString, PyTuple};

use crate::guard::{run, run_held};

/// How one method names crowdsim's fields: `(field, argument)` pairs; a field
/// not listed is named as in crowdsim (snake_case, which is also RVO2's name
/// in `setAgentDefaults` and most setters).
type Names = &'static [(&'static str, &'static str)];

const SNAKE: Names = &[];
/// The constructor's names.
const CAMEL: Names = &[
    ("time_step", "timeStep"),
    ("neighbor_dist", "neighborDist"),
    ("max_neighbors", "maxNeighbors"),
    ("time_horizon", "timeHorizon"),
    ("time_horizon_obst", "timeHorizonObst"),
    ("max_speed", "maxSpeed"),
];
/// `addAgent`'s: the constructor's, and `pos` for the position.
const ADD_AGENT: Names = &[
    ("position", "pos"),
    ("neighbor_dist", "neighborDist"),
    ("max_neighbors", "maxNeighbors"),
    ("time_horizon", "timeHorizon"),
    ("time_horizon_obst", "timeHorizonObst"),
    ("max_speed", "maxSpeed"),
];

fn arg_name(names: Names, field: &'static str) -> &'static str {
    names
        .iter()
        .find(|(f, _)| *f == field)
        .map_or(field, |(_, arg)| arg)
}

/// The one `OrcaError` -> Python exception path; `names` renames fields to
/// the calling method's argument names.
fn orca_error(e: OrcaError, names: Names) -> PyErr {
    match e {
        OrcaError::UnknownAgent(_)
        | OrcaError::UnknownObstacleVertex(_)
        | OrcaError::IndexOutOfRange { .. } => PyIndexError::new_err(e.to_string()),
        OrcaError::InvalidParameter { field, message } => {
            PyValueError::new_err(format!("invalid {}: {message}", arg_name(names, field)))
        }
        OrcaError::InvalidObstacle(_) => PyValueError::new_err(e.to_string()),
    }
}

fn repr(obj: &Bound<'_, PyAny>) -> String {
    obj.repr().map(|r| r.to_string()).unwrap_or_default()
}

/// A point/velocity from any length-2 sequence of numbers (tuple, list, ndarray).
fn vec2(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec2> {
    let bad = || {
        PyTypeError::new_err(format!(
            "{name} must be a pair of numbers (x, y), got {}",
            repr(obj)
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
        if obj.is_instance_of::<PyString>() || obj.len().map_err(|_| bad())? != 2 {
            return Err(bad());
        }
        (
            obj.get_item(0)?.extract().map_err(|_| bad())?,
            obj.get_item(1)?.extract().map_err(|_| bad())?,
        )
    };
    Ok(Vec2::new(x, y))
}

/// An optional pair (zero when not given, RVO2's `(0, 0)` default).
fn optional_vec2(obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Vec2> {
    obj.map_or(Ok(Vec2::zeros()), |v| vec2(v, name))
}

/// A whole number where RVO2 declares `size_t`: an int (anything with
/// `__index__`, numpy ints included) or an integral float such as `10.0`,
/// which configs written for Python-RVO2 pass. `10.5`, NaN and inf are a
/// `ValueError`, a non-number a `TypeError`, both naming the argument.
/// Ints beyond i64 saturate, so the range checks of the callers name them.
fn whole(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<i64> {
    if let Ok(v) = obj.extract::<i64>() {
        return Ok(v);
    }
    if obj.is_instance_of::<PyInt>() {
        return Ok(if obj.lt(0)? { i64::MIN } else { i64::MAX });
    }
    match obj.extract::<f64>() {
        // `as` saturates; integral floats past i64 only need to stay out of range.
        Ok(f) if f.is_finite() && f.fract() == 0.0 => Ok(f as i64),
        Ok(f) => Err(PyValueError::new_err(format!(
            "{name} must be a whole number, got {f}"
        ))),
        Err(_) => Err(PyTypeError::new_err(format!(
            "{name} must be an integer, got {}",
            repr(obj)
        ))),
    }
}

/// A non-negative id (agent, neighbour, vertex, line); negative ids are `IndexError`.
fn index(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<usize> {
    usize::try_from(whole(obj, name)?)
        .map_err(|_| PyIndexError::new_err(format!("{name} = {} is negative", repr(obj))))
}

/// A non-negative count (max_neighbors).
fn count(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<usize> {
    usize::try_from(whole(obj, name)?).map_err(|_| {
        PyValueError::new_err(format!("invalid {name}: must be >= 0, got {}", repr(obj)))
    })
}

fn pair(v: Vec2) -> (f64, f64) {
    (v.x, v.y)
}

/// Drop-in for Python-RVO2's ``rvo2.PyRVOSimulator`` (same constructor, method
/// names, keyword names and argument order; tuples of floats back). Computes
/// in float64 where RVO2 uses float32.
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
        run_held(what, || f(&self.sim))?.map_err(|e| orca_error(e, SNAKE))
    }

    fn set<T>(
        &mut self,
        what: &str,
        names: Names,
        f: impl FnOnce(&mut RvoSimulator) -> Result<T, OrcaError>,
    ) -> PyResult<T> {
        let sim = &mut self.sim;
        run_held(what, || f(sim))?.map_err(|e| orca_error(e, names))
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
        maxNeighbors: &Bound<'_, PyAny>,
        timeHorizon: f64,
        timeHorizonObst: f64,
        radius: f64,
        maxSpeed: f64,
        velocity: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let max_neighbors = count(maxNeighbors, "maxNeighbors")?;
        let velocity = optional_vec2(velocity, "velocity")?;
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
        .map_err(|e| orca_error(e, CAMEL))?;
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
        maxNeighbors: Option<&Bound<'_, PyAny>>,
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
            return self.set("addAgent", ADD_AGENT, |s| s.add_agent(position));
        }
        // RVO2 silently ignores a partial set when neighborDist is None; we refuse it.
        let (
            Some(neighbor_dist),
            Some(max_neighbors),
            Some(time_horizon),
            Some(time_horizon_obst),
            Some(radius),
            Some(max_speed),
            Some(velocity),
        ) = (
            neighborDist,
            maxNeighbors,
            timeHorizon,
            timeHorizonObst,
            radius,
            maxSpeed,
            velocity,
        )
        else {
            let missing: Vec<&str> = given.iter().filter(|(_, g)| !g).map(|(n, _)| *n).collect();
            return Err(PyValueError::new_err(format!(
                "addAgent: pass only 'pos', or pass all parameters (missing: {})",
                missing.join(", ")
            )));
        };
        let params = AgentParams {
            neighbor_dist,
            max_neighbors: count(max_neighbors, "maxNeighbors")?,
            time_horizon,
            time_horizon_obst,
            radius,
            max_speed,
            velocity: vec2(velocity, "velocity")?,
        };
        self.set("addAgent", ADD_AGENT, |s| {
            s.add_agent_with(position, &params)
        })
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
        self.set("addObstacle", SNAKE, |s| s.add_obstacle(&points))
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

    fn setTimeStep(&mut self, time_step: f64) -> PyResult<()> {
        self.set("setTimeStep", SNAKE, |s| s.set_time_step(time_step))
    }

    fn getNumAgents(&self) -> usize {
        self.sim.num_agents()
    }

    fn getNumObstacleVertices(&self) -> usize {
        self.sim.num_obstacle_vertices()
    }

    #[pyo3(signature = (neighbor_dist, max_neighbors, time_horizon, time_horizon_obst, radius, max_speed, velocity = None))]
    #[allow(clippy::too_many_arguments)]
    fn setAgentDefaults(
        &mut self,
        neighbor_dist: f64,
        max_neighbors: &Bound<'_, PyAny>,
        time_horizon: f64,
        time_horizon_obst: f64,
        radius: f64,
        max_speed: f64,
        velocity: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let params = AgentParams {
            neighbor_dist,
            max_neighbors: count(max_neighbors, "max_neighbors")?,
            time_horizon,
            time_horizon_obst,
            radius,
            max_speed,
            velocity: optional_vec2(velocity, "velocity")?,
        };
        self.set("setAgentDefaults", SNAKE, |s| s.set_agent_defaults(params))
    }

    fn getAgentPosition(&self, agent_no: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
        let id = index(agent_no, "agent_no")?;
        self.get("getAgentPosition", |s| s.agent_position(id))
            .map(pair)
    }

    fn getAgentVelocity(&self, agent_no: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
        let id = index(agent_no, "agent_no")?;
        self.get("getAgentVelocity", |s| s.agent_velocity(id))
            .map(pair)
    }

    fn getAgentPrefVelocity(&self, agent_no: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
        let id = index(agent_no, "agent_no")?;
        self.get("getAgentPrefVelocity", |s| s.agent_pref_velocity(id))
            .map(pair)
    }

    fn getAgentRadius(&self, agent_no: &Bound<'_, PyAny>) -> PyResult<f64> {
        let id = index(agent_no, "agent_no")?;
        self.get("getAgentRadius", |s| s.agent_radius(id))
    }

    fn getAgentMaxSpeed(&self, agent_no: &Bound<'_, PyAny>) -> PyResult<f64> {
        let id = index(agent_no, "agent_no")?;
        self.get("getAgentMaxSpeed", |s| s.agent_max_speed(id))
    }

    fn getAgentNeighborDist(&self, agent_no: &Bound<'_, PyAny>) -> PyResult<f64> {
        let id = index(agent_no, "agent_no")?;
        self.get("getAgentNeighborDist", |s| s.agent_neighbor_dist(id))
    }

    fn getAgentMaxNeighbors(&self, agent_no: &Bound<'_, PyAny>) -> PyResult<usize> {
        let id = index(agent_no, "agent_no")?;
        self.get("getAgentMaxNeighbors", |s| s.agent_max_neighbors(id))
    }

    fn getAgentTimeHorizon(&self, agent_no: &Bound<'_, PyAny>) -> PyResult<f64> {
        let id = index(agent_no, "agent_no")?;
        self.get("getAgentTimeHorizon", |s| s.agent_time_horizon(id))
    }

    fn getAgentTimeHorizonObst(&self, agent_no: &Bound<'_, PyAny>) -> PyResult<f64> {
        let id = index(agent_no, "agent_no")?;
        self.get("getAgentTimeHorizonObst", |s| s.agent_time_horizon_obst(id))
    }

    fn setAgentPosition(
        &mut self,
        agent_no: &Bound<'_, PyAny>,
        position: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let id = index(agent_no, "agent_no")?;
        let v = vec2(position, "position")?;
        self.set("setAgentPosition", SNAKE, |s| s.set_agent_position(id, v))
    }

    fn setAgentVelocity(
        &mut self,
        agent_no: &Bound<'_, PyAny>,
        velocity: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let id = index(agent_no, "agent_no")?;
        let v = vec2(velocity, "velocity")?;
        self.set("setAgentVelocity", SNAKE, |s| s.set_agent_velocity(id, v))
    }

    /// RVO2 names the preferred velocity argument ``velocity`` here.
    fn setAgentPrefVelocity(
        &mut self,
        agent_no: &Bound<'_, PyAny>,
        velocity: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let id = index(agent_no, "agent_no")?;
        let v = vec2(velocity, "velocity")?;
        self.set(
            "setAgentPrefVelocity",
            &[("pref_velocity", "velocity")],
            |s| s.set_agent_pref_velocity(id, v),
        )
    }

    fn setAgentRadius(&mut self, agent_no: &Bound<'_, PyAny>, radius: f64) -> PyResult<()> {
        let id = index(agent_no, "agent_no")?;
        self.set("setAgentRadius", SNAKE, |s| s.set_agent_radius(id, radius))
    }

    fn setAgentMaxSpeed(&mut self, agent_no: &Bound<'_, PyAny>, max_speed: f64) -> PyResult<()> {
        let id = index(agent_no, "agent_no")?;
        self.set("setAgentMaxSpeed", SNAKE, |s| {
            s.set_agent_max_speed(id, max_speed)
        })
    }

    fn setAgentNeighborDist(
        &mut self,
        agent_no: &Bound<'_, PyAny>,
        neighbor_dist: f64,
    ) -> PyResult<()> {
        let id = index(agent_no, "agent_no")?;
        self.set("setAgentNeighborDist", SNAKE, |s| {
            s.set_agent_neighbor_dist(id, neighbor_dist)
        })
    }

    fn setAgentMaxNeighbors(
        &mut self,
        agent_no: &Bound<'_, PyAny>,
        max_neighbors: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let id = index(agent_no, "agent_no")?;
        let n = count(max_neighbors, "max_neighbors")?;
        self.set("setAgentMaxNeighbors", SNAKE, |s| {
            s.set_agent_max_neighbors(id, n)
        })
    }

    fn setAgentTimeHorizon(
        &mut self,
        agent_no: &Bound<'_, PyAny>,
        time_horizon: f64,
    ) -> PyResult<()> {
        let id = index(agent_no, "agent_no")?;
        self.set("setAgentTimeHorizon", SNAKE, |s| {
            s.set_agent_time_horizon(id, time_horizon)
        })
    }

    /// The one setter RVO2 gives a camelCase argument.
    fn setAgentTimeHorizonObst(
        &mut self,
        agent_no: &Bound<'_, PyAny>,
        timeHorizonObst: f64,
    ) -> PyResult<()> {
        let id = index(agent_no, "agent_no")?;
        self.set(
            "setAgentTimeHorizonObst",
            &[("time_horizon_obst", "timeHorizonObst")],
            |s| s.set_agent_time_horizon_obst(id, timeHorizonObst),
        )
    }

    fn getAgentNumAgentNeighbors(&self, agent_no: &Bound<'_, PyAny>) -> PyResult<usize> {
        let id = index(agent_no, "agent_no")?;
        self.get("getAgentNumAgentNeighbors", |s| {
            s.agent_num_agent_neighbors(id)
        })
    }

    fn getAgentAgentNeighbor(
        &self,
        agent_no: &Bound<'_, PyAny>,
        neighbor_no: &Bound<'_, PyAny>,
    ) -> PyResult<usize> {
        let id = index(agent_no, "agent_no")?;
        let k = index(neighbor_no, "neighbor_no")?;
        self.get("getAgentAgentNeighbor", |s| s.agent_agent_neighbor(id, k))
    }

    fn getAgentNumObstacleNeighbors(&self, agent_no: &Bound<'_, PyAny>) -> PyResult<usize> {
        let id = index(agent_no, "agent_no")?;
        self.get("getAgentNumObstacleNeighbors", |s| {
            s.agent_num_obstacle_neighbors(id)
        })
    }

    /// RVO2 calls the neighbour index ``obstacle_no`` here.
    fn getAgentObstacleNeighbor(
        &self,
        agent_no: &Bound<'_, PyAny>,
        obstacle_no: &Bound<'_, PyAny>,
    ) -> PyResult<usize> {
        let id = index(agent_no, "agent_no")?;
        let k = index(obstacle_no, "obstacle_no")?;
        self.get("getAgentObstacleNeighbor", |s| {
            s.agent_obstacle_neighbor(id, k)
        })
    }

    fn getAgentNumORCALines(&self, agent_no: &Bound<'_, PyAny>) -> PyResult<usize> {
        let id = index(agent_no, "agent_no")?;
        self.get("getAgentNumORCALines", |s| s.agent_num_orca_lines(id))
    }

    /// ``(point_x, point_y, direction_x, direction_y)`` of the agent's
    /// ``line_no``-th ORCA line of the last step (obstacle lines first), as
    /// Python-RVO2 returns it.
    fn getAgentORCALine(
        &self,
        agent_no: &Bound<'_, PyAny>,
        line_no: &Bound<'_, PyAny>,
    ) -> PyResult<(f64, f64, f64, f64)> {
        let id = index(agent_no, "agent_no")?;
        let k = index(line_no, "line_no")?;
        self.get("getAgentORCALine", |s| s.agent_orca_line(id, k))
            .map(|l| (l.point.x, l.point.y, l.direction.x, l.direction.y))
    }

    fn getObstacleVertex(&self, vertex_no: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
        let id = index(vertex_no, "vertex_no")?;
        self.get("getObstacleVertex", |s| s.obstacle_vertex(id))
            .map(pair)
    }

    fn getNextObstacleVertexNo(&self, vertex_no: &Bound<'_, PyAny>) -> PyResult<usize> {
        let id = index(vertex_no, "vertex_no")?;
        self.get("getNextObstacleVertexNo", |s| s.next_obstacle_vertex_no(id))
    }

    fn getPrevObstacleVertexNo(&self, vertex_no: &Bound<'_, PyAny>) -> PyResult<usize> {
        let id = index(vertex_no, "vertex_no")?;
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

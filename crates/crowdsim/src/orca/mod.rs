//! ORCA as the RVO2 library computes it (see docs/design.md, section "ORCA",
//! and the reference orca-algorithm.md).
//!
//! Public API contract (other modules code against these names):
//! * [`Line`]: a half-plane constraint in velocity space.
//! * [`AgentState`]: one agent's state and parameters.
//! * [`Obstacles`]: processed obstacle vertices (RVO2's linked vertex list).
//! * [`OrcaScratch`]: reusable buffers so a step allocates nothing.
//! * [`compute_new_velocity`]: the ORCA velocity of one agent given all agents.
//! * [`RvoSimulator`]: an RVO2-like simulator (the Python drop-in wraps it).
//!
//! Modules: [`lp`] (linear programs 1/2/3), [`agent_lines`], [`obstacle`]
//! (vertex list + RVO2's obstacle kd-tree), [`obstacle_lines`], [`neighbors`]
//! (brute force and grid agent search), [`simulator`].

pub mod agent_lines;
pub mod error;
pub mod lp;
pub mod neighbors;
pub mod obstacle;
pub mod obstacle_lines;
pub mod simulator;

pub use error::OrcaError;
pub use obstacle::{ObstacleVertex, Obstacles};
pub use simulator::{AgentParams, RvoSimulator};

use crate::Vec2;

/// RVO2's epsilon.
pub const RVO_EPSILON: f64 = 1e-5;

/// 2-D cross product (RVO2's `det`).
#[inline]
pub(crate) fn det(a: Vec2, b: Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// A directed line; a velocity v satisfies it when det(direction, point - v) <= 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    pub point: Vec2,
    pub direction: Vec2,
}

/// An agent's state and per-agent ORCA parameters.
///
/// [`compute_new_velocity`] expects finite values, `radius >= 0`,
/// `max_speed >= 0`, `neighbor_dist >= 0` and positive time horizons
/// ([`AgentState::validate`] checks this; [`RvoSimulator`] always does).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AgentState {
    pub position: Vec2,
    pub velocity: Vec2,
    pub pref_velocity: Vec2,
    pub radius: f64,
    pub max_speed: f64,
    pub neighbor_dist: f64,
    pub max_neighbors: usize,
    pub time_horizon: f64,
    pub time_horizon_obst: f64,
}

impl AgentState {
    /// Checks the preconditions of [`compute_new_velocity`], naming the bad field.
    pub fn validate(&self) -> Result<(), OrcaError> {
        check_vec("position", self.position)?;
        check_vec("velocity", self.velocity)?;
        check_vec("pref_velocity", self.pref_velocity)?;
        check_non_negative("radius", self.radius)?;
        check_non_negative("max_speed", self.max_speed)?;
        if self.neighbor_dist.is_nan() || self.neighbor_dist < 0.0 {
            return Err(invalid("neighbor_dist", self.neighbor_dist, "must be >= 0"));
        }
        check_positive("time_horizon", self.time_horizon)?;
        check_positive("time_horizon_obst", self.time_horizon_obst)?;
        Ok(())
    }
}

pub(crate) fn invalid(field: &'static str, value: f64, rule: &str) -> OrcaError {
    OrcaError::InvalidParameter {
        field,
        message: format!("{rule}, got {value}"),
    }
}

pub(crate) fn check_vec(field: &'static str, v: Vec2) -> Result<(), OrcaError> {
    if v.x.is_finite() && v.y.is_finite() {
        Ok(())
    } else {
        Err(OrcaError::InvalidParameter {
            field,
            message: format!("must be finite, got ({}, {})", v.x, v.y),
        })
    }
}

pub(crate) fn check_non_negative(field: &'static str, v: f64) -> Result<(), OrcaError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(invalid(field, v, "must be finite and >= 0"))
    }
}

pub(crate) fn check_positive(field: &'static str, v: f64) -> Result<(), OrcaError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, v, "must be finite and > 0"))
    }
}

/// Reusable per-thread buffers for [`compute_new_velocity`].
#[derive(Default, Clone, Debug)]
pub struct OrcaScratch {
    /// ORCA lines of the last computed agent: obstacle lines first, then agent lines.
    pub lines: Vec<Line>,
    /// Number of obstacle lines at the front of `lines`.
    pub num_obstacle_lines: usize,
    /// (distance squared, index) of the agent neighbours, RVO2's order.
    pub agent_neighbors: Vec<(f64, usize)>,
    /// (distance squared, vertex index) of the obstacle neighbours, RVO2's order.
    pub obstacle_neighbors: Vec<(f64, usize)>,
    /// Scratch for linear_program3's projected lines.
    pub projected: Vec<Line>,
    /// True when the lines were infeasible (linear_program2 failed) and
    /// linear_program3 chose the velocity; ORCA's collision-free guarantee
    /// then no longer holds for this agent.
    pub used_lp3: bool,
}

/// ORCA: the new velocity of `agents[index]` against every other agent in
/// `agents` (neighbour search included, RVO2's rules) and the obstacles.
/// `time_step` is the simulation step (used for the overlap case).
/// The lines used are left in `scratch.lines`, the neighbours in
/// `scratch.agent_neighbors` / `scratch.obstacle_neighbors`.
///
/// Panics if `index >= agents.len()`. Allocates nothing once the scratch
/// buffers have grown to size.
pub fn compute_new_velocity(
    index: usize,
    agents: &[AgentState],
    obstacles: &Obstacles,
    time_step: f64,
    scratch: &mut OrcaScratch,
) -> Vec2 {
    neighbors::agent_neighbors_brute(index, agents, &mut scratch.agent_neighbors);
    compute_obstacle_neighbors(&agents[index], obstacles, &mut scratch.obstacle_neighbors);
    velocity_from_neighbors(index, agents, obstacles, time_step, scratch)
}

/// RVO2's obstacle neighbour search for one agent: edges within
/// `time_horizon_obst * max_speed + radius` that face the agent.
pub fn compute_obstacle_neighbors(
    agent: &AgentState,
    obstacles: &Obstacles,
    out: &mut Vec<(f64, usize)>,
) {
    if obstacles.is_empty() {
        out.clear();
        return;
    }
    let range = agent.time_horizon_obst * agent.max_speed + agent.radius;
    obstacles.neighbors(agent.position, range * range, out);
}

/// The ORCA velocity of `agents[index]` given the neighbours already in
/// `scratch.agent_neighbors` and `scratch.obstacle_neighbors` (for callers
/// with their own neighbour search, e.g. [`neighbors::AgentGrid`]).
pub fn velocity_from_neighbors(
    index: usize,
    agents: &[AgentState],
    obstacles: &Obstacles,
    time_step: f64,
    scratch: &mut OrcaScratch,
) -> Vec2 {
    let agent = &agents[index];
    scratch.lines.clear();
    if !scratch.obstacle_neighbors.is_empty() {
        obstacle_lines::obstacle_lines(
            agent,
            obstacles,
            &scratch.obstacle_neighbors,
            &mut scratch.lines,
        );
    }
    let num_obstacle_lines = scratch.lines.len();
    scratch.num_obstacle_lines = num_obstacle_lines;

    let inv_time_horizon = 1.0 / agent.time_horizon;
    let inv_time_step = 1.0 / time_step;
    for &(_, j) in &scratch.agent_neighbors {
        scratch.lines.push(agent_lines::agent_line(
            agent,
            index,
            &agents[j],
            j,
            inv_time_horizon,
            inv_time_step,
        ));
    }

    let mut result = Vec2::zeros();
    let lines = &scratch.lines;
    let fail = lp::linear_program2(
        lines,
        agent.max_speed,
        agent.pref_velocity,
        false,
        &mut result,
    );
    scratch.used_lp3 = fail < lines.len();
    if scratch.used_lp3 {
        lp::linear_program3(
            lines,
            num_obstacle_lines,
            fail,
            agent.max_speed,
            &mut result,
            &mut scratch.projected,
        );
    }
    result
}

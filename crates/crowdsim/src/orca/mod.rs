//! ORCA as the RVO2 library computes it (see docs/design.md and
//! ../reference orca-algorithm.md).
//!
//! Public API contract (other modules code against these names):
//! * [`Line`]: a half-plane constraint in velocity space.
//! * [`AgentState`]: one agent's state and parameters.
//! * [`Obstacles`]: processed obstacle vertices (RVO2's linked vertex list).
//! * [`OrcaScratch`]: reusable buffers so a step allocates nothing.
//! * [`compute_new_velocity`]: the ORCA velocity of one agent given all agents.
//! * [`RvoSimulator`]: an RVO2-like simulator (the Python drop-in wraps it).

pub mod lp;
pub mod agent_lines;
pub mod obstacle;
pub mod neighbors;
pub mod simulator;

pub use simulator::RvoSimulator;

use crate::Vec2;

/// RVO2's epsilon.
pub const RVO_EPSILON: f64 = 1e-5;

/// A directed line; a velocity v satisfies it when det(direction, point - v) <= 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    pub point: Vec2,
    pub direction: Vec2,
}

/// An agent's state and per-agent ORCA parameters.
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

pub use obstacle::Obstacles;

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
}

/// ORCA: the new velocity of `agents[index]` against every other agent in
/// `agents` (neighbour search included, RVO2's rules) and the obstacles.
/// `time_step` is the simulation step (used for the overlap case).
/// The lines used are left in `scratch.lines`.
pub fn compute_new_velocity(
    index: usize,
    agents: &[AgentState],
    obstacles: &Obstacles,
    time_step: f64,
    scratch: &mut OrcaScratch,
) -> Vec2 {
    let _ = (index, agents, obstacles, time_step, scratch);
    todo!("orca::compute_new_velocity")
}

//! An RVO2-like simulator (`RVOSimulator`): agents with per-agent parameters,
//! static obstacles, one `do_step` = every agent computes its ORCA velocity
//! from the pre-step state, then every agent moves. This is what the Python
//! drop-in `prl_rs.rvo2.PyRVOSimulator` wraps; names follow RVO2's getters
//! and setters in snake case, and every bad id is an [`OrcaError`].

use rayon::prelude::*;

use super::neighbors::{agent_neighbors_brute, AgentGrid};
use super::{
    check_non_negative, check_positive, check_vec, compute_obstacle_neighbors, invalid,
    velocity_from_neighbors, AgentState, Line, Obstacles, OrcaError, OrcaScratch,
};
use crate::Vec2;

/// From this many agents on, neighbours come from a grid instead of a scan.
const GRID_THRESHOLD: usize = 64;
/// From this many agents on, velocities are computed in parallel (rayon's
/// current pool). Each agent is independent, so results are bit-identical.
const PARALLEL_THRESHOLD: usize = 256;

/// Per-agent parameters (RVO2's `addAgent` / `setAgentDefaults` arguments).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AgentParams {
    /// Centre-to-centre distance within which other agents are neighbours.
    pub neighbor_dist: f64,
    /// At most this many (closest) agent neighbours.
    pub max_neighbors: usize,
    /// Time horizon for other agents (seconds, > 0).
    pub time_horizon: f64,
    /// Time horizon for obstacles (seconds, > 0).
    pub time_horizon_obst: f64,
    pub radius: f64,
    pub max_speed: f64,
    /// Initial velocity.
    pub velocity: Vec2,
}

impl AgentParams {
    /// Checks every field, naming the bad one.
    pub fn validate(&self) -> Result<(), OrcaError> {
        if self.neighbor_dist.is_nan() || self.neighbor_dist < 0.0 {
            return Err(invalid("neighbor_dist", self.neighbor_dist, "must be >= 0"));
        }
        check_positive("time_horizon", self.time_horizon)?;
        check_positive("time_horizon_obst", self.time_horizon_obst)?;
        check_non_negative("radius", self.radius)?;
        check_non_negative("max_speed", self.max_speed)?;
        check_vec("velocity", self.velocity)
    }
}

/// RVO2's simulator. Agent ids and obstacle vertex ids are indices in order
/// of addition (obstacle split points get the ids after the added vertices,
/// as in RVO2).
#[derive(Clone, Debug)]
pub struct RvoSimulator {
    time_step: f64,
    global_time: f64,
    defaults: AgentParams,
    agents: Vec<AgentState>,
    /// Per agent: its last step's lines and neighbours (RVO2 keeps them too).
    scratch: Vec<OrcaScratch>,
    new_velocities: Vec<Vec2>,
    obstacles: Obstacles,
    grid: AgentGrid,
}

impl RvoSimulator {
    /// RVO2's constructor: the time step and the defaults of [`RvoSimulator::add_agent`].
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        time_step: f64,
        neighbor_dist: f64,
        max_neighbors: usize,
        time_horizon: f64,
        time_horizon_obst: f64,
        radius: f64,
        max_speed: f64,
        velocity: Vec2,
    ) -> Result<Self, OrcaError> {
        Self::with_defaults(
            time_step,
            AgentParams {
                neighbor_dist,
                max_neighbors,
                time_horizon,
                time_horizon_obst,
                radius,
                max_speed,
                velocity,
            },
        )
    }

    /// Like [`RvoSimulator::new`] with the defaults as one struct.
    pub fn with_defaults(time_step: f64, defaults: AgentParams) -> Result<Self, OrcaError> {
        check_positive("time_step", time_step)?;
        defaults.validate()?;
        Ok(RvoSimulator {
            time_step,
            global_time: 0.0,
            defaults,
            agents: Vec::new(),
            scratch: Vec::new(),
            new_velocities: Vec::new(),
            obstacles: Obstacles::new(),
            grid: AgentGrid::new(),
        })
    }

    /// RVO2's `setAgentDefaults`.
    pub fn set_agent_defaults(&mut self, defaults: AgentParams) -> Result<(), OrcaError> {
        defaults.validate()?;
        self.defaults = defaults;
        Ok(())
    }

    /// The current agent defaults.
    pub fn agent_defaults(&self) -> &AgentParams {
        &self.defaults
    }

    /// Adds an agent with the default parameters; returns its id.
    pub fn add_agent(&mut self, position: Vec2) -> Result<usize, OrcaError> {
        let defaults = self.defaults;
        self.add_agent_with(position, &defaults)
    }

    /// Adds an agent with its own parameters; returns its id.
    pub fn add_agent_with(
        &mut self,
        position: Vec2,
        params: &AgentParams,
    ) -> Result<usize, OrcaError> {
        check_vec("position", position)?;
        params.validate()?;
        self.agents.push(AgentState {
            position,
            velocity: params.velocity,
            pref_velocity: Vec2::zeros(),
            radius: params.radius,
            max_speed: params.max_speed,
            neighbor_dist: params.neighbor_dist,
            max_neighbors: params.max_neighbors,
            time_horizon: params.time_horizon,
            time_horizon_obst: params.time_horizon_obst,
        });
        self.scratch.push(OrcaScratch::default());
        self.new_velocities.push(Vec2::zeros());
        Ok(self.agents.len() - 1)
    }

    /// RVO2's `addObstacle`: a counter-clockwise polygon (two vertices = a
    /// segment); returns the id of its first vertex. Takes effect at
    /// [`RvoSimulator::process_obstacles`].
    pub fn add_obstacle(&mut self, vertices: &[Vec2]) -> Result<usize, OrcaError> {
        self.obstacles.add_polygon(vertices)
    }

    /// RVO2's `processObstacles`: builds the obstacle kd-tree.
    pub fn process_obstacles(&mut self) {
        self.obstacles.process();
    }

    /// One step: neighbours and new velocities of all agents from the current
    /// state, then every agent moves; global time advances by the time step.
    pub fn do_step(&mut self) {
        let n = self.agents.len();
        let use_grid = n >= GRID_THRESHOLD;
        if use_grid {
            self.grid.build(&self.agents);
        }
        let agents = &self.agents;
        let obstacles = &self.obstacles;
        let grid = &self.grid;
        let time_step = self.time_step;
        let compute = |(i, (new_velocity, scratch)): (usize, (&mut Vec2, &mut OrcaScratch))| {
            if use_grid {
                grid.agent_neighbors(i, agents, &mut scratch.agent_neighbors);
            } else {
                agent_neighbors_brute(i, agents, &mut scratch.agent_neighbors);
            }
            compute_obstacle_neighbors(&agents[i], obstacles, &mut scratch.obstacle_neighbors);
            *new_velocity = velocity_from_neighbors(i, agents, obstacles, time_step, scratch);
        };
        if n >= PARALLEL_THRESHOLD {
            self.new_velocities
                .par_iter_mut()
                .zip(self.scratch.par_iter_mut())
                .enumerate()
                .for_each(compute);
        } else {
            self.new_velocities
                .iter_mut()
                .zip(self.scratch.iter_mut())
                .enumerate()
                .for_each(compute);
        }
        for (agent, v) in self.agents.iter_mut().zip(&self.new_velocities) {
            agent.velocity = *v;
            agent.position += *v * time_step;
        }
        self.global_time += time_step;
    }

    /// Simulated time so far.
    pub fn global_time(&self) -> f64 {
        self.global_time
    }

    /// Sets the simulated time (e.g. when restoring a state).
    pub fn set_global_time(&mut self, t: f64) -> Result<(), OrcaError> {
        if !t.is_finite() {
            return Err(invalid("global_time", t, "must be finite"));
        }
        self.global_time = t;
        Ok(())
    }

    pub fn time_step(&self) -> f64 {
        self.time_step
    }

    pub fn set_time_step(&mut self, time_step: f64) -> Result<(), OrcaError> {
        check_positive("time_step", time_step)?;
        self.time_step = time_step;
        Ok(())
    }

    pub fn num_agents(&self) -> usize {
        self.agents.len()
    }

    /// All agents' states (index = agent id).
    pub fn agents(&self) -> &[AgentState] {
        &self.agents
    }

    /// The obstacle set (vertices, kd-tree).
    pub fn obstacles(&self) -> &Obstacles {
        &self.obstacles
    }

    fn agent(&self, id: usize) -> Result<&AgentState, OrcaError> {
        self.agents.get(id).ok_or(OrcaError::UnknownAgent(id))
    }

    fn agent_mut(&mut self, id: usize) -> Result<&mut AgentState, OrcaError> {
        self.agents.get_mut(id).ok_or(OrcaError::UnknownAgent(id))
    }

    fn scratch(&self, id: usize) -> Result<&OrcaScratch, OrcaError> {
        self.scratch.get(id).ok_or(OrcaError::UnknownAgent(id))
    }

    /// Number of agent neighbours found in the last step.
    pub fn agent_num_agent_neighbors(&self, id: usize) -> Result<usize, OrcaError> {
        Ok(self.scratch(id)?.agent_neighbors.len())
    }

    /// Id of agent `id`'s `k`-th agent neighbour (closest first) in the last step.
    pub fn agent_agent_neighbor(&self, id: usize, k: usize) -> Result<usize, OrcaError> {
        let s = self.scratch(id)?;
        s.agent_neighbors
            .get(k)
            .map(|&(_, j)| j)
            .ok_or(OrcaError::IndexOutOfRange {
                agent: id,
                what: "agent neighbor",
                index: k,
            })
    }

    /// True when agent `id`'s ORCA lines were infeasible in the last step, so
    /// linear_program3 picked the least-violating velocity (ORCA's
    /// collision-free guarantee does not cover this agent for that step).
    pub fn agent_used_lp3(&self, id: usize) -> Result<bool, OrcaError> {
        Ok(self.scratch(id)?.used_lp3)
    }

    /// Number of obstacle neighbours (edges) found in the last step.
    pub fn agent_num_obstacle_neighbors(&self, id: usize) -> Result<usize, OrcaError> {
        Ok(self.scratch(id)?.obstacle_neighbors.len())
    }

    /// First vertex id of agent `id`'s `k`-th obstacle neighbour in the last step.
    pub fn agent_obstacle_neighbor(&self, id: usize, k: usize) -> Result<usize, OrcaError> {
        let s = self.scratch(id)?;
        s.obstacle_neighbors
            .get(k)
            .map(|&(_, j)| j)
            .ok_or(OrcaError::IndexOutOfRange {
                agent: id,
                what: "obstacle neighbor",
                index: k,
            })
    }

    /// Number of ORCA lines agent `id` used in the last step.
    pub fn agent_num_orca_lines(&self, id: usize) -> Result<usize, OrcaError> {
        Ok(self.scratch(id)?.lines.len())
    }

    /// Number of those lines that come from obstacles (they come first).
    pub fn agent_num_obstacle_orca_lines(&self, id: usize) -> Result<usize, OrcaError> {
        Ok(self.scratch(id)?.num_obstacle_lines)
    }

    /// Agent `id`'s `k`-th ORCA line of the last step (obstacle lines first).
    pub fn agent_orca_line(&self, id: usize, k: usize) -> Result<Line, OrcaError> {
        let s = self.scratch(id)?;
        s.lines.get(k).copied().ok_or(OrcaError::IndexOutOfRange {
            agent: id,
            what: "ORCA line",
            index: k,
        })
    }

    /// Number of obstacle vertices, split points included.
    pub fn num_obstacle_vertices(&self) -> usize {
        self.obstacles.num_vertices()
    }

    /// Position of obstacle vertex `id`.
    pub fn obstacle_vertex(&self, id: usize) -> Result<Vec2, OrcaError> {
        self.obstacles
            .vertex(id)
            .map(|v| v.point)
            .ok_or(OrcaError::UnknownObstacleVertex(id))
    }

    /// Id of the vertex after `id` in its polygon.
    pub fn next_obstacle_vertex_no(&self, id: usize) -> Result<usize, OrcaError> {
        self.obstacles
            .vertex(id)
            .map(|v| v.next)
            .ok_or(OrcaError::UnknownObstacleVertex(id))
    }

    /// Id of the vertex before `id` in its polygon.
    pub fn prev_obstacle_vertex_no(&self, id: usize) -> Result<usize, OrcaError> {
        self.obstacles
            .vertex(id)
            .map(|v| v.prev)
            .ok_or(OrcaError::UnknownObstacleVertex(id))
    }

    /// RVO2's `queryVisibility`: can a disc of `radius` go straight from `p1`
    /// to `p2` without crossing a (processed) obstacle?
    pub fn query_visibility(&self, p1: Vec2, p2: Vec2, radius: f64) -> bool {
        self.obstacles.query_visibility(p1, p2, radius)
    }
}

/// Getter and validated setter for one vector field of an agent.
macro_rules! vec_accessors {
    ($get:ident, $set:ident, $field:ident) => {
        impl RvoSimulator {
            #[doc = concat!("Agent `id`'s ", stringify!($field), ".")]
            pub fn $get(&self, id: usize) -> Result<Vec2, OrcaError> {
                Ok(self.agent(id)?.$field)
            }
            #[doc = concat!("Sets agent `id`'s ", stringify!($field), " (must be finite).")]
            pub fn $set(&mut self, id: usize, value: Vec2) -> Result<(), OrcaError> {
                check_vec(stringify!($field), value)?;
                self.agent_mut(id)?.$field = value;
                Ok(())
            }
        }
    };
}

/// Getter and validated setter for one scalar field of an agent.
macro_rules! scalar_accessors {
    ($get:ident, $set:ident, $field:ident, $check:expr) => {
        impl RvoSimulator {
            #[doc = concat!("Agent `id`'s ", stringify!($field), ".")]
            pub fn $get(&self, id: usize) -> Result<f64, OrcaError> {
                Ok(self.agent(id)?.$field)
            }
            #[doc = concat!("Sets agent `id`'s ", stringify!($field), ".")]
            pub fn $set(&mut self, id: usize, value: f64) -> Result<(), OrcaError> {
                let check: fn(&'static str, f64) -> Result<(), OrcaError> = $check;
                check(stringify!($field), value)?;
                self.agent_mut(id)?.$field = value;
                Ok(())
            }
        }
    };
}

fn check_neighbor_dist(field: &'static str, v: f64) -> Result<(), OrcaError> {
    if v.is_nan() || v < 0.0 {
        Err(invalid(field, v, "must be >= 0"))
    } else {
        Ok(())
    }
}

vec_accessors!(agent_position, set_agent_position, position);
vec_accessors!(agent_velocity, set_agent_velocity, velocity);
vec_accessors!(agent_pref_velocity, set_agent_pref_velocity, pref_velocity);
scalar_accessors!(agent_radius, set_agent_radius, radius, check_non_negative);
scalar_accessors!(
    agent_max_speed,
    set_agent_max_speed,
    max_speed,
    check_non_negative
);
scalar_accessors!(
    agent_neighbor_dist,
    set_agent_neighbor_dist,
    neighbor_dist,
    check_neighbor_dist
);
scalar_accessors!(
    agent_time_horizon,
    set_agent_time_horizon,
    time_horizon,
    check_positive
);
scalar_accessors!(
    agent_time_horizon_obst,
    set_agent_time_horizon_obst,
    time_horizon_obst,
    check_positive
);

impl RvoSimulator {
    /// Agent `id`'s max_neighbors.
    pub fn agent_max_neighbors(&self, id: usize) -> Result<usize, OrcaError> {
        Ok(self.agent(id)?.max_neighbors)
    }

    /// Sets agent `id`'s max_neighbors.
    pub fn set_agent_max_neighbors(&mut self, id: usize, value: usize) -> Result<(), OrcaError> {
        self.agent_mut(id)?.max_neighbors = value;
        Ok(())
    }
}

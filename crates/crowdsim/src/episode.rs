//! One episode: the robot, the ORCA humans, the step and its bookkeeping.
//!
//! Step semantics (CrowdNav's order, docs/design.md "Step semantics"):
//! 1. every human computes its ORCA velocity from the pre-step state
//!    (humans see each other; the robot only when `robot_visible`);
//! 2. the robot's command gives its velocity and heading;
//! 3. the swept test over the step: per human, the closest approach of the
//!    relative motion minus both radii (dmin = the minimum); robot vs obstacles;
//! 4. all agents move together; the clock advances;
//! 5. success = robot within its radius of the goal, timeout = clock at the
//!    limit; the reward rule takes the first match.

use std::sync::Mutex;

use crate::collision::{swept_separation, ObstacleGeometry};
use crate::config::EnvConfig;
use crate::error::{ConfigError, CrowdError};
use crate::observation::{self, HumanOrder};
use crate::orca::{self, AgentState, Obstacles, OrcaScratch};
use crate::reward::{Event, RewardParams, Transition};
use crate::robot::{Motion, RobotModel, RobotState, HEADING_MIN_SPEED};
use crate::scenario::{self, HumanState, Layout};
use crate::Vec2;

/// Slack on the clock comparison so that k·Δt reaching the limit is not
/// lost to rounding (e.g. 0.1·250).
pub const TIME_EPS: f64 = 1e-9;

/// Everything derived once from the config and shared by all episodes.
#[derive(Debug)]
pub struct World {
    pub config: EnvConfig,
    pub robot_model: RobotModel,
    pub reward: RewardParams,
    pub geometry: ObstacleGeometry,
    pub obstacles: Obstacles,
    pub human_dim: usize,
}

impl World {
    /// Validate the config and prepare the shared geometry.
    pub fn new(config: EnvConfig) -> Result<World, ConfigError> {
        config.validate()?;
        let obstacles =
            Obstacles::from_polygons(&config.obstacle_polygons()).map_err(|e| ConfigError {
                field: "obstacles".into(),
                message: e.to_string(),
            })?;
        Ok(World {
            robot_model: RobotModel::new(&config),
            reward: RewardParams::from_config(&config),
            geometry: ObstacleGeometry::new(&config.obstacles),
            human_dim: config.human_dim(),
            obstacles,
            config,
        })
    }

    /// Has the episode clock reached the limit after `steps` steps?
    #[inline]
    pub fn timed_out(&self, steps: u32) -> bool {
        let c = &self.config;
        steps as f64 * c.time_step >= c.time_limit - c.timeout_margin - TIME_EPS
    }

    /// CrowdNav's preferred velocity toward a goal: v_pref along the offset
    /// when farther than `goal_slowdown_dist`, else the offset itself.
    #[inline]
    pub fn pref_velocity(&self, position: Vec2, goal: Vec2, v_pref: f64) -> Vec2 {
        let offset = goal - position;
        let dist = offset.norm();
        if dist > self.config.goal_slowdown_dist {
            offset * (v_pref / dist)
        } else {
            offset
        }
    }

    /// An ORCA agent with the config's human ORCA parameters.
    pub(crate) fn orca_agent(
        &self,
        position: Vec2,
        velocity: Vec2,
        pref: Vec2,
        radius: f64,
        max_speed: f64,
    ) -> AgentState {
        let c = &self.config;
        AgentState {
            position,
            velocity,
            pref_velocity: pref,
            radius,
            max_speed,
            neighbor_dist: c.human_neighbor_dist,
            max_neighbors: c.human_max_neighbors,
            time_horizon: c.human_time_horizon,
            time_horizon_obst: c.human_time_horizon_obst,
        }
    }

    /// The humans' ORCA velocities for the next step, from the current state.
    /// `agents` and `orca` are scratch; `out` gets one velocity per human.
    pub fn human_velocities(
        &self,
        robot: &RobotState,
        humans: &[HumanState],
        agents: &mut Vec<AgentState>,
        orca_scratch: &mut OrcaScratch,
        out: &mut [Vec2],
    ) {
        let c = &self.config;
        let pad = c.orca_radius_padding + c.human_safety_space;
        agents.clear();
        for h in humans {
            let pref = self.pref_velocity(h.position, h.goal, h.v_pref);
            agents.push(self.orca_agent(h.position, h.velocity, pref, h.radius + pad, h.v_pref));
        }
        if c.robot_visible {
            // CrowdNav: the robot enters each human's ORCA with its current
            // velocity and a zero preferred velocity.
            agents.push(self.orca_agent(
                robot.position,
                robot.velocity,
                Vec2::zeros(),
                robot.radius + pad,
                robot.v_pref,
            ));
        }
        for (i, v) in out.iter_mut().enumerate().take(humans.len()) {
            *v = orca::compute_new_velocity(i, agents, &self.obstacles, c.time_step, orca_scratch);
        }
    }

    /// The outcome of a robot motion against human motions from `starts` to
    /// `ends`, ending the episode's step number `steps_after`. Returns
    /// (event, reward, dmin, discomfort branch).
    #[inline]
    pub fn judge(
        &self,
        robot: &RobotState,
        motion: &Motion,
        humans: &[HumanState],
        ends: &[Vec2],
        steps_after: u32,
    ) -> (Event, f64, f64, bool) {
        let mut dmin = f64::INFINITY;
        for (h, end) in humans.iter().zip(ends) {
            let d = swept_separation(
                h.position - robot.position,
                end - motion.end,
                h.radius + robot.radius,
            );
            dmin = dmin.min(d);
        }
        let hit_obstacle = self
            .geometry
            .swept_collides(robot.position, motion.end, robot.radius);
        let t = Transition {
            timeout: self.timed_out(steps_after),
            collision: dmin < 0.0 || hit_obstacle,
            success: (motion.end - robot.goal).norm() <= robot.radius,
            dmin,
        };
        let (event, reward, discomfort) = self.reward.evaluate(&t);
        (event, reward, dmin, discomfort)
    }
}

/// Whether an episode slot is live.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    NotReset,
    Running,
    Ended,
}

/// The outcome of a finished episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeRecord {
    pub env_index: usize,
    pub seed: u64,
    pub event: Event,
    /// steps · time_step when it ended.
    pub time: f64,
    /// Sum of the robot's step displacements.
    pub path_length: f64,
    /// Minimum dmin over the episode (negative after a collision).
    pub min_separation: f64,
    /// Steps whose reward came from the discomfort branch (CrowdNav's `Danger`).
    pub discomfort_steps: u32,
    pub steps: u32,
    /// Sum over steps t = 0.. of gamma^(t · time_step · robot_v_pref) · r_t.
    pub discounted_return: f64,
}

/// What one step produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepResult {
    pub event: Event,
    pub reward: f64,
    pub dmin: f64,
}

/// Scratch for lookahead (behind a mutex so lookahead can take `&self`).
#[derive(Debug, Default)]
pub struct LookaheadScratch {
    pub agents: Vec<AgentState>,
    pub orca: OrcaScratch,
    pub velocities: Vec<Vec2>,
    pub ends: Vec<Vec2>,
}

/// One environment slot: the episode state plus its reusable buffers.
#[derive(Debug)]
pub struct Episode {
    pub(crate) status: Status,
    pub(crate) seed: u64,
    pub(crate) layout: Layout,
    pub(crate) robot: RobotState,
    pub(crate) humans: Vec<HumanState>,
    /// Human positions of the previous observed frame (= current right after reset).
    pub(crate) prev_positions: Vec<Vec2>,
    pub(crate) steps: u32,
    pub(crate) path_length: f64,
    pub(crate) min_separation: f64,
    pub(crate) discomfort_steps: u32,
    pub(crate) discounted_return: f64,
    /// Autoresets done so far (indexes this env's seed stream).
    pub(crate) autoresets: u64,
    // Step scratch: sized once, reused every step.
    agents: Vec<AgentState>,
    orca: OrcaScratch,
    velocities: Vec<Vec2>,
    ends: Vec<Vec2>,
    pub(crate) look: Mutex<LookaheadScratch>,
}

impl Episode {
    pub fn new(num_humans: usize) -> Episode {
        let zero = HumanState {
            position: Vec2::zeros(),
            velocity: Vec2::zeros(),
            goal: Vec2::zeros(),
            radius: 0.0,
            v_pref: 0.0,
            theta: 0.0,
        };
        Episode {
            status: Status::NotReset,
            seed: 0,
            layout: Layout::Circle,
            robot: RobotState {
                position: Vec2::zeros(),
                velocity: Vec2::zeros(),
                theta: 0.0,
                goal: Vec2::zeros(),
                radius: 0.0,
                v_pref: 0.0,
            },
            humans: vec![zero; num_humans],
            prev_positions: vec![Vec2::zeros(); num_humans],
            steps: 0,
            path_length: 0.0,
            min_separation: f64::INFINITY,
            discomfort_steps: 0,
            discounted_return: 0.0,
            autoresets: 0,
            agents: Vec::with_capacity(num_humans + 1),
            orca: OrcaScratch::default(),
            velocities: vec![Vec2::zeros(); num_humans],
            ends: vec![Vec2::zeros(); num_humans],
            look: Mutex::new(LookaheadScratch {
                agents: Vec::with_capacity(num_humans + 1),
                orca: OrcaScratch::default(),
                velocities: vec![Vec2::zeros(); num_humans],
                ends: vec![Vec2::zeros(); num_humans],
            }),
        }
    }

    /// Start the episode of `seed` (fully determined by config and seed).
    pub fn reset(&mut self, world: &World, seed: u64) -> Result<(), CrowdError> {
        let c = &world.config;
        self.layout = scenario::generate(c, &world.geometry, seed, &mut self.humans)?;
        let start = c.robot_start_vec();
        let goal = c.robot_goal_vec();
        let to_goal = goal - start;
        self.robot = RobotState {
            position: start,
            velocity: Vec2::zeros(),
            theta: to_goal.y.atan2(to_goal.x),
            goal,
            radius: c.robot_radius,
            v_pref: c.robot_v_pref,
        };
        for (p, h) in self.prev_positions.iter_mut().zip(&self.humans) {
            *p = h.position;
        }
        self.seed = seed;
        self.status = Status::Running;
        self.steps = 0;
        self.path_length = 0.0;
        self.min_separation = f64::INFINITY;
        self.discomfort_steps = 0;
        self.discounted_return = 0.0;
        Ok(())
    }

    pub fn status(&self) -> Status {
        self.status
    }

    pub fn seed(&self) -> u64 {
        self.seed
    }

    pub fn layout(&self) -> Layout {
        self.layout
    }

    pub fn steps(&self) -> u32 {
        self.steps
    }

    pub fn robot(&self) -> &RobotState {
        &self.robot
    }

    /// Step with the robot motion of a command (`RobotModel::motion*`).
    pub fn step(&mut self, world: &World, motion: Motion) -> StepResult {
        let c = &world.config;
        let dt = c.time_step;
        world.human_velocities(
            &self.robot,
            &self.humans,
            &mut self.agents,
            &mut self.orca,
            &mut self.velocities,
        );
        for ((end, h), v) in self.ends.iter_mut().zip(&self.humans).zip(&self.velocities) {
            *end = h.position + v * dt;
        }
        let steps_after = self.steps + 1;
        let (event, reward, dmin, discomfort) =
            world.judge(&self.robot, &motion, &self.humans, &self.ends, steps_after);

        // Everyone moves together.
        self.path_length += (motion.end - self.robot.position).norm();
        self.robot.position = motion.end;
        self.robot.velocity = motion.velocity;
        self.robot.theta = motion.theta;
        for (((h, prev), v), end) in self
            .humans
            .iter_mut()
            .zip(self.prev_positions.iter_mut())
            .zip(&self.velocities)
            .zip(&self.ends)
        {
            *prev = h.position;
            h.position = *end;
            // atan2 is a large share of a step: skip it when the velocity
            // (hence the heading) did not change, the common case.
            if *v != h.velocity && v.norm() > HEADING_MIN_SPEED {
                h.theta = v.y.atan2(v.x);
            }
            h.velocity = *v;
        }

        if reward != 0.0 {
            let t = self.steps as f64;
            self.discounted_return += c.gamma.powf(t * dt * c.robot_v_pref) * reward;
        }
        self.steps = steps_after;
        self.min_separation = self.min_separation.min(dmin);
        if discomfort {
            self.discomfort_steps += 1;
        }
        if event.is_done() {
            self.status = Status::Ended;
        }
        StepResult {
            event,
            reward,
            dmin,
        }
    }

    /// The record of the episode as it stands (final once it has ended).
    pub fn record(&self, world: &World, env_index: usize, event: Event) -> EpisodeRecord {
        EpisodeRecord {
            env_index,
            seed: self.seed,
            event,
            time: self.steps as f64 * world.config.time_step,
            path_length: self.path_length,
            min_separation: self.min_separation,
            discomfort_steps: self.discomfort_steps,
            steps: self.steps,
            discounted_return: self.discounted_return,
        }
    }

    /// Write the robot's and the humans' observations.
    pub fn write_obs(&self, world: &World, robot_out: &mut [f64], humans_out: &mut [f64]) {
        self.robot.write_obs(robot_out);
        let c = &world.config;
        let order = HumanOrder::of_step(c.shuffle_humans, self.seed, self.steps, c.num_humans);
        observation::write_humans(c.observability, &self.humans, order, humans_out);
    }

    /// The hidden human states (reference results and tests only).
    pub fn oracle_humans(&self) -> &[HumanState] {
        &self.humans
    }

    /// Overwrite hidden human states (tests and hand-made situations only).
    pub fn oracle_humans_mut(&mut self) -> &mut [HumanState] {
        &mut self.humans
    }

    /// Overwrite the robot state (tests and hand-made situations only).
    pub fn oracle_robot_mut(&mut self) -> &mut RobotState {
        &mut self.robot
    }

    /// Human positions of the previous observed frame (public information).
    pub fn previous_positions(&self) -> &[Vec2] {
        &self.prev_positions
    }
}

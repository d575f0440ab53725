//! Events and the reward rule (paper eq. 1, CrowdNav's order: first match wins).

use serde::{Deserialize, Serialize};

use crate::config::EnvConfig;

/// Outcome of a step (`u8` codes are the contract: docs/interfaces.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum Event {
    Running = 0,
    Success = 1,
    Collision = 2,
    Timeout = 3,
}

impl Event {
    pub fn as_u8(self) -> u8 {
        self as u8
    }

    /// Success or collision: a true end of the episode (gymnasium `terminated`).
    pub fn is_terminal(self) -> bool {
        matches!(self, Event::Success | Event::Collision)
    }

    /// Any end (terminal or timeout).
    pub fn is_done(self) -> bool {
        self != Event::Running
    }
}

/// The facts of one transition that the reward depends on.
#[derive(Clone, Copy, Debug)]
pub struct Transition {
    /// The episode clock reached the limit with this step.
    pub timeout: bool,
    /// The robot touched a human or an obstacle during the step.
    pub collision: bool,
    /// The robot ended the step within its radius of the goal.
    pub success: bool,
    /// Closest boundary distance to any human over the step (inf without humans).
    pub dmin: f64,
}

/// Reward parameters, copied out of the config for the hot path.
#[derive(Clone, Copy, Debug)]
pub struct RewardParams {
    pub success_reward: f64,
    pub collision_penalty: f64,
    pub discomfort_dist: f64,
    /// `discomfort_penalty_factor`, times `time_step` when CrowdNav's scaling is on.
    pub discomfort_scale: f64,
}

impl RewardParams {
    pub fn from_config(c: &EnvConfig) -> RewardParams {
        let scale = if c.discomfort_scale_by_time_step {
            c.discomfort_penalty_factor * c.time_step
        } else {
            c.discomfort_penalty_factor
        };
        RewardParams {
            success_reward: c.success_reward,
            collision_penalty: c.collision_penalty,
            discomfort_dist: c.discomfort_dist,
            discomfort_scale: scale,
        }
    }

    /// (event, reward, discomfort branch taken). First match wins: timeout 0,
    /// collision penalty, success reward, discomfort (dmin - d)·scale, else 0.
    pub fn evaluate(&self, t: &Transition) -> (Event, f64, bool) {
        if t.timeout {
            (Event::Timeout, 0.0, false)
        } else if t.collision {
            (Event::Collision, self.collision_penalty, false)
        } else if t.success {
            (Event::Success, self.success_reward, false)
        } else if t.dmin < self.discomfort_dist {
            (
                Event::Running,
                (t.dmin - self.discomfort_dist) * self.discomfort_scale,
                true,
            )
        } else {
            (Event::Running, 0.0, false)
        }
    }
}

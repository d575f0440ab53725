//! Robot state, kinematics and CrowdNav's 81-action discrete space.

use crate::config::{EnvConfig, Kinematics};
use crate::Vec2;

/// Speeds and headings of the discrete space (CrowdNav's `build_action_space`).
pub const SPEED_SAMPLES: usize = 5;
pub const ROTATION_SAMPLES: usize = 16;
/// Stop + 16 headings x 5 speeds.
pub const NUM_DISCRETE_ACTIONS: usize = 1 + SPEED_SAMPLES * ROTATION_SAMPLES;

/// Speeds below this leave a body's orientation unchanged (its direction would be noise).
pub const HEADING_MIN_SPEED: f64 = 1e-6;

/// A robot command in the config's kinematics.
/// Holonomic: `(a, b) = (vx, vy)`; unicycle: `(a, b) = (v, rotation)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    pub a: f64,
    pub b: f64,
}

/// The robot's full state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotState {
    pub position: Vec2,
    pub velocity: Vec2,
    /// Heading in (-pi, pi]: unicycle heading, or for holonomic robots the
    /// direction of the last non-zero velocity (initially facing the goal).
    pub theta: f64,
    pub goal: Vec2,
    pub radius: f64,
    pub v_pref: f64,
}

impl RobotState {
    /// `[px, py, vx, vy, theta, gx, gy, radius, v_pref]`.
    pub fn write_obs(&self, out: &mut [f64]) {
        out[0] = self.position.x;
        out[1] = self.position.y;
        out[2] = self.velocity.x;
        out[3] = self.velocity.y;
        out[4] = self.theta;
        out[5] = self.goal.x;
        out[6] = self.goal.y;
        out[7] = self.radius;
        out[8] = self.v_pref;
    }
}

/// The motion one command produces from a state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion {
    pub velocity: Vec2,
    pub theta: f64,
    pub end: Vec2,
}

/// Wrap an angle to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let w = a.sin().atan2(a.cos());
    if w == -std::f64::consts::PI {
        std::f64::consts::PI
    } else {
        w
    }
}

/// The heading a holonomic velocity command gives (None when too slow to have one).
#[inline]
fn holonomic_heading(cmd: Command) -> Option<f64> {
    if cmd.a.hypot(cmd.b) > HEADING_MIN_SPEED {
        Some(cmd.b.atan2(cmd.a))
    } else {
        None
    }
}

/// Kinematics of the configured robot (copied out of the config).
#[derive(Clone, Debug)]
pub struct RobotModel {
    pub kinematics: Kinematics,
    pub v_pref: f64,
    pub rotation_limit: f64,
    pub time_step: f64,
    discrete: Vec<Command>,
    /// Holonomic: the heading each discrete command sets (None = keeps the
    /// current one), cached so lookahead's 81 candidates skip atan2.
    discrete_heading: Vec<Option<f64>>,
}

/// The `i`-th of `n` evenly spaced values from `lo` to `hi` inclusive (numpy linspace).
fn linspace(lo: f64, hi: f64, n: usize, i: usize) -> f64 {
    if i + 1 == n {
        hi
    } else {
        lo + (hi - lo) / (n - 1) as f64 * i as f64
    }
}

impl RobotModel {
    pub fn new(c: &EnvConfig) -> RobotModel {
        let e = std::f64::consts::E;
        let speeds: Vec<f64> = (0..SPEED_SAMPLES)
            .map(|i| {
                ((((i + 1) as f64) / SPEED_SAMPLES as f64).exp() - 1.0) / (e - 1.0) * c.robot_v_pref
            })
            .collect();
        let mut discrete = Vec::with_capacity(NUM_DISCRETE_ACTIONS);
        discrete.push(Command { a: 0.0, b: 0.0 });
        for r in 0..ROTATION_SAMPLES {
            for &s in &speeds {
                discrete.push(match c.kinematics {
                    Kinematics::Holonomic => {
                        let h = r as f64 * (2.0 * std::f64::consts::PI / ROTATION_SAMPLES as f64);
                        Command {
                            a: s * h.cos(),
                            b: s * h.sin(),
                        }
                    }
                    Kinematics::Unicycle => Command {
                        a: s,
                        b: linspace(-c.rotation_limit, c.rotation_limit, ROTATION_SAMPLES, r),
                    },
                });
            }
        }
        let discrete_heading = discrete.iter().map(|&cmd| holonomic_heading(cmd)).collect();
        RobotModel {
            discrete_heading,
            kinematics: c.kinematics,
            v_pref: c.robot_v_pref,
            rotation_limit: c.rotation_limit,
            time_step: c.time_step,
            discrete,
        }
    }

    /// The 81 discrete commands in CrowdNav's order.
    pub fn discrete_commands(&self) -> &[Command] {
        &self.discrete
    }

    /// Clip a continuous command to the robot's limits: holonomic speed <= v_pref;
    /// unicycle |v| <= v_pref and |rotation| <= rotation_limit.
    pub fn clip(&self, cmd: Command) -> Command {
        match self.kinematics {
            Kinematics::Holonomic => {
                let speed = cmd.a.hypot(cmd.b);
                if speed > self.v_pref {
                    let k = self.v_pref / speed;
                    Command {
                        a: cmd.a * k,
                        b: cmd.b * k,
                    }
                } else {
                    cmd
                }
            }
            Kinematics::Unicycle => Command {
                a: cmd.a.clamp(-self.v_pref, self.v_pref),
                b: cmd.b.clamp(-self.rotation_limit, self.rotation_limit),
            },
        }
    }

    /// The motion of discrete action `index` (< 81): the same as
    /// `motion(state, discrete_commands()[index])`, bit for bit.
    #[inline]
    pub fn motion_discrete(&self, state: &RobotState, index: usize) -> Motion {
        let cmd = self.discrete[index];
        match self.kinematics {
            Kinematics::Holonomic => {
                let velocity = Vec2::new(cmd.a, cmd.b);
                Motion {
                    velocity,
                    theta: self.discrete_heading[index].unwrap_or(state.theta),
                    end: state.position + velocity * self.time_step,
                }
            }
            Kinematics::Unicycle => self.motion(state, cmd),
        }
    }

    /// The motion of `cmd` (already clipped) from `state` over one time step.
    #[inline]
    pub fn motion(&self, state: &RobotState, cmd: Command) -> Motion {
        let (velocity, theta) = match self.kinematics {
            Kinematics::Holonomic => {
                let theta = holonomic_heading(cmd).unwrap_or(state.theta);
                (Vec2::new(cmd.a, cmd.b), theta)
            }
            Kinematics::Unicycle => {
                // CrowdNav: theta += rotation, then move along the new heading.
                let theta = wrap_angle(state.theta + cmd.b);
                (Vec2::new(cmd.a * theta.cos(), cmd.a * theta.sin()), theta)
            }
        };
        Motion {
            velocity,
            theta,
            end: state.position + velocity * self.time_step,
        }
    }
}

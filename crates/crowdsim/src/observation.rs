//! What the robot observes of the humans.
//!
//! Partial (the paper): `[px, py, theta, radius]`, no velocity, goal or
//! v_pref. Full (CrowdNav): `[px, py, vx, vy, radius]`. These writers are the
//! only place human state becomes an observation, so partial mode cannot leak
//! a velocity through the observation path.

use crate::config::Observability;
use crate::scenario::HumanState;
use crate::Vec2;

/// Write one human's observation (`out.len()` = `obs.human_dim()`).
#[inline]
pub fn write_human(obs: Observability, h: &HumanState, out: &mut [f64]) {
    match obs {
        Observability::Partial => {
            out[0] = h.position.x;
            out[1] = h.position.y;
            out[2] = h.theta;
            out[3] = h.radius;
        }
        Observability::Full => {
            out[0] = h.position.x;
            out[1] = h.position.y;
            out[2] = h.velocity.x;
            out[3] = h.velocity.y;
            out[4] = h.radius;
        }
    }
}

/// Write every human's observation, row-major (`out.len()` = H * human_dim).
pub fn write_humans(obs: Observability, humans: &[HumanState], out: &mut [f64]) {
    let d = obs.human_dim();
    for (h, row) in humans.iter().zip(out.chunks_exact_mut(d)) {
        write_human(obs, h, row);
    }
}

/// Write a predicted human observation from an observed one: position
/// `position`, estimated velocity `velocity` (shown only in full mode),
/// orientation = direction of the estimate when it moves, else `theta`.
#[inline]
pub fn write_predicted(
    obs: Observability,
    position: Vec2,
    velocity: Vec2,
    theta: f64,
    radius: f64,
    out: &mut [f64],
) {
    let h = HumanState {
        position,
        velocity,
        goal: Vec2::zeros(),
        radius,
        v_pref: 0.0,
        theta: if velocity.norm() > crate::robot::HEADING_MIN_SPEED {
            velocity.y.atan2(velocity.x)
        } else {
            theta
        },
    };
    write_human(obs, &h, out);
}

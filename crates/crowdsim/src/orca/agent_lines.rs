//! Agent-agent ORCA lines (RVO2's `Agent::computeNewVelocity`, agent part).

use super::{det, AgentState, Line};
use crate::Vec2;

/// The ORCA line that agent `a` (index `a_index`) gets from neighbour `b`
/// (index `b_index`); `a` takes half of the avoidance (point = vel_a + u/2).
///
/// `inv_time_horizon` is `1 / a.time_horizon`; `inv_time_step` is
/// `1 / time_step`, used instead of the horizon when the agents already
/// overlap so the overlap is resolved within one step.
#[inline]
pub fn agent_line(
    a: &AgentState,
    a_index: usize,
    b: &AgentState,
    b_index: usize,
    inv_time_horizon: f64,
    inv_time_step: f64,
) -> Line {
    let relative_position = b.position - a.position;
    let relative_velocity = a.velocity - b.velocity;
    let dist_sq = relative_position.norm_squared();
    let combined_radius = a.radius + b.radius;
    let combined_radius_sq = combined_radius * combined_radius;

    let direction;
    let u;

    if dist_sq > combined_radius_sq {
        // No collision. w: from the cut-off centre to the relative velocity.
        let w = relative_velocity - inv_time_horizon * relative_position;
        let w_length_sq = w.norm_squared();
        let dot_product1 = w.dot(&relative_position);

        if dot_product1 < 0.0 && dot_product1 * dot_product1 > combined_radius_sq * w_length_sq {
            // Project on the cut-off circle.
            let w_length = w_length_sq.sqrt();
            let unit_w = w / w_length;
            direction = Vec2::new(unit_w.y, -unit_w.x);
            u = (combined_radius * inv_time_horizon - w_length) * unit_w;
        } else {
            // Project on a leg.
            let leg = (dist_sq - combined_radius_sq).sqrt();
            let (px, py) = (relative_position.x, relative_position.y);
            direction = if det(relative_position, w) > 0.0 {
                // Left leg.
                Vec2::new(
                    px * leg - py * combined_radius,
                    px * combined_radius + py * leg,
                ) / dist_sq
            } else {
                // Right leg.
                -Vec2::new(
                    px * leg + py * combined_radius,
                    -px * combined_radius + py * leg,
                ) / dist_sq
            };
            let dot_product2 = relative_velocity.dot(&direction);
            u = dot_product2 * direction - relative_velocity;
        }
    } else {
        // Collision: project on the cut-off circle of the time step.
        let w = relative_velocity - inv_time_step * relative_position;
        let w_length = w.norm();
        let unit_w = if w_length > 0.0 {
            w / w_length
        } else {
            overlap_fallback_direction(relative_position, a_index, b_index)
        };
        direction = Vec2::new(unit_w.y, -unit_w.x);
        u = (combined_radius * inv_time_step - w_length) * unit_w;
    }

    Line {
        point: a.velocity + 0.5 * u,
        direction,
    }
}

/// RVO2 divides by |w| = 0 here. We push the relative velocity straight away
/// from the neighbour (w-hat = -p-hat); if the agents coincide exactly, along
/// +x for the lower index and -x for the higher one, so both agents of the pair
/// pick opposite directions and stay reciprocal.
#[cold]
fn overlap_fallback_direction(relative_position: Vec2, a_index: usize, b_index: usize) -> Vec2 {
    let dist = relative_position.norm();
    if dist > 0.0 {
        -relative_position / dist
    } else if a_index < b_index {
        Vec2::new(1.0, 0.0)
    } else {
        Vec2::new(-1.0, 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64, y: f64) -> AgentState {
        AgentState {
            position: Vec2::new(x, y),
            velocity: Vec2::zeros(),
            pref_velocity: Vec2::zeros(),
            radius: 0.5,
            max_speed: 1.0,
            neighbor_dist: 5.0,
            max_neighbors: 5,
            time_horizon: 2.0,
            time_horizon_obst: 2.0,
        }
    }

    #[test]
    fn coincident_agents_get_opposite_finite_lines() {
        let (a, b) = (at(1.0, 1.0), at(1.0, 1.0));
        let la = agent_line(&a, 0, &b, 1, 0.5, 4.0);
        let lb = agent_line(&b, 1, &a, 0, 0.5, 4.0);
        assert!(la
            .point
            .iter()
            .chain(la.direction.iter())
            .all(|x| x.is_finite()));
        // u = r / dt along +x for the lower index: point = u / 2 = (2, 0).
        assert_eq!(la.point, Vec2::new(2.0, 0.0));
        assert_eq!(lb.point, Vec2::new(-2.0, 0.0));
        assert_eq!(la.direction, -lb.direction);
    }

    #[test]
    fn cut_off_circle_case_matches_the_formula() {
        // Both at rest, 3 apart, r = 1, tau = 2: w = -p / tau, projected on the
        // cut-off circle; u = (r/tau - |w|) w-hat = (0.5 - 1.5) * (-1, 0) = (1, 0),
        // so A may approach B at up to u/2: the line v.x <= 0.5.
        let (a, b) = (at(0.0, 0.0), at(3.0, 0.0));
        let l = agent_line(&a, 0, &b, 1, 0.5, 4.0);
        assert!((l.point - Vec2::new(0.5, 0.0)).norm() < 1e-15);
        assert!((l.direction - Vec2::new(0.0, 1.0)).norm() < 1e-15);
    }
}

//! Obstacle ORCA lines (RVO2's `Agent::computeNewVelocity`, obstacle part).
//! The agent takes full responsibility; these lines are never relaxed.

use super::obstacle::Obstacles;
use super::{det, AgentState, Line, RVO_EPSILON};
use crate::Vec2;

/// Appends to `lines` the obstacle lines of `agent` for the neighbouring
/// edges `neighbors` ((distance², first vertex id), RVO2's order).
pub fn obstacle_lines(
    agent: &AgentState,
    obstacles: &Obstacles,
    neighbors: &[(f64, usize)],
    lines: &mut Vec<Line>,
) {
    let verts = obstacles.vertices();
    let inv_time_horizon_obst = 1.0 / agent.time_horizon_obst;
    let radius = agent.radius;
    let radius_sq = radius * radius;
    let position = agent.position;
    let velocity = agent.velocity;

    for &(_, first) in neighbors {
        let mut id1 = first;
        let mut id2 = verts[id1].next;

        let relative_position1 = verts[id1].point - position;
        let relative_position2 = verts[id2].point - position;

        // Skip the edge if earlier obstacle lines already cover both of its
        // cut-off centres.
        let already_covered = lines.iter().any(|l| {
            det(
                inv_time_horizon_obst * relative_position1 - l.point,
                l.direction,
            ) - inv_time_horizon_obst * radius
                >= -RVO_EPSILON
                && det(
                    inv_time_horizon_obst * relative_position2 - l.point,
                    l.direction,
                ) - inv_time_horizon_obst * radius
                    >= -RVO_EPSILON
        });
        if already_covered {
            continue;
        }

        // Collisions with the vertices or the segment.
        let dist_sq1 = relative_position1.norm_squared();
        let dist_sq2 = relative_position2.norm_squared();
        let obstacle_vector = verts[id2].point - verts[id1].point;
        let s = (-relative_position1).dot(&obstacle_vector) / obstacle_vector.norm_squared();
        let dist_sq_line = (-relative_position1 - s * obstacle_vector).norm_squared();

        if s < 0.0 && dist_sq1 <= radius_sq {
            // Collision with the left vertex; ignored if non-convex.
            if verts[id1].is_convex {
                lines.push(Line {
                    point: Vec2::zeros(),
                    direction: perp_unit(relative_position1),
                });
            }
            continue;
        } else if s > 1.0 && dist_sq2 <= radius_sq {
            // Collision with the right vertex; ignored if non-convex or if the
            // neighbouring edge takes care of it.
            if verts[id2].is_convex && det(relative_position2, verts[id2].unit_dir) >= 0.0 {
                lines.push(Line {
                    point: Vec2::zeros(),
                    direction: perp_unit(relative_position2),
                });
            }
            continue;
        } else if (0.0..=1.0).contains(&s) && dist_sq_line <= radius_sq {
            // Collision with the segment. (RVO2 has s < 1 here; at s == 1
            // exactly it would take sqrt of a negative number below.)
            lines.push(Line {
                point: Vec2::zeros(),
                direction: -verts[id1].unit_dir,
            });
            continue;
        }

        // No collision: compute the legs. Seen obliquely, both legs can come
        // from one vertex; at a non-convex vertex a leg extends the cut-off line.
        let left_leg_direction;
        let right_leg_direction;

        if s < 0.0 && dist_sq_line <= radius_sq {
            // Oblique view: the left vertex defines the velocity obstacle.
            if !verts[id1].is_convex {
                continue;
            }
            id2 = id1;
            (left_leg_direction, right_leg_direction) =
                both_legs(relative_position1, dist_sq1, radius, radius_sq);
        } else if s > 1.0 && dist_sq_line <= radius_sq {
            // Oblique view: the right vertex defines the velocity obstacle.
            if !verts[id2].is_convex {
                continue;
            }
            id1 = id2;
            (left_leg_direction, right_leg_direction) =
                both_legs(relative_position2, dist_sq2, radius, radius_sq);
        } else {
            // The usual situation.
            left_leg_direction = if verts[id1].is_convex {
                both_legs(relative_position1, dist_sq1, radius, radius_sq).0
            } else {
                -verts[id1].unit_dir
            };
            right_leg_direction = if verts[id2].is_convex {
                both_legs(relative_position2, dist_sq2, radius, radius_sq).1
            } else {
                verts[id1].unit_dir
            };
        }
        let mut left_leg_direction = left_leg_direction;
        let mut right_leg_direction = right_leg_direction;

        // A leg may not point into the neighbouring edge at a convex vertex:
        // then take that edge's direction ("foreign" leg, adds no line).
        let left_neighbor = verts[id1].prev;
        let mut is_left_leg_foreign = false;
        let mut is_right_leg_foreign = false;
        if verts[id1].is_convex && det(left_leg_direction, -verts[left_neighbor].unit_dir) >= 0.0 {
            left_leg_direction = -verts[left_neighbor].unit_dir;
            is_left_leg_foreign = true;
        }
        if verts[id2].is_convex && det(right_leg_direction, verts[id2].unit_dir) <= 0.0 {
            right_leg_direction = verts[id2].unit_dir;
            is_right_leg_foreign = true;
        }

        // Cut-off centres.
        let left_cutoff = inv_time_horizon_obst * (verts[id1].point - position);
        let right_cutoff = inv_time_horizon_obst * (verts[id2].point - position);
        let cutoff_vec = right_cutoff - left_cutoff;
        let same_vertex = id1 == id2;

        // Project the current velocity on the velocity obstacle.
        let t = if same_vertex {
            0.5
        } else {
            (velocity - left_cutoff).dot(&cutoff_vec) / cutoff_vec.norm_squared()
        };
        let t_left = (velocity - left_cutoff).dot(&left_leg_direction);
        let t_right = (velocity - right_cutoff).dot(&right_leg_direction);

        if (t < 0.0 && t_left < 0.0) || (same_vertex && t_left < 0.0 && t_right < 0.0) {
            // Left cut-off circle.
            let unit_w = (velocity - left_cutoff).normalize();
            lines.push(Line {
                direction: Vec2::new(unit_w.y, -unit_w.x),
                point: left_cutoff + radius * inv_time_horizon_obst * unit_w,
            });
            continue;
        } else if t > 1.0 && t_right < 0.0 {
            // Right cut-off circle.
            let unit_w = (velocity - right_cutoff).normalize();
            lines.push(Line {
                direction: Vec2::new(unit_w.y, -unit_w.x),
                point: right_cutoff + radius * inv_time_horizon_obst * unit_w,
            });
            continue;
        }

        // Otherwise the nearest of the cut-off segment and the two legs.
        let dist_sq_cutoff = if !(0.0..=1.0).contains(&t) || same_vertex {
            f64::INFINITY
        } else {
            (velocity - (left_cutoff + t * cutoff_vec)).norm_squared()
        };
        let dist_sq_left = if t_left < 0.0 {
            f64::INFINITY
        } else {
            (velocity - (left_cutoff + t_left * left_leg_direction)).norm_squared()
        };
        let dist_sq_right = if t_right < 0.0 {
            f64::INFINITY
        } else {
            (velocity - (right_cutoff + t_right * right_leg_direction)).norm_squared()
        };

        let (direction, base) = if dist_sq_cutoff <= dist_sq_left && dist_sq_cutoff <= dist_sq_right
        {
            (-verts[id1].unit_dir, left_cutoff)
        } else if dist_sq_left <= dist_sq_right {
            if is_left_leg_foreign {
                continue;
            }
            (left_leg_direction, left_cutoff)
        } else {
            if is_right_leg_foreign {
                continue;
            }
            (-right_leg_direction, right_cutoff)
        };
        lines.push(Line {
            direction,
            point: base + radius * inv_time_horizon_obst * Vec2::new(-direction.y, direction.x),
        });
    }
}

/// Unit vector of (-p.y, p.x). `hypot`, not `norm`: for an agent within
/// ~1e-154 of a vertex the squares underflow to 0 and RVO2's division gives
/// inf/NaN (found by tests/python/test_fuzz.py); p itself is never 0 here.
#[inline]
fn perp_unit(p: Vec2) -> Vec2 {
    Vec2::new(-p.y, p.x) / p.x.hypot(p.y)
}

/// The left and right leg directions of a vertex at relative position `p`
/// (|p|² = `dist_sq` > radius²).
#[inline]
fn both_legs(p: Vec2, dist_sq: f64, radius: f64, radius_sq: f64) -> (Vec2, Vec2) {
    // Clamped: rounding may put a boundary case a hair below zero.
    let leg = (dist_sq - radius_sq).max(0.0).sqrt();
    let left = Vec2::new(p.x * leg - p.y * radius, p.x * radius + p.y * leg) / dist_sq;
    let right = Vec2::new(p.x * leg + p.y * radius, -p.x * radius + p.y * leg) / dist_sq;
    (left, right)
}

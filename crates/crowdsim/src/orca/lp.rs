//! RVO2's linear programs in velocity space (van den Berg et al. 2009, §5).
//!
//! A [`Line`] is satisfied by `v` when `det(direction, point - v) <= 0`.
//! The three programs are ports of RVO2's `linearProgram1/2/3`, step for step,
//! so that the same branch is taken on the same input (float64 instead of
//! float32).

use super::{det, Line, RVO_EPSILON};
use crate::Vec2;

/// Solves the one-dimensional program on line `line_no`: the point of that
/// line inside the disc of radius `radius` and left of every earlier line
/// that is best for `opt_velocity` (closest to it, or farthest along it in
/// direction mode). Returns `None` when that part of the line is empty.
pub fn linear_program1(
    lines: &[Line],
    line_no: usize,
    radius: f64,
    opt_velocity: Vec2,
    direction_opt: bool,
) -> Option<Vec2> {
    let line = &lines[line_no];
    let dot_product = line.point.dot(&line.direction);
    let discriminant = dot_product * dot_product + radius * radius - line.point.norm_squared();

    if discriminant < 0.0 {
        // The max-speed disc lies entirely outside this line.
        return None;
    }

    let sqrt_discriminant = discriminant.sqrt();
    let mut t_left = -dot_product - sqrt_discriminant;
    let mut t_right = -dot_product + sqrt_discriminant;

    for other in &lines[..line_no] {
        let denominator = det(line.direction, other.direction);
        let numerator = det(other.direction, line.point - other.point);

        if denominator.abs() <= RVO_EPSILON {
            // (Almost) parallel: either all of line `line_no` is on the
            // permitted side of `other`, or none of it is.
            if numerator < 0.0 {
                return None;
            }
            continue;
        }

        let t = numerator / denominator;
        if denominator >= 0.0 {
            // `other` bounds line `line_no` on the right.
            t_right = t_right.min(t);
        } else {
            // `other` bounds line `line_no` on the left.
            t_left = t_left.max(t);
        }

        if t_left > t_right {
            return None;
        }
    }

    let t = if direction_opt {
        if opt_velocity.dot(&line.direction) > 0.0 {
            t_right
        } else {
            t_left
        }
    } else {
        let t = line.direction.dot(&(opt_velocity - line.point));
        if t < t_left {
            t_left
        } else if t > t_right {
            t_right
        } else {
            t
        }
    };
    Some(line.point + t * line.direction)
}

/// Solves the two-dimensional program: the velocity inside the disc of radius
/// `radius` satisfying every line that is closest to `opt_velocity` (or, in
/// direction mode with a unit `opt_velocity`, farthest along it).
///
/// `result` receives the solution. Returns `lines.len()` on success, else the
/// index of the first line that could not be satisfied; `result` then holds the
/// solution for the lines before it.
pub fn linear_program2(
    lines: &[Line],
    radius: f64,
    opt_velocity: Vec2,
    direction_opt: bool,
    result: &mut Vec2,
) -> usize {
    *result = if direction_opt {
        // The optimisation direction is a unit vector here.
        opt_velocity * radius
    } else if opt_velocity.norm_squared() > radius * radius {
        opt_velocity * (radius / opt_velocity.norm())
    } else {
        opt_velocity
    };

    for i in 0..lines.len() {
        if det(lines[i].direction, lines[i].point - *result) > 0.0 {
            // The current result violates line i: re-optimise on line i.
            match linear_program1(lines, i, radius, opt_velocity, direction_opt) {
                Some(v) => *result = v,
                None => return i,
            }
        }
    }
    lines.len()
}

/// Called when [`linear_program2`] failed at `begin_line`: finds the velocity
/// that minimises the largest violation of the agent lines (those from
/// `num_obst_lines` on) while keeping every obstacle line (the first
/// `num_obst_lines`, never relaxed). `projected` is scratch space.
pub fn linear_program3(
    lines: &[Line],
    num_obst_lines: usize,
    begin_line: usize,
    radius: f64,
    result: &mut Vec2,
    projected: &mut Vec<Line>,
) {
    let mut distance = 0.0;

    for i in begin_line..lines.len() {
        let line_i = lines[i];
        if det(line_i.direction, line_i.point - *result) <= distance {
            continue;
        }
        // The result violates line i by more than the current worst violation.
        projected.clear();
        projected.extend_from_slice(&lines[..num_obst_lines]);

        // The agent lines before i (none when i itself is an obstacle line).
        let earlier_agent_lines = if i > num_obst_lines {
            &lines[num_obst_lines..i]
        } else {
            &[]
        };
        for line_j in earlier_agent_lines {
            let determinant = det(line_i.direction, line_j.direction);
            let point = if determinant.abs() <= RVO_EPSILON {
                if line_i.direction.dot(&line_j.direction) > 0.0 {
                    // Parallel and pointing the same way: no new constraint.
                    continue;
                }
                // Antiparallel: the line midway between them.
                0.5 * (line_i.point + line_j.point)
            } else {
                line_i.point
                    + (det(line_j.direction, line_i.point - line_j.point) / determinant)
                        * line_i.direction
            };
            let dir = line_j.direction - line_i.direction;
            projected.push(Line {
                point,
                direction: dir / dir.norm(),
            });
        }

        let temp_result = *result;
        let inward = Vec2::new(-line_i.direction.y, line_i.direction.x);
        if linear_program2(projected, radius, inward, true, result) < projected.len() {
            // In principle impossible (the current result is feasible); it
            // only happens through rounding, and then the old result is kept.
            *result = temp_result;
        }
        distance = det(line_i.direction, line_i.point - *result);
    }
}

//! Helpers shared by the episode-layer tests.
#![allow(dead_code)]

use crowdsim::orca::Line;
use crowdsim::robot::RobotState;
use crowdsim::scenario::HumanState;
use crowdsim::{BatchEnv, EnvConfig, Vec2};

/// A one-env batch, reset with `seed`.
pub fn single(config: EnvConfig, seed: u64) -> BatchEnv {
    let mut env = BatchEnv::new(config, 1, 1).unwrap();
    env.reset(&[seed]).unwrap();
    env
}

/// A human standing still at `p` (goal = p, so ORCA keeps it there when alone).
pub fn standing(p: Vec2, radius: f64) -> HumanState {
    HumanState {
        position: p,
        velocity: Vec2::zeros(),
        goal: p,
        radius,
        v_pref: 1.0,
        theta: 0.0,
    }
}

/// Move every human of env `index` far away (standing 10 m apart, 100 m off).
pub fn park_humans(env: &mut BatchEnv, index: usize) {
    let radius = env.config().human_radius;
    for h in 0..env.num_humans() {
        let p = Vec2::new(100.0 + 10.0 * h as f64, 100.0);
        env.oracle_set_human_state(index, h, standing(p, radius))
            .unwrap();
    }
}

/// Put env `index`'s robot at `p`, at rest, with `goal`.
pub fn place_robot(env: &mut BatchEnv, index: usize, p: Vec2, goal: Vec2) {
    let r = env.robot_state(index).unwrap();
    env.oracle_set_robot_state(
        index,
        RobotState {
            position: p,
            velocity: Vec2::zeros(),
            goal,
            ..r
        },
    )
    .unwrap();
}

/// How far over `radius` a linear program's result may lie through rounding.
///
/// linear_program1 puts a point on the circle from |p|^2 and (p.d)^2, so the
/// rounding of |v|^2 grows as eps |p|^2: negligible for ORCA's own lines. The
/// lines linear_program3 builds (`lp3`) are the obstacle lines as they are and,
/// per pair of agent lines, one through their meeting point
/// `p_i + (det(d_j, p_i - p_j) / det(d_i, d_j)) d_i`, which goes far out as the
/// two become parallel; within RVO_EPSILON (1e-5) of parallel LP3 skips a pair
/// that points the same way and takes the midpoint of an opposite one, as here.
/// RVO2 computes the same, in single precision.
pub fn speed_slack(lines: &[Line], num_obstacle_lines: usize, radius: f64, lp3: bool) -> f64 {
    let det = |a: Vec2, b: Vec2| a.x * b.y - a.y * b.x;
    let mut far: f64 = 0.0;
    if lp3 {
        far = lines.iter().map(|l| l.point.norm()).fold(0.0, f64::max);
        for (i, li) in lines.iter().enumerate().skip(num_obstacle_lines) {
            for lj in &lines[num_obstacle_lines..i] {
                let d = det(li.direction, lj.direction);
                let point = if d.abs() <= 1e-5 {
                    if li.direction.dot(&lj.direction) > 0.0 {
                        continue;
                    }
                    0.5 * (li.point + lj.point)
                } else {
                    li.point + (det(lj.direction, li.point - lj.point) / d) * li.direction
                };
                far = far.max(point.norm());
            }
        }
    }
    1e-9 * radius + 8.0 * f64::EPSILON * far * far / radius
}

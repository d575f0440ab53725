//! Helpers shared by the episode-layer tests.
#![allow(dead_code)]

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

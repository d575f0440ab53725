//! The reward rule at its boundaries, directly and through real steps.

mod common;

use common::{park_humans, place_robot, single, standing};
use crowdsim::reward::{RewardParams, Transition};
use crowdsim::{EnvConfig, Event, Vec2};

fn rule(scale_by_dt: bool) -> RewardParams {
    RewardParams::from_config(&EnvConfig {
        discomfort_scale_by_time_step: scale_by_dt,
        ..EnvConfig::default()
    })
}

fn running(dmin: f64) -> Transition {
    Transition {
        timeout: false,
        collision: dmin < 0.0,
        success: false,
        dmin,
    }
}

#[test]
fn paper_discomfort_values() {
    let r = rule(false);
    // Paper eq. 1: -0.1 + d/2 below 0.2 m.
    assert_eq!(r.evaluate(&running(0.0)), (Event::Running, -0.1, true));
    assert_eq!(r.evaluate(&running(0.2)), (Event::Running, 0.0, false));
    let (e, rew, disc) = r.evaluate(&running(0.2 - 1e-9));
    assert_eq!(e, Event::Running);
    assert!(disc);
    assert!(rew < 0.0 && (rew + 0.5e-9).abs() < 1e-15, "{rew}");
    let (_, rew, _) = r.evaluate(&running(0.1));
    assert!((rew + 0.05).abs() < 1e-15);
}

#[test]
fn crowdnav_time_step_scaled_discomfort_values() {
    let r = rule(true);
    assert_eq!(
        r.evaluate(&running(0.0)),
        (Event::Running, -0.1 * 0.25, true)
    );
    assert_eq!(r.evaluate(&running(0.2)), (Event::Running, 0.0, false));
    let (_, rew, disc) = r.evaluate(&running(0.2 - 1e-9));
    assert!(disc && rew < 0.0 && (rew + 0.125e-9).abs() < 1e-15, "{rew}");
}

#[test]
fn first_match_wins() {
    let r = rule(false);
    let all = Transition {
        timeout: true,
        collision: true,
        success: true,
        dmin: -1.0,
    };
    assert_eq!(r.evaluate(&all), (Event::Timeout, 0.0, false));
    let t = Transition {
        timeout: false,
        ..all
    };
    assert_eq!(r.evaluate(&t), (Event::Collision, -0.25, false));
    let t = Transition {
        timeout: false,
        collision: false,
        dmin: 0.05,
        ..all
    };
    assert_eq!(r.evaluate(&t), (Event::Success, 1.0, false));
    assert_eq!(
        r.evaluate(&running(-1e-12)),
        (Event::Collision, -0.25, false)
    );
}

/// Binary-exact geometry: radii 0.25 + 0.25 and discomfort 0.25, so dmin is
/// exactly the value we set up.
fn exact_config(scale_by_dt: bool) -> EnvConfig {
    EnvConfig {
        num_humans: 1,
        robot_radius: 0.25,
        human_radius: 0.25,
        discomfort_dist: 0.25,
        discomfort_scale_by_time_step: scale_by_dt,
        ..EnvConfig::default()
    }
}

/// Robot at rest at the origin (action 0 = stop), one standing human at (x, 0).
fn step_reward(config: EnvConfig, x: f64) -> (f64, f64, u8) {
    let mut env = single(config, 7);
    park_humans(&mut env, 0);
    place_robot(&mut env, 0, Vec2::zeros(), Vec2::new(0.0, 10.0));
    env.oracle_set_human_state(0, 0, standing(Vec2::new(x, 0.0), 0.25))
        .unwrap();
    env.step_discrete(&[0]).unwrap();
    (env.reward()[0], env.dmin()[0], env.event()[0])
}

#[test]
fn discomfort_boundaries_through_a_step() {
    for scale in [false, true] {
        let k = if scale { 0.5 * 0.25 } else { 0.5 };
        // dmin = 0: touching is not a collision, full discomfort penalty.
        assert_eq!(step_reward(exact_config(scale), 0.5), (-0.25 * k, 0.0, 0));
        // dmin = discomfort_dist exactly: no penalty.
        assert_eq!(step_reward(exact_config(scale), 0.75), (0.0, 0.25, 0));
        // Just below the boundary: a tiny penalty.
        let eps = 2f64.powi(-40);
        let (r, d, e) = step_reward(exact_config(scale), 0.75 - eps);
        assert_eq!((d, e), (0.25 - eps, 0));
        assert_eq!(r, -eps * k);
        // Overlap by a hair: collision.
        let (r, d, e) = step_reward(exact_config(scale), 0.5 - eps);
        assert_eq!((r, e), (-0.25, Event::Collision.as_u8()));
        assert!(d < 0.0);
    }
}

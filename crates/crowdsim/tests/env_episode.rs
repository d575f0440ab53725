//! Episode semantics: success at the radius, timeout at the limit, actions
//! and kinematics, observations (partial holds no velocity), scenarios.

mod common;

use common::{park_humans, place_robot, single, standing};
use crowdsim::collision::ObstacleGeometry;
use crowdsim::config::{Kinematics, Observability, Scenario};
use crowdsim::lookahead::Predictor;
use crowdsim::scenario::{generate, HumanState, Layout};
use crowdsim::{BatchEnv, EnvConfig, Event, Vec2};

fn exact_success_config() -> EnvConfig {
    EnvConfig {
        num_humans: 1,
        robot_radius: 0.25,
        ..EnvConfig::default()
    }
}

/// Robot at (0, y) moving 0.25 m up (continuous [0, 1]) toward the goal (0, 4).
fn success_event(y: f64) -> u8 {
    let mut env = single(exact_success_config(), 1);
    park_humans(&mut env, 0);
    place_robot(&mut env, 0, Vec2::new(0.0, y), Vec2::new(0.0, 4.0));
    env.step_continuous(&[0.0, 1.0]).unwrap();
    env.event()[0]
}

#[test]
fn success_exactly_at_the_radius() {
    // Ends at (0, 3.75): distance to goal 0.25 = radius.
    assert_eq!(success_event(3.5), Event::Success.as_u8());
    // A hair short of it.
    assert_eq!(success_event(3.5 - 2f64.powi(-40)), Event::Running.as_u8());
    let mut env = single(exact_success_config(), 1);
    park_humans(&mut env, 0);
    place_robot(&mut env, 0, Vec2::new(0.0, 3.5), Vec2::new(0.0, 4.0));
    env.step_continuous(&[0.0, 1.0]).unwrap();
    assert_eq!(env.reward()[0], 1.0);
    assert!(env.terminated()[0] && !env.truncated()[0]);
}

/// Steps until the episode ends with the robot parked far from everyone.
fn steps_to_timeout(config: EnvConfig) -> (u32, f64) {
    let mut env = single(config, 2);
    park_humans(&mut env, 0);
    place_robot(
        &mut env,
        0,
        Vec2::new(-50.0, -50.0),
        Vec2::new(-50.0, -40.0),
    );
    let mut steps = 0;
    loop {
        env.step_discrete(&[0]).unwrap();
        steps += 1;
        if env.event()[0] != 0 {
            assert_eq!(env.event()[0], Event::Timeout.as_u8());
            assert_eq!(env.reward()[0], 0.0);
            assert!(env.truncated()[0] && !env.terminated()[0]);
            let r = env.take_finished();
            assert_eq!(r[0].steps, steps);
            return (steps, r[0].time);
        }
        assert!(steps < 10_000);
    }
}

#[test]
fn timeout_at_the_limit() {
    assert_eq!(steps_to_timeout(EnvConfig::default()), (100, 25.0));
    // CrowdNav's `global_time >= time_limit - 1` checked before the step: 97 steps.
    let crowdnav = EnvConfig {
        timeout_margin: 0.75,
        ..EnvConfig::default()
    };
    assert_eq!(steps_to_timeout(crowdnav).0, 97);
    // 0.1 s steps: 250 steps despite 0.1 not being binary-exact.
    let fine = EnvConfig {
        time_step: 0.1,
        ..EnvConfig::default()
    };
    assert_eq!(steps_to_timeout(fine).0, 250);
}

#[test]
fn discrete_action_table_is_crowdnav_order() {
    let env = BatchEnv::new(EnvConfig::default(), 1, 1).unwrap();
    let t = env.discrete_actions();
    assert_eq!(t.len(), 81 * 2);
    assert_eq!((t[0], t[1]), (0.0, 0.0));
    let speeds = [0.1289, 0.2862, 0.4785, 0.7132, 1.0];
    for r in 0..16 {
        let heading = r as f64 * std::f64::consts::TAU / 16.0;
        for (s, &speed) in speeds.iter().enumerate() {
            let i = 1 + r * 5 + s;
            let (vx, vy) = (t[2 * i], t[2 * i + 1]);
            assert!((vx.hypot(vy) - speed).abs() < 1e-4, "{i}");
            assert!(
                (vx - speed * heading.cos()).abs() < 1e-4
                    && (vy - speed * heading.sin()).abs() < 1e-4
            );
        }
    }
    let uni = BatchEnv::new(
        EnvConfig {
            kinematics: Kinematics::Unicycle,
            ..EnvConfig::default()
        },
        1,
        1,
    )
    .unwrap();
    let t = uni.discrete_actions();
    assert_eq!(t[3], -std::f64::consts::FRAC_PI_4);
    assert_eq!(t[2 * 76 + 1], std::f64::consts::FRAC_PI_4);
    assert_eq!(t[2 * 5], 1.0);
}

#[test]
fn unicycle_turns_then_moves() {
    let config = EnvConfig {
        kinematics: Kinematics::Unicycle,
        ..EnvConfig::default()
    };
    let mut env = single(config, 3);
    park_humans(&mut env, 0);
    let theta0 = env.robot_state(0).unwrap().theta;
    assert!((theta0 - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    env.step_continuous(&[0.8, 0.5]).unwrap();
    let r = env.robot_state(0).unwrap();
    let theta = theta0 + 0.5;
    assert!((r.theta - theta).abs() < 1e-12);
    assert!((r.velocity - Vec2::new(0.8 * theta.cos(), 0.8 * theta.sin())).norm() < 1e-12);
    assert!((r.position - (Vec2::new(0.0, -4.0) + r.velocity * 0.25)).norm() < 1e-12);
    // Limits: rotation clipped to pi/4, speed to v_pref.
    env.step_continuous(&[5.0, 3.0]).unwrap();
    let r2 = env.robot_state(0).unwrap();
    assert!((r2.theta - (theta + std::f64::consts::FRAC_PI_4)).abs() < 1e-12);
    assert!((r2.velocity.norm() - 1.0).abs() < 1e-12);
}

#[test]
fn holonomic_heading_follows_the_last_motion_and_speed_is_clipped() {
    let mut env = single(EnvConfig::default(), 3);
    park_humans(&mut env, 0);
    env.step_continuous(&[3.0, 0.0]).unwrap();
    let r = env.robot_state(0).unwrap();
    assert_eq!(r.velocity, Vec2::new(1.0, 0.0));
    assert_eq!(r.theta, 0.0);
    env.step_discrete(&[0]).unwrap();
    let r = env.robot_state(0).unwrap();
    assert_eq!((r.velocity, r.theta), (Vec2::zeros(), 0.0));
    assert!(env.step_continuous(&[f64::NAN, 0.0]).is_err());
}

#[test]
fn robot_observation_columns() {
    let env = single(EnvConfig::default(), 4);
    assert_eq!(
        env.robot_obs(),
        &[
            0.0,
            -4.0,
            0.0,
            0.0,
            std::f64::consts::FRAC_PI_2,
            0.0,
            4.0,
            0.3,
            1.0
        ]
    );
}

#[test]
fn initial_humans_rest_facing_their_goals() {
    let env = single(EnvConfig::default(), 4);
    let obs = env.human_obs();
    for (i, h) in env.oracle_human_states(0).unwrap().iter().enumerate() {
        assert_eq!(h.velocity, Vec2::zeros());
        let g = h.goal - h.position;
        assert_eq!(h.theta, g.y.atan2(g.x));
        assert_eq!(
            &obs[4 * i..4 * i + 4],
            &[h.position.x, h.position.y, h.theta, h.radius]
        );
    }
}

#[test]
fn partial_observations_hold_no_velocity() {
    for observability in [Observability::Partial, Observability::Full] {
        let config = EnvConfig {
            observability,
            ..EnvConfig::default()
        };
        let mut env = single(config, 9);
        env.step_discrete(&[7]).unwrap();
        env.step_discrete(&[7]).unwrap();
        let before = env.human_obs().to_vec();
        let robot_before = env.robot_obs().to_vec();
        let look = |env: &BatchEnv, p: Predictor| {
            let a = 81;
            let mut r = vec![0.0; a * 9];
            let mut w = vec![0.0; a];
            let mut d = vec![false; a];
            let mut h = vec![0.0; env.num_humans() * env.human_dim()];
            env.lookahead(p, None, &mut r, &mut w, &mut d, &mut h)
                .unwrap();
            (r, w, d, h)
        };
        let cv_before = look(&env, Predictor::ConstantVelocity);
        let st_before = look(&env, Predictor::Static);
        // Change every hidden velocity, goal and v_pref; keep what is observable.
        let humans: Vec<HumanState> = env.oracle_human_states(0).unwrap().to_vec();
        for (i, h) in humans.iter().enumerate() {
            let changed = HumanState {
                velocity: Vec2::new(0.37 * i as f64 - 0.5, 0.9),
                goal: Vec2::new(7.0, -7.0),
                v_pref: 1.4,
                ..*h
            };
            env.oracle_set_human_state(0, i, changed).unwrap();
        }
        let same = env.human_obs() == before.as_slice();
        match observability {
            Observability::Partial => {
                assert!(same, "partial observation changed with the hidden velocity");
                assert_eq!(env.robot_obs(), robot_before.as_slice());
                assert_eq!(look(&env, Predictor::ConstantVelocity), cv_before);
                assert_eq!(look(&env, Predictor::Static), st_before);
            }
            Observability::Full => assert!(!same, "full observation must show velocities"),
        }
    }
}

#[test]
fn lone_human_pref_velocity_and_arrival() {
    // A single human with no one to avoid walks straight at v_pref, slows
    // within 1 m of its goal and keeps being driven by the offset after arrival.
    let config = EnvConfig {
        num_humans: 1,
        ..EnvConfig::default()
    };
    let mut env = single(config, 8);
    place_robot(
        &mut env,
        0,
        Vec2::new(-50.0, -50.0),
        Vec2::new(-50.0, -40.0),
    );
    let goal = Vec2::new(3.0, 0.0);
    env.oracle_set_human_state(
        0,
        0,
        HumanState {
            goal,
            ..standing(Vec2::new(0.0, 0.0), 0.3)
        },
    )
    .unwrap();
    env.step_discrete(&[0]).unwrap();
    let h = env.oracle_human_states(0).unwrap()[0];
    assert!((h.velocity - Vec2::new(1.0, 0.0)).norm() < 1e-9);
    assert!((h.position - Vec2::new(0.25, 0.0)).norm() < 1e-9);
    for _ in 0..20 {
        env.step_discrete(&[0]).unwrap();
    }
    let h = env.oracle_human_states(0).unwrap()[0];
    assert!((h.position - goal).norm() < 0.05, "{:?}", h.position);
    assert!(h.velocity.norm() < 0.3);
}

fn check_rejection(config: &EnvConfig, seeds: std::ops::Range<u64>) -> (usize, usize) {
    let g = ObstacleGeometry::new(&config.obstacles);
    let mut out = Vec::new();
    let mut layouts = (0, 0);
    for seed in seeds {
        let layout = generate(config, &g, seed, &mut out).unwrap();
        match layout {
            Layout::Circle => layouts.0 += 1,
            Layout::Square => layouts.1 += 1,
        }
        let robot = (
            config.robot_start_vec(),
            config.robot_goal_vec(),
            config.robot_radius,
        );
        for (i, h) in out.iter().enumerate() {
            let mut others: Vec<(Vec2, Vec2, f64)> = vec![robot];
            others.extend(out[..i].iter().map(|o| (o.position, o.goal, o.radius)));
            for (s, goal, r) in others {
                let min = h.radius + r + config.discomfort_dist;
                match layout {
                    Layout::Circle => {
                        assert!(
                            (h.position - s).norm() >= min && (h.position - goal).norm() >= min
                        );
                        assert_eq!(h.goal, -h.position);
                        let d = h.position.norm() - config.circle_radius;
                        assert!(d.abs() <= 0.5 * h.v_pref * 2f64.sqrt() + 1e-12);
                    }
                    Layout::Square => {
                        assert!((h.position - s).norm() >= min, "seed {seed} human {i}");
                        assert!((h.goal - goal).norm() >= min, "seed {seed} human {i}");
                        let w = config.square_width / 2.0;
                        assert!(h.position.x * h.goal.x <= 0.0);
                        assert!(h.position.x.abs() <= w && h.position.y.abs() <= w);
                    }
                }
            }
        }
    }
    layouts
}

#[test]
fn scenario_generation_respects_the_rejection_distance() {
    let circle = EnvConfig::default();
    check_rejection(&circle, 0..2000);
    let crowded = EnvConfig {
        num_humans: 10,
        randomize_attributes: true,
        ..EnvConfig::default()
    };
    check_rejection(&crowded, 0..500);
    let square = EnvConfig {
        scenario: Scenario::SquareCrossing,
        num_humans: 20,
        ..EnvConfig::default()
    };
    check_rejection(&square, 0..500);
    let mixed = EnvConfig {
        scenario: Scenario::Mixed,
        ..EnvConfig::default()
    };
    let (c, s) = check_rejection(&mixed, 0..1000);
    assert!(
        (400..=600).contains(&c) && c + s == 1000,
        "{c} circle / {s} square"
    );
}

#[test]
fn randomized_attributes_stay_in_range() {
    let config = EnvConfig {
        randomize_attributes: true,
        ..EnvConfig::default()
    };
    let g = ObstacleGeometry::new(&[]);
    let mut out = Vec::new();
    let mut distinct = std::collections::BTreeSet::new();
    for seed in 0..200 {
        generate(&config, &g, seed, &mut out).unwrap();
        for h in &out {
            assert!((0.5..1.5).contains(&h.v_pref) && (0.3..0.5).contains(&h.radius));
            distinct.insert(h.radius.to_bits());
        }
    }
    assert!(distinct.len() > 900);
}

#[test]
fn same_seed_same_episode_and_impossible_scenarios_error() {
    let config = EnvConfig::default();
    let g = ObstacleGeometry::new(&[]);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    generate(&config, &g, 42, &mut a).unwrap();
    generate(&config, &g, 42, &mut b).unwrap();
    assert_eq!(a, b);
    generate(&config, &g, 43, &mut b).unwrap();
    assert_ne!(a, b);
    // 64 humans do not fit on a 4 m circle: a clear error, no hang.
    let packed = EnvConfig {
        num_humans: 64,
        ..EnvConfig::default()
    };
    let mut env = BatchEnv::new(packed, 1, 1).unwrap();
    let e = env.reset(&[0]).unwrap_err();
    assert!(
        matches!(e, crowdsim::CrowdError::ScenarioGeneration { .. }),
        "{e}"
    );
}

#[test]
fn twenty_humans_fit_the_default_circle_and_square() {
    for scenario in [Scenario::CircleCrossing, Scenario::SquareCrossing] {
        let config = EnvConfig {
            num_humans: 20,
            scenario,
            ..EnvConfig::default()
        };
        check_rejection(&config, 0..200);
        let mut env = BatchEnv::new(config, 8, 1).unwrap();
        env.reset(&(0..8).collect::<Vec<u64>>()).unwrap();
        env.set_autoreset(100, 1);
        // Straight at the goal (heading 90 degrees, full speed).
        for _ in 0..50 {
            env.step_discrete(&[1 + 4 * 5 + 4; 8]).unwrap();
        }
        assert!(!env.take_finished().is_empty());
    }
}

/// A human walks at a robot standing in its way: with the robot invisible it
/// walks into it, with the robot visible it goes around.
fn human_meets_standing_robot(robot_visible: bool) -> (u8, f64) {
    let config = EnvConfig {
        num_humans: 1,
        robot_visible,
        ..EnvConfig::default()
    };
    let mut env = single(config, 8);
    place_robot(&mut env, 0, Vec2::new(0.0, 0.0), Vec2::new(9.0, 0.0));
    let human = HumanState {
        goal: Vec2::new(0.0, -6.0),
        ..standing(Vec2::new(0.0, 3.0), 0.3)
    };
    env.oracle_set_human_state(0, 0, human).unwrap();
    let mut min_dmin = f64::INFINITY;
    for _ in 0..40 {
        env.step_discrete(&[0]).unwrap();
        min_dmin = min_dmin.min(env.dmin()[0]);
        if env.event()[0] != 0 {
            return (env.event()[0], min_dmin);
        }
    }
    (0, min_dmin)
}

#[test]
fn visible_robot_is_avoided_invisible_is_not() {
    let (event, _) = human_meets_standing_robot(false);
    assert_eq!(event, Event::Collision.as_u8());
    let (event, dmin) = human_meets_standing_robot(true);
    assert_eq!(event, Event::Running.as_u8());
    assert!(dmin >= 0.0, "{dmin}");
}

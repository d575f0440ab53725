//! Swept collision tests: robot-human closest approach over the step and the
//! robot against static obstacles.

mod common;

use common::{park_humans, place_robot, single};
use crowdsim::collision::{point_segment_distance, swept_separation, ObstacleGeometry};
use crowdsim::scenario::HumanState;
use crowdsim::{EnvConfig, Event, Vec2};
use parry2d_f64::math::{Isometry, Point};
use parry2d_f64::query::PointQuery;
use parry2d_f64::shape::Segment;
use rand::{Rng, SeedableRng};

#[test]
fn closed_form_matches_parry_segment_projection() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
    let mut r = || rng.random::<f64>() * 10.0 - 5.0;
    for i in 0..20_000 {
        let a = Vec2::new(r(), r());
        // Every 10th segment is degenerate (a stop).
        let b = if i % 10 == 0 { a } else { Vec2::new(r(), r()) };
        let p = Vec2::new(r(), r());
        let seg = Segment::new(Point::from(a), Point::from(b));
        let parry = seg.distance_to_point(&Isometry::identity(), &Point::from(p), true);
        let ours = point_segment_distance(p, a, b);
        assert!(
            (parry - ours).abs() <= 1e-12 * (1.0 + ours),
            "{parry} vs {ours}"
        );
    }
}

#[test]
fn swept_separation_sees_the_pass_between_the_ends() {
    // Offset goes from (1, 0.1) to (-1, 0.1): closest 0.1, ends at ~1.
    let d = swept_separation(Vec2::new(1.0, 0.1), Vec2::new(-1.0, 0.1), 0.6);
    assert!((d - (0.1 - 0.6)).abs() < 1e-15);
    // Moving apart: the start is the closest point.
    let d = swept_separation(Vec2::new(1.0, 0.0), Vec2::new(2.0, 0.0), 0.6);
    assert!((d - 0.4).abs() < 1e-15);
}

#[test]
fn passing_through_a_human_within_one_step_is_a_collision() {
    let config = EnvConfig {
        num_humans: 1,
        robot_radius: 0.1,
        human_radius: 0.1,
        ..EnvConfig::default()
    };
    let mut env = single(config, 11);
    park_humans(&mut env, 0);
    place_robot(&mut env, 0, Vec2::zeros(), Vec2::new(10.0, 0.0));
    // A fast human heading straight through the robot: 4 m/s = 1 m per step.
    let human = HumanState {
        position: Vec2::new(0.5, 0.0),
        velocity: Vec2::zeros(),
        goal: Vec2::new(-20.0, 0.0),
        radius: 0.1,
        v_pref: 4.0,
        theta: std::f64::consts::PI,
    };
    env.oracle_set_human_state(0, 0, human).unwrap();
    // Robot: full speed along +x (discrete action 1 + 0*5 + 4).
    env.step_discrete(&[5]).unwrap();
    let robot = env.robot_state(0).unwrap().position;
    let h = env.oracle_human_states(0).unwrap()[0].position;
    assert!((robot - Vec2::new(0.25, 0.0)).norm() < 1e-12);
    assert!((h - Vec2::new(-0.5, 0.0)).norm() < 1e-12);
    // Both the start and the end are clear: only the swept test sees it.
    assert!((h - robot).norm() > 0.2 && 0.5 > 0.2);
    assert_eq!(env.event()[0], Event::Collision.as_u8());
    assert_eq!(env.reward()[0], -0.25);
    assert!(env.dmin()[0] < 0.0);
    assert!(env.terminated()[0]);
}

#[test]
fn an_oblique_near_miss_is_not_a_collision() {
    let config = EnvConfig {
        num_humans: 1,
        robot_radius: 0.1,
        human_radius: 0.1,
        ..EnvConfig::default()
    };
    let mut env = single(config, 11);
    park_humans(&mut env, 0);
    place_robot(&mut env, 0, Vec2::zeros(), Vec2::new(10.0, 0.0));
    let human = HumanState {
        position: Vec2::new(0.5, 0.3),
        velocity: Vec2::zeros(),
        goal: Vec2::new(-20.0, 0.3),
        radius: 0.1,
        v_pref: 4.0,
        theta: std::f64::consts::PI,
    };
    env.oracle_set_human_state(0, 0, human).unwrap();
    env.step_discrete(&[5]).unwrap();
    assert_eq!(env.event()[0], Event::Running.as_u8());
    assert!((env.dmin()[0] - 0.1).abs() < 1e-9, "{}", env.dmin()[0]);
}

#[test]
fn obstacle_geometry_swept_and_inside() {
    let square = vec![[1.0, 1.0], [2.0, 1.0], [2.0, 2.0], [1.0, 2.0]];
    let wall = vec![[5.0, -1.0], [5.0, 1.0]];
    let g = ObstacleGeometry::new(&[square, wall]);
    // Straight through the thin wall: both ends are 1 m clear.
    assert!(g.swept_collides(Vec2::new(4.0, 0.0), Vec2::new(6.0, 0.0), 0.01));
    // Passing beside it.
    assert!(!g.swept_collides(Vec2::new(4.0, 1.5), Vec2::new(6.0, 1.5), 0.3));
    assert!(g.swept_collides(Vec2::new(4.0, 1.25), Vec2::new(6.0, 1.25), 0.3));
    // A stop next to the wall, inside the radius.
    assert!(g.swept_collides(Vec2::new(4.8, 0.0), Vec2::new(4.8, 0.0), 0.3));
    // Deep inside the square, far from every edge.
    let big = ObstacleGeometry::new(&[vec![[-5.0, -5.0], [5.0, -5.0], [5.0, 5.0], [-5.0, 5.0]]]);
    assert!(big.swept_collides(Vec2::zeros(), Vec2::new(0.1, 0.0), 0.3));
    assert_eq!(big.clearance(Vec2::zeros()), 0.0);
    assert!((g.clearance(Vec2::new(3.0, 1.5)) - 1.0).abs() < 1e-12);
    assert_eq!(
        ObstacleGeometry::new(&[]).clearance(Vec2::zeros()),
        f64::INFINITY
    );
}

#[test]
fn driving_into_a_wall_is_a_collision() {
    let config = EnvConfig {
        obstacles: vec![vec![[1.0, -3.0], [1.0, 3.0]]],
        ..EnvConfig::default()
    };
    let mut env = single(config, 5);
    park_humans(&mut env, 0);
    place_robot(&mut env, 0, Vec2::new(0.5, 0.0), Vec2::new(-3.0, 0.0));
    // Toward the wall at full speed: 0.5 + 0.25 + 0.3 > 1.
    env.step_discrete(&[5]).unwrap();
    assert_eq!(env.event()[0], Event::Collision.as_u8());
    assert_eq!(env.reward()[0], -0.25);
}

#[test]
fn humans_keep_out_of_obstacles_and_spawn_clear_of_them() {
    // A wall across the middle of the circle and a box off-centre.
    let config = EnvConfig {
        obstacles: vec![
            vec![[-1.5, 0.0], [1.5, 0.0]],
            vec![[2.0, 1.0], [3.0, 1.0], [3.0, 2.0], [2.0, 2.0]],
        ],
        ..EnvConfig::default()
    };
    let geometry = ObstacleGeometry::new(&config.obstacles);
    let n = 32;
    let mut env = crowdsim::BatchEnv::new(config.clone(), n, 1).unwrap();
    let seeds: Vec<u64> = (0..n as u64).collect();
    env.reset(&seeds).unwrap();
    for i in 0..n {
        for h in env.oracle_human_states(i).unwrap() {
            assert!(geometry.clearance(h.position) >= h.radius + config.discomfort_dist);
            assert!(geometry.clearance(h.goal) >= h.radius + config.discomfort_dist);
        }
    }
    let mut worst = f64::INFINITY;
    for _ in 0..100 {
        env.step_discrete(&vec![0; n]).unwrap();
        for i in 0..n {
            for h in env.oracle_human_states(i).unwrap() {
                worst = worst.min(geometry.clearance(h.position) - h.radius);
            }
        }
    }
    assert!(worst > -1e-3, "a human entered an obstacle by {worst}");
}

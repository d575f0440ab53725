//! Config parsing and validation: every bad input names its field.

use crowdsim::config::{Kinematics, Observability, Scenario};
use crowdsim::{BatchEnv, EnvConfig};

fn field_of_json(json: &str) -> String {
    EnvConfig::from_json(json).unwrap_err().field
}

fn field_of(config: EnvConfig) -> String {
    config.validate().unwrap_err().field
}

#[test]
fn defaults_are_valid_and_match_the_contract() {
    let c = EnvConfig::default();
    c.validate().unwrap();
    assert_eq!(c.scenario, Scenario::CircleCrossing);
    assert_eq!(c.num_humans, 5);
    assert_eq!(c.time_step, 0.25);
    assert_eq!(c.time_limit, 25.0);
    assert_eq!(c.robot_radius, 0.3);
    assert_eq!(c.kinematics, Kinematics::Holonomic);
    assert_eq!(c.observability, Observability::Partial);
    assert_eq!(c.collision_penalty, -0.25);
    assert_eq!(c.discomfort_penalty_factor, 0.5);
    assert!(!c.robot_visible);
    assert!(!c.discomfort_scale_by_time_step);
    assert_eq!(EnvConfig::from_json("{}").unwrap(), c);
    assert_eq!(EnvConfig::from_json(&c.to_json()).unwrap(), c);
}

#[test]
fn json_fields_and_enum_names_parse() {
    let c = EnvConfig::from_json(
        r#"{"scenario": "square_crossing", "kinematics": "unicycle", "observability": "full",
            "num_humans": 10, "obstacles": [[[1, 1], [2, 1], [2, 2]], [[-3, 0], [-3, 1]]]}"#,
    )
    .unwrap();
    assert_eq!(c.scenario, Scenario::SquareCrossing);
    assert_eq!(c.kinematics, Kinematics::Unicycle);
    assert_eq!(c.observability, Observability::Full);
    assert_eq!(c.num_humans, 10);
    assert_eq!(c.obstacles.len(), 2);
    assert_eq!(
        EnvConfig::from_json(r#"{"scenario": "mixed"}"#)
            .unwrap()
            .scenario,
        Scenario::Mixed
    );
}

#[test]
fn negative_or_zero_radius_names_the_field() {
    assert_eq!(field_of_json(r#"{"robot_radius": -0.3}"#), "robot_radius");
    assert_eq!(field_of_json(r#"{"human_radius": 0}"#), "human_radius");
}

#[test]
fn zero_or_negative_time_step_names_the_field() {
    assert_eq!(field_of_json(r#"{"time_step": 0}"#), "time_step");
    assert_eq!(field_of_json(r#"{"time_step": -0.25}"#), "time_step");
}

#[test]
fn zero_or_too_many_humans_names_the_field() {
    assert_eq!(field_of_json(r#"{"num_humans": 0}"#), "num_humans");
    assert_eq!(field_of_json(r#"{"num_humans": 65}"#), "num_humans");
    assert_eq!(field_of_json(r#"{"num_humans": -1}"#), "num_humans");
}

#[test]
fn nan_and_infinity_anywhere_name_the_field() {
    let base = EnvConfig::default;
    assert_eq!(
        field_of(EnvConfig {
            time_limit: f64::NAN,
            ..base()
        }),
        "time_limit"
    );
    assert_eq!(
        field_of(EnvConfig {
            robot_start: [0.0, f64::NAN],
            ..base()
        }),
        "robot_start"
    );
    assert_eq!(
        field_of(EnvConfig {
            discomfort_dist: f64::INFINITY,
            ..base()
        }),
        "discomfort_dist"
    );
    assert_eq!(
        field_of(EnvConfig {
            success_reward: f64::NAN,
            ..base()
        }),
        "success_reward"
    );
    assert_eq!(
        field_of(EnvConfig {
            human_time_horizon: f64::NAN,
            ..base()
        }),
        "human_time_horizon"
    );
    assert_eq!(
        field_of(EnvConfig {
            gamma: f64::NAN,
            ..base()
        }),
        "gamma"
    );
    assert_eq!(
        field_of(EnvConfig {
            obstacles: vec![vec![[5.0, 5.0], [f64::NAN, 6.0]]],
            ..base()
        }),
        "obstacles[0][1]"
    );
    // JSON itself has no NaN: the parser's error is reported, not a panic.
    assert_eq!(field_of_json(r#"{"time_step": NaN}"#), "<json>");
}

#[test]
fn unknown_names_and_fields_name_the_key() {
    assert_eq!(
        field_of_json(r#"{"scenario": "triangle_crossing"}"#),
        "scenario"
    );
    assert_eq!(field_of_json(r#"{"kinematics": "tank"}"#), "kinematics");
    assert_eq!(
        field_of_json(r#"{"observability": "none"}"#),
        "observability"
    );
    let e = EnvConfig::from_json(r#"{"num_human": 5}"#).unwrap_err();
    assert_eq!(e.field, "num_human");
    assert!(e.message.contains("unknown field"), "{}", e.message);
    assert_eq!(field_of_json(r#"{"num_humans": "five"}"#), "num_humans");
    assert_eq!(field_of_json("[1, 2]"), "<json>");
    assert_eq!(field_of_json("{"), "<json>");
}

#[test]
fn other_ranges_are_checked() {
    let base = EnvConfig::default;
    assert_eq!(
        field_of(EnvConfig {
            gamma: 1.5,
            ..base()
        }),
        "gamma"
    );
    assert_eq!(
        field_of(EnvConfig {
            rotation_limit: 0.0,
            ..base()
        }),
        "rotation_limit"
    );
    assert_eq!(
        field_of(EnvConfig {
            mixed_circle_probability: 1.1,
            ..base()
        }),
        "mixed_circle_probability"
    );
    assert_eq!(
        field_of(EnvConfig {
            random_radius_range: [0.5, 0.3],
            ..base()
        }),
        "random_radius_range"
    );
    assert_eq!(
        field_of(EnvConfig {
            timeout_margin: 25.0,
            ..base()
        }),
        "timeout_margin"
    );
    assert_eq!(
        field_of(EnvConfig {
            robot_goal: [0.0, -4.1],
            ..base()
        }),
        "robot_goal"
    );
    assert_eq!(
        field_of(EnvConfig {
            human_v_pref: -1.0,
            ..base()
        }),
        "human_v_pref"
    );
    assert_eq!(
        field_of(EnvConfig {
            circle_radius: 0.0,
            ..base()
        }),
        "circle_radius"
    );
}

#[test]
fn bad_obstacles_name_the_polygon() {
    let base = EnvConfig::default;
    assert_eq!(
        field_of(EnvConfig {
            obstacles: vec![vec![[1.0, 1.0]]],
            ..base()
        }),
        "obstacles[0]"
    );
    // Clockwise square.
    let cw = vec![[1.0, 1.0], [1.0, 2.0], [2.0, 2.0], [2.0, 1.0]];
    assert_eq!(
        field_of(EnvConfig {
            obstacles: vec![cw],
            ..base()
        }),
        "obstacles[0]"
    );
    let dup = vec![[1.0, 1.0], [1.0, 1.0]];
    assert_eq!(
        field_of(EnvConfig {
            obstacles: vec![dup],
            ..base()
        }),
        "obstacles[0]"
    );
    // A wall across the robot's start.
    let wall = vec![[-1.0, -4.0], [1.0, -4.0]];
    assert_eq!(
        field_of(EnvConfig {
            obstacles: vec![wall],
            ..base()
        }),
        "robot_start"
    );
}

#[test]
fn batch_constructor_reports_bad_arguments() {
    assert_eq!(
        BatchEnv::new(EnvConfig::default(), 0, 1).unwrap_err().field,
        "num_envs"
    );
    let bad = EnvConfig {
        time_step: 0.0,
        ..EnvConfig::default()
    };
    assert_eq!(BatchEnv::new(bad, 4, 1).unwrap_err().field, "time_step");
}

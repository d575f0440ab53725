//! Magnitude bounds of the config: a finite but absurd value (circle_radius =
//! 1e308) is refused naming the field and the bound, and configs at the
//! bounds step with finite outputs.

use crowdsim::config::{
    MAX_EPISODE_STEPS, MAX_LENGTH, MAX_OBSTACLE_VERTICES, MAX_REWARD, MAX_SPEED, MAX_TIME, MIN_TIME,
};
use crowdsim::{BatchEnv, EnvConfig};
use rand::{Rng, SeedableRng};

/// (field, message) of a JSON config that must be refused.
fn refused(json: &str) -> (String, String) {
    let e = EnvConfig::from_json(json).unwrap_err();
    (e.field, e.message)
}

fn assert_refused(json: &str, field: &str, bound: &str) {
    let (f, m) = refused(json);
    assert_eq!(f, field, "{json}: {m}");
    assert!(
        m.contains(bound),
        "{json}: message {m:?} does not name {bound}"
    );
}

#[test]
fn issue_13_huge_finite_circle_radius_is_refused() {
    assert_refused(r#"{"circle_radius": 1e308}"#, "circle_radius", "MAX_LENGTH");
}

#[test]
fn lengths_above_max_length_name_the_field() {
    let big = MAX_LENGTH * 1.5;
    for field in [
        "circle_radius",
        "square_width",
        "robot_radius",
        "human_radius",
        "discomfort_dist",
        "human_neighbor_dist",
        "human_safety_space",
        "orca_radius_padding",
        "goal_slowdown_dist",
    ] {
        assert_refused(&format!(r#"{{"{field}": {big}}}"#), field, "MAX_LENGTH");
    }
    assert_refused(
        &format!(r#"{{"random_radius_range": [0.3, {big}]}}"#),
        "random_radius_range",
        "MAX_LENGTH",
    );
    assert_refused(
        &format!(r#"{{"robot_start": [-{big}, 0]}}"#),
        "robot_start",
        "MAX_LENGTH",
    );
    assert_refused(
        &format!(r#"{{"robot_goal": [0, {big}]}}"#),
        "robot_goal",
        "MAX_LENGTH",
    );
    assert_refused(
        &format!(r#"{{"obstacles": [[[5, 5], [{big}, 5]]]}}"#),
        "obstacles[0][1]",
        "MAX_LENGTH",
    );
}

#[test]
fn speeds_above_max_speed_name_the_field() {
    let fast = MAX_SPEED * 2.0;
    for field in ["robot_v_pref", "human_v_pref"] {
        assert_refused(&format!(r#"{{"{field}": {fast}}}"#), field, "MAX_SPEED");
    }
    assert_refused(
        &format!(r#"{{"random_v_pref_range": [0.5, {fast}]}}"#),
        "random_v_pref_range",
        "MAX_SPEED",
    );
}

#[test]
fn times_outside_min_and_max_time_name_the_field() {
    let short = MIN_TIME / 2.0;
    for field in ["time_step", "human_time_horizon", "human_time_horizon_obst"] {
        assert_refused(&format!(r#"{{"{field}": {short}}}"#), field, "MIN_TIME");
    }
    let long = MAX_TIME * 2.0;
    for field in ["human_time_horizon", "human_time_horizon_obst"] {
        assert_refused(&format!(r#"{{"{field}": {long}}}"#), field, "MAX_TIME");
    }
    assert_refused(
        &format!(r#"{{"time_limit": {long}, "time_step": 10.0}}"#),
        "time_limit",
        "MAX_TIME",
    );
}

#[test]
fn too_many_steps_per_episode_names_time_limit() {
    let limit = (MAX_EPISODE_STEPS + 10.0) * 0.01;
    assert_refused(
        &format!(r#"{{"time_limit": {limit}, "time_step": 0.01}}"#),
        "time_limit",
        "MAX_EPISODE_STEPS",
    );
    // Exactly the most steps is fine.
    let limit = MAX_EPISODE_STEPS * 0.5;
    EnvConfig::from_json(&format!(r#"{{"time_limit": {limit}, "time_step": 0.5}}"#)).unwrap();
}

#[test]
fn reward_constants_above_max_reward_name_the_field() {
    let huge = MAX_REWARD * 10.0;
    assert_refused(
        &format!(r#"{{"success_reward": {huge}}}"#),
        "success_reward",
        "MAX_REWARD",
    );
    assert_refused(
        &format!(r#"{{"collision_penalty": -{huge}}}"#),
        "collision_penalty",
        "MAX_REWARD",
    );
    assert_refused(
        &format!(r#"{{"discomfort_penalty_factor": {huge}}}"#),
        "discomfort_penalty_factor",
        "MAX_REWARD",
    );
}

#[test]
fn too_many_obstacle_vertices_names_obstacles() {
    // Short segments far from the robot's start and goal.
    let segs: Vec<String> = (0..MAX_OBSTACLE_VERTICES / 2 + 1)
        .map(|i| format!("[[{x}, 50], [{x}, 50.5]]", x = 20.0 + i as f64))
        .collect();
    let json = format!(r#"{{"obstacles": [{}]}}"#, segs.join(","));
    assert_refused(&json, "obstacles", "MAX_OBSTACLE_VERTICES");
}

/// Every output of every env is finite over `steps` random steps (autoreset on).
fn steps_finite(json: &str, steps: usize) {
    let config = EnvConfig::from_json(json).unwrap();
    let n = 4;
    let mut env = BatchEnv::new(config, n, 1).unwrap();
    env.reset(&[1, 2, 3, 4]).unwrap();
    env.set_autoreset(100, 1);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
    for _ in 0..steps {
        let actions: Vec<u32> = (0..n).map(|_| rng.random_range(0..81)).collect();
        env.step_discrete(&actions).unwrap();
        let outputs = env
            .robot_obs()
            .iter()
            .chain(env.human_obs())
            .chain(env.reward())
            .chain(env.dmin())
            .chain(env.final_robot_obs())
            .chain(env.final_human_obs());
        for v in outputs {
            assert!(v.is_finite(), "{json}: non-finite output {v}");
        }
    }
    for r in env.take_finished() {
        assert!(
            r.time.is_finite()
                && r.path_length.is_finite()
                && r.min_separation.is_finite()
                && r.discounted_return.is_finite(),
            "{json}: {r:?}"
        );
    }
}

#[test]
fn configs_at_the_bounds_step_with_finite_outputs() {
    let l = MAX_LENGTH;
    let v = MAX_SPEED;
    let r = MAX_REWARD;
    // Far apart and fast: the largest lengths and speeds.
    steps_finite(
        &format!(
            r#"{{"circle_radius": {l}, "square_width": {l}, "robot_start": [0, -{l}],
                "robot_goal": [0, {l}], "robot_v_pref": {v}, "human_v_pref": {v},
                "human_neighbor_dist": {l}, "goal_slowdown_dist": {l},
                "success_reward": {r}, "collision_penalty": -{r},
                "discomfort_penalty_factor": {r}, "time_limit": {MAX_TIME}, "time_step": 10.0,
                "human_time_horizon": {MAX_TIME}, "human_time_horizon_obst": {MIN_TIME}}}"#
        ),
        300,
    );
    // Crowded and slow: the shortest times, big bodies on a small circle.
    steps_finite(
        &format!(
            r#"{{"num_humans": 10, "time_step": {MIN_TIME}, "time_limit": 1.0,
                "human_time_horizon": {MIN_TIME}, "human_time_horizon_obst": {MIN_TIME},
                "robot_visible": true, "randomize_attributes": true,
                "random_v_pref_range": [0.001, {v}], "obstacles": [[[2, 2], [3, 2], [3, 3]]],
                "discomfort_dist": 1.0, "discomfort_penalty_factor": {r}}}"#
        ),
        1_500,
    );
    // Square crossing at the bounds, unicycle, full observability.
    steps_finite(
        &format!(
            r#"{{"scenario": "square_crossing", "square_width": {l}, "kinematics": "unicycle",
                "observability": "full", "robot_v_pref": {v}, "human_v_pref": {v},
                "time_step": 1.0, "time_limit": {MAX_TIME}, "discomfort_scale_by_time_step": true,
                "discomfort_penalty_factor": {r}, "discomfort_dist": 1000.0}}"#
        ),
        300,
    );
}

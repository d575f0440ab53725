//! The ORCA robot (demonstrator / baseline) on the 500 test cases (seeds
//! 1000..1499) against CrowdNav's measured figures: invisible robot success
//! 0.43 / collision 0.57 / 10.86 s, visible robot 1.00 / 10.02 s, square
//! crossing 0.74 / 0.26. The simulator is deterministic, so the tests pin the
//! exact counts of our scenes (Pcg64 draws; CrowdNav's own scenes are
//! `scenario_rng = "crowdnav"`, tests/scenario_crowdnav.rs): a change to ORCA,
//! scenarios, collisions or the success/timeout rules moves them.

use crowdsim::{BatchEnv, EnvConfig, EpisodeRecord, Event, VelocitySource};

fn run_orca_robot(config: EnvConfig, source: VelocitySource) -> Vec<EpisodeRecord> {
    let n = 500;
    let mut env = BatchEnv::new(config, n, 0).unwrap();
    let seeds: Vec<u64> = (1000..1000 + n as u64).collect();
    env.reset(&seeds).unwrap();
    let mut actions = vec![0.0; 2 * n];
    let mut guard = 0;
    while env.active().iter().any(|&a| a) {
        // Safety space 0: CrowdNav's test setting for the ORCA robot.
        env.orca_robot_actions(0.0, source, &mut actions).unwrap();
        env.step_continuous(&actions).unwrap();
        guard += 1;
        assert!(guard <= 200, "episodes must end by the time limit");
    }
    let mut records = env.take_finished();
    assert_eq!(records.len(), n);
    records.sort_by_key(|r| r.seed);
    records
}

/// (success, collision, timeout) counts and the mean navigation time of successes.
fn counts(records: &[EpisodeRecord]) -> (usize, usize, usize, f64) {
    let count = |e: Event| records.iter().filter(|r| r.event == e).count();
    let times: Vec<f64> = records
        .iter()
        .filter(|r| r.event == Event::Success)
        .map(|r| r.time)
        .collect();
    let mean = times.iter().sum::<f64>() / times.len().max(1) as f64;
    let c = (
        count(Event::Success),
        count(Event::Collision),
        count(Event::Timeout),
        mean,
    );
    println!(
        "success {} collision {} timeout {} mean time {:.3} s",
        c.0, c.1, c.2, c.3
    );
    c
}

#[test]
fn orca_robot_invisible_circle_crossing_matches_crowdnav() {
    let (s, c, t, time) = counts(&run_orca_robot(
        EnvConfig::default(),
        VelocitySource::Oracle,
    ));
    assert_eq!((s, c, t), (211, 287, 2));
    assert!((time - 10.86).abs() < 0.05, "mean navigation time {time}");
}

#[test]
fn orca_robot_visible_circle_crossing_always_succeeds() {
    let config = EnvConfig {
        robot_visible: true,
        ..EnvConfig::default()
    };
    let (s, c, t, time) = counts(&run_orca_robot(config, VelocitySource::Oracle));
    assert_eq!((s, c, t), (500, 0, 0));
    assert!((time - 10.0).abs() < 0.1, "mean navigation time {time}");
}

#[test]
fn finite_difference_velocities_give_the_oracle_episodes() {
    // Humans move by v * dt each step, so (p_t - p_{t-1}) / dt is their velocity up to
    // rounding: the demonstrator must make the same decisions either way.
    let oracle = run_orca_robot(EnvConfig::default(), VelocitySource::Oracle);
    let fd = run_orca_robot(EnvConfig::default(), VelocitySource::FiniteDifference);
    let same = oracle
        .iter()
        .zip(&fd)
        .filter(|(a, b)| a.event == b.event && a.steps == b.steps)
        .count();
    assert_eq!(same, 500, "episodes that differ: {}", 500 - same);
}

#[test]
fn orca_robot_square_crossing_invisible() {
    let config = EnvConfig {
        scenario: crowdsim::config::Scenario::SquareCrossing,
        ..EnvConfig::default()
    };
    let (s, c, t, _) = counts(&run_orca_robot(config, VelocitySource::Oracle));
    assert_eq!((s, c, t), (369, 131, 0));
}

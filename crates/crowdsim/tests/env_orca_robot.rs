//! The ORCA robot (demonstrator / baseline) against CrowdNav's measured
//! figures on the 500 test cases (seeds 1000..1499): invisible robot success
//! 0.43, visible robot 1.00. This validates the whole stack (scenarios, ORCA
//! humans, swept collisions, success/timeout rules).

use crowdsim::{BatchEnv, EnvConfig, Event, VelocitySource};

struct Rates {
    success: f64,
    collision: f64,
    timeout: f64,
    mean_time: f64,
}

fn run_orca_robot(config: EnvConfig, safety_space: f64, source: VelocitySource) -> Rates {
    let n = 500;
    let mut env = BatchEnv::new(config, n, 0).unwrap();
    let seeds: Vec<u64> = (1000..1000 + n as u64).collect();
    env.reset(&seeds).unwrap();
    let mut actions = vec![0.0; 2 * n];
    let mut guard = 0;
    while env.active().iter().any(|&a| a) {
        env.orca_robot_actions(safety_space, source, &mut actions)
            .unwrap();
        env.step_continuous(&actions).unwrap();
        guard += 1;
        assert!(guard <= 200, "episodes must end by the time limit");
    }
    let records = env.take_finished();
    assert_eq!(records.len(), n);
    let count = |e: Event| records.iter().filter(|r| r.event == e).count() as f64 / n as f64;
    let successes: Vec<_> = records
        .iter()
        .filter(|r| r.event == Event::Success)
        .collect();
    let mean_time = successes.iter().map(|r| r.time).sum::<f64>() / successes.len().max(1) as f64;
    Rates {
        success: count(Event::Success),
        collision: count(Event::Collision),
        timeout: count(Event::Timeout),
        mean_time,
    }
}

fn report(name: &str, r: &Rates) {
    println!(
        "{name}: success {:.3} collision {:.3} timeout {:.3} mean navigation time {:.2} s",
        r.success, r.collision, r.timeout, r.mean_time
    );
}

#[test]
fn orca_robot_invisible_circle_crossing_matches_crowdnav() {
    let r = run_orca_robot(EnvConfig::default(), 0.0, VelocitySource::Oracle);
    report(
        "invisible, oracle velocities (CrowdNav 0.43 / 0.57, 10.86 s)",
        &r,
    );
    assert!(
        (0.3..=0.6).contains(&r.success),
        "success rate {}",
        r.success
    );
}

#[test]
fn orca_robot_visible_circle_crossing_nearly_always_succeeds() {
    let config = EnvConfig {
        robot_visible: true,
        ..EnvConfig::default()
    };
    let r = run_orca_robot(config, 0.0, VelocitySource::Oracle);
    report("visible, oracle velocities (CrowdNav 1.00, 10.02 s)", &r);
    assert!(r.success >= 0.95, "success rate {}", r.success);
}

#[test]
fn orca_robot_finite_difference_invisible() {
    let r = run_orca_robot(EnvConfig::default(), 0.0, VelocitySource::FiniteDifference);
    report("invisible, finite-difference velocities", &r);
    assert!(
        (0.2..=0.7).contains(&r.success),
        "success rate {}",
        r.success
    );
}

#[test]
fn orca_robot_square_crossing_invisible() {
    let config = EnvConfig {
        scenario: crowdsim::config::Scenario::SquareCrossing,
        ..EnvConfig::default()
    };
    let r = run_orca_robot(config, 0.0, VelocitySource::Oracle);
    report("square crossing, invisible (CrowdNav 0.74 / 0.26)", &r);
    assert!(
        (0.55..=0.9).contains(&r.success),
        "success rate {}",
        r.success
    );
}

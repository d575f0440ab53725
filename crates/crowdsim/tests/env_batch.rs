//! BatchEnv: determinism across thread counts, autoreset, frozen envs,
//! episode records and input errors.

mod common;

use crowdsim::{BatchEnv, CrowdError, EnvConfig, Event};
use rand::{Rng, SeedableRng};

/// Everything the batch exposes after each step, folded into one digest (bit-exact).
fn run_digest(
    config: &EnvConfig,
    num_envs: usize,
    threads: usize,
    steps: usize,
) -> (Vec<u64>, Vec<String>) {
    let mut env = BatchEnv::new(config.clone(), num_envs, threads).unwrap();
    let seeds: Vec<u64> = (0..num_envs as u64).map(|k| 500 + k).collect();
    env.reset(&seeds).unwrap();
    env.set_autoreset(10_000, 1);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(99);
    let mut digest = Vec::with_capacity(steps);
    for _ in 0..steps {
        let actions: Vec<u32> = (0..num_envs).map(|_| rng.random_range(0..81)).collect();
        env.step_discrete(&actions).unwrap();
        let mut h: u64 = 0xcbf29ce484222325;
        let mut mix = |x: u64| {
            h ^= x;
            h = h.wrapping_mul(0x100000001b3);
        };
        for v in env
            .robot_obs()
            .iter()
            .chain(env.human_obs())
            .chain(env.reward())
            .chain(env.dmin())
        {
            mix(v.to_bits());
        }
        for v in env.final_robot_obs().iter().chain(env.final_human_obs()) {
            mix(v.to_bits());
        }
        for &e in env.event() {
            mix(e as u64);
        }
        digest.push(h);
    }
    let records = env
        .take_finished()
        .iter()
        .map(|r| format!("{r:?}"))
        .collect();
    (digest, records)
}

#[test]
fn bit_identical_for_any_thread_count_and_repeated_runs() {
    for config in [
        EnvConfig::default(),
        EnvConfig {
            scenario: crowdsim::config::Scenario::Mixed,
            robot_visible: true,
            randomize_attributes: true,
            observability: crowdsim::config::Observability::Full,
            ..EnvConfig::default()
        },
    ] {
        let one = run_digest(&config, 48, 1, 150);
        let all = run_digest(&config, 48, 0, 150);
        let three = run_digest(&config, 48, 3, 150);
        let again = run_digest(&config, 48, 1, 150);
        assert!(!one.1.is_empty());
        assert_eq!(one, all, "1 thread vs all threads");
        assert_eq!(one, three, "1 thread vs 3 threads");
        assert_eq!(one, again, "repeated run");
    }
}

#[test]
fn env_results_do_not_depend_on_the_batch_around_them() {
    // Env k of a batch of 8 behaves like a batch of 1 with the same seed.
    let config = EnvConfig::default();
    let mut big = BatchEnv::new(config.clone(), 8, 2).unwrap();
    big.reset(&(0..8).collect::<Vec<u64>>()).unwrap();
    let mut small = common::single(config, 5);
    for t in 0..30u32 {
        let a: Vec<u32> = (0..8).map(|k| (t * 7 + k) % 81).collect();
        let active = big.active()[5];
        big.step_discrete(&a).unwrap();
        if active {
            small.step_discrete(&[a[5]]).unwrap();
            assert_eq!(&big.robot_obs()[5 * 9..6 * 9], small.robot_obs());
            assert_eq!(&big.human_obs()[5 * 20..6 * 20], small.human_obs());
        }
    }
}

#[test]
fn autoreset_same_step_semantics_and_records() {
    let config = EnvConfig::default();
    let n = 4;
    let mut env = BatchEnv::new(config.clone(), n, 1).unwrap();
    env.reset(&[10, 11, 12, 13]).unwrap();
    env.set_autoreset(1000, 3);
    // Full speed straight up: some envs succeed, some collide, all end quickly.
    let up = 1 + 4 * 5 + 4;
    let mut rewards: Vec<Vec<f64>> = vec![Vec::new(); n];
    let mut dmins: Vec<f64> = vec![f64::INFINITY; n];
    let mut prev_robot = env.robot_obs().to_vec();
    let mut path: Vec<f64> = vec![0.0; n];
    let mut ended = 0;
    let mut autoresets = vec![0u64; n];
    for _ in 0..200 {
        env.step_discrete(&vec![up; n]).unwrap();
        assert!(env.active().iter().all(|&a| a));
        for k in 0..n {
            rewards[k].push(env.reward()[k]);
            dmins[k] = dmins[k].min(env.dmin()[k]);
            let done = env.terminated()[k] || env.truncated()[k];
            let robot_now = if done {
                &env.final_robot_obs()[k * 9..k * 9 + 9]
            } else {
                &env.robot_obs()[k * 9..k * 9 + 9]
            };
            path[k] +=
                (robot_now[0] - prev_robot[k * 9]).hypot(robot_now[1] - prev_robot[k * 9 + 1]);
            if done {
                ended += 1;
                let records = env.records();
                let r = records.iter().rev().find(|r| r.env_index == k).unwrap();
                assert_eq!(r.event.as_u8(), env.event()[k]);
                assert_eq!(r.steps as usize, rewards[k].len());
                assert_eq!(r.time, r.steps as f64 * 0.25);
                assert_eq!(r.min_separation, dmins[k]);
                assert!((r.path_length - path[k]).abs() < 1e-9);
                let ret: f64 = rewards[k]
                    .iter()
                    .enumerate()
                    .map(|(t, rw)| 0.9f64.powf(t as f64 * 0.25 * 1.0) * rw)
                    .sum();
                assert!((r.discounted_return - ret).abs() < 1e-12);
                let danger = rewards[k].iter().filter(|&&rw| rw < 0.0).count() as u32
                    - (r.event == Event::Collision) as u32;
                assert_eq!(r.discomfort_steps, danger, "{r:?} {:?}", rewards[k]);
                // The returned observation is the next episode's first one.
                let expected_seed = 1000 + (autoresets[k] * n as u64 + k as u64) * 3;
                autoresets[k] += 1;
                assert_eq!(env.seeds()[k], expected_seed);
                let fresh = common::single(config.clone(), expected_seed);
                assert_eq!(&env.robot_obs()[k * 9..k * 9 + 9], fresh.robot_obs());
                assert_eq!(&env.human_obs()[k * 20..k * 20 + 20], fresh.human_obs());
                assert_eq!(env.episode_steps()[k], 0);
                rewards[k].clear();
                dmins[k] = f64::INFINITY;
                path[k] = 0.0;
            }
        }
        prev_robot = env.robot_obs().to_vec();
    }
    assert!(ended >= 8);
    assert_eq!(env.take_finished().len(), ended);
    assert!(env.records().is_empty());
}

#[test]
fn ended_envs_freeze_without_autoreset() {
    let mut env = BatchEnv::new(EnvConfig::default(), 2, 1).unwrap();
    env.reset(&[3, 4]).unwrap();
    common::park_humans(&mut env, 0);
    common::place_robot(
        &mut env,
        0,
        crowdsim::Vec2::new(0.0, 3.8),
        crowdsim::Vec2::new(0.0, 4.0),
    );
    env.step_discrete(&[0, 0]).unwrap();
    assert_eq!(env.event()[0], Event::Success.as_u8());
    assert!(env.terminated()[0] && !env.active()[0] && env.active()[1]);
    let obs = env.robot_obs()[..9].to_vec();
    // A frozen env ignores its action (even an out-of-range one).
    env.step_discrete(&[200, 0]).unwrap();
    assert_eq!(&env.robot_obs()[..9], obs.as_slice());
    assert_eq!(env.event()[0], Event::Success.as_u8());
    assert_eq!(env.reward()[0], 0.0);
    assert!(!env.terminated()[0] && !env.truncated()[0] && !env.active()[0]);
    assert_eq!(env.dmin()[0], f64::INFINITY);
    assert_eq!(env.take_finished().len(), 1);
    env.reset_envs(&[0], &[77]).unwrap();
    assert!(env.active()[0]);
    assert_eq!(env.seeds(), vec![77, 4]);
    assert_eq!(env.event()[0], 0);
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let mut env = BatchEnv::new(EnvConfig::default(), 3, 1).unwrap();
    assert!(matches!(
        env.step_discrete(&[0, 0, 0]),
        Err(CrowdError::NotReset { index: 0 })
    ));
    assert!(matches!(
        env.reset(&[1, 2]),
        Err(CrowdError::WrongLength { .. })
    ));
    env.reset(&[1, 2, 3]).unwrap();
    assert!(matches!(
        env.step_discrete(&[0, 0]),
        Err(CrowdError::WrongLength {
            what: "actions",
            expected: 3,
            got: 2
        })
    ));
    assert!(matches!(
        env.step_discrete(&[0, 81, 0]),
        Err(CrowdError::ActionOutOfRange {
            index: 1,
            value: 81,
            num_actions: 81
        })
    ));
    assert!(matches!(
        env.step_continuous(&[0.0; 5]),
        Err(CrowdError::WrongLength { .. })
    ));
    assert!(matches!(
        env.step_continuous(&[0.0, 0.0, 0.0, f64::INFINITY, 0.0, 0.0]),
        Err(CrowdError::NonFiniteAction { index: 1 })
    ));
    assert!(matches!(
        env.reset_envs(&[3], &[1]),
        Err(CrowdError::EnvOutOfRange { index: 3, .. })
    ));
    assert!(matches!(
        env.robot_state(9),
        Err(CrowdError::EnvOutOfRange { .. })
    ));
    let mut out = vec![0.0; 6];
    assert!(matches!(
        env.orca_robot_actions(-0.1, crowdsim::VelocitySource::Oracle, &mut out),
        Err(CrowdError::InvalidArgument {
            what: "safety_space",
            ..
        })
    ));
    assert!(env
        .orca_robot_actions(0.0, crowdsim::VelocitySource::Oracle, &mut out[..4])
        .is_err());
    let mut bad = env.oracle_human_states(0).unwrap()[0];
    bad.velocity.x = f64::NAN;
    assert!(matches!(
        env.oracle_set_human_state(0, 0, bad),
        Err(CrowdError::InvalidArgument { .. })
    ));
    let mut bad_robot = env.robot_state(0).unwrap();
    bad_robot.radius = -1.0;
    assert!(env.oracle_set_robot_state(0, bad_robot).is_err());
    // Nothing stepped on error: step counters are still 0.
    assert_eq!(env.episode_steps(), vec![0, 0, 0]);
}

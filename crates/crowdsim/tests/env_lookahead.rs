//! One-step lookahead: the oracle predictor reproduces the real step, the
//! constant-velocity predictor is exact for constant-velocity humans.

mod common;

use crowdsim::config::{Kinematics, Observability};
use crowdsim::{BatchEnv, CrowdError, EnvConfig, Predictor, Vec2};
use rand::{Rng, SeedableRng};

struct Look {
    robot: Vec<f64>,
    reward: Vec<f64>,
    done: Vec<bool>,
    humans: Vec<f64>,
}

fn look(env: &BatchEnv, p: Predictor, candidates: Option<&[f64]>) -> Look {
    let n = env.num_envs();
    let a = candidates.map_or(81, |c| c.len() / 2);
    let mut l = Look {
        robot: vec![0.0; n * a * 9],
        reward: vec![0.0; n * a],
        done: vec![false; n * a],
        humans: vec![0.0; n * env.num_humans() * env.human_dim()],
    };
    env.lookahead(
        p,
        candidates,
        &mut l.robot,
        &mut l.reward,
        &mut l.done,
        &mut l.humans,
    )
    .unwrap();
    l
}

#[test]
fn oracle_lookahead_matches_the_real_step() {
    let configs = [
        EnvConfig::default(),
        EnvConfig {
            robot_visible: true,
            observability: Observability::Full,
            ..EnvConfig::default()
        },
        EnvConfig {
            kinematics: Kinematics::Unicycle,
            discomfort_scale_by_time_step: true,
            ..EnvConfig::default()
        },
        EnvConfig {
            obstacles: vec![vec![[-1.0, 0.0], [1.0, 0.0]]],
            num_humans: 8,
            ..EnvConfig::default()
        },
    ];
    let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
    let mut compared = 0;
    let mut terminal = 0;
    for config in configs {
        let n = 16;
        let mut env = BatchEnv::new(config, n, 2).unwrap();
        env.reset(&(0..n as u64).collect::<Vec<u64>>()).unwrap();
        let hd = env.num_humans() * env.human_dim();
        for _ in 0..60 {
            let l = look(&env, Predictor::Oracle, None);
            let active = env.active().to_vec();
            // Half random, half straight at the goal so that episodes end too.
            let actions: Vec<u32> = (0..n)
                .map(|k| {
                    if k % 2 == 0 {
                        rng.random_range(0..81)
                    } else {
                        1 + 4 * 5 + 4
                    }
                })
                .collect();
            env.step_discrete(&actions).unwrap();
            for k in (0..n).filter(|&k| active[k]) {
                let a = actions[k] as usize;
                let row = (k * 81 + a) * 9;
                assert_eq!(&l.robot[row..row + 9], &env.robot_obs()[k * 9..k * 9 + 9]);
                assert_eq!(l.reward[k * 81 + a], env.reward()[k]);
                assert_eq!(l.done[k * 81 + a], env.terminated()[k]);
                assert_eq!(
                    &l.humans[k * hd..(k + 1) * hd],
                    &env.human_obs()[k * hd..(k + 1) * hd]
                );
                compared += 1;
                terminal += env.terminated()[k] as usize;
            }
        }
    }
    assert!(
        compared > 1000 && terminal > 10,
        "{compared} compared, {terminal} terminal"
    );
}

#[test]
fn constant_velocity_is_exact_for_constant_velocity_humans() {
    // One human alone crosses the circle in a straight line at v_pref
    // (the robot is invisible to it) until it is within 1 m of its goal.
    let config = EnvConfig {
        num_humans: 1,
        observability: Observability::Full,
        ..EnvConfig::default()
    };
    let mut env = common::single(config, 21);
    common::place_robot(
        &mut env,
        0,
        Vec2::new(-50.0, -50.0),
        Vec2::new(-50.0, -40.0),
    );
    let first = look(&env, Predictor::ConstantVelocity, None);
    let stat = look(&env, Predictor::Static, None);
    // First frame: no motion seen yet, so constant velocity = static.
    assert_eq!(first.humans, stat.humans);
    assert_eq!(first.reward, stat.reward);
    env.step_discrete(&[0]).unwrap();
    let mut checked = 0;
    loop {
        let h = env.oracle_human_states(0).unwrap()[0];
        if (h.goal - h.position).norm() < 1.3 {
            break;
        }
        let cv = look(&env, Predictor::ConstantVelocity, None);
        let st = look(&env, Predictor::Static, None);
        assert_eq!(&st.humans[..2], &[h.position.x, h.position.y]);
        env.step_discrete(&[0]).unwrap();
        let now = env.human_obs();
        for (c, (p, o)) in cv.humans.iter().zip(now).enumerate() {
            assert!((p - o).abs() < 1e-12, "column {c}: {p} vs {o}");
        }
        checked += 1;
    }
    assert!(checked > 15, "{checked}");
}

#[test]
fn continuous_candidates_agree_with_the_discrete_set() {
    let mut env = BatchEnv::new(EnvConfig::default(), 8, 1).unwrap();
    env.reset(&(40..48).collect::<Vec<u64>>()).unwrap();
    for _ in 0..5 {
        env.step_discrete(&[12; 8]).unwrap();
    }
    let table = env.discrete_actions();
    let d = look(&env, Predictor::ConstantVelocity, None);
    let c = look(&env, Predictor::ConstantVelocity, Some(&table));
    for (x, y) in d.robot.iter().zip(&c.robot) {
        assert!((x - y).abs() < 1e-12);
    }
    for (x, y) in d.reward.iter().zip(&c.reward) {
        assert!((x - y).abs() < 1e-12);
    }
    assert_eq!(d.done, c.done);
    assert_eq!(d.humans, c.humans);
    // A custom 3-action set.
    let three = [0.0, 0.0, 0.0, 1.0, 1.0, 0.0];
    let l = look(&env, Predictor::Static, Some(&three));
    assert_eq!(l.reward.len(), 8 * 3);
}

#[test]
fn lookahead_rejects_bad_buffers_and_candidates() {
    let mut env = BatchEnv::new(EnvConfig::default(), 2, 1).unwrap();
    let mut r = vec![0.0; 2 * 81 * 9];
    let mut w = vec![0.0; 2 * 81];
    let mut d = vec![false; 2 * 81];
    let mut h = vec![0.0; 2 * 5 * 4];
    assert!(matches!(
        env.lookahead(Predictor::Static, None, &mut r, &mut w, &mut d, &mut h),
        Err(CrowdError::NotReset { .. })
    ));
    env.reset(&[0, 1]).unwrap();
    env.lookahead(Predictor::Static, None, &mut r, &mut w, &mut d, &mut h)
        .unwrap();
    assert!(matches!(
        env.lookahead(Predictor::Static, None, &mut r[..9], &mut w, &mut d, &mut h),
        Err(CrowdError::WrongLength {
            what: "out_robot",
            ..
        })
    ));
    assert!(matches!(
        env.lookahead(
            Predictor::Static,
            Some(&[0.0, f64::NAN]),
            &mut r[..18],
            &mut w[..2],
            &mut d[..2],
            &mut h
        ),
        Err(CrowdError::NonFiniteCandidate { index: 0 })
    ));
    assert!(env
        .lookahead(
            Predictor::Static,
            Some(&[0.0]),
            &mut r,
            &mut w,
            &mut d,
            &mut h
        )
        .is_err());
    assert!(env
        .lookahead(Predictor::Static, Some(&[]), &mut r, &mut w, &mut d, &mut h)
        .is_err());
}

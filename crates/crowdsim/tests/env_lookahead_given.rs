//! `lookahead_given`: the humans' next positions from the caller (a learned
//! predictor) take the place of a built-in predictor's, in the current
//! observation's row order.

use crowdsim::config::{Kinematics, Observability};
use crowdsim::observation::HumanOrder;
use crowdsim::{BatchEnv, CrowdError, EnvConfig, Predictor};

#[derive(Debug, PartialEq)]
struct Look {
    robot: Vec<f64>,
    reward: Vec<f64>,
    done: Vec<bool>,
    humans: Vec<f64>,
}

fn buffers(env: &BatchEnv) -> Look {
    let n = env.num_envs();
    Look {
        robot: vec![0.0; n * 81 * 9],
        reward: vec![0.0; n * 81],
        done: vec![false; n * 81],
        humans: vec![0.0; n * env.num_humans() * env.human_dim()],
    }
}

fn builtin(env: &BatchEnv, p: Predictor) -> Look {
    let mut l = buffers(env);
    env.lookahead(
        p,
        None,
        &mut l.robot,
        &mut l.reward,
        &mut l.done,
        &mut l.humans,
    )
    .unwrap();
    l
}

fn given(env: &BatchEnv, predicted: &[f64]) -> Result<Look, CrowdError> {
    let mut l = buffers(env);
    env.lookahead_given(
        predicted,
        None,
        &mut l.robot,
        &mut l.reward,
        &mut l.done,
        &mut l.humans,
    )?;
    Ok(l)
}

/// What a caller would compute as constant velocity from the observed rows:
/// 2p - p_prev per row (p_prev = p on an episode's first frame), in the
/// current observation's row order. `prev` holds the previous observation's
/// positions by simulator index.
fn constant_velocity_rows(env: &BatchEnv, prev: &[Vec<[f64; 2]>]) -> Vec<f64> {
    let (h, d) = (env.num_humans(), env.human_dim());
    let shuffle = env.config().shuffle_humans;
    let mut out = Vec::with_capacity(env.num_envs() * h * 2);
    for (k, (&seed, &steps)) in env.seeds().iter().zip(&env.episode_steps()).enumerate() {
        let order = HumanOrder::of_step(shuffle, seed, steps, h);
        for j in 0..h {
            let row = &env.human_obs()[(k * h + j) * d..];
            let i = order.human(j);
            let [qx, qy] = prev[k][i];
            out.push(row[0] + (row[0] - qx));
            out.push(row[1] + (row[1] - qy));
        }
    }
    out
}

/// The observed positions of every env by simulator index.
fn positions_by_index(env: &BatchEnv) -> Vec<Vec<[f64; 2]>> {
    let (h, d) = (env.num_humans(), env.human_dim());
    let shuffle = env.config().shuffle_humans;
    env.seeds()
        .iter()
        .zip(&env.episode_steps())
        .enumerate()
        .map(|(k, (&seed, &steps))| {
            let order = HumanOrder::of_step(shuffle, seed, steps, h);
            let mut by_index = vec![[0.0; 2]; h];
            for j in 0..h {
                let row = &env.human_obs()[(k * h + j) * d..];
                by_index[order.human(j)] = [row[0], row[1]];
            }
            by_index
        })
        .collect()
}

/// Given the constant-velocity ends, every output equals the built-in
/// predictor's: robot rows, rewards, done flags and predicted positions bit
/// for bit; the velocity (full) and orientation columns, (end - p) / dt
/// against (p - p_prev) / dt, to rounding.
fn check_equals_constant_velocity(config: EnvConfig) {
    let n = 6;
    let mut env = BatchEnv::new(config, n, 2).unwrap();
    env.reset(&(300..300 + n as u64).collect::<Vec<u64>>())
        .unwrap();
    let (h, d) = (env.num_humans(), env.human_dim());
    let mut prev = positions_by_index(&env);
    let mut compared = 0;
    for t in 0..40 {
        let cv = builtin(&env, Predictor::ConstantVelocity);
        let g = given(&env, &constant_velocity_rows(&env, &prev)).unwrap();
        assert_eq!(g.robot, cv.robot, "step {t}");
        assert_eq!(g.reward, cv.reward, "step {t}");
        assert_eq!(g.done, cv.done, "step {t}");
        for (row, (a, b)) in g.humans.chunks(d).zip(cv.humans.chunks(d)).enumerate() {
            assert_eq!(&a[..2], &b[..2], "step {t} row {row}: positions");
            for c in 2..d {
                assert!((a[c] - b[c]).abs() < 1e-9, "step {t} row {row} col {c}");
            }
        }
        compared += n * h;
        // An ended env is frozen with the frame before its last step as its previous one.
        let active = env.active().to_vec();
        for (k, now) in positions_by_index(&env).into_iter().enumerate() {
            if active[k] {
                prev[k] = now;
            }
        }
        if !active.contains(&true) {
            break;
        }
        let actions: Vec<u32> = (0..n as u32).map(|k| (7 * k + t) % 81).collect();
        env.step_discrete(&actions).unwrap();
    }
    assert!(compared > 100, "{compared}");
}

#[test]
fn given_constant_velocity_ends_equal_the_builtin_predictor() {
    check_equals_constant_velocity(EnvConfig::default());
}

#[test]
fn given_constant_velocity_ends_equal_the_builtin_predictor_in_full_observability() {
    check_equals_constant_velocity(EnvConfig {
        observability: Observability::Full,
        kinematics: Kinematics::Unicycle,
        ..EnvConfig::default()
    });
}

#[test]
fn given_rows_follow_the_shuffled_current_observation() {
    check_equals_constant_velocity(EnvConfig {
        shuffle_humans: true,
        ..EnvConfig::default()
    });
}

#[test]
fn given_current_positions_equal_the_static_predictor_bit_for_bit() {
    for shuffle_humans in [false, true] {
        let config = EnvConfig {
            shuffle_humans,
            observability: Observability::Full,
            ..EnvConfig::default()
        };
        let mut env = BatchEnv::new(config, 4, 1).unwrap();
        env.reset(&[5, 6, 7, 8]).unwrap();
        for _ in 0..10 {
            // The current rows' own positions, whatever their order.
            let d = env.human_dim();
            let here: Vec<f64> = env
                .human_obs()
                .chunks(d)
                .flat_map(|r| [r[0], r[1]])
                .collect();
            assert_eq!(
                given(&env, &here).unwrap(),
                builtin(&env, Predictor::Static)
            );
            env.step_discrete(&[3, 30, 50, 70]).unwrap();
        }
    }
}

#[test]
fn a_wrong_row_order_changes_the_prediction() {
    // The mapping is real: swapping two rows' predictions moves two humans.
    let config = EnvConfig {
        shuffle_humans: true,
        ..EnvConfig::default()
    };
    let mut env = BatchEnv::new(config, 1, 1).unwrap();
    env.reset(&[11]).unwrap();
    env.step_discrete(&[0]).unwrap();
    env.step_discrete(&[0]).unwrap();
    let prev = positions_by_index(&env);
    env.step_discrete(&[0]).unwrap();
    let mut rows = constant_velocity_rows(&env, &prev);
    let right = given(&env, &rows).unwrap();
    rows.swap(0, 2);
    rows.swap(1, 3);
    let wrong = given(&env, &rows).unwrap();
    assert_ne!(right.humans, wrong.humans);
}

#[test]
fn given_rejects_bad_lengths_and_non_finite_values() {
    let mut env = BatchEnv::new(EnvConfig::default(), 2, 1).unwrap();
    let ok = vec![0.0; 2 * 5 * 2];
    assert!(matches!(given(&env, &ok), Err(CrowdError::NotReset { .. })));
    env.reset(&[0, 1]).unwrap();
    given(&env, &ok).unwrap();
    for len in [0, 19, 21, 2 * 5 * 4] {
        assert!(
            matches!(
                given(&env, &vec![0.0; len]),
                Err(CrowdError::WrongLength {
                    what: "predicted",
                    ..
                })
            ),
            "{len}"
        );
    }
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut p = ok.clone();
        p[13] = bad;
        match given(&env, &p) {
            Err(CrowdError::InvalidArgument { what, message }) => {
                assert_eq!(what, "predicted");
                assert!(message.contains("[1, 1, 1]"), "{message}");
            }
            other => panic!("{other:?}"),
        }
    }
}

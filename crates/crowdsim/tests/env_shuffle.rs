//! `shuffle_humans`: the observed rows of the humans follow a permutation
//! drawn from the episode seed and step; the dynamics, the rewards and the
//! predictors' pairing of each human with itself do not change.

use crowdsim::config::{Observability, MAX_HUMANS};
use crowdsim::observation::HumanOrder;
use crowdsim::{BatchEnv, EnvConfig, Predictor};
use rand::{Rng, SeedableRng};

struct Look {
    robot: Vec<f64>,
    reward: Vec<f64>,
    done: Vec<bool>,
    humans: Vec<f64>,
}

fn look(env: &BatchEnv, p: Predictor) -> Look {
    let n = env.num_envs();
    let mut l = Look {
        robot: vec![0.0; n * 81 * 9],
        reward: vec![0.0; n * 81],
        done: vec![false; n * 81],
        humans: vec![0.0; n * env.num_humans() * env.human_dim()],
    };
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

/// `rows` (H x d of one env) reordered by `order`: row j = rows[order.human(j)].
fn permuted(rows: &[f64], order: HumanOrder, d: usize) -> Vec<f64> {
    (0..rows.len() / d)
        .flat_map(|j| rows[order.human(j) * d..(order.human(j) + 1) * d].to_vec())
        .collect()
}

fn pair(config: EnvConfig, n: usize) -> (BatchEnv, BatchEnv) {
    let shuffled = EnvConfig {
        shuffle_humans: true,
        ..config.clone()
    };
    let seeds: Vec<u64> = (0..n as u64).map(|s| 100 + s).collect();
    let mut plain = BatchEnv::new(config, n, 2).unwrap();
    let mut shuf = BatchEnv::new(shuffled, n, 2).unwrap();
    plain.reset(&seeds).unwrap();
    shuf.reset(&seeds).unwrap();
    (plain, shuf)
}

#[test]
fn order_is_a_permutation_fixed_by_seed_and_step() {
    for n in 1..=MAX_HUMANS {
        for (seed, step) in [(0u64, 0u32), (7, 3), (u64::MAX, u32::MAX)] {
            let order = HumanOrder::of_step(true, seed, step, n);
            assert_eq!(order, HumanOrder::of_step(true, seed, step, n));
            let mut seen: Vec<usize> = (0..n).map(|j| order.human(j)).collect();
            seen.sort_unstable();
            assert_eq!(seen, (0..n).collect::<Vec<_>>(), "n {n}");
        }
    }
    // Off: the simulator's index order.
    let off = HumanOrder::of_step(false, 7, 3, 5);
    assert!((0..5).all(|j| off.human(j) == j));
}

#[test]
fn order_changes_from_step_to_step_and_seed_to_seed() {
    let rows = |seed, step| -> Vec<usize> {
        let o = HumanOrder::of_step(true, seed, step, 5);
        (0..5).map(|j| o.human(j)).collect()
    };
    let steps: std::collections::HashSet<Vec<usize>> = (0..100).map(|t| rows(1, t)).collect();
    let seeds: std::collections::HashSet<Vec<usize>> = (0..100).map(|s| rows(s, 0)).collect();
    // 120 orders of 5: 100 uniform draws hit about 68 distinct ones.
    assert!(
        steps.len() > 40 && seeds.len() > 40,
        "{} {}",
        steps.len(),
        seeds.len()
    );
}

#[test]
fn shuffle_is_off_by_default_and_absent_from_the_json() {
    let c = EnvConfig::default();
    assert!(!c.shuffle_humans);
    assert!(!c.to_json().contains("shuffle_humans"));
    let on = EnvConfig::from_json(r#"{"shuffle_humans": true}"#).unwrap();
    assert!(on.shuffle_humans && on.to_json().contains(r#""shuffle_humans":true"#));
    assert_eq!(EnvConfig::from_json(&on.to_json()).unwrap(), on);
    let err = EnvConfig::from_json(r#"{"shuffle_humans": 1}"#).unwrap_err();
    assert_eq!(err.field, "shuffle_humans");
}

#[test]
fn off_rows_are_the_simulator_index() {
    let mut env = BatchEnv::new(EnvConfig::default(), 3, 1).unwrap();
    env.reset(&[4, 5, 6]).unwrap();
    for _ in 0..20 {
        env.step_discrete(&[3, 40, 77]).unwrap();
        for k in 0..3 {
            for (j, h) in env.oracle_human_states(k).unwrap().iter().enumerate() {
                let row = &env.human_obs()[(k * 5 + j) * 4..(k * 5 + j + 1) * 4];
                assert_eq!(row, &[h.position.x, h.position.y, h.theta, h.radius]);
            }
        }
    }
}

#[test]
fn shuffled_observations_are_the_plain_ones_permuted_and_nothing_else_changes() {
    for observability in [Observability::Partial, Observability::Full] {
        let config = EnvConfig {
            observability,
            num_humans: 7,
            ..EnvConfig::default()
        };
        let n = 8;
        let (mut plain, mut shuf) = pair(config, n);
        plain.set_autoreset(500, 1);
        shuf.set_autoreset(500, 1);
        let d = plain.human_dim();
        let hd = 7 * d;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let mut moved = 0;
        for step in 0..150 {
            if step > 0 {
                let actions: Vec<u32> = (0..n).map(|_| rng.random_range(0..81)).collect();
                plain.step_discrete(&actions).unwrap();
                shuf.step_discrete(&actions).unwrap();
            }
            assert_eq!(plain.robot_obs(), shuf.robot_obs());
            assert_eq!(plain.reward(), shuf.reward());
            assert_eq!(plain.event(), shuf.event());
            let steps = shuf.episode_steps();
            let seeds = shuf.seeds();
            for k in 0..n {
                let order = HumanOrder::of_step(true, seeds[k], steps[k], 7);
                let want = permuted(&plain.human_obs()[k * hd..(k + 1) * hd], order, d);
                assert_eq!(&shuf.human_obs()[k * hd..(k + 1) * hd], &want[..]);
                moved += (want != plain.human_obs()[k * hd..(k + 1) * hd]) as usize;
            }
        }
        assert!(moved > 100 * n, "rows moved in only {moved} observations");
        // Autoresets happened, so the test covered new seeds at step 0 as well.
        assert!(shuf.seeds().iter().any(|&s| s >= 500));
    }
}

#[test]
fn lookahead_rows_follow_the_next_observation_and_pair_each_human_with_itself() {
    let (mut plain, mut shuf) = pair(EnvConfig::default(), 6);
    let d = plain.human_dim();
    let hd = 5 * d;
    for _ in 0..30 {
        for predictor in [
            Predictor::ConstantVelocity,
            Predictor::Static,
            Predictor::Oracle,
        ] {
            let (p, s) = (look(&plain, predictor), look(&shuf, predictor));
            assert_eq!(p.robot, s.robot);
            assert_eq!(p.reward, s.reward);
            assert_eq!(p.done, s.done);
            // The prediction is the unshuffled one (each human's own finite
            // difference), in the row order of the step it predicts.
            for (k, (&seed, &steps)) in shuf.seeds().iter().zip(&shuf.episode_steps()).enumerate() {
                let order = HumanOrder::of_step(true, seed, steps + 1, 5);
                let want = permuted(&p.humans[k * hd..(k + 1) * hd], order, d);
                assert_eq!(&s.humans[k * hd..(k + 1) * hd], &want[..]);
            }
        }
        // The oracle's predicted frame is the next observation, rows included.
        let oracle = look(&shuf, Predictor::Oracle);
        let active = shuf.active().to_vec();
        let actions = [0u32, 5, 17, 33, 60, 80];
        plain.step_discrete(&actions).unwrap();
        shuf.step_discrete(&actions).unwrap();
        for k in (0..6).filter(|&k| active[k]) {
            assert_eq!(
                &oracle.humans[k * hd..(k + 1) * hd],
                &shuf.human_obs()[k * hd..(k + 1) * hd]
            );
        }
    }
}

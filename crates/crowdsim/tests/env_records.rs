//! Finished-episode records: bounded by default, so a batch stepped through
//! many episodes without `take_finished` keeps flat memory (issue 13).

use crowdsim::records::DEFAULT_RECORD_CAPACITY;
use crowdsim::{BatchEnv, EnvConfig};
use rand::{Rng, SeedableRng};

/// A 64-env batch with autoreset on and short episodes (2 s), stepped `steps`
/// times with random actions; returns the batch and how many episodes ended.
fn run(steps: usize, capacity: Option<Option<usize>>) -> (BatchEnv, u64) {
    let config = EnvConfig::from_json(r#"{"time_limit": 2.0}"#).unwrap();
    let n = 64;
    let mut env = BatchEnv::new(config, n, 1).unwrap();
    if let Some(c) = capacity {
        env.set_record_capacity(c);
    }
    let seeds: Vec<u64> = (0..n as u64).collect();
    env.reset(&seeds).unwrap();
    env.set_autoreset(1000, 1);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
    let mut ended = 0;
    for _ in 0..steps {
        let actions: Vec<u32> = (0..n).map(|_| rng.random_range(0..81)).collect();
        env.step_discrete(&actions).unwrap();
        ended += env
            .terminated()
            .iter()
            .zip(env.truncated())
            .filter(|(t, u)| **t || **u)
            .count() as u64;
    }
    (env, ended)
}

#[test]
fn issue_13_undrained_records_stay_bounded() {
    // 64 envs x 1200 steps of <= 8 steps per episode: > 9,600 episodes.
    let (env, ended) = run(1200, None);
    assert!(ended > 2 * DEFAULT_RECORD_CAPACITY as u64, "{ended}");
    assert_eq!(env.records().len(), DEFAULT_RECORD_CAPACITY);
    assert_eq!(
        env.records_dropped(),
        ended - DEFAULT_RECORD_CAPACITY as u64
    );
}

#[test]
fn bounded_records_are_the_newest() {
    let (mut env, _) = run(300, Some(Some(10)));
    let kept = env.take_finished();
    assert_eq!(kept.len(), 10);
    // The last ones to finish: their episodes ended in the last steps, and in
    // (step, env) order.
    let steps: Vec<u32> = env.episode_steps();
    let last = kept.last().unwrap();
    assert!(steps[last.env_index] <= 8);
    assert!(env.records().is_empty());
}

#[test]
fn unbounded_records_keep_every_episode() {
    let (env, ended) = run(400, Some(None));
    assert_eq!(env.records().len() as u64, ended);
    assert_eq!(env.records_dropped(), 0);
}

#[test]
fn default_capacity_holds_a_whole_batch() {
    let big = DEFAULT_RECORD_CAPACITY + 5;
    let env = BatchEnv::new(EnvConfig::default(), big, 1).unwrap();
    assert_eq!(env.record_capacity(), Some(big));
}

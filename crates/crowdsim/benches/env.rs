//! Environment throughput: env-steps per second (circle crossing, 5 humans,
//! 256 envs with autoreset, fixed pseudo-random discrete actions) on one
//! thread and on every thread, and lookahead decisions per second (81
//! candidates, constant-velocity predictor).
//!
//! `cargo bench -p crowdsim --bench env -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use crowdsim::{BatchEnv, EnvConfig, Predictor};

const NUM_ENVS: usize = 256;
/// Steps per measured iteration (one action table reused, so no allocation in the loop).
const STEPS: usize = 16;

fn actions_table() -> Vec<Vec<u32>> {
    // A fixed LCG stream of actions: deterministic, cheap, all 81 actions used.
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    (0..STEPS)
        .map(|_| {
            (0..NUM_ENVS)
                .map(|_| {
                    x = x
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    ((x >> 33) % 81) as u32
                })
                .collect()
        })
        .collect()
}

fn make_env(num_threads: usize) -> BatchEnv {
    let mut env = BatchEnv::new(EnvConfig::default(), NUM_ENVS, num_threads).unwrap();
    let seeds: Vec<u64> = (0..NUM_ENVS as u64).collect();
    env.reset(&seeds).unwrap();
    env.set_autoreset(10_000, 1);
    env
}

fn bench_step(c: &mut Criterion) {
    let actions = actions_table();
    let mut group = c.benchmark_group("env_step_circle5");
    group.throughput(Throughput::Elements((NUM_ENVS * STEPS) as u64));
    for (name, threads) in [("1_thread", 1usize), ("all_threads", 0)] {
        let mut env = make_env(threads);
        let label = format!("{name}({})", env.num_threads());
        group.bench_function(BenchmarkId::from_parameter(label), |b| {
            b.iter(|| {
                for a in &actions {
                    env.step_discrete(a).unwrap();
                }
                env.take_finished().len()
            })
        });
    }
    group.finish();
}

fn bench_lookahead(c: &mut Criterion) {
    let mut group = c.benchmark_group("lookahead_81_circle5");
    group.throughput(Throughput::Elements(NUM_ENVS as u64));
    for (name, threads) in [("1_thread", 1usize), ("all_threads", 0)] {
        let mut env = make_env(threads);
        env.step_discrete(&vec![3; NUM_ENVS]).unwrap();
        let a = env.num_actions();
        let h = env.num_humans() * env.human_dim();
        let mut robot = vec![0.0; NUM_ENVS * a * 9];
        let mut reward = vec![0.0; NUM_ENVS * a];
        let mut done = vec![false; NUM_ENVS * a];
        let mut humans = vec![0.0; NUM_ENVS * h];
        let label = format!("{name}({})", env.num_threads());
        group.bench_function(BenchmarkId::from_parameter(label), |b| {
            b.iter(|| {
                env.lookahead(
                    Predictor::ConstantVelocity,
                    None,
                    &mut robot,
                    &mut reward,
                    &mut done,
                    &mut humans,
                )
                .unwrap();
                reward[0]
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_step, bench_lookahead);
criterion_main!(benches);

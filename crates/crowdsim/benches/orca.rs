//! ORCA throughput: agent-steps per second for a 1,000-agent RVO2 circle
//! (one thread and rayon's default pool), and one 5-agent ORCA step as the
//! episode layer runs it (compute_new_velocity for each of 5 humans).

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use crowdsim::orca::{compute_new_velocity, AgentState, Obstacles, OrcaScratch, RvoSimulator};
use crowdsim::Vec2;
use std::hint::black_box;

/// RVO2's Circle parameters, 1,000 agents on a ring of radius 800 (RVO2's
/// spacing), advanced `warmup` steps so that every agent has neighbours.
fn circle_sim(n: usize, warmup: usize) -> (RvoSimulator, Vec<Vec2>) {
    let mut sim = RvoSimulator::new(0.25, 15.0, 10, 10.0, 10.0, 1.5, 2.0, Vec2::zeros()).unwrap();
    let ring = 200.0 * n as f64 / 250.0;
    let goals: Vec<Vec2> = (0..n)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / n as f64;
            let p = ring * Vec2::new(a.cos(), a.sin());
            sim.add_agent(p).unwrap();
            -p
        })
        .collect();
    for _ in 0..warmup {
        set_prefs(&mut sim, &goals);
        sim.do_step();
    }
    set_prefs(&mut sim, &goals);
    (sim, goals)
}

fn set_prefs(sim: &mut RvoSimulator, goals: &[Vec2]) {
    for (i, g) in goals.iter().enumerate() {
        let d = g - sim.agent_position(i).unwrap();
        let pref = if d.norm() > 1.0 { d / d.norm() } else { d };
        sim.set_agent_pref_velocity(i, pref).unwrap();
    }
}

fn bench_circle(c: &mut Criterion) {
    let n = 1000;
    let (sim, _) = circle_sim(n, 100);
    let mut group = c.benchmark_group("orca_circle_1000");
    group.throughput(Throughput::Elements(n as u64));
    group.bench_function("do_step_all_threads", |b| {
        b.iter_batched_ref(|| sim.clone(), |s| s.do_step(), BatchSize::SmallInput)
    });
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    group.bench_function("do_step_1_thread", |b| {
        pool.install(|| b.iter_batched_ref(|| sim.clone(), |s| s.do_step(), BatchSize::SmallInput))
    });
    group.finish();
}

/// The states of five CrowdNav humans (radius 0.3, v_pref 1, τ 5, 10
/// neighbours) crossing a 4 m circle, one per step of an ORCA episode.
fn five_human_episode() -> Vec<Vec<AgentState>> {
    let mut sim = RvoSimulator::new(0.25, 10.0, 10, 5.0, 5.0, 0.3, 1.0, Vec2::zeros()).unwrap();
    let goals: Vec<Vec2> = (0..5)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / 5.0 + 0.1 * i as f64;
            let p = 4.0 * Vec2::new(a.cos(), a.sin());
            sim.add_agent(p).unwrap();
            -p
        })
        .collect();
    let mut states = Vec::new();
    for _ in 0..40 {
        for (i, g) in goals.iter().enumerate() {
            let d = g - sim.agent_position(i).unwrap();
            let pref = if d.norm() > 1.0 { d / d.norm() } else { d };
            sim.set_agent_pref_velocity(i, pref).unwrap();
        }
        states.push(sim.agents().to_vec());
        sim.do_step();
    }
    states
}

fn bench_five(c: &mut Criterion) {
    let obstacles = Obstacles::new();
    let mut scratch = OrcaScratch::default();
    let states = five_human_episode();
    let mut group = c.benchmark_group("orca_5_agents");
    group.throughput(Throughput::Elements(5));
    // One ORCA step for 5 humans (4 neighbours each), averaged over the
    // 40 states of an episode (approach, jam at the centre, departure).
    group.bench_function("episode_step", |b| {
        let mut k = 0;
        b.iter(|| {
            let agents = &states[k];
            k = (k + 1) % states.len();
            let mut sum = Vec2::zeros();
            for i in 0..agents.len() {
                sum += compute_new_velocity(i, black_box(agents), &obstacles, 0.25, &mut scratch);
            }
            sum
        })
    });
    group.finish();
}

criterion_group!(benches, bench_circle, bench_five);
criterion_main!(benches);

//! RVO2's example scenarios: "Circle" (250 agents to antipodal points) and
//! "Blocks" (100 agents in four groups around four square obstacles).
//!
//! Every agent must arrive and no agent may penetrate an obstacle by more than
//! 1e-3 at any step. Agent overlaps: ORCA (and RVO2 itself: its recordings in
//! tests/data show overlaps up to 0.79 in the dense "circle" runs) only
//! guarantees collision-free motion while the lines are feasible. In a dense
//! jam linear_program3 relaxes them and agents do overlap. So we check ORCA's
//! guarantee exactly: no pair may come to overlap by more than 1e-3 in a step
//! in which both agents found a feasible velocity and each had the other among
//! its neighbours. The worst overlap overall is printed.

use crowdsim::orca::{AgentParams, RvoSimulator};
use crowdsim::Vec2;
use rand::{Rng, SeedableRng};

const OVERLAP_TOL: f64 = 1e-3;

/// Overlap statistics over a run.
#[derive(Default)]
struct Overlaps {
    /// Largest r_i + r_j - distance seen (any pair, any step).
    worst: f64,
    /// Pair-steps overlapping by more than the tolerance.
    count: usize,
    /// Agent-steps in which linear_program3 chose the velocity.
    lp3_agent_steps: usize,
}

fn is_neighbor(sim: &RvoSimulator, i: usize, j: usize) -> bool {
    (0..sim.agent_num_agent_neighbors(i).unwrap())
        .any(|k| sim.agent_agent_neighbor(i, k).unwrap() == j)
}

/// Checks ORCA's guarantee after a step and updates the statistics.
fn check_overlaps(sim: &RvoSimulator, step: usize, stats: &mut Overlaps) {
    let agents = sim.agents();
    let lp3: Vec<bool> = (0..agents.len())
        .map(|i| sim.agent_used_lp3(i).unwrap())
        .collect();
    stats.lp3_agent_steps += lp3.iter().filter(|&&b| b).count();
    for i in 0..agents.len() {
        for j in i + 1..agents.len() {
            let d = (agents[i].position - agents[j].position).norm();
            let overlap = agents[i].radius + agents[j].radius - d;
            stats.worst = stats.worst.max(overlap);
            if overlap > OVERLAP_TOL {
                stats.count += 1;
                let guaranteed =
                    !lp3[i] && !lp3[j] && is_neighbor(sim, i, j) && is_neighbor(sim, j, i);
                assert!(
                    !guaranteed,
                    "step {step}: agents {i} and {j} overlap by {overlap} although both had \
                     feasible ORCA velocities"
                );
            }
        }
    }
}

/// Distance from `p` to segment a-b.
fn dist_to_segment(a: Vec2, b: Vec2, p: Vec2) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    (p - (a + t * ab)).norm()
}

/// How deep a disc (centre `p`, radius `r`) reaches into a convex CCW polygon.
fn penetration(polygon: &[Vec2], p: Vec2, r: f64) -> f64 {
    let n = polygon.len();
    let inside = (0..n).all(|i| {
        let (a, b) = (polygon[i], polygon[(i + 1) % n]);
        (b - a).perp(&(p - a)) > 0.0
    });
    let d = (0..n)
        .map(|i| dist_to_segment(polygon[i], polygon[(i + 1) % n], p))
        .fold(f64::INFINITY, f64::min);
    if inside {
        r + d
    } else {
        r - d
    }
}

/// RVO2 examples: the goal direction, unit length when farther than 1.
fn goal_pref(p: Vec2, goal: Vec2) -> Vec2 {
    let g = goal - p;
    if g.norm_squared() > 1.0 {
        g / g.norm()
    } else {
        g
    }
}

#[test]
fn orca_circle_250_agents_all_arrive_and_feasible_steps_never_overlap() {
    // RVO2's Circle example, full size.
    let mut sim = RvoSimulator::new(0.25, 15.0, 10, 10.0, 10.0, 1.5, 2.0, Vec2::zeros()).unwrap();
    let n = 250;
    let mut goals = Vec::new();
    for i in 0..n {
        let angle = i as f64 * 2.0 * std::f64::consts::PI / n as f64;
        let p = 200.0 * Vec2::new(angle.cos(), angle.sin());
        sim.add_agent(p).unwrap();
        goals.push(-p);
    }
    let mut stats = Overlaps::default();
    let mut steps = 0;
    loop {
        let arrived = (0..n).all(|i| {
            let r = sim.agent_radius(i).unwrap();
            (sim.agent_position(i).unwrap() - goals[i]).norm_squared() <= r * r
        });
        if arrived {
            break;
        }
        assert!(steps < 4000, "not all agents arrived within 4000 steps");
        for (i, goal) in goals.iter().enumerate() {
            let p = sim.agent_position(i).unwrap();
            sim.set_agent_pref_velocity(i, goal_pref(p, *goal)).unwrap();
        }
        sim.do_step();
        steps += 1;
        check_overlaps(&sim, steps, &mut stats);
    }
    println!(
        "circle: 250 agents arrived in {steps} steps; worst overlap {:.3e}, {} pair-steps \
         overlapping > {OVERLAP_TOL}, none with both agents feasible ({} agent-steps used linear_program3)",
        stats.worst, stats.count, stats.lp3_agent_steps
    );
}

#[test]
fn orca_blocks_100_agents_arrive_without_obstacle_penetration() {
    // RVO2's Blocks example: four 5x5 groups crossing between four squares.
    let mut sim = RvoSimulator::new(0.25, 15.0, 10, 5.0, 5.0, 2.0, 2.0, Vec2::zeros()).unwrap();
    let mut goals = Vec::new();
    for i in 0..5 {
        for j in 0..5 {
            let (x, y) = (55.0 + i as f64 * 10.0, 55.0 + j as f64 * 10.0);
            for (sx, sy) in [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)] {
                sim.add_agent(Vec2::new(sx * x, sy * y)).unwrap();
                goals.push(Vec2::new(-sx * 75.0, -sy * 75.0));
            }
        }
    }
    let squares = [
        [(-10.0, 40.0), (-40.0, 40.0), (-40.0, 10.0), (-10.0, 10.0)],
        [(10.0, 40.0), (10.0, 10.0), (40.0, 10.0), (40.0, 40.0)],
        [(10.0, -40.0), (40.0, -40.0), (40.0, -10.0), (10.0, -10.0)],
        [
            (-10.0, -40.0),
            (-10.0, -10.0),
            (-40.0, -10.0),
            (-40.0, -40.0),
        ],
    ];
    let polygons: Vec<Vec<Vec2>> = squares
        .iter()
        .map(|s| s.iter().map(|&(x, y)| Vec2::new(x, y)).collect())
        .collect();
    for p in &polygons {
        sim.add_obstacle(p).unwrap();
    }
    sim.process_obstacles();

    let n = sim.num_agents();
    assert_eq!(n, 100);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(2009);
    let mut stats = Overlaps::default();
    let mut worst_penetration = f64::NEG_INFINITY;
    let mut steps = 0;
    loop {
        // RVO2's Blocks test: within 20 of the goal.
        let arrived = (0..n).all(|i| (sim.agent_position(i).unwrap() - goals[i]).norm() <= 20.0);
        if arrived {
            break;
        }
        assert!(steps < 4000, "not all agents arrived within 4000 steps");
        for (i, goal) in goals.iter().enumerate() {
            let p = sim.agent_position(i).unwrap();
            // A tiny perturbation breaks symmetric deadlocks (as in RVO2).
            let angle = rng.random::<f64>() * 2.0 * std::f64::consts::PI;
            let dist = rng.random::<f64>() * 1e-4;
            let pref = goal_pref(p, *goal) + dist * Vec2::new(angle.cos(), angle.sin());
            sim.set_agent_pref_velocity(i, pref).unwrap();
        }
        sim.do_step();
        steps += 1;
        check_overlaps(&sim, steps, &mut stats);
        for a in sim.agents() {
            for poly in &polygons {
                worst_penetration = worst_penetration.max(penetration(poly, a.position, a.radius));
            }
        }
        assert!(
            worst_penetration <= OVERLAP_TOL,
            "step {steps}: an agent penetrates an obstacle by {worst_penetration}"
        );
    }
    println!(
        "blocks: 100 agents arrived in {steps} steps; worst obstacle penetration \
         {worst_penetration:.3e}; worst overlap {:.3e}, {} pair-steps overlapping > \
         {OVERLAP_TOL}, none with both agents feasible ({} agent-steps used linear_program3)",
        stats.worst, stats.count, stats.lp3_agent_steps
    );
}

#[test]
fn orca_segment_wall_blocks_head_on_agent() {
    // A single agent heading straight at a segment wall never crosses it.
    let mut sim = RvoSimulator::new(0.1, 5.0, 5, 2.0, 2.0, 0.3, 1.0, Vec2::zeros()).unwrap();
    let id = sim
        .add_agent_with(
            Vec2::new(0.0, -3.0),
            &AgentParams {
                neighbor_dist: 5.0,
                max_neighbors: 5,
                time_horizon: 2.0,
                time_horizon_obst: 2.0,
                radius: 0.3,
                max_speed: 1.0,
                velocity: Vec2::zeros(),
            },
        )
        .unwrap();
    sim.add_obstacle(&[Vec2::new(-2.0, 0.0), Vec2::new(2.0, 0.0)])
        .unwrap();
    sim.process_obstacles();
    for _ in 0..200 {
        sim.set_agent_pref_velocity(id, Vec2::new(0.0, 1.0))
            .unwrap();
        sim.do_step();
        let p = sim.agent_position(id).unwrap();
        assert!(p.y <= -0.3 + OVERLAP_TOL, "agent reached y = {}", p.y);
    }
}

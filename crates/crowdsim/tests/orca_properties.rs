//! The ORCA properties listed in orca-algorithm.md, plus random-input
//! robustness (proptest): never NaN, never above max speed.

use crowdsim::orca::agent_lines::agent_line;
use crowdsim::orca::{compute_new_velocity, AgentState, Line, Obstacles, OrcaScratch};
use crowdsim::Vec2;
use proptest::prelude::*;

mod common;

fn agent(px: f64, py: f64, vx: f64, vy: f64) -> AgentState {
    AgentState {
        position: Vec2::new(px, py),
        velocity: Vec2::new(vx, vy),
        pref_velocity: Vec2::new(vx, vy),
        radius: 0.3,
        max_speed: 1.0,
        neighbor_dist: 10.0,
        max_neighbors: 10,
        time_horizon: 5.0,
        time_horizon_obst: 5.0,
    }
}

fn violation(l: &Line, v: Vec2) -> f64 {
    l.direction.x * (l.point.y - v.y) - l.direction.y * (l.point.x - v.x)
}

fn velocities(agents: &[AgentState], obstacles: &Obstacles, dt: f64) -> Vec<Vec2> {
    let mut scratch = OrcaScratch::default();
    (0..agents.len())
        .map(|i| compute_new_velocity(i, agents, obstacles, dt, &mut scratch))
        .collect()
}

#[test]
fn orca_no_neighbours_gives_pref_clipped_to_max_speed() {
    let mut a = agent(0.0, 0.0, 0.0, 0.0);
    a.pref_velocity = Vec2::new(3.0, 4.0);
    let far = agent(50.0, 0.0, 0.0, 0.0); // beyond neighbor_dist
    let mut scratch = OrcaScratch::default();
    let v = compute_new_velocity(0, &[a, far], &Obstacles::new(), 0.25, &mut scratch);
    assert!((v - Vec2::new(0.6, 0.8)).norm() < 1e-15, "{v:?}");
    assert!(scratch.lines.is_empty() && scratch.agent_neighbors.is_empty());
    a.pref_velocity = Vec2::new(0.3, -0.2);
    let v = compute_new_velocity(0, &[a], &Obstacles::new(), 0.25, &mut scratch);
    assert_eq!(v, Vec2::new(0.3, -0.2));
}

#[test]
fn orca_neighbour_beyond_range_or_max_neighbors_zero_is_ignored() {
    let mut a = agent(0.0, 0.0, 1.0, 0.0);
    let b = agent(1.0, 0.0, -1.0, 0.0);
    let mut scratch = OrcaScratch::default();
    a.max_neighbors = 0;
    let v = compute_new_velocity(0, &[a, b], &Obstacles::new(), 0.25, &mut scratch);
    assert_eq!(v, Vec2::new(1.0, 0.0));
    a.max_neighbors = 10;
    a.neighbor_dist = 1.0; // strictly less than the range counts
    let v = compute_new_velocity(0, &[a, b], &Obstacles::new(), 0.25, &mut scratch);
    assert_eq!(v, Vec2::new(1.0, 0.0));
    a.neighbor_dist = 1.0 + 1e-12;
    let v = compute_new_velocity(0, &[a, b], &Obstacles::new(), 0.25, &mut scratch);
    assert_ne!(v, Vec2::new(1.0, 0.0));
}

#[test]
fn orca_head_on_encounter_is_point_symmetric_and_each_takes_half() {
    // A and B approach head-on, slightly offset; the setup is symmetric
    // under v -> -v about the midpoint.
    let a = agent(-2.0, 0.1, 1.0, 0.0);
    let b = agent(2.0, -0.1, -1.0, 0.0);
    let agents = [a, b];
    let v = velocities(&agents, &Obstacles::new(), 0.25);
    assert!((v[0] + v[1]).norm() < 1e-12, "{v:?}");
    assert!(v[0] != a.velocity, "no avoidance happened");

    // Half responsibility: each line is vel + u/2 with opposite u, and the
    // summed change puts the relative velocity exactly on the VO boundary.
    let la = agent_line(&a, 0, &b, 1, 1.0 / a.time_horizon, 4.0);
    let lb = agent_line(&b, 1, &a, 0, 1.0 / b.time_horizon, 4.0);
    let ua = 2.0 * (la.point - a.velocity);
    let ub = 2.0 * (lb.point - b.velocity);
    assert!((ua + ub).norm() < 1e-12);
    // With pref = current velocity, the new velocity is vel + u/2 for both.
    assert!((v[0] - (a.velocity + ua / 2.0)).norm() < 1e-12);
    // New relative velocity lies on the boundary of the truncated VO: it
    // grazes the combined disc, i.e. the closest approach is exactly r_A + r_B.
    let p = b.position - a.position;
    let rel = v[0] - v[1];
    let t = (p.dot(&rel) / rel.norm_squared()).clamp(0.0, a.time_horizon);
    let closest = (p - t * rel).norm();
    assert!(
        (closest - (a.radius + b.radius)).abs() < 1e-9,
        "closest approach {closest}"
    );
}

#[test]
fn orca_mirror_symmetric_encounter_gives_mirrored_velocities() {
    // Mirror image about the x axis: A and B walk side by side (B = A
    // reflected), C comes head-on along the axis. (In a mirror-image pair the
    // relative velocity is parallel to the offset; if it is not zero RVO2's
    // leg rule meets det(p, w) = 0 and picks the right leg for both, which is
    // not mirror-symmetric. So A and B share their velocity and C is on the axis.)
    let a = agent(-2.0, 0.5, 0.9, 0.0);
    let b = agent(-2.0, -0.5, 0.9, 0.0);
    let c = agent(2.0, 0.0, -0.9, 0.0);
    let v = velocities(&[a, b, c], &Obstacles::new(), 0.25);
    assert!(
        (v[0].x - v[1].x).abs() < 1e-12 && (v[0].y + v[1].y).abs() < 1e-12,
        "{v:?}"
    );
    assert!(v[2].y.abs() < 1e-12, "{v:?}");
    assert!(
        v[0] != a.velocity && v[2] != c.velocity,
        "no avoidance happened: {v:?}"
    );
}

#[test]
fn orca_overlap_is_resolved_within_one_time_step() {
    // Overlapping at rest (distance 0.4 < 0.6): the line uses the time step,
    // so each agent moves (0.6 - 0.4) / 2 apart in exactly one step.
    for dt in [0.25, 0.1] {
        let mut a = agent(0.0, 0.0, 0.0, 0.0);
        let mut b = agent(0.4, 0.0, 0.0, 0.0);
        a.max_speed = 10.0;
        b.max_speed = 10.0;
        let v = velocities(&[a, b], &Obstacles::new(), dt);
        let pa = a.position + dt * v[0];
        let pb = b.position + dt * v[1];
        assert!(
            ((pb - pa).norm() - 0.6).abs() < 1e-12,
            "dt {dt}: distance {}",
            (pb - pa).norm()
        );
        assert!(
            (v[0] - Vec2::new(-0.1 / dt, 0.0)).norm() < 1e-12,
            "dt {dt}: {v:?}"
        );
    }
}

#[test]
fn orca_overlap_with_zero_w_is_deterministic_and_reciprocal() {
    let mut scratch = OrcaScratch::default();
    // Coincident agents at rest: |w| = 0 and |p| = 0.
    let mut a = agent(1.0, 1.0, 0.0, 0.0);
    a.max_speed = 10.0;
    let agents = [a, a];
    let v0 = compute_new_velocity(0, &agents, &Obstacles::new(), 0.25, &mut scratch);
    let v1 = compute_new_velocity(1, &agents, &Obstacles::new(), 0.25, &mut scratch);
    assert!(v0.x.is_finite() && v0.y.is_finite());
    assert!((v0 + v1).norm() < 1e-12 && v0.norm() > 0.1, "{v0:?} {v1:?}");
    // Separated by exactly the combined radius after the step.
    assert!(((v1 - v0).norm() * 0.25 - 0.6).abs() < 1e-12);

    // Overlapping with relative velocity p / dt: w = 0, p != 0: pushed apart.
    let mut a = agent(0.0, 0.0, 0.4, 0.0);
    let mut b = agent(0.2, 0.0, -0.4, 0.0);
    a.max_speed = 10.0;
    b.max_speed = 10.0;
    // w = (vA - vB) - p / dt = 0.8 - 0.2 / 0.25 = 0.
    let v = velocities(&[a, b], &Obstacles::new(), 0.25);
    assert!(
        v[0].x < 0.0 && v[1].x > 0.0 && (v[0] + v[1]).norm() < 1e-12,
        "{v:?}"
    );
}

#[test]
fn orca_lp2_success_result_satisfies_every_line() {
    let agents = [
        agent(0.0, 0.0, 0.5, 0.0),
        agent(4.0, 0.2, -0.5, 0.0),
        agent(2.0, -3.0, 0.0, 0.5),
        agent(1.5, 3.5, 0.1, -0.5),
    ];
    let mut scratch = OrcaScratch::default();
    let mut feasible = 0;
    for i in 0..agents.len() {
        let v = compute_new_velocity(i, &agents, &Obstacles::new(), 0.25, &mut scratch);
        assert_eq!(scratch.lines.len(), 3);
        if scratch.used_lp3 {
            continue;
        }
        feasible += 1;
        for l in &scratch.lines {
            assert!(
                violation(l, v) <= 1e-12,
                "agent {i} violates a line by {}",
                violation(l, v)
            );
        }
    }
    assert!(feasible >= 3, "only {feasible} agents had feasible lines");
}

#[test]
fn orca_obstacle_lines_come_first() {
    let obstacles =
        Obstacles::from_polygons(&[vec![Vec2::new(-1.0, 1.0), Vec2::new(1.0, 1.0)]]).unwrap();
    let a = agent(0.0, 0.0, 0.0, 1.0);
    let b = agent(1.0, 0.0, 0.0, 1.0);
    let mut scratch = OrcaScratch::default();
    let v = compute_new_velocity(0, &[a, b], &obstacles, 0.25, &mut scratch);
    assert_eq!(scratch.num_obstacle_lines, 1);
    assert_eq!(scratch.lines.len(), 2);
    assert!(v.y < 1.0);
}

fn arb_agent() -> impl Strategy<Value = AgentState> {
    (
        (-2.0..2.0f64, -2.0..2.0f64),
        prop_oneof![Just((0.0, 0.0)), (-2.0..2.0f64, -2.0..2.0f64)],
        prop_oneof![Just((0.0, 0.0)), (-2.0..2.0f64, -2.0..2.0f64)],
        (0.0..0.8f64, 0.1..2.0f64, 0.0..5.0f64, 0usize..6),
        (0.1..10.0f64, 0.1..10.0f64),
    )
        .prop_map(
            |(p, v, pref, (radius, max_speed, nd, mn), (th, tho))| AgentState {
                position: Vec2::new(p.0, p.1),
                velocity: Vec2::new(v.0, v.1),
                pref_velocity: Vec2::new(pref.0, pref.1),
                radius,
                max_speed,
                neighbor_dist: nd,
                max_neighbors: mn,
                time_horizon: th,
                time_horizon_obst: tho,
            },
        )
}

/// Agents snapped to a coarse lattice so exact overlaps and coincidences occur.
fn snap(mut a: AgentState, k: u8) -> AgentState {
    if k.is_multiple_of(3) {
        a.position = (a.position * 2.0).map(f64::round) / 2.0;
    }
    a
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]
    #[test]
    fn orca_random_inputs_never_nan_never_above_max_speed(
        agents in prop::collection::vec((arb_agent(), any::<u8>()).prop_map(|(a, k)| snap(a, k)), 1..9),
        with_obstacles in any::<bool>(),
        dt in prop_oneof![Just(0.25), 0.01..1.0f64],
    ) {
        let obstacles = if with_obstacles {
            Obstacles::from_polygons(&[
                vec![Vec2::new(0.5, 0.5), Vec2::new(1.5, 0.5), Vec2::new(1.5, 1.5), Vec2::new(0.5, 1.5)],
                vec![Vec2::new(-2.0, -1.0), Vec2::new(2.0, -1.0)],
                // Non-convex (L-shaped) polygon.
                vec![Vec2::new(-2.0, 0.0), Vec2::new(-1.0, 0.0), Vec2::new(-1.0, 1.0),
                     Vec2::new(-0.5, 1.0), Vec2::new(-0.5, 1.5), Vec2::new(-2.0, 1.5)],
            ]).unwrap()
        } else {
            Obstacles::new()
        };
        let mut scratch = OrcaScratch::default();
        for i in 0..agents.len() {
            let v = compute_new_velocity(i, &agents, &obstacles, dt, &mut scratch);
            prop_assert!(v.x.is_finite() && v.y.is_finite(), "agent {} got {:?}", i, v);
            // Within max speed up to rounding, which linear_program3 makes larger
            // (common::speed_slack; a case in the regressions file is 1.4e-9 over).
            let r = agents[i].max_speed;
            let slack = common::speed_slack(&scratch.lines, scratch.num_obstacle_lines, r,
                                            scratch.used_lp3);
            prop_assert!(v.norm() <= r + slack, "agent {}: |v| {} > {} + {}", i, v.norm(), r, slack);
            for l in &scratch.lines {
                prop_assert!(l.point.x.is_finite() && l.point.y.is_finite());
                prop_assert!((l.direction.norm() - 1.0).abs() < 1e-9);
            }
            if !scratch.used_lp3 {
                for l in &scratch.lines {
                    prop_assert!(violation(l, v) <= 1e-9);
                }
            }
        }
    }
}

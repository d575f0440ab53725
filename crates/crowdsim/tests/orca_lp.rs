//! RVO2's linear programs on hand-made constraint sets.
//!
//! Convention: a line (point p, unit direction d) admits v when
//! det(d, p - v) <= 0, i.e. v lies on the left of the directed line. A line
//! through x = a pointing up (+y) therefore means v.x <= a; pointing down,
//! v.x >= a.

use crowdsim::orca::lp::{linear_program1, linear_program2, linear_program3};
use crowdsim::orca::Line;
use crowdsim::Vec2;
use proptest::prelude::*;

mod common;

fn det(a: Vec2, b: Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}

fn violation(l: &Line, v: Vec2) -> f64 {
    det(l.direction, l.point - v)
}

/// v.x <= a
fn x_at_most(a: f64) -> Line {
    Line {
        point: Vec2::new(a, 0.0),
        direction: Vec2::new(0.0, 1.0),
    }
}

/// v.x >= a
fn x_at_least(a: f64) -> Line {
    Line {
        point: Vec2::new(a, 0.0),
        direction: Vec2::new(0.0, -1.0),
    }
}

/// v.y <= a
fn y_at_most(a: f64) -> Line {
    Line {
        point: Vec2::new(0.0, a),
        direction: Vec2::new(-1.0, 0.0),
    }
}

fn assert_close(a: Vec2, b: Vec2) {
    assert!((a - b).norm() < 1e-12, "{a:?} != {b:?}");
}

#[test]
fn orca_lp_no_constraints_returns_pref_clipped_to_the_disc() {
    let mut r = Vec2::zeros();
    assert_eq!(
        linear_program2(&[], 2.0, Vec2::new(0.5, -1.0), false, &mut r),
        0
    );
    assert_close(r, Vec2::new(0.5, -1.0));
    assert_eq!(
        linear_program2(&[], 2.0, Vec2::new(3.0, 4.0), false, &mut r),
        0
    );
    assert_close(r, Vec2::new(1.2, 1.6));
    // Direction mode: the disc's edge along the (unit) direction.
    assert_eq!(
        linear_program2(&[], 2.0, Vec2::new(0.0, 1.0), true, &mut r),
        0
    );
    assert_close(r, Vec2::new(0.0, 2.0));
}

#[test]
fn orca_lp_projects_on_an_active_line() {
    let mut r = Vec2::zeros();
    let lines = [x_at_most(0.5)];
    assert_eq!(
        linear_program2(&lines, 2.0, Vec2::new(1.0, 0.3), false, &mut r),
        1
    );
    assert_close(r, Vec2::new(0.5, 0.3));
    // An inactive line changes nothing.
    assert_eq!(
        linear_program2(&lines, 2.0, Vec2::new(-1.0, 0.3), false, &mut r),
        1
    );
    assert_close(r, Vec2::new(-1.0, 0.3));
    // Projection clamped by the disc: on x = 0.5, |v| <= 1 gives |y| <= sqrt(0.75).
    // (v_opt is projected unclipped; (2, 1.5) clipped to the disc violates the line.)
    assert_eq!(
        linear_program2(&lines, 1.0, Vec2::new(2.0, 1.5), false, &mut r),
        1
    );
    assert_close(r, Vec2::new(0.5, 0.75f64.sqrt()));
}

#[test]
fn orca_lp_two_lines_meet_at_the_corner() {
    let mut r = Vec2::zeros();
    let lines = [x_at_most(0.5), y_at_most(0.25)];
    assert_eq!(
        linear_program2(&lines, 2.0, Vec2::new(1.0, 1.0), false, &mut r),
        2
    );
    assert_close(r, Vec2::new(0.5, 0.25));
}

#[test]
fn orca_lp1_line_outside_the_disc_is_infeasible() {
    let lines = [x_at_least(3.0)];
    assert_eq!(linear_program1(&lines, 0, 2.0, Vec2::zeros(), false), None);
    let mut r = Vec2::new(9.0, 9.0);
    assert_eq!(
        linear_program2(&lines, 2.0, Vec2::zeros(), false, &mut r),
        0
    );
    // On failure the result is the solution before the failing line.
    assert_close(r, Vec2::zeros());
}

#[test]
fn orca_lp_parallel_lines() {
    // Same direction, the second redundant: feasible.
    let lines = [x_at_most(0.5), x_at_most(1.0)];
    let mut r = Vec2::zeros();
    assert_eq!(
        linear_program2(&lines, 2.0, Vec2::new(1.5, 0.0), false, &mut r),
        2
    );
    assert_close(r, Vec2::new(0.5, 0.0));
    // Same direction, the second tighter: linear_program1 on it sees the first
    // as parallel and admissible.
    let lines = [x_at_most(1.0), x_at_most(0.5)];
    assert_eq!(
        linear_program2(&lines, 2.0, Vec2::new(1.5, 0.0), false, &mut r),
        2
    );
    assert_close(r, Vec2::new(0.5, 0.0));
    // Opposite directions forming a strip 0.2 <= x <= 0.5: feasible.
    let lines = [x_at_least(0.2), x_at_most(0.5)];
    assert_eq!(
        linear_program2(&lines, 2.0, Vec2::new(-1.0, 0.7), false, &mut r),
        2
    );
    assert_close(r, Vec2::new(0.2, 0.7));
    // Opposite and disjoint (x >= 0.5 and x <= -0.5): infeasible at line 1.
    let lines = [x_at_least(0.5), x_at_most(-0.5)];
    assert_eq!(
        linear_program2(&lines, 2.0, Vec2::zeros(), false, &mut r),
        1
    );
    assert_eq!(linear_program1(&lines, 1, 2.0, Vec2::zeros(), false), None);
}

#[test]
fn orca_lp3_minimises_the_largest_agent_line_violation() {
    // Agent lines x >= 0.5 and x <= -0.5 cannot both hold; the least-bad
    // velocity is on the midline x = 0, violating each by 0.5.
    let lines = [x_at_least(0.5), x_at_most(-0.5)];
    let mut r = Vec2::zeros();
    let fail = linear_program2(&lines, 2.0, Vec2::new(1.0, 0.0), false, &mut r);
    assert_eq!(fail, 1);
    let mut projected = Vec::new();
    linear_program3(&lines, 0, fail, 2.0, &mut r, &mut projected);
    assert!(r.x.abs() < 1e-9, "{r:?}");
    for l in &lines {
        assert!((violation(l, r) - 0.5).abs() < 1e-9);
    }
    assert!(r.norm() <= 2.0 + 1e-12);
}

#[test]
fn orca_lp3_never_relaxes_obstacle_lines() {
    // Obstacle line x >= 0.5 (first, rigid), agent line x <= -1: the agent
    // line is violated as little as possible while the obstacle line holds.
    let lines = [x_at_least(0.5), x_at_most(-1.0)];
    let mut r = Vec2::zeros();
    let fail = linear_program2(&lines, 2.0, Vec2::new(-1.0, 0.0), false, &mut r);
    assert_eq!(fail, 1);
    let mut projected = Vec::new();
    linear_program3(&lines, 1, fail, 2.0, &mut r, &mut projected);
    assert!(
        violation(&lines[0], r) <= 1e-12,
        "obstacle line relaxed: {r:?}"
    );
    assert!((r.x - 0.5).abs() < 1e-9, "{r:?}");

    // Same lines treated as agent lines: both relaxed equally (x = -0.25).
    let mut r = Vec2::zeros();
    linear_program2(&lines, 2.0, Vec2::new(-1.0, 0.0), false, &mut r);
    linear_program3(&lines, 0, 1, 2.0, &mut r, &mut projected);
    assert!((r.x + 0.25).abs() < 1e-9, "{r:?}");
}

#[test]
fn orca_lp3_three_agent_lines_around_the_origin() {
    // Three lines each demanding to be 1 away from the origin in directions
    // 120 degrees apart: infeasible; the min-max solution is the origin.
    let lines: Vec<Line> = (0..3)
        .map(|k| {
            let a = k as f64 * 2.0 * std::f64::consts::PI / 3.0;
            let n = Vec2::new(a.cos(), a.sin()); // admitted side: v . n >= 1
            Line {
                point: n,
                direction: Vec2::new(n.y, -n.x),
            }
        })
        .collect();
    let mut r = Vec2::zeros();
    let fail = linear_program2(&lines, 2.0, Vec2::new(0.3, 0.1), false, &mut r);
    assert!(fail < lines.len());
    let mut projected = Vec::new();
    linear_program3(&lines, 0, fail, 2.0, &mut r, &mut projected);
    assert!(r.norm() < 1e-9, "{r:?}");
}

fn arb_line() -> impl Strategy<Value = Line> {
    (-2.0..2.0f64, -2.0..2.0f64, 0.0..std::f64::consts::TAU).prop_map(|(px, py, a)| Line {
        point: Vec2::new(px, py),
        direction: Vec2::new(a.cos(), a.sin()),
    })
}

proptest! {
    #[test]
    fn orca_lp2_success_satisfies_every_line(
        lines in prop::collection::vec(arb_line(), 0..8),
        ox in -3.0..3.0f64, oy in -3.0..3.0f64, radius in 0.1..3.0f64,
    ) {
        let mut r = Vec2::zeros();
        let fail = linear_program2(&lines, radius, Vec2::new(ox, oy), false, &mut r);
        prop_assert!(r.x.is_finite() && r.y.is_finite());
        prop_assert!(r.norm() <= radius * (1.0 + 1e-9));
        if fail == lines.len() {
            for l in &lines {
                prop_assert!(violation(l, r) <= 1e-9, "violates {:?} by {}", l, violation(l, r));
            }
        } else {
            // Lines before the failing one still hold.
            for l in &lines[..fail] {
                prop_assert!(violation(l, r) <= 1e-9);
            }
        }
    }

    #[test]
    fn orca_lp3_keeps_feasible_obstacle_lines(
        obst in prop::collection::vec(arb_line(), 0..3),
        agent in prop::collection::vec(arb_line(), 1..8),
        ox in -3.0..3.0f64, oy in -3.0..3.0f64,
    ) {
        let radius = 3.0;
        // Only obstacle sets that are themselves feasible with the disc.
        let mut r = Vec2::zeros();
        prop_assume!(linear_program2(&obst, radius, Vec2::zeros(), false, &mut r) == obst.len());
        let lines: Vec<Line> = obst.iter().chain(agent.iter()).copied().collect();
        let fail = linear_program2(&lines, radius, Vec2::new(ox, oy), false, &mut r);
        if fail < lines.len() {
            let mut projected = Vec::new();
            linear_program3(&lines, obst.len(), fail, radius, &mut r, &mut projected);
        }
        prop_assert!(r.x.is_finite() && r.y.is_finite());
        let slack = common::speed_slack(&lines, obst.len(), radius, fail < lines.len());
        prop_assert!(r.norm() <= radius + slack, "|r| {} > {} + {}", r.norm(), radius, slack);
        for l in &obst {
            prop_assert!(violation(l, r) <= 1e-6, "obstacle line violated by {}", violation(l, r));
        }
    }
}

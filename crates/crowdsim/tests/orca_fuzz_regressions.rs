//! ORCA cases found by tests/python/test_fuzz.py (issue 13), pinned in Rust.

use crowdsim::orca::RvoSimulator;
use crowdsim::Vec2;

#[test]
fn agent_a_subnormal_distance_from_an_obstacle_vertex_gets_a_finite_velocity() {
    // |p| ~ 3e-307: |p|² underflows to 0, and RVO2's p / |p| gave inf/NaN.
    let mut sim = RvoSimulator::new(1.0, 0.0, 0, 1.0, 1.0, 1.0, 1.0, Vec2::zeros()).unwrap();
    let a = sim
        .add_agent(Vec2::new(-1.1125369292536007e-308, 3.234494102610789e-307))
        .unwrap();
    sim.add_obstacle(&[Vec2::new(0.0, 0.0), Vec2::new(0.0, -1.0)])
        .unwrap();
    sim.process_obstacles();
    sim.set_agent_pref_velocity(a, Vec2::new(1.0, -1.0))
        .unwrap();
    sim.do_step();
    let v = sim.agent_velocity(a).unwrap();
    assert!(v.x.is_finite() && v.y.is_finite(), "{v:?}");
    for k in 0..sim.agent_num_orca_lines(a).unwrap() {
        let l = sim.agent_orca_line(a, k).unwrap();
        assert!(
            l.direction.x.is_finite() && l.direction.y.is_finite(),
            "{l:?}"
        );
    }
}

#[test]
fn obstacle_edge_whose_length_underflows_is_refused_not_nan() {
    // Long fuzz run (1.08M cases): vertices 1e-225 apart. The edge's squared
    // length underflows to 0, RVO2's edge / |edge| is inf, and an agent near
    // the obstacle got NaN positions after 3 steps. Now the polygon is refused.
    let mut sim = RvoSimulator::new(1.0, 0.0, 0, 1.0, 1.0, 1.0, 1.0, Vec2::zeros()).unwrap();
    let a = sim.add_agent(Vec2::new(1.0, 0.0)).unwrap();
    let err = sim
        .add_obstacle(&[
            Vec2::new(0.0, -1.0),
            Vec2::new(0.0, -1.9446459605326587e-225),
            Vec2::new(-1.951897644830838e-292, 0.0),
        ])
        .unwrap_err();
    assert!(err.to_string().contains("vertex 1 is too close"), "{err}");
    sim.process_obstacles();
    for _ in 0..3 {
        sim.set_agent_pref_velocity(a, Vec2::new(-1.0, 1.0))
            .unwrap();
        sim.do_step();
    }
    let p = sim.agent_position(a).unwrap();
    assert!(p.x.is_finite() && p.y.is_finite(), "{p:?}");
    // Vertices this close but with an edge that still normalises are accepted.
    sim.add_obstacle(&[Vec2::new(0.0, 0.0), Vec2::new(1e-150, 0.0)])
        .unwrap();
}

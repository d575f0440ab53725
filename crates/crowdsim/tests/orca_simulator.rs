//! `RvoSimulator`: RVO2's API semantics, errors instead of panics, and
//! bit-identical results whatever the thread count or neighbour search.

use crowdsim::orca::{
    compute_new_velocity, AgentParams, AgentState, Obstacles, OrcaError, OrcaScratch, RvoSimulator,
};
use crowdsim::Vec2;

fn sim() -> RvoSimulator {
    RvoSimulator::new(0.25, 15.0, 10, 10.0, 10.0, 1.5, 2.0, Vec2::zeros()).unwrap()
}

fn circle(sim: &mut RvoSimulator, n: usize, radius: f64) -> Vec<Vec2> {
    (0..n)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / n as f64;
            let p = radius * Vec2::new(a.cos(), a.sin());
            sim.add_agent(p).unwrap();
            -p
        })
        .collect()
}

fn set_prefs(sim: &mut RvoSimulator, goals: &[Vec2]) {
    for (i, g) in goals.iter().enumerate() {
        let d = g - sim.agent_position(i).unwrap();
        let pref = if d.norm() > 1.0 { d / d.norm() } else { d };
        sim.set_agent_pref_velocity(i, pref).unwrap();
    }
}

#[test]
fn orca_simulator_defaults_steps_and_time() {
    let mut s = sim();
    let a = s.add_agent(Vec2::new(0.0, 0.0)).unwrap();
    let b = s
        .add_agent_with(
            Vec2::new(30.0, 0.0),
            &AgentParams {
                neighbor_dist: 5.0,
                max_neighbors: 3,
                time_horizon: 2.0,
                time_horizon_obst: 1.0,
                radius: 0.5,
                max_speed: 1.0,
                velocity: Vec2::new(0.5, 0.0),
            },
        )
        .unwrap();
    assert_eq!((a, b, s.num_agents()), (0, 1, 2));
    assert_eq!(s.agent_radius(a).unwrap(), 1.5);
    assert_eq!(s.agent_max_neighbors(b).unwrap(), 3);
    assert_eq!(s.agent_velocity(b).unwrap(), Vec2::new(0.5, 0.0));
    s.set_agent_pref_velocity(a, Vec2::new(3.0, 0.0)).unwrap();
    s.do_step();
    // No neighbours in range: pref clipped to max speed, position advanced.
    assert_eq!(s.agent_velocity(a).unwrap(), Vec2::new(2.0, 0.0));
    assert_eq!(s.agent_position(a).unwrap(), Vec2::new(0.5, 0.0));
    assert_eq!(s.agent_velocity(b).unwrap(), Vec2::zeros()); // pref defaults to 0
    assert_eq!(s.global_time(), 0.25);
    s.set_time_step(0.5).unwrap();
    s.set_agent_position(b, Vec2::new(10.0, 0.0)).unwrap();
    s.do_step();
    assert_eq!(s.global_time(), 0.75);
    assert_eq!(s.agent_num_agent_neighbors(a).unwrap(), 1); // b is now within 15 of a
    assert_eq!(s.agent_agent_neighbor(a, 0).unwrap(), b);
    assert_eq!(s.agent_num_orca_lines(a).unwrap(), 1);
    assert!(s.agent_orca_line(a, 0).is_ok());
    // Setters for every parameter.
    s.set_agent_radius(a, 0.2).unwrap();
    s.set_agent_max_speed(a, 1.0).unwrap();
    s.set_agent_neighbor_dist(a, 3.0).unwrap();
    s.set_agent_max_neighbors(a, 0).unwrap();
    s.set_agent_time_horizon(a, 4.0).unwrap();
    s.set_agent_time_horizon_obst(a, 4.0).unwrap();
    s.set_agent_position(a, Vec2::new(1.0, 1.0)).unwrap();
    s.set_agent_velocity(a, Vec2::new(0.1, 0.1)).unwrap();
    let st = s.agents()[a];
    assert_eq!(
        (
            st.radius,
            st.max_speed,
            st.neighbor_dist,
            st.max_neighbors,
            st.time_horizon
        ),
        (0.2, 1.0, 3.0, 0, 4.0)
    );
    assert_eq!(
        (st.position, st.velocity),
        (Vec2::new(1.0, 1.0), Vec2::new(0.1, 0.1))
    );
}

#[test]
fn orca_simulator_bad_ids_and_values_are_errors() {
    let mut s = sim();
    assert_eq!(s.agent_position(0), Err(OrcaError::UnknownAgent(0)));
    s.add_agent(Vec2::zeros()).unwrap();
    assert_eq!(s.set_agent_radius(3, 1.0), Err(OrcaError::UnknownAgent(3)));
    assert!(matches!(
        s.agent_orca_line(0, 0),
        Err(OrcaError::IndexOutOfRange { .. })
    ));
    assert!(matches!(
        s.agent_agent_neighbor(0, 5),
        Err(OrcaError::IndexOutOfRange { .. })
    ));
    assert_eq!(
        s.obstacle_vertex(0),
        Err(OrcaError::UnknownObstacleVertex(0))
    );
    assert!(s.next_obstacle_vertex_no(9).is_err());
    let field = |e: OrcaError| match e {
        OrcaError::InvalidParameter { field, .. } => field,
        other => panic!("unexpected {other:?}"),
    };
    assert_eq!(field(s.set_agent_radius(0, -1.0).unwrap_err()), "radius");
    assert_eq!(
        field(s.set_agent_max_speed(0, f64::NAN).unwrap_err()),
        "max_speed"
    );
    assert_eq!(
        field(s.set_agent_time_horizon(0, 0.0).unwrap_err()),
        "time_horizon"
    );
    assert_eq!(
        field(s.set_agent_time_horizon_obst(0, -2.0).unwrap_err()),
        "time_horizon_obst"
    );
    assert_eq!(
        field(s.set_agent_neighbor_dist(0, -2.0).unwrap_err()),
        "neighbor_dist"
    );
    assert_eq!(
        field(
            s.set_agent_position(0, Vec2::new(f64::INFINITY, 0.0))
                .unwrap_err()
        ),
        "position"
    );
    assert_eq!(
        field(
            s.set_agent_pref_velocity(0, Vec2::new(0.0, f64::NAN))
                .unwrap_err()
        ),
        "pref_velocity"
    );
    assert_eq!(field(s.set_time_step(0.0).unwrap_err()), "time_step");
    assert_eq!(
        field(RvoSimulator::new(-0.1, 1.0, 1, 1.0, 1.0, 1.0, 1.0, Vec2::zeros()).unwrap_err()),
        "time_step"
    );
    assert_eq!(
        field(RvoSimulator::new(0.1, 1.0, 1, 1.0, 1.0, -1.0, 1.0, Vec2::zeros()).unwrap_err()),
        "radius"
    );
    assert!(s.add_obstacle(&[Vec2::zeros()]).is_err());
    // The failed calls changed nothing.
    assert_eq!(s.agent_radius(0).unwrap(), 1.5);
    assert_eq!(s.num_obstacle_vertices(), 0);
    let bad = AgentState {
        time_horizon: 0.0,
        ..s.agents()[0]
    };
    assert_eq!(field(bad.validate().unwrap_err()), "time_horizon");
}

#[test]
fn orca_simulator_obstacles_and_visibility() {
    let mut s = sim();
    let sq = [
        Vec2::new(-1.0, -1.0),
        Vec2::new(1.0, -1.0),
        Vec2::new(1.0, 1.0),
        Vec2::new(-1.0, 1.0),
    ];
    assert_eq!(s.add_obstacle(&sq).unwrap(), 0);
    assert_eq!(
        s.add_obstacle(&[Vec2::new(5.0, 0.0), Vec2::new(5.0, 3.0)])
            .unwrap(),
        4
    );
    // Not processed: no effect on visibility yet (as RVO2).
    assert!(s.query_visibility(Vec2::new(-3.0, 0.0), Vec2::new(3.0, 0.0), 0.1));
    s.process_obstacles();
    assert!(!s.query_visibility(Vec2::new(-3.0, 0.0), Vec2::new(3.0, 0.0), 0.1));
    assert!(s.num_obstacle_vertices() >= 6);
    assert_eq!(s.obstacle_vertex(1).unwrap(), Vec2::new(1.0, -1.0));
    assert_eq!(s.next_obstacle_vertex_no(5).unwrap(), 4);
    assert_eq!(s.prev_obstacle_vertex_no(4).unwrap(), 5);
    let id = s.add_agent(Vec2::new(0.0, -3.0)).unwrap();
    s.set_agent_pref_velocity(id, Vec2::new(0.0, 1.0)).unwrap();
    s.do_step();
    assert!(s.agent_num_obstacle_neighbors(id).unwrap() >= 1);
    let first = s.agent_obstacle_neighbor(id, 0).unwrap();
    assert_eq!(s.obstacle_vertex(first).unwrap().y, -1.0);
    assert!(s.agent_num_obstacle_orca_lines(id).unwrap() >= 1);
}

/// Runs a 300-agent circle (parallel and grid paths) for `steps` in a pool of
/// `threads` threads and returns all positions and velocities.
fn run_circle(threads: usize, steps: usize) -> Vec<(Vec2, Vec2)> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut s = sim();
        let goals = circle(&mut s, 300, 60.0);
        for _ in 0..steps {
            set_prefs(&mut s, &goals);
            s.do_step();
        }
        s.agents()
            .iter()
            .map(|a| (a.position, a.velocity))
            .collect()
    })
}

#[test]
fn orca_simulator_is_bit_identical_across_thread_counts() {
    let one = run_circle(1, 150);
    let two = run_circle(2, 150);
    let four = run_circle(4, 150);
    assert_eq!(one, two);
    assert_eq!(one, four);
    assert_eq!(one, run_circle(2, 150), "repeated run differs");
}

#[test]
fn orca_simulator_grid_path_equals_compute_new_velocity() {
    // Large enough for the grid and the parallel path; compare one step with
    // compute_new_velocity's brute-force neighbours, bit for bit.
    let mut s = sim();
    let goals = circle(&mut s, 300, 60.0);
    for _ in 0..120 {
        set_prefs(&mut s, &goals);
        s.do_step();
    }
    set_prefs(&mut s, &goals);
    let before: Vec<AgentState> = s.agents().to_vec();
    s.do_step();
    let mut scratch = OrcaScratch::default();
    for i in 0..before.len() {
        let v = compute_new_velocity(i, &before, &Obstacles::new(), 0.25, &mut scratch);
        assert_eq!(v, s.agent_velocity(i).unwrap(), "agent {i}");
        assert_eq!(scratch.lines.len(), s.agent_num_orca_lines(i).unwrap());
    }
}

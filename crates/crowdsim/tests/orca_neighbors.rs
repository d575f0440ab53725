//! Neighbour search: the grid returns exactly the brute-force lists (ties
//! included), the obstacle kd-tree returns RVO2's edge set, and obstacle
//! processing links vertices as RVO2 does.

use crowdsim::orca::neighbors::{agent_neighbors_brute, AgentGrid};
use crowdsim::orca::{AgentState, Obstacles};
use crowdsim::Vec2;
use rand::{Rng, SeedableRng};

fn agent_at(p: Vec2, neighbor_dist: f64, max_neighbors: usize) -> AgentState {
    AgentState {
        position: p,
        velocity: Vec2::zeros(),
        pref_velocity: Vec2::zeros(),
        radius: 0.2,
        max_speed: 1.0,
        neighbor_dist,
        max_neighbors,
        time_horizon: 5.0,
        time_horizon_obst: 5.0,
    }
}

fn check_grid_equals_brute(agents: &[AgentState]) {
    let mut grid = AgentGrid::new();
    grid.build(agents);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for i in 0..agents.len() {
        agent_neighbors_brute(i, agents, &mut a);
        grid.agent_neighbors(i, agents, &mut b);
        assert_eq!(a, b, "agent {i}");
        assert!(a.len() <= agents[i].max_neighbors);
        assert!(a.windows(2).all(|w| w[0].0 <= w[1].0));
        let r2 = agents[i].neighbor_dist * agents[i].neighbor_dist;
        assert!(a.iter().all(|&(d, j)| d < r2 && j != i));
    }
}

#[test]
fn orca_grid_matches_brute_force_random() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
    let agents: Vec<AgentState> = (0..400)
        .map(|_| {
            let p = Vec2::new(rng.random_range(-30.0..30.0), rng.random_range(-20.0..20.0));
            agent_at(p, rng.random_range(0.0..6.0), rng.random_range(0..12))
        })
        .collect();
    check_grid_equals_brute(&agents);
}

#[test]
fn orca_grid_matches_brute_force_on_a_lattice_with_ties() {
    // Lattice positions give many exactly equal distances; the kept set and
    // the order among ties must be the same (RVO2's insertion in index order).
    let mut agents = Vec::new();
    for i in 0..20 {
        for j in 0..15 {
            agents.push(agent_at(Vec2::new(i as f64, j as f64 * 0.5), 1.6, 5));
        }
    }
    // A few coincident agents and an infinite range.
    agents.push(agent_at(Vec2::new(3.0, 2.0), 1.6, 5));
    agents.push(agent_at(Vec2::new(3.0, 2.0), f64::INFINITY, 7));
    agents.push(agent_at(Vec2::new(3.0, 2.0), 0.0, 3));
    check_grid_equals_brute(&agents);
}

#[test]
fn orca_grid_handles_degenerate_spreads() {
    // All on one line, all coincident, a single agent, none.
    let line: Vec<AgentState> = (0..200)
        .map(|i| agent_at(Vec2::new(i as f64 * 0.1, 0.0), 0.35, 4))
        .collect();
    check_grid_equals_brute(&line);
    let same: Vec<AgentState> = (0..70)
        .map(|_| agent_at(Vec2::new(1.0, 1.0), 1.0, 10))
        .collect();
    check_grid_equals_brute(&same);
    check_grid_equals_brute(&[agent_at(Vec2::zeros(), 1.0, 3)]);
    check_grid_equals_brute(&[]);
}

#[test]
fn orca_brute_force_keeps_the_closest_in_rvo2_order() {
    let agents: Vec<AgentState> = [0.0, 3.0, 1.0, 2.0, 1.0, 5.0]
        .iter()
        .map(|&x| agent_at(Vec2::new(x, 0.0), 4.0, 3))
        .collect();
    let mut out = Vec::new();
    agent_neighbors_brute(0, &agents, &mut out);
    // Distances 9, 1, 4, 1, 25 (25 beyond range 16): keep 1 (idx 2), 1 (idx 4), 4 (idx 3).
    assert_eq!(out, vec![(1.0, 2), (1.0, 4), (4.0, 3)]);
}

fn square(cx: f64, cy: f64, h: f64) -> Vec<Vec2> {
    vec![
        Vec2::new(cx - h, cy - h),
        Vec2::new(cx + h, cy - h),
        Vec2::new(cx + h, cy + h),
        Vec2::new(cx - h, cy + h),
    ]
}

#[test]
fn orca_obstacle_processing_links_vertices_like_rvo2() {
    let l_shape = vec![
        Vec2::new(0.0, 0.0),
        Vec2::new(2.0, 0.0),
        Vec2::new(2.0, 1.0),
        Vec2::new(1.0, 1.0),
        Vec2::new(1.0, 2.0),
        Vec2::new(0.0, 2.0),
    ];
    let mut obstacles = Obstacles::new();
    assert!(obstacles.is_empty());
    assert_eq!(obstacles.add_polygon(&square(5.0, 5.0, 1.0)).unwrap(), 0);
    assert_eq!(
        obstacles
            .add_polygon(&[Vec2::new(-3.0, 0.0), Vec2::new(-3.0, 4.0)])
            .unwrap(),
        4
    );
    assert_eq!(obstacles.add_polygon(&l_shape).unwrap(), 6);
    assert!(obstacles.is_empty(), "not processed yet");
    obstacles.process();
    assert!(!obstacles.is_empty());
    let v = obstacles.vertices();
    assert!(v.len() >= 12);
    // Every vertex (split points included) is linked both ways.
    for (i, vert) in v.iter().enumerate() {
        assert_eq!(v[vert.next].prev, i);
        assert_eq!(v[vert.prev].next, i);
        let e = v[vert.next].point - vert.point;
        assert!((vert.unit_dir - e / e.norm()).norm() < 1e-12, "vertex {i}");
    }
    // Convexity as RVO2: square and segment convex; the L's inner corner (1, 1) not.
    assert!(v[..6].iter().all(|x| x.is_convex));
    assert!(!v[9].is_convex && v[6..12].iter().filter(|x| !x.is_convex).count() == 1);
    // The segment is a two-vertex loop.
    assert_eq!((v[4].next, v[5].next), (5, 4));
    // Split points lie on their edge's line and are convex.
    for vert in &v[12..] {
        assert!(vert.is_convex);
        let (a, b) = (v[vert.prev].point, v[vert.next].point);
        let d = (b - a).perp(&(vert.point - a)) / (b - a).norm();
        assert!(d.abs() < 1e-9);
    }
}

#[test]
fn orca_obstacle_bad_input_is_an_error() {
    let mut o = Obstacles::new();
    assert!(o.add_polygon(&[Vec2::new(0.0, 0.0)]).is_err());
    assert!(o
        .add_polygon(&[Vec2::new(0.0, 0.0), Vec2::new(0.0, 0.0)])
        .is_err());
    assert!(o
        .add_polygon(&[Vec2::new(f64::NAN, 0.0), Vec2::new(1.0, 0.0)])
        .is_err());
    assert!(Obstacles::from_polygons(&[vec![]]).is_err());
    assert_eq!(o.num_vertices(), 0);
}

/// RVO2's rule without the tree: edges within range whose right side holds the agent.
fn brute_obstacle_neighbors(o: &Obstacles, p: Vec2, range_sq: f64) -> Vec<(f64, usize)> {
    let v = o.vertices();
    let mut out: Vec<(f64, usize)> = Vec::new();
    for (i, a) in v.iter().enumerate() {
        let b = v[a.next].point;
        let left_of = (a.point - p).perp(&(b - a.point));
        let ab = b - a.point;
        let r = (p - a.point).dot(&ab) / ab.norm_squared();
        let d = if r < 0.0 {
            (p - a.point).norm_squared()
        } else if r > 1.0 {
            (p - b).norm_squared()
        } else {
            (p - (a.point + r * ab)).norm_squared()
        };
        if left_of < 0.0 && d < range_sq {
            out.push((d, i));
        }
    }
    out.sort_by(|x, y| x.partial_cmp(y).unwrap());
    out
}

#[test]
fn orca_obstacle_tree_finds_the_edges_facing_the_agent() {
    let polys = vec![
        square(0.0, 0.0, 1.0),
        square(4.0, 1.0, 0.5),
        vec![Vec2::new(-4.0, -3.0), Vec2::new(4.0, -2.0)],
        vec![
            Vec2::new(-3.0, 2.0),
            Vec2::new(-1.0, 2.0),
            Vec2::new(-2.0, 3.5),
        ],
    ];
    let o = Obstacles::from_polygons(&polys).unwrap();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
    let mut out = Vec::new();
    for _ in 0..2000 {
        let p = Vec2::new(rng.random_range(-6.0..6.0), rng.random_range(-5.0..5.0));
        let range_sq = rng.random_range(0.0..9.0f64);
        o.neighbors(p, range_sq, &mut out);
        assert!(out.windows(2).all(|w| w[0].0 <= w[1].0), "not sorted");
        let mut got = out.clone();
        got.sort_by(|x, y| x.partial_cmp(y).unwrap());
        assert_eq!(got, brute_obstacle_neighbors(&o, p, range_sq), "at {p:?}");
    }
    // An agent right of the square's bottom edge sees it; inside it does not.
    o.neighbors(Vec2::new(0.0, -1.2), 0.25, &mut out);
    assert_eq!(out.len(), 1);
    let first = o.vertex(out[0].1).unwrap();
    assert!(first.point.y == -1.0 && o.vertex(first.next).unwrap().point.y == -1.0);
    assert!((out[0].0 - 0.04).abs() < 1e-12);
    o.neighbors(Vec2::new(0.0, -0.5), 0.3, &mut out);
    assert!(out.is_empty());
}

#[test]
fn orca_query_visibility() {
    let o = Obstacles::from_polygons(&[square(0.0, 0.0, 1.0)]).unwrap();
    assert!(!o.query_visibility(Vec2::new(-3.0, 0.0), Vec2::new(3.0, 0.0), 0.0));
    assert!(o.query_visibility(Vec2::new(-3.0, 2.0), Vec2::new(3.0, 2.0), 0.5));
    assert!(!o.query_visibility(Vec2::new(-3.0, 2.0), Vec2::new(3.0, 2.0), 1.5));
    assert!(o.query_visibility(Vec2::new(-3.0, 0.0), Vec2::new(-2.0, 0.0), 0.5));
    assert!(Obstacles::new().query_visibility(Vec2::zeros(), Vec2::new(1.0, 1.0), 1.0));
}

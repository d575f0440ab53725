//! Replays the RVO2 recordings in tests/data/orca_rvo2_public.json through
//! `RvoSimulator`, one step at a time from the recorded state, and checks that
//! at least 99.5% of velocities and positions match within 1e-3 (RVO2 itself
//! computes in float32). Prints the match rates, ORCA lines included.

use crowdsim::orca::{AgentParams, RvoSimulator};
use crowdsim::Vec2;
use serde_json::Value;

const TOL: f64 = 1e-3;

fn load() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/orca_rvo2_public.json"
    );
    let text = std::fs::read_to_string(path).expect("read orca_rvo2_public.json");
    serde_json::from_str(&text).expect("parse orca_rvo2_public.json")
}

fn f(v: &Value) -> f64 {
    v.as_f64().expect("number")
}

fn v2(v: &Value) -> Vec2 {
    Vec2::new(f(&v[0]), f(&v[1]))
}

/// A simulator holding the case's agents and obstacles.
fn build(case: &Value) -> RvoSimulator {
    let s = &case["sim"];
    let mut sim = RvoSimulator::new(
        f(&s["time_step"]),
        f(&s["neighbor_dist"]),
        s["max_neighbors"].as_u64().unwrap() as usize,
        f(&s["time_horizon"]),
        f(&s["time_horizon_obst"]),
        f(&s["radius"]),
        f(&s["max_speed"]),
        Vec2::zeros(),
    )
    .unwrap();
    for a in case["agents"].as_array().unwrap() {
        let params = AgentParams {
            neighbor_dist: f(&a["neighbor_dist"]),
            max_neighbors: a["max_neighbors"].as_u64().unwrap() as usize,
            time_horizon: f(&a["time_horizon"]),
            time_horizon_obst: f(&a["time_horizon_obst"]),
            radius: f(&a["radius"]),
            max_speed: f(&a["max_speed"]),
            velocity: v2(&a["velocity"]),
        };
        let id = sim.add_agent_with(v2(&a["position"]), &params).unwrap();
        sim.set_agent_pref_velocity(id, v2(&a["pref_velocity"]))
            .unwrap();
    }
    for o in case["obstacles"].as_array().unwrap() {
        let verts: Vec<Vec2> = o.as_array().unwrap().iter().map(v2).collect();
        sim.add_obstacle(&verts).unwrap();
    }
    sim.process_obstacles();
    sim
}

#[derive(Default)]
struct Tally {
    total: usize,
    matched: usize,
}

impl Tally {
    fn add(&mut self, ok: bool) {
        self.total += 1;
        self.matched += ok as usize;
    }
    fn rate(&self) -> f64 {
        self.matched as f64 / self.total.max(1) as f64
    }
}

fn close(a: Vec2, b: Vec2) -> bool {
    (a - b).norm() <= TOL
}

#[test]
fn orca_rvo2_replay_matches_recordings() {
    let data = load();
    let cases = data["cases"].as_array().unwrap();
    let (mut vel, mut pos) = (Tally::default(), Tally::default());
    let (mut line_count, mut line_value) = (Tally::default(), Tally::default());
    let mut first_mismatches = Vec::new();

    for (c, case) in cases.iter().enumerate() {
        let mut sim = build(case);
        match case["kind"].as_str().unwrap() {
            "onestep" => {
                sim.do_step();
                let e = &case["expected"];
                for i in 0..sim.num_agents() {
                    let v_ok = close(sim.agent_velocity(i).unwrap(), v2(&e["velocity"][i]));
                    let p_ok = close(sim.agent_position(i).unwrap(), v2(&e["position"][i]));
                    vel.add(v_ok);
                    pos.add(p_ok);
                    if !(v_ok && p_ok) && first_mismatches.len() < 10 {
                        first_mismatches.push(format!(
                            "onestep case {c} agent {i}: got {:?}, want {:?}",
                            sim.agent_velocity(i).unwrap(),
                            v2(&e["velocity"][i])
                        ));
                    }
                    let want = e["orca_lines"][i].as_array().unwrap();
                    let n = sim.agent_num_orca_lines(i).unwrap();
                    line_count.add(n == want.len());
                    for (k, w) in want.iter().enumerate().take(n) {
                        let l = sim.agent_orca_line(i, k).unwrap();
                        line_value.add(
                            close(l.point, Vec2::new(f(&w[0]), f(&w[1])))
                                && close(l.direction, Vec2::new(f(&w[2]), f(&w[3]))),
                        );
                    }
                }
            }
            "trajectory" => {
                assert_eq!(case["pref_rule"], "goal_unit");
                let goals: Vec<Vec2> = case["goals"].as_array().unwrap().iter().map(v2).collect();
                let steps = case["expected"]["steps"].as_array().unwrap();
                let n = sim.num_agents();
                let mut state: Vec<(Vec2, Vec2)> = (0..n)
                    .map(|i| {
                        (
                            sim.agent_position(i).unwrap(),
                            sim.agent_velocity(i).unwrap(),
                        )
                    })
                    .collect();
                for (k, step) in steps.iter().enumerate() {
                    for (i, &(p, v)) in state.iter().enumerate() {
                        sim.set_agent_position(i, p).unwrap();
                        sim.set_agent_velocity(i, v).unwrap();
                        let to_goal = goals[i] - p;
                        let max_speed = sim.agent_max_speed(i).unwrap();
                        let pref = if to_goal.norm() > 1.0 {
                            max_speed * to_goal / to_goal.norm()
                        } else {
                            max_speed * to_goal
                        };
                        sim.set_agent_pref_velocity(i, pref).unwrap();
                    }
                    sim.do_step();
                    for (i, slot) in state.iter_mut().enumerate() {
                        let want_p = v2(&step["position"][i]);
                        let want_v = v2(&step["velocity"][i]);
                        let v_ok = close(sim.agent_velocity(i).unwrap(), want_v);
                        let p_ok = close(sim.agent_position(i).unwrap(), want_p);
                        vel.add(v_ok);
                        pos.add(p_ok);
                        if !(v_ok && p_ok) && first_mismatches.len() < 10 {
                            first_mismatches.push(format!(
                                "trajectory case {c} ({}) step {k} agent {i}: got {:?}, want {:?}",
                                case["scenario"],
                                sim.agent_velocity(i).unwrap(),
                                want_v
                            ));
                        }
                        *slot = (want_p, want_v);
                    }
                }
            }
            other => panic!("unknown case kind {other}"),
        }
    }

    for m in &first_mismatches {
        println!("mismatch: {m}");
    }
    println!(
        "RVO2 replay: velocities {}/{} ({:.3}%), positions {}/{} ({:.3}%) within {TOL}",
        vel.matched,
        vel.total,
        100.0 * vel.rate(),
        pos.matched,
        pos.total,
        100.0 * pos.rate()
    );
    println!(
        "RVO2 replay (onestep ORCA lines): counts {}/{} ({:.3}%), values {}/{} ({:.3}%)",
        line_count.matched,
        line_count.total,
        100.0 * line_count.rate(),
        line_value.matched,
        line_value.total,
        100.0 * line_value.rate()
    );
    assert!(vel.total > 1000 && pos.total > 1000);
    assert!(vel.rate() >= 0.995, "velocity match rate {}", vel.rate());
    assert!(pos.rate() >= 0.995, "position match rate {}", pos.rate());
    assert!(
        line_count.rate() >= 0.995,
        "line count match rate {}",
        line_count.rate()
    );
    assert!(
        line_value.rate() >= 0.995,
        "line value match rate {}",
        line_value.rate()
    );
}

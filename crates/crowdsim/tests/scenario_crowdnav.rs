//! `scenario_rng = "crowdnav"`: seed s is CrowdNav's scene of seed s; and the
//! Pcg64 default draws exactly what it drew before the option existed.

use crowdsim::collision::ObstacleGeometry;
use crowdsim::config::{EnvConfig, Scenario, ScenarioRng};
use crowdsim::scenario::generate;
use crowdsim::{BatchEnv, CrowdError};
use serde_json::Value;

/// Scenes CrowdNav's `CrowdSim.reset` produced (copied from the project's
/// shared reference; see the file's `source`).
const CROWDNAV_SCENES: &str = include_str!("data/crowdnav_scenarios.json");

fn crowdnav(scenario: Scenario, num_humans: usize) -> EnvConfig {
    EnvConfig {
        scenario,
        num_humans,
        scenario_rng: ScenarioRng::Crowdnav,
        ..EnvConfig::default()
    }
}

#[test]
fn crowdnav_rng_reproduces_every_recorded_crowdnav_scene() {
    let data: Value = serde_json::from_str(CROWDNAV_SCENES).unwrap();
    let g = ObstacleGeometry::new(&[]);
    let mut out = Vec::new();
    let mut per_set = Vec::new();
    for set in data["sets"].as_array().unwrap() {
        let scenario = match set["scenario"].as_str().unwrap() {
            "circle_crossing" => Scenario::CircleCrossing,
            "square_crossing" => Scenario::SquareCrossing,
            other => panic!("unexpected scenario {other}"),
        };
        let cases = set["cases"].as_array().unwrap();
        for case in cases {
            let seed = case["seed"].as_u64().unwrap();
            let humans = case["humans"].as_array().unwrap();
            // The validation cases hold 1 human: CrowdNav's reset places one
            // human in train/val unless the policy is multiagent_training.
            let config = crowdnav(scenario, humans.len());
            generate(&config, &g, seed, &mut out).unwrap();
            assert_eq!(out.len(), humans.len(), "seed {seed}");
            for (i, (h, want)) in out.iter().zip(humans).enumerate() {
                let got = [
                    h.position.x,
                    h.position.y,
                    h.goal.x,
                    h.goal.y,
                    h.velocity.x,
                    h.velocity.y,
                    h.radius,
                    h.v_pref,
                ];
                for (k, (g, w)) in got.iter().zip(want.as_array().unwrap()).enumerate() {
                    let w = w.as_f64().unwrap();
                    assert!(
                        (g - w).abs() <= 1e-9,
                        "{} {} seed {seed} human {i} column {k}: got {g}, CrowdNav {w}",
                        set["scenario"],
                        set["phase"],
                    );
                }
            }
        }
        per_set.push((
            set["phase"].as_str().unwrap().to_string(),
            set["num_humans"].as_u64().unwrap(),
            cases.len(),
        ));
    }
    // All four recorded sets were compared (500 test, 100 val, 100 square, 100 with 10 humans).
    let counts: Vec<usize> = per_set.iter().map(|s| s.2).collect();
    assert_eq!(counts, [500, 100, 100, 100], "{per_set:?}");
}

#[test]
fn crowdnav_rng_refuses_seeds_numpy_refuses() {
    let g = ObstacleGeometry::new(&[]);
    let mut out = Vec::new();
    let config = crowdnav(Scenario::CircleCrossing, 5);
    generate(&config, &g, u64::from(u32::MAX), &mut out).unwrap();
    match generate(&config, &g, 1 << 32, &mut out) {
        Err(CrowdError::InvalidArgument { what: "seed", .. }) => {}
        other => panic!("expected an InvalidArgument naming the seed, got {other:?}"),
    }
}

#[test]
fn crowdnav_rng_with_mixed_scenario_names_scenario_rng() {
    let e =
        EnvConfig::from_json(r#"{"scenario": "mixed", "scenario_rng": "crowdnav"}"#).unwrap_err();
    assert_eq!(e.field, "scenario_rng");
}

#[test]
fn scenario_rng_parses_its_names_and_names_itself_when_wrong() {
    let c = EnvConfig::from_json(r#"{"scenario_rng": "crowdnav"}"#).unwrap();
    assert_eq!(c.scenario_rng, ScenarioRng::Crowdnav);
    assert_eq!(EnvConfig::default().scenario_rng, ScenarioRng::Pcg64);
    let e = EnvConfig::from_json(r#"{"scenario_rng": "numpy"}"#).unwrap_err();
    assert_eq!(e.field, "scenario_rng");
}

#[test]
fn batch_env_resets_to_crowdnav_test_case_118() {
    // The scene a CrowdNav user means by test case 118 (seed 1118), first human.
    let data: Value = serde_json::from_str(CROWDNAV_SCENES).unwrap();
    let case = &data["sets"][0]["cases"][118];
    assert_eq!(case["seed"], 1118);
    let want = &case["humans"][0];
    let mut env = BatchEnv::new(crowdnav(Scenario::CircleCrossing, 5), 1, 1).unwrap();
    env.reset(&[1118]).unwrap();
    let h = env.oracle_human_states(0).unwrap()[0];
    assert!((h.position.x - want[0].as_f64().unwrap()).abs() <= 1e-9);
    assert!((h.position.y - want[1].as_f64().unwrap()).abs() <= 1e-9);
}

/// FNV-1a over every drawn value of seeds 0..200.
fn digest(config: &EnvConfig) -> u64 {
    let g = ObstacleGeometry::new(&config.obstacles);
    let mut out = Vec::new();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for seed in 0..200 {
        let layout = generate(config, &g, seed, &mut out).unwrap();
        h = (h ^ layout as u64).wrapping_mul(0x100_0000_01b3);
        for s in &out {
            for v in [
                s.position.x,
                s.position.y,
                s.goal.x,
                s.goal.y,
                s.radius,
                s.v_pref,
                s.theta,
            ] {
                h = (h ^ v.to_bits()).wrapping_mul(0x100_0000_01b3);
            }
        }
    }
    h
}

#[test]
fn pcg64_default_draws_what_it_drew_before_scenario_rng() {
    // Digests and seed-1118 positions recorded from the generator before
    // `scenario_rng` was added (commit 8c21fee).
    let configs = [
        (EnvConfig::default(), 0xb1a3_84f5_5b08_40d0_u64),
        (
            EnvConfig {
                scenario: Scenario::SquareCrossing,
                ..EnvConfig::default()
            },
            0x28c3_549d_9b79_b526,
        ),
        (
            EnvConfig {
                scenario: Scenario::Mixed,
                ..EnvConfig::default()
            },
            0x3a42_a138_4627_cc08,
        ),
        (
            EnvConfig {
                num_humans: 10,
                randomize_attributes: true,
                ..EnvConfig::default()
            },
            0x3edb_27d0_f77b_0405,
        ),
    ];
    for (config, want) in &configs {
        assert_eq!(digest(config), *want, "{:?}", config.scenario);
    }
    let g = ObstacleGeometry::new(&[]);
    let mut out = Vec::new();
    generate(&EnvConfig::default(), &g, 1118, &mut out).unwrap();
    let starts: Vec<[f64; 2]> = out.iter().map(|h| [h.position.x, h.position.y]).collect();
    assert_eq!(
        starts,
        [
            [-2.615945259910779, 3.223710015306239],
            [-0.8796940007654411, -4.071787401866621],
            [1.8203531359842677, 3.3219901719646234],
            [-3.3935441958393073, 1.1490836371154471],
            [2.703757088131572, 3.5575712786140112],
        ]
    );
}

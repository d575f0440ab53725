//! Scenario generation: where humans start and go, as CrowdNav draws them.
//!
//! Each episode is fully determined by (config, seed). The uniform stream u is
//! chosen by `scenario_rng`:
//! * `pcg64` (default): `rand_pcg::Pcg64::seed_from_u64(seed)`, `u = random::<f64>()`;
//! * `crowdnav`: numpy's legacy MT19937 after `np.random.seed(seed)`,
//!   `u = np.random.random()` ([`numpy_legacy`]), so seed s is CrowdNav's
//!   scene of seed s (test case i = seed 1000 + i), number for number.
//!
//! The draw order, the same for both, is CrowdNav's (`crowd_sim.py`
//! `generate_*_crossing_human`):
//! 1. `Mixed` only: one uniform u, circle crossing when u < mixed_circle_probability;
//! 2. per human i = 0..n, in order:
//!    * `randomize_attributes`: v_pref ~ U(range), then radius ~ U(range);
//!    * circle: repeat { angle = 2π·u, nx = (u - 0.5)·v_pref, ny = (u - 0.5)·v_pref }
//!      until accepted; start = circle_radius·(cos, sin) + (nx, ny), goal = -start;
//!    * square: sign = -1 if u > 0.5 else 1; repeat { px = u·w/2·sign, py = (u - 0.5)·w }
//!      until the start is accepted; repeat { gx = u·w/2·(-sign), gy = (u - 0.5)·w } until
//!      the goal is accepted.
//!
//! Rejection (CrowdNav): a point closer than r_human + r_other + discomfort_dist to
//! another agent's point (robot included) is drawn again. Circle crossing
//! compares the start with the others' starts and goals; square crossing
//! compares the start with their starts and the goal with their goals.
//! Ours: a start or goal closer than r_human + discomfort_dist to an obstacle
//! is drawn again too; and where CrowdNav would loop forever (a crowded
//! ring), a human not placed within `MAX_PLACEMENT_ATTEMPTS` draws restarts
//! the placement of all humans (the RNG stream continues), at most
//! `MAX_RESTARTS` times, then `CrowdError::ScenarioGeneration`. Under
//! `crowdnav` there is no restart (it would leave CrowdNav's stream): a human
//! gets all `MAX_PLACEMENT_ATTEMPTS · MAX_RESTARTS` draws, as CrowdNav would.

pub mod numpy_legacy;

use rand::Rng;
use rand::SeedableRng;
use rand_pcg::Pcg64;

use crate::collision::ObstacleGeometry;
use crate::config::{EnvConfig, Scenario, ScenarioRng};
use crate::error::CrowdError;
use crate::Vec2;
use numpy_legacy::NumpyLegacy;

/// Draws per human before the placement of the whole episode starts over.
pub const MAX_PLACEMENT_ATTEMPTS: usize = 1_000;
/// Restarts of the whole placement before generation gives up with an error.
pub const MAX_RESTARTS: usize = 100;

/// One human's full (hidden) state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HumanState {
    pub position: Vec2,
    pub velocity: Vec2,
    pub goal: Vec2,
    pub radius: f64,
    pub v_pref: f64,
    /// Body orientation: direction of the last non-zero velocity, initially facing the goal.
    pub theta: f64,
}

/// The crossing layout actually used by an episode (resolves `Mixed`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    Circle,
    Square,
}

/// The uniform [0, 1) stream of one episode (see the module docs).
enum Draws {
    Pcg64(Pcg64),
    // Boxed: MT19937's 2.5 kB state would size every `Draws` (clippy).
    Numpy(Box<NumpyLegacy>),
}

impl Draws {
    fn uniform(&mut self) -> f64 {
        match self {
            Draws::Pcg64(rng) => rng.random::<f64>(),
            Draws::Numpy(rng) => rng.random(),
        }
    }
}

struct Placed {
    start: Vec2,
    goal: Vec2,
    radius: f64,
}

fn far_from(
    p: Vec2,
    radius: f64,
    margin: f64,
    others: &[Placed],
    use_start: bool,
    use_goal: bool,
) -> bool {
    others.iter().all(|o| {
        let min_dist = radius + o.radius + margin;
        (!use_start || (p - o.start).norm() >= min_dist)
            && (!use_goal || (p - o.goal).norm() >= min_dist)
    })
}

/// Draw the humans of one episode into `out` (cleared first). Returns the layout used.
pub fn generate(
    config: &EnvConfig,
    obstacles: &ObstacleGeometry,
    seed: u64,
    out: &mut Vec<HumanState>,
) -> Result<Layout, CrowdError> {
    let (mut rng, attempts, restarts) = match config.scenario_rng {
        ScenarioRng::Pcg64 => (
            Draws::Pcg64(Pcg64::seed_from_u64(seed)),
            MAX_PLACEMENT_ATTEMPTS,
            MAX_RESTARTS,
        ),
        ScenarioRng::Crowdnav => {
            let rng = NumpyLegacy::seed(seed).ok_or_else(|| CrowdError::InvalidArgument {
                what: "seed",
                message: format!(
                    "{seed} is out of range for scenario_rng = \"crowdnav\": \
                     np.random.seed takes 0 <= seed < 2^32"
                ),
            })?;
            (
                Draws::Numpy(Box::new(rng)),
                MAX_PLACEMENT_ATTEMPTS * MAX_RESTARTS,
                1,
            )
        }
    };
    let layout = match config.scenario {
        Scenario::CircleCrossing => Layout::Circle,
        Scenario::SquareCrossing => Layout::Square,
        Scenario::Mixed => {
            if rng.uniform() < config.mixed_circle_probability {
                Layout::Circle
            } else {
                Layout::Square
            }
        }
    };
    let mut placed: Vec<Placed> = Vec::with_capacity(config.num_humans + 1);
    let mut last_failed = 0;
    for _ in 0..restarts {
        match place_all(
            config,
            obstacles,
            layout,
            &mut rng,
            attempts,
            &mut placed,
            out,
        ) {
            Ok(()) => return Ok(layout),
            Err(human) => last_failed = human,
        }
    }
    Err(CrowdError::ScenarioGeneration {
        seed,
        human: last_failed,
        attempts: attempts * restarts,
    })
}

/// One placement attempt of every human; `Err(i)` when human i found no spot.
fn place_all(
    config: &EnvConfig,
    obstacles: &ObstacleGeometry,
    layout: Layout,
    rng: &mut Draws,
    attempts: usize,
    placed: &mut Vec<Placed>,
    out: &mut Vec<HumanState>,
) -> Result<(), usize> {
    let margin = config.discomfort_dist;
    placed.clear();
    placed.push(Placed {
        start: config.robot_start_vec(),
        goal: config.robot_goal_vec(),
        radius: config.robot_radius,
    });
    out.clear();
    for human in 0..config.num_humans {
        let (v_pref, radius) = if config.randomize_attributes {
            let [vlo, vhi] = config.random_v_pref_range;
            let [rlo, rhi] = config.random_radius_range;
            let v = vlo + (vhi - vlo) * rng.uniform();
            let r = rlo + (rhi - rlo) * rng.uniform();
            (v, r)
        } else {
            (config.human_v_pref, config.human_radius)
        };
        let clear = |p: Vec2| obstacles.is_empty() || obstacles.clearance(p) >= radius + margin;
        let give_up = human;
        let (start, goal) = match layout {
            Layout::Circle => {
                let mut found = None;
                for _ in 0..attempts {
                    let angle = rng.uniform() * std::f64::consts::TAU;
                    let nx = (rng.uniform() - 0.5) * v_pref;
                    let ny = (rng.uniform() - 0.5) * v_pref;
                    let p = Vec2::new(
                        config.circle_radius * angle.cos() + nx,
                        config.circle_radius * angle.sin() + ny,
                    );
                    if far_from(p, radius, margin, placed, true, true) && clear(p) && clear(-p) {
                        found = Some((p, -p));
                        break;
                    }
                }
                found.ok_or(give_up)?
            }
            Layout::Square => {
                let w = config.square_width;
                let sign = if rng.uniform() > 0.5 { -1.0 } else { 1.0 };
                let mut start = None;
                for _ in 0..attempts {
                    let px = rng.uniform() * w * 0.5 * sign;
                    let py = (rng.uniform() - 0.5) * w;
                    let p = Vec2::new(px, py);
                    if far_from(p, radius, margin, placed, true, false) && clear(p) {
                        start = Some(p);
                        break;
                    }
                }
                let start = start.ok_or(give_up)?;
                let mut goal = None;
                for _ in 0..attempts {
                    let gx = rng.uniform() * w * 0.5 * -sign;
                    let gy = (rng.uniform() - 0.5) * w;
                    let g = Vec2::new(gx, gy);
                    if far_from(g, radius, margin, placed, false, true) && clear(g) {
                        goal = Some(g);
                        break;
                    }
                }
                (start, goal.ok_or(give_up)?)
            }
        };
        let to_goal = goal - start;
        out.push(HumanState {
            position: start,
            velocity: Vec2::zeros(),
            goal,
            radius,
            v_pref,
            theta: to_goal.y.atan2(to_goal.x),
        });
        placed.push(Placed {
            start,
            goal,
            radius,
        });
    }
    Ok(())
}

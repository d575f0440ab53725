//! What the robot observes of the humans.
//!
//! Partial (the paper): `[px, py, theta, radius]`, no velocity, goal or
//! v_pref. Full (CrowdNav): `[px, py, vx, vy, radius]`. These writers are the
//! only place human state becomes an observation, so partial mode cannot leak
//! a velocity through the observation path.
//!
//! Row order: row j of an observation is human j (the simulator's stable
//! index, what a tracker's IDs give a real robot) unless `shuffle_humans`,
//! where the rows of each observation follow a `HumanOrder` drawn from the
//! episode seed and the step the observation belongs to. Every writer of
//! robot-visible human rows takes that order: the step's observation
//! (`write_humans`) and the lookahead's predicted next frame (which uses the
//! order of the next step, so that a candidate frame has the rows of the
//! observation it predicts). Internal state (ORCA, the predictors' finite
//! difference) keeps the stable index.

use crate::config::{Observability, MAX_HUMANS};
use crate::scenario::HumanState;
use crate::Vec2;

/// Which human each observed row shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HumanOrder {
    /// Row j is human j.
    Index,
    /// Row j is human `rows[j]` (a permutation of 0..num_humans).
    Shuffled { rows: [u8; MAX_HUMANS], len: usize },
}

/// splitmix64 (Steele et al. 2014): a small, fixed generator, so that the
/// order of a (seed, step) never changes with a `rand` release.
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl HumanOrder {
    /// The row order of the observation after `step` steps of the episode of
    /// `seed` (`Index` unless `shuffle`): a Fisher-Yates shuffle whose stream
    /// depends on (seed, step) only, so runs stay reproducible.
    pub fn of_step(shuffle: bool, seed: u64, step: u32, num_humans: usize) -> HumanOrder {
        if !shuffle {
            return HumanOrder::Index;
        }
        assert!(
            num_humans <= MAX_HUMANS,
            "num_humans is validated <= MAX_HUMANS"
        );
        let mut state = seed;
        let key = splitmix64(&mut state);
        let mut state = key ^ u64::from(step).wrapping_mul(0xD1B5_4A32_D192_ED03);
        let mut rows = [0u8; MAX_HUMANS];
        for (i, r) in rows.iter_mut().enumerate().take(num_humans) {
            *r = i as u8;
        }
        for i in (1..num_humans).rev() {
            // Modulo bias below 2^-57 for i < 64.
            let j = (splitmix64(&mut state) % (i as u64 + 1)) as usize;
            rows.swap(i, j);
        }
        HumanOrder::Shuffled {
            rows,
            len: num_humans,
        }
    }

    /// The human shown in row `row`.
    #[inline]
    pub fn human(&self, row: usize) -> usize {
        match self {
            HumanOrder::Index => row,
            HumanOrder::Shuffled { rows, len } => {
                debug_assert!(row < *len);
                rows[row] as usize
            }
        }
    }
}

/// Write one human's observation (`out.len()` = `obs.human_dim()`).
#[inline]
pub fn write_human(obs: Observability, h: &HumanState, out: &mut [f64]) {
    match obs {
        Observability::Partial => {
            out[0] = h.position.x;
            out[1] = h.position.y;
            out[2] = h.theta;
            out[3] = h.radius;
        }
        Observability::Full => {
            out[0] = h.position.x;
            out[1] = h.position.y;
            out[2] = h.velocity.x;
            out[3] = h.velocity.y;
            out[4] = h.radius;
        }
    }
}

/// Write every human's observation, row-major (`out.len()` = H * human_dim),
/// row j showing human `order.human(j)`.
pub fn write_humans(obs: Observability, humans: &[HumanState], order: HumanOrder, out: &mut [f64]) {
    let d = obs.human_dim();
    for (j, row) in out.chunks_exact_mut(d).take(humans.len()).enumerate() {
        write_human(obs, &humans[order.human(j)], row);
    }
}

/// Write a predicted human observation from an observed one: position
/// `position`, estimated velocity `velocity` (shown only in full mode),
/// orientation = direction of the estimate when it moves, else `theta`.
#[inline]
pub fn write_predicted(
    obs: Observability,
    position: Vec2,
    velocity: Vec2,
    theta: f64,
    radius: f64,
    out: &mut [f64],
) {
    let h = HumanState {
        position,
        velocity,
        goal: Vec2::zeros(),
        radius,
        v_pref: 0.0,
        theta: if velocity.norm() > crate::robot::HEADING_MIN_SPEED {
            velocity.y.atan2(velocity.x)
        } else {
            theta
        },
    };
    write_human(obs, &h, out);
}

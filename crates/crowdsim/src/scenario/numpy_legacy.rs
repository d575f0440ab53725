//! numpy's legacy global generator (`np.random.seed` / `np.random.random`),
//! the RNG CrowdNav draws its scenarios from.
//!
//! The generator itself is `rand_mt`'s reference MT19937; this file adds only
//! what numpy puts on top (numpy `_mt19937.pyx` `_legacy_seeding` and
//! `legacy_double` in its distributions code):
//! * `np.random.seed(s)` for an integer 0 <= s < 2^32 is MT19937's
//!   `init_genrand(s)` (numpy uses `init_by_array` only for array seeds);
//! * `np.random.random()` = `((a >> 5)·2^26 + (b >> 6)) / 2^53` from two
//!   32-bit outputs a, b: a 53-bit double in [0, 1).

use rand_mt::Mt;

/// `np.random.RandomState` in the state `np.random.seed(seed)` leaves it.
#[derive(Clone, Debug)]
pub struct NumpyLegacy {
    mt: Mt,
}

impl NumpyLegacy {
    /// `np.random.seed(seed)`; `None` where numpy raises ("Seed must be
    /// between 0 and 2**32 - 1").
    pub fn seed(seed: u64) -> Option<NumpyLegacy> {
        let seed = u32::try_from(seed).ok()?;
        Some(NumpyLegacy { mt: Mt::new(seed) })
    }

    /// `np.random.random()` (= `random_sample`): uniform in [0, 1), 53 bits.
    pub fn random(&mut self) -> f64 {
        let a = self.mt.next_u32() >> 5;
        let b = self.mt.next_u32() >> 6;
        (f64::from(a) * 67_108_864.0 + f64::from(b)) / 9_007_199_254_740_992.0
    }
}

#[cfg(test)]
mod tests {
    use super::NumpyLegacy;

    // Values printed by numpy 2.4.6: `np.random.seed(s); np.random.random(3)`.
    #[test]
    fn random_matches_numpy_for_small_and_large_seeds() {
        let cases: [(u64, [f64; 3]); 3] = [
            (
                0,
                [0.5488135039273248, 0.7151893663724195, 0.6027633760716439],
            ),
            (
                1000,
                [0.6535895854646095, 0.11500694312440574, 0.9502828643490245],
            ),
            (
                4_294_967_295,
                [0.0976320289940138, 0.9123828453026218, 0.78903530185164],
            ),
        ];
        for (seed, want) in cases {
            let mut rng = NumpyLegacy::seed(seed).unwrap();
            for w in want {
                assert_eq!(rng.random(), w, "seed {seed}");
            }
        }
    }

    #[test]
    fn seeds_numpy_refuses_are_refused() {
        assert!(NumpyLegacy::seed(1 << 32).is_none());
    }
}

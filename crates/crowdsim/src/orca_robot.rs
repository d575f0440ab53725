//! The ORCA robot: the demonstrator for imitation learning and the evaluation
//! baseline (CrowdNav's `ORCA` robot policy).
//!
//! The robot becomes an ORCA agent with radius `robot_radius +
//! orca_radius_padding + safety_space`, max speed v_pref and the humans'
//! preferred-velocity rule toward its goal; its neighbours are the humans
//! (radius `+ padding + safety_space`, as CrowdNav pads every agent), with
//! the human ORCA parameters of the config, and the config's obstacles.
//! The returned world-frame velocity is the action for holonomic robots; for
//! unicycle robots the caller maps it to `[v, rotation]`.

use rayon::prelude::*;

use crate::batch::{check_len, BatchEnv};
use crate::error::CrowdError;
use crate::orca;
use crate::Vec2;

/// Which human velocities the ORCA robot plans with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum VelocitySource {
    /// The humans' true velocities (CrowdNav's ORCA robot; hidden in partial mode).
    Oracle,
    /// Finite differences of the last two observed frames (zero on an
    /// episode's first frame): legitimate under partial observability.
    FiniteDifference,
}

impl BatchEnv {
    /// The velocity each env's robot would take as an ORCA agent; `out` is N x 2
    /// (`[vx, vy]` per env). `safety_space` >= 0 is added to every radius
    /// (CrowdNav's imitation learning uses 0.15).
    pub fn orca_robot_actions(
        &self,
        safety_space: f64,
        source: VelocitySource,
        out: &mut [f64],
    ) -> Result<(), CrowdError> {
        // Bounded like the config's lengths: 1e308 is finite but its square is not.
        let max = crate::config::MAX_LENGTH;
        if !(safety_space.is_finite() && (0.0..=max).contains(&safety_space)) {
            return Err(CrowdError::InvalidArgument {
                what: "safety_space",
                message: format!(
                    "must be finite, >= 0 and at most {max:e} m (MAX_LENGTH), got {safety_space:e}"
                ),
            });
        }
        check_len("out", self.envs.len() * 2, out.len())?;
        self.check_ready()?;
        let world = &self.world;
        let c = &world.config;
        let pad = c.orca_radius_padding + safety_space;
        let dt = c.time_step;
        let one = |(env, row): (&crate::episode::Episode, &mut [f64])| {
            let mut guard = env.look.lock().unwrap_or_else(|p| p.into_inner());
            let look = &mut *guard;
            let r = &env.robot;
            look.agents.clear();
            look.agents.push(world.orca_agent(
                r.position,
                r.velocity,
                world.pref_velocity(r.position, r.goal, r.v_pref),
                r.radius + pad,
                r.v_pref,
            ));
            for (h, prev) in env.humans.iter().zip(&env.prev_positions) {
                let velocity = match source {
                    VelocitySource::Oracle => h.velocity,
                    VelocitySource::FiniteDifference => (h.position - prev) / dt,
                };
                // Neighbours' preferred velocities do not enter agent 0's ORCA.
                look.agents.push(world.orca_agent(
                    h.position,
                    velocity,
                    Vec2::zeros(),
                    h.radius + pad,
                    r.v_pref,
                ));
            }
            let v =
                orca::compute_new_velocity(0, &look.agents, &world.obstacles, dt, &mut look.orca);
            row[0] = v.x;
            row[1] = v.y;
        };
        if self.serial() {
            self.envs.iter().zip(out.chunks_mut(2)).for_each(one);
        } else {
            self.pool_install(|| {
                self.envs
                    .par_iter()
                    .zip(out.par_chunks_mut(2))
                    .with_min_len(4)
                    .for_each(one)
            });
        }
        Ok(())
    }
}

//! Batched one-step lookahead: for every env and every candidate action, the
//! robot's next state and the reward it would get against a prediction of the
//! humans' next positions.
//!
//! The prediction is computed once per env and reused for every candidate.
//! The candidate's reward uses the step's own rule (`World::judge`): the swept
//! test against the predicted human motion, success and timeout.
//!
//! Predictors (only `Oracle` reads hidden state):
//! * `ConstantVelocity`: each human keeps the velocity estimated from the last
//!   two observed frames (zero on an episode's first frame): end = 2p - p_prev.
//! * `Static`: humans stay where they are.
//! * `Oracle`: the true ORCA step (reference only; in partial mode this uses
//!   velocities the robot cannot observe).
//!
//!
//! `lookahead_given` takes the prediction from the caller instead (a learned
//! predictor outside the crate): N x H x 2 next positions, row j of env k the
//! human shown in row j of env k's *current* observation (which
//! `shuffle_humans` permutes), used wherever a built-in predictor's ends are:
//! the swept test, the reward and the predicted rows, whose velocity (full
//! mode; the orientation in both modes) is (end - position) / dt.
//!
//! The predictors pair each human with itself by the simulator's index; the
//! predicted rows are written in the next observation's row order (which
//! `shuffle_humans` permutes; `observation::HumanOrder`).

use rayon::prelude::*;

use crate::batch::{check_len, BatchEnv, ROBOT_DIM};
use crate::error::CrowdError;
use crate::observation::{write_predicted, HumanOrder};
use crate::robot::{Command, RobotState};
use crate::Vec2;

/// How the humans' next positions are predicted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Predictor {
    ConstantVelocity,
    Static,
    /// The true ORCA step: reference results only.
    Oracle,
}

/// One env's part of the lookahead: (index, episode) and its output rows
/// (robot, reward, done, predicted humans).
type EnvRows<'a> = (
    (usize, &'a crate::episode::Episode),
    &'a mut [f64],
    &'a mut [f64],
    &'a mut [bool],
    &'a mut [f64],
);

/// Where the humans' next positions come from.
#[derive(Clone, Copy)]
enum Source<'a> {
    Builtin(Predictor),
    /// N x H x 2 positions in the current observation's row order (checked).
    Given(&'a [f64]),
}

impl BatchEnv {
    /// See the module docs. `candidates`: `None` = the 81 discrete actions,
    /// else A x 2 continuous commands (finite; clipped like `step_continuous`).
    /// Outputs: `out_robot` N·A·9 (robot observation after the action),
    /// `out_reward` N·A, `out_done` N·A (the candidate would end the episode
    /// by success or collision), `out_humans` N·H·D (predicted next human
    /// observations; velocity columns in full mode hold the predictor's estimate).
    pub fn lookahead(
        &self,
        predictor: Predictor,
        candidates: Option<&[f64]>,
        out_robot: &mut [f64],
        out_reward: &mut [f64],
        out_done: &mut [bool],
        out_humans: &mut [f64],
    ) -> Result<(), CrowdError> {
        self.lookahead_from(
            Source::Builtin(predictor),
            candidates,
            out_robot,
            out_reward,
            out_done,
            out_humans,
        )
    }

    /// The lookahead with the humans' next positions given by the caller:
    /// `predicted` N·H·2 (env, row of the current observation, x/y), finite.
    /// Candidates and outputs as in `lookahead`; the predicted rows' velocity
    /// is (predicted − position) / time_step.
    pub fn lookahead_given(
        &self,
        predicted: &[f64],
        candidates: Option<&[f64]>,
        out_robot: &mut [f64],
        out_reward: &mut [f64],
        out_done: &mut [bool],
        out_humans: &mut [f64],
    ) -> Result<(), CrowdError> {
        let h = self.world.config.num_humans;
        check_len("predicted", self.envs.len() * h * 2, predicted.len())?;
        if let Some(i) = predicted.iter().position(|v| !v.is_finite()) {
            return Err(CrowdError::InvalidArgument {
                what: "predicted",
                message: format!(
                    "value [{}, {}, {}] = {} is not finite",
                    i / (2 * h),
                    (i / 2) % h,
                    i % 2,
                    predicted[i]
                ),
            });
        }
        self.lookahead_from(
            Source::Given(predicted),
            candidates,
            out_robot,
            out_reward,
            out_done,
            out_humans,
        )
    }

    fn lookahead_from(
        &self,
        source: Source<'_>,
        candidates: Option<&[f64]>,
        out_robot: &mut [f64],
        out_reward: &mut [f64],
        out_done: &mut [bool],
        out_humans: &mut [f64],
    ) -> Result<(), CrowdError> {
        let world = &self.world;
        let model = &world.robot_model;
        let num_actions = match candidates {
            None => model.discrete_commands().len(),
            Some(c) => {
                if c.is_empty() || c.len() % 2 != 0 {
                    return Err(CrowdError::InvalidArgument {
                        what: "candidates",
                        message: format!(
                            "expected a non-empty A x 2 array, got {} values",
                            c.len()
                        ),
                    });
                }
                if let Some(i) = c.iter().position(|v| !v.is_finite()) {
                    return Err(CrowdError::NonFiniteCandidate { index: i / 2 });
                }
                c.len() / 2
            }
        };
        let n = self.envs.len();
        let h = world.config.num_humans;
        let d = world.human_dim;
        check_len("out_robot", n * num_actions * ROBOT_DIM, out_robot.len())?;
        check_len("out_reward", n * num_actions, out_reward.len())?;
        check_len("out_done", n * num_actions, out_done.len())?;
        check_len("out_humans", n * h * d, out_humans.len())?;
        self.check_ready()?;
        let motion_of = |robot: &RobotState, a: usize| match candidates {
            None => model.motion_discrete(robot, a),
            Some(c) => model.motion(
                robot,
                model.clip(Command {
                    a: c[2 * a],
                    b: c[2 * a + 1],
                }),
            ),
        };
        let dt = world.config.time_step;
        let observability = world.config.observability;
        let shuffle = world.config.shuffle_humans;

        // The lookahead of one env (the humans' prediction once, then every candidate).
        let one = |((k, env), robot_rows, rewards, dones, human_rows): EnvRows<'_>| {
            let mut guard = env.look.lock().unwrap_or_else(|p| p.into_inner());
            let look = &mut *guard;
            let humans = &env.humans;
            // The humans' prediction: once per env.
            match source {
                Source::Builtin(Predictor::ConstantVelocity) => {
                    for ((v, end), (hs, prev)) in look
                        .velocities
                        .iter_mut()
                        .zip(look.ends.iter_mut())
                        .zip(humans.iter().zip(&env.prev_positions))
                    {
                        let step = hs.position - prev;
                        *end = hs.position + step;
                        *v = step / dt;
                    }
                }
                Source::Builtin(Predictor::Static) => {
                    for ((v, end), hs) in look
                        .velocities
                        .iter_mut()
                        .zip(look.ends.iter_mut())
                        .zip(humans)
                    {
                        *end = hs.position;
                        *v = Vec2::zeros();
                    }
                }
                Source::Builtin(Predictor::Oracle) => {
                    world.human_velocities(
                        &env.robot,
                        humans,
                        &mut look.agents,
                        &mut look.orca,
                        &mut look.velocities,
                    );
                    for ((end, hs), v) in look.ends.iter_mut().zip(humans).zip(&look.velocities) {
                        *end = hs.position + v * dt;
                    }
                }
                Source::Given(predicted) => {
                    // Row j of the current observation shows human order.human(j).
                    let order = HumanOrder::of_step(shuffle, env.seed, env.steps, h);
                    let rows = &predicted[k * h * 2..(k + 1) * h * 2];
                    for (j, p) in rows.chunks_exact(2).enumerate() {
                        let i = order.human(j);
                        let end = Vec2::new(p[0], p[1]);
                        look.ends[i] = end;
                        look.velocities[i] = (end - humans[i].position) / dt;
                    }
                }
            }
            // In the row order of the next step's observation, the frame it predicts.
            let order = HumanOrder::of_step(shuffle, env.seed, env.steps + 1, h);
            for (j, row) in human_rows.chunks_exact_mut(d).enumerate() {
                let i = order.human(j);
                let hs = &humans[i];
                let (end, v) = (look.ends[i], look.velocities[i]);
                write_predicted(observability, end, v, hs.theta, hs.radius, row);
            }
            let steps_after = env.steps + 1;
            for a in 0..num_actions {
                let motion = motion_of(&env.robot, a);
                let (event, reward, _, _) =
                    world.judge(&env.robot, &motion, humans, &look.ends, steps_after);
                rewards[a] = reward;
                dones[a] = event.is_terminal();
                RobotState {
                    position: motion.end,
                    velocity: motion.velocity,
                    theta: motion.theta,
                    ..env.robot
                }
                .write_obs(&mut robot_rows[a * ROBOT_DIM..(a + 1) * ROBOT_DIM]);
            }
        };
        if self.serial() {
            self.envs
                .iter()
                .enumerate()
                .zip(out_robot.chunks_mut(num_actions * ROBOT_DIM))
                .zip(out_reward.chunks_mut(num_actions))
                .zip(out_done.chunks_mut(num_actions))
                .zip(out_humans.chunks_mut(h * d))
                .for_each(|((((e, r), w), dn), hu)| one((e, r, w, dn, hu)));
        } else {
            self.pool_install(|| {
                (
                    self.envs.par_iter().enumerate(),
                    out_robot.par_chunks_mut(num_actions * ROBOT_DIM),
                    out_reward.par_chunks_mut(num_actions),
                    out_done.par_chunks_mut(num_actions),
                    out_humans.par_chunks_mut(h * d),
                )
                    .into_par_iter()
                    .with_min_len(4)
                    .for_each(one);
            });
        }
        Ok(())
    }
}

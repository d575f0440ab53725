//! `BatchEnv`: N independent episodes stepped in parallel.
//!
//! * Parallelism: rayon `par_chunks_mut` over env slots on a pool whose size
//!   the caller picks. Each env owns its state and scratch, and episodes are
//!   seeded per env, so results are bit-identical for any thread count.
//! * Outputs are struct-of-arrays buffers allocated once in `new`.
//! * Autoreset (`set_autoreset(seed_start, seed_stride)`): env k's j-th
//!   automatic reset (j = 0, 1, ...) uses seed
//!   `seed_start + (j·N + k)·seed_stride` (wrapping), so with stride 1 the
//!   streams of all envs interleave into seed_start, seed_start + 1, ...
//!   without overlap. The ended episode's last observation goes to `final_*`
//!   (gymnasium's SAME_STEP mode).
//! * Without autoreset an ended env is frozen until reset: its action is
//!   ignored, its observation and event stay, reward 0, terminated =
//!   truncated = false, `active` false, dmin = inf.
//! * Finished-episode records go to a bounded buffer (`records` module):
//!   the newest `max(4096, N)` by default, so a caller that never calls
//!   `take_finished` keeps flat memory; `set_record_capacity(None)` keeps all.

use rayon::prelude::*;
use rayon::ThreadPool;

use crate::config::EnvConfig;
use crate::episode::{Episode, EpisodeRecord, Status, World};
use crate::error::{ConfigError, CrowdError};
use crate::records::EpisodeRecords;
use crate::reward::Event;
use crate::robot::{Command, Motion, RobotState, NUM_DISCRETE_ACTIONS};
use crate::scenario::HumanState;

/// Columns of the robot observation.
pub const ROBOT_DIM: usize = 9;

/// One chunk's share of every per-env buffer, in `step_with`'s order.
type ChunkBuffers<'a> = (
    &'a mut [Episode],
    &'a mut [SlotNote],
    &'a mut [f64],
    &'a mut [f64],
    &'a mut [f64],
    &'a mut [u8],
    &'a mut [bool],
    &'a mut [bool],
    &'a mut [bool],
    &'a mut [f64],
    &'a mut [f64],
    &'a mut [f64],
);

/// Per-env results of one parallel step that need a serial pass afterwards.
#[derive(Debug, Default, Clone)]
pub(crate) struct SlotNote {
    pub finished: Option<EpisodeRecord>,
    pub error: Option<CrowdError>,
}

/// A batch of independent crowd-navigation episodes.
pub struct BatchEnv {
    pub(crate) world: World,
    pub(crate) envs: Vec<Episode>,
    notes: Vec<SlotNote>,
    pool: ThreadPool,
    num_threads: usize,
    chunk: usize,
    autoreset: Option<(u64, u64)>,
    robot_obs: Vec<f64>,
    human_obs: Vec<f64>,
    reward: Vec<f64>,
    event: Vec<u8>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    active: Vec<bool>,
    final_robot_obs: Vec<f64>,
    final_human_obs: Vec<f64>,
    dmin: Vec<f64>,
    records: EpisodeRecords,
}

impl std::fmt::Debug for BatchEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BatchEnv")
            .field("num_envs", &self.envs.len())
            .field("num_threads", &self.num_threads)
            .field("config", &self.world.config)
            .finish()
    }
}

impl BatchEnv {
    /// `num_threads` 0 = one per core. Envs start un-reset: call `reset`.
    pub fn new(
        config: EnvConfig,
        num_envs: usize,
        num_threads: usize,
    ) -> Result<BatchEnv, ConfigError> {
        if num_envs == 0 {
            return Err(ConfigError {
                field: "num_envs".into(),
                message: "must be >= 1".into(),
            });
        }
        let world = World::new(config)?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(num_threads)
            .build()
            .map_err(|e| ConfigError {
                field: "num_threads".into(),
                message: format!("could not build the thread pool: {e}"),
            })?;
        let threads = pool.current_num_threads();
        // A few chunks per thread balance the load; the split has no effect on results.
        let chunk = num_envs.div_ceil(threads * 4).max(1);
        let h = world.config.num_humans;
        let hd = h * world.human_dim;
        Ok(BatchEnv {
            envs: (0..num_envs).map(|_| Episode::new(h)).collect(),
            notes: vec![SlotNote::default(); num_envs],
            pool,
            num_threads: threads,
            chunk,
            autoreset: None,
            robot_obs: vec![0.0; num_envs * ROBOT_DIM],
            human_obs: vec![0.0; num_envs * hd],
            reward: vec![0.0; num_envs],
            event: vec![0; num_envs],
            terminated: vec![false; num_envs],
            truncated: vec![false; num_envs],
            active: vec![false; num_envs],
            final_robot_obs: vec![0.0; num_envs * ROBOT_DIM],
            final_human_obs: vec![0.0; num_envs * hd],
            dmin: vec![f64::INFINITY; num_envs],
            records: EpisodeRecords::default_for(num_envs),
            world,
        })
    }

    pub fn config(&self) -> &EnvConfig {
        &self.world.config
    }

    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    pub fn num_humans(&self) -> usize {
        self.world.config.num_humans
    }

    /// Columns per human in `human_obs` (4 partial, 5 full).
    pub fn human_dim(&self) -> usize {
        self.world.human_dim
    }

    pub fn num_actions(&self) -> usize {
        NUM_DISCRETE_ACTIONS
    }

    pub fn num_threads(&self) -> usize {
        self.num_threads
    }

    /// The discrete action set as `[a, b]` rows (81 x 2): `[vx, vy]` or `[v, rotation]`.
    pub fn discrete_actions(&self) -> Vec<f64> {
        self.world
            .robot_model
            .discrete_commands()
            .iter()
            .flat_map(|c| [c.a, c.b])
            .collect()
    }

    /// Enable autoreset with per-env seed streams (see the module docs).
    pub fn set_autoreset(&mut self, seed_start: u64, seed_stride: u64) {
        self.autoreset = Some((seed_start, seed_stride));
    }

    pub fn disable_autoreset(&mut self) {
        self.autoreset = None;
    }

    pub fn autoreset(&self) -> Option<(u64, u64)> {
        self.autoreset
    }

    /// Reset every env (`seeds.len()` = N).
    pub fn reset(&mut self, seeds: &[u64]) -> Result<(), CrowdError> {
        check_len("seeds", self.envs.len(), seeds.len())?;
        let indices: Vec<usize> = (0..self.envs.len()).collect();
        self.reset_envs(&indices, seeds)
    }

    /// Reset the envs `indices` with `seeds` (same length); the others are untouched.
    pub fn reset_envs(&mut self, indices: &[usize], seeds: &[u64]) -> Result<(), CrowdError> {
        check_len("seeds", indices.len(), seeds.len())?;
        let n = self.envs.len();
        if let Some(&index) = indices.iter().find(|&&i| i >= n) {
            return Err(CrowdError::EnvOutOfRange { index, num_envs: n });
        }
        let hd = self.world.config.num_humans * self.world.human_dim;
        for (&i, &seed) in indices.iter().zip(seeds) {
            let env = &mut self.envs[i];
            env.reset(&self.world, seed)?;
            env.autoresets = 0;
            env.write_obs(
                &self.world,
                &mut self.robot_obs[i * ROBOT_DIM..(i + 1) * ROBOT_DIM],
                &mut self.human_obs[i * hd..(i + 1) * hd],
            );
            self.reward[i] = 0.0;
            self.event[i] = Event::Running.as_u8();
            self.terminated[i] = false;
            self.truncated[i] = false;
            self.active[i] = true;
            self.dmin[i] = f64::INFINITY;
        }
        Ok(())
    }

    /// Step with discrete actions (`actions.len()` = N, each < 81). Actions of
    /// frozen envs are ignored (and not checked).
    pub fn step_discrete(&mut self, actions: &[u32]) -> Result<(), CrowdError> {
        check_len("actions", self.envs.len(), actions.len())?;
        self.check_ready()?;
        for (index, &a) in actions.iter().enumerate() {
            if self.active[index] && a as usize >= NUM_DISCRETE_ACTIONS {
                return Err(CrowdError::ActionOutOfRange {
                    index,
                    value: a as i64,
                    num_actions: NUM_DISCRETE_ACTIONS,
                });
            }
        }
        self.step_with(|w, i, robot| w.robot_model.motion_discrete(robot, actions[i] as usize))
    }

    /// Step with continuous commands (`actions.len()` = 2N, finite; clipped to
    /// the robot's limits, see `RobotModel::clip`).
    pub fn step_continuous(&mut self, actions: &[f64]) -> Result<(), CrowdError> {
        check_len("actions", self.envs.len() * 2, actions.len())?;
        self.check_ready()?;
        for index in 0..self.envs.len() {
            if self.active[index]
                && !(actions[2 * index].is_finite() && actions[2 * index + 1].is_finite())
            {
                return Err(CrowdError::NonFiniteAction { index });
            }
        }
        self.step_with(|w, i, robot| {
            let cmd = w.robot_model.clip(Command {
                a: actions[2 * i],
                b: actions[2 * i + 1],
            });
            w.robot_model.motion(robot, cmd)
        })
    }

    /// Every env has been reset at least once.
    pub(crate) fn check_ready(&self) -> Result<(), CrowdError> {
        match self.envs.iter().position(|e| e.status == Status::NotReset) {
            Some(index) => Err(CrowdError::NotReset { index }),
            None => Ok(()),
        }
    }

    /// The parallel step: every active env steps with `command(index)`.
    fn step_with(
        &mut self,
        motion: impl Fn(&World, usize, &RobotState) -> Motion + Sync,
    ) -> Result<(), CrowdError> {
        let world = &self.world;
        let autoreset = self.autoreset;
        let n = self.envs.len();
        let chunk = self.chunk;
        let hd = world.config.num_humans * world.human_dim;
        let motion = &motion;
        // One chunk of envs; `ci` is the chunk index.
        let body = |(ci, (envs, notes, ro, ho, rw, ev, te, tr, ac, fro, fho, dm)): (
            usize,
            ChunkBuffers,
        )| {
            for k in 0..envs.len() {
                let index = ci * chunk + k;
                let env = &mut envs[k];
                let note = &mut notes[k];
                note.finished = None;
                note.error = None;
                let robot_row = &mut ro[k * ROBOT_DIM..(k + 1) * ROBOT_DIM];
                let human_rows = &mut ho[k * hd..(k + 1) * hd];
                if env.status != Status::Running {
                    // Frozen (ended without autoreset).
                    rw[k] = 0.0;
                    te[k] = false;
                    tr[k] = false;
                    ac[k] = false;
                    dm[k] = f64::INFINITY;
                    continue;
                }
                let m = motion(world, index, env.robot());
                let result = env.step(world, m);
                rw[k] = result.reward;
                ev[k] = result.event.as_u8();
                te[k] = result.event.is_terminal();
                tr[k] = result.event == Event::Timeout;
                dm[k] = result.dmin;
                env.write_obs(world, robot_row, human_rows);
                if !result.event.is_done() {
                    continue;
                }
                note.finished = Some(env.record(world, index, result.event));
                fro[k * ROBOT_DIM..(k + 1) * ROBOT_DIM].copy_from_slice(robot_row);
                fho[k * hd..(k + 1) * hd].copy_from_slice(human_rows);
                match autoreset {
                    Some((start, stride)) => {
                        let j = env.autoresets;
                        let seed = start.wrapping_add(
                            j.wrapping_mul(n as u64)
                                .wrapping_add(index as u64)
                                .wrapping_mul(stride),
                        );
                        env.autoresets += 1;
                        match env.reset(world, seed) {
                            Ok(()) => env.write_obs(world, robot_row, human_rows),
                            Err(e) => note.error = Some(e),
                        }
                    }
                    None => ac[k] = false,
                }
            }
        };
        if self.serial() {
            // Serial on the caller's thread: a hop into the pool costs several
            // microseconds, more than a small step (results are identical).
            body((
                0,
                (
                    &mut self.envs[..],
                    &mut self.notes[..],
                    &mut self.robot_obs[..],
                    &mut self.human_obs[..],
                    &mut self.reward[..],
                    &mut self.event[..],
                    &mut self.terminated[..],
                    &mut self.truncated[..],
                    &mut self.active[..],
                    &mut self.final_robot_obs[..],
                    &mut self.final_human_obs[..],
                    &mut self.dmin[..],
                ),
            ));
        } else {
            let buffers = (
                self.envs.par_chunks_mut(chunk),
                self.notes.par_chunks_mut(chunk),
                self.robot_obs.par_chunks_mut(chunk * ROBOT_DIM),
                self.human_obs.par_chunks_mut(chunk * hd),
                self.reward.par_chunks_mut(chunk),
                self.event.par_chunks_mut(chunk),
                self.terminated.par_chunks_mut(chunk),
                self.truncated.par_chunks_mut(chunk),
                self.active.par_chunks_mut(chunk),
                self.final_robot_obs.par_chunks_mut(chunk * ROBOT_DIM),
                self.final_human_obs.par_chunks_mut(chunk * hd),
                self.dmin.par_chunks_mut(chunk),
            );
            self.pool
                .install(|| buffers.into_par_iter().enumerate().for_each(body));
        }
        let mut first_error = None;
        for note in &mut self.notes {
            if let Some(r) = note.finished.take() {
                self.records.push(r);
            }
            if let Some(e) = note.error.take() {
                first_error.get_or_insert(e);
            }
        }
        match first_error {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Run on the caller's thread (one thread or one env): a hop into the
    /// pool costs several microseconds, more than a small step; results are
    /// identical either way.
    pub(crate) fn serial(&self) -> bool {
        self.num_threads == 1 || self.envs.len() == 1
    }

    /// Run `f` on this batch's thread pool.
    pub(crate) fn pool_install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        self.pool.install(f)
    }

    /// Robot observations, N x 9.
    pub fn robot_obs(&self) -> &[f64] {
        &self.robot_obs
    }

    /// Human observations, N x H x D.
    pub fn human_obs(&self) -> &[f64] {
        &self.human_obs
    }

    pub fn reward(&self) -> &[f64] {
        &self.reward
    }

    /// This step's event per env (`Event` codes).
    pub fn event(&self) -> &[u8] {
        &self.event
    }

    /// Success or collision this step.
    pub fn terminated(&self) -> &[bool] {
        &self.terminated
    }

    /// Timeout this step.
    pub fn truncated(&self) -> &[bool] {
        &self.truncated
    }

    /// False for envs that ended without autoreset (frozen until reset).
    pub fn active(&self) -> &[bool] {
        &self.active
    }

    /// The terminal robot observation of envs that ended this step.
    pub fn final_robot_obs(&self) -> &[f64] {
        &self.final_robot_obs
    }

    /// The terminal human observation of envs that ended this step.
    pub fn final_human_obs(&self) -> &[f64] {
        &self.final_human_obs
    }

    /// Minimum separation over this step (inf for frozen envs).
    pub fn dmin(&self) -> &[f64] {
        &self.dmin
    }

    /// Records of episodes finished since the last `take_finished`, in (step,
    /// env) order: the newest `record_capacity()` of them.
    pub fn records(&self) -> &EpisodeRecords {
        &self.records
    }

    /// The kept records, oldest first; the buffer is left empty.
    pub fn take_finished(&mut self) -> Vec<EpisodeRecord> {
        self.records.take()
    }

    /// Keep at most `capacity` records (None = all, for callers that drain
    /// them); lowering it drops the oldest.
    pub fn set_record_capacity(&mut self, capacity: Option<usize>) {
        self.records.set_capacity(capacity);
    }

    pub fn record_capacity(&self) -> Option<usize> {
        self.records.capacity()
    }

    /// Records dropped because the buffer was full (since `new`).
    pub fn records_dropped(&self) -> u64 {
        self.records.dropped()
    }

    /// Seed of each env's current episode.
    pub fn seeds(&self) -> Vec<u64> {
        self.envs.iter().map(|e| e.seed()).collect()
    }

    /// Steps taken in each env's current episode.
    pub fn episode_steps(&self) -> Vec<u32> {
        self.envs.iter().map(|e| e.steps()).collect()
    }

    fn env(&self, index: usize) -> Result<&Episode, CrowdError> {
        self.envs.get(index).ok_or(CrowdError::EnvOutOfRange {
            index,
            num_envs: self.envs.len(),
        })
    }

    /// One env's robot state.
    pub fn robot_state(&self, index: usize) -> Result<RobotState, CrowdError> {
        Ok(*self.env(index)?.robot())
    }

    /// One env's hidden human states (reference results and tests only).
    pub fn oracle_human_states(&self, index: usize) -> Result<&[HumanState], CrowdError> {
        Ok(self.env(index)?.oracle_humans())
    }

    /// Overwrite one hidden human state and refresh that env's observation
    /// (tests and hand-made situations only). The previous observed frame is
    /// left as it was.
    pub fn oracle_set_human_state(
        &mut self,
        index: usize,
        human: usize,
        state: HumanState,
    ) -> Result<(), CrowdError> {
        check_state(
            "human",
            [state.position, state.velocity, state.goal],
            state.theta,
            state.radius,
            state.v_pref,
        )?;
        let num_humans = self.world.config.num_humans;
        self.oracle_edit(index, |env| {
            let slot =
                env.oracle_humans_mut()
                    .get_mut(human)
                    .ok_or(CrowdError::HumanOutOfRange {
                        index: human,
                        num_humans,
                    })?;
            *slot = state;
            Ok(())
        })
    }

    /// Overwrite one env's robot state and refresh its observation (tests only).
    pub fn oracle_set_robot_state(
        &mut self,
        index: usize,
        state: RobotState,
    ) -> Result<(), CrowdError> {
        check_state(
            "robot",
            [state.position, state.velocity, state.goal],
            state.theta,
            state.radius,
            state.v_pref,
        )?;
        self.oracle_edit(index, |env| {
            *env.oracle_robot_mut() = state;
            Ok(())
        })
    }

    /// Apply `edit` to env `index`, then rewrite that env's observation.
    fn oracle_edit(
        &mut self,
        index: usize,
        edit: impl FnOnce(&mut Episode) -> Result<(), CrowdError>,
    ) -> Result<(), CrowdError> {
        let hd = self.world.config.num_humans * self.world.human_dim;
        let num_envs = self.envs.len();
        let env = self
            .envs
            .get_mut(index)
            .ok_or(CrowdError::EnvOutOfRange { index, num_envs })?;
        edit(env)?;
        env.write_obs(
            &self.world,
            &mut self.robot_obs[index * ROBOT_DIM..(index + 1) * ROBOT_DIM],
            &mut self.human_obs[index * hd..(index + 1) * hd],
        );
        Ok(())
    }
}

/// A hand-set agent state must be finite, with positive radius and v_pref.
fn check_state(
    who: &str,
    vectors: [crate::Vec2; 3],
    theta: f64,
    radius: f64,
    v_pref: f64,
) -> Result<(), CrowdError> {
    let ok = vectors.iter().all(|v| v.x.is_finite() && v.y.is_finite())
        && theta.is_finite()
        && radius.is_finite()
        && radius > 0.0
        && v_pref.is_finite()
        && v_pref > 0.0;
    if ok {
        return Ok(());
    }
    Err(CrowdError::InvalidArgument {
        what: "state",
        message: format!("{who} state must be finite with radius > 0 and v_pref > 0"),
    })
}

pub(crate) fn check_len(what: &'static str, expected: usize, got: usize) -> Result<(), CrowdError> {
    if expected == got {
        Ok(())
    } else {
        Err(CrowdError::WrongLength {
            what,
            expected,
            got,
        })
    }
}

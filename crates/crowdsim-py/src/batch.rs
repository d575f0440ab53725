//! `BatchEnv`: the Rust batch of episodes with numpy in and out.
//!
//! Every output is a fresh numpy array holding one copy of the Rust buffer
//! (owned by numpy, safe to keep across steps). Steps run with the GIL
//! released. After a Rust panic (a bug) the object refuses further calls
//! rather than expose a half-updated state.

use crowdsim::batch::{BatchEnv, ROBOT_DIM};
use crowdsim::lookahead::Predictor;
use crowdsim::orca_robot::VelocitySource;
use crowdsim::Vec2;
use numpy::PyArrayDyn;
use pyo3::exceptions::{PyIndexError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{
    discrete_actions, finite_float_rows, finite_floats, owned_to_numpy, to_numpy, u64_list,
};
use crate::config::config_from_py;
use crate::errors::{config_error, crowd_error};
use crate::guard;

fn positive_count(value: i64, name: &str) -> PyResult<usize> {
    if value <= 0 {
        return Err(PyValueError::new_err(format!(
            "{name} must be >= 1, got {value}"
        )));
    }
    usize::try_from(value)
        .map_err(|_| PyValueError::new_err(format!("{name} is too large: {value}")))
}

/// N independent crowd-navigation episodes stepped in parallel.
#[pyclass(name = "BatchEnv", module = "prl_rs._crowdsim")]
pub struct PyBatchEnv {
    env: BatchEnv,
    poisoned: bool,
}

impl PyBatchEnv {
    /// Run `f` on the batch with the GIL released; a panic poisons the object.
    fn call<T, F>(&mut self, py: Python<'_>, what: &str, f: F) -> PyResult<T>
    where
        T: Send,
        F: Send + FnOnce(&mut BatchEnv) -> T,
    {
        self.check()?;
        let env = &mut self.env;
        let out = guard::run(py, what, || f(env));
        if out.is_err() {
            self.poisoned = true;
        }
        out
    }

    fn check(&self) -> PyResult<()> {
        if self.poisoned {
            Err(PyRuntimeError::new_err(
                "this BatchEnv hit an internal error earlier and can no longer be used; create a new one",
            ))
        } else {
            Ok(())
        }
    }

    fn n(&self) -> usize {
        self.env.num_envs()
    }

    fn human_shape(&self) -> [usize; 3] {
        [self.n(), self.env.num_humans(), self.env.human_dim()]
    }

    /// A copy of one output buffer (refused once poisoned).
    fn rows<'py, T: numpy::Element + Copy>(
        &self,
        py: Python<'py>,
        data: &[T],
        shape: &[usize],
    ) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
        self.check()?;
        to_numpy(py, data, shape)
    }
}

#[pymethods]
impl PyBatchEnv {
    #[new]
    #[pyo3(signature = (config = None, num_envs = 1, num_threads = 0))]
    fn new(
        py: Python<'_>,
        config: Option<&Bound<'_, PyAny>>,
        num_envs: i64,
        num_threads: i64,
    ) -> PyResult<Self> {
        let config = config_from_py(py, config)?;
        let n = positive_count(num_envs, "num_envs")?;
        let threads = usize::try_from(num_threads).map_err(|_| {
            PyValueError::new_err(format!("num_threads must be >= 0, got {num_threads}"))
        })?;
        let env = guard::run(py, "BatchEnv()", || BatchEnv::new(config, n, threads))?
            .map_err(config_error)?;
        Ok(PyBatchEnv {
            env,
            poisoned: false,
        })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.n()
    }

    #[getter]
    fn num_humans(&self) -> usize {
        self.env.num_humans()
    }

    #[getter]
    fn human_dim(&self) -> usize {
        self.env.human_dim()
    }

    #[getter]
    fn num_actions(&self) -> usize {
        self.env.num_actions()
    }

    #[getter]
    fn num_threads(&self) -> usize {
        self.env.num_threads()
    }

    #[getter]
    fn time_step(&self) -> f64 {
        self.env.config().time_step
    }

    #[getter]
    fn config_json(&self) -> PyResult<String> {
        guard::run_held("config_json", || self.env.config().to_json())
    }

    /// (num_actions, 2): the discrete action set as continuous commands.
    fn discrete_actions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let rows = guard::run_held("discrete_actions", || self.env.discrete_actions())?;
        let a = rows.len() / 2;
        owned_to_numpy(py, rows, &[a, 2])
    }

    /// Reset every env with ``seeds`` (length num_envs).
    fn reset(&mut self, py: Python<'_>, seeds: &Bound<'_, PyAny>) -> PyResult<()> {
        let seeds = u64_list(seeds, "seeds")?;
        self.call(py, "reset", |e| e.reset(&seeds))?
            .map_err(|e| crowd_error(e, "seeds"))
    }

    /// Reset the envs ``indices`` with ``seeds`` (same length); the others are untouched.
    fn reset_envs(
        &mut self,
        py: Python<'_>,
        indices: &Bound<'_, PyAny>,
        seeds: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let idx = u64_list(indices, "indices")?;
        let seeds = u64_list(seeds, "seeds")?;
        let idx: Vec<usize> = idx
            .into_iter()
            .map(|i| usize::try_from(i).unwrap_or(usize::MAX))
            .collect();
        self.call(py, "reset_envs", |e| e.reset_envs(&idx, &seeds))?
            .map_err(|e| crowd_error(e, "indices"))
    }

    /// Same-step autoreset: env k's j-th automatic reset uses seed
    /// ``seed_start + (j*N + k)*seed_stride``.
    fn set_autoreset(&mut self, seed_start: u64, seed_stride: u64) -> PyResult<()> {
        self.check()?;
        self.env.set_autoreset(seed_start, seed_stride);
        Ok(())
    }

    /// Ended envs are frozen until reset.
    fn disable_autoreset(&mut self) -> PyResult<()> {
        self.check()?;
        self.env.disable_autoreset();
        Ok(())
    }

    /// Step every env with integer action indices, shape (N,).
    fn step_discrete(&mut self, py: Python<'_>, actions: &Bound<'_, PyAny>) -> PyResult<()> {
        let acts = discrete_actions(actions, "actions", self.n(), self.env.num_actions())?;
        self.call(py, "step_discrete", |e| e.step_discrete(&acts))?
            .map_err(|e| crowd_error(e, "actions"))
    }

    /// Step every env with finite continuous commands, shape (N, 2).
    fn step_continuous(&mut self, py: Python<'_>, actions: &Bound<'_, PyAny>) -> PyResult<()> {
        let acts = finite_floats(actions, "actions", &[self.n(), 2])?;
        self.call(py, "step_continuous", |e| e.step_continuous(&acts))?
            .map_err(|e| crowd_error(e, "actions"))
    }

    fn robot_obs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.rows(py, self.env.robot_obs(), &[self.n(), ROBOT_DIM])
    }

    fn human_obs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.rows(py, self.env.human_obs(), &self.human_shape())
    }

    fn final_robot_obs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.rows(py, self.env.final_robot_obs(), &[self.n(), ROBOT_DIM])
    }

    fn final_human_obs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.rows(py, self.env.final_human_obs(), &self.human_shape())
    }

    fn reward<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.rows(py, self.env.reward(), &[self.n()])
    }

    fn dmin<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.rows(py, self.env.dmin(), &[self.n()])
    }

    fn event<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<u8>>> {
        self.rows(py, self.env.event(), &[self.n()])
    }

    fn terminated<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<bool>>> {
        self.rows(py, self.env.terminated(), &[self.n()])
    }

    fn truncated<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<bool>>> {
        self.rows(py, self.env.truncated(), &[self.n()])
    }

    fn active<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<bool>>> {
        self.rows(py, self.env.active(), &[self.n()])
    }

    /// (N,) elapsed simulated time of each env's current episode.
    fn time<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.check()?;
        let dt = self.env.config().time_step;
        let t: Vec<f64> = self
            .env
            .episode_steps()
            .iter()
            .map(|&s| s as f64 * dt)
            .collect();
        owned_to_numpy(py, t, &[self.n()])
    }

    /// (N,) seed of each env's current episode.
    fn seeds<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<u64>>> {
        self.check()?;
        owned_to_numpy(py, self.env.seeds(), &[self.n()])
    }

    /// (robot_obs, human_obs, reward, terminated, truncated, event, dmin) in one call.
    #[allow(clippy::type_complexity)]
    fn step_outputs<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(
        Bound<'py, PyArrayDyn<f64>>,
        Bound<'py, PyArrayDyn<f64>>,
        Bound<'py, PyArrayDyn<f64>>,
        Bound<'py, PyArrayDyn<bool>>,
        Bound<'py, PyArrayDyn<bool>>,
        Bound<'py, PyArrayDyn<u8>>,
        Bound<'py, PyArrayDyn<f64>>,
    )> {
        self.check()?;
        let n = self.n();
        Ok((
            to_numpy(py, self.env.robot_obs(), &[n, ROBOT_DIM])?,
            to_numpy(py, self.env.human_obs(), &self.human_shape())?,
            to_numpy(py, self.env.reward(), &[n])?,
            to_numpy(py, self.env.terminated(), &[n])?,
            to_numpy(py, self.env.truncated(), &[n])?,
            to_numpy(py, self.env.event(), &[n])?,
            to_numpy(py, self.env.dmin(), &[n])?,
        ))
    }

    /// Records of the episodes finished since the last call (the newest
    /// record_capacity of them), as equal-length columns.
    fn take_finished<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.check()?;
        let records = self.env.take_finished();
        let k = records.len();
        let col_f = |f: &dyn Fn(&crowdsim::episode::EpisodeRecord) -> f64| -> Vec<f64> {
            records.iter().map(f).collect()
        };
        let col_i = |f: &dyn Fn(&crowdsim::episode::EpisodeRecord) -> i64| -> Vec<i64> {
            records.iter().map(f).collect()
        };
        let out = PyDict::new(py);
        out.set_item(
            "env_index",
            owned_to_numpy(py, col_i(&|r| r.env_index as i64), &[k])?,
        )?;
        out.set_item(
            "seed",
            owned_to_numpy(
                py,
                records.iter().map(|r| r.seed).collect::<Vec<u64>>(),
                &[k],
            )?,
        )?;
        out.set_item(
            "event",
            owned_to_numpy(
                py,
                records.iter().map(|r| r.event.as_u8()).collect::<Vec<u8>>(),
                &[k],
            )?,
        )?;
        out.set_item("time", owned_to_numpy(py, col_f(&|r| r.time), &[k])?)?;
        out.set_item(
            "path_length",
            owned_to_numpy(py, col_f(&|r| r.path_length), &[k])?,
        )?;
        out.set_item(
            "min_separation",
            owned_to_numpy(py, col_f(&|r| r.min_separation), &[k])?,
        )?;
        out.set_item(
            "discomfort_steps",
            owned_to_numpy(py, col_i(&|r| r.discomfort_steps as i64), &[k])?,
        )?;
        out.set_item(
            "steps",
            owned_to_numpy(py, col_i(&|r| r.steps as i64), &[k])?,
        )?;
        out.set_item(
            "discounted_return",
            owned_to_numpy(py, col_f(&|r| r.discounted_return), &[k])?,
        )?;
        Ok(out)
    }

    /// Keep at most ``capacity`` finished-episode records (the newest; None =
    /// all, for a caller that drains them with take_finished). The default is
    /// max(4096, num_envs), so an undrained batch keeps flat memory.
    #[pyo3(signature = (capacity))]
    fn set_record_capacity(&mut self, capacity: Option<i64>) -> PyResult<()> {
        self.check()?;
        let cap = match capacity {
            None => None,
            Some(c) => Some(usize::try_from(c).map_err(|_| {
                PyValueError::new_err(format!("capacity must be >= 0 or None, got {c}"))
            })?),
        };
        self.env.set_record_capacity(cap);
        Ok(())
    }

    /// The record bound (None = unbounded).
    #[getter]
    fn record_capacity(&self) -> Option<usize> {
        self.env.record_capacity()
    }

    /// Records dropped because the buffer was full, since construction.
    #[getter]
    fn records_dropped(&self) -> u64 {
        self.env.records_dropped()
    }

    /// One-step lookahead of every candidate in every env (state unchanged).
    /// Returns next_robot (N, A, 9), reward (N, A), done (N, A), humans (N, H, D).
    /// `predicted` (N, H, 2): the humans' next positions from the caller, row j
    /// of env k the human in row j of its current observation, instead of a
    /// built-in predictor (`predictor` must then be left out).
    #[pyo3(signature = (predictor = None, candidates = None, predicted = None))]
    fn lookahead<'py>(
        &self,
        py: Python<'py>,
        predictor: Option<&str>,
        candidates: Option<&Bound<'_, PyAny>>,
        predicted: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        self.check()?;
        let (n, [_, h, d]) = (self.n(), self.human_shape());
        let given = match predicted {
            Some(p) if !p.is_none() => {
                if let Some(name) = predictor {
                    return Err(PyValueError::new_err(format!(
                        "pass either predictor ({name:?}) or predicted, not both"
                    )));
                }
                Some(finite_floats(p, "predicted", &[n, h, 2])?)
            }
            _ => None,
        };
        let predictor = match predictor.unwrap_or("constant_velocity") {
            "constant_velocity" => Predictor::ConstantVelocity,
            "static" => Predictor::Static,
            "oracle" => Predictor::Oracle,
            other => {
                return Err(PyValueError::new_err(format!(
                    "predictor must be 'constant_velocity', 'static' or 'oracle', got {other:?}"
                )))
            }
        };
        let cands = match candidates {
            Some(c) if !c.is_none() => Some(finite_float_rows(c, "candidates", 2)?),
            _ => None,
        };
        let a = cands
            .as_ref()
            .map_or(self.env.num_actions(), |(_, rows)| *rows);
        let mut robot = vec![0.0; n * a * ROBOT_DIM];
        let mut reward = vec![0.0; n * a];
        let mut done = vec![false; n * a];
        let mut humans = vec![0.0; n * h * d];
        let env = &self.env;
        let cand_slice = cands.as_ref().map(|(v, _)| v.as_slice());
        guard::run(py, "lookahead", || match &given {
            None => env.lookahead(
                predictor,
                cand_slice,
                &mut robot,
                &mut reward,
                &mut done,
                &mut humans,
            ),
            Some(p) => env.lookahead_given(
                p,
                cand_slice,
                &mut robot,
                &mut reward,
                &mut done,
                &mut humans,
            ),
        })?
        .map_err(|e| crowd_error(e, "candidates"))?;
        let out = PyDict::new(py);
        out.set_item("next_robot", owned_to_numpy(py, robot, &[n, a, ROBOT_DIM])?)?;
        out.set_item("reward", owned_to_numpy(py, reward, &[n, a])?)?;
        out.set_item("done", owned_to_numpy(py, done, &[n, a])?)?;
        out.set_item("humans", owned_to_numpy(py, humans, &[n, h, d])?)?;
        Ok(out)
    }

    /// (N, 2) world-frame velocity of each env's robot acting as an ORCA agent.
    #[pyo3(signature = (safety_space = 0.15, source = "finite_difference"))]
    fn orca_actions<'py>(
        &self,
        py: Python<'py>,
        safety_space: f64,
        source: &str,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.check()?;
        let source = match source {
            "oracle" => VelocitySource::Oracle,
            "finite_difference" => VelocitySource::FiniteDifference,
            other => {
                return Err(PyValueError::new_err(format!(
                    "source must be 'oracle' or 'finite_difference', got {other:?}"
                )))
            }
        };
        let n = self.n();
        let mut out = vec![0.0; n * 2];
        let env = &self.env;
        guard::run(py, "orca_actions", || {
            env.orca_robot_actions(safety_space, source, &mut out)
        })?
        .map_err(|e| crowd_error(e, "safety_space"))?;
        owned_to_numpy(py, out, &[n, 2])
    }

    /// Tests only: give human `human` of env `index` another velocity, goal and
    /// preferred speed (what partial observability hides), keeping its position,
    /// orientation and radius, and rewrite that env's observation.
    #[pyo3(signature = (index, human, velocity, goal, v_pref))]
    fn oracle_set_human_hidden(
        &mut self,
        index: usize,
        human: usize,
        velocity: (f64, f64),
        goal: (f64, f64),
        v_pref: f64,
    ) -> PyResult<()> {
        self.check()?;
        let mut state = *self
            .env
            .oracle_human_states(index)
            .map_err(|e| crowd_error(e, "index"))?
            .get(human)
            .ok_or_else(|| PyIndexError::new_err(format!("human {human} out of range")))?;
        state.velocity = Vec2::new(velocity.0, velocity.1);
        state.goal = Vec2::new(goal.0, goal.1);
        state.v_pref = v_pref;
        self.env
            .oracle_set_human_state(index, human, state)
            .map_err(|e| crowd_error(e, "velocity"))
    }

    fn __repr__(&self) -> String {
        format!(
            "BatchEnv(num_envs={}, num_humans={}, human_dim={}, num_threads={})",
            self.n(),
            self.env.num_humans(),
            self.env.human_dim(),
            self.env.num_threads()
        )
    }
}

//! Errors. Nothing in the crate panics on user input: bad configs, actions
//! and buffer sizes come back as these values.

use thiserror::Error;

/// A bad configuration value; `field` names the config key (e.g. `time_step`,
/// `obstacles[2][1]`, or `num_envs` for a batch argument).
#[derive(Clone, Debug, PartialEq, Eq, Error)]
#[error("invalid config field `{field}`: {message}")]
pub struct ConfigError {
    pub field: String,
    pub message: String,
}

/// Everything the episode layer can refuse.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum CrowdError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("action {value} of env {index} is out of range (num_actions = {num_actions})")]
    ActionOutOfRange {
        index: usize,
        value: i64,
        num_actions: usize,
    },
    #[error("action of env {index} is not finite")]
    NonFiniteAction { index: usize },
    #[error("candidate action {index} is not finite")]
    NonFiniteCandidate { index: usize },
    #[error("{what}: expected length {expected}, got {got}")]
    WrongLength {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("env {index} has ended; reset it or enable autoreset")]
    EpisodeEnded { index: usize },
    #[error("env {index} has not been reset yet")]
    NotReset { index: usize },
    #[error("env index {index} out of range (num_envs = {num_envs})")]
    EnvOutOfRange { index: usize, num_envs: usize },
    #[error("human index {index} out of range (num_humans = {num_humans})")]
    HumanOutOfRange { index: usize, num_humans: usize },
    #[error("invalid argument `{what}`: {message}")]
    InvalidArgument { what: &'static str, message: String },
    #[error(
        "seed {seed}: could not place human {human} after {attempts} draws; \
         the scenario is too crowded (fewer humans, larger circle_radius/square_width, or fewer obstacles)"
    )]
    ScenarioGeneration {
        seed: u64,
        human: usize,
        attempts: usize,
    },
}

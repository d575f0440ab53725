//! crowdsim: a crowd-navigation simulator.
//!
//! * [`orca`]: a faithful port of the RVO2 library's ORCA (agents, obstacles,
//!   linear programs) and an RVO2-like simulator type.
//! * The episode layer: scenarios, robot kinematics, swept collisions,
//!   rewards, observations, batched parallel rollout and one-step lookahead.
//!
//! Pure Rust, no Python types: the PyO3 bindings live in `crates/crowdsim-py`.

pub mod orca;

pub mod batch;
pub mod collision;
pub mod config;
pub mod episode;
pub mod error;
pub mod lookahead;
pub mod observation;
pub mod orca_robot;
pub mod records;
pub mod reward;
pub mod robot;
pub mod scenario;

pub use batch::BatchEnv;
pub use config::EnvConfig;
pub use episode::EpisodeRecord;
pub use error::{ConfigError, CrowdError};
pub use lookahead::Predictor;
pub use orca_robot::VelocitySource;
pub use reward::Event;

pub use nalgebra::Vector2;
pub type Vec2 = Vector2<f64>;

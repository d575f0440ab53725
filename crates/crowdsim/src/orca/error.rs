//! Errors of the ORCA module (bad ids and bad parameters; nothing panics).

use thiserror::Error;

/// What went wrong in an ORCA call.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OrcaError {
    /// No agent with this id.
    #[error("unknown agent id {0}")]
    UnknownAgent(usize),
    /// No obstacle vertex with this id.
    #[error("unknown obstacle vertex id {0}")]
    UnknownObstacleVertex(usize),
    /// The agent has fewer ORCA lines / neighbours than the index asked for.
    #[error("agent {agent} has no {what} number {index}")]
    IndexOutOfRange {
        agent: usize,
        what: &'static str,
        index: usize,
    },
    /// A parameter is out of its domain (names the field).
    #[error("invalid {field}: {message}")]
    InvalidParameter {
        field: &'static str,
        message: String,
    },
    /// An obstacle polygon cannot be used (too few vertices, repeated vertex, NaN).
    #[error("invalid obstacle: {0}")]
    InvalidObstacle(String),
}

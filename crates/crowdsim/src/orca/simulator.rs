//! TODO
pub struct RvoSimulator;

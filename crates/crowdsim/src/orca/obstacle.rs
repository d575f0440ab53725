//! TODO
pub struct Obstacles;

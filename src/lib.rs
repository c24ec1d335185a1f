//! # ofuav
//!
//! The workspace's root package: it re-exports [`ofcore`] and holds the point-mass plant used
//! by the closed-loop tests in `tests/` and by the demo example, until the rigid-body simulator
//! (`crates/sim`) takes over.

pub use ofcore;

pub mod point_mass;

//! Benches for ofuav. `flow-bench` runs estimators on recorded frames; [`table`] holds its
//! statistics, [`pairs`] each frame pair's result and [`consistency`] the estimators against
//! each other on frames without truth, so that tests can check them.

pub mod consistency;
pub mod pairs;
pub mod table;

//! Benches for ofuav. `flow-bench` runs estimators on recorded frames; [`table`] holds its
//! statistics so that tests can check them.

pub mod table;

//! # ofloop: vision in the simulator's loop
//!
//! The layer above both `ofsim` and `ofvision`, which know nothing of each other: each camera
//! frame's section is rendered by the simulator, one of ofvision's estimators measures `A|b`
//! between consecutive frames, and ofcore's eq (28) and filter turn it into the flow the
//! controller flies on ([`in_loop`]); and frame sequences recorded along a scenario's flight,
//! with exact ground truth, in ofvision's recorded-frame format ([`record`]).

#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod in_loop;
pub mod record;
pub mod ulog;

pub use in_loop::{
    build_estimator, estimator_of, fly, fly_with, load, provenance, tuning_of, InLoop, LoopError,
};

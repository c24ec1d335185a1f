//! # ofsim: a rigid-body Yamaha RMAX simulator for ofcore
//!
//! The paper's Fig. 3 in f64: the rigid-body dynamics of eq (1) ([`vehicle`]), the sensors
//! ([`sensors`]), the world ([`world`]), and ofcore's `f32` controller — the code the firmware
//! runs — in one flat loop ([`sim`]). Scenarios are TOML files ([`scenario`],
//! `data/scenarios/`); a run writes a CSV log, a JSON summary and figures ([`output`],
//! [`plot`]); [`sweep`] flies grids of starts in parallel; [`report`] is the main job.
//!
//! Frames and units are ofcore's: NED, FRD body, SI.

pub mod campaign;
pub mod output;
pub mod params;
pub mod plot;
pub mod render;
pub mod report;
pub mod scenario;
pub mod sensors;
pub mod sim;
pub mod sweep;
pub mod vehicle;
pub mod world;

//! # ofsim: a rigid-body Yamaha RMAX simulator for ofcore
//!
//! The paper's Fig. 3 in f64: the rigid-body dynamics of eq (1) ([`vehicle`]), the sensors
//! ([`sensors`], [`camera`]), the world ([`world`]), injected faults ([`faults`]), and ofcore's
//! `f32` controller (the code the firmware runs) in one loop of stages ([`sim`]), measured by
//! [`metrics`] and ended by [`exits`]. Scenarios are TOML files ([`scenario`],
//! `data/scenarios/`); a run writes a CSV log and a JSON summary ([`log`]); [`sweep`] flies
//! grids of starts and [`campaign`] seeded Monte Carlo runs, in parallel. [`render`] draws the
//! camera's frames for vision in the loop. Every random draw comes from the scenario's seed
//! ([`rng`]).
//!
//! A library: no command line, no progress bars, no plots (the `ofcli` crate has them); long
//! runs take a progress callback. Frames and units are ofcore's: NED, FRD body, SI.
//!
//! Layers (each module uses only those above it in this list): [`rng`], [`vehicle`],
//! [`camera`], [`world`], [`sensors`], [`faults`], [`render`], [`scenario`], [`exits`],
//! [`frames`], [`metrics`], [`timing`], [`log`], [`sim`], [`sweep`], [`campaign`].

pub mod camera;
pub mod campaign;
pub mod exits;
pub mod faults;
pub mod frames;
pub mod log;
pub mod metrics;
pub mod provenance;
pub mod render;
pub mod rng;
pub mod scenario;
pub mod sensors;
pub mod sim;
pub mod sitl;
pub mod sweep;
pub mod timing;
pub mod vehicle;
pub mod world;

//! # ofrt: the companion-computer runtime
//!
//! The paper flew its law on the RMAX with an onboard computer beside the autopilot; this is
//! that computer's program for a PX4 or ArduPilot vehicle: camera frames in ([`frames`]), the
//! autopilot's attitude and IMU in over MAVLink ([`link`], [`imu_buffer`]), ofvision's pipeline
//! and ofcore's controller with its delay compensation in between ([`runtime`]), attitude and
//! thrust setpoints out as SET_ATTITUDE_TARGET ([`setpoint`]), under PX4-style offboard
//! safety ([`safety`]), every step and frame logged ([`log`]: CSV, and MCAP by [`mcap_log`]). One TOML file configures it
//! ([`config`]).
//!
//! It knows no simulator: `ofsitl` is the simulator acting as its autopilot.

pub mod clock;
pub mod config;
pub mod frames;
pub mod image_views;
pub mod imu_buffer;
pub mod link;
pub mod log;
pub mod mcap_log;
pub mod rows;
pub mod runtime;
pub mod safety;
pub mod setpoint;

pub use clock::Clock;
pub use config::RuntimeConfig;
pub use runtime::{RunReport, Runtime, Script};

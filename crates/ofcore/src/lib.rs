//! # ofcore: the optical-flow guidance core
//!
//! A `#![no_std]`, allocation-free, panic-free `f32` implementation of the control laws of
//! Treil, Mouyon, Hamel, Piquereau and Watanabe (ONERA), *Target Tracking and Obstacle Avoidance
//! for a VTOL UAV using Optical Flow*. Equation numbers in the docs are the paper's.
//!
//! It is what a flight computer links: it has no I/O, no clock, no allocator and no panicking
//! path (clippy's `unwrap_used`, `expect_used`, `panic` and `indexing_slicing` are denied in this
//! crate). It depends on `nalgebra` (without `std`) and `libm` only. A C ABI lives in the
//! `ofcore-capi` crate.
//!
//! Feature `serde` (off by default, still `no_std` and allocation-free): `Serialize` and
//! `Deserialize` for every parameter struct and the [`controller::Mode`], with the field names of
//! the Rust structs and the defaults of [`controller::ControllerParams::paper`]. The simulator's
//! scenario files are these structs.
//!
//! ## Conventions (one place, kept everywhere)
//!
//! * Inertial frame **NED** (x north, y east, z down); gravity is `+g e_z`; altitude is `-z`; the
//!   ground is the plane `z = 0`.
//! * Body frame **FRD** at the centre of mass. `R` (a [`Mat3`] or [`Attitude`]) maps body to NED:
//!   `v_ned = R v_body`. `omega_body` is the body rate in the body frame. Euler angles are ZYX
//!   (yaw `psi`, pitch `theta`, roll `phi`).
//! * The camera sits at the centre of mass with its axes on the body axes; its optical axis is
//!   `e_z^b` (it looks down when level). The spherical image has unit radius. The pinhole image of
//!   eq (24)-(28) has focal length `f_px` in pixels, image **x along body x** and image **y along
//!   body y**, origin at the principal point.
//! * The rotor force points up, along `-e_z^b`: `F = -T R e_3`, `T >= 0`.
//! * SI units (m, s, rad, kg, N). Names carry frame and unit where they are not obvious.
//!
//! ## Map
//!
//! | module | law | paper |
//! |---|---|---|
//! | [`spherical_flow`] | spherical projection, distance to a plane, `q`, `Q`, `w = R Q^-1 (q_dot + Omega x q)` | (3)-(7) |
//! | [`affine_flow`] | translational flow from the affine displacement of the image section | (24)-(28) |
//! | [`low_pass`] | the discrete low-pass filter that follows eq (28) | Sec. V |
//! | [`target_tracking`] | the tracking force | (9) |
//! | [`gain_design`] | `k_P`, `k_I'` from pole placement; `k_I = k_I' / <p, eta>` | (20)-(21) |
//! | [`obstacle_avoidance`] | `gamma` integrators, the repulsion, the gain bound, Assumptions 2 and 4 | (10)-(19) |
//! | [`marker_height`] | the height above the ground from a ground marker's apparent size and the attitude (ours) | — |
//! | [`height_flow`] | the vertical flow from the measured height's rate, `w_z = d(ln h)/dt`, which flies a held flow near the ground (ours) | (5) |
//! | [`target_flow`] | the flow from the target's bearing and the height's rate, `w_xy = q_dot + w_z q`, which flies in place of a ground flow refused while the target is seen (ours) | (5) |
//! | [`obstacle_flow`] | an obstacle's `p_o` and `w_o` from the affine displacement of its image region (eq (28) in a camera turned to it; ours) | (10)-(12), (28) |
//! | [`constant_flow`] | the constant-flow mode with its vertical hold | (29) |
//! | [`delay_prediction`] | a late flow sample and target bearing predicted to the present over the controller's own steps (ours) | (5), (9) |
//! | [`inverse_distance_observer`] | `1/d` from the flow and the commanded acceleration (ours) | (5) |
//! | [`flow_bias_observer`] | the flow bias across the line of sight, from the target bearing's kinematics (ours) | — |
//! | [`command_mapping`] | force `u` to thrust and attitude setpoint, with limits | (22) |
//! | [`attitude_loop`] | the attitude PD torque law and its gain design | (23) |
//! | [`controller`] | the one controller a firmware loop calls every step | Fig. 3 |
//!
//! ## Quick start
//!
//! ```
//! use ofcore::controller::{Controller, ControllerParams, Measurements, Mode};
//! use ofcore::{Attitude, Vec3};
//!
//! let params = ControllerParams::paper();
//! let mut ctrl: Controller = Controller::new(params).expect("paper parameters are valid");
//!
//! // Level, 20 m above ground, the target ahead and below; flow measured as -v/d.
//! let mut meas = Measurements::none();
//! meas.attitude = Some(Attitude::level());
//! meas.omega_body_rad_s = Some(Vec3::zeros());
//! meas.flow = ofcore::controller::FlowSample::Ned { w_ned_1_s: Vec3::zeros(), quality: 255 };
//! meas.target_bearing_body = Some(Vec3::new(-1.0, -1.0, 1.0));
//! let out = ctrl.update(&meas, Mode::Tracking, 0.01);
//! assert!(out.thrust_n > 0.0 && out.thrust_n.is_finite());
//! ```
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
// `!(x > 0.0)` is how this crate refuses NaN along with the out-of-range values: deliberate.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
#![cfg_attr(
    test,
    allow(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::indexing_slicing,
        clippy::panic
    )
)]

pub mod affine_flow;
pub mod attitude;
pub mod attitude_loop;
pub mod command_mapping;
pub mod constant_flow;
pub mod controller;
pub mod delay_prediction;
pub mod flow_bias_observer;
pub mod gain_design;
pub mod height_flow;
pub mod inverse_distance_observer;
pub mod low_pass;
pub mod marker_height;
pub mod obstacle_avoidance;
pub mod obstacle_flow;
pub mod spherical_flow;
pub mod target_flow;
pub mod target_tracking;

#[cfg(feature = "serde")]
mod serde_array;
#[cfg(feature = "serde")]
mod serde_float;

pub use attitude::Attitude;

/// A 3-vector of `f32` (frame given by the name of the binding that holds it).
pub type Vec3 = nalgebra::Vector3<f32>;
/// A 2-vector of `f32`.
pub type Vec2 = nalgebra::Vector2<f32>;
/// A 3x3 matrix of `f32`.
pub type Mat3 = nalgebra::Matrix3<f32>;
/// A 2x2 matrix of `f32`.
pub type Mat2 = nalgebra::Matrix2<f32>;

/// Standard gravity, m/s^2 (ISO 80000-3 / CGPM 1901 conventional value).
pub const STANDARD_GRAVITY_M_S2: f32 = 9.806_65;

/// `e_z`, the NED down axis.
#[inline]
pub(crate) fn e_z() -> Vec3 {
    Vec3::new(0.0, 0.0, 1.0)
}

/// True when every component of `v` is finite.
#[inline]
pub(crate) fn all_finite<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f32, R, C>) -> bool {
    m.iter().all(|x| x.is_finite())
}

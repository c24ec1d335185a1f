//! What the run's log keeps of a controller step and of a frame: the rows of `steps.csv` and
//! `frames.csv`, and the messages of `run.mcap` (written by the log module).

use crate::setpoint::Setpoint;
use ofcore::controller::Output;

/// One controller step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepRow {
    /// Our clock, s.
    pub t_s: f64,
    /// The safety state.
    pub state: &'static str,
    /// ofcore's thrust, N, and attitude setpoint, rad.
    pub thrust_n: f32,
    /// `(phi, theta, psi)`, rad.
    pub attitude_sp_rad: [f32; 3],
    /// The flow the law used, NED, 1/s.
    pub w_ned_1_s: [f32; 3],
    /// ofcore's fallback code and refused measurements.
    pub fallback: u8,
    /// Measurements refused this step.
    pub rejected: u8,
    /// `kappa^`, 1/m.
    pub kappa_1_m: f32,
    /// The flow was held near the ground and its vertical part taken from the pad height's
    /// rate (ofcore's `Status::flow_z_from_height`).
    pub flow_z_from_height: bool,
    /// The ground flow, refused or lost over the target, was replaced by the target's
    /// (ofcore's `Status::flow_from_target`).
    pub flow_from_target: bool,
    /// What was sent: quaternion and normalised thrust.
    pub sent: Option<Setpoint>,
    /// When this step took a frame's measurement: its age, ms (from the frame's exposure to
    /// this step, whose setpoint goes out at once: the exposure-to-setpoint latency).
    pub measurement_age_ms: Option<f64>,
}

impl StepRow {
    /// The row of a step.
    pub fn of(
        t_s: f64,
        state: &'static str,
        o: &Output,
        sent: Option<Setpoint>,
        measurement_age_ms: Option<f64>,
    ) -> Self {
        let v = |x: &ofcore::Vec3| [x.x, x.y, x.z];
        Self {
            t_s,
            state,
            thrust_n: o.thrust_n,
            attitude_sp_rad: v(&o.attitude_sp_rad),
            w_ned_1_s: v(&o.w_ned_1_s),
            fallback: o.status.fallback as u8,
            rejected: o.status.rejected,
            kappa_1_m: o.status.kappa_1_m,
            flow_z_from_height: o.status.flow_z_from_height,
            flow_from_target: o.status.flow_from_target,
            sent,
            measurement_age_ms,
        }
    }
}

/// One frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRow {
    /// Our clock, s.
    pub t_s: f64,
    /// Exposure, µs on the autopilot's clock.
    pub exposure_us: u64,
    /// From arrival to the measurement, ms.
    pub arrival_to_measured_ms: f64,
    /// Of it, drawing the views the pipeline asked for, ms.
    pub views_ms: f64,
    /// The flow estimate, ms.
    pub estimate_ms: f64,
    /// Finding the target (and obstacles), ms.
    pub detect_ms: f64,
    /// The flow estimate's quality, when accepted.
    pub flow_quality: Option<u8>,
    /// Why it was refused.
    pub flow_failure: Option<String>,
    /// The target's pixel.
    pub target_px: Option<(f64, f64)>,
    /// Its confidence.
    pub target_confidence: Option<f64>,
    /// Why the target was not found.
    pub target_miss: Option<String>,
    /// The height from the pad's apparent size and the frame's attitude, m (what the
    /// controller's near-ground hold reads).
    pub pad_height_m: Option<f32>,
    /// Obstacles found in the frame (when sensed).
    pub obstacles: u32,
    /// Of them, measured into the controller's slots.
    pub obstacles_measured: u32,
}

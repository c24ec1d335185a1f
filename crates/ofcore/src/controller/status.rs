//! What the controller reports each step: the output and the status of every signal.

use crate::command_mapping::Saturation;
use crate::Vec3;

/// The state of one signal in one step. Its discriminant is its code at the C ABI.
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SignalStatus {
    /// A valid measurement arrived this step.
    Fresh = 0,
    /// None arrived; the last valid one stands in.
    Held = 1,
    /// None within the hold time.
    #[default]
    Lost = 2,
}

/// Which fallback law replaced the mode's law. Its discriminant is its code at the C ABI.
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Fallback {
    /// The mode's own law ran.
    #[default]
    None = 0,
    /// No attitude: level hover.
    NoAttitude = 1,
    /// No flow: level hover.
    NoFlow = 2,
    /// No target: brake to hover on the flow.
    NoTarget = 3,
}

/// What the controller saw and did in one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Status {
    /// Attitude.
    pub attitude: SignalStatus,
    /// Body rates.
    pub rates: SignalStatus,
    /// Flow.
    pub flow: SignalStatus,
    /// Target bearing.
    pub target: SignalStatus,
    /// The fallback in force.
    pub fallback: Fallback,
    /// Measurements refused this step as invalid (present but bad).
    pub rejected: u8,
    /// The flow sample was refused by the innovation gate (an outlier).
    pub flow_gated: bool,
    /// The flow sensor is stuck (repeats its samples bit for bit).
    pub flow_stuck: bool,
    /// The flow is held near the ground, older than the measured height, and its vertical
    /// component is the height's rate ([`crate::height_flow`], `no_flow.hold_below_m`).
    pub flow_z_from_height: bool,
    /// The ground flow, refused or lost while the target is seen, is replaced by the target's
    /// ([`crate::target_flow`], `no_flow.from_target_below_m`).
    pub flow_from_target: bool,
    /// Obstacle slots held this step.
    pub obstacles_held: u8,
    /// Obstacle slots lost this step.
    pub obstacles_lost: u8,
    /// Some enabled obstacle has `gamma < 0`.
    pub inside_influence_sphere: bool,
    /// A late sample was refused for its age (not in `[0, delay.max_age_s]`, beyond the
    /// remembered steps, or older than the last one taken).
    pub late_refused: bool,
    /// `kappa^ = 1/d^`, the inverse distance to the ground the delay stage predicts with, 1/m.
    pub kappa_1_m: f32,
    /// `dt_s` was not a positive finite number.
    pub bad_dt: bool,
    /// A non-finite output was replaced by level hover (a bug if ever set).
    pub internal_fault: bool,
    /// `k_I` in use, 1/s (0 before it is latched).
    pub k_i_1_s: f32,
    /// The flow-bias estimate subtracted from the flow, NED, 1/s.
    pub flow_bias_ned_1_s: Vec3,
}

impl Status {
    /// Count one measurement refused as invalid when `present` (saturating).
    #[inline]
    pub(crate) fn reject(&mut self, present: bool) {
        if present {
            self.rejected = self.rejected.saturating_add(1);
        }
    }
}

/// The controller's output for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    /// `T`, N.
    pub thrust_n: f32,
    /// `(phi_c, theta_c, psi_c)`, rad.
    pub attitude_sp_rad: Vec3,
    /// `Gamma`, body frame, N m.
    pub torque_body_nm: Vec3,
    /// `u` as the law asked it, NED, N.
    pub force_ned_n: Vec3,
    /// `u` after the limits of eq (22), NED, N.
    pub force_limited_ned_n: Vec3,
    /// Which limits of eq (22) acted.
    pub saturation: Saturation,
    /// The flow the law used (filtered, less the bias estimate), NED, 1/s; zero when none.
    pub w_ned_1_s: Vec3,
    /// What happened.
    pub status: Status,
}

impl Output {
    /// True when every number of the output is finite.
    pub fn is_finite(&self) -> bool {
        let v = |x: &Vec3| crate::all_finite(x);
        self.thrust_n.is_finite()
            && v(&self.attitude_sp_rad)
            && v(&self.torque_body_nm)
            && v(&self.force_ned_n)
            && v(&self.force_limited_ned_n)
            && v(&self.w_ned_1_s)
    }
}

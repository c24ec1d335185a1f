//! [`OfOutput`]: the controller's output at the C boundary.

use crate::codes::{
    OF_SATURATION_NOT_UPWARD, OF_SATURATION_THRUST_MAX, OF_SATURATION_THRUST_MIN,
    OF_SATURATION_TILT,
};
use crate::OfVec3;
use ofcore::command_mapping::Saturation;
use ofcore::controller::Output;

/// The controller's output.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OfOutput {
    /// Thrust `T`, N.
    pub thrust_n: f32,
    /// Attitude setpoint (roll, pitch, yaw), rad.
    pub attitude_sp_rad: OfVec3,
    /// Torque, body frame, N m.
    pub torque_body_nm: OfVec3,
    /// Force the law asked for, NED, N.
    pub force_ned_n: OfVec3,
    /// Force after the limits, NED, N.
    pub force_limited_ned_n: OfVec3,
    /// Flow the law used (filtered, less the bias estimate), NED, 1/s.
    pub w_ned_1_s: OfVec3,
    /// Attitude signal state (`OF_SIGNAL_*`).
    pub attitude_status: u8,
    /// Rates signal state (`OF_SIGNAL_*`).
    pub rates_status: u8,
    /// Flow signal state (`OF_SIGNAL_*`).
    pub flow_status: u8,
    /// Target signal state (`OF_SIGNAL_*`).
    pub target_status: u8,
    /// The fallback in force (`OF_FALLBACK_*`).
    pub fallback: u8,
    /// Measurements refused as invalid this step.
    pub rejected: u8,
    /// Non-zero when inside some influence sphere.
    pub inside_influence_sphere: u8,
    /// Which limits of eq (22) acted (`OF_SATURATION_*` bits).
    pub saturation: u8,
    /// Non-zero when `dt_s` was invalid.
    pub bad_dt: u8,
    /// Non-zero when the flow sample was gated as an outlier.
    pub flow_gated: u8,
    /// Non-zero when the flow sensor is stuck.
    pub flow_stuck: u8,
    /// Non-zero when a non-finite output was replaced by level hover (a bug if ever set).
    pub internal_fault: u8,
    /// `k_I` in use, 1/s.
    pub k_i_1_s: f32,
    /// Flow-bias estimate subtracted from the flow, NED, 1/s.
    pub flow_bias_ned_1_s: OfVec3,
    /// Non-zero when a late sample was refused for its age.
    pub late_refused: u8,
    /// The delay compensation's estimate of `1/d`, 1/m.
    pub kappa_1_m: f32,
    /// Non-zero when the flow is held near the ground and its vertical component is the
    /// measured height's rate.
    pub flow_z_from_height: u8,
    /// Non-zero when the ground flow, refused or lost while the target is seen, is replaced
    /// by the target's (`no_flow.from_target_below_m`).
    pub flow_from_target: u8,
}

fn saturation_bits(s: &Saturation) -> u8 {
    [
        (s.not_upward, OF_SATURATION_NOT_UPWARD),
        (s.tilt, OF_SATURATION_TILT),
        (s.thrust_max, OF_SATURATION_THRUST_MAX),
        (s.thrust_min, OF_SATURATION_THRUST_MIN),
    ]
    .iter()
    .filter(|(on, _)| *on)
    .fold(0, |bits, (_, bit)| bits | bit)
}

impl From<&Output> for OfOutput {
    fn from(o: &Output) -> Self {
        let s = &o.status;
        Self {
            thrust_n: o.thrust_n,
            attitude_sp_rad: o.attitude_sp_rad.into(),
            torque_body_nm: o.torque_body_nm.into(),
            force_ned_n: o.force_ned_n.into(),
            force_limited_ned_n: o.force_limited_ned_n.into(),
            w_ned_1_s: o.w_ned_1_s.into(),
            attitude_status: s.attitude as u8,
            rates_status: s.rates as u8,
            flow_status: s.flow as u8,
            target_status: s.target as u8,
            fallback: s.fallback as u8,
            rejected: s.rejected,
            inside_influence_sphere: u8::from(s.inside_influence_sphere),
            saturation: saturation_bits(&o.saturation),
            bad_dt: u8::from(s.bad_dt),
            flow_gated: u8::from(s.flow_gated),
            flow_stuck: u8::from(s.flow_stuck),
            internal_fault: u8::from(s.internal_fault),
            k_i_1_s: s.k_i_1_s,
            flow_bias_ned_1_s: s.flow_bias_ned_1_s.into(),
            late_refused: u8::from(s.late_refused),
            kappa_1_m: s.kappa_1_m,
            flow_z_from_height: u8::from(s.flow_z_from_height),
            flow_from_target: u8::from(s.flow_from_target),
        }
    }
}

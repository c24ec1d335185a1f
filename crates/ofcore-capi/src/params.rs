//! [`OfParams`]: the controller's parameters at the C boundary. The numeric leaves are
//! ofcore's own `#[repr(C)]` structs; the rest mirror ofcore's fields with fixed-width codes
//! for its enums and flags, converted both ways field by field (a struct literal each way, so
//! that a field added to ofcore does not compile until it is mapped here).

use crate::codes::{OF_INTEGRAL_GAIN_FIXED, OF_INTEGRAL_GAIN_FROM_LINE_OF_SIGHT, OF_MAX_OBSTACLES};
use crate::OfVec3;
use ofcore::affine_flow::{AffineFlowParams, DivergenceForm};
use ofcore::attitude_loop::AttitudeGains;
use ofcore::command_mapping::{CommandLimits, Inversion};
use ofcore::constant_flow::ConstantFlowParams;
use ofcore::controller::{
    ControllerParams, DelayCompensation, HoldTimes, IntegralGain, NoFlowFallback, TargetSearch,
    Validity,
};
use ofcore::flow_bias_observer::FlowBiasObserverParams;
use ofcore::obstacle_avoidance::ObstacleParams;

/// How `k_I` is set (ofcore's `IntegralGain`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OfIntegralGain {
    /// `OF_INTEGRAL_GAIN_FIXED` or `OF_INTEGRAL_GAIN_FROM_LINE_OF_SIGHT`.
    pub kind: u8,
    /// `k_I`, 1/s (kind fixed).
    pub k_i_1_s: f32,
    /// `k_I'`, 1/s: `k_I = k_I' / <p, eta>` latched at the first sighting (kind line of sight).
    pub k_i_prime_1_s: f32,
    /// Floor of `<p, eta>`, in (0, 1] (kind line of sight).
    pub min_cos_line_of_sight: f32,
}

/// One obstacle slot's parameters.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OfObstacleParams {
    /// Non-zero when the slot is used.
    pub enabled: u8,
    /// `alpha` in (0, 1): the influence sphere has radius `alpha d_o(0)`.
    pub alpha: f32,
    /// `k_o`, m/s^2.
    pub k_o_m_s2: f32,
}

/// The limits of eq (22) (ofcore's `CommandLimits`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OfCommandLimits {
    /// Largest thrust, N.
    pub max_thrust_n: f32,
    /// Smallest thrust, N.
    pub min_thrust_n: f32,
    /// Largest tilt, rad.
    pub max_tilt_rad: f32,
    /// `OF_INVERSION_EXACT` or `OF_INVERSION_PAPER` (the printed small-angle law).
    pub inversion: u8,
}

/// The gains of eq (23) (ofcore's `AttitudeGains`), per axis roll, pitch, yaw.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OfAttitudeGains {
    /// `k1`, N m/rad.
    pub k1_nm_rad: OfVec3,
    /// `k2`, s.
    pub k2_s: OfVec3,
    /// Clip of the angle error per axis, rad (positive; infinity: the bare eq (23)).
    pub max_angle_error_rad: f32,
}

/// Eq (28)'s settings (ofcore's `AffineFlowParams`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OfAffineFlowParams {
    /// Focal length, px.
    pub f_px: f32,
    /// `OF_DIVERGENCE_A11` (the paper's) or `OF_DIVERGENCE_MEAN_DIAGONAL`.
    pub divergence: u8,
    /// Non-zero: use the attitude's ground normal in eq (28).
    pub tilt_compensation: u8,
    /// Smallest accepted `cos(tilt)`, in (0, 1].
    pub min_cos_tilt: f32,
}

/// Controller parameters (ofcore's `ControllerParams`; its docs give every unit and source).
/// Start from [`crate::of_params_paper`] and change what you need.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OfParams {
    /// Vehicle mass, kg.
    pub mass_kg: f32,
    /// Gravity, m/s^2.
    pub gravity_m_s2: f32,
    /// `k_P`, m/s.
    pub k_p_m_s: f32,
    /// `k_I`.
    pub k_i: OfIntegralGain,
    /// Obstacle slots.
    pub obstacles: [OfObstacleParams; OF_MAX_OBSTACLES],
    /// The constant-flow mode, eq (29).
    pub constant_flow: ConstantFlowParams,
    /// Limits of eq (22).
    pub command: OfCommandLimits,
    /// Yaw setpoint, rad.
    pub yaw_sp_rad: f32,
    /// Gains of eq (23).
    pub attitude_gains: OfAttitudeGains,
    /// Eq (28).
    pub affine: OfAffineFlowParams,
    /// Flow filter cut-off, Hz (0: off).
    pub flow_cutoff_hz: f32,
    /// Hold times of missing signals.
    pub hold: HoldTimes,
    /// Validity bounds of the measurements.
    pub validity: Validity,
    /// The flow-loss fallback.
    pub no_flow: NoFlowFallback,
    /// The target-loss fallback's search climb.
    pub target_search: TargetSearch,
    /// The flow-bias observer.
    pub flow_bias: FlowBiasObserverParams,
    /// Delay compensation of late samples (their ages in `OfMeasurements`).
    pub delay: DelayCompensation,
}

/// A C code that names no value of the enum it stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BadCode;

impl From<&ControllerParams<OF_MAX_OBSTACLES>> for OfParams {
    fn from(p: &ControllerParams<OF_MAX_OBSTACLES>) -> Self {
        let paper_los = (
            IntegralGain::PAPER_K_I_PRIME_1_S,
            IntegralGain::OUR_MIN_COS_LINE_OF_SIGHT,
        );
        let k_i = match p.k_i {
            IntegralGain::Fixed { k_i_1_s } => OfIntegralGain {
                kind: OF_INTEGRAL_GAIN_FIXED,
                k_i_1_s,
                k_i_prime_1_s: paper_los.0,
                min_cos_line_of_sight: paper_los.1,
            },
            IntegralGain::FromLineOfSight {
                k_i_prime_1_s,
                min_cos_line_of_sight,
            } => OfIntegralGain {
                kind: OF_INTEGRAL_GAIN_FROM_LINE_OF_SIGHT,
                k_i_1_s: 0.0,
                k_i_prime_1_s,
                min_cos_line_of_sight,
            },
        };
        let g = &p.attitude_gains;
        Self {
            mass_kg: p.mass_kg,
            gravity_m_s2: p.gravity_m_s2,
            k_p_m_s: p.k_p_m_s,
            k_i,
            obstacles: p.obstacles.map(|o| OfObstacleParams {
                enabled: u8::from(o.enabled),
                alpha: o.alpha,
                k_o_m_s2: o.k_o_m_s2,
            }),
            constant_flow: p.constant_flow,
            command: OfCommandLimits {
                max_thrust_n: p.command.max_thrust_n,
                min_thrust_n: p.command.min_thrust_n,
                max_tilt_rad: p.command.max_tilt_rad,
                inversion: p.command.inversion as u8,
            },
            yaw_sp_rad: p.yaw_sp_rad,
            attitude_gains: OfAttitudeGains {
                k1_nm_rad: g.k1_nm_rad.into(),
                k2_s: g.k2_s.into(),
                max_angle_error_rad: g.max_angle_error_rad,
            },
            affine: OfAffineFlowParams {
                f_px: p.affine.f_px,
                divergence: p.affine.divergence as u8,
                tilt_compensation: u8::from(p.affine.tilt_compensation),
                min_cos_tilt: p.affine.min_cos_tilt,
            },
            flow_cutoff_hz: p.flow_cutoff_hz,
            hold: p.hold,
            validity: p.validity,
            no_flow: p.no_flow,
            target_search: p.target_search,
            flow_bias: p.flow_bias,
            delay: p.delay,
        }
    }
}

impl TryFrom<&OfParams> for ControllerParams<OF_MAX_OBSTACLES> {
    type Error = BadCode;

    fn try_from(c: &OfParams) -> Result<Self, BadCode> {
        let k_i = match c.k_i.kind {
            OF_INTEGRAL_GAIN_FIXED => IntegralGain::Fixed {
                k_i_1_s: c.k_i.k_i_1_s,
            },
            OF_INTEGRAL_GAIN_FROM_LINE_OF_SIGHT => IntegralGain::FromLineOfSight {
                k_i_prime_1_s: c.k_i.k_i_prime_1_s,
                min_cos_line_of_sight: c.k_i.min_cos_line_of_sight,
            },
            _ => return Err(BadCode),
        };
        let g = &c.attitude_gains;
        Ok(Self {
            mass_kg: c.mass_kg,
            gravity_m_s2: c.gravity_m_s2,
            k_p_m_s: c.k_p_m_s,
            k_i,
            obstacles: c.obstacles.map(|o| ObstacleParams {
                enabled: o.enabled != 0,
                alpha: o.alpha,
                k_o_m_s2: o.k_o_m_s2,
            }),
            constant_flow: c.constant_flow,
            command: CommandLimits {
                max_thrust_n: c.command.max_thrust_n,
                min_thrust_n: c.command.min_thrust_n,
                max_tilt_rad: c.command.max_tilt_rad,
                inversion: Inversion::from_code(c.command.inversion).ok_or(BadCode)?,
            },
            yaw_sp_rad: c.yaw_sp_rad,
            attitude_gains: AttitudeGains {
                k1_nm_rad: g.k1_nm_rad.into(),
                k2_s: g.k2_s.into(),
                max_angle_error_rad: g.max_angle_error_rad,
            },
            affine: AffineFlowParams {
                f_px: c.affine.f_px,
                divergence: DivergenceForm::from_code(c.affine.divergence).ok_or(BadCode)?,
                tilt_compensation: c.affine.tilt_compensation != 0,
                min_cos_tilt: c.affine.min_cos_tilt,
            },
            flow_cutoff_hz: c.flow_cutoff_hz,
            hold: c.hold,
            validity: c.validity,
            no_flow: c.no_flow,
            target_search: c.target_search,
            flow_bias: c.flow_bias,
            delay: c.delay,
        })
    }
}

//! The one controller a firmware loop calls every step (the paper's Fig. 3 minus the vehicle).
//!
//! ```text
//! measurements ──► validation / hold ──► flow (eq 28 + low-pass, or given) ─ bias ──┐
//!                                        target bearing R p ─► bias observer ───────┼─► law of the mode ─► u
//!                                        obstacle gamma_i (eq 13/18) ────────┘   (9) (13) (18) (29)
//! u ──► command mapping (22) ──► thrust T, (phi_c, theta_c, psi_c) ──► attitude loop (23) ──► torque
//! ```
//!
//! The laws fly on the flow less the estimate of [`crate::flow_bias_observer`] (ours, not the
//! paper's): the part of a constant flow bias across the line of sight, observed from the target
//! bearing's kinematics. `flow_bias: FlowBiasObserverParams::DISABLED` flies the paper's law on
//! the measured flow.
//!
//! An affine flow sample is derotated by eq (28) with the IMU of its own frames when it carries
//! one ([`FrameImu`], also ours), else with this step's attitude and rates (the paper's reading,
//! exact only when the sample is used the moment its frames are taken).
//!
//! A PX4-style pure struct: [`Controller::new`] with validated [`ControllerParams`],
//! [`Controller::update`] once per step with the [`Measurements`] of that step, the [`Mode`] and
//! the time since the previous call; [`Controller::reset`] before a new flight. No I/O, no clock,
//! no allocation, no panic.
//!
//! # What the controller does with missing or invalid measurements
//!
//! Every measurement may be absent (`None`, [`FlowSample::Missing`]) or invalid: a NaN or
//! infinite component, a zero bearing, a flow above `validity.max_flow_1_s`, a rate above
//! `validity.max_rate_rad_s`, a flow quality below `validity.min_flow_quality`, an affine sample
//! that eq (28) refuses, a flow sample farther than `validity.max_flow_innovation_1_s` from the
//! filtered flow (an outlier: [`Status::flow_gated`]; after `validity.gate_reopen_after` refusals in
//! a row the filter restarts on the new sample), a flow sample repeated bit for bit
//! `validity.max_identical_flow_samples` times (a stuck sensor: [`Status::flow_stuck`]). Invalid
//! is treated as absent and counted in [`Status`]. Then:
//!
//! | signal | within its hold time | after the hold time (or never seen) |
//! |---|---|---|
//! | attitude | last valid attitude | **level hover**: level setpoint at hover thrust, torque from rate damping only ([`Fallback::NoAttitude`]) |
//! | body rates | last valid rates | rates taken as zero in eq (23); affine flow samples without their [`FrameImu`] refused (they cannot be derotated) |
//! | flow | last filtered flow | **climb, then level hover**: `u = -m (g + a) e_z` for `no_flow.climb_s`, then `-m g e_z`: a descent it can no longer measure is arrested, then the vehicle coasts; [`Fallback::NoFlow`] |
//! | target | last NED direction `R p` | **brake to hover**: the flow term alone, `u = -m g e_z + m k_P w`, drives `v` to zero ([`Fallback::NoTarget`]) |
//! | obstacle `i` | `gamma_i` frozen, last NED direction repels | no repulsion from it |
//! | height (constant flow) | — | flow damping holds the vertical speed at zero |
//!
//! A `dt_s` that is not a positive number up to `validity.max_dt_s` integrates nothing, ages
//! nothing, and is flagged ([`Status::bad_dt`]). The outputs are finite whatever the inputs (property-tested); a
//! last check replaces any non-finite output by the level-hover command and flags
//! [`Status::internal_fault`] (never seen in tests).

use crate::affine_flow::{flow_from_affine, AffineDisplacement, AffineFlowParams};
use crate::attitude_loop::{attitude_torque_body, AttitudeGains};
use crate::command_mapping::{map_command, CommandError, CommandLimits, Saturation};
use crate::constant_flow::{ConstantFlow, ConstantFlowParams};
use crate::flow_bias_observer::{FlowBiasObserver, FlowBiasObserverParams};
use crate::gain_design::integral_gain_from_line_of_sight;
use crate::low_pass::LowPass3;
use crate::obstacle_avoidance::{
    ObstacleAvoidance, ObstacleError, ObstacleMeasurement, ObstacleParams, SlotStatus,
    DEFAULT_OBSTACLE_CAPACITY,
};
use crate::target_tracking::tracking_force_ned;
use crate::{all_finite, e_z, Attitude, Vec3};
use core::fmt;

/// How the tracking law's `k_I` is set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IntegralGain {
    /// A fixed `k_I`, 1/s.
    Fixed {
        /// `k_I`, 1/s.
        k_i_1_s: f32,
    },
    /// `k_I = k_I' / <p, eta>` latched at the first valid target bearing after a reset (Sec. IV);
    /// `<p, eta>` is floored at `min_cos_line_of_sight`.
    FromLineOfSight {
        /// `k_I'`, 1/s. Paper: 0.25.
        k_i_prime_1_s: f32,
        /// Floor of `<p, eta>`, dimensionless. Ours: 0.1 (target 84 deg from the vertical).
        min_cos_line_of_sight: f32,
    },
}

/// How long a signal's last valid value stands in for a missing one, s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldTimes {
    /// Attitude, s. Ours: 0.1 (ten 100 Hz IMU samples).
    pub attitude_s: f32,
    /// Body rates, s. Ours: 0.1.
    pub rates_s: f32,
    /// Flow, s. Ours: 0.25 (six frames at 25 Hz).
    pub flow_s: f32,
    /// Target bearing, s. Ours: 1.0.
    pub target_s: f32,
    /// Each obstacle, s. Ours: 0.5.
    pub obstacle_s: f32,
}

/// Bounds that make a measurement invalid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Validity {
    /// Largest accepted translational flow `|w|`, 1/s. Ours: 10 (PX4 rejects ~8 rad/s, GUIDE
    /// section 4; `w` near the skid height reaches a few 1/s).
    pub max_flow_1_s: f32,
    /// Largest accepted body rate per axis, rad/s. Ours: 35 (2000 deg/s, full scale of common
    /// MEMS gyros).
    pub max_rate_rad_s: f32,
    /// Smallest accepted flow quality, 0-255 (PX4 convention). Ours: 1 (only quality 0 refused).
    pub min_flow_quality: u8,
    /// Largest accepted height measurement, m. Ours: 1000 (above the RMAX's working ceiling).
    pub max_height_m: f32,
    /// Largest accepted time step, s: a longer one is a firmware fault and is treated as a bad
    /// `dt` (nothing integrates). Ours: 1.0.
    pub max_dt_s: f32,
    /// Innovation gate: a flow sample farther than this from the filtered flow is refused as an
    /// outlier, 1/s; infinite turns the gate off. Ours: 0.5 (about 5 sigma of Table I's EVA
    /// noise carried to our camera; the true flow moves far less between frames).
    pub max_flow_innovation_1_s: f32,
    /// After this many consecutive gated samples the gate re-opens (the filter restarts on the
    /// new sample), so that a real jump cannot lock the flow out. Ours: 4.
    pub gate_reopen_after: u8,
    /// A flow sensor that repeats the same sample bit for bit this many times is stuck: its
    /// samples are refused until they change. 0 turns the check off. Ours: 8 (a third of a
    /// second at 25 Hz; noisy measurements never repeat).
    pub max_identical_flow_samples: u8,
}

/// What the controller does when the flow is lost (after its hold time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoFlowFallback {
    /// Extra upward acceleration commanded right after the loss, m/s^2: arrests a descent the
    /// vehicle can no longer measure. Ours: 1.0.
    pub climb_m_s2: f32,
    /// How long the climb lasts, s; hover thrust after. Ours: 2.0 (arrests up to 2 m/s of descent).
    pub climb_s: f32,
}

/// All parameters of the controller. Every number carries its unit and source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerParams<const N: usize = DEFAULT_OBSTACLE_CAPACITY> {
    /// `m`, kg. Paper's vehicle: Yamaha RMAX, 94 kg at maximum take-off weight (GUIDE section 4).
    pub mass_kg: f32,
    /// `g`, m/s^2. Standard gravity.
    pub gravity_m_s2: f32,
    /// `k_P`, m/s. Paper: 2.5 (eq (21)).
    pub k_p_m_s: f32,
    /// `k_I`. Paper: from `k_I' = 0.25` and the initial line of sight.
    pub k_i: IntegralGain,
    /// The obstacle slots. Paper: one obstacle, `k_o = 21`, `alpha = 0.5 / d_o(0)`.
    pub obstacles: [ObstacleParams; N],
    /// The constant-flow mode (eq (29)).
    pub constant_flow: ConstantFlowParams,
    /// Thrust and tilt limits of eq (22).
    pub command: CommandLimits,
    /// `psi_c`, rad. Paper: 0.
    pub yaw_sp_rad: f32,
    /// Gains of eq (23). Ours: [`AttitudeGains::rmax`] (the printed ones cannot fly).
    pub attitude_gains: AttitudeGains,
    /// Eq (28).
    pub affine: AffineFlowParams,
    /// Cut-off of the flow low-pass filter, Hz; 0 disables it. Ours: 2 Hz (lands every seed of
    /// the simulator's noisy-flow scenario with our attitude gains; 5 Hz passes too much noise).
    pub flow_cutoff_hz: f32,
    /// Hold times of missing signals.
    pub hold: HoldTimes,
    /// Validity bounds of the measurements.
    pub validity: Validity,
    /// The flow-loss fallback.
    pub no_flow: NoFlowFallback,
    /// The flow-bias observer ([`crate::flow_bias_observer`]; not in the paper). Ours:
    /// [`FlowBiasObserverParams::OURS`]; [`FlowBiasObserverParams::DISABLED`] flies the paper's
    /// law on the measured flow.
    pub flow_bias: FlowBiasObserverParams,
}

impl<const N: usize> ControllerParams<N> {
    /// The paper's tracking configuration (Sec. IV) with our attitude gains and limits; no
    /// obstacle enabled.
    pub fn paper() -> Self {
        Self {
            mass_kg: 94.0,
            gravity_m_s2: crate::STANDARD_GRAVITY_M_S2,
            k_p_m_s: 2.5,
            k_i: IntegralGain::FromLineOfSight {
                k_i_prime_1_s: 0.25,
                min_cos_line_of_sight: 0.1,
            },
            obstacles: [ObstacleParams::DISABLED; N],
            constant_flow: ConstantFlowParams::PAPER,
            command: CommandLimits::default(),
            yaw_sp_rad: 0.0,
            attitude_gains: AttitudeGains::rmax(),
            affine: AffineFlowParams::default(),
            flow_cutoff_hz: 2.0,
            hold: HoldTimes {
                attitude_s: 0.1,
                rates_s: 0.1,
                flow_s: 0.25,
                target_s: 1.0,
                obstacle_s: 0.5,
            },
            validity: Validity {
                max_flow_1_s: 10.0,
                max_rate_rad_s: 35.0,
                min_flow_quality: 1,
                max_height_m: 1000.0,
                max_dt_s: 1.0,
                max_flow_innovation_1_s: 0.5,
                gate_reopen_after: 4,
                max_identical_flow_samples: 8,
            },
            no_flow: NoFlowFallback {
                climb_m_s2: 1.0,
                climb_s: 2.0,
            },
            flow_bias: FlowBiasObserverParams::OURS,
        }
    }

    /// Check every parameter.
    pub fn validate(&self) -> Result<(), ParamError> {
        let pos = |x: f32| x > 0.0 && x.is_finite();
        let nonneg = |x: f32| x >= 0.0 && x.is_finite();
        if !pos(self.mass_kg) {
            return Err(ParamError::Mass);
        }
        if !pos(self.gravity_m_s2) {
            return Err(ParamError::Gravity);
        }
        if !pos(self.k_p_m_s) {
            return Err(ParamError::TrackingGain);
        }
        let k_i_ok = match self.k_i {
            IntegralGain::Fixed { k_i_1_s } => nonneg(k_i_1_s),
            IntegralGain::FromLineOfSight {
                k_i_prime_1_s,
                min_cos_line_of_sight,
            } => pos(k_i_prime_1_s) && min_cos_line_of_sight > 0.0 && min_cos_line_of_sight <= 1.0,
        };
        if !k_i_ok {
            return Err(ParamError::IntegralGain);
        }
        for (index, o) in self.obstacles.iter().enumerate() {
            o.validate()
                .map_err(|error| ParamError::Obstacle { index, error })?;
        }
        if !self.constant_flow.is_valid() {
            return Err(ParamError::ConstantFlow);
        }
        self.command.validate().map_err(ParamError::Command)?;
        if !self.yaw_sp_rad.is_finite() {
            return Err(ParamError::YawSetpoint);
        }
        if !(nonneg(self.no_flow.climb_m_s2) && nonneg(self.no_flow.climb_s)) {
            return Err(ParamError::NoFlowFallback);
        }
        if !self.attitude_gains.is_valid() {
            return Err(ParamError::AttitudeGains);
        }
        let a = &self.affine;
        if !(pos(a.f_px) && a.min_cos_tilt > 0.0 && a.min_cos_tilt <= 1.0) {
            return Err(ParamError::AffineFlow);
        }
        if !(self.flow_cutoff_hz >= 0.0 && self.flow_cutoff_hz.is_finite()) {
            return Err(ParamError::FlowCutoff);
        }
        let h = &self.hold;
        if ![h.attitude_s, h.rates_s, h.flow_s, h.target_s, h.obstacle_s]
            .iter()
            .all(|x| nonneg(*x))
        {
            return Err(ParamError::HoldTimes);
        }
        let v = &self.validity;
        if !(pos(v.max_flow_1_s)
            && pos(v.max_rate_rad_s)
            && pos(v.max_height_m)
            && pos(v.max_dt_s)
            && v.max_flow_innovation_1_s > 0.0)
        {
            return Err(ParamError::Validity);
        }
        if !self.flow_bias.is_valid() {
            return Err(ParamError::FlowBias);
        }
        Ok(())
    }
}

/// Which parameter is wrong.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamError {
    /// `mass_kg` is not a positive finite number.
    Mass,
    /// `gravity_m_s2` is not a positive finite number.
    Gravity,
    /// `k_p_m_s` is not a positive finite number.
    TrackingGain,
    /// `k_i` is negative, not finite, or its line-of-sight floor is outside `(0, 1]`.
    IntegralGain,
    /// Obstacle slot `index` is wrong.
    Obstacle {
        /// The slot.
        index: usize,
        /// What is wrong with it.
        error: ObstacleError,
    },
    /// A constant-flow parameter is not finite or a gain is negative.
    ConstantFlow,
    /// The command limits are inconsistent.
    Command(CommandError),
    /// `yaw_sp_rad` is not finite.
    YawSetpoint,
    /// An attitude gain is not a positive finite number.
    AttitudeGains,
    /// The focal length or the tilt bound of eq (28) is wrong.
    AffineFlow,
    /// The filter cut-off is negative or not finite.
    FlowCutoff,
    /// A hold time is negative or not finite.
    HoldTimes,
    /// A validity bound is not a positive finite number.
    Validity,
    /// The no-flow fallback's climb is negative or not finite.
    NoFlowFallback,
    /// A flow-bias observer parameter is out of range or not finite.
    FlowBias,
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Mass => f.write_str("mass_kg must be a positive finite number"),
            Self::Gravity => f.write_str("gravity_m_s2 must be a positive finite number"),
            Self::TrackingGain => f.write_str("k_p_m_s must be a positive finite number"),
            Self::IntegralGain => {
                f.write_str("k_i must be non-negative and finite (line-of-sight floor in (0, 1])")
            }
            Self::Obstacle { index, error } => write!(f, "obstacle slot {index}: {error}"),
            Self::ConstantFlow => {
                f.write_str("constant-flow parameters must be finite, gains non-negative")
            }
            Self::Command(e) => write!(f, "command limits: {e}"),
            Self::YawSetpoint => f.write_str("yaw_sp_rad must be finite"),
            Self::AttitudeGains => f.write_str("attitude gains must be positive and finite"),
            Self::AffineFlow => {
                f.write_str("affine flow: f_px must be positive, min_cos_tilt in (0, 1]")
            }
            Self::FlowCutoff => f.write_str("flow_cutoff_hz must be non-negative and finite"),
            Self::HoldTimes => f.write_str("hold times must be non-negative and finite"),
            Self::Validity => f.write_str("validity bounds must be positive and finite"),
            Self::NoFlowFallback => {
                f.write_str("no_flow climb and duration must be non-negative and finite")
            }
            Self::FlowBias => f.write_str(
                "flow_bias: omega_rad_s non-negative, the others positive, finite, min_cos_line_of_sight <= 1",
            ),
        }
    }
}

impl core::error::Error for ParamError {}

/// One flow measurement.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum FlowSample {
    /// No new flow this step.
    #[default]
    Missing,
    /// The translational flow `w = -v/d` already computed (eq (5), or a flow sensor), NED, 1/s,
    /// with its quality (0-255).
    Ned {
        /// `w`, NED, 1/s.
        w_ned_1_s: Vec3,
        /// Quality, 0 (invalid) to 255.
        quality: u8,
    },
    /// The affine displacement of the image section between two frames `frame_dt_s` apart, to
    /// be turned into `w*` by eq (28): with the IMU of the frame interval when given, else with
    /// this step's attitude and rates.
    Affine {
        /// `A|b`.
        displacement: AffineDisplacement,
        /// Frame interval, s.
        frame_dt_s: f32,
        /// Quality, 0 (invalid) to 255.
        quality: u8,
        /// The IMU over the frame interval. Give it when the sample reaches the controller
        /// later than the frames were taken (see [`FrameImu`]).
        frame_imu: Option<FrameImu>,
    },
}

/// The IMU over the interval of an affine flow sample, for eq (28)'s derotation.
///
/// Eq (28) removes the rotation `Omega` the camera turned through between the two frames. The
/// paper evaluates it with the current rates; that is exact only when the sample is used the
/// moment its second frame is taken. A sample that arrives `tau` late (image processing,
/// transport) derotated with the rates of `tau` later removes the wrong rotation, and the
/// error grows with the attitude loop's activity. In `ofsim`'s latency campaigns this, not the
/// delay of the translational flow itself, cost most of the landings (`ofsim campaign
/// data/scenarios/noisy_tracking.toml --profiles latency --levels 0.03,0.05,0.08 --runs 1000`:
/// 82.7 %, 29.7 %, 3.1 % land with this step's IMU; 99.9 %, 94.0 %, 59.3 % with the frame's).
/// Flow sensors report the gyro integrated over their own interval for this reason (PX4's
/// `OPTICAL_FLOW_RAD`). Not in the paper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameImu {
    /// The body rates averaged over the frame interval (the gyro integrated from the first frame
    /// to the second, over `frame_dt_s`), rad/s.
    pub omega_body_rad_s: Vec3,
    /// The attitude, body to NED, at the second frame.
    pub attitude: Attitude,
}

/// Everything measured in one step. Each entry may be missing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurements<const N: usize = DEFAULT_OBSTACLE_CAPACITY> {
    /// `R`, body to NED (IMU).
    pub attitude: Option<Attitude>,
    /// `Omega`, body frame, rad/s (IMU).
    pub omega_body_rad_s: Option<Vec3>,
    /// The flow.
    pub flow: FlowSample,
    /// `p`, the target's bearing in the body frame (need not be unit).
    pub target_bearing_body: Option<Vec3>,
    /// Obstacle `i`'s bearing and flow, slot by slot.
    pub obstacles: [Option<ObstacleMeasurement>; N],
    /// Height above ground, m (for the constant-flow vertical hold only).
    pub height_m: Option<f32>,
}

impl<const N: usize> Measurements<N> {
    /// Nothing measured.
    pub fn none() -> Self {
        Self {
            attitude: None,
            omega_body_rad_s: None,
            flow: FlowSample::Missing,
            target_bearing_body: None,
            obstacles: [None; N],
            height_m: None,
        }
    }
}

/// The control mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Eq (9).
    #[default]
    Tracking,
    /// Eq (13)/(18).
    TrackingWithAvoidance,
    /// Eq (29) with the vertical hold.
    ConstantFlow,
    /// Flow braking, `u = -m g e_z + m k_P w`: holds the velocity at zero.
    Hover,
}

/// The state of one signal in one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SignalStatus {
    /// A valid measurement arrived this step.
    Fresh,
    /// None arrived; the last valid one stands in.
    Held,
    /// None within the hold time.
    #[default]
    Lost,
}

/// Which fallback law replaced the mode's law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Fallback {
    /// The mode's own law ran.
    #[default]
    None,
    /// No attitude: level hover.
    NoAttitude,
    /// No flow: level hover.
    NoFlow,
    /// No target: brake to hover on the flow.
    NoTarget,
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
    /// Obstacle slots held this step.
    pub obstacles_held: u8,
    /// Obstacle slots lost this step.
    pub obstacles_lost: u8,
    /// Some enabled obstacle has `gamma < 0`.
    pub inside_influence_sphere: bool,
    /// `dt_s` was not a positive finite number.
    pub bad_dt: bool,
    /// A non-finite output was replaced by level hover (a bug if ever set).
    pub internal_fault: bool,
    /// `k_I` in use, 1/s (0 before it is latched).
    pub k_i_1_s: f32,
    /// The flow-bias estimate subtracted from the flow, NED, 1/s.
    pub flow_bias_ned_1_s: Vec3,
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

#[derive(Debug, Clone, Copy, PartialEq)]
struct Held<T: Copy> {
    value: Option<T>,
    age_s: f32,
}

impl<T: Copy> Held<T> {
    const fn empty() -> Self {
        Self {
            value: None,
            age_s: 0.0,
        }
    }

    /// Advance by `dt` and take the new measurement if any; returns the value in force.
    fn step(&mut self, fresh: Option<T>, dt_s: f32, hold_s: f32) -> (Option<T>, SignalStatus) {
        if let Some(v) = fresh {
            self.value = Some(v);
            self.age_s = 0.0;
            return (Some(v), SignalStatus::Fresh);
        }
        self.age_s += dt_s;
        match self.value {
            Some(v) if self.age_s <= hold_s => (Some(v), SignalStatus::Held),
            _ => (None, SignalStatus::Lost),
        }
    }
}

/// The controller. `N` obstacle slots (default [`DEFAULT_OBSTACLE_CAPACITY`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Controller<const N: usize = DEFAULT_OBSTACLE_CAPACITY> {
    params: ControllerParams<N>,
    obstacles: ObstacleAvoidance<N>,
    constant_flow: ConstantFlow,
    flow_filter: LowPass3,
    flow_age_s: f32,
    flow: Held<Vec3>,
    attitude: Held<Attitude>,
    rates: Held<Vec3>,
    target_dir_ned: Held<Vec3>,
    k_i_1_s: Option<f32>,
    gated_in_a_row: u8,
    last_raw_flow: Option<[u32; 3]>,
    identical_flow: u8,
    flow_bias: FlowBiasObserver,
}

impl<const N: usize> Controller<N> {
    /// A controller with validated parameters.
    pub fn new(params: ControllerParams<N>) -> Result<Self, ParamError> {
        params.validate()?;
        let obstacles = ObstacleAvoidance::new(
            &params.obstacles,
            params.hold.obstacle_s,
            params.validity.max_flow_1_s,
        )
        .map_err(|error| ParamError::Obstacle { index: 0, error })?;
        let k_i_1_s = match params.k_i {
            IntegralGain::Fixed { k_i_1_s } => Some(k_i_1_s),
            IntegralGain::FromLineOfSight { .. } => None,
        };
        Ok(Self {
            params,
            obstacles,
            constant_flow: ConstantFlow::new(
                params.constant_flow,
                params.mass_kg,
                params.gravity_m_s2,
                params.k_p_m_s,
            ),
            flow_filter: LowPass3::new(params.flow_cutoff_hz),
            flow_age_s: 0.0,
            flow: Held::empty(),
            attitude: Held::empty(),
            rates: Held::empty(),
            target_dir_ned: Held::empty(),
            k_i_1_s,
            gated_in_a_row: 0,
            last_raw_flow: None,
            identical_flow: 0,
            flow_bias: FlowBiasObserver::new(params.flow_bias),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &ControllerParams<N> {
        &self.params
    }

    /// The obstacle integrators (for logging `gamma_i`).
    pub fn obstacles(&self) -> &ObstacleAvoidance<N> {
        &self.obstacles
    }

    /// `int w_y dt` of the constant-flow mode.
    pub fn constant_flow_integral(&self) -> f32 {
        self.constant_flow.integral_w_y()
    }

    /// Back to the state after [`new`](Self::new): integrators at their initial values, filters
    /// and held values cleared, `k_I` unlatched.
    pub fn reset(&mut self) {
        let params = self.params;
        self.obstacles.reset();
        self.constant_flow.reset();
        self.flow_filter.reset();
        self.flow_age_s = 0.0;
        self.flow = Held::empty();
        self.attitude = Held::empty();
        self.rates = Held::empty();
        self.target_dir_ned = Held::empty();
        self.gated_in_a_row = 0;
        self.last_raw_flow = None;
        self.identical_flow = 0;
        self.flow_bias.reset();
        self.k_i_1_s = match params.k_i {
            IntegralGain::Fixed { k_i_1_s } => Some(k_i_1_s),
            IntegralGain::FromLineOfSight { .. } => None,
        };
    }

    /// One control step. `dt_s` is the time since the previous call, s.
    pub fn update(&mut self, meas: &Measurements<N>, mode: Mode, dt_s: f32) -> Output {
        let p = &self.params;
        let mut status = Status::default();
        let dt_ok = dt_s > 0.0 && dt_s <= p.validity.max_dt_s;
        status.bad_dt = !dt_ok;
        let dt = if dt_ok { dt_s } else { 0.0 };
        let mut rejected = 0u8;
        let mut reject = |present: bool| {
            if present {
                rejected = rejected.saturating_add(1);
            }
        };

        // Attitude and rates.
        let (attitude, s) = self.attitude.step(meas.attitude, dt, p.hold.attitude_s);
        status.attitude = s;
        let r_body_to_ned = attitude.map(|a| a.r_body_to_ned());
        let rates_valid = meas
            .omega_body_rad_s
            .filter(|w| all_finite(w) && w.amax() <= p.validity.max_rate_rad_s);
        reject(meas.omega_body_rad_s.is_some() && rates_valid.is_none());
        let (rates, s) = self.rates.step(rates_valid, dt, p.hold.rates_s);
        status.rates = s;
        let omega = rates.unwrap_or_else(Vec3::zeros);

        // Flow: eq (28) where needed, validity, filter, hold.
        self.flow_age_s += dt;
        let w_raw = match (meas.flow, attitude) {
            (FlowSample::Missing, _) => None,
            (FlowSample::Ned { w_ned_1_s, quality }, _) => {
                let ok = quality >= p.validity.min_flow_quality;
                reject(!ok);
                ok.then_some(w_ned_1_s)
            }
            (
                FlowSample::Affine {
                    displacement,
                    frame_dt_s,
                    quality,
                    frame_imu: Some(f),
                },
                _,
            ) if quality >= p.validity.min_flow_quality => {
                let r = (all_finite(&f.omega_body_rad_s)
                    && f.omega_body_rad_s.amax() <= p.validity.max_rate_rad_s)
                    .then(|| {
                        flow_from_affine(
                            &displacement,
                            frame_dt_s,
                            &f.omega_body_rad_s,
                            &f.attitude,
                            &p.affine,
                        )
                        .ok()
                    })
                    .flatten();
                reject(r.is_none());
                r
            }
            (
                FlowSample::Affine {
                    displacement,
                    frame_dt_s,
                    quality,
                    frame_imu: None,
                },
                Some(att),
            ) if quality >= p.validity.min_flow_quality && rates.is_some() => {
                let r = flow_from_affine(&displacement, frame_dt_s, &omega, &att, &p.affine).ok();
                reject(r.is_none());
                r
            }
            (FlowSample::Affine { .. }, _) => {
                reject(true);
                None
            }
        };
        let w_valid = match w_raw {
            Some(w) if all_finite(&w) && w.norm() <= p.validity.max_flow_1_s => Some(w),
            Some(_) => {
                reject(true);
                None
            }
            None => None,
        };
        // A stuck sensor repeats its samples bit for bit.
        let w_valid = match w_valid {
            Some(w) if p.validity.max_identical_flow_samples > 0 => {
                let bits = [w.x.to_bits(), w.y.to_bits(), w.z.to_bits()];
                if self.last_raw_flow == Some(bits) {
                    self.identical_flow = self.identical_flow.saturating_add(1);
                } else {
                    self.identical_flow = 0;
                }
                self.last_raw_flow = Some(bits);
                if self.identical_flow >= p.validity.max_identical_flow_samples {
                    status.flow_stuck = true;
                    reject(true);
                    None
                } else {
                    Some(w)
                }
            }
            other => other,
        };
        // The innovation gate: an outlier is refused, unless the gate has refused too many in a
        // row, when the filter restarts on the new sample.
        let w_valid = match (w_valid, self.flow_filter.value()) {
            (Some(w), Some(filtered))
                if (w - filtered).norm() > p.validity.max_flow_innovation_1_s =>
            {
                self.gated_in_a_row = self.gated_in_a_row.saturating_add(1);
                if self.gated_in_a_row > p.validity.gate_reopen_after {
                    self.gated_in_a_row = 0;
                    self.flow_filter.reset();
                    Some(w)
                } else {
                    status.flow_gated = true;
                    reject(true);
                    None
                }
            }
            (w, _) => {
                if w.is_some() {
                    self.gated_in_a_row = 0;
                }
                w
            }
        };
        let w_filtered = w_valid.and_then(|w| {
            let age = self.flow_age_s;
            self.flow_age_s = 0.0;
            self.flow_filter.update(&w, age)
        });
        let (w, s) = self.flow.step(w_filtered, dt, p.hold.flow_s);
        status.flow = s;

        // Target: its NED direction R p.
        let target_fresh = match (meas.target_bearing_body, r_body_to_ned) {
            (Some(b), Some(r)) => {
                let n = b.norm();
                let ok = all_finite(&b) && n > 1e-6 && n.is_finite();
                reject(!ok);
                ok.then(|| r * (b / n))
            }
            (Some(_), None) => {
                reject(true);
                None
            }
            _ => None,
        };
        if let (
            Some(dir),
            None,
            IntegralGain::FromLineOfSight {
                k_i_prime_1_s,
                min_cos_line_of_sight,
            },
        ) = (target_fresh, self.k_i_1_s, p.k_i)
        {
            let cos = dir.dot(&e_z()).clamp(min_cos_line_of_sight, 1.0);
            self.k_i_1_s = integral_gain_from_line_of_sight(k_i_prime_1_s, cos).ok();
        }
        let (target_dir, s) = self.target_dir_ned.step(target_fresh, dt, p.hold.target_s);
        status.target = s;
        // The flow-bias observer: the laws fly on the flow less the estimated bias.
        let bias = self.flow_bias.update(w.as_ref(), target_fresh.as_ref(), dt);
        status.flow_bias_ned_1_s = bias;
        let w = w.map(|w| w - bias);
        let k_i = self.k_i_1_s.unwrap_or(0.0);
        status.k_i_1_s = k_i;

        // Obstacles: integrate gamma_i whenever the attitude is known.
        let repulsion = match r_body_to_ned {
            Some(r) => self.obstacles.update(&meas.obstacles, &r, p.mass_kg, dt),
            None => self
                .obstacles
                .update(&[None; N], &crate::Mat3::identity(), p.mass_kg, dt),
        };
        for i in 0..N {
            match self.obstacles.status(i) {
                SlotStatus::Held => status.obstacles_held = status.obstacles_held.saturating_add(1),
                SlotStatus::Lost => status.obstacles_lost = status.obstacles_lost.saturating_add(1),
                _ => {}
            }
        }
        status.inside_influence_sphere = self.obstacles.any_inside();
        let bad_obstacles = meas.obstacles.iter().enumerate().filter(|(i, m)| {
            m.is_some() && attitude.is_some() && self.obstacles.status(*i) != SlotStatus::Measured
        });
        for _ in bad_obstacles {
            reject(true);
        }
        let height = meas
            .height_m
            .filter(|h| *h > 0.0 && *h <= p.validity.max_height_m);
        reject(meas.height_m.is_some() && height.is_none());
        status.rejected = rejected;

        // The law of the mode, or its fallback.
        let hover = -e_z() * (p.mass_kg * p.gravity_m_s2);
        let lost_for_s = self.flow.age_s - p.hold.flow_s;
        let no_flow = if lost_for_s <= p.no_flow.climb_s {
            -e_z() * (p.mass_kg * (p.gravity_m_s2 + p.no_flow.climb_m_s2))
        } else {
            hover
        };
        let (u, fallback) = match (attitude, w) {
            (None, _) => (hover, Fallback::NoAttitude),
            (Some(_), None) => (no_flow, Fallback::NoFlow),
            (Some(_), Some(w)) => match (mode, target_dir) {
                (Mode::Hover, _) => (hover + w * (p.mass_kg * p.k_p_m_s), Fallback::None),
                (Mode::ConstantFlow, _) => {
                    (self.constant_flow.update(&w, height, dt), Fallback::None)
                }
                (Mode::Tracking | Mode::TrackingWithAvoidance, None) => {
                    (hover + w * (p.mass_kg * p.k_p_m_s), Fallback::NoTarget)
                }
                (Mode::Tracking, Some(dir)) => (
                    tracking_force_ned(p.mass_kg, p.gravity_m_s2, p.k_p_m_s, k_i, &w, &dir),
                    Fallback::None,
                ),
                (Mode::TrackingWithAvoidance, Some(dir)) => (
                    tracking_force_ned(p.mass_kg, p.gravity_m_s2, p.k_p_m_s, k_i, &w, &dir)
                        + repulsion,
                    Fallback::None,
                ),
            },
        };
        status.fallback = fallback;

        let out = self.finish(u, attitude, omega, w.unwrap_or_else(Vec3::zeros), status);
        if out_is_finite(&out) {
            out
        } else {
            let mut status = status;
            status.internal_fault = true;
            status.fallback = Fallback::NoAttitude;
            self.finish(hover, None, Vec3::zeros(), Vec3::zeros(), status)
        }
    }

    fn finish(
        &self,
        u: Vec3,
        attitude: Option<Attitude>,
        omega: Vec3,
        w: Vec3,
        status: Status,
    ) -> Output {
        let p = &self.params;
        let cmd = map_command(&u, p.yaw_sp_rad, &p.command);
        let (thrust_n, sp, limited, saturation) = match cmd {
            Ok(c) => (
                c.thrust_n,
                Vec3::new(c.roll_rad, c.pitch_rad, c.yaw_rad),
                c.force_ned_n,
                c.saturation,
            ),
            // Unreachable with validated limits and a finite u; a level, zero-thrust command.
            Err(_) => (0.0, Vec3::zeros(), Vec3::zeros(), Saturation::default()),
        };
        let g = &p.attitude_gains;
        let torque = match attitude {
            Some(att) => {
                let (r, pi, y) = att.euler_rad();
                attitude_torque_body(g, &sp, &Vec3::new(r, pi, y), &omega)
            }
            // No attitude: damp the rates only.
            None => -g.k1_nm_rad.component_mul(&g.k2_s.component_mul(&omega)),
        };
        Output {
            thrust_n,
            attitude_sp_rad: sp,
            torque_body_nm: torque,
            force_ned_n: u,
            force_limited_ned_n: limited,
            saturation,
            w_ned_1_s: w,
            status,
        }
    }
}

fn out_is_finite(o: &Output) -> bool {
    o.thrust_n.is_finite()
        && all_finite(&o.attitude_sp_rad)
        && all_finite(&o.torque_body_nm)
        && all_finite(&o.force_ned_n)
        && all_finite(&o.force_limited_ned_n)
        && all_finite(&o.w_ned_1_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ctrl() -> Controller<2> {
        Controller::new(ControllerParams::paper()).unwrap()
    }

    fn good() -> Measurements<2> {
        let mut m = Measurements::none();
        m.attitude = Some(Attitude::level());
        m.omega_body_rad_s = Some(Vec3::zeros());
        m.flow = FlowSample::Ned {
            w_ned_1_s: Vec3::zeros(),
            quality: 255,
        };
        m.target_bearing_body = Some(Vec3::new(-1.0, -1.0, 1.0));
        m
    }

    #[test]
    fn latches_k_i_from_the_first_line_of_sight() {
        // GIVEN the paper's start: target at 1/sqrt(3) from the vertical
        let mut c = ctrl();
        let out = c.update(&good(), Mode::Tracking, 0.01);
        assert!((out.status.k_i_1_s - 0.25 * libm::sqrtf(3.0)).abs() < 1e-5);
        // THEN the force is -m g e_z + m k_P k_I R p
        let dir = Vec3::new(-1.0, -1.0, 1.0).normalize();
        let expected = Vec3::new(0.0, 0.0, -94.0 * crate::STANDARD_GRAVITY_M_S2)
            + dir * (94.0 * 2.5 * out.status.k_i_1_s);
        assert!((out.force_ned_n - expected).norm() < 1e-2);
        assert_eq!(out.status.fallback, Fallback::None);
        // k_I stays latched when the line of sight changes
        let mut m = good();
        m.target_bearing_body = Some(Vec3::z());
        let out2 = c.update(&m, Mode::Tracking, 0.01);
        assert_eq!(out2.status.k_i_1_s, out.status.k_i_1_s);
        c.reset();
        let out3 = c.update(&m, Mode::Tracking, 0.01);
        assert!((out3.status.k_i_1_s - 0.25).abs() < 1e-6);
    }

    #[test]
    fn missing_flow_is_held_then_climbs_then_hovers_level() {
        let g = crate::STANDARD_GRAVITY_M_S2;
        let mut c = ctrl();
        c.update(&good(), Mode::Tracking, 0.01);
        let mut m = good();
        m.flow = FlowSample::Missing;
        let out = c.update(&m, Mode::Tracking, 0.1);
        assert_eq!(out.status.flow, SignalStatus::Held);
        assert_eq!(out.status.fallback, Fallback::None);
        // Lost: level, climbing at 1 m/s^2 for 2 s ...
        let out = c.update(&m, Mode::Tracking, 0.2);
        assert_eq!(out.status.flow, SignalStatus::Lost);
        assert_eq!(out.status.fallback, Fallback::NoFlow);
        assert_eq!(out.attitude_sp_rad, Vec3::zeros());
        assert!((out.thrust_n - 94.0 * (g + 1.0)).abs() < 1e-2);
        // ... then hover thrust
        for _ in 0..25 {
            c.update(&m, Mode::Tracking, 0.1);
        }
        let out = c.update(&m, Mode::Tracking, 0.1);
        assert!((out.thrust_n - 94.0 * g).abs() < 1e-2);
    }

    #[test]
    fn an_absurd_time_step_integrates_nothing() {
        // Found by the fuzzer: a finite dt of 9e37 s drove gamma to -1.8e35 and the repulsion
        // to infinity. Now it is a bad dt.
        let mut p = ControllerParams::<2>::paper();
        p.obstacles[0] = ObstacleParams {
            enabled: true,
            alpha: 0.1,
            k_o_m_s2: 21.0,
        };
        let mut c = Controller::new(p).unwrap();
        let mut m = good();
        m.obstacles[0] = Some(ObstacleMeasurement {
            bearing_body: Vec3::x(),
            w_ned_1_s: Vec3::new(-1.0, 0.0, 0.0),
        });
        c.update(&m, Mode::TrackingWithAvoidance, 0.01);
        let g = c.obstacles().gamma(0).unwrap();
        let out = c.update(&m, Mode::TrackingWithAvoidance, 9.47e37);
        assert!(out.status.bad_dt && !out.status.internal_fault);
        assert_eq!(c.obstacles().gamma(0), Some(g));
    }

    #[test]
    fn outliers_are_gated_and_the_gate_reopens() {
        let mut c = ctrl();
        let flow = |w: Vec3| FlowSample::Ned {
            w_ned_1_s: w,
            quality: 255,
        };
        let mut m = good();
        m.flow = flow(Vec3::new(0.1, 0.0, 0.0));
        c.update(&m, Mode::Tracking, 0.04);
        // One wild sample: refused, the filtered flow unchanged
        m.flow = flow(Vec3::new(3.0, 0.0, 0.0));
        let out = c.update(&m, Mode::Tracking, 0.04);
        assert!(out.status.flow_gated);
        let filtered = |o: &Output| o.w_ned_1_s + o.status.flow_bias_ned_1_s;
        assert!((filtered(&out).x - 0.1).abs() < 1e-6);
        // A real jump that persists: accepted after gate_reopen_after refusals
        let mut accepted = false;
        for _ in 0..6 {
            let out = c.update(&m, Mode::Tracking, 0.04);
            accepted |= !out.status.flow_gated && (filtered(&out).x - 3.0).abs() < 1e-6;
        }
        assert!(accepted, "the gate never re-opened");
    }

    #[test]
    fn a_stuck_flow_sensor_is_refused() {
        let mut c = ctrl();
        let mut m = good();
        m.flow = FlowSample::Ned {
            w_ned_1_s: Vec3::new(-0.05, 0.02, 0.01),
            quality: 255,
        };
        let mut stuck = false;
        for _ in 0..20 {
            stuck |= c.update(&m, Mode::Tracking, 0.04).status.flow_stuck;
        }
        assert!(stuck);
        // A changing sample is accepted again
        m.flow = FlowSample::Ned {
            w_ned_1_s: Vec3::new(-0.051, 0.02, 0.01),
            quality: 255,
        };
        assert!(!c.update(&m, Mode::Tracking, 0.04).status.flow_stuck);
    }

    #[test]
    fn lost_target_brakes_on_the_flow() {
        let mut c = ctrl();
        let mut m = good();
        m.target_bearing_body = None;
        m.flow = FlowSample::Ned {
            w_ned_1_s: Vec3::new(-0.2, 0.0, 0.0),
            quality: 255,
        };
        let out = c.update(&m, Mode::Tracking, 0.01);
        assert_eq!(out.status.fallback, Fallback::NoTarget);
        // Moving north: the braking force points south
        assert!(out.force_ned_n.x < 0.0);
    }

    #[test]
    fn invalid_measurements_are_rejected_and_counted() {
        let mut c = ctrl();
        let mut m = good();
        m.omega_body_rad_s = Some(Vec3::new(f32::NAN, 0.0, 0.0));
        m.flow = FlowSample::Ned {
            w_ned_1_s: Vec3::new(100.0, 0.0, 0.0),
            quality: 255,
        };
        m.target_bearing_body = Some(Vec3::zeros());
        let out = c.update(&m, Mode::Tracking, 0.01);
        assert_eq!(out.status.rejected, 3);
        assert_eq!(out.status.fallback, Fallback::NoFlow);
        assert!(out.thrust_n.is_finite());
        // quality 0 refused
        let mut m = good();
        m.flow = FlowSample::Ned {
            w_ned_1_s: Vec3::zeros(),
            quality: 0,
        };
        assert_eq!(c.update(&m, Mode::Tracking, 0.01).status.rejected, 1);
    }

    #[test]
    fn no_attitude_gives_level_hover_with_rate_damping() {
        let mut c = ctrl();
        let mut m = good();
        m.attitude = None;
        m.omega_body_rad_s = Some(Vec3::new(0.1, 0.0, 0.0));
        let out = c.update(&m, Mode::TrackingWithAvoidance, 0.01);
        assert_eq!(out.status.fallback, Fallback::NoAttitude);
        assert!(out.torque_body_nm.x < 0.0);
        assert!(f32::NAN.is_nan() && !c.update(&m, Mode::Tracking, f32::NAN).thrust_n.is_nan());
    }

    #[test]
    fn affine_flow_goes_through_eq_28_and_the_filter() {
        let mut params = ControllerParams::<2>::paper();
        params.flow_cutoff_hz = 0.0;
        let mut c = Controller::new(params).unwrap();
        let att = Attitude::level();
        let v = Vec3::new(1.0, 0.5, 0.5);
        let omega = Vec3::new(0.05, -0.02, 0.1);
        let disp =
            AffineDisplacement::first_order(&att, &v, &omega, 10.0, params.affine.f_px, 0.04);
        let mut m = good();
        m.omega_body_rad_s = Some(omega);
        m.flow = FlowSample::Affine {
            displacement: disp,
            frame_dt_s: 0.04,
            quality: 200,
            frame_imu: None,
        };
        let out = c.update(&m, Mode::Tracking, 0.01);
        assert!(
            (out.w_ned_1_s + v / 10.0).norm() < 1e-4,
            "{:?}",
            out.w_ned_1_s
        );
        // Without rates an affine sample cannot be derotated
        let mut c = Controller::new(params).unwrap();
        m.omega_body_rad_s = None;
        assert_eq!(
            c.update(&m, Mode::Tracking, 0.01).status.flow,
            SignalStatus::Lost
        );
    }

    #[test]
    fn a_late_affine_sample_is_derotated_with_its_own_frame_imu() {
        let mut params = ControllerParams::<2>::paper();
        params.flow_cutoff_hz = 0.0;
        // GIVEN a sample taken while turning at omega_then, tilted, arriving when the vehicle
        // turns the other way and is level
        let att_then = Attitude::from_wxyz([0.995, 0.0998, 0.0, 0.0]).unwrap();
        let v = Vec3::new(1.0, 0.5, 0.5);
        let omega_then = Vec3::new(0.3, -0.2, 0.1);
        let disp = AffineDisplacement::first_order(
            &att_then,
            &v,
            &omega_then,
            10.0,
            params.affine.f_px,
            0.04,
        );
        let mut m = good();
        m.attitude = Some(Attitude::level());
        m.omega_body_rad_s = Some(Vec3::new(-0.3, 0.2, 0.0));
        let sample = |frame_imu| FlowSample::Affine {
            displacement: disp,
            frame_dt_s: 0.04,
            quality: 200,
            frame_imu,
        };
        // WHEN it comes with the IMU of its frames THEN eq (28) gives -v/d
        m.flow = sample(Some(FrameImu {
            omega_body_rad_s: omega_then,
            attitude: att_then,
        }));
        let w = Controller::new(params)
            .unwrap()
            .update(&m, Mode::Tracking, 0.01)
            .w_ned_1_s;
        assert!((w + v / 10.0).norm() < 1e-3, "{w:?}");
        // (with this step's IMU instead the rotation is removed wrongly: off by far more)
        m.flow = sample(None);
        let w_now = Controller::new(params)
            .unwrap()
            .update(&m, Mode::Tracking, 0.01)
            .w_ned_1_s;
        assert!((w_now + v / 10.0).norm() > 0.1, "{w_now:?}");
        // AND a frame IMU with a NaN or wild rate is refused, never turned into a flow
        for bad in [f32::NAN, f32::INFINITY, 1e6] {
            m.flow = sample(Some(FrameImu {
                omega_body_rad_s: Vec3::new(bad, 0.0, 0.0),
                attitude: att_then,
            }));
            let mut c = Controller::new(params).unwrap();
            let out = c.update(&m, Mode::Tracking, 0.01);
            assert_eq!(out.status.flow, SignalStatus::Lost, "{bad}");
            assert!(all_finite(&out.w_ned_1_s) && out.thrust_n.is_finite());
        }
    }

    #[test]
    fn bad_params_are_refused() {
        let mut p = ControllerParams::<2>::paper();
        p.mass_kg = 0.0;
        assert_eq!(Controller::new(p).err(), Some(ParamError::Mass));
        let mut p = ControllerParams::<2>::paper();
        p.obstacles[1] = ObstacleParams {
            enabled: true,
            alpha: 1.5,
            k_o_m_s2: 21.0,
        };
        assert_eq!(
            Controller::new(p).err(),
            Some(ParamError::Obstacle {
                index: 1,
                error: ObstacleError::BadAlpha
            })
        );
        let mut p = ControllerParams::<2>::paper();
        p.hold.flow_s = f32::NAN;
        assert_eq!(Controller::new(p).err(), Some(ParamError::HoldTimes));
    }
}

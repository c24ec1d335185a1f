//! The controller's parameters: one definition, with a unit and a source on every number.
//!
//! These structs are what every mirror embeds or derives: `ofsim`'s scenario files deserialise
//! them (feature `serde`, field names as here, defaults from [`ControllerParams::paper`]), the
//! C ABI embeds the numeric leaves ([`HoldTimes`], [`Validity`], [`NoFlowFallback`], and
//! [`FlowBiasObserverParams`], [`ConstantFlowParams`] of their modules) as `#[repr(C)]` structs
//! and converts the rest field by field (round-trip tested).
//!
//! [`ControllerParams::validate`] checks every field (finite, in range, consistent) and every
//! product the laws form (no force, torque or gain may overflow `f32`): a controller built from
//! validated parameters cannot produce a non-finite command, whatever its measurements.

use crate::affine_flow::AffineFlowParams;
use crate::attitude_loop::AttitudeGains;
use crate::command_mapping::{CommandError, CommandLimits};
use crate::constant_flow::ConstantFlowParams;
use crate::flow_bias_observer::FlowBiasObserverParams;
use crate::inverse_distance_observer::InverseDistanceParams;
use crate::obstacle_avoidance::{
    ObstacleError, ObstacleParams, DEFAULT_OBSTACLE_CAPACITY, GAMMA_LIMIT,
};
use core::fmt;

/// The largest force any law may ask for, N (1e12: a million tonnes under gravity, far beyond
/// any vehicle). Validation refuses parameters whose products exceed it, so that a sum over
/// every obstacle slot stays finite in `f32`.
pub const MAX_LAW_FORCE_N: f32 = 1e12;

/// The largest torque eq (23) may ask for, N m (same reason as [`MAX_LAW_FORCE_N`]).
pub const MAX_LAW_TORQUE_NM: f32 = 1e12;

/// The largest natural frequency of the flow-bias observer, rad/s: far above any useful value
/// (ours is 0.5), below which its discrete correction stays bounded at any step.
pub const MAX_FLOW_BIAS_OMEGA_RAD_S: f32 = 100.0;

/// How the tracking law's `k_I` is set.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case", deny_unknown_fields)
)]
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
        #[cfg_attr(feature = "serde", serde(default = "paper_k_i_prime"))]
        k_i_prime_1_s: f32,
        /// Floor of `<p, eta>`, dimensionless. Ours: 0.1 (target 84 deg from the vertical).
        #[cfg_attr(feature = "serde", serde(default = "paper_min_cos"))]
        min_cos_line_of_sight: f32,
    },
}

#[cfg(feature = "serde")]
fn paper_k_i_prime() -> f32 {
    IntegralGain::PAPER_K_I_PRIME_1_S
}

#[cfg(feature = "serde")]
fn paper_min_cos() -> f32 {
    IntegralGain::OUR_MIN_COS_LINE_OF_SIGHT
}

/// cbindgen:ignore
impl IntegralGain {
    /// `k_I'`, 1/s. Paper: 0.25 (eq (21)).
    pub const PAPER_K_I_PRIME_1_S: f32 = 0.25;
    /// Floor of `<p, eta>`. Ours: 0.1 (a target 84 deg from the vertical).
    pub const OUR_MIN_COS_LINE_OF_SIGHT: f32 = 0.1;

    /// The paper's: `k_I = 0.25 / <p, eta>` at the first sighting.
    pub const PAPER: Self = Self::FromLineOfSight {
        k_i_prime_1_s: Self::PAPER_K_I_PRIME_1_S,
        min_cos_line_of_sight: Self::OUR_MIN_COS_LINE_OF_SIGHT,
    };

    /// The largest `k_I` it can give, 1/s.
    pub fn max_k_i_1_s(&self) -> f32 {
        match *self {
            Self::Fixed { k_i_1_s } => k_i_1_s,
            Self::FromLineOfSight {
                k_i_prime_1_s,
                min_cos_line_of_sight,
            } => k_i_prime_1_s / min_cos_line_of_sight,
        }
    }

    fn is_valid(&self) -> bool {
        let k = match *self {
            Self::Fixed { k_i_1_s } => k_i_1_s >= 0.0,
            Self::FromLineOfSight {
                k_i_prime_1_s,
                min_cos_line_of_sight,
            } => k_i_prime_1_s > 0.0 && min_cos_line_of_sight > 0.0 && min_cos_line_of_sight <= 1.0,
        };
        k && self.max_k_i_1_s().is_finite()
    }
}

/// How long a signal's last valid value stands in for a missing one, s.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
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

/// cbindgen:ignore
impl HoldTimes {
    /// Our values (see each field).
    pub const OURS: Self = Self {
        attitude_s: 0.1,
        rates_s: 0.1,
        flow_s: 0.25,
        target_s: 1.0,
        obstacle_s: 0.5,
    };

    fn is_valid(&self) -> bool {
        [
            self.attitude_s,
            self.rates_s,
            self.flow_s,
            self.target_s,
            self.obstacle_s,
        ]
        .iter()
        .all(|x| *x >= 0.0 && x.is_finite())
    }
}

impl Default for HoldTimes {
    fn default() -> Self {
        Self::OURS
    }
}

/// Bounds that make a measurement invalid.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct Validity {
    /// Largest accepted translational flow `|w|`, 1/s. Ours: 10 (PX4 rejects ~8 rad/s, GUIDE
    /// section 4; `w` near the skid height reaches a few 1/s).
    pub max_flow_1_s: f32,
    /// Largest accepted body rate per axis, rad/s. Ours: 35 (2000 deg/s, full scale of common
    /// MEMS gyros).
    pub max_rate_rad_s: f32,
    /// Largest accepted height measurement, m. Ours: 1000 (above the RMAX's working ceiling).
    pub max_height_m: f32,
    /// Largest accepted time step, s: a longer one is a firmware fault and is treated as a bad
    /// `dt` (nothing integrates). Ours: 1.0.
    pub max_dt_s: f32,
    /// Innovation gate: a flow sample farther than this from the filtered flow is refused as an
    /// outlier, 1/s; infinite turns the gate off. Ours: 0.5 (about 5 sigma of Table I's EVA
    /// noise carried to our camera; the true flow moves far less between frames).
    #[cfg_attr(feature = "serde", serde(with = "crate::serde_float"))]
    pub max_flow_innovation_1_s: f32,
    /// The innovation gate compares a sample with the filtered flow only while the filter's
    /// last sample is at most this old, s: an older filtered flow is no reference (the flow
    /// moves while no sample comes, and near the ground fast: at 0.25 m a lateral acceleration
    /// of 1 m/s^2 moves it 4 1/s in a second), and a sample beyond the gate then restarts the
    /// filter. Infinite: always compare. Ours: 0.25 (the flow's hold, six frames at 25 Hz;
    /// the all-vision avoidance campaign's one hard touchdown, run 23, was a landing whose
    /// sparse good estimates the gate refused against a filtered flow a second old).
    #[cfg_attr(feature = "serde", serde(with = "crate::serde_float"))]
    pub max_gate_reference_age_s: f32,
    /// Smallest accepted flow quality, 0-255 (PX4 convention). Ours: 1 (only quality 0 refused).
    pub min_flow_quality: u8,
    /// After this many consecutive gated samples the gate re-opens (the filter restarts on the
    /// new sample), so that a real jump cannot lock the flow out. Ours: 4.
    pub gate_reopen_after: u8,
    /// A flow sensor that repeats the same sample bit for bit this many times is stuck: its
    /// samples are refused until they change. 0 turns the check off. Ours: 8 (a third of a
    /// second at 25 Hz; noisy measurements never repeat).
    pub max_identical_flow_samples: u8,
}

/// cbindgen:ignore
impl Validity {
    /// Our values (see each field).
    pub const OURS: Self = Self {
        max_flow_1_s: 10.0,
        max_rate_rad_s: 35.0,
        max_height_m: 1000.0,
        max_dt_s: 1.0,
        max_flow_innovation_1_s: 0.5,
        max_gate_reference_age_s: 0.25,
        min_flow_quality: 1,
        gate_reopen_after: 4,
        max_identical_flow_samples: 8,
    };

    fn is_valid(&self) -> bool {
        let pos = |x: f32| x > 0.0 && x.is_finite();
        pos(self.max_flow_1_s)
            && pos(self.max_rate_rad_s)
            && pos(self.max_height_m)
            && pos(self.max_dt_s)
            && self.max_flow_innovation_1_s > 0.0
            && self.max_gate_reference_age_s > 0.0
    }
}

impl Default for Validity {
    fn default() -> Self {
        Self::OURS
    }
}

/// What the controller does when the target is lost (after its hold time): it brakes to hover
/// and climbs at a constant flow, `u = -m g e_z + m k_P (w - c e_z)` (the vertical flow driven
/// to `c`: the height grows by `c` a second), so that the camera's footprint widens until the
/// target is in view again, then tracks as before; after `climb_s` it holds hover. The climb is
/// a budget, spent by climbing and earned back by tracking, a second for a second, up to
/// `climb_s` (`search_budget` in the controller's source): a target glimpsed for a frame every
/// few seconds does not re-arm the climb each time (it did, and an all-vision flight whose pad a
/// sphere hid climbed to 380 m). A target lost near the ground, off to the side (an avoidance
/// manoeuvre that carried the vehicle past it), re-enters the view once the height exceeds its
/// offset over `tan` of the half field of view.
/// Not in the paper (its simulator stops when the target leaves the view); before it the
/// vehicle hovered where it lost the target (11 of 200 all-vision avoidance runs reached the
/// time limit that way).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct TargetSearch {
    /// The vertical flow of the climb, `c`, 1/s (upward). Ours: 0.2 (from 1.3 m, where those
    /// runs lost a target 2.9 m off, the 2.2 m it needs in 3 s).
    pub climb_flow_1_s: f32,
    /// How long the climb lasts, s; hover after. Ours: 10 (the height times 7.4 at most). Also
    /// the most the search climbs, all losses together, until the target has been tracked for
    /// as long again.
    pub climb_s: f32,
}

/// cbindgen:ignore
impl TargetSearch {
    /// Our values (see each field).
    pub const OURS: Self = Self {
        climb_flow_1_s: 0.2,
        climb_s: 10.0,
    };

    /// No search: hover where the target was lost.
    pub const DISABLED: Self = Self {
        climb_flow_1_s: 0.0,
        climb_s: 0.0,
    };

    fn is_valid(&self) -> bool {
        let nonneg = |x: f32| x >= 0.0 && x.is_finite();
        nonneg(self.climb_flow_1_s) && nonneg(self.climb_s)
    }
}

impl Default for TargetSearch {
    fn default() -> Self {
        Self::OURS
    }
}

/// Delay compensation ([`crate::delay_prediction`]; not in the paper): a flow sample or target
/// bearing that comes with its age (`Measurements::flow_age_s`, `target_age_s`: the time from
/// its frames' exposure to this step) is predicted to the present over the controller's own
/// steps since, with `kappa = 1/d` from [`crate::inverse_distance_observer`].
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct DelayCompensation {
    /// Oldest sample predicted, s; an older one is refused. 0 ignores ages (every sample taken
    /// as of now, the paper's reading). Ours: 0.3 (three times the 0.1 s of a real camera
    /// pipeline's exposure-to-measurement delay; within the 64 steps remembered at up to
    /// 200 Hz).
    pub max_age_s: f32,
    /// Largest `k_P kappa^ tau`, the flow loop's gain `k_P / d` times the age `tau` of the flow
    /// it flies on: near the ground `k_P` is scaled down to keep it there (the law's force
    /// less gravity scales with it, so the paper's equilibrium `v = k_I d R p` stays; only the
    /// loop's bandwidth is bounded). `x_dot = -K x(t - tau)` is stable for `K tau < pi/2`; the
    /// prediction removes most of `tau`, the bound covers what it misses. Ours: 0.5 (the
    /// simulator's latency campaign with 10 ms of jitter lands every one of 1000 runs from 0 to
    /// 0.25 s with 0.3, 0.5 and 0.7; with 1.0 it lands 99.1 % at 0.1 s).
    pub max_gain_age: f32,
    /// The `kappa = 1/d` observer.
    pub inverse_distance: InverseDistanceParams,
}

/// cbindgen:ignore
impl DelayCompensation {
    /// Our values (see each field).
    pub const OURS: Self = Self {
        max_age_s: 0.3,
        max_gain_age: 0.5,
        inverse_distance: InverseDistanceParams::OURS,
    };

    /// Ages ignored: the paper's reading.
    pub const DISABLED: Self = Self {
        max_age_s: 0.0,
        max_gain_age: 0.5,
        inverse_distance: InverseDistanceParams::OURS,
    };

    fn is_valid(&self) -> bool {
        self.max_age_s >= 0.0
            && self.max_age_s <= 10.0
            && self.max_gain_age > 0.0
            && self.max_gain_age.is_finite()
            && self.inverse_distance.is_valid()
    }
}

impl Default for DelayCompensation {
    fn default() -> Self {
        Self::OURS
    }
}

/// What the controller does when the flow is lost (after its hold time).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct NoFlowFallback {
    /// Extra upward acceleration commanded right after the loss, m/s^2: arrests a descent the
    /// vehicle can no longer measure. Ours: 1.0.
    pub climb_m_s2: f32,
    /// How long the climb lasts, s; hover thrust after. Ours: 2.0 (arrests up to 2 m/s of descent).
    pub climb_s: f32,
    /// Below this height above the ground, m, measured ([`super::Measurements::height_m`], e.g.
    /// from the landing pad's apparent size, [`crate::marker_height`]; held for
    /// [`HoldTimes::target_s`] between frames), a lost flow is held for as long as the height
    /// is: the law flies on the last valid flow instead of climbing. The climb regains texture
    /// high up; in the last decimetres it throws the vehicle up, and the flow it comes back to
    /// reads the climb as a large flow and cuts the thrust (the hard touchdowns of the
    /// all-vision campaigns, README). 0 turns it off. Ours: 0.5 (those touchdowns lose the
    /// flow with the camera 0.2-0.3 m up, the skids touching at 0.2 m).
    pub hold_below_m: f32,
    /// Below this height above the ground, m, measured (as `hold_below_m`), a ground flow
    /// refused or lost while the target is seen is replaced by the flow the target's bearing
    /// and the height's rate give ([`crate::target_flow`], [`super::Status::flow_from_target`]):
    /// over a landing pad the ground's texture fails the estimator in the last metres while
    /// the pad is measured best there. 0 turns it off. Ours: 5 (the hold's last metres and
    /// more: the all-vision campaigns of the README land as many runs with it as without or
    /// more, and it mends the fast high descents, docs/vision-in-the-loop.md; `--set
    /// controller.no_flow.from_target_below_m=0` flies without it).
    pub from_target_below_m: f32,
}

/// cbindgen:ignore
impl NoFlowFallback {
    /// Our values (see each field).
    pub const OURS: Self = Self {
        climb_m_s2: 1.0,
        climb_s: 2.0,
        hold_below_m: 0.5,
        from_target_below_m: 5.0,
    };

    fn is_valid(&self) -> bool {
        let nonneg = |x: f32| x >= 0.0 && x.is_finite();
        nonneg(self.climb_m_s2)
            && nonneg(self.climb_s)
            && nonneg(self.hold_below_m)
            && nonneg(self.from_target_below_m)
    }
}

impl Default for NoFlowFallback {
    fn default() -> Self {
        Self::OURS
    }
}

/// All parameters of the controller. Every number carries its unit and source.
///
/// With the feature `serde`, it deserialises from a map of these fields, each optional (the
/// others keep [`ControllerParams::paper`]'s values), unknown keys refused.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ControllerParams<const N: usize = DEFAULT_OBSTACLE_CAPACITY> {
    /// `m`, kg. Paper's vehicle: Yamaha RMAX, 94 kg at maximum take-off weight (GUIDE section 4).
    pub mass_kg: f32,
    /// `g`, m/s^2. Standard gravity.
    pub gravity_m_s2: f32,
    /// `k_P`, m/s. Paper: 2.5 (eq (21)).
    pub k_p_m_s: f32,
    /// `k_I`. Paper: from `k_I' = 0.25` and the initial line of sight.
    pub k_i: IntegralGain,
    /// The obstacle slots. Paper: one obstacle, `k_o = 21`, `alpha = 0.5 / d_o(0)`. In serde
    /// forms, a list of at most `N` slots; the missing ones are disabled.
    #[cfg_attr(
        feature = "serde",
        serde(serialize_with = "crate::serde_array::serialize")
    )]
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
    /// The target-loss fallback's search climb.
    pub target_search: TargetSearch,
    /// The flow-bias observer ([`crate::flow_bias_observer`]; not in the paper). Ours:
    /// [`FlowBiasObserverParams::OURS`]; [`FlowBiasObserverParams::DISABLED`] flies the paper's
    /// law on the measured flow.
    pub flow_bias: FlowBiasObserverParams,
    /// Delay compensation (not in the paper). Ours: [`DelayCompensation::OURS`];
    /// [`DelayCompensation::DISABLED`] takes every sample as of now.
    pub delay: DelayCompensation,
}

impl<const N: usize> Default for ControllerParams<N> {
    /// [`ControllerParams::paper`].
    fn default() -> Self {
        Self::paper()
    }
}

impl<const N: usize> ControllerParams<N> {
    /// The paper's tracking configuration (Sec. IV) with our attitude gains and limits; no
    /// obstacle enabled.
    pub fn paper() -> Self {
        Self {
            mass_kg: 94.0,
            gravity_m_s2: crate::STANDARD_GRAVITY_M_S2,
            k_p_m_s: 2.5,
            k_i: IntegralGain::PAPER,
            obstacles: [ObstacleParams::DISABLED; N],
            constant_flow: ConstantFlowParams::PAPER,
            command: CommandLimits::default(),
            yaw_sp_rad: 0.0,
            attitude_gains: AttitudeGains::rmax(),
            affine: AffineFlowParams::default(),
            flow_cutoff_hz: 2.0,
            hold: HoldTimes::OURS,
            validity: Validity::OURS,
            no_flow: NoFlowFallback::OURS,
            target_search: TargetSearch::OURS,
            flow_bias: FlowBiasObserverParams::OURS,
            delay: DelayCompensation::OURS,
        }
    }

    /// Check every parameter, then every product the laws form.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.validate_fields()?;
        self.validate_products()
    }

    fn validate_fields(&self) -> Result<(), ParamError> {
        let pos = |x: f32| x > 0.0 && x.is_finite();
        let checks = [
            (pos(self.mass_kg), ParamError::Mass),
            (pos(self.gravity_m_s2), ParamError::Gravity),
            (pos(self.k_p_m_s), ParamError::TrackingGain),
            (self.k_i.is_valid(), ParamError::IntegralGain),
            (self.constant_flow.is_valid(), ParamError::ConstantFlow),
            (self.yaw_sp_rad.is_finite(), ParamError::YawSetpoint),
            (self.no_flow.is_valid(), ParamError::NoFlowFallback),
            (
                self.target_search.is_valid()
                    && self.target_search.climb_flow_1_s <= self.validity.max_flow_1_s,
                ParamError::TargetSearch,
            ),
            (self.attitude_gains.is_valid(), ParamError::AttitudeGains),
            (self.affine.is_valid(), ParamError::AffineFlow),
            (
                self.flow_cutoff_hz >= 0.0 && self.flow_cutoff_hz.is_finite(),
                ParamError::FlowCutoff,
            ),
            (self.hold.is_valid(), ParamError::HoldTimes),
            (self.validity.is_valid(), ParamError::Validity),
            (
                self.flow_bias.is_valid()
                    && self.flow_bias.omega_rad_s <= MAX_FLOW_BIAS_OMEGA_RAD_S,
                ParamError::FlowBias,
            ),
            (self.delay.is_valid(), ParamError::Delay),
        ];
        if let Some((_, e)) = checks.iter().find(|(ok, _)| !ok) {
            return Err(*e);
        }
        for (index, o) in self.obstacles.iter().enumerate() {
            o.validate()
                .map_err(|error| ParamError::Obstacle { index, error })?;
        }
        self.command.validate().map_err(ParamError::Command)
    }

    /// No force or torque a law can form overflows: each is bounded by the parameters and the
    /// validity bounds (flows up to `max_flow_1_s`, heights up to `max_height_m`, rates up to
    /// `max_rate_rad_s`, `gamma` within `+-GAMMA_LIMIT`).
    fn validate_products(&self) -> Result<(), ParamError> {
        let v = &self.validity;
        let m = self.mass_kg;
        let cf = &self.constant_flow;
        let k_o_max = self
            .obstacles
            .iter()
            .filter(|o| o.enabled)
            .map(|o| o.k_o_m_s2)
            .fold(0.0f32, f32::max);
        let vertical_hold = self.gravity_m_s2
            + cf.k_h_1_s2 * (cf.height_ref_m + v.max_height_m)
            + cf.k_v_1_s * v.max_flow_1_s * v.max_height_m;
        let forces = [
            m * (self.gravity_m_s2 + self.no_flow.climb_m_s2),
            m * self.k_p_m_s * (v.max_flow_1_s + self.k_i.max_k_i_1_s()),
            m * self.k_p_m_s * (v.max_flow_1_s + self.target_search.climb_flow_1_s),
            m * k_o_max * GAMMA_LIMIT * N as f32,
            m * self.k_p_m_s
                * (v.max_flow_1_s + cf.flow_ref_x_1_s.abs() + cf.k_i_1_s * cf.max_integral),
            m * vertical_hold,
        ];
        if !forces.iter().all(|f| *f <= MAX_LAW_FORCE_N) {
            return Err(ParamError::Overflow);
        }
        let g = &self.attitude_gains;
        // Roll and pitch errors below 2 pi (setpoint within pi/2, attitude within pi), yaw
        // wrapped to pi: the clip only lowers the bound.
        let angle = g.max_angle_error_rad.min(core::f32::consts::TAU);
        let torque_ok = (0..3).all(|i| {
            let k1 = g.k1_nm_rad.get(i).copied().unwrap_or(f32::INFINITY);
            let k2 = g.k2_s.get(i).copied().unwrap_or(f32::INFINITY);
            k1 * (angle + k2 * v.max_rate_rad_s) <= MAX_LAW_TORQUE_NM
        });
        if torque_ok {
            Ok(())
        } else {
            Err(ParamError::Overflow)
        }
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
    /// An attitude gain is not a positive finite number, or the angle-error clip is not
    /// positive (infinity is the bare eq (23)).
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
    /// The target search's climb flow or duration is negative, not finite, or the flow above
    /// `validity.max_flow_1_s`.
    TargetSearch,
    /// A flow-bias observer parameter is out of range or not finite.
    FlowBias,
    /// The delay compensation's oldest age is outside `[0, 10]` s, or an observer parameter is
    /// not a positive finite number.
    Delay,
    /// A force or torque the laws can form exceeds [`MAX_LAW_FORCE_N`] or
    /// [`MAX_LAW_TORQUE_NM`] (a mass, gain or bound too large for `f32`).
    Overflow,
}

impl ParamError {
    /// The parameter's name, as in a scenario's `[controller]` table; `None` for an overflow,
    /// which is a product of several.
    pub fn field(&self) -> Option<&'static str> {
        Some(match self {
            Self::Mass => "mass_kg",
            Self::Gravity => "gravity_m_s2",
            Self::TrackingGain => "k_p_m_s",
            Self::IntegralGain => "k_i",
            Self::Obstacle { .. } => "obstacles",
            Self::ConstantFlow => "constant_flow",
            Self::Command(_) => "command",
            Self::YawSetpoint => "yaw_sp_rad",
            Self::AttitudeGains => "attitude_gains",
            Self::AffineFlow => "affine",
            Self::FlowCutoff => "flow_cutoff_hz",
            Self::HoldTimes => "hold",
            Self::Validity => "validity",
            Self::NoFlowFallback => "no_flow",
            Self::TargetSearch => "target_search",
            Self::FlowBias => "flow_bias",
            Self::Delay => "delay",
            Self::Overflow => return None,
        })
    }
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
            Self::AttitudeGains => f.write_str(
                "attitude gains must be positive and finite, the angle-error clip positive",
            ),
            Self::AffineFlow => {
                f.write_str("affine flow: f_px must be positive, min_cos_tilt in (0, 1]")
            }
            Self::FlowCutoff => f.write_str("flow_cutoff_hz must be non-negative and finite"),
            Self::HoldTimes => f.write_str("hold times must be non-negative and finite"),
            Self::Validity => f.write_str("validity bounds must be positive and finite"),
            Self::NoFlowFallback => {
                f.write_str("no_flow climb, duration and heights must be non-negative and finite")
            }
            Self::TargetSearch => f.write_str(
                "target_search climb flow and duration must be non-negative and finite, the flow at most validity.max_flow_1_s",
            ),
            Self::FlowBias => f.write_str(
                "flow_bias: omega_rad_s in [0, 100], the others positive, finite, min_cos_line_of_sight <= 1",
            ),
            Self::Delay => f.write_str(
                "delay: max_age_s in [0, 10] s, the inverse_distance parameters positive and finite",
            ),
            Self::Overflow => f.write_str(
                "a force or torque the laws can form exceeds 1e12 (mass, gains or bounds too large)",
            ),
        }
    }
}

impl core::error::Error for ParamError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_parameters_are_valid() {
        assert_eq!(ControllerParams::<2>::paper().validate(), Ok(()));
    }

    #[test]
    fn every_group_is_checked() {
        type P = ControllerParams<2>;
        type Case = (fn(&mut P), ParamError);
        let cases: [Case; 14] = [
            (|p| p.mass_kg = 0.0, ParamError::Mass),
            (|p| p.gravity_m_s2 = f32::NAN, ParamError::Gravity),
            (|p| p.k_p_m_s = -1.0, ParamError::TrackingGain),
            (
                |p| p.k_i = IntegralGain::Fixed { k_i_1_s: -0.1 },
                ParamError::IntegralGain,
            ),
            (|p| p.yaw_sp_rad = f32::INFINITY, ParamError::YawSetpoint),
            (
                |p| p.attitude_gains.max_angle_error_rad = -1.0,
                ParamError::AttitudeGains,
            ),
            (
                |p| p.attitude_gains.max_angle_error_rad = f32::NAN,
                ParamError::AttitudeGains,
            ),
            (|p| p.hold.flow_s = f32::NAN, ParamError::HoldTimes),
            (|p| p.validity.max_dt_s = 0.0, ParamError::Validity),
            (|p| p.no_flow.climb_s = -2.0, ParamError::NoFlowFallback),
            (
                |p| p.target_search.climb_flow_1_s = f32::NAN,
                ParamError::TargetSearch,
            ),
            (|p| p.target_search.climb_s = -1.0, ParamError::TargetSearch),
            (|p| p.flow_bias.omega_rad_s = 1e3, ParamError::FlowBias),
            (|p| p.flow_cutoff_hz = -1.0, ParamError::FlowCutoff),
        ];
        for (break_it, expected) in cases {
            let mut p = P::paper();
            break_it(&mut p);
            assert_eq!(p.validate(), Err(expected));
        }
    }

    #[test]
    fn products_that_overflow_f32_are_refused() {
        // Each finite alone; their products are not.
        let huge: [fn(&mut ControllerParams<2>); 5] = [
            |p| p.mass_kg = 3e38,
            |p| p.gravity_m_s2 = 1e37,
            |p| p.k_p_m_s = 1e35,
            |p| p.validity.max_flow_1_s = 1e36,
            |p| p.attitude_gains.k1_nm_rad.x = 1e30,
        ];
        for break_it in huge {
            let mut p = ControllerParams::<2>::paper();
            break_it(&mut p);
            assert_eq!(p.validate(), Err(ParamError::Overflow), "{p:?}");
        }
        let mut p = ControllerParams::<2>::paper();
        p.obstacles[0] = ObstacleParams {
            enabled: true,
            alpha: 0.5,
            k_o_m_s2: 1e6,
        };
        p.mass_kg = 1e6;
        assert_eq!(p.validate(), Err(ParamError::Overflow));
    }
}

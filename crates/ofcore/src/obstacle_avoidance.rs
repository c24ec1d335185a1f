//! Obstacle avoidance by potential fields, eq (10)-(19).
//!
//! For one obstacle point `P_o` (body frame) of bearing `p_o` and distance `d_o = |P_o|` (10),
//! the obstacle's translational flow is `w_o = -v / d_o` (11). The printed `d_o / d_o` of (12) is
//! `d_o_dot / d_o`: the point is fixed, so `d_o_dot = -(R p_o)^T v` and
//!
//! ```text
//! d_o_dot / d_o = p_o^T R^T w_o                                                       (12)
//! ```
//!
//! Integrating from `gamma(0) = -ln(alpha)` gives `gamma = ln(d_o / (alpha d_o(0)))` (13): `gamma`
//! is negative exactly inside the influence sphere `B_o` of radius `alpha d_o(0)`. The repulsion
//! `m k_o f(gamma) R p_o` with `f(gamma) = min(gamma, 0)` points away from the obstacle (13).
//! With several obstacles (15)-(18), one `gamma_i` each and the repulsions add; the printed
//! `k_{o_i} sum f(gamma_i) R p_{o_i}` is read as `sum k_{o_i} f(gamma_i) R p_{o_i}`.
//!
//! The integrator is the trapezoidal rule on the measured rate, second order in `dt`: along any
//! smooth path it follows `ln(d_o / (alpha d_o(0)))` (property-tested in `tests/`).
//!
//! Capacity is a compile-time constant `N` (default [`DEFAULT_OBSTACLE_CAPACITY`]); nothing is
//! allocated.

use crate::{all_finite, Vec3};
use core::fmt;

/// `gamma` is kept within `+-GAMMA_LIMIT`: `exp(50)` is a distance ratio of 5e21, far beyond
/// any flight, and the bound keeps the repulsion finite whatever the measurements.
pub const GAMMA_LIMIT: f32 = 50.0;

/// The largest accepted `k_o`, m/s^2 (1e6: far beyond any design; it keeps the forces finite).
pub const MAX_K_O_M_S2: f32 = 1e6;

/// The default number of obstacle slots.
pub const DEFAULT_OBSTACLE_CAPACITY: usize = 16;

/// `f(gamma) = min(gamma, 0)` of eq (13).
#[inline]
pub fn repulsion_weight(gamma: f32) -> f32 {
    gamma.min(0.0)
}

/// The repulsion of one obstacle, `m k_o f(gamma) R p_o` (NED, N), eq (13)/(18).
/// `obstacle_dir_ned = R p_o` is the unit vector from the vehicle to the obstacle.
#[inline]
pub fn repulsion_force_ned(
    mass_kg: f32,
    k_o_m_s2: f32,
    gamma: f32,
    obstacle_dir_ned: &Vec3,
) -> Vec3 {
    obstacle_dir_ned * (mass_kg * k_o_m_s2 * repulsion_weight(gamma))
}

/// The sufficient gain bound (14)/(19), m/s^2:
/// `k_o > (k_I k_P |P(0)| + v(0)^T v(0)) / (alpha d_o(0))`.
///
/// `target_distance_m = |P(0)|`, `influence_radius_m = alpha d_o(0)`. The bound is sufficient, not
/// necessary: the paper flies `k_o = 21` below it (its scenario asks for 75, see the tests).
pub fn gain_bound_m_s2(
    k_i_1_s: f32,
    k_p_m_s: f32,
    target_distance_m: f32,
    v0_ned_m_s: &Vec3,
    influence_radius_m: f32,
) -> Result<f32, ObstacleError> {
    let inputs_ok = k_i_1_s.is_finite()
        && k_p_m_s.is_finite()
        && target_distance_m.is_finite()
        && all_finite(v0_ned_m_s);
    if !inputs_ok {
        return Err(ObstacleError::NonFinite);
    }
    if !(influence_radius_m > 0.0 && influence_radius_m.is_finite()) {
        return Err(ObstacleError::BadRadius);
    }
    let bound =
        (k_i_1_s * k_p_m_s * target_distance_m + v0_ned_m_s.norm_squared()) / influence_radius_m;
    if bound.is_finite() {
        Ok(bound)
    } else {
        Err(ObstacleError::NonFinite)
    }
}

/// Errors of the obstacle laws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObstacleError {
    /// `alpha` is not in `(0, 1)`.
    BadAlpha,
    /// `k_o` is not in `[0, MAX_K_O_M_S2]`.
    BadGain,
    /// A radius is not a positive finite number.
    BadRadius,
    /// An input is NaN or infinite.
    NonFinite,
}

impl fmt::Display for ObstacleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::BadAlpha => "alpha must be in (0, 1)",
            Self::BadGain => "k_o must be a non-negative finite number",
            Self::BadRadius => "radius must be a positive finite number",
            Self::NonFinite => "input has a NaN or infinite component",
        })
    }
}

impl core::error::Error for ObstacleError {}

/// The `gamma` integrator of one obstacle, eq (13).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GammaIntegrator {
    alpha: f32,
    gamma: f32,
    prev_rate_1_s: Option<f32>,
    started: bool,
}

impl GammaIntegrator {
    /// Starts at `gamma(0) = -ln(alpha)`, `0 < alpha < 1`.
    pub fn new(alpha: f32) -> Result<Self, ObstacleError> {
        if !(alpha > 0.0 && alpha < 1.0) {
            return Err(ObstacleError::BadAlpha);
        }
        Ok(Self {
            alpha,
            gamma: -libm::logf(alpha),
            prev_rate_1_s: None,
            started: false,
        })
    }

    /// `alpha`.
    pub fn alpha(&self) -> f32 {
        self.alpha
    }

    /// `gamma = ln(d_o / (alpha d_o(0)))`.
    #[inline]
    pub fn gamma(&self) -> f32 {
        self.gamma
    }

    /// `d_o / d_o(0) = alpha exp(gamma)`, the distance relative to the start.
    pub fn relative_distance(&self) -> f32 {
        self.alpha * libm::expf(self.gamma)
    }

    /// True inside the influence sphere (`gamma < 0`).
    #[inline]
    pub fn inside(&self) -> bool {
        self.gamma < 0.0
    }

    /// The rate of eq (12), `p_o^T R^T w_o = (R p_o) . w_o`, 1/s.
    #[inline]
    pub fn rate_1_s(obstacle_dir_ned: &Vec3, w_o_ned_1_s: &Vec3) -> f32 {
        obstacle_dir_ned.dot(w_o_ned_1_s)
    }

    /// Integrate a rate sample (1/s) taken `dt_s` after the previous one (trapezoidal rule).
    ///
    /// The first sample after [`new`](Self::new) or [`reset`](Self::reset) is taken at `t = 0`,
    /// where `d_o = d_o(0)`: it is stored, not integrated. The first sample after an
    /// [`interrupt`](Self::interrupt) integrates as a rectangle over its own `dt_s` (the motion
    /// during the gap itself is not measured). Non-finite rates or time steps are ignored and
    /// return `false`.
    #[inline]
    pub fn update(&mut self, rate_1_s: f32, dt_s: f32) -> bool {
        if !rate_1_s.is_finite() {
            return false;
        }
        if !self.started {
            self.started = true;
            self.prev_rate_1_s = Some(rate_1_s);
            return true;
        }
        if !(dt_s > 0.0 && dt_s.is_finite()) {
            return false;
        }
        let prev = self.prev_rate_1_s.unwrap_or(rate_1_s);
        let next = self.gamma + 0.5 * (prev + rate_1_s) * dt_s;
        if !next.is_finite() {
            return false;
        }
        self.gamma = next.clamp(-GAMMA_LIMIT, GAMMA_LIMIT);
        self.prev_rate_1_s = Some(rate_1_s);
        true
    }

    /// A gap in the measurements: the next sample will not be averaged with the last one.
    #[inline]
    pub fn interrupt(&mut self) {
        self.prev_rate_1_s = None;
    }

    /// Back to `gamma(0) = -ln(alpha)`.
    pub fn reset(&mut self) {
        self.gamma = -libm::logf(self.alpha);
        self.prev_rate_1_s = None;
        self.started = false;
    }
}

/// One obstacle's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct ObstacleParams {
    /// Whether this slot is in use.
    pub enabled: bool,
    /// `alpha`, dimensionless in `(0, 1)`: `B_o` has radius `alpha d_o(0)`. Paper: `0.5 / d_o(0)`.
    pub alpha: f32,
    /// `k_o`, m/s^2. Paper: 21.
    pub k_o_m_s2: f32,
}

impl ObstacleParams {
    /// An unused slot.
    pub const DISABLED: Self = Self {
        enabled: false,
        alpha: 0.5,
        k_o_m_s2: 0.0,
    };

    /// An obstacle with an influence sphere of `radius_m` seen at `initial_distance_m`:
    /// `alpha = radius / d_o(0)`.
    pub fn with_radius(
        radius_m: f32,
        initial_distance_m: f32,
        k_o_m_s2: f32,
    ) -> Result<Self, ObstacleError> {
        if !(radius_m > 0.0 && radius_m.is_finite() && initial_distance_m.is_finite()) {
            return Err(ObstacleError::BadRadius);
        }
        let p = Self {
            enabled: true,
            alpha: radius_m / initial_distance_m,
            k_o_m_s2,
        };
        p.validate().map(|()| p)
    }

    /// Check `alpha` and `k_o` (a disabled slot is always valid).
    pub fn validate(&self) -> Result<(), ObstacleError> {
        if !self.enabled {
            return Ok(());
        }
        if !(self.alpha > 0.0 && self.alpha < 1.0) {
            return Err(ObstacleError::BadAlpha);
        }
        if !(self.k_o_m_s2 >= 0.0 && self.k_o_m_s2 <= MAX_K_O_M_S2) {
            return Err(ObstacleError::BadGain);
        }
        Ok(())
    }
}

impl Default for ObstacleParams {
    /// [`ObstacleParams::DISABLED`].
    fn default() -> Self {
        Self::DISABLED
    }
}

/// One obstacle measurement: the bearing of the obstacle point and the obstacle's flow.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleMeasurement {
    /// `p_o`, body frame (need not be unit; it is normalised).
    pub bearing_body: Vec3,
    /// `w_o = -v / d_o` (11), NED, 1/s.
    pub w_ned_1_s: Vec3,
}

/// What happened to one slot in one update.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SlotStatus {
    /// Slot disabled.
    #[default]
    Unused,
    /// Measured and integrated.
    Measured,
    /// No valid measurement: `gamma` frozen, the last direction used (within the hold time).
    Held,
    /// No valid measurement for longer than the hold time: no repulsion.
    Lost,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Slot {
    params: ObstacleParams,
    gamma: GammaIntegrator,
    last_dir_ned: Option<Vec3>,
    age_s: f32,
    status: SlotStatus,
}

/// The repulsion of eq (18) over `N` obstacle slots, with the hold behaviour for missing
/// measurements.
///
/// A slot without a valid measurement keeps its `gamma` (it cannot be integrated) and repels
/// along its last measured NED direction for `hold_s`; after that it repels no more, until a
/// measurement returns. A measurement is invalid when a component is not finite, the bearing is
/// shorter than 1e-6, or the flow exceeds `max_flow_1_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleAvoidance<const N: usize = DEFAULT_OBSTACLE_CAPACITY> {
    slots: [Slot; N],
    hold_s: f32,
    max_flow_1_s: f32,
}

impl<const N: usize> ObstacleAvoidance<N> {
    /// Slots from their parameters. Errors name nothing more than the first bad slot's error.
    pub fn new(
        params: &[ObstacleParams; N],
        hold_s: f32,
        max_flow_1_s: f32,
    ) -> Result<Self, ObstacleError> {
        let mut slots = [Slot {
            params: ObstacleParams::DISABLED,
            gamma: GammaIntegrator::new(0.5)?,
            last_dir_ned: None,
            age_s: 0.0,
            status: SlotStatus::Unused,
        }; N];
        for (slot, p) in slots.iter_mut().zip(params.iter()) {
            p.validate()?;
            if p.enabled {
                slot.params = *p;
                slot.gamma = GammaIntegrator::new(p.alpha)?;
            }
        }
        if !(hold_s >= 0.0 && hold_s.is_finite() && max_flow_1_s > 0.0) {
            return Err(ObstacleError::NonFinite);
        }
        Ok(Self {
            slots,
            hold_s,
            max_flow_1_s,
        })
    }

    /// Integrate one step and return the summed repulsion (NED, N).
    ///
    /// `r_body_to_ned` is the attitude. `measurements[i]` belongs to slot `i`; `None` means not seen.
    pub fn update(
        &mut self,
        measurements: &[Option<ObstacleMeasurement>; N],
        r_body_to_ned: &crate::Mat3,
        mass_kg: f32,
        dt_s: f32,
    ) -> Vec3 {
        let dt_ok = dt_s > 0.0 && dt_s.is_finite();
        let mut force = Vec3::zeros();
        for (slot, m) in self.slots.iter_mut().zip(measurements.iter()) {
            if !slot.params.enabled {
                slot.status = SlotStatus::Unused;
                continue;
            }
            let valid = m.and_then(|m| {
                let n2 = m.bearing_body.norm_squared();
                // NaN fails every comparison, infinity the upper bounds.
                let ok = n2 > 1e-12
                    && n2 < f32::MAX
                    && m.w_ned_1_s.norm_squared() <= self.max_flow_1_s * self.max_flow_1_s;
                ok.then(|| {
                    (
                        r_body_to_ned * (m.bearing_body / libm::sqrtf(n2)),
                        m.w_ned_1_s,
                    )
                })
            });
            match valid {
                Some((dir, w_o)) => {
                    if dt_ok {
                        slot.gamma
                            .update(GammaIntegrator::rate_1_s(&dir, &w_o), dt_s);
                    }
                    slot.last_dir_ned = Some(dir);
                    slot.age_s = 0.0;
                    slot.status = SlotStatus::Measured;
                }
                None => {
                    slot.gamma.interrupt();
                    if dt_ok {
                        slot.age_s += dt_s;
                    }
                    slot.status = if slot.last_dir_ned.is_some() && slot.age_s <= self.hold_s {
                        SlotStatus::Held
                    } else {
                        SlotStatus::Lost
                    };
                }
            }
            if matches!(slot.status, SlotStatus::Measured | SlotStatus::Held) {
                if let Some(dir) = slot.last_dir_ned {
                    force += repulsion_force_ned(
                        mass_kg,
                        slot.params.k_o_m_s2,
                        slot.gamma.gamma(),
                        &dir,
                    );
                }
            }
        }
        force
    }

    /// `gamma` of slot `i`, if the slot is enabled.
    pub fn gamma(&self, i: usize) -> Option<f32> {
        self.slots
            .get(i)
            .filter(|s| s.params.enabled)
            .map(|s| s.gamma.gamma())
    }

    /// The unit direction (NED) slot `i`'s repulsion acts along, while it is measured or held.
    pub fn direction_ned(&self, i: usize) -> Option<Vec3> {
        self.slots
            .get(i)
            .filter(|s| matches!(s.status, SlotStatus::Measured | SlotStatus::Held))
            .and_then(|s| s.last_dir_ned)
    }

    /// What slot `i` did in the last update.
    pub fn status(&self, i: usize) -> SlotStatus {
        self.slots.get(i).map_or(SlotStatus::Unused, |s| s.status)
    }

    /// True when any enabled slot is inside its influence sphere.
    pub fn any_inside(&self) -> bool {
        self.slots
            .iter()
            .any(|s| s.params.enabled && s.gamma.inside())
    }

    /// All slots back to `gamma(0)`, no held direction.
    pub fn reset(&mut self) {
        for s in &mut self.slots {
            s.gamma.reset();
            s.last_dir_ned = None;
            s.age_s = 0.0;
            s.status = SlotStatus::Unused;
        }
    }
}

/// An influence sphere `B_o` in NED: the obstacle point and the radius `alpha d_o(0)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InfluenceSphere {
    /// Centre, NED, m.
    pub center_ned_m: Vec3,
    /// Radius, m.
    pub radius_m: f32,
}

impl InfluenceSphere {
    /// True when `x` lies inside or on the sphere.
    pub fn contains(&self, x_ned_m: &Vec3) -> bool {
        (x_ned_m - self.center_ned_m).norm() <= self.radius_m
    }

    /// True when the two spheres overlap (touching counts).
    pub fn intersects(&self, other: &Self) -> bool {
        (self.center_ned_m - other.center_ned_m).norm() <= self.radius_m + other.radius_m
    }

    /// The smallest sphere that holds both.
    pub fn merged(&self, other: &Self) -> Self {
        let delta = other.center_ned_m - self.center_ned_m;
        let dist = delta.norm();
        if dist + other.radius_m <= self.radius_m {
            return *self;
        }
        if dist + self.radius_m <= other.radius_m {
            return *other;
        }
        let radius_m = 0.5 * (dist + self.radius_m + other.radius_m);
        Self {
            center_ned_m: self.center_ned_m + delta * ((radius_m - self.radius_m) / dist),
            radius_m,
        }
    }

    /// `alpha = radius / d_o(0)` for a vehicle starting at `start_ned_m`.
    pub fn alpha_from(&self, start_ned_m: &Vec3) -> f32 {
        self.radius_m / (self.center_ned_m - start_ned_m).norm()
    }
}

/// What to do with intersecting influence spheres (Assumption 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MergePolicy {
    /// Refuse them with [`AssumptionError::SpheresIntersect`].
    Refuse,
    /// Merge them into the smallest enclosing sphere, repeatedly, until none intersect.
    Merge,
}

/// A broken assumption of the obstacle laws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AssumptionError {
    /// Assumption 2: the start lies in influence sphere `index` (after any merge).
    StartInside {
        /// The sphere's index in the (merged) list.
        index: usize,
    },
    /// Assumptions 2 and 4: the target lies in influence sphere `index` (after any merge).
    TargetInside {
        /// The sphere's index in the (merged) list.
        index: usize,
    },
    /// Assumption 4: spheres `first` and `second` intersect and merging was not asked for.
    SpheresIntersect {
        /// Lower index.
        first: usize,
        /// Higher index.
        second: usize,
    },
    /// A sphere has a non-finite centre or a radius that is not positive and finite.
    BadSphere {
        /// The sphere's index.
        index: usize,
    },
}

impl fmt::Display for AssumptionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::StartInside { index } => {
                write!(f, "Assumption 2 broken: the start lies inside influence sphere {index}")
            }
            Self::TargetInside { index } => {
                write!(f, "Assumptions 2/4 broken: the target lies inside influence sphere {index}")
            }
            Self::SpheresIntersect { first, second } => write!(
                f,
                "Assumption 4 broken: influence spheres {first} and {second} intersect (ask for a merge)"
            ),
            Self::BadSphere { index } => {
                write!(f, "influence sphere {index} has a non-finite centre or a bad radius")
            }
        }
    }
}

impl core::error::Error for AssumptionError {}

/// Check Assumptions 2 and 4 for the first `count` spheres of `spheres`, merging intersecting
/// ones in place when `policy` is [`MergePolicy::Merge`]. Returns the number of spheres left
/// (they occupy the front of the slice).
pub fn check_influence_spheres(
    start_ned_m: &Vec3,
    target_ned_m: &Vec3,
    spheres: &mut [InfluenceSphere],
    policy: MergePolicy,
) -> Result<usize, AssumptionError> {
    for (index, s) in spheres.iter().enumerate() {
        if !(all_finite(&s.center_ned_m) && s.radius_m > 0.0 && s.radius_m.is_finite()) {
            return Err(AssumptionError::BadSphere { index });
        }
    }
    let mut count = spheres.len();
    let mut i = 0;
    while i < count {
        let mut j = i + 1;
        let mut merged_any = false;
        while j < count {
            let (Some(a), Some(b)) = (spheres.get(i).copied(), spheres.get(j).copied()) else {
                break;
            };
            if !a.intersects(&b) {
                j += 1;
                continue;
            }
            if policy == MergePolicy::Refuse {
                return Err(AssumptionError::SpheresIntersect {
                    first: i,
                    second: j,
                });
            }
            if let Some(slot) = spheres.get_mut(i) {
                *slot = a.merged(&b);
            }
            // Move the last sphere into j's place: the list shrinks by one.
            count -= 1;
            if let Some(last) = spheres.get(count).copied() {
                if let Some(slot) = spheres.get_mut(j) {
                    *slot = last;
                }
            }
            merged_any = true;
        }
        // A grown sphere may now meet spheres it was checked against: start over.
        i = if merged_any { 0 } else { i + 1 };
    }
    for (index, s) in spheres.iter().take(count).enumerate() {
        if s.contains(start_ned_m) {
            return Err(AssumptionError::StartInside { index });
        }
        if s.contains(target_ned_m) {
            return Err(AssumptionError::TargetInside { index });
        }
    }
    Ok(count)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Attitude;

    #[test]
    fn gamma_starts_at_minus_ln_alpha_and_goes_negative_inside() {
        let mut g = GammaIntegrator::new(0.1).unwrap();
        assert!((g.gamma() - libm::logf(10.0)).abs() < 1e-6);
        assert!(!g.inside());
        // Closing at constant speed 1 m/s from 10 m: rate = -1/d. After 9.5 s, d = 0.5 < 1 m.
        let dt = 0.001;
        let mut d = 10.0_f32;
        g.update(-1.0 / d, dt);
        for _ in 0..9500 {
            d -= dt;
            g.update(-1.0 / d, dt);
        }
        let expected = libm::logf(d / (0.1 * 10.0));
        assert!(
            (g.gamma() - expected).abs() < 1e-3,
            "{} vs {}",
            g.gamma(),
            expected
        );
        assert!(g.inside());
        assert!((g.relative_distance() - d / 10.0).abs() < 1e-4);
        assert!(!g.update(f32::NAN, dt));
        assert!(!g.update(0.0, -1.0));
        assert_eq!(GammaIntegrator::new(1.0), Err(ObstacleError::BadAlpha));
        assert_eq!(GammaIntegrator::new(0.0), Err(ObstacleError::BadAlpha));
    }

    #[test]
    fn gamma_is_bounded_whatever_the_rates() {
        let mut g = GammaIntegrator::new(0.5).unwrap();
        g.update(0.0, 0.1);
        g.update(-1e30, 1e6);
        assert_eq!(g.gamma(), -GAMMA_LIMIT);
        // (the trapezoid averages the two rates: the second +1e30 sample pushes it up)
        g.update(1e30, 1e6);
        g.update(1e30, 1e6);
        assert_eq!(g.gamma(), GAMMA_LIMIT);
        let p = ObstacleParams {
            enabled: true,
            alpha: 0.5,
            k_o_m_s2: 1e30,
        };
        assert_eq!(p.validate(), Err(ObstacleError::BadGain));
    }

    #[test]
    fn repulsion_pushes_away_and_only_inside() {
        let dir = Vec3::new(1.0, 0.0, 0.0);
        assert_eq!(repulsion_force_ned(2.0, 21.0, 0.3, &dir), Vec3::zeros());
        let f = repulsion_force_ned(2.0, 21.0, -0.5, &dir);
        assert!((f - Vec3::new(-21.0, 0.0, 0.0)).norm() < 1e-5);
    }

    #[test]
    fn the_papers_gain_is_below_the_sufficient_bound() {
        // xi(0) = [20; 20; -20], target at 0, k_P = 2.5, k_I = 0.25 sqrt(3), v(0) = 0, B_o radius 0.5 m
        let k_i = 0.25 * libm::sqrtf(3.0);
        let p0 = libm::sqrtf(3.0) * 20.0;
        let bound = gain_bound_m_s2(k_i, 2.5, p0, &Vec3::zeros(), 0.5).unwrap();
        // (0.433 * 2.5 * 34.64 + 0) / 0.5 = 75
        assert!((bound - 75.0).abs() < 1e-3, "bound = {bound}");
        assert!(21.0 < bound);
        assert_eq!(
            gain_bound_m_s2(k_i, 2.5, p0, &Vec3::zeros(), 0.0),
            Err(ObstacleError::BadRadius)
        );
        // v(0) enters squared
        let b2 = gain_bound_m_s2(k_i, 2.5, p0, &Vec3::new(1.0, 0.0, 0.0), 0.5).unwrap();
        assert!((b2 - bound - 2.0).abs() < 1e-3);
    }

    #[test]
    fn held_slot_repels_then_is_lost() {
        let p = ObstacleParams {
            enabled: true,
            alpha: 0.5,
            k_o_m_s2: 10.0,
        };
        let mut params = [ObstacleParams::DISABLED; 2];
        params[0] = p;
        let mut oa = ObstacleAvoidance::<2>::new(&params, 0.1, 50.0).unwrap();
        let att = Attitude::level().r_body_to_ned();
        // Approach head-on quickly so gamma goes negative: rate = -2 1/s for 0.5 s => gamma = ln 2 - 1
        let m = Some(ObstacleMeasurement {
            bearing_body: Vec3::x(),
            w_ned_1_s: Vec3::new(-2.0, 0.0, 0.0),
        });
        let mut f = Vec3::zeros();
        for _ in 0..50 {
            f = oa.update(&[m, None], &att, 1.0, 0.01);
        }
        assert!(oa.gamma(0).unwrap() < 0.0);
        assert!(f.x < 0.0, "pushes south, away from the obstacle north");
        assert_eq!(oa.direction_ned(0), Some(Vec3::x()));
        assert_eq!(oa.status(1), SlotStatus::Unused);
        assert_eq!(oa.direction_ned(1), None);
        let g = oa.gamma(0).unwrap();
        let f_held = oa.update(&[None, None], &att, 1.0, 0.05);
        assert_eq!(oa.status(0), SlotStatus::Held);
        assert_eq!(oa.gamma(0), Some(g));
        assert!(f_held.x < 0.0);
        assert_eq!(oa.direction_ned(0), Some(Vec3::x()));
        oa.update(&[None, None], &att, 1.0, 0.1);
        assert_eq!(oa.status(0), SlotStatus::Lost);
        assert_eq!(oa.direction_ned(0), None);
        let bad = Some(ObstacleMeasurement {
            bearing_body: Vec3::new(f32::NAN, 0.0, 0.0),
            w_ned_1_s: Vec3::zeros(),
        });
        assert_eq!(oa.update(&[bad, None], &att, 1.0, 0.01), Vec3::zeros());
        oa.reset();
        assert!((oa.gamma(0).unwrap() - libm::logf(2.0)).abs() < 1e-6);
    }

    #[test]
    fn assumptions_are_checked_and_spheres_merged() {
        let start = Vec3::new(20.0, 20.0, -20.0);
        let target = Vec3::zeros();
        let s = |x: f32, r: f32| InfluenceSphere {
            center_ned_m: Vec3::new(x, 0.0, -5.0),
            radius_m: r,
        };
        // Two intersecting spheres: refused, or merged into one enclosing both
        let mut two = [s(0.0, 1.0), s(1.5, 1.0), s(10.0, 1.0)];
        assert_eq!(
            check_influence_spheres(&start, &target, &mut two.clone(), MergePolicy::Refuse),
            Err(AssumptionError::SpheresIntersect {
                first: 0,
                second: 1
            })
        );
        let n = check_influence_spheres(&start, &target, &mut two, MergePolicy::Merge).unwrap();
        assert_eq!(n, 2);
        let m = two[0];
        assert!((m.radius_m - 1.75).abs() < 1e-6);
        assert!((m.center_ned_m.x - 0.75).abs() < 1e-6);
        assert_eq!(two[1], s(10.0, 1.0));
        // A sphere holding the target or the start
        let mut t = [InfluenceSphere {
            center_ned_m: Vec3::new(0.0, 0.0, -0.5),
            radius_m: 1.0,
        }];
        assert_eq!(
            check_influence_spheres(&start, &target, &mut t, MergePolicy::Merge),
            Err(AssumptionError::TargetInside { index: 0 })
        );
        let mut st = [InfluenceSphere {
            center_ned_m: start,
            radius_m: 0.1,
        }];
        assert_eq!(
            check_influence_spheres(&start, &target, &mut st, MergePolicy::Merge),
            Err(AssumptionError::StartInside { index: 0 })
        );
        let mut bad = [s(0.0, -1.0)];
        assert_eq!(
            check_influence_spheres(&start, &target, &mut bad, MergePolicy::Merge),
            Err(AssumptionError::BadSphere { index: 0 })
        );
        // Nested spheres merge into the outer one
        assert_eq!(s(0.0, 3.0).merged(&s(0.5, 1.0)), s(0.0, 3.0));
        // The paper's sphere: radius 0.5 around [3; 3; -2.5], alpha = 0.5 / d_o(0)
        let paper = InfluenceSphere {
            center_ned_m: Vec3::new(3.0, 3.0, -2.5),
            radius_m: 0.5,
        };
        let d0 = (paper.center_ned_m - start).norm();
        assert!((paper.alpha_from(&start) - 0.5 / d0).abs() < 1e-7);
    }
}

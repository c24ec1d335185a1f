//! Gain design of the tracking law, eq (20)-(21).
//!
//! Along the straight line the closed loop follows `d xi'' + k_P xi' + k_P k_I' xi = 0` (20), with
//! `k_I' = k_I <p, eta>` (1/s) and `d` the height. Its poles are
//! `s = (-k_P +- sqrt(k_P^2 - 4 d k_P k_I')) / (2 d)`. The paper asks (21):
//!
//! 1. a double pole at `-lambda` (`lambda = 0.5` rad/s) at some height `d_c`:
//!    `k_P^2 = 4 d_c k_P k_I'` and `k_P / (2 d_c) = lambda`, so `k_P = 2 lambda d_c` and
//!    `k_I' = lambda / 2`;
//! 2. damping `zeta` at the design height `d*` (`5` m): `zeta^2 = k_P / (4 d* k_I')`, so
//!    `k_P = 4 zeta^2 d* k_I' = 2 zeta^2 lambda d*`.
//!
//! The paper's third line of (21), `sqrt(-k_P^2 + 4 d* k_P k_I') / (-k_P) = -1`, puts the poles at
//! 45 degrees: `zeta = 1/sqrt(2)` ("0.7"). With `lambda = 0.5`, `d* = 5` it gives `k_P = 2.5`,
//! `k_I' = 0.25` and `d_c = 2.5` m (the height of the double pole, implicit in the paper).

use core::fmt;

/// Why a gain design was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GainDesignError {
    /// A requirement is not a positive finite number.
    NonPositive,
    /// `<p, eta>` is not in `(0, 1]`: the target is not below the horizon.
    TargetNotBelowHorizon,
    /// The requirements are finite but the gains they give are not (`f32` overflow).
    Overflow,
}

impl fmt::Display for GainDesignError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NonPositive => "design requirement is not a positive finite number",
            Self::TargetNotBelowHorizon => {
                "target bearing is not below the horizon (<p, eta> <= 0)"
            }
            Self::Overflow => "the gains overflow f32",
        })
    }
}

impl core::error::Error for GainDesignError {}

/// The requirements of eq (21).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingGainSpec {
    /// `lambda`: the double pole sits at `-lambda`, rad/s. Paper: 0.5.
    pub double_pole_rad_s: f32,
    /// `d*`: the height where the damping is imposed, m. Paper: 5.
    pub design_height_m: f32,
    /// `zeta` at `d*`, dimensionless. Paper: poles at 45 deg, `1/sqrt(2)` (printed "0.7").
    pub damping_ratio: f32,
}

impl TrackingGainSpec {
    /// The paper's requirements (Sec. IV).
    pub const PAPER: Self = Self {
        double_pole_rad_s: 0.5,
        design_height_m: 5.0,
        damping_ratio: core::f32::consts::FRAC_1_SQRT_2,
    };
}

/// The gains eq (21) yields.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingGains {
    /// `k_P`, m/s.
    pub k_p_m_s: f32,
    /// `k_I' = k_I <p, eta>`, 1/s.
    pub k_i_prime_1_s: f32,
    /// `d_c`: the height of the double pole, m.
    pub double_pole_height_m: f32,
}

/// Eq (21): `k_P`, `k_I'` from the pole and damping requirements.
pub fn design_tracking_gains(spec: &TrackingGainSpec) -> Result<TrackingGains, GainDesignError> {
    let ok = |x: f32| x > 0.0 && x.is_finite();
    if !(ok(spec.double_pole_rad_s) && ok(spec.design_height_m) && ok(spec.damping_ratio)) {
        return Err(GainDesignError::NonPositive);
    }
    let lambda = spec.double_pole_rad_s;
    let k_i_prime = lambda / 2.0;
    let k_p = 2.0 * spec.damping_ratio * spec.damping_ratio * lambda * spec.design_height_m;
    let gains = TrackingGains {
        k_p_m_s: k_p,
        k_i_prime_1_s: k_i_prime,
        double_pole_height_m: k_p / (2.0 * lambda),
    };
    let finite = |x: f32| x > 0.0 && x.is_finite();
    if finite(gains.k_p_m_s) && finite(gains.k_i_prime_1_s) && finite(gains.double_pole_height_m) {
        Ok(gains)
    } else {
        Err(GainDesignError::Overflow)
    }
}

/// `k_I = k_I' / <p, eta>` (1/s), `<p, eta>` the cosine between the line of sight to the target
/// and the ground normal, at the start of the approach.
pub fn integral_gain_from_line_of_sight(
    k_i_prime_1_s: f32,
    cos_line_of_sight: f32,
) -> Result<f32, GainDesignError> {
    if !(k_i_prime_1_s > 0.0 && k_i_prime_1_s.is_finite()) {
        return Err(GainDesignError::NonPositive);
    }
    if !(cos_line_of_sight > 0.0 && cos_line_of_sight <= 1.0 + 1e-6) {
        return Err(GainDesignError::TargetNotBelowHorizon);
    }
    Ok(k_i_prime_1_s / cos_line_of_sight)
}

/// The poles of eq (20) at height `height_m`: `(re1, im1, re2, im2)` of
/// `d s^2 + k_P s + k_P k_I' = 0`, rad/s.
pub fn tracking_poles(gains: &TrackingGains, height_m: f32) -> (f32, f32, f32, f32) {
    let (k_p, k_i) = (gains.k_p_m_s, gains.k_i_prime_1_s);
    let disc = k_p * k_p - 4.0 * height_m * k_p * k_i;
    let re = -k_p / (2.0 * height_m);
    if disc >= 0.0 {
        let s = libm::sqrtf(disc) / (2.0 * height_m);
        (re + s, 0.0, re - s, 0.0)
    } else {
        let s = libm::sqrtf(-disc) / (2.0 * height_m);
        (re, s, re, -s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_the_papers_gains() {
        let g = design_tracking_gains(&TrackingGainSpec::PAPER).unwrap();
        assert!((g.k_p_m_s - 2.5).abs() < 1e-6, "k_P = {}", g.k_p_m_s);
        assert!((g.k_i_prime_1_s - 0.25).abs() < 1e-7);
        assert!((g.double_pole_height_m - 2.5).abs() < 1e-6);
        // GUIDE's checks: k_P/(2d) = 0.5 at d = 2.5, and k_P^2 = 4 d k_P k_I'
        assert!((g.k_p_m_s / (2.0 * 2.5) - 0.5).abs() < 1e-6);
        assert!((g.k_p_m_s * g.k_p_m_s - 4.0 * 2.5 * g.k_p_m_s * g.k_i_prime_1_s).abs() < 1e-5);
    }

    #[test]
    fn poles_meet_the_requirements() {
        let g = design_tracking_gains(&TrackingGainSpec::PAPER).unwrap();
        // Double pole at -0.5 at d_c
        let (r1, i1, r2, i2) = tracking_poles(&g, g.double_pole_height_m);
        assert!((r1 + 0.5).abs() < 1e-3 && (r2 + 0.5).abs() < 1e-3 && i1 == 0.0 && i2 == 0.0);
        // 45 deg poles at d* = 5 m: |im| = |re|
        let (re, im, _, _) = tracking_poles(&g, 5.0);
        assert!((im.abs() - re.abs()).abs() < 1e-6, "re {re} im {im}");
    }

    #[test]
    fn integral_gain_for_the_papers_start() {
        // xi(0) = [20; 20; -20], target at the origin: <p, eta> = 20 / |(20, 20, 20)| = 1/sqrt(3)
        let k_i = integral_gain_from_line_of_sight(0.25, 1.0 / libm::sqrtf(3.0)).unwrap();
        assert!((k_i - 0.25 * libm::sqrtf(3.0)).abs() < 1e-6);
        assert_eq!(
            integral_gain_from_line_of_sight(0.25, 0.0),
            Err(GainDesignError::TargetNotBelowHorizon)
        );
        assert_eq!(
            integral_gain_from_line_of_sight(f32::NAN, 0.5),
            Err(GainDesignError::NonPositive)
        );
        let bad = TrackingGainSpec {
            design_height_m: -1.0,
            ..TrackingGainSpec::PAPER
        };
        assert_eq!(
            design_tracking_gains(&bad),
            Err(GainDesignError::NonPositive)
        );
        // Finite requirements whose gains overflow f32 (found through the C ABI).
        let huge = TrackingGainSpec {
            double_pole_rad_s: 0.5,
            design_height_m: 1e30,
            damping_ratio: 1e10,
        };
        assert_eq!(design_tracking_gains(&huge), Err(GainDesignError::Overflow));
    }
}

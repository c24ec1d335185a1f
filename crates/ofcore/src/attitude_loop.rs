//! The attitude loop of eq (23): `Gamma = k1 ((phi_c - phi, theta_c - theta, psi_c - psi) - k2 Omega)`.
//!
//! Per axis this is a PD law on the rigid body `J a'' = Gamma`: closed loop
//! `J s^2 + k1 k2 s + k1 = 0`, natural frequency `omega_n = sqrt(k1 / J)` and damping
//! `zeta = k2 sqrt(k1 J) / (2 J) = k2 omega_n / 2`. We keep the law's structure with one `k1`
//! (N m/rad) and one `k2` (s) per axis, designed from a requested `(omega_n, zeta)`:
//! `k1 = J omega_n^2`, `k2 = 2 zeta / omega_n` ([`AttitudeGains::from_response`]).
//!
//! ## Why the printed `k1 = 3`, `k2 = 960` cannot be used
//!
//! With them, `zeta = 960 sqrt(3 / J) / 2`, which exceeds 1 for any `J < 691 200` kg m^2 — every
//! physical inertia. The loop is then overdamped with a slow pole at about `-1 / k2`: a time
//! constant of `k2 = 960 s`, whatever the inertia. An attitude that takes a quarter of an hour to
//! settle cannot fly a 20 s approach (see `printed_gains_are_unusable` below, and
//! [`slowest_time_constant_s`]). The printed values are likely in other units or for another
//! loop structure; the paper does not say.
//!
//! ## Our gains
//!
//! [`AttitudeGains::rmax`]: `omega_n = 12` rad/s, `zeta = 0.8` on every axis for the inertia of
//! [`RMAX_INERTIA_ESTIMATE_KG_M2`]: a 2 % settling time of `4 / (zeta omega_n) = 0.42` s.
//!
//! Why this fast: near the ground the flow loop's bandwidth is `k_P / d`, 12.5 rad/s at the
//! 0.2 m skid height, and a slower attitude makes the last metres oscillate. In the simulator's
//! noisy-flow tracking scenario (Table I EVA noise, 2 Hz flow filter, 50 ms torque lag;
//! `ofsim attitude-sweep`), `omega_n = 9` rad/s is the slowest that lands all 24 seeds and
//! `omega_n = 8` (0.63 s) loses a third of them; 12 keeps a 1.33 margin on that bandwidth. This is
//! just under the GUIDE's "about 0.5-1 s" (`omega_n = 10` would give 0.5 s with a margin of 1.1).
//!
//! The yaw error is wrapped to `(-pi, pi]`.
//!
//! ## Angle-error clipping (departs from the paper)
//!
//! `Gamma = k1 k2 (e / k2 - Omega)` is a rate loop on the rate setpoint `e / k2`. A large step
//! of the setpoint (an obstacle's repulsion, say) asks for more torque than the rotor gives; in
//! saturation the damping term is lost and the attitude overshoots by tenths of a radian (seen
//! in the simulator before this clipping). The error is therefore clipped per axis to
//! `+-max_angle_error_rad` before the law: within it the law is eq (23) unchanged, beyond it the
//! vehicle slews at the rate `max_angle_error_rad / k2` with its damping intact.

use crate::Vec3;
use core::f32::consts::{PI, TAU};

/// Estimated principal inertia of a Yamaha RMAX at 94 kg, kg m^2 (roll, pitch, yaw).
///
/// **An assumption**: no public source gives it (GUIDE section 4). Estimated from geometry:
/// fuselage, engine and payload 80 kg as a solid box 2.75 m x 0.72 m x 0.9 m
/// (`J = m (a^2 + b^2) / 12`: 8.9, 55.8, 53.9); two 3 kg main blades as rods of 1.565 m
/// (2.4, 2.4, 4.9); a 3 kg tail boom and rotor at 1.8 m behind the centre of mass (0, 9.7, 9.7).
pub const RMAX_INERTIA_ESTIMATE_KG_M2: [f32; 3] = [11.3, 68.0, 68.5];

/// Natural frequency of our RMAX attitude loop, rad/s (module doc: why 12).
pub const RMAX_OMEGA_N_RAD_S: f32 = 12.0;
/// Damping of our RMAX attitude loop (well damped, 1.5 % overshoot).
pub const RMAX_ZETA: f32 = 0.8;
/// Angle-error clip of our RMAX attitude loop, rad (module doc).
pub const RMAX_MAX_ANGLE_ERROR_RAD: f32 = 0.1;

/// The gains of eq (23), per axis (roll, pitch, yaw).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct AttitudeGains {
    /// `k1`, N m/rad.
    pub k1_nm_rad: Vec3,
    /// `k2`, s.
    pub k2_s: Vec3,
    /// Clip of the angle error per axis, rad (module doc). Ours: 0.1 rad (a slew rate of
    /// 0.75 rad/s with our `k2`); infinite reproduces the bare eq (23).
    #[cfg_attr(feature = "serde", serde(with = "crate::serde_float"))]
    pub max_angle_error_rad: f32,
}

impl AttitudeGains {
    /// The values printed in the paper (`k1 = 3`, `k2 = 960`). Unusable; see the module doc.
    pub const PRINTED: Self = Self {
        k1_nm_rad: Vec3::new(3.0, 3.0, 3.0),
        k2_s: Vec3::new(960.0, 960.0, 960.0),
        max_angle_error_rad: f32::INFINITY,
    };

    /// Gains for a response of natural frequency `omega_n_rad_s` and damping `zeta` on a body of
    /// principal inertia `inertia_kg_m2`.
    pub fn from_response(inertia_kg_m2: &Vec3, omega_n_rad_s: f32, zeta: f32) -> Self {
        Self {
            k1_nm_rad: inertia_kg_m2 * (omega_n_rad_s * omega_n_rad_s),
            k2_s: Vec3::repeat(2.0 * zeta / omega_n_rad_s),
            max_angle_error_rad: RMAX_MAX_ANGLE_ERROR_RAD,
        }
    }

    /// Our RMAX gains: `omega_n = 12` rad/s, `zeta = 0.8` for [`RMAX_INERTIA_ESTIMATE_KG_M2`].
    pub fn rmax() -> Self {
        Self::from_response(
            &Vec3::from(RMAX_INERTIA_ESTIMATE_KG_M2),
            RMAX_OMEGA_N_RAD_S,
            RMAX_ZETA,
        )
    }

    /// Check: every gain positive and finite, the angle-error clip positive (infinity is the
    /// bare eq (23)).
    pub fn is_valid(&self) -> bool {
        self.k1_nm_rad
            .iter()
            .chain(self.k2_s.iter())
            .all(|g| *g > 0.0 && g.is_finite())
            && self.max_angle_error_rad > 0.0
    }
}

impl Default for AttitudeGains {
    /// [`AttitudeGains::rmax`].
    fn default() -> Self {
        Self::rmax()
    }
}

/// Wrap an angle to `(-pi, pi]`.
#[inline]
pub fn wrap_pi(a_rad: f32) -> f32 {
    let mut a = libm::remainderf(a_rad, TAU);
    if a <= -PI {
        a += TAU;
    }
    a
}

/// Eq (23), with the error clipped (module doc): the torque (body, N m) from the setpoint and measured ZYX Euler angles (rad) and the
/// body rates (rad/s).
#[inline]
pub fn attitude_torque_body(
    gains: &AttitudeGains,
    setpoint_rpy_rad: &Vec3,
    attitude_rpy_rad: &Vec3,
    omega_body_rad_s: &Vec3,
) -> Vec3 {
    let m = gains.max_angle_error_rad;
    let err = Vec3::new(
        setpoint_rpy_rad.x - attitude_rpy_rad.x,
        setpoint_rpy_rad.y - attitude_rpy_rad.y,
        wrap_pi(setpoint_rpy_rad.z - attitude_rpy_rad.z),
    )
    // `max`/`min`, not `clamp`: an unvalidated clip (NaN, negative) cannot panic here.
    .map(|e| e.max(-m).min(m));
    gains
        .k1_nm_rad
        .component_mul(&(err - gains.k2_s.component_mul(omega_body_rad_s)))
}

/// Natural frequency (rad/s) and damping of one axis of eq (23) with inertia `j_kg_m2`.
pub fn axis_response(j_kg_m2: f32, k1_nm_rad: f32, k2_s: f32) -> (f32, f32) {
    let omega_n = libm::sqrtf(k1_nm_rad / j_kg_m2);
    (omega_n, 0.5 * k2_s * omega_n)
}

/// The slowest time constant (s) of one axis of eq (23), `J s^2 + k1 k2 s + k1 = 0`:
/// `1 / min |Re s|`.
pub fn slowest_time_constant_s(j_kg_m2: f32, k1_nm_rad: f32, k2_s: f32) -> f32 {
    let (a, b, c) = (j_kg_m2, k1_nm_rad * k2_s, k1_nm_rad);
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        2.0 * a / b
    } else {
        // Slow root of an overdamped pair, computed without cancellation: s = -2c / (b + sqrt(disc))
        (b + libm::sqrtf(disc)) / (2.0 * c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn printed_gains_are_unusable() {
        // For every inertia from a model helicopter to far beyond a full-size one,
        // k1 = 3, k2 = 960 gives an overdamped loop with a time constant near 960 s.
        for j in [0.1_f32, 1.0, 11.3, 68.0, 1000.0, 10_000.0] {
            let (_, zeta) = axis_response(j, 3.0, 960.0);
            let tau = slowest_time_constant_s(j, 3.0, 960.0);
            assert!(zeta > 1.0, "J {j}: zeta {zeta}");
            assert!(tau > 900.0, "J {j}: tau {tau} s");
        }
    }

    #[test]
    fn our_gains_settle_in_under_half_a_second_well_damped() {
        let g = AttitudeGains::rmax();
        for (axis, j) in RMAX_INERTIA_ESTIMATE_KG_M2.into_iter().enumerate() {
            let (wn, zeta) = axis_response(j, g.k1_nm_rad[axis], g.k2_s[axis]);
            assert!((wn - 12.0).abs() < 1e-4 && (zeta - 0.8).abs() < 1e-5);
            let settle_2pct = 4.0 / (zeta * wn);
            assert!((0.4..=0.45).contains(&settle_2pct));
            // faster than the flow loop at the skid height, k_P / d = 12.5 rad/s, is not needed:
            // the sweep shows 9 rad/s lands; 12 is that with a 1.33 margin
            assert!(wn > 9.0 * 1.3);
            assert!(
                (slowest_time_constant_s(j, g.k1_nm_rad[axis], g.k2_s[axis]) - 1.0 / (zeta * wn))
                    .abs()
                    < 1e-5
            );
        }
        assert!(g.is_valid() && AttitudeGains::PRINTED.is_valid());
    }

    #[test]
    fn torque_by_hand_and_yaw_wraps() {
        let mut g = AttitudeGains {
            k1_nm_rad: Vec3::new(10.0, 20.0, 30.0),
            k2_s: Vec3::new(0.1, 0.2, 0.3),
            max_angle_error_rad: f32::INFINITY,
        };
        let t = attitude_torque_body(
            &g,
            &Vec3::new(0.1, -0.2, 3.1),
            &Vec3::new(0.0, 0.0, -3.1),
            &Vec3::new(1.0, 0.0, 0.0),
        );
        // roll: 10 (0.1 - 0.1*1) = 0; pitch: 20 (-0.2) = -4; yaw: wrap(6.2) = 6.2 - 2 pi
        assert!(t.x.abs() < 1e-6 && (t.y + 4.0).abs() < 1e-5);
        assert!((t.z - 30.0 * (6.2 - TAU)).abs() < 1e-3);
        // clipped: the pitch error -0.2 counts as -0.1
        g.max_angle_error_rad = 0.1;
        let t = attitude_torque_body(
            &g,
            &Vec3::new(0.0, -0.2, 0.0),
            &Vec3::zeros(),
            &Vec3::zeros(),
        );
        assert!((t.y + 2.0).abs() < 1e-6);
        assert!((wrap_pi(PI) - PI).abs() < 1e-6 && (wrap_pi(-PI) - PI).abs() < 1e-6);
        assert!((wrap_pi(7.0) - (7.0 - TAU)).abs() < 1e-6);
    }
}

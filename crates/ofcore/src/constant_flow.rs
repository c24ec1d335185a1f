//! The constant-flow mode of the flight test, eq (29), and its vertical hold.
//!
//! ```text
//! u_x = m k_P (w_x + alpha)                                                 (29)
//! u_y = m k_P (w_y + k_I int w_y dt)
//! ```
//!
//! At equilibrium `w_x = -alpha`: the vehicle flies north at `v_x = alpha d` (3 m/s at 20 m for
//! the paper's `alpha = 0.15` 1/s). `int w_y dt` is about `-y/d`: the integral pulls a lateral
//! drift back. It is clamped to `+-max_integral` (anti-windup).
//!
//! The paper holds the altitude with "a control law using GPS data" that it does not give. Ours:
//! `u_z = -m (g + k_h (h_ref - h) - k_v v_up)` with `v_up = w_z h` (flat ground: `w_z = -v_z / d`,
//! `d = h`), when a height is measured. Without one, the vertical falls back to the flow damping
//! of eq (9), `u_z = -m g + m k_P w_z`, which holds the vertical speed at zero.

use crate::Vec3;

/// Parameters of the constant-flow mode.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct ConstantFlowParams {
    /// `alpha`, the flow order on x, 1/s. Paper: 0.15.
    pub flow_ref_x_1_s: f32,
    /// `k_I` of the lateral integral, 1/s. Paper: not given; we use the tracking `k_I'` 0.25.
    pub k_i_1_s: f32,
    /// Clamp of `int w_y dt`, dimensionless (about a lateral offset over the height). Ours: 1.
    pub max_integral: f32,
    /// Height reference, m above ground. Paper: 20 (`xi(0) = (0, 0, -20)`).
    pub height_ref_m: f32,
    /// `k_h`, vertical stiffness, 1/s^2. Ours: 0.25 (`omega_n = 0.5` rad/s).
    pub k_h_1_s2: f32,
    /// `k_v`, vertical damping, 1/s. Ours: 0.7 (`zeta = 0.7` with `k_h`).
    pub k_v_1_s: f32,
}

/// cbindgen:ignore
impl ConstantFlowParams {
    /// The flight test of Sec. VI.
    pub const PAPER: Self = Self {
        flow_ref_x_1_s: 0.15,
        k_i_1_s: 0.25,
        max_integral: 1.0,
        height_ref_m: 20.0,
        k_h_1_s2: 0.25,
        k_v_1_s: 0.7,
    };

    /// Check that every number is finite and the gains non-negative.
    pub fn is_valid(&self) -> bool {
        self.flow_ref_x_1_s.is_finite()
            && self.k_i_1_s >= 0.0
            && self.k_i_1_s.is_finite()
            && self.max_integral >= 0.0
            && self.max_integral.is_finite()
            && self.height_ref_m > 0.0
            && self.height_ref_m.is_finite()
            && self.k_h_1_s2 >= 0.0
            && self.k_h_1_s2.is_finite()
            && self.k_v_1_s >= 0.0
            && self.k_v_1_s.is_finite()
    }
}

impl Default for ConstantFlowParams {
    /// [`ConstantFlowParams::PAPER`].
    fn default() -> Self {
        Self::PAPER
    }
}

/// The constant-flow law with its state, the lateral integral.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstantFlow {
    params: ConstantFlowParams,
    mass_kg: f32,
    gravity_m_s2: f32,
    k_p_m_s: f32,
    integral_w_y: f32,
}

impl ConstantFlow {
    /// The law for a vehicle of `mass_kg` under `gravity_m_s2`, with the tracking gain `k_P`.
    pub const fn new(
        params: ConstantFlowParams,
        mass_kg: f32,
        gravity_m_s2: f32,
        k_p_m_s: f32,
    ) -> Self {
        Self {
            params,
            mass_kg,
            gravity_m_s2,
            k_p_m_s,
            integral_w_y: 0.0,
        }
    }

    /// `int w_y dt`, dimensionless.
    pub fn integral_w_y(&self) -> f32 {
        self.integral_w_y
    }

    /// Eq (29) and the vertical hold: the force (NED, N). `height_m` is the measured height above
    /// ground, if any. A `dt_s` that is not a positive finite number does not integrate.
    pub fn update(&mut self, w_ned_1_s: &Vec3, height_m: Option<f32>, dt_s: f32) -> Vec3 {
        let (params, mass_kg, gravity_m_s2, k_p_m_s) =
            (&self.params, self.mass_kg, self.gravity_m_s2, self.k_p_m_s);
        if dt_s > 0.0 && dt_s.is_finite() {
            // `max`/`min`, not `clamp`: an unvalidated bound (NaN, negative) cannot panic here.
            self.integral_w_y = (self.integral_w_y + w_ned_1_s.y * dt_s)
                .max(-params.max_integral)
                .min(params.max_integral);
        }
        let u_x = mass_kg * k_p_m_s * (w_ned_1_s.x + params.flow_ref_x_1_s);
        let u_y = mass_kg * k_p_m_s * (w_ned_1_s.y + params.k_i_1_s * self.integral_w_y);
        let u_z = match height_m {
            Some(h) => {
                let v_up = w_ned_1_s.z * h;
                -mass_kg
                    * (gravity_m_s2 + params.k_h_1_s2 * (params.height_ref_m - h)
                        - params.k_v_1_s * v_up)
            }
            None => -mass_kg * gravity_m_s2 + mass_kg * k_p_m_s * w_ned_1_s.z,
        };
        Vec3::new(u_x, u_y, u_z)
    }

    /// Clear the integral.
    pub fn reset(&mut self) {
        self.integral_w_y = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equilibrium_is_w_x_minus_alpha() {
        let p = ConstantFlowParams::PAPER;
        let mut cf = ConstantFlow::new(p, 94.0, 9.81, 2.5);
        // At w_x = -alpha, at the reference height, no lateral drift: u = (0, 0, -m g)
        let u = cf.update(&Vec3::new(-0.15, 0.0, 0.0), Some(20.0), 0.01);
        assert!(u.x.abs() < 1e-4 && u.y.abs() < 1e-6 && (u.z + 94.0 * 9.81).abs() < 1e-3);
        // Slower than the order (w_x = -0.1): pushes north
        let u = cf.update(&Vec3::new(-0.1, 0.0, 0.0), Some(20.0), 0.01);
        assert!((u.x - 94.0 * 2.5 * 0.05).abs() < 1e-3);
    }

    #[test]
    fn vertical_hold_and_lateral_integral() {
        let p = ConstantFlowParams::PAPER;
        let mut cf = ConstantFlow::new(p, 1.0, 9.81, 2.5);
        // 2 m low, not moving vertically: pushes up by m k_h 2
        let u = cf.update(&Vec3::new(-0.15, 0.0, 0.0), Some(18.0), 0.01);
        assert!((u.z + 9.81 + 0.5).abs() < 1e-5);
        // Climbing at 1 m/s at 20 m: w_z = 0.05, damping pulls down by k_v * 1
        let u = cf.update(&Vec3::new(-0.15, 0.0, 0.05), Some(20.0), 0.01);
        assert!((u.z + 9.81 - 0.7).abs() < 1e-5);
        // No height: flow damping of eq (9)
        let u = cf.update(&Vec3::new(0.0, 0.0, 0.05), None, 0.01);
        assert!((u.z + 9.81 - 0.125).abs() < 1e-5);
        // Lateral drift east (w_y < 0) integrates and saturates at -1
        cf.reset();
        for _ in 0..1000 {
            cf.update(&Vec3::new(0.0, -0.5, 0.0), None, 0.01);
        }
        assert_eq!(cf.integral_w_y(), -1.0);
        assert!(p.is_valid());
    }
}

//! Target tracking, eq (9): `u = -m g e_z + m k_P (w + k_I R p)`.
//!
//! `w = -v/d` is the translational flow (NED, 1/s), `R p` the unit vector from the vehicle to the
//! target (NED). The closed loop on the translational dynamics (2) is
//! `v_dot = k_P (-v/d + k_I R p)`: from rest, the vehicle flies a straight line of constant
//! slope to the target and slows down as `d` shrinks. `k_P` is in m/s, `k_I` in 1/s.

use crate::{e_z, Vec3};

/// Eq (9): the force `u` (NED, N) that tracks the target.
///
/// `target_dir_ned` must be a unit vector (`R p`). The caller validates its inputs; this is
/// the bare law.
#[inline]
pub fn tracking_force_ned(
    mass_kg: f32,
    gravity_m_s2: f32,
    k_p_m_s: f32,
    k_i_1_s: f32,
    w_ned_1_s: &Vec3,
    target_dir_ned: &Vec3,
) -> Vec3 {
    -e_z() * (mass_kg * gravity_m_s2) + (w_ned_1_s + target_dir_ned * k_i_1_s) * (mass_kg * k_p_m_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_at_rest_over_the_target() {
        // No flow, target straight below: thrust = weight plus the pull k_P k_I down.
        let u = tracking_force_ned(94.0, 9.81, 2.5, 0.25, &Vec3::zeros(), &Vec3::z());
        assert!((u - Vec3::new(0.0, 0.0, -94.0 * 9.81 + 94.0 * 2.5 * 0.25)).norm() < 1e-3);
    }

    #[test]
    fn flow_term_brakes() {
        // Moving north at 4 m/s, 10 m up: w = (-0.4, 0, 0), so the force points south.
        let u = tracking_force_ned(1.0, 9.81, 2.5, 0.0, &Vec3::new(-0.4, 0.0, 0.0), &Vec3::z());
        assert!((u.x + 1.0).abs() < 1e-6);
        assert!((u.z + 9.81).abs() < 1e-6);
    }
}

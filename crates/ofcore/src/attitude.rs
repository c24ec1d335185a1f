//! The vehicle attitude: body (FRD) to NED, as a validated unit quaternion.
//!
//! ZYX Euler angles: `R = Rz(yaw) Ry(pitch) Rx(roll)`, the convention of eq (22)-(23).

use crate::{Mat3, Vec3};
use core::fmt;
use nalgebra::{Quaternion, Rotation3, UnitQuaternion};

/// Why an attitude was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AttitudeError {
    /// A component is NaN or infinite.
    NonFinite,
    /// The quaternion norm is not within 1 % of one, or the matrix is not a rotation within 1e-3.
    NotNormalised,
}

impl fmt::Display for AttitudeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite => f.write_str("attitude has a NaN or infinite component"),
            Self::NotNormalised => f.write_str("attitude is not a unit quaternion / rotation"),
        }
    }
}

impl core::error::Error for AttitudeError {}

/// A body-to-NED attitude (`v_ned = R v_body`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attitude {
    q_body_to_ned: UnitQuaternion<f32>,
}

impl Attitude {
    /// Level, heading north.
    pub fn level() -> Self {
        Self {
            q_body_to_ned: UnitQuaternion::identity(),
        }
    }

    /// From a quaternion `[w, x, y, z]` (Hamilton, body to NED). Its norm must be within 1 % of
    /// one; it is then renormalised.
    pub fn from_wxyz(wxyz: [f32; 4]) -> Result<Self, AttitudeError> {
        let [w, x, y, z] = wxyz;
        if !(w.is_finite() && x.is_finite() && y.is_finite() && z.is_finite()) {
            return Err(AttitudeError::NonFinite);
        }
        let q = Quaternion::new(w, x, y, z);
        let n = q.norm();
        if !(0.99..=1.01).contains(&n) {
            return Err(AttitudeError::NotNormalised);
        }
        Ok(Self {
            q_body_to_ned: UnitQuaternion::new_normalize(q),
        })
    }

    /// From ZYX Euler angles in radians. Any finite angles are accepted.
    pub fn from_euler_rad(
        roll_rad: f32,
        pitch_rad: f32,
        yaw_rad: f32,
    ) -> Result<Self, AttitudeError> {
        if !(roll_rad.is_finite() && pitch_rad.is_finite() && yaw_rad.is_finite()) {
            return Err(AttitudeError::NonFinite);
        }
        Ok(Self {
            q_body_to_ned: UnitQuaternion::from_euler_angles(roll_rad, pitch_rad, yaw_rad),
        })
    }

    /// From a body-to-NED rotation matrix; it must be orthonormal within 1e-3 (max abs entry of
    /// `R^T R - I`) with determinant near +1.
    pub fn from_matrix(r_body_to_ned: &Mat3) -> Result<Self, AttitudeError> {
        if !crate::all_finite(r_body_to_ned) {
            return Err(AttitudeError::NonFinite);
        }
        let err = (r_body_to_ned.transpose() * r_body_to_ned - Mat3::identity()).amax();
        if err > 1e-3 || r_body_to_ned.determinant() < 0.0 {
            return Err(AttitudeError::NotNormalised);
        }
        let rot = Rotation3::from_matrix_unchecked(*r_body_to_ned);
        Ok(Self {
            q_body_to_ned: UnitQuaternion::from_rotation_matrix(&rot),
        })
    }

    /// The quaternion `[w, x, y, z]`.
    pub fn wxyz(&self) -> [f32; 4] {
        let q = self.q_body_to_ned.quaternion();
        [q.w, q.i, q.j, q.k]
    }

    /// The unit quaternion, body to NED.
    pub fn quaternion(&self) -> &UnitQuaternion<f32> {
        &self.q_body_to_ned
    }

    /// `R`, body to NED.
    #[inline]
    pub fn r_body_to_ned(&self) -> Mat3 {
        self.q_body_to_ned.to_rotation_matrix().into_inner()
    }

    /// ZYX Euler angles `(roll, pitch, yaw)` in radians.
    #[inline]
    pub fn euler_rad(&self) -> (f32, f32, f32) {
        self.q_body_to_ned.euler_angles()
    }

    /// `eta` of eq (4) for flat ground: the unit normal of the ground in the body frame, pointing
    /// from the camera towards the ground, `eta_body = R^T e_z`.
    #[inline]
    pub fn ground_normal_body(&self) -> Vec3 {
        self.q_body_to_ned.inverse_transform_vector(&crate::e_z())
    }

    /// Rotate a body vector into NED.
    pub fn body_to_ned(&self, v_body: &Vec3) -> Vec3 {
        self.q_body_to_ned.transform_vector(v_body)
    }

    /// Rotate a NED vector into the body frame.
    pub fn ned_to_body(&self, v_ned: &Vec3) -> Vec3 {
        self.q_body_to_ned.inverse_transform_vector(v_ned)
    }
}

impl Default for Attitude {
    fn default() -> Self {
        Self::level()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_round_trip_and_zyx_order() {
        // GIVEN roll 0.1, pitch -0.2, yaw 0.3
        let a = Attitude::from_euler_rad(0.1, -0.2, 0.3).unwrap();
        let (r, p, y) = a.euler_rad();
        assert!((r - 0.1).abs() < 1e-6 && (p + 0.2).abs() < 1e-6 && (y - 0.3).abs() < 1e-6);
        // R = Rz(yaw) Ry(pitch) Rx(roll)
        let rz = Rotation3::from_axis_angle(&Vec3::z_axis(), 0.3);
        let ry = Rotation3::from_axis_angle(&Vec3::y_axis(), -0.2);
        let rx = Rotation3::from_axis_angle(&Vec3::x_axis(), 0.1);
        let expected = (rz * ry * rx).into_inner();
        assert!((a.r_body_to_ned() - expected).amax() < 1e-6);
    }

    #[test]
    fn pitch_up_tilts_the_ground_normal_forward() {
        // Nose up by 0.2 rad: the ground, seen from the body, lies towards -x_b (behind).
        let a = Attitude::from_euler_rad(0.0, 0.2, 0.0).unwrap();
        let eta = a.ground_normal_body();
        assert!((eta.x + libm::sinf(0.2)).abs() < 1e-6);
        assert!((eta.z - libm::cosf(0.2)).abs() < 1e-6);
    }

    #[test]
    fn refuses_bad_input() {
        assert_eq!(
            Attitude::from_wxyz([f32::NAN, 0.0, 0.0, 0.0]),
            Err(AttitudeError::NonFinite)
        );
        assert_eq!(
            Attitude::from_wxyz([2.0, 0.0, 0.0, 0.0]),
            Err(AttitudeError::NotNormalised)
        );
        assert_eq!(
            Attitude::from_wxyz([0.0; 4]),
            Err(AttitudeError::NotNormalised)
        );
        assert_eq!(
            Attitude::from_matrix(&(Mat3::identity() * 2.0)),
            Err(AttitudeError::NotNormalised)
        );
        assert_eq!(
            Attitude::from_matrix(&(-Mat3::identity())),
            Err(AttitudeError::NotNormalised)
        );
        assert!(Attitude::from_euler_rad(0.0, f32::INFINITY, 0.0).is_err());
    }
}

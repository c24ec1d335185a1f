//! Spherical image and translational optical flow, eq (3)-(7).
//!
//! * (3) projection on the unit sphere: `p = P / |P|`.
//! * (4) distance to a plane of unit normal `eta` (body frame, pointing from the camera towards
//!   the surface): `d = <P, eta> = |P| <p, eta>`.
//! * (6) `q = sum p_i`, and `Q = sum (I - p_i p_i^T) <p_i, eta>` over points of one plane.
//! * (7) for points fixed in the inertial frame, `q_dot = -Omega x q - Q R^T v / d`, hence
//! * (5) `w = -v / d = R Q^-1 (q_dot + Omega x q)`.
//!
//! Derivation of (7) in our frames: a fixed point seen from the body is `P = R^T (P_ned - xi)`,
//! so `P_dot = -Omega x P - V` with `V = R^T v`; then
//! `p_dot = (I - p p^T) P_dot / |P| = -Omega x p - (I - p p^T) V / |P|`, and `|P| = d / <p, eta>`.
//! Summing over the points gives (7). The paper's printed form agrees with this.
//!
//! `Q` is singular when the points are too few or degenerate (all on the optical axis, say):
//! [`SphericalFlowError::SingularQ`] is returned, never a NaN.

use crate::{all_finite, Mat3, Vec3};
use core::fmt;

/// Smallest accepted `det(Q) / (tr(Q)/3)^3`. That ratio is 1 for `Q` proportional to the
/// identity and 0 for a singular `Q`; below this bound an `f32` solve loses most of its digits.
/// Chosen here (not from the paper) so that a 60 degree field of view with a handful of points
/// passes and points bunched on the optical axis do not.
pub const MIN_Q_CONDITION: f32 = 1e-5;

/// Errors of the spherical-flow laws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SphericalFlowError {
    /// An input is NaN or infinite.
    NonFinite,
    /// A point is at the camera centre (`|P| = 0`): it has no bearing.
    ZeroDistance,
    /// The surface normal is zero or not finite.
    BadNormal,
    /// Fewer than three usable points (on the sphere, in front of the surface).
    TooFewPoints,
    /// `Q` is singular or too badly conditioned to invert in `f32`.
    SingularQ,
    /// `dt` is not a positive finite number.
    BadTimeStep,
    /// The two point sets of a track differ in length.
    LengthMismatch,
}

impl fmt::Display for SphericalFlowError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NonFinite => "input has a NaN or infinite component",
            Self::ZeroDistance => "point at zero distance has no bearing",
            Self::BadNormal => "surface normal is zero or not finite",
            Self::TooFewPoints => "fewer than three usable image points",
            Self::SingularQ => "Q is singular: points too few or degenerate",
            Self::BadTimeStep => "time step is not a positive finite number",
            Self::LengthMismatch => "point sets differ in length",
        })
    }
}

impl core::error::Error for SphericalFlowError {}

/// Eq (3): the bearing of a point `P` (body frame) on the unit sphere.
pub fn project(p_body_m: &Vec3) -> Result<Vec3, SphericalFlowError> {
    if !all_finite(p_body_m) {
        return Err(SphericalFlowError::NonFinite);
    }
    let n = p_body_m.norm();
    if !(n > f32::MIN_POSITIVE && n.is_finite()) {
        return Err(SphericalFlowError::ZeroDistance);
    }
    Ok(p_body_m / n)
}

/// Eq (4): distance from the camera to the plane through `P` of unit normal `eta_body`,
/// `d = <P, eta>`. Positive when the camera is on the side `eta` points away from.
pub fn distance_to_plane(p_body_m: &Vec3, eta_body: &Vec3) -> Result<f32, SphericalFlowError> {
    let eta = unit_normal(eta_body)?;
    if !all_finite(p_body_m) {
        return Err(SphericalFlowError::NonFinite);
    }
    Ok(p_body_m.dot(&eta))
}

/// `q` and `Q` of eq (6)-(7) for one set of bearings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointSetMoments {
    /// `q = sum p_i` (body frame).
    pub q_body: Vec3,
    /// `Q = sum (I - p_i p_i^T) <p_i, eta>` (body frame).
    pub q_matrix_body: Mat3,
    /// Points used.
    pub used: usize,
    /// Points skipped: not finite, zero, or not in front of the surface (`<p, eta> <= 0`).
    pub rejected: usize,
}

fn unit_normal(eta_body: &Vec3) -> Result<Vec3, SphericalFlowError> {
    if !all_finite(eta_body) {
        return Err(SphericalFlowError::BadNormal);
    }
    let n = eta_body.norm();
    if !(n > 1e-6 && n.is_finite()) {
        return Err(SphericalFlowError::BadNormal);
    }
    Ok(eta_body / n)
}

/// A bearing made unit, or `None` when it cannot be a point of the surface.
fn usable_bearing(p: &Vec3, eta: &Vec3) -> Option<(Vec3, f32)> {
    let p = project(p).ok()?;
    let c = p.dot(eta);
    (c > 0.0).then_some((p, c))
}

/// Eq (6)-(7): `q` and `Q` from bearings of points of the plane of normal `eta_body`.
///
/// The bearings need not be unit: each is projected on the sphere (eq (3)). Points that are
/// not finite, zero, or behind the surface (`<p, eta> <= 0`) are skipped and counted.
pub fn point_set_moments(
    bearings_body: &[Vec3],
    eta_body: &Vec3,
) -> Result<PointSetMoments, SphericalFlowError> {
    let eta = unit_normal(eta_body)?;
    let mut m = PointSetMoments {
        q_body: Vec3::zeros(),
        q_matrix_body: Mat3::zeros(),
        used: 0,
        rejected: 0,
    };
    for b in bearings_body {
        match usable_bearing(b, &eta) {
            Some((p, c)) => {
                m.q_body += p;
                m.q_matrix_body += (Mat3::identity() - p * p.transpose()) * c;
                m.used += 1;
            }
            None => m.rejected += 1,
        }
    }
    if m.used < 3 {
        return Err(SphericalFlowError::TooFewPoints);
    }
    Ok(m)
}

fn checked_inverse(q_matrix: &Mat3) -> Result<Mat3, SphericalFlowError> {
    if !all_finite(q_matrix) {
        return Err(SphericalFlowError::NonFinite);
    }
    let tr = q_matrix.trace();
    if !(tr > 0.0 && tr.is_finite()) {
        return Err(SphericalFlowError::SingularQ);
    }
    let scale = tr / 3.0;
    let normalised = q_matrix / scale;
    if !(normalised.determinant() > MIN_Q_CONDITION) {
        return Err(SphericalFlowError::SingularQ);
    }
    let inv = normalised
        .try_inverse()
        .ok_or(SphericalFlowError::SingularQ)?
        / scale;
    if all_finite(&inv) {
        Ok(inv)
    } else {
        Err(SphericalFlowError::SingularQ)
    }
}

/// Eq (5): `w = -v/d = R Q^-1 (q_dot + Omega x q)` in NED (1/s).
///
/// `q_body`, `q_dot_body` (1/s) and `q_matrix_body` as in eq (6)-(7); `omega_body_rad_s` the body
/// rate; `r_body_to_ned` the attitude.
pub fn translational_flow(
    q_body: &Vec3,
    q_dot_body_1_s: &Vec3,
    q_matrix_body: &Mat3,
    omega_body_rad_s: &Vec3,
    r_body_to_ned: &Mat3,
) -> Result<Vec3, SphericalFlowError> {
    if !(all_finite(q_body)
        && all_finite(q_dot_body_1_s)
        && all_finite(omega_body_rad_s)
        && all_finite(r_body_to_ned))
    {
        return Err(SphericalFlowError::NonFinite);
    }
    let q_inv = checked_inverse(q_matrix_body)?;
    let w = r_body_to_ned * (q_inv * (q_dot_body_1_s + omega_body_rad_s.cross(q_body)));
    if all_finite(&w) {
        Ok(w)
    } else {
        Err(SphericalFlowError::NonFinite)
    }
}

/// Eq (5)-(7) from the same points tracked over two consecutive images `dt_s` apart.
///
/// `prev_body[i]` and `curr_body[i]` are the bearings of one point at the two times. A pair is
/// skipped if either bearing is unusable. `q_dot` is the finite difference of `q`; `q` and `Q`
/// are taken at the midpoint (the mean of their values at both ends), which makes the estimate
/// exact to first order in `dt`. `eta_body`, `omega_body_rad_s` and `r_body_to_ned` are the
/// values at the midpoint too.
pub fn translational_flow_from_tracks(
    prev_body: &[Vec3],
    curr_body: &[Vec3],
    dt_s: f32,
    eta_body: &Vec3,
    omega_body_rad_s: &Vec3,
    r_body_to_ned: &Mat3,
) -> Result<Vec3, SphericalFlowError> {
    if !(dt_s > 0.0 && dt_s.is_finite()) {
        return Err(SphericalFlowError::BadTimeStep);
    }
    if prev_body.len() != curr_body.len() {
        return Err(SphericalFlowError::LengthMismatch);
    }
    let eta = unit_normal(eta_body)?;
    let mut q_prev = Vec3::zeros();
    let mut q_curr = Vec3::zeros();
    let mut q_matrix = Mat3::zeros();
    let mut used = 0usize;
    for (a, b) in prev_body.iter().zip(curr_body) {
        if let (Some((pa, ca)), Some((pb, cb))) = (usable_bearing(a, &eta), usable_bearing(b, &eta))
        {
            q_prev += pa;
            q_curr += pb;
            q_matrix += ((Mat3::identity() - pa * pa.transpose()) * ca
                + (Mat3::identity() - pb * pb.transpose()) * cb)
                * 0.5;
            used += 1;
        }
    }
    if used < 3 {
        return Err(SphericalFlowError::TooFewPoints);
    }
    let q_dot = (q_curr - q_prev) / dt_s;
    let q_mid = (q_curr + q_prev) * 0.5;
    translational_flow(&q_mid, &q_dot, &q_matrix, omega_body_rad_s, r_body_to_ned)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_and_distance_by_hand() {
        // GIVEN a point 3 m ahead and 4 m below, on a plane 4 m below (level camera)
        let p = Vec3::new(3.0, 0.0, 4.0);
        let eta = Vec3::z();
        let b = project(&p).unwrap();
        assert!((b - Vec3::new(0.6, 0.0, 0.8)).norm() < 1e-6);
        // (4): d = <P, eta> = |P| <p, eta> = 5 * 0.8
        assert!((distance_to_plane(&p, &eta).unwrap() - 4.0).abs() < 1e-6);
        assert!((p.norm() * b.dot(&eta) - 4.0).abs() < 1e-6);
        assert_eq!(
            project(&Vec3::zeros()),
            Err(SphericalFlowError::ZeroDistance)
        );
        assert_eq!(
            project(&Vec3::new(f32::NAN, 0.0, 1.0)),
            Err(SphericalFlowError::NonFinite)
        );
        assert_eq!(
            distance_to_plane(&p, &Vec3::zeros()),
            Err(SphericalFlowError::BadNormal)
        );
    }

    #[test]
    fn q_matrix_of_a_symmetric_cross_by_hand() {
        // Four bearings at 45 deg off-axis towards +x, -x, +y, -y, plus the axis itself.
        let s = core::f32::consts::FRAC_1_SQRT_2;
        let pts = [
            Vec3::new(s, 0.0, s),
            Vec3::new(-s, 0.0, s),
            Vec3::new(0.0, s, s),
            Vec3::new(0.0, -s, s),
            Vec3::new(0.0, 0.0, 1.0),
        ];
        let m = point_set_moments(&pts, &Vec3::z()).unwrap();
        // q = (0, 0, 4 s + 1)
        assert!((m.q_body - Vec3::new(0.0, 0.0, 4.0 * s + 1.0)).norm() < 1e-6);
        // Each off-axis point: (I - p p^T) s. Sum: xx = s(1 - 1/2)*2 + s*2 + 1 = 3 s + 1,
        // zz = 4 s (1 - 1/2) = 2 s, off-diagonals cancel.
        let q = m.q_matrix_body;
        assert!((q[(0, 0)] - (3.0 * s + 1.0)).abs() < 1e-5);
        assert!((q[(1, 1)] - (3.0 * s + 1.0)).abs() < 1e-5);
        assert!((q[(2, 2)] - 2.0 * s).abs() < 1e-5);
        assert!(q[(0, 1)].abs() < 1e-6 && q[(0, 2)].abs() < 1e-6 && q[(1, 2)].abs() < 1e-6);
    }

    #[test]
    fn singular_q_is_an_error_not_a_nan() {
        // All points on the optical axis: Q = n diag(1, 1, 0).
        let pts = [Vec3::z(); 10];
        let m = point_set_moments(&pts, &Vec3::z()).unwrap();
        let r = translational_flow(
            &m.q_body,
            &Vec3::zeros(),
            &m.q_matrix_body,
            &Vec3::zeros(),
            &Mat3::identity(),
        );
        assert_eq!(r, Err(SphericalFlowError::SingularQ));
        // Too few points, points behind the surface
        assert_eq!(
            point_set_moments(&[Vec3::z(), Vec3::x()], &Vec3::z()),
            Err(SphericalFlowError::TooFewPoints)
        );
        let behind = [-Vec3::z(); 5];
        assert_eq!(
            point_set_moments(&behind, &Vec3::z()),
            Err(SphericalFlowError::TooFewPoints)
        );
        assert_eq!(
            translational_flow(
                &Vec3::z(),
                &Vec3::zeros(),
                &Mat3::zeros(),
                &Vec3::zeros(),
                &Mat3::identity()
            ),
            Err(SphericalFlowError::SingularQ)
        );
    }

    #[test]
    fn level_descent_by_hand() {
        // GIVEN a level camera 10 m up, descending at 2 m/s, not rotating: w = -v/d = (0, 0, -0.2)
        let d = 10.0_f32;
        let v_ned = Vec3::new(0.0, 0.0, 2.0);
        let pts_ned = [
            Vec3::new(3.0, 0.0, d),
            Vec3::new(-3.0, 1.0, d),
            Vec3::new(0.0, 4.0, d),
            Vec3::new(1.0, -4.0, d),
        ];
        // Exact p_dot for each point: p_dot = -(I - p p^T) V / |P|
        let mut pts = [Vec3::zeros(); 4];
        let mut q_dot = Vec3::zeros();
        for (dst, p_ned) in pts.iter_mut().zip(pts_ned.iter()) {
            let p = p_ned / p_ned.norm();
            *dst = p;
            q_dot -= (Mat3::identity() - p * p.transpose()) * v_ned / p_ned.norm();
        }
        let m = point_set_moments(&pts, &Vec3::z()).unwrap();
        let w = translational_flow(
            &m.q_body,
            &q_dot,
            &m.q_matrix_body,
            &Vec3::zeros(),
            &Mat3::identity(),
        )
        .unwrap();
        assert!((w - Vec3::new(0.0, 0.0, -0.2)).norm() < 1e-5, "w = {w:?}");
    }

    #[test]
    fn tracks_refuse_bad_input() {
        let a = [Vec3::z(); 3];
        let r = Mat3::identity();
        let z = Vec3::zeros();
        assert_eq!(
            translational_flow_from_tracks(&a, &a, 0.0, &Vec3::z(), &z, &r),
            Err(SphericalFlowError::BadTimeStep)
        );
        assert_eq!(
            translational_flow_from_tracks(&a, &a[..2], 0.1, &Vec3::z(), &z, &r),
            Err(SphericalFlowError::LengthMismatch)
        );
        assert_eq!(
            translational_flow_from_tracks(
                &a,
                &a,
                0.1,
                &Vec3::z(),
                &Vec3::new(f32::NAN, 0.0, 0.0),
                &r
            ),
            Err(SphericalFlowError::NonFinite)
        );
    }
}

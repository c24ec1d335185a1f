//! An obstacle's bearing and translational flow from the affine displacement of its own image
//! region: the measurement eq (10)-(12) need, `p_o` and `w_o = -v / d_o`, from frames.
//!
//! ## Derivation (ours: the paper takes `p_o` and `w_o` as given)
//!
//! Eq (28) turns the affine displacement of the section around the optical axis into the
//! translational flow of the surface seen there. An obstacle is seen off the axis, at pixel
//! `c = (u, v)` from the principal point, bearing `p = (u, v, f) / |(u, v, f)|` in the body
//! frame. Turn a virtual camera to it: axes `z_v = p`, `x_v` the body x axis made orthogonal to
//! `p`, `y_v = z_v x x_v`, `R_v = [x_v y_v z_v]` (virtual to body). A ray `x = (u, v, f)` has
//! virtual pixel `h(x) = f (x_v . x, y_v . x) / (z_v . x)` (a homography of the image: the
//! virtual camera turns with the body), with Jacobian `J(x)`. The displacement
//! `x' = c + A (x - c) + b` about `c` in the image is, about the virtual camera's axis
//! (`h(c) = 0`), to first order in the region's size but exactly in its motion,
//!
//! ```text
//! b_v = h(c + b),   A_v = J(c + b) A J(c)^-1
//! ```
//!
//! (the Jacobian changes across a displacement of a few pixels off the axis by a fraction of a
//! per cent, which is a divergence error of that over `dt`: not negligible).
//!
//! and eq (28) applies in the virtual camera, with its rates `Omega_v = R_v^T Omega` and the
//! surface taken facing it (`n = e_z`, the region's own depth `Z` along `p`):
//!
//! ```text
//! w_v = ( b_v,x / (f dt) + Omega_v,y,  b_v,y / (f dt) - Omega_v,x,  (1 - (A_v,11 + A_v,22) / 2) / dt )
//! w_o = R R_v w_v = -v / Z      (NED)
//! ```
//!
//! The component along the bearing is what eq (12)'s `gamma` integrates:
//! `p_o^T R^T w_o = d_o_dot / Z`. For a sphere of radius `r` whose centre is `d_o` away, the
//! features of the region lie on its near cap, `Z` between `d_o - r` and `d_o`: the rate is that
//! much larger than `d_o_dot / d_o`, and `gamma` reaches the sphere of influence early (a
//! conservative bias). Quadratic terms are dropped, as in eq (28): the region should span a few
//! degrees.

use crate::affine_flow::AffineDisplacement;
use crate::obstacle_avoidance::ObstacleMeasurement;
use crate::{all_finite, Attitude, Mat2, Vec2, Vec3};
use core::fmt;

/// The image region of an obstacle in two consecutive frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleRegion {
    /// The region's centre in the first frame, pixels from the principal point.
    pub centre_px: Vec2,
    /// Its affine displacement to the second frame, about `centre_px` (eq (24) with the origin
    /// at the centre).
    pub displacement: AffineDisplacement,
}

/// Errors of [`obstacle_from_region`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObstacleFlowError {
    /// The region, the rates or the attitude hold a NaN or infinity.
    NonFinite,
    /// `dt` is not a positive finite number.
    BadTimeStep,
    /// The focal length is not a positive finite number.
    BadFocalLength,
    /// The displacement's Jacobian is singular (the region looks along the body x axis).
    Degenerate,
}

impl fmt::Display for ObstacleFlowError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NonFinite => "obstacle region, rates or attitude not finite",
            Self::BadTimeStep => "frame interval is not a positive finite number",
            Self::BadFocalLength => "focal length is not a positive finite number",
            Self::Degenerate => "the region's bearing is along the body x axis",
        })
    }
}

impl core::error::Error for ObstacleFlowError {}

/// The virtual camera turned to bearing `p` (unit, body): its x and y axes in the body frame.
fn virtual_axes(p: &Vec3) -> Option<(Vec3, Vec3)> {
    let x = Vec3::x() - p * p.x;
    let n = x.norm();
    if !(n > 1e-6) {
        return None;
    }
    let x_v = x / n;
    Some((x_v, p.cross(&x_v)))
}

/// The virtual camera turned to a bearing: its axes in the body frame.
struct Virtual {
    x_v: Vec3,
    y_v: Vec3,
    p: Vec3,
    f_px: f32,
}

impl Virtual {
    /// `h(x)`: the virtual pixel of image pixel `x`, if in front of the virtual camera.
    fn project(&self, x: &Vec2) -> Option<Vec2> {
        let r = Vec3::new(x.x, x.y, self.f_px);
        let z = self.p.dot(&r);
        (z > 1e-6).then(|| Vec2::new(self.x_v.dot(&r), self.y_v.dot(&r)) * (self.f_px / z))
    }

    /// The Jacobian of `h` at `x`: `d h_i / d x_k = f (a_i,k z - (a_i . r) p_k) / z^2` with
    /// `a_i` the virtual axes.
    fn jacobian(&self, x: &Vec2) -> Mat2 {
        let r = Vec3::new(x.x, x.y, self.f_px);
        let z = self.p.dot(&r);
        let k = self.f_px / (z * z);
        let (ax, ay) = (self.x_v.dot(&r), self.y_v.dot(&r));
        Mat2::new(
            k * (self.x_v.x * z - ax * self.p.x),
            k * (self.x_v.y * z - ax * self.p.y),
            k * (self.y_v.x * z - ay * self.p.x),
            k * (self.y_v.y * z - ay * self.p.y),
        )
    }
}

/// The obstacle measurement (`p_o` in the body frame, `w_o = -v / Z` in NED) from its region's
/// displacement over `dt_s`, the mean body rates over the interval and the attitude, for a
/// lens of `f_px` (module doc).
pub fn obstacle_from_region(
    region: &ObstacleRegion,
    dt_s: f32,
    omega_body_rad_s: &Vec3,
    attitude: &Attitude,
    f_px: f32,
) -> Result<ObstacleMeasurement, ObstacleFlowError> {
    if !(dt_s > 0.0 && dt_s.is_finite()) {
        return Err(ObstacleFlowError::BadTimeStep);
    }
    if !(f_px > 0.0 && f_px.is_finite()) {
        return Err(ObstacleFlowError::BadFocalLength);
    }
    let d = &region.displacement;
    if !(all_finite(&region.centre_px)
        && all_finite(&d.a)
        && all_finite(&d.b_px)
        && all_finite(omega_body_rad_s))
    {
        return Err(ObstacleFlowError::NonFinite);
    }
    let c = region.centre_px;
    let ray = Vec3::new(c.x, c.y, f_px);
    let p = ray / ray.norm();
    let (x_v, y_v) = virtual_axes(&p).ok_or(ObstacleFlowError::Degenerate)?;
    let cam = Virtual { x_v, y_v, p, f_px };
    let moved = c + d.b_px;
    let j_inv = cam
        .jacobian(&c)
        .try_inverse()
        .ok_or(ObstacleFlowError::Degenerate)?;
    let a_v = cam.jacobian(&moved) * d.a * j_inv;
    let b_v = cam.project(&moved).ok_or(ObstacleFlowError::Degenerate)?;
    let omega_v = Vec3::new(
        x_v.dot(omega_body_rad_s),
        y_v.dot(omega_body_rad_s),
        p.dot(omega_body_rad_s),
    );
    let inv_f_dt = 1.0 / (f_px * dt_s);
    let w_v = Vec3::new(
        b_v.x * inv_f_dt + omega_v.y,
        b_v.y * inv_f_dt - omega_v.x,
        (1.0 - 0.5 * (a_v.m11 + a_v.m22)) / dt_s,
    );
    let w_body = x_v * w_v.x + y_v * w_v.y + p * w_v.z;
    let w_ned = attitude.body_to_ned(&w_body);
    if all_finite(&w_ned) {
        Ok(ObstacleMeasurement {
            bearing_body: p,
            w_ned_1_s: w_ned,
        })
    } else {
        Err(ObstacleFlowError::NonFinite)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The displacement of a patch facing the camera along `p`, `z` away, over `dt` while the
    /// camera moves at `v_body` and turns at `omega_body`: projected points fitted by least
    /// squares (as an estimator would), about the patch's centre pixel.
    fn region(p: Vec3, z: f32, v_body: Vec3, omega: Vec3, f: f32, dt: f32) -> ObstacleRegion {
        let (x_v, y_v) = virtual_axes(&p).unwrap();
        let centre = p * z;
        let pix = |q: Vec3| Vec2::new(f * q.x / q.z, f * q.y / q.z);
        let c0 = pix(centre);
        // Points on the patch (0.2 z across), moved by the camera's motion: P' = P - (v + w x P) dt.
        let (mut sxx, mut sxu, mut sxv) = (
            nalgebra::Matrix3::<f32>::zeros(),
            Vec3::zeros(),
            Vec3::zeros(),
        );
        for i in -3..=3 {
            for k in -3..=3 {
                let q = centre + (x_v * i as f32 + y_v * k as f32) * (0.03 * z);
                let q1 = q - (v_body + omega.cross(&q)) * dt;
                let (a, b) = (pix(q) - c0, pix(q1) - c0);
                let basis = Vec3::new(a.x, a.y, 1.0);
                sxx += basis * basis.transpose();
                sxu += basis * b.x;
                sxv += basis * b.y;
            }
        }
        let inv = sxx.try_inverse().unwrap();
        let (cu, cv) = (inv * sxu, inv * sxv);
        ObstacleRegion {
            centre_px: c0,
            displacement: AffineDisplacement {
                a: Mat2::new(cu.x, cu.y, cv.x, cv.y),
                b_px: Vec2::new(cu.z, cv.z),
            },
        }
    }

    #[test]
    fn an_off_axis_patch_gives_minus_v_over_its_distance() {
        let (f, dt, z) = (300.0, 0.04, 8.0);
        let att = Attitude::from_euler_rad(0.1, -0.05, 0.7).unwrap();
        for p in [
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(0.5, -0.3, 1.0).normalize(),
            Vec3::new(-0.8, 0.6, 1.0).normalize(),
        ] {
            let v = Vec3::new(1.5, -0.8, 0.6);
            let m = obstacle_from_region(
                &region(p, z, v, Vec3::zeros(), f, dt),
                dt,
                &Vec3::zeros(),
                &att,
                f,
            )
            .unwrap();
            let want = att.body_to_ned(&(-v / z));
            assert!(
                (m.w_ned_1_s - want).norm() < 0.02,
                "{p:?}: {:?} vs {want:?}",
                m.w_ned_1_s
            );
            assert!((m.bearing_body - p).norm() < 1e-5);
            // The rate gamma integrates: p^T R^T w_o = d_dot / Z = -v . p / Z.
            let rate = p.dot(&att.ned_to_body(&m.w_ned_1_s));
            assert!((rate + v.dot(&p) / z).abs() < 0.02, "{rate}");
        }
    }

    #[test]
    fn a_rotation_alone_gives_no_flow() {
        let (f, dt) = (300.0, 0.04);
        let omega = Vec3::new(0.4, -0.3, 0.5);
        let p = Vec3::new(0.4, 0.3, 1.0).normalize();
        let m = obstacle_from_region(
            &region(p, 6.0, Vec3::zeros(), omega, f, dt),
            dt,
            &omega,
            &Attitude::level(),
            f,
        )
        .unwrap();
        assert!(m.w_ned_1_s.norm() < 0.03, "{:?}", m.w_ned_1_s);
    }

    #[test]
    fn bad_input_is_an_error_not_a_nan() {
        let r = region(Vec3::z(), 5.0, Vec3::x(), Vec3::zeros(), 300.0, 0.04);
        let att = Attitude::level();
        let w = Vec3::zeros();
        assert_eq!(
            obstacle_from_region(&r, 0.0, &w, &att, 300.0),
            Err(ObstacleFlowError::BadTimeStep)
        );
        assert_eq!(
            obstacle_from_region(&r, 0.04, &w, &att, f32::NAN),
            Err(ObstacleFlowError::BadFocalLength)
        );
        let mut bad = r;
        bad.displacement.b_px.x = f32::INFINITY;
        assert_eq!(
            obstacle_from_region(&bad, 0.04, &w, &att, 300.0),
            Err(ObstacleFlowError::NonFinite)
        );
        let mut sideways = r;
        sideways.centre_px = Vec2::new(1e12, 0.0);
        assert!(obstacle_from_region(&sideways, 0.04, &w, &att, 300.0).is_err());
    }
}

//! The height above flat ground from a ground marker of known size: how many camera pixels a
//! metre of the marker spans where it is seen, with the attitude.
//!
//! ## Derivation (ours: the paper measures no height)
//!
//! A pinhole camera of focal length `f` (px) on the body axes sees a small patch of the ground
//! plane (normal `e_z`, NED) at unit bearing `p` (body frame; `p_z` its component along the
//! optical axis) from height `h`. Along the ray `d = R p` (NED) the patch is `r = h / d_z`
//! away; its image has area `f^2 A d_z / (r^2 p_z^3)` (the plane's tilt to the ray, `d_z`,
//! and the ray's to the image plane, `p_z^3`, from the solid angle). The image's linear scale,
//! pixels a metre, is the square root of that per unit area:
//!
//! ```text
//! s = (f / h) (d_z / p_z)^(3/2)        so        h = (f / s) (d_z / p_z)^(3/2)
//! ```
//!
//! With the camera level (`d = p`) it is `h = f / s` wherever the marker is in the image: the
//! ground plane and the image plane are parallel. `s` is the marker's mean side in pixels
//! over its side in metres (the geometric and the arithmetic mean of the two foreshortened
//! sides differ by under 1e-4 at 10 degrees of tilt).
//!
//! Its error is the marker's corner error over its side: 0.3 px over a 75 px marker is 0.4 %
//! of the height (1 mm at 0.25 m).

use crate::{Attitude, Vec3};

/// The height (m) of the camera above the ground plane under a marker seen at bearing
/// `bearing_body` (body frame, any length) spanning `px_per_m` camera pixels a metre, through
/// a camera of focal length `f_px` (px), with attitude `attitude` (body to NED). `None` for a
/// scale or focal length that is not a positive finite number, or a marker not below the
/// camera and in front of it.
pub fn height_from_marker_scale(
    px_per_m: f32,
    f_px: f32,
    bearing_body: &Vec3,
    attitude: &Attitude,
) -> Option<f32> {
    let positive = |x: f32| x > 0.0 && x.is_finite();
    if !(positive(px_per_m) && positive(f_px)) {
        return None;
    }
    let p = bearing_body.try_normalize(1e-12)?;
    let d_z = attitude.body_to_ned(&p).z;
    if !(p.z > 1e-3 && d_z > 1e-3) {
        return None;
    }
    let ratio = d_z / p.z;
    let h = f_px / px_per_m * ratio * libm::sqrtf(ratio);
    positive(h).then_some(h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{UnitQuaternion, Vector3};

    /// The marker's scale in a pinhole image, measured: a 1 cm square on the ground at the
    /// point the bearing meets, projected through the camera, its sides averaged.
    fn measured_scale(f: f32, h: f32, q: &UnitQuaternion<f32>, bearing: &Vec3) -> f32 {
        let cam = Vector3::new(0.0, 0.0, -h);
        let d = q * bearing.normalize();
        let ground = cam + d * (h / d.z);
        let project = |g: Vector3<f32>| {
            let b = q.inverse() * (g - cam);
            (f * b.x / b.z, f * b.y / b.z)
        };
        let s = 0.01;
        let c = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .map(|(x, y)| project(ground + Vector3::new(x * s / 2.0, y * s / 2.0, 0.0)));
        let side = |a: (f32, f32), b: (f32, f32)| libm::hypotf(a.0 - b.0, a.1 - b.1);
        let sides = side(c[0], c[1]) + side(c[1], c[2]) + side(c[2], c[3]) + side(c[3], c[0]);
        sides / 4.0 / s
    }

    #[test]
    fn the_height_from_a_projected_marker_is_the_true_height() {
        // Level and tilted cameras, markers on and off the axis, 0.25 m to 20 m.
        for (roll, pitch, yaw) in [(0.0, 0.0, 0.0), (0.1, -0.15, 0.7), (-0.2, 0.05, -2.0)] {
            let q = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
            let att = Attitude::from_euler_rad(roll, pitch, yaw).unwrap();
            for bearing in [
                Vec3::z(),
                Vec3::new(0.2, -0.1, 1.0),
                Vec3::new(-0.3, 0.25, 1.0),
            ] {
                for h in [0.25f32, 2.0, 20.0] {
                    let s = measured_scale(300.0, h, &q, &bearing);
                    let got = height_from_marker_scale(s, 300.0, &bearing, &att);
                    let got = got.unwrap_or(f32::NAN);
                    assert!(
                        (got / h - 1.0).abs() < 3e-3,
                        "{roll} {pitch} {bearing:?} {h}: {got}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_level_camera_reads_f_over_the_scale_anywhere_in_the_image() {
        let att = Attitude::level();
        for b in [Vec3::z(), Vec3::new(0.4, 0.3, 1.0)] {
            let h = height_from_marker_scale(300.0, 300.0, &b, &att).unwrap_or(f32::NAN);
            assert!((h - 1.0).abs() < 1e-6, "{h}");
        }
    }

    #[test]
    fn bad_input_gives_no_height() {
        let att = Attitude::level();
        let b = Vec3::z();
        for s in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            assert_eq!(height_from_marker_scale(s, 300.0, &b, &att), None);
            assert_eq!(height_from_marker_scale(300.0, s, &b, &att), None);
        }
        assert_eq!(
            height_from_marker_scale(300.0, 300.0, &Vec3::zeros(), &att),
            None
        );
        assert_eq!(
            height_from_marker_scale(300.0, 300.0, &-Vec3::z(), &att),
            None
        );
        let nan = Vec3::new(f32::NAN, 0.0, 1.0);
        assert_eq!(height_from_marker_scale(300.0, 300.0, &nan, &att), None);
        // Upside down: the marker is above the camera.
        let flipped = Attitude::from_euler_rad(3.1, 0.0, 0.0).unwrap();
        assert_eq!(height_from_marker_scale(300.0, 300.0, &b, &flipped), None);
    }
}

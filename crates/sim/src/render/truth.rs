//! The ground truth of a frame pair.

use crate::camera::CameraParams;
use crate::vehicle::V3;
use nalgebra::{Matrix3, UnitQuaternion};

/// The true affine displacement `A|b` (centred section coordinates) between two poses over flat
/// ground: the plane-induced homography fitted by least squares over the section's pixels. With
/// a lens, in the ideal pinhole (focal `f_px`, about the optical axis) the estimators undistort
/// into, over the points the section's pixels undistort to.
pub fn true_affine(
    camera: &CameraParams,
    q1: &UnitQuaternion<f64>,
    pos1: &V3,
    q2: &UnitQuaternion<f64>,
    pos2: &V3,
) -> ([[f64; 2]; 2], [f64; 2]) {
    let s = camera.section_px as usize;
    let half = s as f64 / 2.0;
    let f = camera.f_px;
    let mut ata = Matrix3::<f64>::zeros();
    let mut atu = V3::zeros();
    let mut atv = V3::zeros();
    // Every pixel centre: a grid symmetric about the section's centre (a coarser grid that is
    // not symmetric biases the fit of the perspective terms).
    for row in 0..s {
        for col in 0..s {
            let (u, v) = (col as f64 + 0.5 - half, row as f64 + 0.5 - half);
            let Some((u, v)) = camera.ideal_px(u, v) else {
                continue;
            };
            let d = q1 * V3::new(u / f, v / f, 1.0);
            if d.z <= 1e-9 {
                continue;
            }
            let p = pos1 + d * (-pos1.z / d.z);
            let c = q2.inverse_transform_vector(&(p - pos2));
            if c.z <= 1e-9 {
                continue;
            }
            let basis = V3::new(u, v, 1.0);
            ata += basis * basis.transpose();
            atu += basis * (f * c.x / c.z);
            atv += basis * (f * c.y / c.z);
        }
    }
    let inv = ata.try_inverse().unwrap_or_else(Matrix3::identity);
    let (cu, cv) = (inv * atu, inv * atv);
    ([[cu.x, cu.y], [cv.x, cv.y]], [cu.z, cv.z])
}

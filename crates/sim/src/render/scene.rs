//! What the camera sees: the textured ground plane `z = 0`, the landing pad on it, and textured
//! spheres (the obstacles), with the ray casts both render paths share.

use super::pad::LandingPad;
use super::texture::Texture;
use crate::vehicle::V3;
use crate::world::Obstacle;
use nalgebra::Matrix3;

/// A textured sphere (an obstacle as the camera sees it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    /// Centre, NED, m.
    pub center_ned_m: V3,
    /// Radius, m.
    pub radius_m: f64,
}

/// The obstacles as the renderer draws them: spheres of their collision radius.
pub fn obstacle_spheres(obstacles: &[Obstacle]) -> Vec<Sphere> {
    obstacles
        .iter()
        .map(|o| Sphere {
            center_ned_m: o.center(),
            radius_m: o.collision_radius_m,
        })
        .collect()
}

/// Where the ray `pos + t d` (`t > 0`) meets the ground `z = 0`: at `t = -z / d_z`, if the camera
/// is above the ground and the ray points down.
#[inline]
pub(super) fn ground_hit(pos: &V3, d: &V3) -> Option<V3> {
    (d.z > 1e-9 && pos.z < 0.0).then(|| pos + d * (-pos.z / d.z))
}

/// The value of the sky (a ray that meets nothing), in `[0, 1]`.
pub(super) const SKY: f32 = 0.5;

/// The ground texture, the pad and the spheres.
#[derive(Debug, Clone)]
pub(super) struct Scene {
    pub(super) texture: Texture,
    pub(super) pad: Option<LandingPad>,
    pub(super) spheres: Vec<Sphere>,
}

impl Scene {
    /// The ground at `(x, y)` m (NED), filtered over a footprint of `footprint_m`: the pad
    /// where it lies, the texture elsewhere.
    #[inline(always)]
    pub(super) fn ground(&self, x_m: f64, y_m: f64, footprint_m: f64) -> f32 {
        // A match, not `unwrap_or_else`: its closure was not inlined into the tiles' loop.
        let on_pad = self
            .pad
            .as_ref()
            .and_then(|p| p.value(x_m, y_m, footprint_m));
        match on_pad {
            Some(value) => value,
            None => self.texture.sample(x_m, y_m, footprint_m),
        }
    }

    /// The nearest sphere the ray `pos + t d` (`t > 0`) meets: `(t, shade)`.
    #[inline]
    pub(super) fn sphere_hit(&self, pos: &V3, d: &V3) -> Option<(f64, f32)> {
        let mut best: Option<(f64, f32)> = None;
        for s in &self.spheres {
            let oc = pos - s.center_ned_m;
            let b = oc.dot(d);
            let c = oc.norm_squared() - s.radius_m * s.radius_m;
            let disc = b * b - d.norm_squared() * c;
            if disc >= 0.0 {
                let t = (-b - disc.sqrt()) / d.norm_squared();
                if t > 0.0 && best.is_none_or(|(bt, _)| t < bt) {
                    let n = (pos + d * t - s.center_ned_m) / s.radius_m;
                    let lat = n.z.asin();
                    let lon = n.y.atan2(n.x);
                    let checker = ((lat * 4.0).floor() + (lon * 4.0).floor()).rem_euclid(2.0);
                    best = Some((t, 0.25 + 0.5 * checker as f32));
                }
            }
        }
        best
    }

    /// Where the ray through camera point `(u, v)` (px from the principal point, focal length
    /// `f_px`) meets the scene: `(point, shade)`, the shade for a sphere.
    pub(super) fn trace(
        &self,
        r: &Matrix3<f64>,
        pos: &V3,
        f_px: f64,
        u: f64,
        v: f64,
    ) -> Option<(V3, Option<f32>)> {
        let d = r.column(0) * (u / f_px) + r.column(1) * (v / f_px) + r.column(2);
        if let Some((t, shade)) = self.sphere_hit(pos, &d) {
            return Some((pos + d * t, Some(shade)));
        }
        ground_hit(pos, &d).map(|p| (p, None))
    }
}

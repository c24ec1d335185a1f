//! The camera's view, rendered in pure Rust: a textured ground plane (and textured spheres for
//! obstacles) seen from a pose through the pinhole camera of [`crate::sensors::CameraParams`].
//!
//! Only the central section the flow is estimated on is rendered (the estimators never see the
//! rest). Pixel `(col, row)` of a section of side `S` has image coordinates
//! `u = col + 0.5 - S/2`, `v = row + 0.5 - S/2` from the principal point, image x along body x
//! and image y along body y (ofcore's convention).
//!
//! Anti-aliasing: the ground points under the pixel corners are computed exactly; each pixel
//! samples the mip-mapped texture (trilinear) at the level of its own footprint, so that frames
//! taken at altitude, where a pixel covers several texels, do not alias.
//!
//! Ground truth for a frame pair is [`true_affine`]: the plane-induced homography between the two
//! poses, fitted by least squares with an affine map over the section's pixel grid (GUIDE
//! section 3).

use crate::sensors::{gauss, rng, CameraParams, Stream};
use crate::vehicle::V3;
use nalgebra::{Matrix3, UnitQuaternion};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::path::Path;

/// An 8-bit grayscale image, row-major.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GrayImage {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// `width * height` bytes, row after row.
    pub data: Vec<u8>,
}

impl GrayImage {
    /// A black image.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            data: vec![0; width as usize * height as usize],
        }
    }

    /// Read a PNG (any colour type; converted to 8-bit gray).
    pub fn load_png(path: &Path) -> Result<Self, String> {
        let img = image::open(path)
            .map_err(|e| format!("{}: {e}", path.display()))?
            .into_luma8();
        Ok(Self {
            width: img.width(),
            height: img.height(),
            data: img.into_raw(),
        })
    }

    /// Write as an 8-bit gray PNG (atomically).
    pub fn save_png(&self, path: &Path) -> Result<(), String> {
        let mut bytes = Vec::new();
        let img = image::GrayImage::from_raw(self.width, self.height, self.data.clone())
            .ok_or("image size mismatch")?;
        img.write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .map_err(|e| format!("{}: {e}", path.display()))?;
        crate::output::write_atomic(path, &bytes).map_err(|e| format!("{}: {e}", path.display()))
    }
}

/// A tiled, mip-mapped ground texture, with optional detail layers: the same pyramid sampled at
/// finer scales so that the ground keeps texture down to the skid height (the section covers
/// 13 cm of ground at 0.2 m). Each layer is filtered at its own footprint.
#[derive(Debug, Clone)]
pub struct Texture {
    levels: Vec<(usize, Vec<f32>)>,
    meters_per_texel: f64,
    mean: f32,
    /// `(scale, amplitude)`: a layer `scale` times finer adding `amplitude (t - mean)`.
    detail: Vec<(f64, f32)>,
}

impl Texture {
    /// From an image tiled over the ground, `meters_per_texel` on the ground per pixel. The side
    /// is cropped to a power of two.
    pub fn from_image(img: &GrayImage, meters_per_texel: f64) -> Result<Self, String> {
        let side = img.width.min(img.height);
        if side < 8 || meters_per_texel.is_nan() || meters_per_texel <= 0.0 {
            return Err("texture must be at least 8 x 8 px with a positive scale".into());
        }
        let n = 1usize << (31 - side.leading_zeros());
        let base: Vec<f32> = (0..n * n)
            .map(|k| f32::from(img.data[(k / n) * img.width as usize + k % n]) / 255.0)
            .collect();
        Ok(Self::with_mips(n, base, meters_per_texel))
    }

    /// A seeded procedural texture: value noise over four octaves plus random rectangles (fields,
    /// roads, roofs) that give the corners feature detectors need. 1024 x 1024 texels of 5 cm.
    pub fn procedural(seed: u64) -> Self {
        let n = 1024usize;
        let mut r = rng(seed, Stream::Render);
        let mut base = vec![0.0f32; n * n];
        for (octave, amp) in [(8usize, 0.10f32), (32, 0.15), (128, 0.2), (256, 0.1)] {
            let g = n / octave;
            let lattice: Vec<f32> = (0..g * g).map(|_| r.random::<f32>()).collect();
            for y in 0..n {
                for x in 0..n {
                    let (fx, fy) = (x as f32 / octave as f32, y as f32 / octave as f32);
                    let (ix, iy) = (fx.floor() as usize, fy.floor() as usize);
                    let (tx, ty) = (smooth(fx.fract()), smooth(fy.fract()));
                    let at = |i: usize, j: usize| lattice[(j % g) * g + (i % g)];
                    let v = at(ix, iy) * (1.0 - tx) * (1.0 - ty)
                        + at(ix + 1, iy) * tx * (1.0 - ty)
                        + at(ix, iy + 1) * (1.0 - tx) * ty
                        + at(ix + 1, iy + 1) * tx * ty;
                    base[y * n + x] += amp * v;
                }
            }
        }
        for _ in 0..900 {
            let (w, h) = (r.random_range(6..60usize), r.random_range(6..60usize));
            let (x0, y0) = (r.random_range(0..n), r.random_range(0..n));
            let shade: f32 = r.random_range(-0.3..0.3);
            for y in y0..y0 + h {
                for x in x0..x0 + w {
                    base[(y % n) * n + (x % n)] += shade;
                }
            }
        }
        for v in &mut base {
            *v = v.clamp(0.0, 1.0);
        }
        let mut t = Self::with_mips(n, base, 0.05);
        t.detail = vec![(12.0, 0.6), (150.0, 0.6)];
        t
    }

    fn with_mips(n: usize, base: Vec<f32>, meters_per_texel: f64) -> Self {
        let mut levels = vec![(n, base)];
        while let Some((s, prev)) = levels.last().filter(|(s, _)| *s > 1) {
            let h = s / 2;
            let mut next = vec![0.0f32; h * h];
            for y in 0..h {
                for x in 0..h {
                    next[y * h + x] = 0.25
                        * (prev[2 * y * s + 2 * x]
                            + prev[2 * y * s + 2 * x + 1]
                            + prev[(2 * y + 1) * s + 2 * x]
                            + prev[(2 * y + 1) * s + 2 * x + 1]);
                }
            }
            levels.push((h, next));
        }
        let mean = levels.last().map_or(0.5, |(_, d)| d[0]);
        Self {
            levels,
            meters_per_texel,
            mean,
            detail: Vec::new(),
        }
    }

    fn bilinear(&self, level: usize, x: f64, y: f64) -> f32 {
        let (n, data) = &self.levels[level.min(self.levels.len() - 1)];
        let mask = (*n as i64) - 1; // n is a power of two
        let n = *n;
        let (x, y) = (x - 0.5, y - 0.5);
        let (ix, iy) = (fast_floor(x), fast_floor(y));
        let (tx, ty) = ((x - ix as f64) as f32, (y - iy as f64) as f32);
        let (x0, y0, x1, y1) = (
            (ix & mask) as usize,
            (iy & mask) as usize,
            ((ix + 1) & mask) as usize,
            ((iy + 1) & mask) as usize,
        );
        data[y0 * n + x0] * (1.0 - tx) * (1.0 - ty)
            + data[y0 * n + x1] * tx * (1.0 - ty)
            + data[y1 * n + x0] * (1.0 - tx) * ty
            + data[y1 * n + x1] * tx * ty
    }

    /// The texture at ground point `(x, y)` m, filtered over a footprint of `footprint_m`.
    pub fn sample(&self, x_m: f64, y_m: f64, footprint_m: f64) -> f32 {
        let mut v = self.sample_layer(x_m, y_m, footprint_m);
        for (scale, amp) in &self.detail {
            v += amp
                * (self.sample_layer(x_m * scale, y_m * scale, footprint_m * scale) - self.mean);
        }
        v.clamp(0.0, 1.0)
    }

    fn sample_layer(&self, x_m: f64, y_m: f64, footprint_m: f64) -> f32 {
        let texels = (footprint_m / self.meters_per_texel).max(1.0);
        let lod = fast_log2(texels).clamp(0.0, (self.levels.len() - 1) as f64);
        let l0 = lod as usize;
        let t = (lod - l0 as f64) as f32;
        let s0 = (1u64 << l0) as f64;
        let (u, v) = (x_m / self.meters_per_texel, y_m / self.meters_per_texel);
        let a = self.bilinear(l0, u / s0, v / s0);
        if t <= 0.0 {
            return a;
        }
        let b = self.bilinear(l0 + 1, u / (2.0 * s0), v / (2.0 * s0));
        a * (1.0 - t) + b * t
    }
}

/// `floor` without a libm call (baseline x86-64 has no rounding instruction).
#[inline]
fn fast_floor(x: f64) -> i64 {
    let i = x as i64;
    if (i as f64) > x {
        i - 1
    } else {
        i
    }
}

/// `log2(x)` for `x >= 1`, to about 0.01 (enough to pick and blend mip levels): the exponent
/// plus a quadratic fit of the mantissa.
#[inline]
fn fast_log2(x: f64) -> f64 {
    let bits = x.to_bits();
    let exp = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000); // [1, 2)
    exp as f64 + (-0.344_845 * m + 2.024_658) * m - 1.674_873
}

fn smooth(t: f32) -> f32 {
    t * t * (3.0 - 2.0 * t)
}

/// A textured sphere (an obstacle as the camera sees it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    /// Centre, NED, m.
    pub center_ned_m: V3,
    /// Radius, m.
    pub radius_m: f64,
}

/// Renders the section of the camera.
#[derive(Debug, Clone)]
pub struct Renderer {
    camera: CameraParams,
    texture: Texture,
    spheres: Vec<Sphere>,
    noise_sigma: f64,
    rng: ChaCha8Rng,
}

impl Renderer {
    /// A renderer; `noise_sigma` is the sensor's white noise in gray levels (0-255), seeded.
    pub fn new(
        camera: CameraParams,
        texture: Texture,
        spheres: Vec<Sphere>,
        noise_sigma: f64,
        seed: u64,
    ) -> Self {
        let mut r = rng(seed, Stream::Render);
        r.set_word_pos(1 << 40); // away from the texture's draws
        Self {
            camera,
            texture,
            spheres,
            noise_sigma,
            rng: r,
        }
    }

    /// Where the ray through image point `(u, v)` meets the scene: `(point, shade)`.
    fn trace(&self, r: &Matrix3<f64>, pos: &V3, u: f64, v: f64) -> Option<(V3, Option<f32>)> {
        let f = self.camera.f_px;
        let d = r.column(0) * (u / f) + r.column(1) * (v / f) + r.column(2);
        let mut best: Option<(f64, f32)> = None;
        for s in &self.spheres {
            let oc = pos - s.center_ned_m;
            let b = oc.dot(&d);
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
        if let Some((t, shade)) = best {
            return Some((pos + d * t, Some(shade)));
        }
        if d.z <= 1e-9 || pos.z >= 0.0 {
            return None;
        }
        Some((pos + d * (-pos.z / d.z), None))
    }

    /// Render the section seen from attitude `q_body_to_ned` at `pos_ned_m`.
    pub fn render(&mut self, q_body_to_ned: &UnitQuaternion<f64>, pos_ned_m: &V3) -> GrayImage {
        let s = self.camera.section_px as usize;
        let half = s as f64 / 2.0;
        let r = q_body_to_ned.to_rotation_matrix().into_inner();
        // Ground points under the pixel corners.
        let corners: Vec<Option<(V3, Option<f32>)>> = (0..=s)
            .flat_map(|row| (0..=s).map(move |col| (col, row)))
            .map(|(col, row)| self.trace(&r, pos_ned_m, col as f64 - half, row as f64 - half))
            .collect();
        let mut img = GrayImage::new(s as u32, s as u32);
        for row in 0..s {
            for col in 0..s {
                let c = |dc: usize, dr: usize| corners[(row + dr) * (s + 1) + col + dc];
                let value = match [c(0, 0), c(1, 0), c(0, 1), c(1, 1)] {
                    // All four corners on the ground: the centre and the footprint from them.
                    [Some((a, None)), Some((b, None)), Some((cc, None)), Some((d, None))] => {
                        let footprint = (a - d).norm().max((b - cc).norm());
                        let p = (a + b + cc + d) * 0.25;
                        self.texture.sample(p.x, p.y, footprint)
                    }
                    // An edge (sphere, horizon): trace the centre.
                    _ => {
                        let (u, v) = (col as f64 + 0.5 - half, row as f64 + 0.5 - half);
                        match self.trace(&r, pos_ned_m, u, v) {
                            Some((p, None)) => self.texture.sample(p.x, p.y, 0.0),
                            Some((_, Some(shade))) => shade,
                            None => 0.5,
                        }
                    }
                };
                let mut g = f64::from(value) * 255.0;
                if self.noise_sigma > 0.0 {
                    g += self.noise_sigma * gauss(&mut self.rng);
                }
                img.data[row * s + col] = g.round().clamp(0.0, 255.0) as u8;
            }
        }
        img
    }
}

/// The true affine displacement `A|b` (centred section coordinates) between two poses over flat
/// ground: the plane-induced homography fitted by least squares over the section's pixels.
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_math_is_close_enough() {
        for x in [1.0, 1.5, 2.0, 3.7, 17.0, 1000.0, 123_456.0] {
            assert!((fast_log2(x) - x.log2()).abs() < 0.01, "{x}");
        }
        for x in [-2.5, -2.0, -0.1, 0.0, 0.3, 7.0, 7.9] {
            assert_eq!(fast_floor(x), x.floor() as i64, "{x}");
        }
    }
}

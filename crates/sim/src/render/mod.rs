//! The camera's view, rendered in pure Rust: a textured ground plane (and textured spheres for
//! obstacles) seen from a pose through the pinhole camera of [`crate::camera::CameraParams`].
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
//! Speed (`cargo bench -p ofsim --bench sim -- render`): a 200 x 200 section of the procedural
//! ground in about 1.1-1.3 ms on the two cores here, 2.0-2.1 ms on one (`RAYON_NUM_THREADS=1`),
//! against 1.5 and 2.8 ms before the layer passes and the padded texels (the same frames, bit for
//! bit). Bands of rows are rendered in parallel; within a row, chunks of pixels one texture layer
//! at a time (see `render_row`); texture coordinates are fixed point (16 fractional bits, so
//! bilinear weights are exact to 1/65536 texel). The sensor noise of a frame comes from one key
//! drawn from the renderer's seeded stream and one ChaCha8 stream per row under that key, so a
//! frame is the same whatever the number of threads.
//!
//! Ground truth for a frame pair is [`true_affine`]: the plane-induced homography between the two
//! poses, fitted by least squares with an affine map over the section's pixel grid (GUIDE
//! section 3).

use crate::camera::CameraParams;
use crate::rng::{gauss, rng, Stream};
use crate::vehicle::V3;
use crate::world::Obstacle;
use nalgebra::{Matrix3, UnitQuaternion};
pub use ofio::GrayImage;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// A texture image under 8 x 8 px or a scale that is not a positive finite number.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TextureError;

impl std::fmt::Display for TextureError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a texture must be at least 8 x 8 px with a positive finite scale")
    }
}

impl std::error::Error for TextureError {}

/// A tiled, mip-mapped ground texture, with optional detail layers: the same pyramid sampled at
/// finer scales so that the ground keeps texture down to the skid height (the section covers
/// 13 cm of ground at 0.2 m). Each layer is filtered at its own footprint.
#[derive(Debug, Clone)]
pub struct Texture {
    /// The mip levels, finest first: `(side, offset into texels)` of level `l` at `l`, for `l`
    /// up to `top` (a fixed array, so that a level is looked up without a bounds check).
    levels: [(usize, usize); MAX_LEVELS],
    /// The coarsest level.
    top: usize,
    /// Every level's texels, row-major, one level after the other; a level of side `n` is
    /// stored `(n + 1) x (n + 1)`, its first column and row repeated after its last (the tiling's
    /// wrap), so that a bilinear fetch reads `i, i + 1, i + n + 1, i + n + 2` of one slice.
    texels: Vec<f32>,
    meters_per_texel: f64,
    mean: f32,
    /// Detail layers: the pyramid `scale` times finer, adding `amplitude (t - mean)`.
    detail: Vec<DetailLayer>,
}

#[derive(Debug, Clone, Copy)]
struct DetailLayer {
    scale: f64,
    /// `log2(scale)`: the layer's level of detail is the base layer's plus this.
    lod_offset: f64,
    amplitude: f32,
}

impl Texture {
    /// From an image tiled over the ground, `meters_per_texel` on the ground per pixel. The side
    /// is cropped to a power of two; a side under 8 px or a scale that is not a positive finite
    /// number is refused.
    pub fn from_image(img: &GrayImage, meters_per_texel: f64) -> Result<Self, TextureError> {
        let side = img.width.min(img.height);
        if side < 8 || !(meters_per_texel > 0.0 && meters_per_texel.is_finite()) {
            return Err(TextureError);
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
            // Powers of two: `x / octave` and its remainder are exact, as floor and fract of
            // `x as f32 / octave as f32` (no libm call), and wrapping is a mask.
            let g = n / octave;
            let lattice: Vec<f32> = (0..g * g).map(|_| r.random::<f32>()).collect();
            let at = |i: usize, j: usize| lattice[(j & (g - 1)) * g + (i & (g - 1))];
            let inv = 1.0 / octave as f32;
            // `x / octave` and `x % octave` as a shift and a mask (a division by a variable
            // is not).
            let (shift, rem) = (octave.trailing_zeros(), octave - 1);
            base.par_chunks_mut(n).enumerate().for_each(|(y, row)| {
                let (iy, ty) = (y >> shift, smooth((y & rem) as f32 * inv));
                for (x, b) in row.iter_mut().enumerate() {
                    let (ix, tx) = (x >> shift, smooth((x & rem) as f32 * inv));
                    let v = at(ix, iy) * (1.0 - tx) * (1.0 - ty)
                        + at(ix + 1, iy) * tx * (1.0 - ty)
                        + at(ix, iy + 1) * (1.0 - tx) * ty
                        + at(ix + 1, iy + 1) * tx * ty;
                    *b += amp * v;
                }
            });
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
        t.detail = [(12.0f64, 0.6f32), (150.0, 0.6)]
            .map(|(scale, amplitude)| DetailLayer {
                scale,
                lod_offset: scale.log2(),
                amplitude,
            })
            .to_vec();
        t
    }

    fn with_mips(n: usize, base: Vec<f32>, meters_per_texel: f64) -> Self {
        let mut levels = [(1usize, 0usize); MAX_LEVELS];
        levels[0] = (n, 0);
        let mut top = 0;
        let mut texels = base;
        let (mut side, mut offset) = (n, 0usize);
        while side > 1 {
            let h = side / 2;
            let next_offset = texels.len();
            for y in 0..h {
                for x in 0..h {
                    let at = |xx: usize, yy: usize| texels[offset + yy * side + xx];
                    let v = 0.25
                        * (at(2 * x, 2 * y)
                            + at(2 * x + 1, 2 * y)
                            + at(2 * x, 2 * y + 1)
                            + at(2 * x + 1, 2 * y + 1));
                    texels.push(v);
                }
            }
            (side, offset) = (h, next_offset);
            top += 1;
            levels[top] = (side, offset);
        }
        let mean = texels.last().copied().unwrap_or(0.5);
        let mut padded = Vec::with_capacity(texels.len() + 2 * levels[0].0 * (top + 1) + top + 1);
        for level in levels.iter_mut().take(top + 1) {
            let (side, offset) = *level;
            *level = (side, padded.len());
            for y in (0..side).chain([0]) {
                let row = &texels[offset + y * side..offset + (y + 1) * side];
                padded.extend_from_slice(row);
                padded.push(row[0]);
            }
        }
        Self {
            levels,
            top,
            texels: padded,
            meters_per_texel,
            mean,
            detail: Vec::new(),
        }
    }

    /// Bilinear at level `level` (clamped to the coarsest), at the fixed-point base-texel
    /// coordinates `(x, y)` (`FRAC_BITS` fractional bits; wrapped, the texture tiles).
    #[inline(always)]
    fn bilinear(&self, level: usize, x: i64, y: i64) -> f32 {
        let level = level.min(self.top);
        let (n, offset) = self.levels[level & (MAX_LEVELS - 1)];
        // Level coordinates (an exact shift in fixed point), minus half a texel: texel centres.
        let half = 1i64 << (FRAC_BITS - 1);
        let (x, y) = ((x >> level) - half, (y >> level) - half);
        let (tx, ty) = (frac(x), frac(y));
        let mask = n as i64 - 1; // n is a power of two
        let (ix, iy) = (
            ((x >> FRAC_BITS) & mask) as usize,
            ((y >> FRAC_BITS) & mask) as usize,
        );
        let stride = n + 1;
        let i = offset + iy * stride + ix;
        // One bounds check (never failing: ix, iy < n) for the four texels.
        let Some(q) = self.texels.get(i..i + stride + 2) else {
            return self.mean;
        };
        let top = q[0] + (q[1] - q[0]) * tx;
        let bottom = q[stride] + (q[stride + 1] - q[stride]) * tx;
        top + (bottom - top) * ty
    }

    /// The texture at ground point `(x, y)` m, filtered over a footprint of `footprint_m`.
    pub fn sample(&self, x_m: f64, y_m: f64, footprint_m: f64) -> f32 {
        let texels = (footprint_m / self.meters_per_texel).max(MIN_FOOTPRINT_TEXELS);
        self.sample_lod(
            x_m / self.meters_per_texel,
            y_m / self.meters_per_texel,
            fast_log2(texels),
        )
    }

    /// The texture at `(u, v)` texels of the base layer, at level of detail `lod` (`log2` of the
    /// footprint in base texels, negative below a texel): every layer trilinear at its own
    /// level, which is `lod` plus the `log2` of its scale, clamped at the finest level.
    #[inline(always)]
    fn sample_lod(&self, u: f64, v: f64, lod: f64) -> f32 {
        let top = self.top as f64;
        let mut value = self.sample_layer(u, v, lod.clamp(0.0, top));
        for d in &self.detail {
            let lod_d = lod + d.lod_offset;
            // At the top level a layer is its mean: it adds nothing.
            if lod_d < top {
                let t = self.sample_layer(u * d.scale, v * d.scale, lod_d.max(0.0));
                value += d.amplitude * (t - self.mean);
            }
        }
        value.clamp(0.0, 1.0)
    }

    /// One layer, trilinear at `lod` in `[0, top]`.
    #[inline(always)]
    fn sample_layer(&self, u: f64, v: f64, lod: f64) -> f32 {
        let lod = to_fixed(lod);
        let (l0, t) = ((lod >> FRAC_BITS) as usize, frac(lod));
        let (x, y) = (to_fixed(u), to_fixed(v));
        let a = self.bilinear(l0, x, y);
        if t <= 0.0 {
            return a;
        }
        let b = self.bilinear(l0 + 1, x, y);
        a + (b - a) * t
    }
}

/// Mip levels at most: a side of `2^31` texels.
const MAX_LEVELS: usize = 32;

/// Fractional bits of the fixed-point texel coordinates: bilinear weights to 1/65536 texel.
const FRAC_BITS: u32 = 16;
const FRAC_ONE: i64 = 1 << FRAC_BITS;
const FRAC_MASK: i64 = FRAC_ONE - 1;

/// The fractional part of a fixed-point number, in `[0, 1)`.
#[inline]
fn frac(c: i64) -> f32 {
    (c & FRAC_MASK) as f32 * (1.0 / FRAC_ONE as f32)
}

/// `x` texels in fixed point, rounded: exact for `|x| < 2^35` texels (1.7 million km of 5 cm
/// texels); beyond, a wrong texel but never an index out of the texture (indices are masked).
///
/// Adding `1.5 * 2^52` to a double puts the rounded integer in the low mantissa bits: no
/// float-to-int conversion, which Rust saturates (and baseline x86-64 cannot floor).
#[inline]
fn to_fixed(x: f64) -> i64 {
    const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5 * 2^52
    (x * FRAC_ONE as f64 + MAGIC).to_bits() as i64 - MAGIC.to_bits() as i64
}

/// The smallest footprint, base texels: below it every layer is at its finest level anyway.
const MIN_FOOTPRINT_TEXELS: f64 = 1e-6;

/// `log2(x)` for a positive normal `x`, to about 0.01 (enough to pick and blend mip levels): the exponent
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

/// Where the ray `pos + t d` (`t > 0`) meets the ground `z = 0`: at `t = -z / d_z`, if the camera
/// is above the ground and the ray points down.
#[inline]
fn ground_hit(pos: &V3, d: &V3) -> Option<V3> {
    (d.z > 1e-9 && pos.z < 0.0).then(|| pos + d * (-pos.z / d.z))
}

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
        ground_hit(pos, &d).map(|p| (p, None))
    }

    /// Render the section seen from attitude `q_body_to_ned` at `pos_ned_m`.
    pub fn render(&mut self, q_body_to_ned: &UnitQuaternion<f64>, pos_ned_m: &V3) -> GrayImage {
        let s = self.camera.section_px as usize;
        let r = q_body_to_ned.to_rotation_matrix().into_inner();
        // The sensor noise: one ChaCha8 stream per row of one key per frame, so that rows are
        // rendered in parallel and the frame is the same whatever the number of threads.
        let noise_key: [u8; 32] = self.rng.random();
        let mut img = GrayImage::new(s as u32, s as u32);
        let this = &*self;
        // Bands of rows in parallel, each with the pixel corners above and below its rows (a
        // band's last corner row is the next band's first: computed twice, the same).
        img.data
            .par_chunks_mut(s * BAND)
            .enumerate()
            .for_each(|(band, out)| {
                let row0 = band * BAND;
                let rows = out.len() / s;
                let mut corners = vec![[f64::NAN; 2]; (rows + 1) * (s + 1)];
                for (k, c) in corners.chunks_mut(s + 1).enumerate() {
                    this.corner_row(&r, pos_ned_m, row0 + k, c);
                }
                for (k, out) in out.chunks_mut(s).enumerate() {
                    let mut noise = ChaCha8Rng::from_seed(noise_key);
                    noise.set_stream((row0 + k) as u64);
                    let corners = (
                        corners.get(k * (s + 1)..(k + 1) * (s + 1)),
                        corners.get((k + 1) * (s + 1)..(k + 2) * (s + 1)),
                    );
                    if let (Some(above), Some(below)) = corners {
                        this.render_row(&r, pos_ned_m, row0 + k, above, below, out, &mut noise);
                    }
                }
            });
        img
    }

    /// The ground points under the pixel corners of corner row `row` (`s + 1` of them, for a
    /// section of side `s`), base texels; NaN where the corner's ray meets a sphere or misses
    /// the ground.
    fn corner_row(&self, r: &Matrix3<f64>, pos_ned_m: &V3, row: usize, out: &mut [[f64; 2]]) {
        let half = self.camera.section_px as f64 / 2.0;
        let inv_mpt = 1.0 / self.texture.meters_per_texel;
        let f = self.camera.f_px;
        let step = r.column(0) / f;
        let v = row as f64 - half;
        let mut d = r.column(0) * (-half / f) + r.column(1) * (v / f) + r.column(2);
        for (col, corner) in out.iter_mut().enumerate() {
            let ground = if self.spheres.is_empty() {
                ground_hit(pos_ned_m, &d)
            } else {
                match self.trace(r, pos_ned_m, col as f64 - half, v) {
                    Some((p, None)) => Some(p),
                    _ => None,
                }
            };
            *corner = match ground {
                Some(p) => [p.x * inv_mpt, p.y * inv_mpt],
                None => [f64::NAN; 2],
            };
            d += step;
        }
    }

    /// Row `row` of the section into `out`, from the ground points under its pixels' corners
    /// (`above`, `below`: `out.len() + 1` each).
    ///
    /// In chunks of [`CHUNK`] pixels, one pass per texture layer: each pass is a short loop
    /// whose iterations do not depend on each other, so the processor overlaps the texel loads
    /// and interpolations of several pixels (one pass over all layers per pixel waited on each
    /// pixel's chain of loads). The arithmetic of a pixel is the same, in the same order, as
    /// [`Texture::sample_lod`]'s.
    #[allow(clippy::too_many_arguments)]
    fn render_row(
        &self,
        r: &Matrix3<f64>,
        pos_ned_m: &V3,
        row: usize,
        above: &[[f64; 2]],
        below: &[[f64; 2]],
        out: &mut [u8],
        noise: &mut ChaCha8Rng,
    ) {
        let half = out.len() as f64 / 2.0;
        for (k, out) in out.chunks_mut(CHUNK).enumerate() {
            let c0 = k * CHUNK;
            let mut chunk = Chunk::default();
            let m = out.len();
            for i in 0..m {
                chunk.footprint(i, c0 + i, above, below);
            }
            self.texture.sample_chunk(&mut chunk, m);
            for (i, px) in out.iter_mut().enumerate() {
                let value = if chunk.edge[i] {
                    // An edge (sphere, horizon): trace the centre.
                    let (u, v) = ((c0 + i) as f64 + 0.5 - half, row as f64 + 0.5 - half);
                    match self.trace(r, pos_ned_m, u, v) {
                        Some((p, None)) => self.texture.sample(p.x, p.y, 0.0),
                        Some((_, Some(shade))) => shade,
                        None => 0.5,
                    }
                } else {
                    chunk.value[i].clamp(0.0, 1.0)
                };
                *px = self.gray_level(value, noise);
            }
        }
    }

    /// A texture value in `[0, 1]` to a gray level, with the sensor noise.
    #[inline]
    fn gray_level(&self, value: f32, noise: &mut ChaCha8Rng) -> u8 {
        let mut g = f64::from(value) * 255.0;
        if self.noise_sigma > 0.0 {
            g += self.noise_sigma * gauss(noise);
        }
        // Rounded to the nearest gray level: the floor of `g + 1/2` (`f64::round` is a libm call
        // on baseline x86-64).
        (to_fixed(g.clamp(0.0, 255.0) + 0.5) >> FRAC_BITS) as u8
    }
}

/// The pixels of a chunk of a row: their ground points and footprints, then their values.
struct Chunk {
    u: [f64; CHUNK],
    v: [f64; CHUNK],
    lod: [f64; CHUNK],
    /// A corner's ray misses the ground (a sphere, the horizon): traced one by one.
    edge: [bool; CHUNK],
    value: [f32; CHUNK],
}

impl Default for Chunk {
    fn default() -> Self {
        Self {
            u: [0.0; CHUNK],
            v: [0.0; CHUNK],
            lod: [0.0; CHUNK],
            edge: [false; CHUNK],
            value: [0.0; CHUNK],
        }
    }
}

impl Chunk {
    /// Pixel `i` of the chunk, column `col` of the row: its centre and level of detail from the
    /// ground points under its four corners.
    #[inline]
    fn footprint(&mut self, i: usize, col: usize, above: &[[f64; 2]], below: &[[f64; 2]]) {
        let (Some(a), Some(b), Some(c), Some(d)) = (
            above.get(col),
            above.get(col + 1),
            below.get(col),
            below.get(col + 1),
        ) else {
            self.edge[i] = true;
            return;
        };
        if a[0].is_nan() || b[0].is_nan() || c[0].is_nan() || d[0].is_nan() {
            self.edge[i] = true;
            return;
        }
        // All four corners on the ground: the centre, and the footprint (the longer diagonal,
        // in texels: its log2 is the level of detail).
        let diag1 = (a[0] - d[0]).powi(2) + (a[1] - d[1]).powi(2);
        let diag2 = (b[0] - c[0]).powi(2) + (b[1] - c[1]).powi(2);
        let footprint2 = diag1.max(diag2).max(MIN_FOOTPRINT_TEXELS.powi(2));
        self.lod[i] = 0.5 * fast_log2(footprint2);
        self.u[i] = 0.25 * (a[0] + b[0] + c[0] + d[0]);
        self.v[i] = 0.25 * (a[1] + b[1] + c[1] + d[1]);
    }
}

impl Texture {
    /// The values of the first `m` pixels of `chunk`: the base layer, then each detail layer,
    /// one pass each.
    fn sample_chunk(&self, chunk: &mut Chunk, m: usize) {
        let top = self.top as f64;
        let (u, v, lod) = (&chunk.u[..m], &chunk.v[..m], &chunk.lod[..m]);
        let value = &mut chunk.value[..m];
        for (((value, u), v), lod) in value.iter_mut().zip(u).zip(v).zip(lod) {
            *value = self.sample_layer(*u, *v, lod.clamp(0.0, top));
        }
        for layer in &self.detail {
            for (((value, u), v), lod) in value.iter_mut().zip(u).zip(v).zip(lod) {
                let lod_d = lod + layer.lod_offset;
                // At the top level a layer is its mean: it adds nothing.
                if lod_d < top {
                    let t = self.sample_layer(u * layer.scale, v * layer.scale, lod_d.max(0.0));
                    *value += layer.amplitude * (t - self.mean);
                }
            }
        }
    }
}

/// Pixels of a row rendered together, one texture layer after the other.
const CHUNK: usize = 32;

/// Rows of a parallel task.
const BAND: usize = 8;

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
    fn procedural_lattice_steps_are_floor_and_fract() {
        for octave in [8usize, 32, 128, 256] {
            let inv = 1.0 / octave as f32;
            for x in 0..1024usize {
                let fx = x as f32 / octave as f32;
                assert_eq!(x / octave, fx.floor() as usize);
                assert_eq!(((x % octave) as f32 * inv).to_bits(), fx.fract().to_bits());
            }
        }
    }

    #[test]
    fn fast_math_is_close_enough() {
        for x in [
            1e-12, 1e-6, 0.3, 1.0, 1.5, 2.0, 3.7, 17.0, 1000.0, 123_456.0,
        ] {
            assert!((fast_log2(x) - x.log2()).abs() < 0.01, "{x}");
        }
        for x in [-2.5, -2.0, -0.1, 0.0, 0.3, 7.0, 7.9, 1e9, -1e9] {
            let fixed = to_fixed(x);
            assert_eq!(fixed >> FRAC_BITS, x.floor() as i64, "{x}");
            let frac = (fixed & FRAC_MASK) as f64 / FRAC_ONE as f64;
            assert!(
                (frac - (x - x.floor())).abs() <= 0.5 / FRAC_ONE as f64,
                "{x}"
            );
        }
    }
}

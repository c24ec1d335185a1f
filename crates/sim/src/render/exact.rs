//! The reference render path: for every pixel the ground points under its four corners are
//! computed exactly and the texture is sampled (trilinear, every layer) at the footprint they
//! span; a pixel whose corner rays meet a sphere or miss the ground is traced at its centre.
//!
//! Bands of rows are rendered in parallel; within a row, chunks of pixels one texture layer
//! at a time (see `render_row`). The sensor noise of a frame comes from one key and one
//! ChaCha8 stream per row under that key, so a frame is the same whatever the number of
//! threads. This is the path of [`super::RenderMode::Exact`], bit for bit the renderer before
//! the atlas was added.

use super::noise::gray_level;
use super::scene::{ground_hit, Scene, SKY};
use super::texture::{fast_log2, Texture, MIN_FOOTPRINT_TEXELS};
use crate::rng::gauss;
use crate::vehicle::V3;
use nalgebra::Matrix3;
use ofio::{GrayImage, View};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// Pixels of a row rendered together, one texture layer after the other.
const CHUNK: usize = 32;

/// Rows of a parallel task.
const BAND: usize = 8;

/// The frame of `view` from the camera at `pos` with axes `r` (body to NED).
pub(super) struct ExactPath<'a> {
    pub(super) scene: &'a Scene,
    pub(super) f_px: f64,
    pub(super) noise_sigma: f64,
    /// The exposure's gain on the brightness, before the noise.
    pub(super) exposure_gain: f32,
    pub(super) view: &'a View,
}

impl ExactPath<'_> {
    /// Render, the noise under `noise_key`.
    pub(super) fn render(&self, r: &Matrix3<f64>, pos: &V3, noise_key: [u8; 32]) -> GrayImage {
        let w = self.view.width as usize;
        let mut img = GrayImage::new(self.view.width, self.view.height);
        // Bands of rows in parallel, each with the pixel corners above and below its rows (a
        // band's last corner row is the next band's first: computed twice, the same).
        img.data
            .par_chunks_mut((w * BAND).max(1))
            .enumerate()
            .for_each(|(band, out)| {
                let row0 = band * BAND;
                let rows = out.len() / w;
                let mut corners = vec![[f64::NAN; 2]; (rows + 1) * (w + 1)];
                for (k, c) in corners.chunks_mut(w + 1).enumerate() {
                    self.corner_row(r, pos, row0 + k, c);
                }
                for (k, out) in out.chunks_mut(w).enumerate() {
                    let mut noise = ChaCha8Rng::from_seed(noise_key);
                    noise.set_stream((row0 + k) as u64);
                    let corners = (
                        corners.get(k * (w + 1)..(k + 1) * (w + 1)),
                        corners.get((k + 1) * (w + 1)..(k + 2) * (w + 1)),
                    );
                    if let (Some(above), Some(below)) = corners {
                        self.render_row(r, pos, row0 + k, above, below, out, &mut noise);
                    }
                }
            });
        img
    }

    /// The ground points under the pixel corners of corner row `row` (`w + 1` of them, for a
    /// view `w` wide), base texels; NaN where the corner's ray meets a sphere or misses the
    /// ground.
    fn corner_row(&self, r: &Matrix3<f64>, pos_ned_m: &V3, row: usize, out: &mut [[f64; 2]]) {
        let view = self.view;
        let inv_mpt = 1.0 / self.scene.texture.meters_per_texel;
        let f = self.f_px;
        let step = r.column(0) * view.step / f;
        let v = view.v0 + row as f64 * view.step;
        let mut d = r.column(0) * (view.u0 / f) + r.column(1) * (v / f) + r.column(2);
        for (col, corner) in out.iter_mut().enumerate() {
            let ground = if self.scene.spheres.is_empty() {
                ground_hit(pos_ned_m, &d)
            } else {
                let u = view.u0 + col as f64 * view.step;
                match self.scene.trace(r, pos_ned_m, f, u, v) {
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

    /// Row `row` of the view into `out`, from the ground points under its pixels' corners
    /// (`above`, `below`: `out.len() + 1` each).
    ///
    /// In chunks of [`CHUNK`] pixels, one pass per texture layer: each pass is a short loop
    /// whose iterations do not depend on each other, so the processor overlaps the texel loads
    /// and interpolations of several pixels (one pass over all layers per pixel waited on each
    /// pixel's chain of loads). The arithmetic of a pixel is the same, in the same order, as
    /// [`Texture::sample`]'s. The pad, where it lies, replaces the texture.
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
        let (view, scene) = (self.view, self.scene);
        let mpt = scene.texture.meters_per_texel;
        for (k, out) in out.chunks_mut(CHUNK).enumerate() {
            let c0 = k * CHUNK;
            let mut chunk = Chunk::default();
            let m = out.len();
            for i in 0..m {
                chunk.footprint(i, c0 + i, above, below);
            }
            scene.texture.sample_chunk(&mut chunk, m);
            if let Some(pad) = &scene.pad {
                for i in 0..m {
                    let (x, y) = (chunk.u[i] * mpt, chunk.v[i] * mpt);
                    if !chunk.edge[i] && pad.contains(x, y) {
                        let footprint_m = chunk.lod[i].exp2() * mpt;
                        chunk.value[i] = pad.value(x, y, footprint_m).unwrap_or(chunk.value[i]);
                    }
                }
            }
            for (i, px) in out.iter_mut().enumerate() {
                let value = if chunk.edge[i] {
                    // An edge (sphere, horizon): trace the centre.
                    let u = view.u0 + ((c0 + i) as f64 + 0.5) * view.step;
                    let v = view.v0 + (row as f64 + 0.5) * view.step;
                    match scene.trace(r, pos_ned_m, self.f_px, u, v) {
                        Some((p, None)) => scene.ground(p.x, p.y, 0.0),
                        Some((_, Some(shade))) => shade,
                        None => SKY,
                    }
                } else {
                    chunk.value[i].clamp(0.0, 1.0)
                };
                let n = if self.noise_sigma > 0.0 {
                    self.noise_sigma * gauss(noise)
                } else {
                    0.0
                };
                *px = gray_level(value * self.exposure_gain, n);
            }
        }
    }
}

/// The pixels of a chunk of a row: their ground points and footprints, then their values.
pub(super) struct Chunk {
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

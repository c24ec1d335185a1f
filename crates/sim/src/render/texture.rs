//! The ground texture: a tiled, mip-mapped image (or a seeded procedural one) with detail
//! layers, sampled trilinearly at a footprint, in fixed point.

use crate::rng::{rng, Stream};
use ofio::GrayImage;
use rand::Rng;
use rayon::prelude::*;

/// A texture image under 8 x 8 px or a scale that is not a positive finite number.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TextureError;

impl std::fmt::Display for TextureError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(
            "a texture must be at least 8 x 8 px, with as many pixels as its sides say, and a \
             positive finite scale",
        )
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
    pub(super) levels: [(usize, usize); MAX_LEVELS],
    /// The coarsest level.
    pub(super) top: usize,
    /// Every level's texels, row-major, one level after the other; a level of side `n` is
    /// stored `(n + 1) x (n + 1)`, its first column and row repeated after its last (the tiling's
    /// wrap), so that a bilinear fetch reads `i, i + 1, i + n + 1, i + n + 2` of one slice.
    pub(super) texels: Vec<f32>,
    pub(super) meters_per_texel: f64,
    pub(super) mean: f32,
    /// Detail layers: the pyramid `scale` times finer, adding `amplitude (t - mean)`.
    pub(super) detail: Vec<DetailLayer>,
}

#[derive(Debug, Clone, Copy)]
pub(super) struct DetailLayer {
    pub(super) scale: f64,
    /// `log2(scale)`: the layer's level of detail is the base layer's plus this.
    pub(super) lod_offset: f64,
    pub(super) amplitude: f32,
}

impl Texture {
    /// From an image tiled over the ground, `meters_per_texel` on the ground per pixel. The side
    /// is cropped to a power of two; a side under 8 px, pixels that are not `width x height`
    /// (the fields are public) or a scale that is not a positive finite number is refused.
    pub fn from_image(img: &GrayImage, meters_per_texel: f64) -> Result<Self, TextureError> {
        let side = img.width.min(img.height);
        let whole = img.data.len() as u64 == u64::from(img.width) * u64::from(img.height);
        if side < 8 || !whole || !(meters_per_texel > 0.0 && meters_per_texel.is_finite()) {
            return Err(TextureError);
        }
        let n = 1usize << (31 - side.leading_zeros());
        let at = |k: usize| img.data.get((k / n) * img.width as usize + k % n);
        let base: Vec<f32> = (0..n * n)
            .map(|k| f32::from(at(k).copied().unwrap_or(0)) / 255.0)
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
            let inv = 1.0 / octave as f32;
            // `x / octave` and `x % octave` as a shift and a mask (a division by a variable
            // is not).
            let (shift, rem) = (octave.trailing_zeros(), octave - 1);
            // The smoothed weights of a lattice cell's texels, the same in every cell (a texel's
            // weight is a function of `x & rem` alone).
            let weights: Vec<(f32, f32)> = (0..octave)
                .map(|k| {
                    let t = smooth(k as f32 * inv);
                    (t, 1.0 - t)
                })
                .collect();
            let lattice_row = |j: usize| {
                let start = (j & (g - 1)) * g;
                lattice.get(start..start + g).unwrap_or(&[])
            };
            base.par_chunks_mut(n).enumerate().for_each(|(y, row)| {
                let (iy, ty) = (y >> shift, smooth((y & rem) as f32 * inv));
                let (r0, r1) = (lattice_row(iy), lattice_row(iy + 1));
                let omty = 1.0 - ty;
                let at = |r: &[f32], i: usize| r.get(i & (g - 1)).copied().unwrap_or(0.0);
                // A lattice cell's `octave` texels share its four corners (`x >> shift` is
                // the cell): read once a cell, the texels' loop has no loads but the weights.
                for (cell, texels) in row.chunks_mut(octave).enumerate() {
                    let (a, b) = (at(r0, cell), at(r0, cell + 1));
                    let (c, d) = (at(r1, cell), at(r1, cell + 1));
                    for (v, &(tx, omtx)) in texels.iter_mut().zip(&weights) {
                        let value = a * omtx * omty + b * tx * omty + c * omtx * ty + d * tx * ty;
                        *v += amp * value;
                    }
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

    /// The texture at ground point `(x, y)` m, filtered over a footprint of `footprint_m`.
    #[inline(always)]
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
    pub(super) fn sample_layer(&self, u: f64, v: f64, lod: f64) -> f32 {
        self.layer_at(&self.layer_row(v, lod, None, 1.0), u)
    }
}

/// The texture's samples along one row of the ground (one `y`, one footprint), as
/// [`Texture::sample`] gives them bit for bit: what the row's samples share (the footprint's
/// level in every layer, the `y` half of every bilinear fetch) computed once for the row.
pub(super) struct RowSampler<'a> {
    texture: &'a Texture,
    /// The base layer, then each detail layer (none where it adds nothing at this footprint).
    layers: Vec<Option<LayerRow>>,
}

/// One layer of a [`RowSampler`]: its scale (none for the base), its finer level's fetch and,
/// when it blends, the next level's.
struct LayerRow {
    scale: Option<f64>,
    amplitude: f32,
    fine: RowFetch,
    coarse: Option<(RowFetch, f32)>,
}

/// The `y` half of a bilinear fetch at one level: where the row's texels start, and its weight.
struct RowFetch {
    level: usize,
    start: usize,
    ty: f32,
    mask: i64,
    stride: usize,
}

impl Texture {
    /// The row of samples at ground `y_m` (m, NED) and a footprint of `footprint_m`.
    pub(super) fn row_sampler(&self, y_m: f64, footprint_m: f64) -> RowSampler<'_> {
        let texels = (footprint_m / self.meters_per_texel).max(MIN_FOOTPRINT_TEXELS);
        let lod = fast_log2(texels);
        let v = y_m / self.meters_per_texel;
        let top = self.top as f64;
        let mut layers = vec![Some(self.layer_row(v, lod.clamp(0.0, top), None, 1.0))];
        for d in &self.detail {
            let lod_d = lod + d.lod_offset;
            layers.push(
                (lod_d < top).then(|| {
                    self.layer_row(v * d.scale, lod_d.max(0.0), Some(d.scale), d.amplitude)
                }),
            );
        }
        RowSampler {
            texture: self,
            layers,
        }
    }

    /// A layer's row at its `v` (texels, its scale applied) and level of detail `lod` in
    /// `[0, top]` (fixed point, as the texel coordinates): its finer mip level, and the next
    /// with its weight when it blends.
    #[inline(always)]
    fn layer_row(&self, v: f64, lod: f64, scale: Option<f64>, amplitude: f32) -> LayerRow {
        let lod = to_fixed(lod);
        let (l0, t) = ((lod >> FRAC_BITS) as usize, frac(lod));
        let y = to_fixed(v);
        LayerRow {
            scale,
            amplitude,
            fine: self.row_fetch(l0, y),
            coarse: (t > 0.0).then(|| (self.row_fetch(l0 + 1, y), t)),
        }
    }

    /// The `y` half of a bilinear fetch at `level` (clamped to the coarsest): level
    /// coordinates (an exact shift in fixed point) minus half a texel, for texel centres.
    #[inline(always)]
    fn row_fetch(&self, level: usize, y: i64) -> RowFetch {
        let level = level.min(self.top);
        let (n, offset) = self.levels[level & (MAX_LEVELS - 1)];
        let half = 1i64 << (FRAC_BITS - 1);
        let y = (y >> level) - half;
        let mask = n as i64 - 1;
        let stride = n + 1;
        RowFetch {
            level,
            start: offset + ((y >> FRAC_BITS) & mask) as usize * stride,
            ty: frac(y),
            mask,
            stride,
        }
    }

    /// A layer on its row at `u` (texels, its scale applied): trilinear between its levels.
    #[inline(always)]
    fn layer_at(&self, layer: &LayerRow, u: f64) -> f32 {
        let x = to_fixed(u);
        let a = self.fetch(&layer.fine, x);
        match &layer.coarse {
            Some((coarse, blend)) => a + (self.fetch(coarse, x) - a) * blend,
            None => a,
        }
    }

    /// The `x` half of a bilinear fetch on `row` at `x` (fixed point base texels, wrapped).
    #[inline(always)]
    fn fetch(&self, row: &RowFetch, x: i64) -> f32 {
        let half = 1i64 << (FRAC_BITS - 1);
        let x = (x >> row.level) - half;
        let tx = frac(x);
        let i = row.start + ((x >> FRAC_BITS) & row.mask) as usize;
        let stride = row.stride;
        // One bounds check (never failing: the indices are masked) for the four texels.
        let Some(q) = self.texels.get(i..i + stride + 2) else {
            return self.mean;
        };
        let top = q[0] + (q[1] - q[0]) * tx;
        let bottom = q[stride] + (q[stride + 1] - q[stride]) * tx;
        top + (bottom - top) * row.ty
    }
}

impl RowSampler<'_> {
    /// The texture at ground `x_m` (m, NED) on the row.
    #[inline(always)]
    pub(super) fn sample(&self, x_m: f64) -> f32 {
        let t = self.texture;
        let u = x_m / t.meters_per_texel;
        let mut value = 0.0;
        for (k, layer) in self.layers.iter().enumerate() {
            let Some(layer) = layer else { continue };
            let sampled = t.layer_at(layer, layer.scale.map_or(u, |s| u * s));
            if k == 0 {
                value = sampled;
            } else {
                value += layer.amplitude * (sampled - t.mean);
            }
        }
        value.clamp(0.0, 1.0)
    }
}

/// Mip levels at most: a side of `2^31` texels.
const MAX_LEVELS: usize = 32;

/// Fractional bits of the fixed-point texel coordinates: bilinear weights to 1/65536 texel.
pub(super) const FRAC_BITS: u32 = 16;
const FRAC_ONE: i64 = 1 << FRAC_BITS;
const FRAC_MASK: i64 = FRAC_ONE - 1;

/// The fractional part of a fixed-point number, in `[0, 1)`.
#[inline]
pub(super) fn frac(c: i64) -> f32 {
    (c & FRAC_MASK) as f32 * (1.0 / FRAC_ONE as f32)
}

/// `x` texels in fixed point, rounded: exact for `|x| < 2^35` texels (1.7 million km of 5 cm
/// texels); beyond, a wrong texel but never an index out of the texture (indices are masked).
///
/// Adding `1.5 * 2^52` to a double puts the rounded integer in the low mantissa bits: no
/// float-to-int conversion, which Rust saturates (and baseline x86-64 cannot floor).
#[inline]
pub(super) fn to_fixed(x: f64) -> i64 {
    const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5 * 2^52
    (x * FRAC_ONE as f64 + MAGIC).to_bits() as i64 - MAGIC.to_bits() as i64
}

/// The smallest footprint, base texels: below it every layer is at its finest level anyway.
pub(super) const MIN_FOOTPRINT_TEXELS: f64 = 1e-6;

/// `log2(x)` for a positive normal `x`, to about 0.01 (enough to pick and blend mip levels): the exponent
/// plus a quadratic fit of the mantissa.
#[inline]
pub(super) fn fast_log2(x: f64) -> f64 {
    let bits = x.to_bits();
    let exp = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000); // [1, 2)
    exp as f64 + (-0.344_845 * m + 2.024_658) * m - 1.674_873
}

fn smooth(t: f32) -> f32 {
    t * t * (3.0 - 2.0 * t)
}
#[cfg(test)]
mod tests {
    use super::*;

    /// An image tiles the ground at its scale, cropped to a power of two; a small, inconsistent
    /// or unscaled one is refused.
    #[test]
    fn an_image_is_a_texture_or_refused() {
        let img = GrayImage {
            width: 20,
            height: 17,
            data: (0..20 * 17).map(|k| (k % 20 * 12) as u8).collect(),
        };
        let t = Texture::from_image(&img, 0.1).unwrap();
        assert_eq!(t.levels[0].0, 16);
        // Texel (3, 2) is 36 gray levels; its centre is at 3.5 texels, 0.35 m.
        assert!((t.sample(0.35, 0.25, 1e-3) - 36.0 / 255.0).abs() < 1e-3);
        // It tiles: 16 texels on.
        assert_eq!(t.sample(0.35, 0.25, 1e-3), t.sample(0.35 + 1.6, 0.25, 1e-3));
        let short = GrayImage {
            data: vec![0; 10],
            ..img.clone()
        };
        let tiny = GrayImage {
            width: 7,
            height: 7,
            data: vec![0; 49],
        };
        for (im, s) in [(&short, 0.1), (&tiny, 0.1), (&img, 0.0), (&img, f64::NAN)] {
            assert!(Texture::from_image(im, s).is_err());
        }
    }

    #[test]
    fn a_row_sampler_gives_the_textures_samples_bit_for_bit() {
        // The procedural texture (its detail layers on and off with the footprint) and an image
        // one, rows and footprints from finer than a texel to coarser than the texture.
        let img = GrayImage {
            width: 64,
            height: 64,
            data: (0..64 * 64).map(|k| ((k * 37) % 256) as u8).collect(),
        };
        for t in [
            Texture::procedural(3),
            Texture::from_image(&img, 0.2).unwrap(),
        ] {
            for footprint in [1e-5, 3e-3, 0.05, 0.7, 6.0, 300.0] {
                for y in [-1234.567, -0.3, 0.0, 0.051, 17.25, 4096.1] {
                    let row = t.row_sampler(y, footprint);
                    for k in -40..40 {
                        let x = f64::from(k) * 0.37 * footprint.max(0.01);
                        assert_eq!(
                            row.sample(x).to_bits(),
                            t.sample(x, y, footprint).to_bits(),
                            "({x}, {y}) at {footprint}"
                        );
                    }
                }
            }
        }
    }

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

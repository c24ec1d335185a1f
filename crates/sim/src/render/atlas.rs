//! The fast render path: a cache of ground tiles (a clipmap) sampled once per pixel and level.
//!
//! Level `k` of the atlas holds the ground (texture and pad) on the grid of spacing `2^k` m,
//! each sample filtered over its spacing ([`Scene::ground`] at a footprint of `2^k`), in tiles
//! of [`TILE`] x [`TILE`] samples (plus the next row and column, so that a bilinear fetch stays
//! in one tile). A pixel whose footprint (the longer diagonal of the ground it covers, as in
//! the exact path) is `2^lambda` m blends levels `floor(lambda)` and `floor(lambda) + 1`
//! bilinearly: trilinear mip-mapping over the atlas. Tiles are rendered when first needed and
//! kept; the ground moves little between frames, so a frame renders few (a descent renders a
//! new level at each halving of the height). Past [`MAX_TILES`] the half used least recently
//! is dropped, so that a full cache costs no burst of tiles rendered again (a whole 900 x 900
//! frame needs about 340).
//!
//! Against the exact path the frame is slightly softer (the ground is filtered at the sample
//! spacing, then interpolated) and costs two bilinear fetches a pixel instead of six trilinear
//! layer fetches and four corner rays. A tile is a pure function of its key, so the cache
//! never changes a frame: the same pose renders the same frame whatever was rendered before.

use super::noise::{gray_level, FastNoise};
use super::scene::{Scene, SKY};
use super::texture::{fast_log2, to_fixed, FRAC_BITS};
use crate::vehicle::V3;
use multiversion::multiversion;
use nalgebra::Matrix3;
use ofio::{GrayImage, View};
use rustc_hash::FxHashMap;

/// Samples a tile side.
const TILE_BITS: u32 = 6;
const TILE: i64 = 1 << TILE_BITS;
/// A tile's row stride: [`TILE`] plus the first sample of the next tile.
const STRIDE: usize = TILE as usize + 1;
/// A tile's samples, row by row.
type Tile = [f32; STRIDE * STRIDE];
/// The finest level: `2^-14` m = 61 um (the section at 5 cm covers 0.17 mm a pixel).
const LEVEL_MIN: i32 = -14;
/// The coarsest level: 256 m.
const LEVEL_MAX: i32 = 8;
/// Tiles kept at most (17 KB each): past it the half used least recently is dropped before
/// the next row.
const MAX_TILES: usize = 2048;
/// Ground farther than this from the camera is drawn as the texture's mean (haze), m.
const MAX_RANGE_M: f64 = 20_000.0;

/// The cache of ground tiles.
#[derive(Debug, Clone, Default)]
pub struct Atlas {
    /// Tile keys to indices into `tiles` (Fx hashing: every row looks its first tiles up,
    /// and SipHash cost about 6 % of a frame's time).
    index: FxHashMap<(i32, i64, i64), usize>,
    tiles: Vec<Box<Tile>>,
    /// Per tile, the row it was last looked up in ([`Atlas::rows`] then).
    used: Vec<u64>,
    /// Rows rendered: the cache's clock.
    rows: u64,
    /// Tiles rendered since the atlas was made (for benchmarks and tests).
    pub tiles_rendered: u64,
}

impl Atlas {
    /// Tiles cached now.
    pub fn cached(&self) -> usize {
        self.tiles.len()
    }

    /// The index of tile `(tx, ty)` of `level`, rendered if it is not cached.
    fn tile(&mut self, scene: &Scene, level: i32, tx: i64, ty: i64) -> usize {
        if let Some(&i) = self.index.get(&(level, tx, ty)) {
            if let Some(u) = self.used.get_mut(i) {
                *u = self.rows;
            }
            return i;
        }
        let mut data: Box<Tile> = Box::new([0.0; STRIDE * STRIDE]);
        fill_tile(scene, level, tx, ty, &mut data);
        self.tiles.push(data);
        self.used.push(self.rows);
        self.tiles_rendered += 1;
        let i = self.tiles.len() - 1;
        self.index.insert((level, tx, ty), i);
        i
    }

    /// Start a row: past [`MAX_TILES`], keep the half used most recently (only between rows:
    /// a row's indices stay valid within it).
    fn next_row(&mut self) {
        self.rows += 1;
        if self.tiles.len() <= MAX_TILES {
            return;
        }
        let mut by_use: Vec<usize> = (0..self.tiles.len()).collect();
        by_use.sort_unstable_by_key(|&i| std::cmp::Reverse(self.used.get(i).copied()));
        let mut keep = vec![false; self.tiles.len()];
        for &i in by_use.iter().take(MAX_TILES / 2) {
            keep[i] = true;
        }
        let mut new_index = vec![usize::MAX; self.tiles.len()];
        let (mut tiles, mut used) = (Vec::new(), Vec::new());
        for (i, (t, u)) in self.tiles.drain(..).zip(self.used.drain(..)).enumerate() {
            if keep[i] {
                new_index[i] = tiles.len();
                tiles.push(t);
                used.push(u);
            }
        }
        (self.tiles, self.used) = (tiles, used);
        self.index.retain(|_, i| match new_index.get(*i) {
            Some(&n) if n != usize::MAX => {
                *i = n;
                true
            }
            _ => false,
        });
    }

    /// Level `slot.level` bilinear at ground `(x, y)` m.
    #[inline(always)]
    fn bilinear(&mut self, scene: &Scene, slot: &mut Slot, x: f64, y: f64) -> f32 {
        let (gx, gy) = (
            to_fixed(x * slot.inv_spacing),
            to_fixed(y * slot.inv_spacing),
        );
        self.bilinear_fixed(scene, slot, gx, gy)
    }

    /// Level `slot.level` bilinear at `(gx, gy)`, its sample coordinates in fixed point
    /// ([`FRAC_BITS`] fractional bits), through `slot` (the tile it used last).
    #[inline(always)]
    fn bilinear_fixed(&mut self, scene: &Scene, slot: &mut Slot, gx: i64, gy: i64) -> f32 {
        self.point(scene, slot, gx, gy);
        match self.tiles.get(slot.idx) {
            Some(t) => sample(t, gx, gy),
            None => scene.texture.mean,
        }
    }

    /// Point `slot` at the tile that holds `(gx, gy)` (fixed point), rendering it if needed.
    #[inline(always)]
    fn point(&mut self, scene: &Scene, slot: &mut Slot, gx: i64, gy: i64) {
        if !slot.holds(gx, gy) || slot.idx == usize::MAX {
            let (tx, ty) = (gx >> (FRAC_BITS + TILE_BITS), gy >> (FRAC_BITS + TILE_BITS));
            slot.idx = self.tile(scene, slot.level, tx, ty);
            (slot.tx, slot.ty) = (tx, ty);
        }
    }
}

/// Tile `(tx, ty)` of `level`: the ground at its samples, filtered over the level's spacing.
/// Compiled for AVX2 too, as [`render_rows`].
#[multiversion(targets("x86_64+avx+avx2+bmi1+bmi2+lzcnt+popcnt"))]
fn fill_tile(scene: &Scene, level: i32, tx: i64, ty: i64, data: &mut Tile) {
    let s = pow2(level);
    for (j, row) in data.chunks_exact_mut(STRIDE).enumerate() {
        let y = (ty * TILE + j as i64) as f64 * s;
        let xs = (0..).map(|i: i64| (tx * TILE + i) as f64 * s);
        // A row the pad may cross is read sample by sample; elsewhere its texture's levels and
        // the rows of texels it reads are found once (the same values bit for bit).
        let on_pad = scene
            .pad
            .as_ref()
            .is_some_and(|p| (y - p.centre_ned_m.y).abs() < p.half_extent_m());
        if on_pad {
            for (v, x) in row.iter_mut().zip(xs) {
                *v = scene.ground(x, y, s);
            }
        } else {
            let sampler = scene.texture.row_sampler(y, s);
            for (v, x) in row.iter_mut().zip(xs) {
                *v = sampler.sample(x);
            }
        }
    }
}

/// Tile `t` bilinear at `(gx, gy)` (fixed point, [`FRAC_BITS`] fractional bits), a point it
/// holds. The sample within the tile is a mask of the index (a floor for negative indices), so
/// the four samples are always in the tile: no bounds check.
#[inline(always)]
fn sample(t: &Tile, gx: i64, gy: i64) -> f32 {
    let (ix, iy) = (gx >> FRAC_BITS, gy >> FRAC_BITS);
    let (li, lj) = ((ix & (TILE - 1)) as usize, (iy & (TILE - 1)) as usize);
    let q = lj * STRIDE + li;
    let mask = (1i64 << FRAC_BITS) - 1;
    let scale = 1.0 / (1i64 << FRAC_BITS) as f32;
    let (fx, fy) = ((gx & mask) as f32 * scale, (gy & mask) as f32 * scale);
    let top = t[q] + (t[q + 1] - t[q]) * fx;
    let bottom = t[q + STRIDE] + (t[q + STRIDE + 1] - t[q + STRIDE]) * fx;
    top + (bottom - top) * fy
}

/// One atlas level as a chunk of pixels reads it: the level, and the tile it read last.
struct Slot {
    level: i32,
    inv_spacing: f64,
    tx: i64,
    ty: i64,
    idx: usize,
}

impl Slot {
    /// True when the slot's tile holds `(gx, gy)` (fixed point); a tile is a shift of the
    /// sample index (a floor for negative indices).
    #[inline(always)]
    fn holds(&self, gx: i64, gy: i64) -> bool {
        let shift = FRAC_BITS + TILE_BITS;
        // `g >> shift == t` exactly when `g` and `t << shift` agree above the shift: one
        // test for both axes.
        ((gx ^ (self.tx << shift)) | (gy ^ (self.ty << shift))) >> shift == 0
    }

    fn new(level: i32) -> Self {
        Self {
            level,
            inv_spacing: pow2(level.saturating_neg()),
            tx: 0,
            ty: 0,
            idx: usize::MAX,
        }
    }
}

/// `2^k` exactly, for `|k| < 1000` (built from the exponent bits: no libm call).
#[inline]
fn pow2(k: i32) -> f64 {
    f64::from_bits(((1023 + i64::from(k.clamp(-1000, 1000))) as u64) << 52)
}

/// The frame of `view` from the camera at `pos` with axes `r` (body to NED), through the atlas.
pub(super) struct AtlasPath<'a> {
    pub(super) scene: &'a Scene,
    pub(super) f_px: f64,
    pub(super) noise_sigma: f64,
    /// The exposure's gain on the brightness, before the noise.
    pub(super) exposure_gain: f32,
    pub(super) view: &'a View,
}

impl AtlasPath<'_> {
    /// Render, the noise under `noise_key`.
    pub(super) fn render(
        &self,
        atlas: &mut Atlas,
        r: &Matrix3<f64>,
        pos: &V3,
        noise_key: u64,
    ) -> GrayImage {
        let mut img = GrayImage::new(self.view.width, self.view.height);
        render_rows(self, atlas, r, pos, noise_key, &mut img.data);
        img
    }

    /// One row of the view into `out`, in chunks of at most [`CHUNK_CAMERA_PX`] camera pixels
    /// that share a level of detail (the footprint at the chunk's middle pixel: within a chunk
    /// it changes by a few per cent).
    ///
    /// Within a chunk on open ground the ground points of the pixel centres are interpolated
    /// linearly between the exact points at its ends (in fixed point: an add a pixel), checked
    /// at the chunk's middle against the exact point: a chunk whose perspective bends more than
    /// [`MAX_BEND`] of a sample, or that may meet a sphere or the horizon, is traced pixel by
    /// pixel.
    ///
    /// In three passes: every chunk planned (its levels, on open ground its quadratic), the
    /// open chunks' coordinates stepped [`LANES`] chunks at a time ([`step_open_chunks`]), then
    /// every chunk read and turned to gray levels in order.
    #[inline(always)]
    fn render_row(
        &self,
        atlas: &mut Atlas,
        r: &Matrix3<f64>,
        pos: &V3,
        (row, out, draws): (usize, &mut [u8], &[f64]),
        scratch: &mut RowScratch,
    ) {
        let (view, f) = (self.view, self.f_px);
        let (r0, r1) = (r.column(0).into_owned(), r.column(1).into_owned());
        let v = view.v0 + (row as f64 + 0.5) * view.step;
        let ray = |col: f64| {
            let u = view.u0 + (col + 0.5) * view.step;
            r0 * (u / f) + r1 * (v / f) + r.column(2)
        };
        let chunk = ((CHUNK_CAMERA_PX / view.step) as usize).clamp(4, CHUNK_MAX_PX);
        scratch.plans.clear();
        for (k, out) in out.chunks(chunk).enumerate() {
            let (c0, m) = ((k * chunk) as f64, out.len());
            let middle = ray(c0 + (m / 2) as f64);
            let lambda = self
                .lod(pos, &middle, &r0, &r1)
                .unwrap_or(f64::from(LEVEL_MAX));
            let lf = to_fixed(lambda.clamp(f64::from(LEVEL_MIN), f64::from(LEVEL_MAX - 1)));
            let level = (lf >> FRAC_BITS) as i32;
            let blend = (lf & ((1i64 << FRAC_BITS) - 1)) as f32 / (1i64 << FRAC_BITS) as f32;
            let ends = (ray(c0), middle, ray(c0 + m as f64));
            let quarter = ray(c0 + (m / 4) as f64);
            let open = self.open_ground(pos, &ends, &quarter, m, pow2(level.saturating_neg()));
            scratch.plans.push(ChunkPlan {
                level,
                blend,
                open,
                first_ray: ends.0,
            });
        }
        scratch.g.resize(out.len(), (0, 0));
        step_open_chunks(&scratch.plans, chunk, &mut scratch.g);
        let mut noise_buf = [0.0f32; CHUNK_MAX_PX];
        // The two levels a chunk reads, kept from chunk to chunk while the level holds (a
        // slot remembers its tile).
        let mut slots = (Slot::new(i32::MIN), Slot::new(i32::MIN));
        let step = r0 * (view.step / f);
        for (k, (out, plan)) in out.chunks_mut(chunk).zip(&scratch.plans).enumerate() {
            if slots.0.level != plan.level {
                slots = (Slot::new(plan.level), Slot::new(plan.level + 1));
            }
            let values = &mut noise_buf[..out.len()];
            match plan.open {
                Some(_) => {
                    let g = scratch.g.get(k * chunk..).unwrap_or(&[]);
                    self.open_chunk(atlas, &mut slots, plan.blend, g, values);
                }
                None => {
                    let mut d = plan.first_ray;
                    for value in values.iter_mut() {
                        *value = self.pixel(atlas, &mut slots, plan.blend, pos, &d);
                        d += step;
                    }
                }
            }
            let draws = draws.get(k * chunk..).unwrap_or(&[]);
            self.to_gray(values, out, draws);
        }
    }

    /// The values of an open-ground chunk from its pixels' sample coordinates `g` (in
    /// `slots.0`'s level, fixed point; at least as many as `values`): read in runs that stay in
    /// one tile of each level read, the tiles looked up once a run.
    #[inline(always)]
    fn open_chunk(
        &self,
        atlas: &mut Atlas,
        slots: &mut (Slot, Slot),
        blend: f32,
        g: &[(i64, i64)],
        values: &mut [f32],
    ) {
        let g = g.get(..values.len()).unwrap_or(g);
        let mut k = 0;
        while let Some(&(gx, gy)) = g.get(k) {
            atlas.point(self.scene, &mut slots.0, gx, gy);
            if blend > 0.0 {
                atlas.point(self.scene, &mut slots.1, gx >> 1, gy >> 1);
            }
            let tile = |s: &Slot| atlas.tiles.get(s.idx).map(|t| &**t);
            let (Some(t0), t1) = (tile(&slots.0), tile(&slots.1)) else {
                // Not reached: `point` leaves the slot on a cached tile.
                values
                    .iter_mut()
                    .skip(k)
                    .for_each(|v| *v = self.scene.texture.mean);
                return;
            };
            // While `slots.0` holds a point, `slots.1` (the next level, pointed at the run's
            // first point) holds it too: its tile index is the first's halved
            // (`(g >> 1) >> s == (g >> s) >> 1`), so only the first is checked.
            let s0 = &slots.0;
            let run = g[k..]
                .iter()
                .position(|&(gx, gy)| !s0.holds(gx, gy))
                .map_or(g.len(), |n| k + n);
            let (pixels, out) = (&g[k..run], values.get_mut(k..run).unwrap_or(&mut []));
            match t1.filter(|_| blend > 0.0) {
                Some(t1) => {
                    for (value, &(gx, gy)) in out.iter_mut().zip(pixels) {
                        let a0 = sample(t0, gx, gy);
                        *value = a0 + (sample(t1, gx >> 1, gy >> 1) - a0) * blend;
                    }
                }
                None => {
                    for (value, &(gx, gy)) in out.iter_mut().zip(pixels) {
                        *value = sample(t0, gx, gy);
                    }
                }
            }
            k = run;
        }
    }

    /// The chunk's values to gray levels with the sensor's noise, `draws` the chunk's (zero
    /// mean, unit variance; none without noise).
    #[inline(always)]
    fn to_gray(&self, values: &[f32], out: &mut [u8], draws: &[f64]) {
        // The brightness, then the exposure's gain (x 1 is exact: the frames without a step are
        // bit for bit what they were), then the noise; `gray_level` clips.
        let gain = self.exposure_gain;
        if self.noise_sigma > 0.0 {
            let sigma = self.noise_sigma;
            for ((px, value), draw) in out.iter_mut().zip(values).zip(draws) {
                *px = gray_level(value.clamp(0.0, 1.0) * gain, sigma * draw);
            }
        } else {
            for (px, value) in out.iter_mut().zip(values) {
                *px = gray_level(value.clamp(0.0, 1.0) * gain, 0.0);
            }
        }
    }

    /// For a chunk of `m` pixels with the rays `(first, middle, one past the last)`: the sample
    /// coordinates (at `inv_spacing` samples a metre) of its pixels as a quadratic through the exact points
    /// at its ends and middle, when the chunk is open ground (no sphere near, the ground in
    /// front) and the quadratic is within [`MAX_BEND`] of a sample of the exact point at its
    /// first quarter; `None` otherwise.
    #[inline(always)]
    fn open_ground(
        &self,
        pos: &V3,
        (first, middle, end): &(V3, V3, V3),
        quarter: &V3,
        m: usize,
        inv_spacing: f64,
    ) -> Option<Quadratic> {
        let h = -pos.z;
        if !(first.z > 1e-9 && end.z > 1e-9 && h > 0.0) {
            return None;
        }
        if self
            .scene
            .spheres
            .iter()
            .any(|s| near_sphere(pos, s, first, end))
        {
            return None;
        }
        let ground = |d: &V3| {
            let t = h / d.z;
            (t * (d.x.abs() + d.y.abs() + d.z) <= MAX_RANGE_M).then(|| {
                [
                    (pos.x + t * d.x) * inv_spacing,
                    (pos.y + t * d.y) * inv_spacing,
                ]
            })
        };
        let (a, b, c, check) = (
            ground(first)?,
            ground(middle)?,
            ground(end)?,
            ground(quarter)?,
        );
        let half = (m / 2) as f64;
        let q = Quadratic::through(a, b, c, half, m as f64);
        let at = q.at((m / 4) as f64);
        let bend = (at[0] - check[0]).abs() + (at[1] - check[1]).abs();
        (bend <= MAX_BEND).then_some(q)
    }

    /// `log2` of the footprint (m) of the pixel whose centre's ray is `pos + t d`: the longer
    /// diagonal of the ground under it, as the exact path measures it. `None` off the ground.
    #[inline(always)]
    fn lod(&self, pos: &V3, d: &V3, r0: &V3, r1: &V3) -> Option<f64> {
        let h = -pos.z;
        if !(d.z > 1e-9 && h > 0.0) {
            return None;
        }
        let t = h / d.z;
        // The ground under one view pixel along u and v: (t step / f) (r_i - (r_i.z / d_z) d).
        let a = t * self.view.step / self.f_px;
        let (cu, cv) = (r0.z / d.z, r1.z / d.z);
        let du = [a * (r0.x - cu * d.x), a * (r0.y - cu * d.y)];
        let dv = [a * (r1.x - cv * d.x), a * (r1.y - cv * d.y)];
        let diag1 = (du[0] + dv[0]).powi(2) + (du[1] + dv[1]).powi(2);
        let diag2 = (du[0] - dv[0]).powi(2) + (du[1] - dv[1]).powi(2);
        Some(0.5 * fast_log2(diag1.max(diag2).max(1e-30)))
    }

    /// The value of the pixel whose centre's ray is `pos + t d`, from the two levels of
    /// `slots` blended by `blend`.
    #[inline(always)]
    fn pixel(
        &self,
        atlas: &mut Atlas,
        slots: &mut (Slot, Slot),
        blend: f32,
        pos: &V3,
        d: &V3,
    ) -> f32 {
        let scene = self.scene;
        if !scene.spheres.is_empty() {
            if let Some((_, shade)) = scene.sphere_hit(pos, d) {
                return shade;
            }
        }
        let h = -pos.z;
        if !(d.z > 1e-9 && h > 0.0) {
            return SKY;
        }
        let t = h / d.z;
        if t * (d.x.abs() + d.y.abs() + d.z) > MAX_RANGE_M {
            return scene.texture.mean;
        }
        let (x, y) = (pos.x + t * d.x, pos.y + t * d.y);
        let a0 = atlas.bilinear(scene, &mut slots.0, x, y);
        if blend <= 0.0 {
            return a0;
        }
        let a1 = atlas.bilinear(scene, &mut slots.1, x, y);
        a0 + (a1 - a0) * blend
    }
}

/// The rows of `path`'s view into `data`, the noise under `noise_key`.
///
/// Compiled also for x86-64's AVX2 level (with BMI and LZCNT), chosen at run time where the CPU
/// has it: the same frame bit for bit (the same IEEE operations in the same order, Rust never
/// fusing a multiply and an add; `cargo xtask guard` holds every flight's hash). `cargo bench
/// -p ofsim --bench sim -- render` times it.
#[multiversion(targets("x86_64+avx+avx2+bmi1+bmi2+lzcnt+popcnt"))]
fn render_rows(
    path: &AtlasPath<'_>,
    atlas: &mut Atlas,
    r: &Matrix3<f64>,
    pos: &V3,
    noise_key: u64,
    data: &mut [u8],
) {
    let w = path.view.width as usize;
    let mut draws = vec![0.0f64; if path.noise_sigma > 0.0 { w } else { 0 }];
    let mut scratch = RowScratch::default();
    for (row, out) in data.chunks_mut(w.max(1)).enumerate() {
        atlas.next_row();
        if !draws.is_empty() {
            row_draws(noise_key, row as u64, &mut draws);
        }
        path.render_row(atlas, r, pos, (row, out, &draws), &mut scratch);
    }
}

/// A chunk of a row as planned before its pixels are read: its level of detail, and on open
/// ground the quadratic of its sample coordinates.
#[derive(Debug, Clone, Copy)]
struct ChunkPlan {
    /// The finer of the two atlas levels it reads.
    level: i32,
    /// The weight of the coarser.
    blend: f32,
    /// Its sample coordinates in `level`, on open ground.
    open: Option<Quadratic>,
    /// The ray of its first pixel's centre.
    first_ray: V3,
}

/// A row's plans and its open chunks' sample coordinates, kept from row to row.
#[derive(Debug, Default)]
struct RowScratch {
    plans: Vec<ChunkPlan>,
    /// Per pixel of the row, its sample coordinates (fixed point) where its chunk is open.
    g: Vec<(i64, i64)>,
}

/// Open chunks stepped together: the forward differences of a chunk are a chain from pixel to
/// pixel (an add's latency a pixel), those of different chunks are not.
const LANES: usize = 4;

/// The sample coordinates of every open chunk of `plans` (chunks of `chunk` pixels, the last
/// maybe shorter) into `g` at its pixels: each chunk's quadratic stepped pixel by pixel as
/// [`Quadratic::advance`] does, bit for bit, [`LANES`] chunks of full length at a time.
#[inline(always)]
fn step_open_chunks(plans: &[ChunkPlan], chunk: usize, g: &mut [(i64, i64)]) {
    let mut group = [(0usize, Quadratic::default()); LANES];
    let mut n = 0;
    for (k, p) in plans.iter().enumerate() {
        let Some(q) = p.open else { continue };
        if (k + 1) * chunk > g.len() {
            step_one(k, q, chunk, g);
            continue;
        }
        if let Some(slot) = group.get_mut(n) {
            *slot = (k, q);
            n += 1;
        }
        if n == LANES {
            step_lanes(&group, chunk, g);
            n = 0;
        }
    }
    for &(k, q) in group.iter().take(n) {
        step_one(k, q, chunk, g);
    }
}

/// Open chunk `k`'s sample coordinates into `g`, stepped pixel by pixel.
#[inline(always)]
fn step_one(k: usize, mut q: Quadratic, chunk: usize, g: &mut [(i64, i64)]) {
    let end = ((k + 1) * chunk).min(g.len());
    for p in g.get_mut(k * chunk..end).unwrap_or(&mut []) {
        *p = (to_fixed(q.x[0]), to_fixed(q.y[0]));
        q.advance();
    }
}

/// [`LANES`] full-length open chunks `group` stepped together into `g`.
#[inline(always)]
fn step_lanes(group: &[(usize, Quadratic)], chunk: usize, g: &mut [(i64, i64)]) {
    let mut x = [[0.0f64; LANES]; 3];
    let mut y = [[0.0f64; LANES]; 3];
    let mut at = [0usize; LANES];
    for (l, (k, q)) in group.iter().enumerate().take(LANES) {
        for d in 0..3 {
            x[d][l] = q.x[d];
            y[d][l] = q.y[d];
        }
        at[l] = k * chunk;
    }
    for j in 0..chunk {
        for l in 0..LANES {
            if let Some(p) = g.get_mut(at[l] + j) {
                *p = (to_fixed(x[0][l]), to_fixed(y[0][l]));
            }
            x[0][l] += x[1][l];
            x[1][l] += x[2][l];
            y[0][l] += y[1][l];
            y[1][l] += y[2][l];
        }
    }
}

/// Row `row`'s noise draws of the frame under `key`, as many as `out` holds: the row's
/// [`FastNoise`] stream from its start. Compiled also for AVX-512 (its 64-bit multiply makes
/// SplitMix64 eight draws a register) and AVX2, chosen at run time: integer arithmetic and
/// the same IEEE operations in the same order, so the same draws bit for bit on every CPU.
#[multiversion(targets(
    "x86_64+avx+avx2+avx512f+avx512dq+avx512vl+avx512bw+bmi1+bmi2+lzcnt+popcnt",
    "x86_64+avx+avx2+bmi1+bmi2+lzcnt+popcnt"
))]
fn row_draws(key: u64, row: u64, out: &mut [f64]) {
    FastNoise::new(key, row).fill(out);
}

/// A chunk's sample coordinates, pixel by pixel: a quadratic in the pixel index stepped by
/// forward differences (`x[0]` the value, `x[1]` its first difference, `x[2]` its second).
#[derive(Debug, Clone, Copy, Default)]
struct Quadratic {
    x: [f64; 3],
    y: [f64; 3],
}

impl Quadratic {
    /// Through `a` at 0, `b` at `s_b` and `c` at `s_c`.
    fn through(a: [f64; 2], b: [f64; 2], c: [f64; 2], s_b: f64, s_c: f64) -> Self {
        let coeffs = |k: usize| {
            // p(s) = a + B s + C s^2.
            let (db, dc) = (b[k] - a[k], c[k] - a[k]);
            let cc = (db / s_b - dc / s_c) / (s_b - s_c);
            let bb = dc / s_c - cc * s_c;
            [a[k], bb + cc, 2.0 * cc]
        };
        Self {
            x: coeffs(0),
            y: coeffs(1),
        }
    }

    /// The value at pixel `s` (evaluated, not stepped).
    fn at(&self, s: f64) -> [f64; 2] {
        let eval = |p: &[f64; 3]| {
            let cc = 0.5 * p[2];
            p[0] + (p[1] - cc) * s + cc * s * s
        };
        [eval(&self.x), eval(&self.y)]
    }

    /// To the next pixel.
    #[inline(always)]
    fn advance(&mut self) {
        self.x[0] += self.x[1];
        self.x[1] += self.x[2];
        self.y[0] += self.y[1];
        self.y[1] += self.y[2];
    }
}

/// Camera pixels a chunk of a row spans at most (32 view pixels at full resolution, fewer
/// binned).
const CHUNK_CAMERA_PX: f64 = 32.0;
/// View pixels a chunk spans at most.
const CHUNK_MAX_PX: usize = CHUNK_CAMERA_PX as usize;

/// The most a chunk's perspective may bend away from the straight line between its ends, in
/// samples of its level: beyond, it is traced pixel by pixel.
const MAX_BEND: f64 = 1.0 / 32.0;

/// True when the rays between `first` and `end` from `pos` may meet sphere `s` (or `pos` is
/// inside it): the angle between the sphere's centre and the chunk's middle direction is
/// within the sphere's angular radius plus half the chunk's span.
fn near_sphere(pos: &V3, s: &super::scene::Sphere, first: &V3, end: &V3) -> bool {
    let oc = s.center_ned_m - pos;
    let dist = oc.norm();
    if dist <= s.radius_m * 1.001 {
        return true;
    }
    let (a, b) = (first.normalize(), end.normalize());
    let mid = (a + b).normalize();
    let half_span = 0.5 * a.dot(&b).clamp(-1.0, 1.0).acos();
    let alpha = (s.radius_m / dist).asin();
    mid.dot(&(oc / dist)).clamp(-1.0, 1.0).acos() <= alpha + half_span + 1e-3
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rows_draws_are_its_noise_stream_on_every_target() {
        // `row_draws` runs the version the CPU picks (AVX-512, AVX2 or the baseline): its draws
        // must be the row's stream drawn one by one, bit for bit.
        for (key, row) in [(0u64, 0u64), (42, 7), (u64::MAX, 899)] {
            for len in [0usize, 1, 7, 8, 9, 200, 900] {
                let mut draws = vec![0.0; len];
                row_draws(key, row, &mut draws);
                let mut one = FastNoise::new(key, row);
                for (k, d) in draws.iter().enumerate() {
                    assert_eq!(
                        d.to_bits(),
                        one.next().to_bits(),
                        "key {key} row {row} draw {k}"
                    );
                }
            }
        }
    }
}

//! The corruption suite: pairs of sections made from a larger frame with an exactly known
//! `A|b`, clean and corrupted the ways outdoor frames are, to measure what an estimator
//! handles and whether its quality warns when it does not.
//!
//! Both sections of a pair are sampled from a continuous [`Source`] (a procedural texture, or a
//! frame read bicubically) at the points affine maps that differ by the pair's `A|b` send them
//! to, the first by a random subpixel shift, so that the truth is exact. The classes
//! ([`Class`]):
//!
//! | class | `curr` | truth |
//! |---|---|---|
//! | `shift` | moved 0-50 px in a random direction | the shift |
//! | `rotation` | turned 2-20 deg (and moved up to 3 px) | the rotation |
//! | `scale` | scaled 0.9-1.1 | the scale |
//! | `brightness` | moved up to 3 px, gray levels times 0.8 or 1.2 | the shift |
//! | `blur` | moved up to 3 px, Gaussian blur sigma 1-3 px | the shift |
//! | `noise` | moved up to 3 px, Gaussian noise sigma 5-20 gray levels | the shift |
//! | `occlusion` | moved up to 3 px, a quarter or half of it covered by another frame's patch | the shift (of what is not covered) |
//! | `unrelated` | a section of another frame | none: no estimate is right |
//!
//! An estimate's error is the largest distance between where it and the truth put the
//! section's four corners ([`corner_error_px`]); for `unrelated`, any estimate is wrong.
//!
//! [`suite_at`] makes the pairs at other levels: [`levels_beyond`] goes past the suite's (to
//! 150 px, 180 deg, ...), for what an estimator should refuse rather than get wrong.

use crate::prior::Prior;
use crate::GrayImage;
use opencv::core::{self, Mat, Size};
use opencv::imgproc;
use opencv::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::fmt;

/// A continuous image the suite samples sections from: gray levels (0-255) at any point, in
/// pixels of the section's scale from the source's centre.
pub trait Source {
    /// The gray level at `(x, y)`.
    fn at(&self, x: f64, y: f64) -> f64;
}

/// Repetitive ground over a source: `128 + 60 sin(2 pi x / period) sin(2 pi y / period)` gray
/// levels (crop rows, tiled roofs: it repeats itself `period / sqrt(2)` px away along the
/// diagonals), mixed with `share` of `ground`.
#[derive(Debug, Clone)]
pub struct Repetitive<S> {
    /// The pattern's period, px.
    pub period_px: f64,
    /// The share of `ground` in the mix, 0-1.
    pub share: f64,
    /// The ground mixed in.
    pub ground: S,
}

impl<S: Source> Source for Repetitive<S> {
    fn at(&self, x: f64, y: f64) -> f64 {
        let w = std::f64::consts::TAU / self.period_px;
        let pattern = 128.0 + 60.0 * (w * x).sin() * (w * y).sin();
        (1.0 - self.share) * pattern + self.share * self.ground.at(x, y)
    }
}

/// A frame as a continuous source: bicubic (Catmull-Rom) between its pixels, its edges
/// mirrored. Interpolation smooths a frame's finest detail a little and differs with the
/// subpixel phase: estimates on a frame source carry a few hundredths of a pixel of it (the
/// `photo_phases` example measures how much, against frames on the photo's own pixels).
#[derive(Debug, Clone)]
pub struct FrameSource {
    frame: GrayImage,
}

impl FrameSource {
    /// From a frame at least [`min_source_side`] px a side for sections of `side`.
    pub fn new(frame: GrayImage, side: u32) -> Result<Self, CorruptError> {
        let needed = min_source_side(side);
        if frame.width < needed || frame.height < needed {
            return Err(CorruptError::SourceTooSmall {
                size: (frame.width, frame.height),
                needed,
            });
        }
        Ok(Self { frame })
    }

    fn px(&self, x: i64, y: i64) -> f64 {
        let (w, h) = (i64::from(self.frame.width), i64::from(self.frame.height));
        let mirror = |i: i64, n: i64| {
            let p = 2 * (n - 1);
            let m = i.rem_euclid(p.max(1));
            if m < n {
                m
            } else {
                p - m
            }
        };
        let (x, y) = (mirror(x, w), mirror(y, h));
        self.frame
            .data
            .get((y * w + x) as usize)
            .map_or(0.0, |v| f64::from(*v))
    }
}

fn catmull_rom(t: f64) -> [f64; 4] {
    let (t2, t3) = (t * t, t * t * t);
    [
        0.5 * (-t3 + 2.0 * t2 - t),
        0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
        0.5 * (-3.0 * t3 + 4.0 * t2 + t),
        0.5 * (t3 - t2),
    ]
}

impl Source for FrameSource {
    fn at(&self, x: f64, y: f64) -> f64 {
        let cx = (f64::from(self.frame.width) - 1.0) / 2.0 + x;
        let cy = (f64::from(self.frame.height) - 1.0) / 2.0 + y;
        let (x0, y0) = (cx.floor(), cy.floor());
        let (wx, wy) = (catmull_rom(cx - x0), catmull_rom(cy - y0));
        let (ix, iy) = (x0 as i64, y0 as i64);
        let mut acc = 0.0;
        for (j, wyj) in wy.iter().enumerate() {
            for (i, wxi) in wx.iter().enumerate() {
                acc += wyj * wxi * self.px(ix - 1 + i as i64, iy - 1 + j as i64);
            }
        }
        acc
    }
}

/// The kinds of pair in the suite.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Class {
    /// A pure shift.
    Shift,
    /// A rotation.
    Rotation,
    /// A scale.
    Scale,
    /// An exposure step.
    Brightness,
    /// Blur.
    Blur,
    /// Sensor noise.
    Noise,
    /// Part of the frame covered.
    Occlusion,
    /// Two unrelated frames.
    Unrelated,
}

impl Class {
    /// Every class, in the table's order.
    pub const ALL: [Self; 8] = [
        Self::Shift,
        Self::Rotation,
        Self::Scale,
        Self::Brightness,
        Self::Blur,
        Self::Noise,
        Self::Occlusion,
        Self::Unrelated,
    ];

    /// Its name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Shift => "shift",
            Self::Rotation => "rotation",
            Self::Scale => "scale",
            Self::Brightness => "brightness",
            Self::Blur => "blur",
            Self::Noise => "noise",
            Self::Occlusion => "occlusion",
            Self::Unrelated => "unrelated",
        }
    }
}

/// One pair of the suite.
#[derive(Debug, Clone)]
pub struct Case {
    /// Its class.
    pub class: Class,
    /// The class's parameter: the shift (px), the angle (deg), the scale, the gain, the blur
    /// sigma (px), the noise sigma (gray levels), the covered share; 0 for `unrelated`.
    pub level: f64,
    /// The first section.
    pub prev: GrayImage,
    /// The second.
    pub curr: GrayImage,
    /// The true `A|b` (centred coordinates), none for unrelated frames.
    pub truth: Option<Prior>,
}

/// Why a suite could not be made.
#[derive(Debug, Clone, PartialEq)]
pub enum CorruptError {
    /// A source frame is too small for the sections and their largest shift.
    SourceTooSmall {
        /// Its size.
        size: (u32, u32),
        /// The smallest side needed.
        needed: u32,
    },
    /// OpenCV failed.
    OpenCv(String),
    /// A section side or a count out of its range ([`suite_at`]).
    BadParameter(crate::param_range::BadParameter),
}

impl fmt::Display for CorruptError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BadParameter(p) => p.fmt(f),
            Self::SourceTooSmall { size, needed } => write!(
                f,
                "a {} x {} px frame is too small for the corruption suite ({needed} px a side needed)",
                size.0, size.1
            ),
            Self::OpenCv(s) => write!(f, "OpenCV: {s}"),
        }
    }
}

impl std::error::Error for CorruptError {}

impl From<opencv::Error> for CorruptError {
    fn from(e: opencv::Error) -> Self {
        Self::OpenCv(e.to_string())
    }
}

/// The largest shift of the suite, px.
pub const MAX_SHIFT_PX: f64 = 50.0;

/// The shift magnitudes of the `shift` class, px (the motion range's steps).
pub const SHIFTS_PX: [f64; 8] = [0.5, 5.0, 10.0, 20.0, 30.0, 40.0, 45.0, 50.0];

/// The smallest source side for sections of `side`: room for the largest shift, a 20 deg
/// rotation and a 1.1 scale around the centre.
pub fn min_source_side(side: u32) -> u32 {
    (f64::from(side) * 1.1 * 1.42 + 2.0 * MAX_SHIFT_PX + 8.0).ceil() as u32
}

/// The suite's pairs of `side x side` sections from `source`, with `other` for the occlusions
/// and the unrelated frames; `per_level` pairs for each level of each class, every draw from
/// `seed`. A side outside 32-1024 px or more than [`MAX_PER_LEVEL`] pairs a level is refused
/// before anything is drawn.
pub fn suite(
    source: &dyn Source,
    other: &dyn Source,
    side: u32,
    per_level: usize,
    seed: u64,
) -> Result<Vec<Case>, CorruptError> {
    suite_at(source, other, side, per_level, seed, levels)
}

/// The most pairs a level of a class.
pub const MAX_PER_LEVEL: usize = 10_000;

/// [`suite`] at other levels of each class: [`levels`] (the suite's) or [`levels_beyond`].
pub fn suite_at(
    source: &dyn Source,
    other: &dyn Source,
    side: u32,
    per_level: usize,
    seed: u64,
    levels: fn(Class) -> &'static [f64],
) -> Result<Vec<Case>, CorruptError> {
    use crate::param_range::require;
    let sides = "32 (the estimators' smallest frame) to 1024 px";
    require((32..=1024).contains(&side), "side", side, sides)
        .map_err(CorruptError::BadParameter)?;
    require(
        (1..=MAX_PER_LEVEL).contains(&per_level),
        "per_level",
        per_level,
        "1 to 10000",
    )
    .map_err(CorruptError::BadParameter)?;
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    let mut cases = Vec::new();
    for class in Class::ALL {
        for &level in levels(class) {
            for _ in 0..per_level {
                cases.push(case(source, other, side, class, level, &mut r)?);
            }
        }
    }
    Ok(cases)
}

/// Levels past the suite's, each class: what an estimator should refuse, or flag with a low
/// quality, rather than pass wrong (`cargo run --release -p ofvision --example beyond_suite`).
/// [`min_source_side`] covers the suite's levels only: a [`FrameSource`] this small is read
/// mirrored past its edges at these (a texture source has no edges).
pub fn levels_beyond(class: Class) -> &'static [f64] {
    match class {
        Class::Shift => &[55.0, 60.0, 70.0, 80.0, 100.0, 150.0],
        Class::Rotation => &[25.0, 30.0, 45.0, 90.0, 180.0],
        Class::Scale => &[0.6, 0.7, 0.8, 1.25, 1.5],
        Class::Brightness => &[0.4, 0.6, 1.5, 2.0],
        Class::Blur => &[4.0, 6.0],
        Class::Noise => &[30.0, 40.0, 60.0],
        Class::Occlusion => &[0.75, 0.9],
        Class::Unrelated => &[0.0],
    }
}

/// The suite's levels, each class (the table of the module's doc).
pub fn levels(class: Class) -> &'static [f64] {
    match class {
        Class::Shift => &SHIFTS_PX,
        Class::Rotation => &[2.0, 5.0, 10.0, 20.0],
        Class::Scale => &[0.9, 0.95, 1.05, 1.1],
        Class::Brightness => &[0.8, 1.2],
        Class::Blur => &[1.0, 2.0, 3.0],
        Class::Noise => &[5.0, 10.0, 20.0],
        Class::Occlusion => &[0.25, 0.5],
        Class::Unrelated => &[0.0],
    }
}

/// One case of `class` at `level`.
fn case(
    source: &dyn Source,
    other: &dyn Source,
    side: u32,
    class: Class,
    level: f64,
    r: &mut ChaCha8Rng,
) -> Result<Case, CorruptError> {
    let dir = r.random_range(0.0..std::f64::consts::TAU);
    let small = r.random_range(0.0..3.0);
    let (sx, sy) = (small * dir.cos(), small * dir.sin());
    let truth = match class {
        Class::Shift => shift(level * dir.cos(), level * dir.sin()),
        Class::Rotation => similarity(level.to_radians() * sign(r), 1.0, sx, sy),
        Class::Scale => similarity(0.0, level, sx, sy),
        Class::Unrelated => Prior::IDENTITY,
        _ => shift(sx, sy),
    };
    let jitter = (r.random_range(-0.5..0.5), r.random_range(-0.5..0.5));
    // A level whose map has no inverse (a scale of 0, a shift of infinity) has no section.
    let drawn = |s: &dyn Source, map: &Prior| {
        section(s, side, map).ok_or_else(|| {
            CorruptError::BadParameter(crate::param_range::bad(
                "level",
                level,
                "a level whose map is finite and invertible (a scale above 0)",
            ))
        })
    };
    let prev = drawn(source, &shift(jitter.0, jitter.1))?;
    let curr_map = compose(&truth, &shift(jitter.0, jitter.1));
    let mut curr = match class {
        Class::Unrelated => drawn(other, &shift(jitter.0, jitter.1))?,
        _ => drawn(source, &curr_map)?,
    };
    match class {
        Class::Brightness => curr = scaled(&curr, level),
        Class::Blur => curr = blurred(&curr, level)?,
        Class::Noise => curr = noisy(&curr, level, r),
        Class::Occlusion => {
            let patch = drawn(other, &Prior::IDENTITY)?;
            curr = occluded(&curr, &patch, level, r);
        }
        _ => {}
    }
    Ok(Case {
        class,
        level,
        prev,
        curr,
        truth: (class != Class::Unrelated).then_some(truth),
    })
}

fn sign(r: &mut ChaCha8Rng) -> f64 {
    if r.random::<bool>() {
        1.0
    } else {
        -1.0
    }
}

fn shift(dx: f64, dy: f64) -> Prior {
    Prior {
        a: [[1.0, 0.0], [0.0, 1.0]],
        b_px: [dx, dy],
    }
}

fn similarity(angle_rad: f64, scale: f64, dx: f64, dy: f64) -> Prior {
    let (s, c) = angle_rad.sin_cos();
    Prior {
        a: [[scale * c, -scale * s], [scale * s, scale * c]],
        b_px: [dx, dy],
    }
}

/// `outer` after `inner`.
fn compose(outer: &Prior, inner: &Prior) -> Prior {
    let a = std::array::from_fn(|i| {
        std::array::from_fn(|j| outer.a[i][0] * inner.a[0][j] + outer.a[i][1] * inner.a[1][j])
    });
    let b = std::array::from_fn(|i| {
        outer.a[i][0] * inner.b_px[0] + outer.a[i][1] * inner.b_px[1] + outer.b_px[i]
    });
    Prior { a, b_px: b }
}

/// The `side x side` section at the source's centre seen through `map` (centred
/// coordinates): `section(map(p)) = source(p)`, each pixel rounded to a gray level; none
/// when `map` has no inverse (singular or not finite).
pub fn section(source: &dyn Source, side: u32, map: &Prior) -> Option<GrayImage> {
    let inv = map.inverse().filter(Prior::is_finite)?;
    let c = (f64::from(side) - 1.0) / 2.0;
    let mut img = GrayImage::new(side, side);
    for (k, px) in img.data.iter_mut().enumerate() {
        let (col, row) = ((k % side as usize) as f64, (k / side as usize) as f64);
        let (x, y) = inv.apply(col - c, row - c);
        *px = source.at(x, y).round().clamp(0.0, 255.0) as u8;
    }
    Some(img)
}

fn scaled(img: &GrayImage, gain: f64) -> GrayImage {
    toned(img, |v| v * gain)
}

/// `img` with each gray level `v` turned into `f(v)`, rounded and clipped to 0-255.
pub(crate) fn toned(img: &GrayImage, f: impl Fn(f64) -> f64) -> GrayImage {
    GrayImage {
        data: img
            .data
            .iter()
            .map(|&v| f(f64::from(v)).round().clamp(0.0, 255.0) as u8)
            .collect(),
        ..img.clone()
    }
}

fn blurred(img: &GrayImage, sigma: f64) -> Result<GrayImage, CorruptError> {
    let src = Mat::new_rows_cols_with_data(img.height as i32, img.width as i32, &img.data)?;
    let mut out = Mat::default();
    imgproc::gaussian_blur(
        &src,
        &mut out,
        Size::new(0, 0),
        sigma,
        sigma,
        core::BORDER_REFLECT_101,
    )?;
    Ok(GrayImage {
        data: out.data_bytes()?.to_vec(),
        ..img.clone()
    })
}

/// `img` with Gaussian noise of `sigma` gray levels, rounded and clipped to 0-255.
pub(crate) fn noisy(img: &GrayImage, sigma: f64, r: &mut ChaCha8Rng) -> GrayImage {
    GrayImage {
        data: img
            .data
            .iter()
            .map(|&v| {
                let n: f64 = StandardNormal.sample(r);
                (f64::from(v) + sigma * n).round().clamp(0.0, 255.0) as u8
            })
            .collect(),
        ..img.clone()
    }
}

/// `img` with a `share` of its area (a band across it, from a random side) taken from
/// `other` (of the same size).
fn occluded(img: &GrayImage, other: &GrayImage, share: f64, r: &mut ChaCha8Rng) -> GrayImage {
    let (w, h) = (img.width as usize, img.height as usize);
    let band = ((w as f64) * share).round() as usize;
    let side = r.random_range(0..4u8);
    let (ox, oy) = (0usize, 0usize);
    let mut out = img.clone();
    for y in 0..h {
        for x in 0..w {
            let covered = match side {
                0 => x < band,
                1 => x >= w - band,
                2 => y < band,
                _ => y >= h - band,
            };
            if covered {
                if let (Some(o), Some(v)) = (
                    out.data.get_mut(y * w + x),
                    other.data.get((y + oy) * other.width as usize + x + ox),
                ) {
                    *o = *v;
                }
            }
        }
    }
    out
}

/// The largest distance between where `estimate` and `truth` put the four corners of a
/// `side x side` section, px.
pub fn corner_error_px(estimate: &Prior, truth: &Prior, side: u32) -> f64 {
    estimate.corner_distance_px(truth, side, side)
}

/// One estimate on one case.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The case's class.
    pub class: Class,
    /// The case's level.
    pub level: f64,
    /// The estimate's corner error against the truth, px (infinite for any estimate of an
    /// unrelated pair); `None` when the estimator refused the pair.
    pub error_px: Option<f64>,
    /// The errors of `b`, px (`None` when refused or unrelated).
    pub b_error_px: Option<[f64; 2]>,
    /// The estimate's quality, or the refusal's text.
    pub verdict: Result<u8, String>,
}

/// A maker of fresh estimators.
pub type MakeEstimator<'a> =
    dyn FnMut() -> Result<Box<dyn crate::AffineEstimator>, crate::EstimateError> + 'a;

/// Each case estimated by a fresh estimator from `make` (the pairs are not a stream), without
/// a prior.
pub fn score(
    cases: &[Case],
    make: &mut MakeEstimator<'_>,
) -> Result<Vec<Outcome>, crate::EstimateError> {
    score_with(cases, make, &|_| None)
}

/// A prior for [`score_with`]: the case's truth with its `b` moved `(dx, dy)` px (a gyro
/// prior's error); none for an unrelated pair.
pub fn prior_off(case: &Case, dx_px: f64, dy_px: f64) -> Option<Prior> {
    let t = case.truth?;
    Some(Prior {
        b_px: [t.b_px[0] + dx_px, t.b_px[1] + dy_px],
        ..t
    })
}

/// [`score`], each case started from the prior `prior` gives it (a gyro prior: the truth
/// with an error).
pub fn score_with(
    cases: &[Case],
    make: &mut MakeEstimator<'_>,
    prior: &dyn Fn(&Case) -> Option<Prior>,
) -> Result<Vec<Outcome>, crate::EstimateError> {
    let mut out = Vec::with_capacity(cases.len());
    for c in cases {
        let mut est = make()?;
        let r = est.estimate_with(&c.prev, &c.curr, prior(c).as_ref());
        let side = c.prev.width;
        out.push(match r {
            Err(e) => Outcome {
                class: c.class,
                level: c.level,
                error_px: None,
                b_error_px: None,
                verdict: Err(e.to_string()),
            },
            Ok(e) => {
                let est = Prior {
                    a: e.a,
                    b_px: e.b_px,
                };
                Outcome {
                    class: c.class,
                    level: c.level,
                    error_px: Some(
                        c.truth
                            .map_or(f64::INFINITY, |t| corner_error_px(&est, &t, side)),
                    ),
                    b_error_px: c
                        .truth
                        .map(|t| [e.b_px[0] - t.b_px[0], e.b_px[1] - t.b_px[1]]),
                    verdict: Ok(e.quality),
                }
            }
        });
    }
    Ok(out)
}

/// The outcomes of one class and level.
#[derive(Debug, Clone, PartialEq)]
pub struct LevelSummary {
    /// The class.
    pub class: Class,
    /// The level.
    pub level: f64,
    /// Pairs.
    pub pairs: usize,
    /// Pairs refused.
    pub refused: usize,
    /// The largest corner error of an accepted estimate, px (infinite: an unrelated pair
    /// accepted).
    pub worst_error_px: Option<f64>,
    /// The highest quality of an accepted estimate more than 1 px off.
    pub worst_quality_over_1px: Option<u8>,
    /// Mean of the `b` errors (both components), px.
    pub b_bias_px: Option<f64>,
    /// Their standard deviation, px.
    pub b_std_px: Option<f64>,
}

/// The outcomes by class and level, in the suite's order.
pub fn summarise(outcomes: &[Outcome]) -> Vec<LevelSummary> {
    let mut rows: Vec<LevelSummary> = Vec::new();
    let mut b: Vec<Vec<f64>> = Vec::new();
    for o in outcomes {
        let k = match rows
            .iter()
            .position(|r| r.class == o.class && r.level == o.level)
        {
            Some(k) => k,
            None => {
                rows.push(LevelSummary {
                    class: o.class,
                    level: o.level,
                    pairs: 0,
                    refused: 0,
                    worst_error_px: None,
                    worst_quality_over_1px: None,
                    b_bias_px: None,
                    b_std_px: None,
                });
                b.push(Vec::new());
                rows.len() - 1
            }
        };
        let (Some(r), Some(bs)) = (rows.get_mut(k), b.get_mut(k)) else {
            continue;
        };
        r.pairs += 1;
        match (&o.verdict, o.error_px) {
            (Ok(q), Some(err)) => {
                r.worst_error_px = Some(r.worst_error_px.map_or(err, |w: f64| w.max(err)));
                if err > 1.0 {
                    r.worst_quality_over_1px =
                        Some(r.worst_quality_over_1px.map_or(*q, |w: u8| w.max(*q)));
                }
                if let Some(e) = o.b_error_px {
                    bs.extend(e);
                }
            }
            _ => r.refused += 1,
        }
    }
    for (r, bs) in rows.iter_mut().zip(&b) {
        if !bs.is_empty() {
            let n = bs.len() as f64;
            let m = bs.iter().sum::<f64>() / n;
            r.b_bias_px = Some(m);
            r.b_std_px = Some((bs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt());
        }
    }
    rows
}

/// One line for an estimator's outcomes: the pairs it refused, and each class and level where
/// it accepted an estimate more than 1 px off, with the highest quality such an estimate
/// carried and the worst error (the report of the `beyond_suite` and `photo_suite` examples).
pub fn verdict_line(estimator: &str, rows: &[LevelSummary]) -> String {
    let wrong: Vec<String> = rows
        .iter()
        .filter_map(|r| {
            let q = r.worst_quality_over_1px?;
            let e = r.worst_error_px.unwrap_or(f64::NAN);
            Some(format!(
                "{} {}: quality {q} (worst error {e:.1} px)",
                r.class.name(),
                r.level
            ))
        })
        .collect();
    let refused: usize = rows.iter().map(|r| r.refused).sum();
    let wrong = if wrong.is_empty() {
        "none".to_owned()
    } else {
        wrong.join("; ")
    };
    format!("- {estimator}: {refused} refused; estimates more than 1 px off: {wrong}")
}

/// The summaries as a markdown table.
pub fn markdown(estimator: &str, rows: &[LevelSummary]) -> String {
    let opt = |x: Option<f64>, d: usize| x.map_or("-".to_string(), |v| format!("{v:.d$}"));
    let mut s = format!(
        "### {estimator}\n\n| class | level | pairs | refused | worst error px | worst quality > 1 px off | b bias px | b std px |\n|---|---|---|---|---|---|---|---|\n"
    );
    for r in rows {
        s += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} |\n",
            r.class.name(),
            r.level,
            r.pairs,
            r.refused,
            opt(r.worst_error_px, 3),
            r.worst_quality_over_1px
                .map_or("-".into(), |q| q.to_string()),
            opt(r.b_bias_px, 4),
            opt(r.b_std_px, 4),
        );
    }
    s
}

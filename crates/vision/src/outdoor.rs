//! Outdoor corruptions beyond the suite's classes ([`crate::corrupt`]), applied to a pair of
//! the suite whose truth they keep: what a real camera adds over a field.
//!
//! | corruption | frames | what |
//! |---|---|---|
//! | `motion_blur` | `curr` | a line kernel of 4, 8 or 16 px at a random angle (symmetric: no shift) |
//! | `gamma` | `curr` | the tone curve `255 (v / 255)^g`, `g` 0.6 or 1.6 (auto exposure) |
//! | `overexposed` | `curr` | gray levels times 1.8, clipped at 255 |
//! | `underexposed` | `curr` | gray levels times 0.3 (few levels left) |
//! | `jpeg` | both | JPEG at quality 30 and 8 (a video link) |
//! | `vignetting` | both | `1 - 0.5 r^2 / r_corner^2`, fixed to the image |
//! | `dead_pixels` | both | 1 % of the pixels stuck at 0 or 255, the same in both frames |
//! | `low_light` | both | contrast times 0.25 about mid-gray, noise of 3 gray levels |
//! | `cloud_shadow` | `curr` | a soft-edged band over 40 % of it darkened to half |
//! | `together` | both | gamma 1.4 and a 2 px blur on `curr`, noise of 6 gray levels, JPEG 30 |

use crate::corrupt::{noisy, toned, Case, CorruptError};
use crate::GrayImage;
use opencv::core::{self, Mat, Point, Vector};
use opencv::imgcodecs;
use opencv::imgproc;
use opencv::prelude::*;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// An outdoor corruption (the module's table).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outdoor {
    /// Motion blur along a line, `curr`.
    MotionBlur(u8),
    /// A tone curve, `curr` (the exponent in tenths).
    Gamma(u8),
    /// Over-exposed, clipped, `curr`.
    Overexposed,
    /// Under-exposed, `curr`.
    Underexposed,
    /// JPEG at this quality, both.
    Jpeg(u8),
    /// Lens vignetting, both.
    Vignetting,
    /// Stuck pixels, both.
    DeadPixels,
    /// Low contrast and noise, both.
    LowLight,
    /// A cloud's shadow over part of `curr`.
    CloudShadow,
    /// Several at once.
    Together,
}

impl Outdoor {
    /// Every corruption and level, in the table's order.
    pub const ALL: [Self; 14] = [
        Self::MotionBlur(4),
        Self::MotionBlur(8),
        Self::MotionBlur(16),
        Self::Gamma(6),
        Self::Gamma(16),
        Self::Overexposed,
        Self::Underexposed,
        Self::Jpeg(30),
        Self::Jpeg(8),
        Self::Vignetting,
        Self::DeadPixels,
        Self::LowLight,
        Self::CloudShadow,
        Self::Together,
    ];

    /// Its name, with its level.
    pub fn name(&self) -> String {
        match self {
            Self::MotionBlur(l) => format!("motion_blur {l} px"),
            Self::Gamma(g) => format!("gamma {:.1}", f64::from(*g) / 10.0),
            Self::Overexposed => "overexposed".into(),
            Self::Underexposed => "underexposed".into(),
            Self::Jpeg(q) => format!("jpeg {q}"),
            Self::Vignetting => "vignetting".into(),
            Self::DeadPixels => "dead_pixels".into(),
            Self::LowLight => "low_light".into(),
            Self::CloudShadow => "cloud_shadow".into(),
            Self::Together => "together".into(),
        }
    }
}

/// `case` with `kind` applied (its truth kept), draws from `r`.
pub fn outdoor(case: &Case, kind: Outdoor, r: &mut ChaCha8Rng) -> Result<Case, CorruptError> {
    let (mut prev, mut curr) = (case.prev.clone(), case.curr.clone());
    match kind {
        Outdoor::MotionBlur(len) => curr = motion_blurred(&curr, len, r.random_range(0.0..180.0))?,
        Outdoor::Gamma(g) => curr = toned(&curr, |v| 255.0 * (v / 255.0).powf(f64::from(g) / 10.0)),
        Outdoor::Overexposed => curr = toned(&curr, |v| v * 1.8),
        Outdoor::Underexposed => curr = toned(&curr, |v| v * 0.3),
        Outdoor::Jpeg(q) => (prev, curr) = (jpeg(&prev, q)?, jpeg(&curr, q)?),
        Outdoor::Vignetting => (prev, curr) = (vignetted(&prev), vignetted(&curr)),
        Outdoor::DeadPixels => (prev, curr) = dead_pixels(&prev, &curr, r),
        Outdoor::LowLight => {
            let dim = |img: &GrayImage| toned(img, |v| 128.0 + 0.25 * (v - 128.0));
            (prev, curr) = (noisy(&dim(&prev), 3.0, r), noisy(&dim(&curr), 3.0, r));
        }
        Outdoor::CloudShadow => curr = shadowed(&curr, r.random_range(0.0..360.0)),
        Outdoor::Together => {
            let c = toned(&curr, |v| 255.0 * (v / 255.0).powf(1.4));
            let c = motion_blurred(&c, 2, r.random_range(0.0..180.0))?;
            prev = jpeg(&noisy(&prev, 6.0, r), 30)?;
            curr = jpeg(&noisy(&c, 6.0, r), 30)?;
        }
    }
    Ok(Case {
        prev,
        curr,
        ..case.clone()
    })
}

fn mat_of(img: &GrayImage) -> Result<Mat, CorruptError> {
    Ok(
        Mat::new_rows_cols_with_data(img.height as i32, img.width as i32, &img.data)?
            .try_clone()?,
    )
}

fn image_of(m: &Mat, like: &GrayImage) -> Result<GrayImage, CorruptError> {
    Ok(GrayImage {
        data: m.data_bytes()?.to_vec(),
        ..like.clone()
    })
}

/// A line kernel of `len` px at `angle_deg`, centred (no shift).
fn motion_blurred(img: &GrayImage, len: u8, angle_deg: f64) -> Result<GrayImage, CorruptError> {
    let k = i32::from(len) | 1;
    let mut kernel = Mat::zeros(k, k, core::CV_32F)?.to_mat()?;
    let c = f64::from(k / 2);
    let (s, co) = angle_deg.to_radians().sin_cos();
    let half = f64::from(len) / 2.0;
    let (p0, p1) = (
        Point::new(
            (c - half * co).round() as i32,
            (c - half * s).round() as i32,
        ),
        Point::new(
            (c + half * co).round() as i32,
            (c + half * s).round() as i32,
        ),
    );
    imgproc::line(
        &mut kernel,
        p0,
        p1,
        core::Scalar::all(1.0),
        1,
        imgproc::LINE_8,
        0,
    )?;
    let sum = core::sum_elems(&kernel)?[0].max(1.0);
    let mut norm = Mat::default();
    kernel.convert_to(&mut norm, core::CV_32F, 1.0 / sum, 0.0)?;
    let mut out = Mat::default();
    imgproc::filter_2d(
        &mat_of(img)?,
        &mut out,
        -1,
        &norm,
        Point::new(-1, -1),
        0.0,
        core::BORDER_REFLECT_101,
    )?;
    image_of(&out, img)
}

fn jpeg(img: &GrayImage, quality: u8) -> Result<GrayImage, CorruptError> {
    let mut buf = Vector::<u8>::new();
    let params = Vector::<i32>::from_slice(&[imgcodecs::IMWRITE_JPEG_QUALITY, i32::from(quality)]);
    imgcodecs::imencode(".jpg", &mat_of(img)?, &mut buf, &params)?;
    let out = imgcodecs::imdecode(&buf, imgcodecs::IMREAD_GRAYSCALE)?;
    image_of(&out, img)
}

fn vignetted(img: &GrayImage) -> GrayImage {
    let (cx, cy) = centre(img);
    let corner2 = cx * cx + cy * cy;
    shaded(img, |x, y| 1.0 - 0.5 * (x * x + y * y) / corner2)
}

/// The centre of `img`, px from its first pixel.
fn centre(img: &GrayImage) -> (f64, f64) {
    (
        (f64::from(img.width) - 1.0) / 2.0,
        (f64::from(img.height) - 1.0) / 2.0,
    )
}

/// `img` with each pixel times `gain(x, y)`, `(x, y)` from its centre, rounded and clipped.
fn shaded(img: &GrayImage, gain: impl Fn(f64, f64) -> f64) -> GrayImage {
    let w = img.width as usize;
    let (cx, cy) = centre(img);
    let data = img
        .data
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            let (x, y) = ((k % w.max(1)) as f64 - cx, (k / w.max(1)) as f64 - cy);
            (f64::from(v) * gain(x, y)).round().clamp(0.0, 255.0) as u8
        })
        .collect();
    GrayImage {
        data,
        ..img.clone()
    }
}

fn dead_pixels(prev: &GrayImage, curr: &GrayImage, r: &mut ChaCha8Rng) -> (GrayImage, GrayImage) {
    let (mut a, mut b) = (prev.clone(), curr.clone());
    let n = a.data.len().min(b.data.len());
    for _ in 0..n / 100 {
        let k = r.random_range(0..n);
        let v = if r.random::<bool>() { 255 } else { 0 };
        if let (Some(x), Some(y)) = (a.data.get_mut(k), b.data.get_mut(k)) {
            (*x, *y) = (v, v);
        }
    }
    (a, b)
}

/// Half the light over a band of 40 % of the image across direction `angle_deg`, its edge soft
/// over 10 px.
fn shadowed(img: &GrayImage, angle_deg: f64) -> GrayImage {
    let (s, c) = angle_deg.to_radians().sin_cos();
    let (cx, cy) = centre(img);
    let reach = (cx.abs() * c.abs() + cy.abs() * s.abs()).max(1.0);
    let edge = reach * (1.0 - 2.0 * 0.4);
    shaded(img, |x, y| {
        let d = x * c + y * s - edge;
        1.0 - 0.5 * (0.5 + d / 10.0).clamp(0.0, 1.0)
    })
}

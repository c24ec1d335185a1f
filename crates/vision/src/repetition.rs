//! Repetitive ground: whether a section repeats itself within the motion's uncertainty, which
//! no estimate of one pair can see past.
//!
//! On ground that repeats with a period vector `t` (crop rows, tiled roofs, solar fields), the
//! motion `m` and its alias `m - t` fit a pair equally well; a tracker started from a prior `p`
//! finds the one nearest `p`. The motion lies within the prior's uncertainty `U` of `p`, and the
//! estimate `e` lies `d` from it, so an alias of `e` can be the motion only if `|t| <= d + U`.
//! The check: the section's own normalised correlation (OpenCV's `TM_CCOEFF_NORMED` of its
//! centre, at most 80 px a side, against the section around it; summed directly in integers
//! at each offset within the search's disc, the same map as `matchTemplate`'s to 1e-4 in 40 % of
//! its time at the loop's search and about 85 % without a prior: `cargo bench -p ofvision --bench
//! vision -- repetition`) over offsets up to
//! `d + U`; an offset `t` is a repeat when the correlation there is a local peak of at least
//! [`MIN_PEAK_NCC`] that the correlation falls below [`MAX_DIP_NCC`] on the way to (so that it
//! is not the main peak's own slope: smooth ground correlates with itself a few pixels away).
//!
//! The section is binned 2 x 2 for a search up to 24 px (a repeat of 4 px and more is seen),
//! 4 x 4 beyond (8 px and more); the search reaches at most a third of the section's side (68 px
//! on 200 x 200: the centre it correlates must keep a third of the section).

use crate::photometric::MIN_STD_GRAY;
use crate::{EstimateError, GrayImage};
use opencv::core::{self, Mat, Size};
use opencv::imgproc;
use opencv::prelude::*;

/// The correlation of a repeat at least.
pub const MIN_PEAK_NCC: f32 = 0.8;
/// Between the section's own peak and a repeat, the correlation falls below this.
pub const MAX_DIP_NCC: f32 = 0.5;

/// The side of the centre's patch at most, binned px (80 px of the section at 2 x 2 binning,
/// 160 at 4 x 4).
const TEMPLATE_MAX: i32 = 40;

/// Where a section repeats itself: the offset (px, the section's coordinates) and the
/// correlation there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Repeat {
    /// The offset, px.
    pub offset_px: (f64, f64),
    /// Its normalised correlation.
    pub ncc: f64,
}

impl Repeat {
    /// The offset's length, px.
    pub fn distance_px(&self) -> f64 {
        self.offset_px.0.hypot(self.offset_px.1)
    }
}

/// The nearest offset within `radius_px` at which `img` repeats itself (module doc), if any.
/// A textureless frame, or a search under two binned pixels (or not a positive number), finds
/// none; a search longer than the section allows is cut to it.
pub fn nearest_repeat(img: &GrayImage, radius_px: f64) -> Result<Option<Repeat>, EstimateError> {
    let bin = if radius_px <= 24.0 { 2 } else { 4 };
    let (w, h) = ((img.width / bin) as i32, (img.height / bin) as i32);
    let r_max = (w.min(h) - w.min(h) / 3) / 2;
    let r = ((radius_px.min(1e6) / f64::from(bin)).ceil() as i32).min(r_max);
    let searchable = radius_px > 0.0 && r >= 2;
    if !searchable {
        return Ok(None);
    }
    let src = crate::mat(img)?;
    let mut small = Mat::default();
    imgproc::resize(
        &src,
        &mut small,
        Size::new(w, h),
        0.0,
        0.0,
        imgproc::INTER_AREA,
    )?;
    let (mut mean, mut std) = (core::Scalar::default(), core::Scalar::default());
    core::mean_std_dev(&small, &mut mean, &mut std, &core::no_array())?;
    if std[0] < MIN_STD_GRAY {
        return Ok(None);
    }
    // The centre's patch, at most TEMPLATE_MAX binned px a side, against the window that holds
    // it at every offset (the cost grows with the window, not the section).
    let (tw, th) = ((w - 2 * r).min(TEMPLATE_MAX), (h - 2 * r).min(TEMPLATE_MAX));
    let (x0, y0) = ((w - tw) / 2, (h - th) / 2);
    let window = Window::cut(
        small.data_bytes()?,
        w as usize,
        (x0 - r, y0 - r),
        (tw + 2 * r, th + 2 * r),
    );
    let patch = Patch::centre(&window, (r, r), (tw, th));
    let map = NccMap::of(&window, &patch, r);
    Ok(map.nearest_peak().map(|(dx, dy, v)| Repeat {
        offset_px: (f64::from(dx * bin as i32), f64::from(dy * bin as i32)),
        ncc: f64::from(v),
    }))
}

/// The window the patch moves over: its gray levels row by row (16-bit, for the products'
/// multiply-adds), with the integral images of them and of their squares (`(width + 1) x
/// (height + 1)`, a zero row and column first).
struct Window {
    values: Vec<i16>,
    width: usize,
    /// A row's values: the width and [`LANES`] zeros.
    padded: usize,
    sum: Vec<u64>,
    sum2: Vec<u64>,
}

impl Window {
    /// The `size` of the image `data` (rows of `width`) from `origin` (inside the image).
    fn cut(data: &[u8], width: usize, origin: (i32, i32), size: (i32, i32)) -> Self {
        let (x0, y0, w, h) = (
            origin.0 as usize,
            origin.1 as usize,
            size.0 as usize,
            size.1 as usize,
        );
        // Each row padded with zeros to a whole number of lanes past any patch's row.
        let padded = w + LANES;
        let mut values = Vec::with_capacity(padded * h);
        for y in y0..y0 + h {
            let row = data.get(y * width + x0..y * width + x0 + w).unwrap_or(&[]);
            values.extend(row.iter().map(|&v| i16::from(v)));
            values.resize(values.len() + padded - row.len(), 0);
        }
        let stride = w + 1;
        let (mut sum, mut sum2) = (vec![0u64; stride * (h + 1)], vec![0u64; stride * (h + 1)]);
        for (y, row) in values.chunks_exact(padded).enumerate() {
            let (mut s, mut s2) = (0u64, 0u64);
            for (x, &v) in row.iter().take(w).enumerate() {
                let v = u64::from(v.unsigned_abs());
                (s, s2) = (s + v, s2 + v * v);
                let (up, here) = (y * stride + x + 1, (y + 1) * stride + x + 1);
                if let (Some(&a), Some(&b)) = (sum.get(up), sum2.get(up)) {
                    sum[here] = a + s;
                    sum2[here] = b + s2;
                }
            }
        }
        Self {
            values,
            width: w,
            padded,
            sum,
            sum2,
        }
    }

    /// The `len` values of row `y` from column `x` (zeros past the window's width; empty
    /// where the row ends).
    fn row(&self, x: i32, y: i32, len: usize) -> &[i16] {
        let start = y as usize * self.padded + x as usize;
        self.values.get(start..start + len).unwrap_or(&[])
    }

    /// The sums of the gray levels and of their squares over `w x h` from `(x, y)`.
    fn sums(&self, (x, y): (i32, i32), (w, h): (usize, usize)) -> (u64, u64) {
        let stride = self.width + 1;
        let (x, y) = (x as usize, y as usize);
        let corners = [
            y * stride + x,
            y * stride + x + w,
            (y + h) * stride + x,
            (y + h) * stride + x + w,
        ];
        let over = |t: &[u64]| {
            let at = |k: usize| t.get(corners[k]).copied().unwrap_or(0);
            (at(3) + at(0)).wrapping_sub(at(1) + at(2))
        };
        (over(&self.sum), over(&self.sum2))
    }
}

/// The centre's patch: where it lies in the window, its gray levels and their sums.
struct Patch {
    origin: (i32, i32),
    size: (i32, i32),
    /// Row by row.
    values: Vec<i16>,
    sum: u64,
    sum2: u64,
}

impl Patch {
    fn centre(window: &Window, origin: (i32, i32), size: (i32, i32)) -> Self {
        let lanes = lanes_for(size.0 as usize);
        let mut values = Vec::with_capacity(lanes * size.1 as usize);
        for y in 0..size.1 {
            let row = window.row(origin.0, origin.1 + y, size.0 as usize);
            values.extend_from_slice(row);
            values.resize(values.len() + lanes - row.len(), 0);
        }
        let (sum, sum2) = window.sums(origin, (size.0 as usize, size.1 as usize));
        Self {
            origin,
            size,
            values,
            sum,
            sum2,
        }
    }

    /// The normalised correlation (OpenCV's `TM_CCOEFF_NORMED`, its handling of flat windows
    /// included) with the patch's size of the window moved by `(dx, dy)`: the sums exact in
    /// integers, the normalisation in `f64`.
    fn ncc_at(&self, window: &Window, dx: i32, dy: i32) -> f32 {
        let (w, h) = (self.size.0 as usize, self.size.1 as usize);
        let at = (self.origin.0 + dx, self.origin.1 + dy);
        let lanes = lanes_for(w);
        let mut cross = 0u64;
        // The patch's rows padded with zeros to whole lanes: the window's values past its
        // width add nothing.
        for (y, t) in self.values.chunks_exact(lanes.max(1)).enumerate().take(h) {
            cross += dot(t, window.row(at.0, at.1 + y as i32, lanes));
        }
        let (sum, sum2) = window.sums(at, (w, h));
        let n = (w * h) as f64;
        let num = cross as f64 - self.sum as f64 * sum as f64 / n;
        let t_var = self.sum2 as f64 - (self.sum as f64).powi(2) / n;
        let w_var = sum2 as f64 - (sum as f64).powi(2) / n;
        let t = (w_var.max(0.0) * t_var.max(0.0)).sqrt();
        // As OpenCV: a window (or patch) without contrast correlates 0.
        if num.abs() < t {
            (num / t) as f32
        } else if num.abs() < t * 1.125 {
            num.signum() as f32
        } else {
            0.0
        }
    }
}

/// 16-bit values a block of [`dot`] takes.
const LANES: usize = 8;

/// `n` rounded up to whole [`LANES`].
fn lanes_for(n: usize) -> usize {
    n.div_ceil(LANES) * LANES
}

/// `sum a_i b_i` of two rows of gray levels (0-255) in whole [`LANES`], exact: in 32-bit
/// lanes of products of 16-bit factors (SSE2's multiply-add of pairs); a row of the patch, at
/// most [`TEMPLATE_MAX`] gray levels, sums far under 2^31.
fn dot(a: &[i16], b: &[i16]) -> u64 {
    let mut acc = [0i32; LANES];
    for (x, y) in a.chunks_exact(LANES).zip(b.chunks_exact(LANES)) {
        for k in 0..LANES {
            acc[k] += i32::from(x[k]) * i32::from(y[k]);
        }
    }
    acc.iter().sum::<i32>().unsigned_abs().into()
}

/// The correlation over offsets `-r..=r` a side (the offset `(0, 0)` at `(r, r)`): computed
/// within the disc of radius `r` the search covers, and outside it (a peak's neighbours at the
/// rim) when asked for.
struct NccMap<'a> {
    window: &'a Window,
    patch: &'a Patch,
    /// Row by row over the square; NaN outside the disc.
    disc: Vec<f32>,
    r: i32,
}

impl<'a> NccMap<'a> {
    /// The patch's correlation with the window within the disc of radius `r`.
    fn of(window: &'a Window, patch: &'a Patch, r: i32) -> Self {
        let disc = (-r..=r)
            .flat_map(|dy| (-r..=r).map(move |dx| (dx, dy)))
            .map(|(dx, dy)| {
                if dx * dx + dy * dy <= r * r {
                    patch.ncc_at(window, dx, dy)
                } else {
                    f32::NAN
                }
            })
            .collect();
        Self {
            window,
            patch,
            disc,
            r,
        }
    }

    /// The correlation at offset `(dx, dy)`, or none outside the map or where it is not finite.
    fn at(&self, dx: i32, dy: i32) -> Option<f32> {
        let (r, side) = (self.r, 2 * self.r + 1);
        if dx.abs() > r || dy.abs() > r {
            return None;
        }
        let v = if dx * dx + dy * dy <= r * r {
            *self.disc.get(((dy + r) * side + dx + r) as usize)?
        } else {
            self.patch.ncc_at(self.window, dx, dy)
        };
        v.is_finite().then_some(v)
    }

    /// The nearest repeat: `(dx, dy, correlation)`.
    fn nearest_peak(&self) -> Option<(i32, i32, f32)> {
        let r = self.r;
        let mut best: Option<(i32, i32, f32)> = None;
        for dy in -r..=r {
            for dx in -r..=r {
                let d2 = dx * dx + dy * dy;
                if d2 == 0 || d2 > r * r {
                    continue;
                }
                let Some(v) = self.at(dx, dy) else { continue };
                let nearer = best.is_none_or(|(bx, by, _)| d2 < bx * bx + by * by);
                if v >= MIN_PEAK_NCC && nearer && self.is_repeat(dx, dy, v) {
                    best = Some((dx, dy, v));
                }
            }
        }
        best
    }

    /// `v` at `(dx, dy)` is a local peak, and the correlation dips below [`MAX_DIP_NCC`]
    /// between it and the origin.
    fn is_repeat(&self, dx: i32, dy: i32, v: f32) -> bool {
        let peak = (-1..=1)
            .flat_map(|j| (-1..=1).map(move |i| (i, j)))
            .all(|(i, j)| self.at(dx + i, dy + j).is_none_or(|n| n <= v));
        let steps = dx.abs().max(dy.abs());
        let dip = (1..steps).any(|s| {
            let f = f64::from(s) / f64::from(steps);
            let (x, y) = (
                (f * f64::from(dx)).round() as i32,
                (f * f64::from(dy)).round() as i32,
            );
            self.at(x, y).is_some_and(|n| n < MAX_DIP_NCC)
        });
        peak && dip
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A checkerboard of sines of `period` px, `share` of a seeded random texture in it.
    fn repetitive(period: f64, share: f64) -> GrayImage {
        let w = std::f64::consts::TAU / period;
        let mut s = 12345u64;
        let mut noise = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 33) as f64 / f64::from(1u32 << 31) * 255.0
        };
        let data = (0..200 * 200)
            .map(|k| {
                let (x, y) = (f64::from(k % 200), f64::from(k / 200));
                let p = 128.0 + 60.0 * (w * x).sin() * (w * y).sin();
                ((1.0 - share) * p + share * noise()).round() as u8
            })
            .collect();
        GrayImage {
            width: 200,
            height: 200,
            data,
        }
    }

    #[test]
    fn a_repetitive_section_repeats_at_its_period() {
        // sin x sin y repeats at (P/2, P/2): 16 px a side for P = 32.
        let rep = nearest_repeat(&repetitive(32.0, 0.05), 40.0)
            .unwrap()
            .unwrap();
        assert!(
            (rep.distance_px() - 16.0 * 2f64.sqrt()).abs() < 4.1,
            "{rep:?}"
        );
        assert!(rep.ncc > 0.8, "{rep:?}");
        let rep = nearest_repeat(&repetitive(16.0, 0.05), 20.0)
            .unwrap()
            .unwrap();
        assert!(
            (rep.distance_px() - 8.0 * 2f64.sqrt()).abs() < 2.1,
            "{rep:?}"
        );
        // Shorter than the period: none within the search.
        assert_eq!(nearest_repeat(&repetitive(32.0, 0.05), 12.0).unwrap(), None);
    }

    /// OpenCV's `TM_CCOEFF_NORMED` map of the centre's patch against the window around it.
    fn opencv_map(img: &GrayImage, (x0, y0): (i32, i32), (tw, th): (i32, i32), r: i32) -> Mat {
        let src = crate::mat(img).unwrap();
        let centre = Mat::roi(&src, core::Rect::new(x0, y0, tw, th)).unwrap();
        let window = Mat::roi(
            &src,
            core::Rect::new(x0 - r, y0 - r, tw + 2 * r, th + 2 * r),
        )
        .unwrap();
        let mut ncc = Mat::default();
        imgproc::match_template(
            &window,
            &centre,
            &mut ncc,
            imgproc::TM_CCOEFF_NORMED,
            &core::no_array(),
        )
        .unwrap();
        ncc
    }

    #[test]
    fn the_correlation_map_is_opencvs_match_template() {
        // Random, repetitive and partly flat sections, patches of several sizes and searches.
        // The lower half flat: windows from half to wholly flat (OpenCV's 0 where no contrast).
        let mut half_flat = repetitive(16.0, 0.3);
        half_flat.data[100 * 200..].fill(77);
        let cases = [
            (repetitive(32.0, 1.0), (40, 40), 5),
            (repetitive(12.0, 0.1), (40, 40), 12),
            (repetitive(20.0, 0.5), (24, 30), 9),
            (half_flat, (40, 40), 20),
        ];
        for (img, (tw, th), r) in cases {
            let (w, h) = (img.width as i32, img.height as i32);
            let (x0, y0) = ((w - tw) / 2, (h - th) / 2);
            let window = Window::cut(&img.data, 200, (x0 - r, y0 - r), (tw + 2 * r, th + 2 * r));
            let patch = Patch::centre(&window, (r, r), (tw, th));
            let ours = NccMap::of(&window, &patch, r);
            let theirs = opencv_map(&img, (x0, y0), (tw, th), r);
            for dy in -r..=r {
                for dx in -r..=r {
                    let a = ours.at(dx, dy).unwrap();
                    let b = *theirs.at_2d::<f32>(dy + r, dx + r).unwrap();
                    assert!((a - b).abs() < 1e-4, "({dx}, {dy}) of {r}: {a} against {b}");
                }
            }
            assert_eq!(ours.at(r + 1, 0), None);
        }
    }

    #[test]
    fn small_and_oblong_sections_are_searched_within_their_bounds() {
        // The smallest frame the estimators take, oblong ones, odd sides: every search radius
        // is cut to what the section allows, and nothing reads past it.
        for (w, h) in [(32u32, 32u32), (33, 47), (200, 40), (40, 200), (7, 7)] {
            let img = GrayImage {
                width: w,
                height: h,
                data: (0..w * h).map(|k| ((k * 7919) % 251) as u8).collect(),
            };
            for radius in [1.0, 4.0, 9.0, 24.0, 25.0, 55.0, 1e9] {
                assert!(
                    nearest_repeat(&img, radius).is_ok(),
                    "{w} x {h} at {radius}"
                );
            }
        }
    }

    #[test]
    fn random_texture_and_flat_frames_do_not_repeat() {
        let random = repetitive(32.0, 1.0);
        assert_eq!(nearest_repeat(&random, 60.0).unwrap(), None);
        assert_eq!(nearest_repeat(&random, 10.0).unwrap(), None);
        let flat = GrayImage {
            width: 200,
            height: 200,
            data: vec![90; 200 * 200],
        };
        assert_eq!(nearest_repeat(&flat, 40.0).unwrap(), None);
        for radius in [0.0, -3.0, f64::NAN, f64::INFINITY] {
            let _ = nearest_repeat(&random, radius).unwrap();
        }
    }
}

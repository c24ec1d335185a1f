//! The check of a tracked estimate under deformation, for `lk` and `klt` (and `lk-ecc`'s LK).
//!
//! A Lucas-Kanade window moves by a translation. When the pair scales or turns (`A` away from
//! the identity) the window's content deforms and the tracks' errors stop being independent:
//! on texture of one orientation they all lean the same way, which the fit's residual does not
//! see (on a macro photo of streaks, `cargo run --release -p ofvision --example photo_suite`:
//! scales of 0.9 1.13-1.28 px off at the section's corners, the fit predicting 0.18-0.19 px).
//!
//! The check undoes the estimate: `prev` is warped by it onto `curr`, and the estimate's
//! inliers (where they landed in `curr`) are tracked from `curr` into the warped `prev`,
//! forward and backward, one level, from where they are. There the window's model holds (the
//! two frames differ by the estimate's error only), and the affine fit of those tracks is the
//! estimate's error: its largest displacement at the section's corners is the gap. A check
//! whose tracks do not give a fit the failure detector accepts gives an infinite gap (the
//! estimate is not vouched for).
//!
//! Like [`super::aperture`], the gap only lowers the quality (module [`super::pyr_lk`]). It
//! runs only when `A` moves the section's corners by more than [`MIN_DEFORMATION_PX`] (near
//! the ground in a descent), and not through a lens (the warp is of the pinhole section).

use super::fit::{fit, judge, FitStats};
use super::FeatureParams;
use crate::prior::Prior;
use crate::{mat, Estimate, EstimateError, GrayImage};
use opencv::core::{self, Mat, Point2f, Scalar, Size, Vector};
use opencv::imgproc;

/// The corner displacement of `A - I` from which the check runs, px (5 % of a 200 px section:
/// a 9 px window deforms by 0.22 px at its edge). Below it the window's translation holds; a
/// tracking flight's turns (1-2 % a frame) stay below it, and the check costs no time there.
pub(super) const MIN_DEFORMATION_PX: f64 = 5.0;

/// The largest displacement of `A - I` at the section's corners, px.
pub(super) fn deformation_px(e: &Estimate, (w, h): (u32, u32)) -> f64 {
    let linear = Prior {
        a: e.a,
        b_px: [0.0, 0.0],
    };
    linear.corner_distance_px(&Prior::IDENTITY, w, h)
}

/// The gap of the estimate `e` (module doc) between the normalised frames `prev` and `curr`,
/// from its inliers `kept` (in `curr`), px; infinite when the check's own tracks do not hold.
pub(super) fn gap_px(
    prev: &GrayImage,
    curr: &GrayImage,
    e: &Estimate,
    kept: &Vector<Point2f>,
    p: &FeatureParams,
) -> Result<f64, EstimateError> {
    let (w, h) = (prev.width, prev.height);
    let warped = warped_by(&mat(prev)?, e, (w, h))?;
    let (src, dst) = tracks(&mat(curr)?, &warped, kept, p)?;
    let n = src.len() as u32;
    if n < p.min_inliers {
        return Ok(f64::INFINITY);
    }
    let (err, stats, _) = fit(&src, &dst, p, false, (w, h), None)?;
    let stats = FitStats {
        features: n,
        ..stats
    };
    if judge(&stats, p).is_err() {
        return Ok(f64::INFINITY);
    }
    let error = Prior {
        a: err.a,
        b_px: err.b_px,
    };
    Ok(error.corner_distance_px(&Prior::IDENTITY, w, h))
}

/// `m` moved by the estimate onto the next frame: the pixel at `x` of the result is `m` at
/// `E^-1(x)`, `E` in OpenCV's coordinates `x' = A (x - c) + b + c`.
fn warped_by(
    m: &impl core::ToInputArray,
    e: &Estimate,
    (w, h): (u32, u32),
) -> Result<Mat, EstimateError> {
    let c = [(f64::from(w) - 1.0) / 2.0, (f64::from(h) - 1.0) / 2.0];
    let a = e.a;
    let t = [
        e.b_px[0] + c[0] - a[0][0] * c[0] - a[0][1] * c[1],
        e.b_px[1] + c[1] - a[1][0] * c[0] - a[1][1] * c[1],
    ];
    let rows = [[a[0][0], a[0][1], t[0]], [a[1][0], a[1][1], t[1]]];
    let mm = Mat::from_slice_2d(&rows)?;
    let mut out = Mat::default();
    imgproc::warp_affine(
        m,
        &mut out,
        &mm,
        Size::new(w as i32, h as i32),
        imgproc::INTER_LINEAR,
        core::BORDER_REFLECT_101,
        Scalar::default(),
    )?;
    Ok(out)
}

/// `pts` of `from` tracked into `to` from where they are, and back: the pairs within the
/// forward-backward check.
fn tracks(
    from: &impl core::ToInputArray,
    to: &impl core::ToInputArray,
    pts: &Vector<Point2f>,
    p: &FeatureParams,
) -> Result<(Vector<Point2f>, Vector<Point2f>), EstimateError> {
    let pass = crate::lk::Pass {
        window_px: p.lk_window_px,
        levels: 1,
        max_iterations: p.lk_max_iterations,
        epsilon_px: p.lk_epsilon_px,
        initial_flow: true,
    };
    let mut fwd = pts.clone();
    let st = crate::lk::track(from, to, pts, &mut fwd, &pass)?;
    let mut back = pts.clone();
    let st_b = crate::lk::track(to, from, &fwd, &mut back, &pass)?;
    let tracks = (pts, &fwd, &back);
    let survivors = crate::lk::forward_backward_survivors(tracks, (&st, &st_b), p.max_fb_error_px);
    Ok(survivors?)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A texture with corners everywhere, gray levels at `(x, y)` px.
    fn texture(x: f64, y: f64) -> f64 {
        128.0
            + 40.0 * (0.31 * x + 0.7).sin() * (0.27 * y).cos()
            + 30.0 * (0.13 * x - 0.17 * y).sin()
    }

    /// `texture` seen through `m` (centred coordinates): the pixel at `x` is the texture at
    /// `m^-1(x)`.
    fn frame(m: &Prior) -> GrayImage {
        let n = 200u32;
        let c = (f64::from(n) - 1.0) / 2.0;
        let inv = m.inverse().unwrap_or(Prior::IDENTITY);
        let data = (0..n * n)
            .map(|k| {
                let (u, v) = inv.apply(f64::from(k % n) - c, f64::from(k / n) - c);
                texture(u + c, v + c).round().clamp(0.0, 255.0) as u8
            })
            .collect();
        GrayImage {
            width: n,
            height: n,
            data,
        }
    }

    use super::super::bare_estimate as estimate;

    /// Under a 10 % scale the check finds no gap for the true motion, and the error of one
    /// turned by 0.01 rad (1.0-1.4 px at the corners).
    #[test]
    fn the_gap_is_the_estimates_error_under_deformation() {
        let truth = Prior {
            a: [[0.9, 0.0], [0.0, 0.9]],
            b_px: [1.5, -0.5],
        };
        let (prev, curr) = (frame(&Prior::IDENTITY), frame(&truth));
        let kept: Vector<Point2f> = (0..8)
            .flat_map(|i| {
                (0..8).map(move |j| Point2f::new(20.0 + 22.0 * i as f32, 20.0 + 22.0 * j as f32))
            })
            .collect();
        let p = FeatureParams::default();
        let right = estimate(&truth);
        assert!(deformation_px(&right, (200, 200)) > MIN_DEFORMATION_PX);
        let gap = gap_px(&prev, &curr, &right, &kept, &p).unwrap();
        assert!(gap < 0.1, "{gap}");
        let (s, c) = (0.01f64.sin(), 0.01f64.cos());
        let turned = Prior {
            a: [[0.9 * c, -0.9 * s], [0.9 * s, 0.9 * c]],
            ..truth
        };
        let off = turned.corner_distance_px(&truth, 200, 200);
        let gap = gap_px(&prev, &curr, &estimate(&turned), &kept, &p).unwrap();
        assert!((gap / off - 1.0).abs() < 0.3, "{gap} against {off}");
    }
}

//! What the feature-based estimators share: corners, the robust affine fit, and the failure
//! detector that every estimate passes (module [`super`]'s table of checks).

use super::FeatureParams;
use crate::lens::SectionLens;
use crate::{centre, Estimate, EstimateError};
use opencv::calib3d;
use opencv::core::{self, Mat, Point2f, Vector};
use opencv::prelude::*;

/// `A|b` of a 2 x 3 OpenCV matrix (`CV_32F` or `CV_64F`).
pub(super) fn affine_from(m: &Mat) -> Result<([[f64; 2]; 2], [f64; 2]), EstimateError> {
    if m.rows() != 2 || m.cols() != 3 {
        return Err(EstimateError::FitFailed("no affine model found".into()));
    }
    let g = |r: i32, c: i32| -> Result<f64, EstimateError> {
        Ok(if m.typ() == core::CV_32F {
            f64::from(*m.at_2d::<f32>(r, c)?)
        } else {
            *m.at_2d::<f64>(r, c)?
        })
    };
    Ok((
        [[g(0, 0)?, g(0, 1)?], [g(1, 0)?, g(1, 1)?]],
        [g(0, 2)?, g(1, 2)?],
    ))
}

/// Shi-Tomasi (or Harris) corners of `img`.
pub(super) fn corners(
    img: &impl core::ToInputArray,
    p: &FeatureParams,
    harris: bool,
) -> Result<Vector<Point2f>, EstimateError> {
    let mut pts = Vector::<Point2f>::new();
    imgproc_gftt(img, &mut pts, p, harris)?;
    Ok(pts)
}

fn imgproc_gftt(
    img: &impl core::ToInputArray,
    pts: &mut Vector<Point2f>,
    p: &FeatureParams,
    harris: bool,
) -> Result<(), EstimateError> {
    opencv::imgproc::good_features_to_track(
        img,
        pts,
        p.max_corners,
        p.quality_level,
        p.min_distance_px,
        &core::no_array(),
        3,
        harris,
        0.04,
    )?;
    Ok(())
}

/// The evidence behind an estimate, which the failure detector judges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct FitStats {
    /// Features the estimate started from (corners, or last pair's tracks).
    pub(super) features: u32,
    /// Tracks that survived the forward-backward check.
    pub(super) tracked: u32,
    /// Tracks the fit kept (its inliers).
    pub(super) inliers: u32,
    /// Root mean square of the fit's residuals on its inliers, px.
    pub(super) residual_px: f64,
    /// The standard error the fit predicts at the section's worst corner, px
    /// ([`corner_sigma_px`]).
    pub(super) corner_sigma_px: f64,
}

/// The standard error of an affine least-squares fit at the worst of the four corners of a
/// `w x h` section, from its inliers' positions (OpenCV coordinates) and their rms residual:
/// `residual sqrt((1 + max_c (c - m)^T S^-1 (c - m)) / n)` with `m` and `S` the inliers' mean
/// and covariance. Inliers bunched on one side of the section (an occlusion, a textureless
/// half) predict the far corners poorly: infinity when they are collinear.
pub(super) fn corner_sigma_px(points: &[(f64, f64)], residual_px: f64, w: u32, h: u32) -> f64 {
    let n = points.len() as f64;
    if points.len() < 3 {
        return f64::INFINITY;
    }
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in points {
        let (dx, dy) = (p.0 - mx, p.1 - my);
        sxx += dx * dx / n;
        sxy += dx * dy / n;
        syy += dy * dy / n;
    }
    let det = sxx * syy - sxy * sxy;
    if det.is_nan() || det <= 1e-9 {
        return f64::INFINITY;
    }
    let (wf, hf) = (f64::from(w) - 1.0, f64::from(h) - 1.0);
    let leverage = [(0.0, 0.0), (wf, 0.0), (0.0, hf), (wf, hf)]
        .iter()
        .map(|&(cx, cy)| {
            let (dx, dy) = (cx - mx, cy - my);
            (syy * dx * dx - 2.0 * sxy * dx * dy + sxx * dy * dy) / det
        })
        .fold(0.0, f64::max);
    residual_px * ((1.0 + leverage) / n).sqrt()
}

/// The failure detector: an estimate is refused when too few corners were found, too few tracks
/// survived, too few fit one motion, or the fit leaves them more than `max_residual_px` apart;
/// its quality otherwise. The error says which test failed, with its numbers.
pub(super) fn judge(s: &FitStats, p: &FeatureParams) -> Result<u8, EstimateError> {
    if s.features < p.min_inliers {
        return Err(EstimateError::TooFewFeatures {
            found: s.features,
            needed: p.min_inliers,
        });
    }
    if s.tracked < p.min_inliers {
        return Err(EstimateError::TracksLost {
            survived: s.tracked,
            of: s.features,
        });
    }
    let ratio = f64::from(s.inliers) / f64::from(s.tracked);
    if s.inliers < p.min_inliers || ratio < p.min_inlier_ratio {
        return Err(EstimateError::TooFewInliers {
            inliers: s.inliers,
            of: s.tracked,
        });
    }
    if s.residual_px.is_nan() || s.residual_px > p.max_residual_px {
        return Err(EstimateError::Rejected(format!(
            "the fit leaves its {} inliers {:.2} px from the tracks (rms; {:.2} allowed)",
            s.inliers, s.residual_px, p.max_residual_px
        )));
    }
    if s.corner_sigma_px.is_nan() || s.corner_sigma_px > p.max_corner_sigma_px {
        return Err(EstimateError::Rejected(format!(
            "its {} inliers predict the section's corners to {:.2} px (1 sigma; {:.2} allowed)",
            s.inliers, s.corner_sigma_px, p.max_corner_sigma_px
        )));
    }
    Ok(quality(s, p))
}

/// Quality 1-255 of an accepted estimate: the share of the tracks that fit, their number (full
/// marks from 50) and the precision they predict at the corners (0 at
/// `max_corner_sigma_px`).
pub(super) fn quality(s: &FitStats, p: &FeatureParams) -> u8 {
    let ratio = f64::from(s.inliers) / f64::from(s.tracked.max(1));
    let count = (f64::from(s.inliers) / 50.0).min(1.0);
    let precise = (1.0 - s.corner_sigma_px / p.max_corner_sigma_px).clamp(0.0, 1.0);
    (255.0 * ratio * count * precise).round().clamp(1.0, 255.0) as u8
}

/// The tracks `src -> dst` in the ideal section of `lens` (both ends undistorted; a pair with
/// an end outside the invertible region dropped), with the original `dst` of each pair kept.
fn undistorted(
    src: &Vector<Point2f>,
    dst: &Vector<Point2f>,
    lens: &SectionLens,
) -> (Vector<Point2f>, Vector<Point2f>, Vector<Point2f>) {
    let ideal = |q: Point2f| {
        lens.to_ideal(f64::from(q.x), f64::from(q.y))
            .map(|(x, y)| Point2f::new(x as f32, y as f32))
    };
    let (mut s, mut d, mut original) = (Vector::new(), Vector::new(), Vector::new());
    for (a, b) in src.iter().zip(dst.iter()) {
        if let (Some(ia), Some(ib)) = (ideal(a), ideal(b)) {
            s.push(ia);
            d.push(ib);
            original.push(b);
        }
    }
    (s, d, original)
}

/// The robust affine fit (`partial`: 4 dof) of `src -> dst` (OpenCV coordinates of a `w x h`
/// section; with a `lens`, fitted between the undistorted tracks, [`crate::lens`]): the
/// estimate (its counts and quality still to be judged), its stats, and the inliers' `dst`
/// points (as given).
pub(super) fn fit(
    src: &Vector<Point2f>,
    dst: &Vector<Point2f>,
    p: &FeatureParams,
    partial: bool,
    size: (u32, u32),
    lens: Option<&SectionLens>,
) -> Result<(Estimate, FitStats, Vector<Point2f>), EstimateError> {
    match lens {
        None => fit_tracks(src, dst, dst, p, partial, size),
        Some(l) => {
            let (s, d, original) = undistorted(src, dst, l);
            let (kept, of) = (s.len() as u32, src.len() as u32);
            if kept < p.min_inliers && of >= p.min_inliers {
                return Err(EstimateError::Rejected(format!(
                    "only {kept} of {of} tracks lie where the lens can be undistorted (is it \
                     this camera's?)"
                )));
            }
            fit_tracks(&s, &d, &original, p, partial, size)
        }
    }
}

/// [`fit`] of tracks in the coordinates to fit; `keep` holds what to return of each inlier.
fn fit_tracks(
    src: &Vector<Point2f>,
    dst: &Vector<Point2f>,
    keep: &Vector<Point2f>,
    p: &FeatureParams,
    partial: bool,
    (w, h): (u32, u32),
) -> Result<(Estimate, FitStats, Vector<Point2f>), EstimateError> {
    let n = src.len() as u32;
    let mut stats = FitStats {
        features: n,
        tracked: n,
        inliers: 0,
        residual_px: f64::INFINITY,
        corner_sigma_px: f64::INFINITY,
    };
    if n < p.min_inliers {
        return Err(EstimateError::TracksLost { survived: n, of: n });
    }
    let mut inliers = Mat::default();
    let (method, thr) = (calib3d::RANSAC, p.ransac_threshold_px);
    let m = if partial {
        calib3d::estimate_affine_partial_2d(src, dst, &mut inliers, method, thr, 2000, 0.99, 10)?
    } else {
        calib3d::estimate_affine_2d(src, dst, &mut inliers, method, thr, 2000, 0.99, 10)?
    };
    let (a, b) = affine_from(&m)?;
    let mut kept = Vector::<Point2f>::new();
    let mut at = Vec::new();
    let mut sq = 0.0;
    for (i, ((s, d), k)) in src.iter().zip(dst.iter()).zip(keep.iter()).enumerate() {
        if inliers.at::<u8>(i as i32).is_ok_and(|v| *v != 0) {
            let (x, y) = (f64::from(s.x), f64::from(s.y));
            let ex = a[0][0] * x + a[0][1] * y + b[0] - f64::from(d.x);
            let ey = a[1][0] * x + a[1][1] * y + b[1] - f64::from(d.y);
            sq += ex * ex + ey * ey;
            kept.push(k);
            at.push((x, y));
        }
    }
    stats.inliers = kept.len() as u32;
    // Per coordinate: the rms of the 2-d residuals over sqrt(2).
    stats.residual_px = (sq / f64::from(stats.inliers.max(1))).sqrt();
    stats.corner_sigma_px =
        corner_sigma_px(&at, stats.residual_px / std::f64::consts::SQRT_2, w, h);
    let e = Estimate {
        a,
        b_px: centre(a, b, w, h),
        quality: 0,
        features: n,
        tracked: n,
        inliers: stats.inliers,
        residual_px: stats.residual_px,
        corner_sigma_px: stats.corner_sigma_px,
        reused_tracks: false,
    };
    Ok((e, stats, kept))
}

//! The estimators. All work on two 8-bit sections of equal size.
//!
//! | name | method | fit |
//! |---|---|---|
//! | `harris-rigid` | the paper's OpenCV chain: Harris corners in both frames, ORB descriptors at them, cross-checked Hamming matching | `estimateAffinePartial2D` (4 dof, the successor of `estimateRigidTransform`), RANSAC |
//! | `lk` | Shi-Tomasi corners, pyramidal Lucas-Kanade forward and backward, forward-backward check | `estimateAffine2D` (6 dof), RANSAC, Levenberg-Marquardt refinement |
//! | `ecc` | dense: `findTransformECC`, affine motion, from the identity | maximises the correlation over every pixel |
//! | `klt` | `lk` on a stream: the last pair's inliers are tracked on, corners detected only when fewer than 40 remain | as `lk` |
//! | `lk-ecc` | `lk`, then `ecc` started from it (fewer iterations, no false minimum) | dense |

use crate::{centre, check_pair, AffineEstimator, Estimate, EstimateError, GrayImage};
use opencv::core::{self, Mat, Point2f, Size, TermCriteria, Vector};
use opencv::prelude::*;
use opencv::{calib3d, features2d, imgproc, video};
use serde::{Deserialize, Serialize};

fn mat(img: &GrayImage) -> Result<opencv::boxed_ref::BoxedRef<'_, Mat>, EstimateError> {
    Ok(Mat::new_rows_cols_with_data(
        img.height as i32,
        img.width as i32,
        &img.data,
    )?)
}

/// Parameters of the feature-based estimators, with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeatureParams {
    /// Most corners kept. Default 60 (flow-bench: more buys no accuracy on 200 x 200).
    pub max_corners: i32,
    /// Corner quality relative to the best one (OpenCV's `qualityLevel`). Default 0.01.
    pub quality_level: f64,
    /// Smallest distance between corners, px. Default 10.
    pub min_distance_px: f64,
    /// Fewest inliers for a valid fit. Default 8.
    pub min_inliers: u32,
    /// RANSAC reprojection threshold, px. Default 1.0.
    pub ransac_threshold_px: f64,
    /// Lucas-Kanade window side, px. Default 9 (flow-bench: 11 costs 10 % more time and buys
    /// no accuracy on 200 x 200).
    pub lk_window_px: i32,
    /// Lucas-Kanade pyramid levels above the base. Default 2 (with the 9 px window: about 30 px
    /// of motion, far more than a frame at 25 Hz brings).
    pub lk_levels: i32,
    /// Largest forward-backward error kept, px. Default 0.3.
    pub max_fb_error_px: f32,
    /// Lucas-Kanade iterations per level, at most. Default 10.
    pub lk_max_iterations: i32,
    /// Lucas-Kanade stops when its update is below this, px. Default 0.03 (flow-bench: 0.02
    /// costs 6 % more time and changes no figure of Table I in its third digit; the robust fit
    /// averages the tracks).
    pub lk_epsilon_px: f64,
}

impl Default for FeatureParams {
    fn default() -> Self {
        Self {
            max_corners: 60,
            quality_level: 0.01,
            min_distance_px: 10.0,
            min_inliers: 8,
            ransac_threshold_px: 1.0,
            lk_window_px: 9,
            lk_levels: 2,
            max_fb_error_px: 0.3,
            lk_max_iterations: 10,
            lk_epsilon_px: 0.03,
        }
    }
}

fn affine_from(m: &Mat) -> Result<([[f64; 2]; 2], [f64; 2]), EstimateError> {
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

fn feature_quality(inliers: u32, total: u32, min_inliers: u32) -> u8 {
    if total == 0 || inliers < min_inliers {
        return 0;
    }
    let ratio = f64::from(inliers) / f64::from(total);
    let count = (f64::from(inliers) / 50.0).min(1.0);
    (255.0 * ratio * count).round().clamp(1.0, 255.0) as u8
}

fn corners(
    img: &impl core::ToInputArray,
    p: &FeatureParams,
    harris: bool,
) -> Result<Vector<Point2f>, EstimateError> {
    let mut pts = Vector::<Point2f>::new();
    imgproc::good_features_to_track(
        img,
        &mut pts,
        p.max_corners,
        p.quality_level,
        p.min_distance_px,
        &core::no_array(),
        3,
        harris,
        0.04,
    )?;
    Ok(pts)
}

/// The robust affine fit (`partial`: 4 dof), and the RANSAC inliers' `dst` points.
fn fit(
    src: &Vector<Point2f>,
    dst: &Vector<Point2f>,
    p: &FeatureParams,
    partial: bool,
    w: u32,
    h: u32,
) -> Result<(Estimate, Vector<Point2f>), EstimateError> {
    let n = src.len() as u32;
    if n < p.min_inliers {
        return Err(EstimateError::TooFewFeatures { found: n });
    }
    let mut inliers = Mat::default();
    let m = if partial {
        calib3d::estimate_affine_partial_2d(
            src,
            dst,
            &mut inliers,
            calib3d::RANSAC,
            p.ransac_threshold_px,
            2000,
            0.99,
            10,
        )?
    } else {
        calib3d::estimate_affine_2d(
            src,
            dst,
            &mut inliers,
            calib3d::RANSAC,
            p.ransac_threshold_px,
            2000,
            0.99,
            10,
        )?
    };
    let (a, b) = affine_from(&m)?;
    let mut kept = Vector::<Point2f>::new();
    for (i, d) in dst.iter().enumerate() {
        if inliers.at::<u8>(i as i32).is_ok_and(|v| *v != 0) {
            kept.push(d);
        }
    }
    let k = kept.len() as u32;
    if k < p.min_inliers {
        return Err(EstimateError::FitFailed(format!("{k} inliers of {n}")));
    }
    Ok((
        Estimate {
            a,
            b_px: centre(a, b, w, h),
            quality: feature_quality(k, n, p.min_inliers),
            features: n,
            inliers: k,
            reused_tracks: false,
        },
        kept,
    ))
}

/// The paper's baseline: Harris corners in both frames, matched by descriptor, a 4-dof fit.
pub struct HarrisRigid {
    /// Parameters.
    pub params: FeatureParams,
    orb: core::Ptr<features2d::ORB>,
    matcher: features2d::BFMatcher,
}

impl HarrisRigid {
    /// With default parameters.
    pub fn new() -> Result<Self, EstimateError> {
        Ok(Self {
            params: FeatureParams {
                ransac_threshold_px: 2.0,
                ..FeatureParams::default()
            },
            orb: features2d::ORB::create(
                500,
                1.2,
                1,
                15,
                0,
                2,
                features2d::ORB_ScoreType::HARRIS_SCORE,
                15,
                20,
            )?,
            matcher: features2d::BFMatcher::new(core::NORM_HAMMING, true)?,
        })
    }
}

impl AffineEstimator for HarrisRigid {
    fn name(&self) -> &'static str {
        "harris-rigid"
    }

    fn estimate(&mut self, prev: &GrayImage, curr: &GrayImage) -> Result<Estimate, EstimateError> {
        check_pair(prev, curr)?;
        let (m0, m1) = (mat(prev)?, mat(curr)?);
        let mut kps = [
            Vector::<core::KeyPoint>::new(),
            Vector::<core::KeyPoint>::new(),
        ];
        let mut descs = [Mat::default(), Mat::default()];
        for (i, m) in [&m0, &m1].into_iter().enumerate() {
            for pt in corners(m, &self.params, true)? {
                kps[i].push(core::KeyPoint::new_point(pt, 15.0, -1.0, 0.0, 0, -1)?);
            }
            self.orb.compute(m, &mut kps[i], &mut descs[i])?;
        }
        let found = kps[0].len().min(kps[1].len()) as u32;
        if found < self.params.min_inliers || descs[0].empty() || descs[1].empty() {
            return Err(EstimateError::TooFewFeatures { found });
        }
        let mut matches = Vector::<core::DMatch>::new();
        self.matcher
            .train_match(&descs[0], &descs[1], &mut matches, &core::no_array())?;
        let (mut src, mut dst) = (Vector::<Point2f>::new(), Vector::<Point2f>::new());
        for m in &matches {
            src.push(kps[0].get(m.query_idx as usize)?.pt());
            dst.push(kps[1].get(m.train_idx as usize)?.pt());
        }
        fit(&src, &dst, &self.params, true, prev.width, prev.height).map(|(e, _)| e)
    }
}

/// Pyramidal Lucas-Kanade with a forward-backward check and a 6-dof robust fit: `lk`, and,
/// with track reuse, `klt`.
///
/// Each frame's pyramid (with its gradients) is built once: a stream of frames passes each
/// frame first as `curr`, then as `prev`, and the pyramid of the last `curr` is kept for the
/// next call when that call's `prev` is the same image (compared byte for byte) and the window
/// and levels have not changed. This cache changes no estimate.
///
/// Track reuse (`klt`, as KLT trackers do): with [`PyrLk::redetect_below`] above 0, the inliers
/// of the last pair, where they landed in its `curr`, are this pair's features while at least
/// that many remain, and corners are detected afresh only when fewer do. Corner detection is
/// about four fifths of `lk`'s time on a 200 x 200 section (flow-bench: 0.91 ms a pair for
/// `lk`, 0.19 ms for `klt` on the pairs where it reuses tracks). Estimates then depend on the frames
/// before: only on a stream of consecutive frames are tracks reused (the cache's condition).
#[derive(Debug, Default)]
pub struct PyrLk {
    /// Parameters.
    pub params: FeatureParams,
    /// Fewest kept tracks to reuse them instead of detecting corners; 0 detects on every pair.
    /// Default 0 (`lk`); `klt` uses [`KLT_REDETECT_BELOW`].
    pub redetect_below: u32,
    last: Option<LastFrame>,
}

/// `klt`'s [`PyrLk::redetect_below`]: two thirds of the default 60 corners (flow-bench: the
/// accuracy of `lk` on `data/sequences` at a sixth of its detections).
pub const KLT_REDETECT_BELOW: u32 = 40;

/// What [`PyrLk`] keeps of the last `curr` frame.
#[derive(Debug)]
struct LastFrame {
    image: GrayImage,
    pyramid: Vector<Mat>,
    /// The (window, levels) the pyramid was built with.
    built_with: (i32, i32),
    /// The last pair's inliers, in this frame.
    tracks: Vector<Point2f>,
}

impl Clone for PyrLk {
    /// The parameters; the cache starts empty.
    fn clone(&self) -> Self {
        Self {
            params: self.params,
            redetect_below: self.redetect_below,
            last: None,
        }
    }
}

impl PyrLk {
    /// `lk` with these parameters.
    pub fn new(params: FeatureParams) -> Self {
        Self {
            params,
            redetect_below: 0,
            last: None,
        }
    }

    /// `klt`: these parameters, reusing tracks while [`KLT_REDETECT_BELOW`] remain.
    pub fn klt(params: FeatureParams) -> Self {
        Self {
            params,
            redetect_below: KLT_REDETECT_BELOW,
            last: None,
        }
    }

    fn pyramid(&self, m: &impl core::ToInputArray) -> Result<Vector<Mat>, EstimateError> {
        let p = &self.params;
        let mut pyr = Vector::<Mat>::new();
        video::build_optical_flow_pyramid(
            m,
            &mut pyr,
            Size::new(p.lk_window_px, p.lk_window_px),
            p.lk_levels,
            true,
            core::BORDER_REFLECT_101,
            core::BORDER_CONSTANT,
            // Copy: the pyramid outlives the caller's frame.
            false,
        )?;
        Ok(pyr)
    }

    /// The estimate, and the frame to keep for the next call.
    fn estimate_keeping(
        &self,
        prev: &GrayImage,
        curr: &GrayImage,
        last: Option<LastFrame>,
    ) -> (Result<Estimate, EstimateError>, Option<LastFrame>) {
        let (m0, m1) = match (mat(prev), mat(curr)) {
            (Ok(a), Ok(b)) => (a, b),
            (Err(e), _) | (_, Err(e)) => return (Err(e), None),
        };
        let built_with = (self.params.lk_window_px, self.params.lk_levels);
        let (pyr0, tracks) = match last {
            Some(l) if l.image == *prev && l.built_with == built_with => {
                (Ok(l.pyramid), Some(l.tracks))
            }
            _ => (self.pyramid(&m0), None),
        };
        let (pyr0, pyr1) = match (pyr0, self.pyramid(&m1)) {
            (Ok(a), Ok(b)) => (a, b),
            (Err(e), _) | (_, Err(e)) => return (Err(e), None),
        };
        let reuse = tracks.filter(|t| {
            self.redetect_below > 0
                && t.len() as u32 >= self.redetect_below.max(self.params.min_inliers)
        });
        let reused_tracks = reuse.is_some();
        let fitted = self
            .tracks_on(&m0, &pyr0, &pyr1, reuse)
            .and_then(|(src, dst)| fit(&src, &dst, &self.params, false, prev.width, prev.height));
        let (result, tracks) = match fitted {
            Ok((e, kept)) => (Ok(Estimate { reused_tracks, ..e }), kept),
            Err(e) => (Err(e), Vector::new()),
        };
        let keep = LastFrame {
            image: curr.clone(),
            pyramid: pyr1,
            built_with,
            tracks,
        };
        (result, Some(keep))
    }

    /// Forward-backward checked tracks from `prev` to `curr`: of `features` if given, else of
    /// corners detected in `prev`.
    fn tracks_on(
        &self,
        m0: &impl core::ToInputArray,
        pyr0: &Vector<Mat>,
        pyr1: &Vector<Mat>,
        features: Option<Vector<Point2f>>,
    ) -> Result<(Vector<Point2f>, Vector<Point2f>), EstimateError> {
        let p = &self.params;
        let p0 = match features {
            Some(f) => f,
            None => corners(m0, p, false)?,
        };
        if (p0.len() as u32) < p.min_inliers {
            return Err(EstimateError::TooFewFeatures {
                found: p0.len() as u32,
            });
        }
        let crit = TermCriteria::new(
            core::TermCriteria_COUNT + core::TermCriteria_EPS,
            p.lk_max_iterations,
            p.lk_epsilon_px,
        )?;
        let win = Size::new(p.lk_window_px, p.lk_window_px);
        let (mut p1, mut st, mut err) = (
            Vector::<Point2f>::new(),
            Vector::<u8>::new(),
            Vector::<f32>::new(),
        );
        video::calc_optical_flow_pyr_lk(
            pyr0,
            pyr1,
            &p0,
            &mut p1,
            &mut st,
            &mut err,
            win,
            p.lk_levels,
            crit,
            0,
            1e-4,
        )?;
        let (mut back, mut st_b) = (Vector::<Point2f>::new(), Vector::<u8>::new());
        video::calc_optical_flow_pyr_lk(
            pyr1,
            pyr0,
            &p1,
            &mut back,
            &mut st_b,
            &mut err,
            win,
            p.lk_levels,
            crit,
            0,
            1e-4,
        )?;
        let (mut src, mut dst) = (Vector::<Point2f>::new(), Vector::<Point2f>::new());
        for i in 0..p0.len() {
            let (a, b, c) = (p0.get(i)?, p1.get(i)?, back.get(i)?);
            let fb = ((a.x - c.x).powi(2) + (a.y - c.y).powi(2)).sqrt();
            if st.get(i)? == 1 && st_b.get(i)? == 1 && fb <= p.max_fb_error_px {
                src.push(a);
                dst.push(b);
            }
        }
        Ok((src, dst))
    }
}

impl AffineEstimator for PyrLk {
    fn name(&self) -> &'static str {
        if self.redetect_below > 0 {
            "klt"
        } else {
            "lk"
        }
    }

    fn estimate(&mut self, prev: &GrayImage, curr: &GrayImage) -> Result<Estimate, EstimateError> {
        check_pair(prev, curr)?;
        let last = self.last.take();
        let (result, keep) = self.estimate_keeping(prev, curr, last);
        self.last = keep;
        result
    }
}

/// Parameters of the dense ECC alignment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EccParams {
    /// Most iterations. Default 60 (from the identity), 20 (from LK).
    pub max_iterations: i32,
    /// Convergence threshold on the correlation increment. Default 1e-5.
    pub epsilon: f64,
    /// Gaussian pre-filter size, px (odd). Default 5.
    pub gauss_filter_px: i32,
    /// Smallest image standard deviation (gray levels) for a textured frame. Default 2.
    pub min_std_gray: f64,
}

impl Default for EccParams {
    fn default() -> Self {
        Self {
            max_iterations: 60,
            epsilon: 1e-5,
            gauss_filter_px: 5,
            min_std_gray: 2.0,
        }
    }
}

fn ecc(
    prev: &GrayImage,
    curr: &GrayImage,
    p: &EccParams,
    init: Option<&Estimate>,
) -> Result<Estimate, EstimateError> {
    check_pair(prev, curr)?;
    let (m0, m1) = (mat(prev)?, mat(curr)?);
    for m in [&m0, &m1] {
        let (mut mean, mut std) = (Mat::default(), Mat::default());
        core::mean_std_dev(m, &mut mean, &mut std, &core::no_array())?;
        if *std.at::<f64>(0)? < p.min_std_gray {
            return Err(EstimateError::TooFewFeatures { found: 0 });
        }
    }
    let (w, h) = (prev.width, prev.height);
    let mut warp = Mat::eye(2, 3, core::CV_32F)?.to_mat()?;
    if let Some(e) = init {
        // Back to OpenCV coordinates: b = b_c - A c + c.
        let c = [(f64::from(w) - 1.0) / 2.0, (f64::from(h) - 1.0) / 2.0];
        let b = [
            e.b_px[0] - e.a[0][0] * c[0] - e.a[0][1] * c[1] + c[0],
            e.b_px[1] - e.a[1][0] * c[0] - e.a[1][1] * c[1] + c[1],
        ];
        for (r, row) in e.a.iter().enumerate() {
            *warp.at_2d_mut::<f32>(r as i32, 0)? = row[0] as f32;
            *warp.at_2d_mut::<f32>(r as i32, 1)? = row[1] as f32;
            *warp.at_2d_mut::<f32>(r as i32, 2)? = b[r] as f32;
        }
    }
    let crit = TermCriteria::new(
        core::TermCriteria_COUNT + core::TermCriteria_EPS,
        p.max_iterations,
        p.epsilon,
    )?;
    let rho = video::find_transform_ecc(
        &m0,
        &m1,
        &mut warp,
        video::MOTION_AFFINE,
        crit,
        &core::no_array(),
        p.gauss_filter_px,
    )
    .map_err(|e| EstimateError::FitFailed(e.to_string()))?;
    let (a, b) = affine_from(&warp)?;
    Ok(Estimate {
        a,
        b_px: centre(a, b, w, h),
        quality: (255.0 * rho.clamp(0.0, 1.0)).round() as u8,
        features: w * h,
        inliers: w * h,
        reused_tracks: false,
    })
}

/// Dense ECC alignment from the identity.
#[derive(Debug, Clone, Default)]
pub struct Ecc {
    /// Parameters.
    pub params: EccParams,
}

impl AffineEstimator for Ecc {
    fn name(&self) -> &'static str {
        "ecc"
    }

    fn estimate(&mut self, prev: &GrayImage, curr: &GrayImage) -> Result<Estimate, EstimateError> {
        ecc(prev, curr, &self.params, None)
    }
}

/// Lucas-Kanade, then ECC from it.
#[derive(Debug, Clone)]
pub struct LkEcc {
    /// The first stage.
    pub lk: PyrLk,
    /// The refinement.
    pub params: EccParams,
}

impl Default for LkEcc {
    fn default() -> Self {
        Self {
            lk: PyrLk::default(),
            params: EccParams {
                max_iterations: 20,
                ..EccParams::default()
            },
        }
    }
}

impl AffineEstimator for LkEcc {
    fn name(&self) -> &'static str {
        "lk-ecc"
    }

    fn estimate(&mut self, prev: &GrayImage, curr: &GrayImage) -> Result<Estimate, EstimateError> {
        let first = self.lk.estimate(prev, curr)?;
        let mut e = ecc(prev, curr, &self.params, Some(&first))?;
        e.features = first.features;
        e.inliers = first.inliers;
        Ok(e)
    }
}

/// The estimators, by name. The default, [`EstimatorKind::Klt`], was chosen by `flow-bench` on `data/sequences` (all 87 pairs of the
/// three sequences, three passes, one core;
/// `cargo run --release -p ofbench --bin flow-bench -- --repeat 3 data/sequences/*`):
///
/// | estimator | std A terms, all (worst sequence) | std b (px), all (worst) | ms median / mean / p99 |
/// |---|---|---|---|
/// | harris-rigid (the paper's) | 1.2e-3 to 1.3e-3 (1.7e-3) | 0.101 / 0.086 (0.108) | 1.47 / 1.49 / 1.71 |
/// | lk | 0.68e-3 to 1.11e-3 (1.81e-3) | 0.050 / 0.037 (0.081) | 0.91 / 0.95 / 1.30 |
/// | **klt** | 0.60e-3 to 1.04e-3 (1.72e-3) | 0.050 / 0.036 (0.078) | 0.19 / 0.29 / 1.16 |
/// | ecc | 0.12e-3 to 0.62e-3 (0.96e-3) | 0.010 / 0.012 (0.021) | 6.1 / 11.3 / 64 |
/// | lk-ecc | 0.12e-3 to 0.62e-3 (0.95e-3) | 0.009 / 0.012 (0.021) | 5.6 / 6.8 / 23 |
///
/// All beat Table I's EVA row (0.0022-0.0038 on A, 2-3 px on b) on exact truth. `klt` is as
/// accurate as `lk` (it is `lk` on the pairs where it detects corners) and five times faster on
/// a stream: it tracked the last pair's inliers on 231 of the 261 pairs; the p99 is a pair that
/// detects. It meets the goals on every sequence (A under 0.002, b under 0.1 px, under 1 ms).
/// `lk` is the choice for pairs that are not a stream. `ecc` is five times more accurate on b
/// and far slower, with a long tail: the choice for offline work.

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum EstimatorKind {
    /// The paper's OpenCV chain.
    HarrisRigid,
    /// Pyramidal Lucas-Kanade on each pair.
    Lk,
    /// `lk` on a stream, reusing its tracks (the default).
    #[default]
    Klt,
    /// Dense ECC from the identity.
    Ecc,
    /// `lk`, then ECC from it.
    LkEcc,
}

impl EstimatorKind {
    /// Every estimator.
    pub const ALL: [Self; 5] = [
        Self::HarrisRigid,
        Self::Lk,
        Self::Klt,
        Self::Ecc,
        Self::LkEcc,
    ];

    /// Its name (`harris-rigid`, `lk`, `klt`, `ecc`, `lk-ecc`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::HarrisRigid => "harris-rigid",
            Self::Lk => "lk",
            Self::Klt => "klt",
            Self::Ecc => "ecc",
            Self::LkEcc => "lk-ecc",
        }
    }

    /// A new estimator of this kind with its default parameters.
    pub fn build(&self) -> Result<Box<dyn AffineEstimator>, EstimateError> {
        Ok(match self {
            Self::HarrisRigid => Box::new(HarrisRigid::new()?),
            Self::Lk => Box::new(PyrLk::default()),
            Self::Klt => Box::new(PyrLk::klt(FeatureParams::default())),
            Self::Ecc => Box::new(Ecc::default()),
            Self::LkEcc => Box::new(LkEcc::default()),
        })
    }
}

impl std::fmt::Display for EstimatorKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is no estimator.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnknownEstimator(pub String);

impl std::fmt::Display for UnknownEstimator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let known: Vec<&str> = EstimatorKind::ALL.iter().map(EstimatorKind::name).collect();
        write!(
            f,
            "unknown estimator `{}` (known: {})",
            self.0,
            known.join(", ")
        )
    }
}

impl std::error::Error for UnknownEstimator {}

impl std::str::FromStr for EstimatorKind {
    type Err = UnknownEstimator;
    fn from_str(s: &str) -> Result<Self, UnknownEstimator> {
        Self::ALL
            .into_iter()
            .find(|e| e.name() == s)
            .ok_or_else(|| UnknownEstimator(s.to_owned()))
    }
}

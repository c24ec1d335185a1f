//! `lk` and `klt`: pyramidal Lucas-Kanade with a forward-backward check and a 6-dof robust fit.

use super::fit::{corners, fit, judge, quality, FitStats};
use super::{mat, EstimatorParameters, FeatureParams};
use crate::lens::SectionLens;
use crate::pair_gain::PairGain;
use crate::photometric::normalise_measured;
use crate::prior::Prior;
use crate::{check_pair, AffineEstimator, Estimate, EstimateError, GrayImage};
use opencv::core::{Mat, Point2f, Vector};

/// Pyramidal Lucas-Kanade with a forward-backward check and a 6-dof robust fit: `lk`, and,
/// with track reuse, `klt`.
///
/// Each frame is normalised for gain and bias ([`crate::photometric`]) and its pyramid (with
/// its gradients) built once: a stream of frames passes each frame first as `curr`, then as
/// `prev`, and the pyramid of the last `curr` is kept for the next call when that call's `prev`
/// is the same image (compared byte for byte) and the window and levels have not changed. This
/// cache changes no estimate.
///
/// With a [`Prior`], each track starts where the prior moves it (and the backward track where
/// the prior's inverse moves it back), so that the search covers only the prior's error.
///
/// Track reuse (`klt`, as KLT trackers do): with [`PyrLk::redetect_below`] above 0, the inliers
/// of the last pair, where they landed in its `curr`, are this pair's features while at least
/// that many remain, and corners are detected afresh only when fewer do. Corner detection is
/// about four fifths of `lk`'s time on a 200 x 200 section. Estimates then depend on the frames
/// before: only on a stream of consecutive frames are tracks reused (the cache's condition).
#[derive(Debug, Default)]
pub struct PyrLk {
    /// Parameters.
    pub params: FeatureParams,
    /// Fewest kept tracks to reuse them instead of detecting corners; 0 detects on every pair.
    /// Default 0 (`lk`); `klt` uses [`KLT_REDETECT_BELOW`].
    pub redetect_below: u32,
    /// The camera's lens ([`AffineEstimator::set_lens`]).
    pub lens: Option<SectionLens>,
    last: Option<LastFrame>,
}

/// `klt`'s [`PyrLk::redetect_below`]: two thirds of the default 60 corners (flow-bench: the
/// accuracy of `lk` on `data/sequences` at a sixth of its detections).
pub const KLT_REDETECT_BELOW: u32 = 40;

/// Checked tracks: `(src, dst, features)`, the features' count before the checks.
type Tracks = (Vector<Point2f>, Vector<Point2f>, u32);

/// What [`PyrLk`] keeps of the last `curr` frame.
#[derive(Debug)]
struct LastFrame {
    /// The frame as given (the cache's key).
    image: GrayImage,
    /// It, normalised, with its pyramid.
    prepared: Prepared,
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
            lens: self.lens,
            last: None,
        }
    }
}

/// One frame ready to track: normalised, with its pyramid.
#[derive(Debug)]
struct Prepared {
    image: GrayImage,
    pyramid: Vector<Mat>,
    /// The raw frame's mean and standard deviation, gray levels (its normalisation's).
    raw_mean_std: (f64, f64),
}

impl PyrLk {
    /// `lk` with these parameters.
    pub fn new(params: FeatureParams) -> Self {
        Self {
            params,
            redetect_below: 0,
            lens: None,
            last: None,
        }
    }

    /// `klt`: these parameters, reusing tracks while [`KLT_REDETECT_BELOW`] remain.
    pub fn klt(params: FeatureParams) -> Self {
        Self {
            params,
            redetect_below: KLT_REDETECT_BELOW,
            lens: None,
            last: None,
        }
    }

    fn prepare(&self, img: &GrayImage) -> Result<Prepared, EstimateError> {
        let p = &self.params;
        let (image, raw_mean_std) = normalise_measured(img);
        // Its own copy: the pyramid outlives the caller's frame.
        let pyramid = crate::lk::pyramid(&mat(&image)?, p.lk_window_px, p.lk_levels)?;
        Ok(Prepared {
            image,
            pyramid,
            raw_mean_std,
        })
    }

    /// The estimate, and the frame to keep for the next call.
    fn estimate_keeping(
        &self,
        prev: &GrayImage,
        curr: &GrayImage,
        prior: Option<&Prior>,
        last: Option<LastFrame>,
    ) -> (Result<Estimate, EstimateError>, Option<LastFrame>) {
        let built_with = (self.params.lk_window_px, self.params.lk_levels);
        let (p0, tracks) = match last {
            Some(l) if l.image == *prev && l.built_with == built_with => {
                (Ok(l.prepared), Some(l.tracks))
            }
            _ => (self.prepare(prev), None),
        };
        let (p0, p1) = match (p0, self.prepare(curr)) {
            (Ok(a), Ok(b)) => (a, b),
            (Err(e), _) | (_, Err(e)) => return (Err(e), None),
        };
        let reuse = tracks.filter(|t| {
            self.redetect_below > 0
                && t.len() as u32 >= self.redetect_below.max(self.params.min_inliers)
        });
        let reused_tracks = reuse.is_some();
        let size = (prev.width, prev.height);
        let fitted = self.measure((&p0, &p1, curr), reuse, prior, size);
        let (result, tracks) = match fitted {
            Ok((e, kept)) => (Ok(Estimate { reused_tracks, ..e }), kept),
            Err(e) => (Err(e), Vector::new()),
        };
        let keep = LastFrame {
            image: curr.clone(),
            prepared: p1,
            built_with,
            tracks,
        };
        (result, Some(keep))
    }

    /// The estimate of the prepared pair (`curr` as given beside its preparation) and its
    /// inliers in `curr`: features tracked, tracked again if the pair's gray levels need it
    /// ([`PyrLk::rematched`]), fitted and judged.
    fn measure(
        &self,
        (p0, p1, curr): (&Prepared, &Prepared, &GrayImage),
        reuse: Option<Vector<Point2f>>,
        prior: Option<&Prior>,
        size: (u32, u32),
    ) -> Result<(Estimate, Vector<Point2f>), EstimateError> {
        let f = self.features(p0, reuse)?;
        let tracks = self.track(&p0.pyramid, &p1.pyramid, f, prior, size)?;
        let ((src, dst, n), again) = self.rematched(p0, (curr, p1.raw_mean_std), tracks)?;
        let p1 = again.as_ref().unwrap_or(p1);
        let (e, kept) = self.fit_judged(&src, &dst, n, size)?;
        Ok((self.evidence_judged((p0, p1), e, &kept, size), kept))
    }

    /// The tracks `(src, dst, features)` again, when the two frames' own normalisations give
    /// the ground both show gray levels more than [`FeatureParams::rematch_gap_gray`] apart
    /// ([`crate::pair_gain`]: the view's content changed): `curr` carried onto `prev`'s gray
    /// levels by the gain and offset measured where the tracks' affine map overlays the
    /// frames, and the survivors tracked on it from where they landed (with the prior's
    /// levels), forward and backward, checked again. With the pair's preparation so carried;
    /// the tracks as they are (and none) otherwise.
    fn rematched(
        &self,
        p0: &Prepared,
        (curr, raw_mean_std): (&GrayImage, (f64, f64)),
        (src, dst, n): Tracks,
    ) -> Result<(Tracks, Option<Prepared>), EstimateError> {
        let threshold = self.params.rematch_gap_gray;
        if threshold == f64::INFINITY {
            return Ok(((src, dst, n), None));
        }
        let pairs: Vec<_> = src
            .iter()
            .zip(dst.iter())
            .map(|(a, b)| ((a.x, a.y), (b.x, b.y)))
            .collect();
        let gain = PairGain::over_overlap_measured(&p0.image, (curr, raw_mean_std), &pairs);
        let Some(gain) = gain.filter(|g| g.gap_gray > threshold) else {
            return Ok(((src, dst, n), None));
        };
        let image = gain.apply(curr);
        let p = &self.params;
        let pyramid = crate::lk::pyramid(&mat(&image)?, p.lk_window_px, p.lk_levels)?;
        let p1 = Prepared {
            image,
            pyramid,
            raw_mean_std,
        };
        let mut fwd = dst;
        let status = self.lk(&p0.pyramid, &p1.pyramid, &src, &mut fwd, true)?;
        let mut back = src.clone();
        let status_b = self.lk(&p1.pyramid, &p0.pyramid, &fwd, &mut back, true)?;
        let (src, dst) = crate::lk::forward_backward_survivors(
            (&src, &fwd, &back),
            (&status, &status_b),
            p.max_fb_error_px,
        )?;
        Ok(((src, dst, n), Some(p1)))
    }

    /// The features to track: the last pair's inliers if given, else corners of `prev`.
    fn features(
        &self,
        prev: &Prepared,
        reuse: Option<Vector<Point2f>>,
    ) -> Result<Vector<Point2f>, EstimateError> {
        match reuse {
            Some(f) => Ok(f),
            None => corners(&mat(&prev.image)?, &self.params, false),
        }
    }

    /// The robust fit of the tracks, judged by the failure detector.
    fn fit_judged(
        &self,
        src: &Vector<Point2f>,
        dst: &Vector<Point2f>,
        features: u32,
        size: (u32, u32),
    ) -> Result<(Estimate, Vector<Point2f>), EstimateError> {
        let tracked = src.len() as u32;
        let judged = |stats: &FitStats| judge(stats, &self.params);
        if tracked < self.params.min_inliers {
            judged(&FitStats {
                features,
                tracked,
                inliers: 0,
                residual_px: f64::INFINITY,
                corner_sigma_px: f64::INFINITY,
            })?;
        }
        let (e, stats, kept) = fit(src, dst, &self.params, false, size, self.lens.as_ref())?;
        let stats = FitStats { features, ..stats };
        let quality = judged(&stats)?;
        Ok((
            Estimate {
                quality,
                features,
                tracked,
                ..e
            },
            kept,
        ))
    }

    /// `e` with its quality from the worst of three predictions of its error at the section's
    /// corners: the fit's corner sigma, the aperture-aware one ([`super::aperture`]) and, when
    /// `A` deforms the section, the gap of the check that undoes it ([`super::deformation`]).
    /// The estimate and whether it is refused are the fit's: only the quality moves. Through a
    /// lens, as fitted.
    fn evidence_judged(
        &self,
        (p0, p1): (&Prepared, &Prepared),
        e: Estimate,
        kept: &Vector<Point2f>,
        size: (u32, u32),
    ) -> Estimate {
        use super::deformation::{deformation_px, gap_px, MIN_DEFORMATION_PX};
        if self.lens.is_some() {
            return e;
        }
        let residual = e.residual_px / std::f64::consts::SQRT_2;
        let window = self.params.lk_window_px;
        let aperture = super::aperture::corner_sigma_px(&p1.image, &e, kept, window, residual)
            .unwrap_or(f64::INFINITY);
        let gap = if deformation_px(&e, size) > MIN_DEFORMATION_PX {
            gap_px(&p0.image, &p1.image, &e, kept, &self.params).unwrap_or(f64::INFINITY)
        } else {
            0.0
        };
        let sigma = aperture.max(gap);
        if sigma.is_nan() || sigma <= e.corner_sigma_px {
            return e;
        }
        let stats = FitStats {
            features: e.features,
            tracked: e.tracked,
            inliers: e.inliers,
            residual_px: e.residual_px,
            corner_sigma_px: sigma,
        };
        Estimate {
            quality: quality(&stats, &self.params),
            ..e
        }
    }

    /// Forward-backward checked tracks of `p0` from `prev` to `curr` (started where `prior`
    /// puts them): `(src, dst, features)`.
    fn track(
        &self,
        pyr0: &Vector<Mat>,
        pyr1: &Vector<Mat>,
        p0: Vector<Point2f>,
        prior: Option<&Prior>,
        (w, h): (u32, u32),
    ) -> Result<(Vector<Point2f>, Vector<Point2f>, u32), EstimateError> {
        let p = &self.params;
        let n = p0.len() as u32;
        if n < p.min_inliers {
            return Err(EstimateError::TooFewFeatures {
                found: n,
                needed: p.min_inliers,
            });
        }
        let c = ((f64::from(w) - 1.0) / 2.0, (f64::from(h) - 1.0) / 2.0);
        let moved = |pts: &Vector<Point2f>, m: &Prior| {
            crate::lk::moved_about(pts, m, c, self.lens.as_ref())
        };
        let prior = prior.copied().filter(Prior::is_finite);
        let mut p1 = prior.map_or_else(Vector::new, |m| moved(&p0, &m));
        let status = self.lk(pyr0, pyr1, &p0, &mut p1, prior.is_some())?;
        let initial = prior.is_some();
        let mut back = match prior.and_then(|m| m.inverse()) {
            Some(inv) => moved(&p1, &inv),
            None => Vector::new(),
        };
        let back_initial = initial && !back.is_empty();
        let status_b = self.lk(pyr1, pyr0, &p1, &mut back, back_initial)?;
        let (src, dst) = crate::lk::forward_backward_survivors(
            (&p0, &p1, &back),
            (&status, &status_b),
            p.max_fb_error_px,
        )?;
        Ok((src, dst, n))
    }

    /// One Lucas-Kanade pass from `from` to `to` (`next` holds the starting points when
    /// `initial`, and fewer levels are searched): the status of each point.
    fn lk(
        &self,
        from: &Vector<Mat>,
        to: &Vector<Mat>,
        pts: &Vector<Point2f>,
        next: &mut Vector<Point2f>,
        initial: bool,
    ) -> Result<Vector<u8>, EstimateError> {
        let p = &self.params;
        let levels = if initial {
            p.lk_levels_with_prior.clamp(0, p.lk_levels)
        } else {
            p.lk_levels
        };
        let pass = crate::lk::Pass {
            window_px: p.lk_window_px,
            levels,
            max_iterations: p.lk_max_iterations,
            epsilon_px: p.lk_epsilon_px,
            initial_flow: initial,
        };
        Ok(crate::lk::track(from, to, pts, next, &pass)?)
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

    fn parameters(&self) -> EstimatorParameters {
        EstimatorParameters {
            name: self.name(),
            features: self.params,
            redetect_below: (self.redetect_below > 0).then_some(self.redetect_below),
            ecc: None,
            lens: self.lens,
        }
    }

    fn set_lens(&mut self, lens: Option<SectionLens>) {
        self.lens = lens;
    }

    fn estimate_with(
        &mut self,
        prev: &GrayImage,
        curr: &GrayImage,
        prior: Option<&Prior>,
    ) -> Result<Estimate, EstimateError> {
        self.params.check()?;
        self.lens.as_ref().map_or(Ok(()), SectionLens::check)?;
        check_pair(prev, curr)?;
        let last = self.last.take();
        let (result, keep) = self.estimate_keeping(prev, curr, prior, last);
        self.last = keep;
        result
    }
}

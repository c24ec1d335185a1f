//! `harris-rigid`: the paper's OpenCV chain.

use super::fit::{corners, fit, judge, FitStats};
use super::{mat, EstimatorParameters, FeatureParams};
use crate::lens::SectionLens;
use crate::prior::Prior;
use crate::{check_pair, AffineEstimator, Estimate, EstimateError, GrayImage};
use opencv::core::{self, Mat, Point2f, Vector};
use opencv::features2d;
use opencv::prelude::*;

/// The paper's baseline: Harris corners in both frames, matched by descriptor, a 4-dof fit.
/// Matching needs no prior: it is ignored.
pub struct HarrisRigid {
    /// Parameters.
    pub params: FeatureParams,
    orb: core::Ptr<features2d::ORB>,
    matcher: features2d::BFMatcher,
    lens: Option<SectionLens>,
}

impl HarrisRigid {
    /// With default parameters (a 2 px RANSAC threshold: matched corners are only as good as
    /// their corner detector; a 1 px fit residual and a 0.4 px corner sigma allowed).
    pub fn new() -> Result<Self, EstimateError> {
        Ok(Self {
            params: FeatureParams {
                ransac_threshold_px: 2.0,
                max_residual_px: 1.0,
                max_corner_sigma_px: 0.4,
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
            lens: None,
        })
    }
}

impl AffineEstimator for HarrisRigid {
    fn name(&self) -> &'static str {
        "harris-rigid"
    }

    fn parameters(&self) -> EstimatorParameters {
        EstimatorParameters {
            name: self.name(),
            features: self.params,
            redetect_below: None,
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
        _prior: Option<&Prior>,
    ) -> Result<Estimate, EstimateError> {
        self.params.check()?;
        self.lens.as_ref().map_or(Ok(()), SectionLens::check)?;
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
            return Err(EstimateError::TooFewFeatures {
                found,
                needed: self.params.min_inliers,
            });
        }
        let mut matches = Vector::<core::DMatch>::new();
        self.matcher
            .train_match(&descs[0], &descs[1], &mut matches, &core::no_array())?;
        let (mut src, mut dst) = (Vector::<Point2f>::new(), Vector::<Point2f>::new());
        for m in &matches {
            src.push(kps[0].get(m.query_idx as usize)?.pt());
            dst.push(kps[1].get(m.train_idx as usize)?.pt());
        }
        let tracked = src.len() as u32;
        if tracked < self.params.min_inliers {
            return Err(EstimateError::TooFewMatches {
                matched: tracked,
                of: found,
            });
        }
        let (e, stats, _) = fit(
            &src,
            &dst,
            &self.params,
            true,
            (prev.width, prev.height),
            self.lens.as_ref(),
        )?;
        let stats = FitStats {
            features: found,
            ..stats
        };
        Ok(Estimate {
            quality: judge(&stats, &self.params)?,
            features: found,
            tracked,
            ..e
        })
    }
}

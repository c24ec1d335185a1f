//! `ecc` and `lk-ecc`: dense alignment by the enhanced correlation coefficient, checked by the
//! tracks of [`super::verify`] (its correlation alone passes wrong alignments).

use super::fit::judge;
use super::verify::verify;
use super::{affine_from_mat, mat, EstimatorParameters, FeatureParams, PyrLk};
use crate::lens::SectionLens;
use crate::prior::Prior;
use crate::{centre, check_pair, AffineEstimator, Estimate, EstimateError, GrayImage};
use opencv::core::{self, Mat, TermCriteria};
use opencv::prelude::*;
use opencv::video;

/// Parameters of the dense ECC alignment; each estimate checks them against their ranges first
/// ([`EccParams::check`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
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

/// ECC from `init` (or the identity): the estimate, not yet verified. With a `lens`, the
/// sections are undistorted into its ideal section first, where `init` and the estimate are.
fn ecc(
    prev: &GrayImage,
    curr: &GrayImage,
    p: &EccParams,
    init: Option<&Prior>,
    lens: Option<&SectionLens>,
) -> Result<Estimate, EstimateError> {
    check_pair(prev, curr)?;
    match lens {
        Some(l) => ecc_pinhole(&undistorted(prev, l)?, &undistorted(curr, l)?, p, init),
        None => ecc_pinhole(prev, curr, p, init),
    }
}

/// `img` (a section of `lens`) undistorted into the ideal section (bilinear).
fn undistorted(img: &GrayImage, lens: &SectionLens) -> Result<GrayImage, EstimateError> {
    let l = SectionLens {
        section_px: (img.width, img.height),
        ..*lens
    };
    let (mx, my) = l.ideal_maps();
    let (w, h) = (img.width as i32, img.height as i32);
    let mx = Mat::new_rows_cols_with_data(h, w, &mx)?;
    let my = Mat::new_rows_cols_with_data(h, w, &my)?;
    let mut out = Mat::default();
    opencv::imgproc::remap(
        &mat(img)?,
        &mut out,
        &mx,
        &my,
        opencv::imgproc::INTER_LINEAR,
        core::BORDER_REFLECT_101,
        core::Scalar::all(0.0),
    )?;
    GrayImage::from_raw(img.width, img.height, out.data_bytes()?.to_vec())
        .map_err(|e| EstimateError::BadFrame(e.to_string()))
}

/// ECC from `init` (or the identity) on two pinhole sections.
fn ecc_pinhole(
    prev: &GrayImage,
    curr: &GrayImage,
    p: &EccParams,
    init: Option<&Prior>,
) -> Result<Estimate, EstimateError> {
    let (m0, m1) = (mat(prev)?, mat(curr)?);
    for m in [&m0, &m1] {
        let (mut mean, mut std) = (Mat::default(), Mat::default());
        core::mean_std_dev(m, &mut mean, &mut std, &core::no_array())?;
        let std_gray = *std.at::<f64>(0)?;
        if std_gray < p.min_std_gray {
            return Err(EstimateError::Textureless { std_gray });
        }
    }
    let (w, h) = (prev.width, prev.height);
    let mut warp = Mat::eye(2, 3, core::CV_32F)?.to_mat()?;
    if let Some(e) = init.filter(|e| e.is_finite()) {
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
    video::find_transform_ecc(
        &m0,
        &m1,
        &mut warp,
        video::MOTION_AFFINE,
        crit,
        &core::no_array(),
        p.gauss_filter_px,
    )
    .map_err(|e| EstimateError::FitFailed(format!("ECC did not converge: {e}")))?;
    let (a, b) = affine_from_mat(&warp)?;
    Ok(Estimate {
        a,
        b_px: centre(a, b, w, h),
        quality: 0,
        features: w * h,
        tracked: 0,
        inliers: 0,
        residual_px: f64::INFINITY,
        corner_sigma_px: f64::INFINITY,
        reused_tracks: false,
    })
}

/// `e` with the verdict of the failure detector: its quality, or why it is refused.
fn verified(
    prev: &GrayImage,
    curr: &GrayImage,
    e: Estimate,
    check: &FeatureParams,
    lens: Option<&SectionLens>,
) -> Result<Estimate, EstimateError> {
    let (stats, agreement) = verify(prev, curr, &e, check, lens)?;
    let quality = (f64::from(judge(&stats, check)?) * agreement)
        .round()
        .max(1.0) as u8;
    Ok(Estimate {
        quality,
        tracked: stats.tracked,
        inliers: stats.inliers,
        residual_px: stats.residual_px,
        corner_sigma_px: stats.corner_sigma_px,
        ..e
    })
}

/// Dense ECC alignment from the identity (or the prior), checked by tracks.
#[derive(Debug, Clone, Default)]
pub struct Ecc {
    /// Parameters.
    pub params: EccParams,
    /// The check's parameters (corners, tracks, thresholds).
    pub check: FeatureParams,
    /// The camera's lens ([`AffineEstimator::set_lens`]).
    pub lens: Option<SectionLens>,
}

impl AffineEstimator for Ecc {
    fn name(&self) -> &'static str {
        "ecc"
    }

    fn parameters(&self) -> EstimatorParameters {
        EstimatorParameters {
            name: self.name(),
            features: self.check,
            redetect_below: None,
            ecc: Some(self.params),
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
        self.check.check()?;
        self.lens.as_ref().map_or(Ok(()), SectionLens::check)?;
        let e = ecc(prev, curr, &self.params, prior, self.lens.as_ref())?;
        verified(prev, curr, e, &self.check, self.lens.as_ref())
    }
}

/// Lucas-Kanade, then ECC from it; ECC's refinement is kept only when the tracks' check
/// passes it, LK's estimate otherwise.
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

    fn parameters(&self) -> EstimatorParameters {
        EstimatorParameters {
            ecc: Some(self.params),
            name: self.name(),
            ..self.lk.parameters()
        }
    }

    fn set_lens(&mut self, lens: Option<SectionLens>) {
        self.lk.set_lens(lens);
    }

    fn estimate_with(
        &mut self,
        prev: &GrayImage,
        curr: &GrayImage,
        prior: Option<&Prior>,
    ) -> Result<Estimate, EstimateError> {
        self.params.check()?;
        let first = self.lk.estimate_with(prev, curr, prior)?;
        let from = Prior {
            a: first.a,
            b_px: first.b_px,
        };
        // ECC may wander off a good start (large shifts, partial occlusion): its result must
        // pass the tracks' check.
        let lens = self.lk.lens;
        let refined = ecc(prev, curr, &self.params, Some(&from), lens.as_ref())
            .ok()
            .and_then(|e| verified(prev, curr, e, &self.lk.params, lens.as_ref()).ok());
        Ok(match refined {
            Some(e) => Estimate {
                features: first.features,
                ..e
            },
            None => first,
        })
    }
}

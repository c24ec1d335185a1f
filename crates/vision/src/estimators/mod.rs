//! The estimators. All work on two 8-bit sections of equal size, optionally from a [`Prior`]
//! (the motion the gyros predict: [`crate::prior`]).
//!
//! | name | method | fit |
//! |---|---|---|
//! | `harris-rigid` | the paper's OpenCV chain: Harris corners in both frames, ORB descriptors at them, cross-checked Hamming matching | `estimateAffinePartial2D` (4 dof, the successor of `estimateRigidTransform`), RANSAC |
//! | `lk` | gain and bias normalised frames ([`crate::photometric`]), Shi-Tomasi corners, pyramidal Lucas-Kanade forward and backward from the prior, forward-backward check; tracked again (above [`FeatureParams::rematch_gap_gray`], 2 gray levels by default) on `curr` carried onto `prev`'s gray levels when the view's content changed ([`crate::pair_gain`]) | `estimateAffine2D` (6 dof), RANSAC, Levenberg-Marquardt refinement |
//! | `ecc` | dense: `findTransformECC`, affine motion, from the prior or the identity | maximises the correlation over every pixel |
//! | `klt` | `lk` on a stream: the last pair's inliers are tracked on, corners detected only when fewer than 40 remain | as `lk` |
//! | `lk-ecc` | `lk`, then `ecc` started from it; ECC's result kept only if it passes the check, LK's otherwise | dense |
//!
//! ## The failure detector
//!
//! Every estimator first checks its parameters against their ranges ([`FeatureParams::check`],
//! [`EccParams::check`]: [`EstimateError::BadParameter`] names the one outside, before any OpenCV
//! call). Every estimate then passes the same tests before it is returned; the first that fails
//! is the error, with its numbers:
//!
//! | test | error |
//! |---|---|
//! | at least `min_inliers` corners (8) | [`EstimateError::TooFewFeatures`]: "only 3 corners found (8 needed): textureless, dark or saturated frame?" |
//! | at least 8 tracks survive the forward-backward check (`max_fb_error_px`, 0.3 px), or 8 matches (`harris-rigid`) | [`EstimateError::TracksLost`]: "12 of 60 tracks survived the forward-backward check" |
//! | at least 8 inliers, and at least `min_inlier_ratio` (0.5) of the tracks | [`EstimateError::TooFewInliers`] |
//! | the fit's rms residual on its inliers at most `max_residual_px` (0.5 px; 1 px for `harris-rigid`) | [`EstimateError::Rejected`] |
//! | the standard error it predicts at the section's corners at most `max_corner_sigma_px` (1/3 px; 0.4 px for `harris-rigid`) | [`EstimateError::Rejected`] |
//! | the section does not repeat itself within the motion's uncertainty: the estimate's distance from the prior plus 8 px with one, plus 50 px without ([`crate::repetition`]; every estimator [`EstimatorKind::build`] makes) | [`EstimateError::Rejected`]: "the ground repeats itself 22.6 px away (correlation 1.00), within the motion's uncertainty (the estimate's 5.0 px from the identity plus 50 px): it may be an alias of the motion" |
//!
//! `ecc` and `lk-ecc`'s refinement are judged on tracks of their own (the private module `verify`): corners of
//! `prev` tracked into `curr` from where the estimate puts them, forward and backward, and
//! counted as inliers within the RANSAC threshold of that place. ECC's correlation is not a
//! test: unrelated frames reach 0.5-0.8.
//!
//! The quality of an accepted estimate is `255 x inlier ratio x min(1, inliers / 50) x
//! (1 - corner sigma / max_corner_sigma)`, at least 1: the share of the tracks that share the
//! motion, their number, and the precision they predict where the estimate is least sure.
//! For `lk` and `klt` (and `lk-ecc`'s LK) the corner sigma in the quality is the worst of three
//! predictions: the fit's (each track's error round), the aperture-aware one (each track's
//! error shaped by its window's structure tensor: on streaks a track slides along them; the
//! private module `aperture`) and, when `A` moves the section's corners by more than 5 px, the
//! gap of a check that undoes the estimate and tracks again (module `deformation`). They lower
//! the quality only: the estimate and the refusals are the fit's. On a macro photo of streaks
//! they brought 10 % scales 1.05-1.28 px off from quality 74-94 to 11-37.

mod aperture;
mod deformation;
mod ecc;
mod fit;
mod harris_rigid;
mod pyr_lk;
pub mod ranges;
pub mod tuning;
mod unambiguous;
mod verify;

pub use ecc::{Ecc, EccParams, LkEcc};
pub use harris_rigid::HarrisRigid;
pub use pyr_lk::{PyrLk, KLT_REDETECT_BELOW};
pub use tuning::{Tuning, UnknownParameter};
pub use unambiguous::{Unambiguous, NO_PRIOR_UNCERTAINTY_PX, PRIOR_UNCERTAINTY_PX};

use crate::lens::SectionLens;
use crate::{AffineEstimator, EstimateError};
use fit::affine_from as affine_from_mat;
use serde::{Deserialize, Serialize};

pub use crate::prior::Prior;

use crate::mat;

/// An estimator's parameters, as the provenance of an output records them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EstimatorParameters {
    /// The estimator's name.
    pub name: &'static str,
    /// Its corners, tracks and failure detector (ECC's check).
    pub features: FeatureParams,
    /// `klt`: fewest kept tracks to reuse them ([`pyr_lk::KLT_REDETECT_BELOW`]).
    pub redetect_below: Option<u32>,
    /// ECC's alignment (`ecc`, `lk-ecc`).
    pub ecc: Option<ecc::EccParams>,
    /// The camera's lens, when the estimates are in its ideal pinhole ([`crate::lens`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lens: Option<SectionLens>,
}

/// Parameters of the feature-based estimators and of the failure detector, with documented
/// defaults; each estimate checks them against their ranges first ([`FeatureParams::check`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FeatureParams {
    /// Most corners kept. Default 60 (flow-bench: more buys no accuracy on 200 x 200).
    pub max_corners: i32,
    /// Corner quality relative to the best one (OpenCV's `qualityLevel`). Default 0.01.
    pub quality_level: f64,
    /// Smallest distance between corners, px. Default 10.
    pub min_distance_px: f64,
    /// Fewest corners, tracks and inliers for a valid fit. Default 8.
    pub min_inliers: u32,
    /// Fewest inliers as a share of the tracks: below, the tracks do not share one motion
    /// (unrelated frames, a large occlusion). Default 0.5.
    pub min_inlier_ratio: f64,
    /// Largest rms residual of the fit on its inliers, px: above, the fit is not the image's
    /// motion. Default 0.5 (LK tracks are good to a tenth of a pixel).
    pub max_residual_px: f64,
    /// Largest standard error the fit may predict at the section's corners, px: above, the
    /// inliers are too few, too loose or too bunched to place the whole section. Default 1/3
    /// (an error of 1 px at a corner is then a 3 sigma event). The quality falls to 0 here.
    pub max_corner_sigma_px: f64,
    /// RANSAC reprojection threshold, px. Default 1.0.
    pub ransac_threshold_px: f64,
    /// Lucas-Kanade window side, px. Default 9 (flow-bench: 11 costs 10 % more time and buys
    /// no accuracy on 200 x 200).
    pub lk_window_px: i32,
    /// Lucas-Kanade pyramid levels above the base. Default 4: with the 9 px window it tracks
    /// 50 px of motion a frame without a prior (the corruption suite's shifts; 3 levels lose
    /// some tracks from 40 px, 2 levels from 25 px).
    pub lk_levels: i32,
    /// The levels Lucas-Kanade searches when a [`Prior`] starts the tracks (the pyramid has
    /// [`FeatureParams::lk_levels`]): the search covers only the prior's error. Default 2
    /// (half the time of 4).
    pub lk_levels_with_prior: i32,
    /// Largest forward-backward error kept, px. Default 0.3.
    pub max_fb_error_px: f32,
    /// Lucas-Kanade iterations per level, at most. Default 10.
    pub lk_max_iterations: i32,
    /// Lucas-Kanade stops when its update is below this, px. Default 0.03 (flow-bench: 0.02
    /// costs 6 % more time and changes no figure of Table I in its third digit; the robust fit
    /// averages the tracks).
    pub lk_epsilon_px: f64,
    /// `lk`, `klt` and `lk-ecc`'s tracks: the gap between the gray levels the two frames'
    /// own normalisations give the ground both show, above which `curr` is carried onto
    /// `prev`'s gray levels and the tracks are tracked again, gray levels
    /// ([`crate::pair_gain`]: the view's content changed, and per-frame normalisation gives
    /// the same ground other gray levels, which biases Lucas-Kanade). Default 2: on the
    /// corruption suite's shifts of 30-40 px without it `klt`'s `b` std is 0.018-0.038 px over
    /// seven draws of pairs and ground, with it 0.013-0.017; on real photos moved 10-30 px it
    /// lowers that std up to fivefold (`docs/estimators-on-real-texture.md` in the
    /// repository). Infinity never tracks again (the
    /// estimates flights were flown with before it was the default); 0 tracks every pair twice.
    #[serde(skip_serializing_if = "is_never")]
    pub rematch_gap_gray: f64,
}

/// True for a threshold that is never crossed (an infinite one: left out of provenance, so
/// that a run that turns it off reads as runs did before the parameter).
fn is_never(v: &f64) -> bool {
    *v == f64::INFINITY
}

impl Default for FeatureParams {
    fn default() -> Self {
        Self {
            max_corners: 60,
            quality_level: 0.01,
            min_distance_px: 10.0,
            min_inliers: 8,
            min_inlier_ratio: 0.5,
            max_residual_px: 0.5,
            max_corner_sigma_px: 1.0 / 3.0,
            ransac_threshold_px: 1.0,
            lk_window_px: 9,
            lk_levels: 4,
            lk_levels_with_prior: 2,
            max_fb_error_px: 0.3,
            lk_max_iterations: 10,
            lk_epsilon_px: 0.03,
            rematch_gap_gray: 2.0,
        }
    }
}

/// The estimators, by name. The default, [`EstimatorKind::Klt`], was chosen by `flow-bench` on
/// `data/sequences` (all 87 pairs of the three sequences, three passes, one core;
/// `cargo flow-bench -- --repeat 3 data/sequences/*`, and with `--gyro-prior` for the last
/// column, the time with the prior vision in the loop gives it):
///
/// | estimator | std A_xx, A_yy | std b_x, b_y (px) | ms median / mean / p99 | ms median with the gyro prior |
/// |---|---|---|---|---|
/// | harris-rigid (the paper's) | 1.20e-3, 1.21e-3 | 0.101, 0.080 | 2.28 / 2.29 / 2.54 (3 refused) | 2.29 |
/// | lk | 1.16e-3, 1.16e-3 | 0.055, 0.056 | 1.71 / 1.73 / 2.09 | 0.96 |
/// | **klt** | 0.86e-3, 1.00e-3 | 0.042, 0.050 | 0.54 / 0.66 / 2.23 | 0.25 |
/// | ecc | 0.62e-3, 0.49e-3 | 0.009, 0.011 | 10.2 / 18.4 / 105 (3 refused) | 7.0 |
/// | lk-ecc | 0.71e-3, 0.64e-3 | 0.023, 0.028 | 9.4 / 12.7 / 42 | 7.2 |
///
/// (Measured before the repetition test, the failure detector's last, which adds about
/// 0.06 ms a pair with the gyro prior and 0.09 ms without: `cargo bench -p ofvision --bench
/// vision -- repetition`.) All beat Table I's EVA row (0.0022-0.0038 on A, 2-3 px on b) on exact truth. `klt` is as
/// accurate as `lk` and three to four times faster on a stream (it tracked the last pair's
/// inliers on 240 of the 261 pairs); the p99 is a pair that detects. The four pyramid levels
/// that give 50 px of motion cost about twice the time of two without a prior; with one, two
/// levels search. The sequences' rotation brings perspective an affine fit to corners does not
/// follow (their A and b errors are mostly that); `ecc`, dense, follows it and is five times
/// more accurate on b, far slower, with a long tail: the choice for offline work. The failure
/// detector refuses `ecc` where its tracks disagree with it (3 pairs) and `lk-ecc` then keeps
/// LK's estimate. On the corruption suite (`crates/vision/tests/corruption.rs`, and
/// `cargo run --release -p ofvision --example corruption` for the table) `lk` and `klt` track
/// 50 px a frame with the std of b under 0.02 px to 45 px, `ecc` about 30 px, `harris-rigid`
/// matches to 50 px at 0.1 px. On other grounds and draws (`corruption -- 16 SEED GROUND`) the
/// std of b holds under 0.02 px to 40 px only with [`FeatureParams::rematch_gap_gray`] (the
/// default since: 0.013-0.017 px over seven draws, 0.018-0.038 at 30-40 px without). The table
/// above was measured without it; with it `klt`'s Table I on the sequences is the same to the
/// third digit and a pair costs about 0.1 ms more.
///
/// Past the suite (`cargo run --release -p ofvision --example beyond_suite`: shifts to 150 px,
/// rotations to 180 deg, scales 0.6-1.5, exposure x0.4-2, blur to 6 px, noise to 60 gray levels,
/// 90 % occluded) every estimator refuses or flags what it gets wrong: of 336 pairs, no
/// estimate more than 1.4 px off is accepted, and none more than 1 px off above quality 10
/// (15 before the quality counted the aperture, below).
/// On repetitive ground (crop rows, tiled roofs, solar fields: a checkerboard of sines of
/// period 32 px in the example) a shift past half the period is measured as its alias nearest
/// the prior, which no fit of one pair can tell from the motion: before the repetition test
/// every tracker and the dense fit accepted such aliases (`lk` and `klt` up to quality 131 at
/// 50 px off, `ecc` and `lk-ecc` 148; `harris-rigid` refuses them, its matches are ambiguous).
/// With it, without a prior every such pair is refused ("the ground repeats itself 22.6 px
/// away"); from a prior 3 px off the motion `lk` and `klt` measure 261 of the 324 pairs at
/// period 32 px (283 at 24 px), none more than 1.8 px off (those over 1 px, blurred or turned
/// pairs of this smooth pattern, at quality 1 in the example's draws; 66 at most before the
/// quality counted the aperture).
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

    /// A new estimator of this kind with its default parameters, its estimates passing the
    /// repetition test ([`crate::repetition`]) last.
    pub fn build(&self) -> Result<Box<dyn AffineEstimator>, EstimateError> {
        self.build_tuned(&Tuning::new())
    }

    /// [`EstimatorKind::build`] with `tuning`'s assignments over its defaults (those that name
    /// its parameters; [`tuning`]), checked against their ranges.
    pub fn build_tuned(&self, tuning: &Tuning) -> Result<Box<dyn AffineEstimator>, EstimateError> {
        let features = |p: FeatureParams| tuning.features(p);
        let inner: Box<dyn AffineEstimator> = match self {
            Self::HarrisRigid => {
                let mut h = HarrisRigid::new()?;
                h.params = features(h.params)?;
                Box::new(h)
            }
            Self::Lk => Box::new(PyrLk::new(features(FeatureParams::default())?)),
            Self::Klt => {
                let mut k = PyrLk::klt(features(FeatureParams::default())?);
                k.redetect_below = tuning.redetect_below(k.redetect_below)?;
                Box::new(k)
            }
            Self::Ecc => {
                let e = Ecc::default();
                Box::new(Ecc {
                    params: tuning.ecc(e.params)?,
                    check: features(e.check)?,
                    lens: None,
                })
            }
            Self::LkEcc => {
                let d = LkEcc::default();
                Box::new(LkEcc {
                    lk: PyrLk::new(features(d.lk.params)?),
                    params: tuning.ecc(d.params)?,
                })
            }
        };
        Ok(Box::new(Unambiguous::new(inner)))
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

/// An estimate of `m` with nothing behind it (no counts, no residual): for the tests of the
/// quality's terms.
#[cfg(test)]
fn bare_estimate(m: &Prior) -> crate::Estimate {
    crate::Estimate {
        a: m.a,
        b_px: m.b_px,
        quality: 0,
        features: 0,
        tracked: 0,
        inliers: 0,
        residual_px: 0.0,
        corner_sigma_px: 0.0,
        reused_tracks: false,
    }
}

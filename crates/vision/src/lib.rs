//! # ofvision: affine flow from images
//!
//! The paper's Section V measures the affine displacement `A|b` of eq (24) between consecutive
//! frames on the central 200 x 200 section, and turns it into the translational flow `w*` with
//! eq (28) (ofcore's [`ofcore::affine_flow`]). This crate holds the image side:
//!
//! * [`AffineEstimator`]: two grayscale sections in, `A|b` (centred coordinates, image x along
//!   body x, image y along body y) with a quality 0-255 and the counts behind it out, or a
//!   clear [`EstimateError`]; implementations in [`estimators`] (OpenCV 4.6), their failure
//!   detector ending with [`repetition`] (ground that repeats itself within the motion's
//!   uncertainty), and [`corrupt`], the corruption suite that measures them; their
//!   parameters set by name ([`estimators::tuning`]) and checked against their ranges before
//!   OpenCV sees them ([`param_range`]);
//! * [`lens`]: estimates in a real camera (distortion undistorted at the tracks), and
//!   [`calibration`]: OpenCV's and ROS's calibration files;
//! * [`recorded`]: the recorded-frame format (`data/README.md`), reader and writer;
//! * [`pipeline`]: the estimator, the pad tracker and the obstacle detector as one vision
//!   layer over any frames' owner (the `offrame` contract): the simulator's renderer in the
//!   loop, a real camera in the flight runtime.
//!
//! It knows no simulator: the simulator's side of vision in the loop is the `ofloop` crate's.
//!
//! Coordinates: OpenCV's points have the pixel centre of column `c`, row `r` at `(c, r)`; a
//! section of side `S` is centred at `((S-1)/2, (S-1)/2)`, so `u = x - (S-1)/2`. With
//! `p' = A p + b` in OpenCV coordinates the centred displacement is `b_c = b + A c - c`.

pub mod calibration;
pub mod corrupt;
pub mod estimators;
pub mod lens;
mod lk;
pub mod noise_level;
pub mod obstacles;
pub mod outdoor;
pub mod pair_gain;
pub mod param_range;
pub mod photometric;
pub mod pipeline;
pub mod prior;
pub mod recorded;
pub mod repetition;
pub mod target;

pub use estimators::{EstimatorKind, EstimatorParameters};
pub use ofio::GrayImage;
pub use prior::Prior;
use std::fmt;

/// The result of one estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// `A` of eq (24), row-major: `[[A_xx, A_xy], [A_yx, A_yy]]`.
    pub a: [[f64; 2]; 2],
    /// `b`, px, in centred section coordinates.
    pub b_px: [f64; 2],
    /// Quality 0 (useless) to 255 (PX4's convention).
    pub quality: u8,
    /// Features the estimate started from: corners, the last pair's tracks (`klt`), or pixels
    /// (`ecc`).
    pub features: u32,
    /// Tracks that survived the forward-backward check (matches, for `harris-rigid`; the
    /// check's tracks, for `ecc`).
    pub tracked: u32,
    /// Inliers of the robust fit (tracks that agree with the estimate, for `ecc`).
    pub inliers: u32,
    /// Root mean square of the fit's residuals on its inliers, px.
    pub residual_px: f64,
    /// The standard error the fit predicts at the section's worst corner, px: its inliers'
    /// residuals and how well they span the section.
    pub corner_sigma_px: f64,
    /// The features were the last pair's inliers, tracked on (`klt`), not corners detected in
    /// `prev`. Always false for the other estimators.
    pub reused_tracks: bool,
}

impl Estimate {
    /// As ofcore's displacement.
    pub fn displacement(&self) -> ofcore::affine_flow::AffineDisplacement {
        ofcore::affine_flow::AffineDisplacement {
            a: ofcore::Mat2::new(
                self.a[0][0] as f32,
                self.a[0][1] as f32,
                self.a[1][0] as f32,
                self.a[1][1] as f32,
            ),
            b_px: ofcore::Vec2::new(self.b_px[0] as f32, self.b_px[1] as f32),
        }
    }
}

/// Why an estimate failed: what failed, with its numbers (the failure detector of
/// [`estimators`]).
#[derive(Debug, Clone, PartialEq)]
pub enum EstimateError {
    /// The two frames differ in size.
    SizeMismatch {
        /// Previous frame (width, height).
        prev: (u32, u32),
        /// Current frame (width, height).
        curr: (u32, u32),
    },
    /// A frame is smaller than [`MIN_FRAME_PX`] a side or its buffer does not match its size.
    BadFrame(String),
    /// Too few corners in `prev` (or in either frame, for `harris-rigid`).
    TooFewFeatures {
        /// Corners found.
        found: u32,
        /// Corners needed.
        needed: u32,
    },
    /// A frame without texture (dense methods).
    Textureless {
        /// Its standard deviation, gray levels.
        std_gray: f64,
    },
    /// Too few tracks survived the forward-backward check.
    TracksLost {
        /// Tracks that survived.
        survived: u32,
        /// Tracks started.
        of: u32,
    },
    /// Too few descriptor matches (`harris-rigid`).
    TooFewMatches {
        /// Cross-checked matches.
        matched: u32,
        /// Corners in the frame with fewer.
        of: u32,
    },
    /// Too few tracks fit one motion (too few inliers, or too small a share of the tracks).
    TooFewInliers {
        /// Inliers of the robust fit.
        inliers: u32,
        /// Tracks fitted.
        of: u32,
    },
    /// The failure detector refused the estimate (what failed, with its numbers).
    Rejected(String),
    /// The robust fit or the dense alignment did not converge.
    FitFailed(String),
    /// OpenCV reported an error.
    OpenCv(String),
    /// An estimator's parameter is outside its range ([`estimators::FeatureParams::check`],
    /// [`estimators::EccParams::check`]): refused before any OpenCV call.
    BadParameter(param_range::BadParameter),
}

impl fmt::Display for EstimateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::SizeMismatch { prev, curr } => {
                write!(f, "frames differ in size: {prev:?} then {curr:?}")
            }
            Self::BadFrame(s) => write!(f, "bad frame: {s}"),
            Self::TooFewFeatures { found, needed } => write!(
                f,
                "only {found} corners found ({needed} needed): textureless, dark or saturated frame?"
            ),
            Self::Textureless { std_gray } => write!(
                f,
                "the frame has no texture (standard deviation {std_gray:.1} gray levels)"
            ),
            Self::TracksLost { survived, of } => write!(
                f,
                "{survived} of {of} tracks survived the forward-backward check"
            ),
            Self::TooFewMatches { matched, of } => {
                write!(f, "{matched} of {of} corners matched both ways")
            }
            Self::TooFewInliers { inliers, of } => write!(
                f,
                "only {inliers} of {of} tracks fit one affine motion"
            ),
            Self::Rejected(s) => write!(f, "estimate refused: {s}"),
            Self::FitFailed(s) => write!(f, "fit failed: {s}"),
            Self::OpenCv(s) => write!(f, "OpenCV: {s}"),
            Self::BadParameter(p) => p.fmt(f),
        }
    }
}

impl std::error::Error for EstimateError {}

impl From<param_range::BadParameter> for EstimateError {
    fn from(e: param_range::BadParameter) -> Self {
        Self::BadParameter(e)
    }
}

impl From<opencv::Error> for EstimateError {
    fn from(e: opencv::Error) -> Self {
        Self::OpenCv(e.to_string())
    }
}

/// An estimator of `A|b` between two consecutive sections.
pub trait AffineEstimator: Send {
    /// Short name (`harris-rigid`, `lk`, `klt`, `ecc`, `lk-ecc`).
    fn name(&self) -> &'static str;
    /// Its parameters (for the provenance of what it measured).
    fn parameters(&self) -> estimators::EstimatorParameters;
    /// `A|b` from `prev` to `curr` (same size, at least [`MIN_FRAME_PX`] a side), starting from `prior` (the
    /// motion the gyros predict, [`prior`]) when given.
    fn estimate_with(
        &mut self,
        prev: &GrayImage,
        curr: &GrayImage,
        prior: Option<&Prior>,
    ) -> Result<Estimate, EstimateError>;
    /// Measure in a real camera: the sections are `lens`'s, and the estimates its ideal
    /// pinhole's ([`lens`]); `None` (the default) takes the sections as a pinhole's, centred on
    /// the optical axis.
    fn set_lens(&mut self, lens: Option<lens::SectionLens>);
    /// `A|b` from `prev` to `curr` without a prior.
    fn estimate(&mut self, prev: &GrayImage, curr: &GrayImage) -> Result<Estimate, EstimateError> {
        self.estimate_with(prev, curr, None)
    }
}

/// The number of threads OpenCV's own parallel loops use (`0`: all cores, OpenCV's default).
/// Benchmarks set 1 to measure one core.
pub fn set_opencv_threads(n: u32) -> Result<(), EstimateError> {
    let n = i32::try_from(n).map_err(|_| EstimateError::OpenCv(format!("{n} threads")))?;
    opencv::core::set_num_threads(if n == 0 { -1 } else { n })?;
    Ok(())
}

/// `img` as an OpenCV matrix borrowing its pixels.
pub(crate) fn mat(
    img: &GrayImage,
) -> Result<opencv::boxed_ref::BoxedRef<'_, opencv::core::Mat>, EstimateError> {
    Ok(opencv::core::Mat::new_rows_cols_with_data(
        img.height as i32,
        img.width as i32,
        &img.data,
    )?)
}

/// The smallest frame side every estimator measures, px: [`check_pair`] refuses a smaller one.
pub const MIN_FRAME_PX: u32 = 32;

/// Check a pair of frames before any OpenCV call.
pub fn check_pair(prev: &GrayImage, curr: &GrayImage) -> Result<(), EstimateError> {
    for img in [prev, curr] {
        if img.width < MIN_FRAME_PX || img.height < MIN_FRAME_PX {
            return Err(EstimateError::BadFrame(format!(
                "{}x{} is smaller than {MIN_FRAME_PX}x{MIN_FRAME_PX}",
                img.width, img.height
            )));
        }
        if img.data.len() != img.width as usize * img.height as usize {
            return Err(EstimateError::BadFrame(
                "buffer length does not match width x height".into(),
            ));
        }
    }
    if (prev.width, prev.height) != (curr.width, curr.height) {
        return Err(EstimateError::SizeMismatch {
            prev: (prev.width, prev.height),
            curr: (curr.width, curr.height),
        });
    }
    Ok(())
}

/// Convert `p' = A p + b` in OpenCV coordinates of an image `w x h` to centred coordinates.
pub fn centre(a: [[f64; 2]; 2], b: [f64; 2], w: u32, h: u32) -> [f64; 2] {
    let c = [(f64::from(w) - 1.0) / 2.0, (f64::from(h) - 1.0) / 2.0];
    [
        b[0] + a[0][0] * c[0] + a[0][1] * c[1] - c[0],
        b[1] + a[1][0] * c[0] + a[1][1] * c[1] - c[1],
    ]
}

//! The ranges of the estimators' parameters ([`crate::param_range`] says why they are
//! checked): every estimator checks its own on every call, before any OpenCV call.

use super::{EccParams, FeatureParams};
use crate::param_range::{positive_limit, require, tracker, within, BadParameter};
pub use crate::param_range::{MAX_DISTANCE_PX, MAX_LK_LEVELS, MAX_LK_WINDOW_PX};

/// The most corners, tracks or inliers asked for.
pub const MAX_FEATURES: u32 = 10_000;
/// The most iterations of Lucas-Kanade (per level) or ECC.
pub const MAX_ITERATIONS: i32 = 10_000;
/// The largest ECC pre-filter, px.
pub const MAX_GAUSS_FILTER_PX: i32 = 31;

impl FeatureParams {
    /// `Ok` when every field is in its range ([`crate::param_range`]); the first that is not,
    /// otherwise.
    pub fn check(&self) -> Result<(), BadParameter> {
        self.check_corners()?;
        self.check_fit()?;
        self.check_lk()
    }

    fn check_corners(&self) -> Result<(), BadParameter> {
        let (n, m) = (self.max_corners, self.min_inliers);
        require(
            (3..=MAX_FEATURES).contains(&m),
            "min_inliers",
            m,
            "3 (an affine's six unknowns need three tracks) to 10000",
        )?;
        require(
            i64::from(n) >= i64::from(m) && n <= MAX_FEATURES as i32,
            "max_corners",
            n,
            "at least min_inliers and at most 10000",
        )?;
        require(
            self.quality_level > 0.0 && self.quality_level < 1.0,
            "quality_level",
            self.quality_level,
            "between 0 and 1, both excluded (OpenCV's qualityLevel)",
        )
    }

    fn check_fit(&self) -> Result<(), BadParameter> {
        require(
            within(self.min_inlier_ratio, 0.0, 1.0),
            "min_inlier_ratio",
            self.min_inlier_ratio,
            "0 to 1",
        )?;
        require(
            positive_limit(self.max_residual_px),
            "max_residual_px",
            self.max_residual_px,
            "positive (inf: no limit)",
        )?;
        require(
            positive_limit(self.max_corner_sigma_px),
            "max_corner_sigma_px",
            self.max_corner_sigma_px,
            "positive (inf: no limit)",
        )?;
        require(
            self.ransac_threshold_px > 0.0 && self.ransac_threshold_px <= MAX_DISTANCE_PX,
            "ransac_threshold_px",
            self.ransac_threshold_px,
            "above 0 and at most 1024 px",
        )?;
        require(
            self.rematch_gap_gray >= 0.0,
            "rematch_gap_gray",
            self.rematch_gap_gray,
            "0 (every pair) or more gray levels (inf: never)",
        )
    }

    fn check_lk(&self) -> Result<(), BadParameter> {
        tracker(
            self.min_distance_px,
            self.lk_window_px,
            self.lk_levels,
            self.max_fb_error_px,
        )?;
        require(
            (0..=self.lk_levels).contains(&self.lk_levels_with_prior),
            "lk_levels_with_prior",
            self.lk_levels_with_prior,
            "0 to lk_levels",
        )?;
        require(
            (1..=MAX_ITERATIONS).contains(&self.lk_max_iterations),
            "lk_max_iterations",
            self.lk_max_iterations,
            "1 to 10000 (0 never moves a track)",
        )?;
        require(
            within(self.lk_epsilon_px, 0.0, MAX_DISTANCE_PX),
            "lk_epsilon_px",
            self.lk_epsilon_px,
            "0 to 1024 px",
        )
    }
}

impl EccParams {
    /// `Ok` when every field is in its range ([`crate::param_range`]); the first that is not,
    /// otherwise. Its names carry the prefix `ecc_`.
    pub fn check(&self) -> Result<(), BadParameter> {
        require(
            (1..=MAX_ITERATIONS).contains(&self.max_iterations),
            "ecc_max_iterations",
            self.max_iterations,
            "1 to 10000",
        )?;
        require(
            within(self.epsilon, 0.0, 1.0),
            "ecc_epsilon",
            self.epsilon,
            "0 to 1",
        )?;
        let g = self.gauss_filter_px;
        require(
            (1..=MAX_GAUSS_FILTER_PX).contains(&g) && g % 2 == 1,
            "ecc_gauss_filter_px",
            g,
            "odd, 1 to 31 px",
        )?;
        require(
            within(self.min_std_gray, 0.0, 255.0),
            "ecc_min_std_gray",
            self.min_std_gray,
            "0 to 255 gray levels",
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_are_in_range() {
        FeatureParams::default().check().unwrap();
        EccParams::default().check().unwrap();
    }

    #[test]
    fn a_value_out_of_range_is_named_with_its_range() {
        let p = FeatureParams {
            min_distance_px: f64::INFINITY,
            ..FeatureParams::default()
        };
        let e = p.check().unwrap_err();
        assert_eq!(
            crate::EstimateError::from(e).to_string(),
            "parameter `min_distance_px` = inf: must be 0 to 1024 px"
        );
        let p = FeatureParams {
            max_residual_px: f64::NAN,
            ..FeatureParams::default()
        };
        assert_eq!(p.check().unwrap_err().name, "max_residual_px");
        let e = EccParams {
            gauss_filter_px: 4,
            ..EccParams::default()
        };
        assert_eq!(e.check().unwrap_err().name, "ecc_gauss_filter_px");
    }

    #[test]
    fn no_limit_is_infinity_not_nan() {
        let p = FeatureParams {
            max_residual_px: f64::INFINITY,
            max_corner_sigma_px: f64::INFINITY,
            max_fb_error_px: f32::INFINITY,
            ..FeatureParams::default()
        };
        p.check().unwrap();
    }
}

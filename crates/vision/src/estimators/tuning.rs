//! Parameters set by name over an estimator's defaults, as a user types them on a command line
//! or in a configuration (`max_corners=120`, `lk_window_px=15`, `ecc_epsilon=1e-6`): for
//! tuning an estimator on one's own frames (`flow-bench --param`) without writing Rust.
//!
//! The names are [`FeatureParams`]' fields, [`EccParams`]' fields after `ecc_` (an underscore,
//! not a dot: plain keys in TOML and `--set`), and `redetect_below`
//! ([`super::PyrLk::redetect_below`], `klt`'s). Each estimator takes the
//! assignments that name one of its parameters and leaves the others (`ecc_epsilon` tunes `ecc`
//! and `lk-ecc`, not `lk`), over its own defaults (`harris-rigid`'s RANSAC threshold is 2 px,
//! the others' 1 px), in the order given; the result is checked against the ranges
//! ([`FeatureParams::check`]) before the estimator is built.

use super::{EccParams, FeatureParams};
use crate::param_range::{bad, require, BadParameter};
use std::fmt;

/// A name that is no estimator parameter.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnknownParameter(pub String);

impl fmt::Display for UnknownParameter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "unknown estimator parameter `{}` (known: {})",
            self.0,
            names().collect::<Vec<_>>().join(", ")
        )
    }
}

impl std::error::Error for UnknownParameter {}

/// [`FeatureParams`]' fields.
const FEATURES: [&str; 15] = [
    "max_corners",
    "quality_level",
    "min_distance_px",
    "min_inliers",
    "min_inlier_ratio",
    "max_residual_px",
    "max_corner_sigma_px",
    "ransac_threshold_px",
    "lk_window_px",
    "lk_levels",
    "lk_levels_with_prior",
    "max_fb_error_px",
    "lk_max_iterations",
    "lk_epsilon_px",
    "rematch_gap_gray",
];

/// [`EccParams`]' fields, prefixed.
const ECC: [&str; 4] = [
    "ecc_max_iterations",
    "ecc_epsilon",
    "ecc_gauss_filter_px",
    "ecc_min_std_gray",
];

/// `klt`'s track reuse.
const REDETECT_BELOW: &str = "redetect_below";

/// Every name: the features', ECC's, `redetect_below`.
fn names() -> impl Iterator<Item = &'static str> {
    FEATURES
        .iter()
        .chain(ECC.iter())
        .chain(std::iter::once(&REDETECT_BELOW))
        .copied()
}

/// Assignments of estimator parameters, in the order given.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Tuning(Vec<(&'static str, f64)>);

impl Tuning {
    /// No assignment: every estimator's defaults.
    pub fn new() -> Self {
        Self::default()
    }

    /// With `name = value` after the assignments so far.
    pub fn set(mut self, name: &str, value: f64) -> Result<Self, UnknownParameter> {
        let known = names()
            .find(|n| *n == name)
            .ok_or_else(|| UnknownParameter(name.to_owned()))?;
        self.0.push((known, value));
        Ok(self)
    }

    /// The assignments, in order.
    pub fn assignments(&self) -> &[(&'static str, f64)] {
        &self.0
    }

    /// True when nothing is assigned.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// `p` with the assignments that name its fields, checked.
    pub fn features(&self, mut p: FeatureParams) -> Result<FeatureParams, BadParameter> {
        for &(name, v) in self.0.iter().filter(|(n, _)| FEATURES.contains(n)) {
            set_feature(&mut p, name, v)?;
        }
        p.check()?;
        Ok(p)
    }

    /// `p` with the `ecc_` assignments, checked.
    pub fn ecc(&self, mut p: EccParams) -> Result<EccParams, BadParameter> {
        for &(name, v) in self.0.iter().filter(|(n, _)| ECC.contains(n)) {
            match name {
                "ecc_max_iterations" => p.max_iterations = whole(name, v)?,
                "ecc_epsilon" => p.epsilon = v,
                "ecc_gauss_filter_px" => p.gauss_filter_px = whole(name, v)?,
                _ => p.min_std_gray = v,
            }
        }
        p.check()?;
        Ok(p)
    }

    /// `redetect_below` as assigned last (`default` when not).
    pub fn redetect_below(&self, default: u32) -> Result<u32, BadParameter> {
        match self.0.iter().rev().find(|(n, _)| *n == REDETECT_BELOW) {
            None => Ok(default),
            Some(&(name, v)) => {
                let n: i32 = whole(name, v)?;
                require(n >= 0, name, v, "0 (detect on every pair) or more")?;
                Ok(n.unsigned_abs())
            }
        }
    }

    /// With the assignment `NAME=VALUE` (a number; `inf` for no limit) after the others.
    pub fn with(self, assignment: &str) -> Result<Self, String> {
        let (name, value) = assignment
            .split_once('=')
            .ok_or_else(|| format!("`{assignment}`: expected NAME=VALUE"))?;
        let v: f64 = value
            .trim()
            .parse()
            .map_err(|_| format!("`{assignment}`: `{}` is not a number", value.trim()))?;
        self.set(name.trim(), v).map_err(|e| e.to_string())
    }
}

/// `v` as a whole number of `T` (an integer field).
fn whole<T: TryFrom<i64>>(name: &'static str, v: f64) -> Result<T, BadParameter> {
    let as_int = (v.fract() == 0.0 && v.abs() <= 2e9).then_some(v as i64);
    as_int.and_then(|i| T::try_from(i).ok()).ok_or_else(|| {
        bad(
            name,
            v,
            "a whole number of at most 2e9 (not negative for a count)",
        )
    })
}

/// Field `name` of `p` to `v`.
fn set_feature(p: &mut FeatureParams, name: &'static str, v: f64) -> Result<(), BadParameter> {
    match name {
        "max_corners" => p.max_corners = whole(name, v)?,
        "quality_level" => p.quality_level = v,
        "min_distance_px" => p.min_distance_px = v,
        "min_inliers" => p.min_inliers = whole(name, v)?,
        "min_inlier_ratio" => p.min_inlier_ratio = v,
        "max_residual_px" => p.max_residual_px = v,
        "max_corner_sigma_px" => p.max_corner_sigma_px = v,
        "ransac_threshold_px" => p.ransac_threshold_px = v,
        "lk_window_px" => p.lk_window_px = whole(name, v)?,
        "lk_levels" => p.lk_levels = whole(name, v)?,
        "lk_levels_with_prior" => p.lk_levels_with_prior = whole(name, v)?,
        "max_fb_error_px" => p.max_fb_error_px = v as f32,
        "lk_max_iterations" => p.lk_max_iterations = whole(name, v)?,
        "lk_epsilon_px" => p.lk_epsilon_px = v,
        _ => p.rematch_gap_gray = v,
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assignments_apply_in_order_over_the_defaults() {
        let t = Tuning::new().with("max_corners=120").unwrap();
        let t = t.set("lk_window_px", 15.0).unwrap();
        let t = t.set("max_corners", 90.0).unwrap();
        let p = t.features(FeatureParams::default()).unwrap();
        assert_eq!((p.max_corners, p.lk_window_px), (90, 15));
        assert_eq!(p.quality_level, FeatureParams::default().quality_level);
        let e = t.ecc(EccParams::default()).unwrap();
        assert_eq!(e, EccParams::default());
        assert_eq!(t.redetect_below(40).unwrap(), 40);
    }

    #[test]
    fn unknown_names_bad_numbers_and_ranges_are_refused() {
        let e = Tuning::new().with("max_corner=5").unwrap_err();
        assert!(e.starts_with("unknown estimator parameter `max_corner` (known: max_corners,"));
        assert!(Tuning::new().with("max_corners").is_err());
        assert!(Tuning::new().with("max_corners=lots").is_err());
        let t = Tuning::new().set("max_corners", 12.5).unwrap();
        assert_eq!(
            t.features(FeatureParams::default()).unwrap_err().allowed,
            "a whole number of at most 2e9 (not negative for a count)"
        );
        let t = Tuning::new().set("lk_window_px", 1.0).unwrap();
        assert_eq!(
            t.features(FeatureParams::default()).unwrap_err().name,
            "lk_window_px"
        );
        let t = Tuning::new().with("ecc_gauss_filter_px=1e300").unwrap();
        assert_eq!(
            t.ecc(EccParams::default()).unwrap_err().name,
            "ecc_gauss_filter_px"
        );
        let t = Tuning::new().with("redetect_below=-3").unwrap();
        assert!(t.redetect_below(40).is_err());
        let t = Tuning::new().with("max_residual_px=inf").unwrap();
        assert!(t.features(FeatureParams::default()).is_ok());
    }
}

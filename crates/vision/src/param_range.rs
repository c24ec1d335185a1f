//! A parameter outside its range: the error every parameter check of the crate gives
//! (`FeatureParams::check` and `EccParams::check` of the estimators, `ObstacleParams::check`,
//! `PadSpec::check`). A leaf: the modules it serves import it.
//!
//! The parameter structs have public fields, so a caller can set anything, and outside their
//! ranges OpenCV crashes the process (a `min_distance_px` of infinity: a segmentation fault in
//! `goodFeaturesToTrack`), exhausts the memory (a Gaussian of `i32::MAX` px in ECC), or gives a
//! result that is silently wrong (`lk_max_iterations = 0`: Lucas-Kanade never moves its tracks,
//! and the identity came back at quality 255 from a 7 px shift); a NaN threshold disables its
//! test (every comparison with it is false). Each check runs before any OpenCV call.

use std::fmt;

/// A parameter outside its range.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BadParameter {
    /// The parameter's field name (with a prefix where fields of two structs meet, as
    /// `ecc_epsilon`).
    pub name: &'static str,
    /// Its value.
    pub value: String,
    /// Its range.
    pub allowed: &'static str,
}

impl fmt::Display for BadParameter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "parameter `{}` = {}: must be {}",
            self.name, self.value, self.allowed
        )
    }
}

impl std::error::Error for BadParameter {}

/// `Ok` when `ok`; the parameter `name` with `value` outside `allowed` otherwise.
pub(crate) fn require(
    ok: bool,
    name: &'static str,
    value: impl fmt::Display,
    allowed: &'static str,
) -> Result<(), BadParameter> {
    if ok {
        Ok(())
    } else {
        Err(bad(name, value, allowed))
    }
}

/// The parameter `name` with `value` outside `allowed`.
pub(crate) fn bad(
    name: &'static str,
    value: impl fmt::Display,
    allowed: &'static str,
) -> BadParameter {
    // A float's `Display` writes every digit: 1e300 as 301 of them.
    let value = value.to_string();
    let value = match value.parse::<f64>() {
        Ok(x) if x != 0.0 && x.is_finite() && !(1e-6..1e16).contains(&x.abs()) => format!("{x:e}"),
        _ => value,
    };
    BadParameter {
        name,
        value,
        allowed,
    }
}

/// The largest Lucas-Kanade window side, px.
pub const MAX_LK_WINDOW_PX: i32 = 255;
/// The most pyramid levels above the base (a 1024 px section halves to 1 px in 10).
pub const MAX_LK_LEVELS: i32 = 10;
/// The largest distance or threshold in pixels (the largest section's side).
pub const MAX_DISTANCE_PX: f64 = 1024.0;

/// The parameters every corner tracker of the crate shares (the feature estimators' and the
/// obstacle detector's: OpenCV's corners, then pyramidal Lucas-Kanade forward and backward),
/// under the same names and ranges.
pub(crate) fn tracker(
    min_distance_px: f64,
    lk_window_px: i32,
    lk_levels: i32,
    max_fb_error_px: f32,
) -> Result<(), BadParameter> {
    let d = min_distance_px;
    require(
        within(d, 0.0, MAX_DISTANCE_PX),
        "min_distance_px",
        d,
        "0 to 1024 px",
    )?;
    require(
        (3..=MAX_LK_WINDOW_PX).contains(&lk_window_px),
        "lk_window_px",
        lk_window_px,
        "3 to 255 px (OpenCV's Lucas-Kanade needs more than 2)",
    )?;
    require(
        (0..=MAX_LK_LEVELS).contains(&lk_levels),
        "lk_levels",
        lk_levels,
        "0 to 10",
    )?;
    let fb = f64::from(max_fb_error_px);
    require(
        positive_limit(fb),
        "max_fb_error_px",
        max_fb_error_px,
        "positive (inf: no limit)",
    )
}

/// Positive, or infinite (no limit), but not NaN.
pub(crate) fn positive_limit(x: f64) -> bool {
    x > 0.0
}

/// Finite and within `[lo, hi]`.
pub(crate) fn within(x: f64, lo: f64, hi: f64) -> bool {
    x.is_finite() && (lo..=hi).contains(&x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn huge_and_tiny_values_are_written_short() {
        let shown = |v: f64| require(false, "x", v, "").unwrap_err().value;
        assert_eq!(shown(1e300), "1e300");
        assert_eq!(shown(-2.5e-9), "-2.5e-9");
        assert_eq!(shown(9.5), "9.5");
        assert_eq!(shown(f64::INFINITY), "inf");
        assert_eq!(shown(f64::NAN), "NaN");
        assert_eq!(
            require(false, "n", 3_000_000_000u64, "").unwrap_err().value,
            "3000000000"
        );
    }
}

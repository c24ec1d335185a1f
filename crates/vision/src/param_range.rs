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

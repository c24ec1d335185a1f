//! Progress bars for long runs: the libraries call a callback after each run, the bar counts
//! them and shows the rate and the time left.

use indicatif::{ProgressBar, ProgressStyle};

/// A bar of `total` steps labelled `label`, or a hidden one when `shown` is false.
pub fn bar(total: u64, label: &str, shown: bool) -> ProgressBar {
    if !shown {
        return ProgressBar::hidden();
    }
    let b = ProgressBar::new(total);
    let template = format!("{label:>18} {{bar:40}} {{pos}}/{{len}}, {{per_sec}}, eta {{eta}}");
    if let Ok(style) = ProgressStyle::with_template(&template) {
        b.set_style(style);
    }
    b
}

/// `flight_s` of flight flown in `wall_s` as a real-time factor with two significant digits
/// ("33x", "6.1x", "0.32x"; a rounded "0x" said nothing of a flight slower than real time),
/// "n/a" when either is not a positive finite number.
pub fn real_time(flight_s: f64, wall_s: f64) -> String {
    let x = flight_s / wall_s;
    if !(flight_s > 0.0 && wall_s > 0.0 && x.is_finite()) {
        return "n/a".into();
    }
    let decimals = if x >= 10.0 {
        0
    } else {
        (1.0 - x.log10().floor()).clamp(1.0, 6.0) as usize
    };
    format!("{x:.decimals$}x")
}

#[cfg(test)]
mod tests {
    use super::real_time;

    #[test]
    fn real_time_factors_keep_two_significant_digits() {
        assert_eq!(real_time(18.6, 0.56), "33x");
        assert_eq!(real_time(17.7, 2.9), "6.1x");
        assert_eq!(real_time(120.0, 372.1), "0.32x");
        assert_eq!(real_time(120.0, 1e5), "0.0012x");
        assert_eq!(real_time(1.0, 0.0), "n/a");
        assert_eq!(real_time(0.0, 1.0), "n/a");
        assert_eq!(real_time(f64::NAN, 1.0), "n/a");
    }
}

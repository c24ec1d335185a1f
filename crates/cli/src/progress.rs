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

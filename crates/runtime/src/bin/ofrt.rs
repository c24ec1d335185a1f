//! `ofrt CONFIG`: run the companion-computer runtime (the `ofrt` crate's doc); `--out` writes
//! its log folder (steps.csv, frames.csv) when it ends.

use clap::Parser;
use ofrt::log::Log;
use ofrt::{Runtime, RuntimeConfig};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Parser)]
#[command(about = "Fly ofcore on a vehicle: camera frames and MAVLink in, SET_ATTITUDE_TARGET out")]
struct Args {
    /// The configuration (TOML).
    config: PathBuf,
    /// The log folder, written whole when the runtime ends.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Stop after this many seconds, at most 1e7 (default: run until killed).
    #[arg(long, value_parser = duration_s, allow_negative_numbers = true)]
    duration: Option<f64>,
}

/// The longest `--duration`, s (116 days).
const MAX_DURATION_S: f64 = 1e7;

/// A `--duration`: a positive number of seconds up to [`MAX_DURATION_S`] (NaN, 0 and negative
/// values ran until killed; 1e300 panicked).
fn duration_s(text: &str) -> Result<f64, String> {
    let d: f64 = text.parse().map_err(|e| format!("{e}"))?;
    if d > 0.0 && d <= MAX_DURATION_S {
        Ok(d)
    } else {
        Err(format!(
            "must be more than 0 and at most {MAX_DURATION_S:e} s"
        ))
    }
}

fn main() -> ExitCode {
    let a = Args::parse();
    let cfg = match RuntimeConfig::load(&a.config) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("ofrt: {e}");
            return ExitCode::from(2);
        }
    };
    let log = match &a.out {
        Some(dir) => match Log::create(dir) {
            Ok(l) => l,
            Err(e) => {
                eprintln!("ofrt: {}: {e}", dir.display());
                return ExitCode::from(2);
            }
        },
        None => Log::none(),
    };
    let until = a.duration.map(Duration::from_secs_f64);
    match Runtime::start(cfg, log) {
        Ok(rt) => {
            let report = rt.run(until);
            println!("{}", report.summary());
            // A run whose frames never came flew nothing it was asked to.
            if report.frames == 0 && !report.frame_source_errors.is_empty() {
                ExitCode::from(1)
            } else {
                ExitCode::SUCCESS
            }
        }
        Err(e) => {
            eprintln!("ofrt: {e}");
            ExitCode::from(2)
        }
    }
}

//! `ofvision import-ulog` and `ofvision replay-ulog`: a PX4 flight log as the recorded-frame
//! CSV, or rendered along into a recorded-frame folder ([`ofloop::ulog`]).

use crate::exit::CliError;
use ofio::output::{write_atomic, StagedDir};
use ofloop::ulog::{self, FrameTimes, Imported, Replay};
use ofsim::scenario::Scenario;
use std::path::Path;

/// The largest frame-times file read, bytes.
pub const MAX_TIMES_BYTES: u64 = 64 << 20;

/// Frame timestamps, one per line (us in the log's clock; `#` starts a comment), for example a
/// video's presentation times mapped to the autopilot's clock.
pub fn read_frame_times(path: &Path) -> Result<Vec<u64>, CliError> {
    let text = ofio::input::read_text(path, MAX_TIMES_BYTES).map_err(CliError::refused)?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let l = line.split('#').next().unwrap_or("").trim();
        if l.is_empty() {
            continue;
        }
        let t = l.parse::<u64>().map_err(|e| {
            CliError::refused(format!(
                "{}: line {}: `{l}` is not a timestamp in microseconds ({e})",
                path.display(),
                i + 1
            ))
        })?;
        out.push(t);
    }
    Ok(out)
}

fn read_log(log: &Path) -> Result<Imported, CliError> {
    ulog::read(log).map_err(|e| CliError::refused(format!("{}: {e}", log.display())))
}

fn note_skipped(log: &Imported) {
    if let Some(t) = log.truncated_at_us {
        eprintln!(
            "ofvision: the log ends inside a message (cut short?): read up to its last whole \
             message, at {:.3} s",
            t as f64 * 1e-6
        );
    }
    if log.skipped > 0 {
        eprintln!(
            "ofvision: {} samples left out (a non-finite value, a rate beyond 1e3 rad/s or a \
             position beyond 1e7 m, or a timestamp that goes back)",
            log.skipped
        );
    }
}

/// Write `frames.csv` for the frame times `times` of the log `log` into `out`, and the samples
/// it used into the folder `samples` when given (replaced whole).
pub fn import(
    log: &Path,
    times: &FrameTimes,
    out: &Path,
    samples: Option<&Path>,
) -> Result<usize, CliError> {
    ofio::output::check_file_target(out)?;
    let imported = read_log(log)?;
    if let Some(dir) = samples {
        let stage = StagedDir::create(dir)?;
        for (name, text) in ulog::samples_csv(&imported) {
            write_atomic(&stage.path().join(name), text.as_bytes())?;
        }
        stage.commit()?;
    }
    note_skipped(&imported);
    let at = ulog::frame_times(&imported, times).map_err(CliError::refused)?;
    let rows = ulog::frame_rows(&imported, &at);
    ulog::check_rows(&rows).map_err(CliError::refused)?;
    let csv = ulog::to_csv(&rows).map_err(CliError::output)?;
    write_atomic(out, &csv)?;
    let no_rates = rows.iter().filter(|r| r.rates().is_none()).count();
    eprintln!(
        "ofvision: {} frames from {} ({} gyro, {} attitude, {} position samples; {no_rates} frames without a gyro sample) -> {}",
        rows.len(),
        log.display(),
        imported.gyro.len(),
        imported.attitude.len(),
        imported.position.len(),
        out.display()
    );
    Ok(rows.len())
}

/// Render `rep` of the log `log` with `sc`'s camera and ground into the folder `out`, replaced
/// whole (with `recording.mcap` when `mcap`).
pub fn replay(
    sc: &Scenario,
    log: &Path,
    rep: &Replay,
    out: &Path,
    mcap: bool,
) -> Result<usize, CliError> {
    let stage = StagedDir::create(out)?;
    let imported = read_log(log)?;
    note_skipped(&imported);
    let n = ulog::replay(sc, &imported, rep, stage.path()).map_err(|e| match e {
        ulog::UlogError::Write(w) => CliError::output(w),
        other => CliError::refused(other),
    })?;
    if mcap {
        crate::mcap_out::write_recording_mcap(stage.path())?;
    }
    stage.commit()?;
    eprintln!(
        "ofvision: rendered {n} frames of {} into {}",
        log.display(),
        out.display()
    );
    Ok(n)
}

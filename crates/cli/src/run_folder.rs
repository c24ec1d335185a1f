//! A run's folder: `log.csv`, `summary.json` and its figure, written whole (staged beside the
//! target and moved into place), or not at all.

use crate::exit::CliError;
use crate::plot::{self, Panel};
use ofio::output::StagedDir;
use ofsim::frames::VisionRow;
use ofsim::log::{write_run, write_vision_log, LogRow};
use ofsim::metrics::Summary;
use ofsim::provenance::Provenance;
use std::path::Path;

/// A flown run: what its folder holds.
pub struct Flown {
    /// The summary.
    pub summary: Summary,
    /// The log's rows.
    pub rows: Vec<LogRow>,
    /// One row per frame measured (empty without vision).
    pub vision: Vec<VisionRow>,
    /// What made it.
    pub provenance: Provenance,
    /// The flight as MCAP ([`crate::mcap_out`]), written as `flight.mcap` when present.
    pub mcap: Option<Vec<u8>>,
}

/// The figure of a run: its file stem in the folder, its title, its panels.
pub struct Figure {
    /// File stem (`position_velocity` gives `.png` and `.svg`).
    pub stem: &'static str,
    /// Title.
    pub title: String,
    /// Panels.
    pub panels: Vec<Panel>,
}

/// Write a run's files into `dir` (a folder being built).
pub fn write_into(dir: &Path, run: &Flown, figure: Option<&Figure>) -> Result<(), CliError> {
    write_run(dir, &run.rows, &run.summary, &run.provenance)?;
    if !run.vision.is_empty() {
        write_vision_log(dir, &run.vision)?;
    }
    if let Some(bytes) = &run.mcap {
        ofio::output::write_atomic(&dir.join("flight.mcap"), bytes)?;
    }
    if let Some(f) = figure {
        plot::panels(&dir.join(f.stem), &f.title, &f.panels).map_err(CliError::output)?;
    }
    Ok(())
}

/// Fly into the run folder `out`, written whole: staged (and locked) before `fly` runs, so that
/// a second writer is refused at once and a folder that is not replaceable (a file, a link, a
/// device) is refused before any work; moved into place when its files are written.
pub fn fly_into<T>(
    out: &Path,
    fly: impl FnOnce() -> Result<(Flown, T), CliError>,
    figure: impl FnOnce(&[LogRow], &T) -> Option<Figure>,
) -> Result<(Summary, T), CliError> {
    let stage = StagedDir::create(out)?;
    let (run, extra) = fly()?;
    write_into(stage.path(), &run, figure(&run.rows, &extra).as_ref())?;
    stage.commit()?;
    Ok((run.summary, extra))
}

/// The summary as pretty JSON on stdout.
pub fn print_summary(s: &Summary) -> Result<(), CliError> {
    let text = serde_json::to_string_pretty(s).map_err(CliError::output)?;
    println!("{text}");
    Ok(())
}

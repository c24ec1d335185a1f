//! A run's folder: `log.csv`, `summary.json` and its figure, written whole (staged beside the
//! target and moved into place), or not at all.

use crate::exit::CliError;
use crate::plot::{self, Panel};
use ofio::output::StagedDir;
use ofsim::log::{write_run, LogRow};
use ofsim::metrics::Summary;
use std::path::Path;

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
pub fn write_into(
    dir: &Path,
    rows: &[LogRow],
    summary: &Summary,
    figure: Option<&Figure>,
) -> Result<(), CliError> {
    write_run(dir, rows, summary)?;
    if let Some(f) = figure {
        plot::panels(&dir.join(f.stem), &f.title, &f.panels).map_err(CliError::output)?;
    }
    Ok(())
}

/// Write a run's folder `out` whole: staged, then moved into place (an old folder there is
/// replaced; a file, a link or a device is refused; a second writer is refused).
pub fn write(
    out: &Path,
    rows: &[LogRow],
    summary: &Summary,
    figure: Option<&Figure>,
) -> Result<(), CliError> {
    let stage = StagedDir::create(out)?;
    write_into(stage.path(), rows, summary, figure)?;
    stage.commit()?;
    Ok(())
}

/// The summary as pretty JSON on stdout.
pub fn print_summary(s: &Summary) -> Result<(), CliError> {
    let text = serde_json::to_string_pretty(s).map_err(CliError::output)?;
    println!("{text}");
    Ok(())
}

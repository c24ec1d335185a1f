//! # ofcli: ofuav's command lines
//!
//! The top layer: the `ofsim` and `ofvision` binaries, with what a command line needs and a
//! library should not have: argument parsing (clap), progress bars (indicatif), figures
//! (plotters), the paper's report, and the layout of output folders, each written whole
//! (ofio's `StagedDir`).
//!
//! Exit codes (every command of both binaries, [`exit`]): 0 success; 1 the run or campaign
//! finished but failed (no safe landing, a check of the report disagrees); 2 refused input (a
//! flag, a scenario, a file); 3 an output could not be written.

pub mod args;
pub mod calibration;
pub mod campaigns;
pub mod exit;
pub mod layout;
pub mod mcap_out;
pub mod plot;
pub mod progress;
pub mod report;
pub mod run_folder;
pub mod ulog;
pub use calibration::calibration_toml;

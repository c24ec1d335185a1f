//! Exit codes and the `main` both binaries share.

use std::fmt;
use std::process::ExitCode;

/// The run or campaign finished but failed (no safe landing, a check disagrees).
pub const FAILED: u8 = 1;
/// Refused input: a flag, a scenario, a recorded folder, a sweep part.
pub const REFUSED: u8 = 2;
/// An output could not be written.
pub const OUTPUT: u8 = 3;

/// An error of a command: its exit code and what to tell the user.
#[derive(Debug)]
pub struct CliError {
    /// [`REFUSED`] or [`OUTPUT`].
    pub code: u8,
    /// The message.
    pub message: String,
}

impl CliError {
    /// Refused input.
    pub fn refused(e: impl fmt::Display) -> Self {
        Self {
            code: REFUSED,
            message: e.to_string(),
        }
    }

    /// An output that could not be written.
    pub fn output(e: impl fmt::Display) -> Self {
        Self {
            code: OUTPUT,
            message: e.to_string(),
        }
    }
}

impl From<ofsim::scenario::ScenarioError> for CliError {
    fn from(e: ofsim::scenario::ScenarioError) -> Self {
        Self::refused(e)
    }
}

impl From<ofio::output::OutputError> for CliError {
    fn from(e: ofio::output::OutputError) -> Self {
        Self::output(e)
    }
}

impl From<ofsim::log::WriteError> for CliError {
    fn from(e: ofsim::log::WriteError) -> Self {
        Self::output(e)
    }
}

/// Whether a command's run succeeded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Exit 0.
    Success,
    /// Exit [`FAILED`].
    Failed,
}

impl Outcome {
    /// Success when `ok`.
    pub fn from_ok(ok: bool) -> Self {
        if ok {
            Self::Success
        } else {
            Self::Failed
        }
    }
}

/// Run a command and turn its result into the exit code, printing an error after `tool: `.
pub fn main_with(tool: &str, command: impl FnOnce() -> Result<Outcome, CliError>) -> ExitCode {
    match command() {
        Ok(Outcome::Success) => ExitCode::SUCCESS,
        Ok(Outcome::Failed) => ExitCode::from(FAILED),
        Err(e) => {
            eprintln!("{tool}: {}", e.message);
            ExitCode::from(e.code)
        }
    }
}

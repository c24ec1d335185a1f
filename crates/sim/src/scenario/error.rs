//! [`ScenarioError`]: where a scenario is wrong (the file or the `--set` override, the key,
//! the line) and what is wrong ([`ScenarioErrorKind`]).

use crate::camera::CameraError;
use crate::vehicle::VehicleError;
use ofcore::controller::ParamError;
use ofcore::obstacle_avoidance::AssumptionError;
use std::fmt;

/// Where the wrong value came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Origin {
    /// A scenario file (its path as given) or an in-memory text (a name for it).
    File(String),
    /// A command-line override `KEY=VALUE` (`--set`).
    Override(String),
    /// Other command-line flags that set the scenario (a campaign's `--profiles P --level L`).
    Flags(String),
}

/// What is wrong.
#[derive(Debug, Clone, PartialEq)]
pub enum ScenarioErrorKind {
    /// The file could not be read (missing, not a regular file, too large, not UTF-8).
    Read(String),
    /// Not valid TOML.
    Syntax(String),
    /// A key the scenario format does not have.
    UnknownKey,
    /// A required key is missing.
    MissingKey,
    /// A value of the wrong type, or a name that is not one of the choices.
    WrongType(String),
    /// A value out of its range, or inconsistent with another.
    Invalid(&'static str),
    /// A value out of its range as a layer above the simulator checks it (an estimator's
    /// parameter, `flow.estimator_params`), with its value and range.
    OutOfRange(String),
    /// A count above what is allowed.
    TooMany {
        /// The largest allowed.
        limit: usize,
    },
    /// A controller value that the scenario sets from elsewhere (`set_by`).
    Derived {
        /// The key that sets it.
        set_by: &'static str,
    },
    /// An override that is not `KEY=VALUE`, or whose key does not lead to a table.
    BadOverride(&'static str),
    /// Assumption 2 or 4 of the obstacle laws.
    Assumption(AssumptionError),
    /// ofcore refuses the controller parameters.
    Controller(ParamError),
    /// The vehicle parameters.
    Vehicle(VehicleError),
    /// The camera.
    Camera(CameraError),
}

impl fmt::Display for ScenarioErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Read(e) => f.write_str(e),
            Self::Syntax(e) => write!(f, "not valid TOML: {e}"),
            Self::UnknownKey => {
                f.write_str("unknown key (see `cargo doc -p ofsim`, module scenario)")
            }
            Self::MissingKey => f.write_str("missing: the scenario must set it"),
            Self::WrongType(e) => f.write_str(e),
            Self::Invalid(reason) => f.write_str(reason),
            Self::OutOfRange(e) => f.write_str(e),
            Self::TooMany { limit } => write!(f, "at most {limit}"),
            Self::Derived { set_by } => {
                write!(f, "set from `{set_by}`, not in [controller]")
            }
            Self::BadOverride(reason) => f.write_str(reason),
            Self::Assumption(e) => e.fmt(f),
            Self::Controller(e) => e.fmt(f),
            Self::Vehicle(e) => e.fmt(f),
            Self::Camera(e) => e.fmt(f),
        }
    }
}

/// A scenario error: where and why.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// The file or the override.
    pub origin: Origin,
    /// The key, dotted (`controller.k_p_m_s`, `obstacles[2]`), when known.
    pub key: Option<String>,
    /// The line in the file, from 1, when known.
    pub line: Option<usize>,
    /// What is wrong.
    pub kind: ScenarioErrorKind,
}

impl ScenarioError {
    /// An error of `kind` at `key` of the file `file`.
    pub fn at(file: &str, key: Option<&str>, kind: ScenarioErrorKind) -> Self {
        Self {
            origin: Origin::File(file.to_owned()),
            key: key.map(str::to_owned),
            line: None,
            kind,
        }
    }

    /// The file (or the override) it names.
    pub fn file(&self) -> &str {
        match &self.origin {
            Origin::File(f) | Origin::Override(f) | Origin::Flags(f) => f,
        }
    }
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.origin {
            Origin::File(file) => f.write_str(file)?,
            Origin::Override(o) => write!(f, "--set `{o}`")?,
            Origin::Flags(o) => write!(f, "`{o}`")?,
        }
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if let Some(k) = &self.key {
            write!(f, ": `{k}`")?;
        }
        write!(f, ": {}", self.kind)
    }
}

impl std::error::Error for ScenarioError {}

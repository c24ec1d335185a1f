//! The exceptions: each a `ValueError` (bad input) carrying the Rust error's message, word for
//! word, so that a Python user reads what a CLI user reads.

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

create_exception!(
    _ofuav,
    ScenarioError,
    PyValueError,
    "A scenario refused: its file (or override), key, line and reason."
);
create_exception!(
    _ofuav,
    ParamError,
    PyValueError,
    "Controller parameters refused by ofcore's validation."
);
create_exception!(
    _ofuav,
    EstimateError,
    PyValueError,
    "An estimate that failed: what failed, with its numbers."
);
create_exception!(
    _ofuav,
    RecordedError,
    PyValueError,
    "A recorded-frame folder that cannot be read: the file, the row and why."
);
create_exception!(
    _ofuav,
    CampaignError,
    PyValueError,
    "A campaign refused before it flies (its runs, a profile level)."
);

/// Register the exceptions in `m`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("ParamError", py.get_type::<ParamError>())?;
    m.add("EstimateError", py.get_type::<EstimateError>())?;
    m.add("RecordedError", py.get_type::<RecordedError>())?;
    m.add("CampaignError", py.get_type::<CampaignError>())?;
    Ok(())
}

/// `e` as a [`ScenarioError`].
pub fn scenario(e: impl std::fmt::Display) -> PyErr {
    ScenarioError::new_err(e.to_string())
}

/// `e` as a [`ParamError`].
pub fn param(e: impl std::fmt::Display) -> PyErr {
    ParamError::new_err(e.to_string())
}

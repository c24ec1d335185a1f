//! # ofpy: ofuav from Python
//!
//! The native module `ofuav._ofuav` of the `ofuav` Python package (`crates/py/python/ofuav`):
//!
//! * `controller`: ofcore's `Controller`, its parameters as a dict with ofcore's names and
//!   units, validated by ofcore;
//! * `flight`: scenarios (a file, TOML text or a dict, with `--set` overrides), a flight's
//!   summary and log as numpy columns, campaigns; the GIL released while they fly;
//! * `vision`: ofvision's estimators on uint8 numpy images, recorded-frame folders;
//! * `stepper`: a flight stepped from Python one controller step at a time (the
//!   Gymnasium environment `ofuav.gym` is built on it).
//!
//! Errors are Python exceptions carrying the Rust message (`errors`). The bindings add no
//! law of their own: every number is computed by the crates a Rust user calls.

mod controller;
mod errors;
mod flight;
mod stepper;
mod vision;

use pyo3::prelude::*;

/// The native module.
#[pymodule]
fn _ofuav(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    controller::register(m)?;
    flight::register(m)?;
    vision::register(m)?;
    stepper::register(m)?;
    m.add("__version__", ofio::version::PACKAGE)?;
    m.add("__build__", ofio::version::version())?;
    Ok(())
}

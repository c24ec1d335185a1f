//! What made a run's outputs: the version and commit ([`ofio::version`]), the scenario as flown
//! (every override applied, the seed included) and, with vision in the loop, the estimator and
//! its parameters. Every `summary.json` and campaign JSON carries it as `provenance`, so that a
//! result can be flown again from its own file.

use crate::scenario::Scenario;
use serde::{Deserialize, Serialize};

/// The `provenance` block of an output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// `0.1.0 (git a95c118)`: the package version and the commit built.
    pub version: String,
    /// The scenario as flown: the file with every `--set` applied (its `seed` is the run's).
    pub scenario: Scenario,
    /// The estimator and its parameters, when frames were measured (set by the vision layer).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimator: Option<serde_json::Value>,
}

impl Provenance {
    /// Of a run of `scenario`, without vision.
    pub fn of(scenario: &Scenario) -> Self {
        Self {
            version: ofio::version::version(),
            scenario: scenario.clone(),
            estimator: None,
        }
    }

    /// The same with the estimator that measured the frames.
    pub fn with_estimator(self, estimator: serde_json::Value) -> Self {
        Self {
            estimator: Some(estimator),
            ..self
        }
    }
}

/// `value` (serialised as a JSON object: a struct) followed by `"provenance": provenance`,
/// its own fields in their order.
#[derive(Debug, Serialize)]
pub struct Stamped<'a, T: Serialize> {
    /// The output.
    #[serde(flatten)]
    pub value: &'a T,
    /// What made it.
    pub provenance: &'a Provenance,
}

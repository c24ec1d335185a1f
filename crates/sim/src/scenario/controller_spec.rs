//! A scenario's `[controller]`: the mode and rate, the attitude response the gains of eq (23)
//! are designed from, and ofcore's own [`ControllerParams`] for the rest: every field by its
//! ofcore name (`k_p_m_s`, `[controller.validity]`, `[controller.flow_bias]`, ...), each
//! optional, defaults from [`ControllerParams::paper`]. One definition of every parameter:
//! ofcore's.
//!
//! Six of ofcore's fields are the vehicle's, not the controller's, and are set from the rest
//! of the scenario ([`DERIVED`]); the `[controller]` table refuses them.

use super::CAPACITY;
use ofcore::attitude_loop::{RMAX_MAX_ANGLE_ERROR_RAD, RMAX_OMEGA_N_RAD_S, RMAX_ZETA};
use ofcore::controller::{ControllerParams, Mode};
use serde::de::Error as _;
use serde::ser::Error as _;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// ofcore's fields that the scenario sets from elsewhere: `(key in [controller], set by)`.
pub const DERIVED: &[(&str, &str)] = &[
    ("mass_kg", "vehicle.mass_kg"),
    ("gravity_m_s2", "sim.gravity_m_s2"),
    ("obstacles", "[[obstacles]]"),
    (
        "attitude_gains",
        "controller.attitude_response and vehicle.inertia_kg_m2",
    ),
    ("affine.f_px", "camera.f_px"),
    ("command.max_thrust_n", "vehicle.max_thrust_n"),
];

/// The response the attitude gains of eq (23) are designed for, on the vehicle's inertia
/// (ofcore's `AttitudeGains::from_response`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AttitudeResponse {
    /// Natural frequency, rad/s. Ours: 12 (ofcore's `RMAX_OMEGA_N_RAD_S`).
    pub omega_n_rad_s: f64,
    /// Damping. Ours: 0.8.
    pub zeta: f64,
    /// Angle-error clip, rad. Ours: 0.1 (ofcore's `RMAX_MAX_ANGLE_ERROR_RAD`).
    pub max_angle_error_rad: f64,
}

impl Default for AttitudeResponse {
    fn default() -> Self {
        Self {
            omega_n_rad_s: f64::from(RMAX_OMEGA_N_RAD_S),
            zeta: f64::from(RMAX_ZETA),
            max_angle_error_rad: f64::from(RMAX_MAX_ANGLE_ERROR_RAD),
        }
    }
}

/// The controller settings of a scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerSpec {
    /// Mode.
    pub mode: Mode,
    /// Controller rate, Hz. Ours: 100.
    pub rate_hz: f64,
    /// The attitude loop's response.
    pub attitude_response: AttitudeResponse,
    /// ofcore's parameters (the [`DERIVED`] fields are placeholders here; the scenario's
    /// `controller_params` sets them).
    pub params: ControllerParams<CAPACITY>,
}

impl Default for ControllerSpec {
    fn default() -> Self {
        Self {
            mode: Mode::Tracking,
            rate_hz: 100.0,
            attitude_response: AttitudeResponse::default(),
            params: ControllerParams::paper(),
        }
    }
}

/// The first [`DERIVED`] key present in a `[controller]` table: `(key, set by)`.
pub fn derived_key_in(table: &toml::Table) -> Option<(&'static str, &'static str)> {
    DERIVED.iter().copied().find(|(key, _)| {
        let mut parts = key.split('.');
        let first = parts.next().and_then(|k| table.get(k));
        match (first, parts.next()) {
            (Some(_), None) => true,
            (Some(toml::Value::Table(t)), Some(sub)) => t.contains_key(sub),
            _ => false,
        }
    })
}

/// A deserialisation error inside `[controller]`: the dotted path below it and serde's words.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SpecError {
    /// The path inside `[controller]` (`k_p_m_s`, `validity.max_flow_1_s`).
    pub path: String,
    /// serde's message.
    pub message: String,
}

fn take<T: serde::de::DeserializeOwned>(
    t: &mut toml::Table,
    key: &str,
) -> Result<Option<T>, SpecError> {
    t.remove(key)
        .map(|v| {
            serde_path_to_error::deserialize(v).map_err(|e| {
                let inner = e.path().to_string();
                SpecError {
                    path: if inner == "." {
                        key.to_owned()
                    } else {
                        format!("{key}.{inner}")
                    },
                    message: e.into_inner().message().to_owned(),
                }
            })
        })
        .transpose()
}

impl ControllerSpec {
    /// From a `[controller]` table, with the path of a bad value (a [`DERIVED`] key is the
    /// caller's to refuse first; here it would be an unknown-field error of ofcore's struct).
    pub fn from_table(mut t: toml::Table) -> Result<Self, SpecError> {
        let own = ControllerSpec::default();
        let mode = take(&mut t, "mode")?.unwrap_or(own.mode);
        let rate_hz = take(&mut t, "rate_hz")?.unwrap_or(own.rate_hz);
        let attitude_response = take(&mut t, "attitude_response")?.unwrap_or(own.attitude_response);
        let params =
            serde_path_to_error::deserialize(toml::Value::Table(t)).map_err(|e| SpecError {
                path: e.path().to_string(),
                message: e.into_inner().message().to_owned(),
            })?;
        Ok(Self {
            mode,
            rate_hz,
            attitude_response,
            params,
        })
    }
}

impl<'de> Deserialize<'de> for ControllerSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let t = toml::Table::deserialize(d)?;
        if let Some((key, set_by)) = derived_key_in(&t) {
            return Err(D::Error::custom(format!(
                "`{key}` is set from `{set_by}`, not in [controller]"
            )));
        }
        Self::from_table(t).map_err(|e| D::Error::custom(format!("{}: {}", e.path, e.message)))
    }
}

impl Serialize for ControllerSpec {
    /// One flat table: the scenario's own keys and ofcore's, without the [`DERIVED`] ones.
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut t = toml::Table::try_from(self.params).map_err(S::Error::custom)?;
        for (key, _) in DERIVED {
            match key.split_once('.') {
                None => {
                    t.remove(*key);
                }
                Some((table, sub)) => {
                    if let Some(toml::Value::Table(inner)) = t.get_mut(table) {
                        inner.remove(sub);
                    }
                }
            }
        }
        let v = |r: Result<toml::Value, toml::ser::Error>| r.map_err(S::Error::custom);
        t.insert("mode".into(), v(toml::Value::try_from(self.mode))?);
        t.insert("rate_hz".into(), toml::Value::Float(self.rate_hz));
        let response = v(toml::Value::try_from(self.attitude_response))?;
        t.insert("attitude_response".into(), response);
        t.serialize(s)
    }
}

//! Command-line overrides, `--set KEY=VALUE`: a dotted key into the scenario's tables and a
//! TOML value (a bare word is a string).

use super::error::{Origin, ScenarioError, ScenarioErrorKind};

/// One override.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The dotted key, `controller.k_p_m_s`.
    pub key: String,
    /// The value as written.
    pub value: String,
}

impl Override {
    /// The override as it was given, `KEY=VALUE`.
    pub fn text(&self) -> String {
        format!("{}={}", self.key, self.value)
    }

    fn error(&self, kind: ScenarioErrorKind) -> ScenarioError {
        ScenarioError {
            origin: Origin::Override(self.text()),
            key: Some(self.key.clone()),
            line: None,
            kind,
        }
    }
}

/// Split command-line `KEY=VALUE` overrides (`--set`).
pub fn parse_set_args(args: &[String]) -> Result<Vec<Override>, ScenarioError> {
    args.iter()
        .map(|s| {
            let bad = || ScenarioError {
                origin: Origin::Override(s.clone()),
                key: None,
                line: None,
                kind: ScenarioErrorKind::BadOverride("expected KEY=VALUE"),
            };
            let (k, v) = s.split_once('=').ok_or_else(bad)?;
            let key = k.trim();
            if key.is_empty() || key.split('.').any(str::is_empty) {
                return Err(bad());
            }
            Ok(Override {
                key: key.to_owned(),
                value: v.trim().to_owned(),
            })
        })
        .collect()
}

/// The overrides as `(key, value)` pairs (for callers that build them in code).
pub fn overrides(pairs: &[(&str, &str)]) -> Vec<Override> {
    pairs
        .iter()
        .map(|(k, v)| Override {
            key: (*k).to_owned(),
            value: (*v).to_owned(),
        })
        .collect()
}

/// Set `o.key` (dotted) of a TOML table to `o.value` (TOML syntax; a bare word is a string).
pub fn apply(table: &mut toml::Table, o: &Override) -> Result<(), ScenarioError> {
    let parsed: toml::Value = toml::from_str::<toml::Table>(&format!("v = {}", o.value))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(o.value.clone()));
    let mut parts: Vec<&str> = o.key.split('.').collect();
    let last = parts
        .pop()
        .filter(|s| !s.is_empty())
        .ok_or_else(|| o.error(ScenarioErrorKind::BadOverride("empty key")))?;
    let mut t = table;
    for p in parts {
        let entry = t
            .entry(p.to_owned())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = entry.as_table_mut().ok_or_else(|| {
            o.error(ScenarioErrorKind::BadOverride(
                "a part of the key before the last is not a table",
            ))
        })?;
    }
    t.insert(last.to_owned(), parsed);
    Ok(())
}

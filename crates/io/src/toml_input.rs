//! TOML documents read into types, with errors that name the key and the line.

use crate::input::error_key;
use serde::de::DeserializeOwned;
use std::fmt;

/// Why a TOML document could not be read as the type asked for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TomlError {
    /// The dotted key at fault (`lens.k1`; a missing key under its table), when one is.
    pub key: Option<String>,
    /// The line, from 1, where toml saw the error, when it knows.
    pub line: Option<usize>,
    /// What is wrong (toml's or serde's words).
    pub reason: String,
}

impl fmt::Display for TomlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(l) = self.line {
            write!(f, "line {l}: ")?;
        }
        if let Some(k) = &self.key {
            write!(f, "`{k}`: ")?;
        }
        f.write_str(&self.reason)
    }
}

impl std::error::Error for TomlError {}

/// `text` as a `T`; an error names the key and the line.
pub fn parse_toml<T: DeserializeOwned>(text: &str) -> Result<T, TomlError> {
    let line_of = |e: &toml::de::Error| {
        e.span()
            .map(|s| text.get(..s.start).map_or(0, |t| t.matches('\n').count()) + 1)
    };
    let de = toml::Deserializer::parse(text).map_err(|e| TomlError {
        key: None,
        line: line_of(&e),
        reason: e.message().to_owned(),
    })?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        TomlError {
            key: error_key(&path, inner.message()),
            line: line_of(&inner),
            reason: inner.message().to_owned(),
        }
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Doc {
        f_px: f64,
        width_px: u32,
        #[serde(default)]
        lens: Option<Lens>,
    }

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Lens {
        k1: f64,
    }

    #[test]
    fn an_error_names_its_key_and_line() {
        let wrong = parse_toml::<Doc>("f_px = 300.0\nwidth_px = true\n").unwrap_err();
        assert_eq!(wrong.key.as_deref(), Some("width_px"));
        assert_eq!(wrong.line, Some(2));
        assert!(wrong.reason.contains("expected u32"), "{wrong}");
        assert!(
            wrong.to_string().starts_with("line 2: `width_px`: "),
            "{wrong}"
        );
        let nested =
            parse_toml::<Doc>("f_px = 1.0\nwidth_px = 2\n[lens]\nk1 = \"a\"\n").unwrap_err();
        assert_eq!(
            (nested.key.as_deref(), nested.line),
            (Some("lens.k1"), Some(4))
        );
        let missing = parse_toml::<Doc>("f_px = 1.0\n").unwrap_err();
        assert_eq!(missing.key.as_deref(), Some("width_px"), "{missing}");
        let unknown = parse_toml::<Doc>("f_px = 1.0\nwidth_px = 2\nzoom = 2\n").unwrap_err();
        assert!(unknown.reason.contains("zoom"), "{unknown}");
        assert_eq!(unknown.line, Some(3), "{unknown}");
        let syntax = parse_toml::<Doc>("f_px = 1.0\nwidth_px = = 2\n").unwrap_err();
        assert_eq!((syntax.key, syntax.line), (None, Some(2)));
    }
}

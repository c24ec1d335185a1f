//! Serde for an `f32` bound that may be infinite (a bound that is off): a number when finite,
//! else the string `"inf"`, `"-inf"` or `"nan"`; read from a number or from those strings
//! (`"infinity"` too, any case). JSON has no infinity: `serde_json` writes a non-finite number
//! as `null`, which no reader turns back into the bound, so a summary's provenance or a
//! campaign part would not fly again or merge. Finite values are written as before.

use core::fmt;
use serde::de::{Error, Visitor};
use serde::{Deserializer, Serializer};

/// As a number when finite, else as `"inf"`, `"-inf"` or `"nan"`.
pub fn serialize<S: Serializer>(x: &f32, s: S) -> Result<S::Ok, S::Error> {
    match *x {
        v if v.is_finite() => s.serialize_f32(v),
        v if v.is_nan() => s.serialize_str("nan"),
        v if v > 0.0 => s.serialize_str("inf"),
        _ => s.serialize_str("-inf"),
    }
}

struct FloatVisitor;

impl Visitor<'_> for FloatVisitor {
    type Value = f32;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a number, or \"inf\", \"-inf\" or \"nan\"")
    }

    fn visit_f64<E: Error>(self, v: f64) -> Result<f32, E> {
        Ok(v as f32)
    }

    fn visit_i64<E: Error>(self, v: i64) -> Result<f32, E> {
        Ok(v as f32)
    }

    fn visit_u64<E: Error>(self, v: u64) -> Result<f32, E> {
        Ok(v as f32)
    }

    fn visit_str<E: Error>(self, v: &str) -> Result<f32, E> {
        let is = |name: &str| v.eq_ignore_ascii_case(name);
        if is("inf") || is("+inf") || is("infinity") || is("+infinity") {
            Ok(f32::INFINITY)
        } else if is("-inf") || is("-infinity") {
            Ok(f32::NEG_INFINITY)
        } else if is("nan") {
            Ok(f32::NAN)
        } else {
            Err(E::invalid_value(serde::de::Unexpected::Str(v), &self))
        }
    }
}

/// From a number, or from `"inf"`, `"-inf"`, `"infinity"` or `"nan"` (any case).
pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f32, D::Error> {
    d.deserialize_any(FloatVisitor)
}

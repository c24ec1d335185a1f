//! `Deserialize` for [`ControllerParams`] (serde's derive does not take const generics): a map
//! of its fields, each optional, starting from [`ControllerParams::paper`]; unknown keys and
//! repeated keys refused.

use super::params::ControllerParams;
use core::fmt;
use core::marker::PhantomData;
use serde::de::{Error, MapAccess, Visitor};
use serde::{Deserialize, Deserializer};

/// The field names, in declaration order.
pub const FIELDS: &[&str] = &[
    "mass_kg",
    "gravity_m_s2",
    "k_p_m_s",
    "k_i",
    "obstacles",
    "constant_flow",
    "command",
    "yaw_sp_rad",
    "attitude_gains",
    "affine",
    "flow_cutoff_hz",
    "hold",
    "validity",
    "no_flow",
    "target_search",
    "flow_bias",
    "delay",
];

/// The obstacle slots, as a sequence of at most `N`.
struct Slots<const N: usize>([crate::obstacle_avoidance::ObstacleParams; N]);

impl<'de, const N: usize> Deserialize<'de> for Slots<N> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        crate::serde_array::deserialize(d).map(Self)
    }
}

/// A key: the index of a field of [`FIELDS`] (from a borrowed or an owned string).
struct FieldIndex(usize);

impl<'de> Deserialize<'de> for FieldIndex {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct KeyVisitor;
        impl Visitor<'_> for KeyVisitor {
            type Value = FieldIndex;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a controller parameter name")
            }
            fn visit_str<E: Error>(self, key: &str) -> Result<FieldIndex, E> {
                FIELDS
                    .iter()
                    .position(|f| *f == key)
                    .map(FieldIndex)
                    .ok_or_else(|| E::unknown_field(key, FIELDS))
            }
        }
        d.deserialize_identifier(KeyVisitor)
    }
}

struct ParamsVisitor<const N: usize>(PhantomData<[(); N]>);

impl<'de, const N: usize> Visitor<'de> for ParamsVisitor<N> {
    type Value = ControllerParams<N>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a table of controller parameters")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        let mut p = ControllerParams::<N>::paper();
        let mut seen = [false; FIELDS.len()];
        while let Some(FieldIndex(index)) = map.next_key()? {
            let key = FIELDS.get(index).copied().unwrap_or("");
            if let Some(s) = seen.get_mut(index) {
                if *s {
                    return Err(A::Error::duplicate_field(key));
                }
                *s = true;
            }
            match key {
                "mass_kg" => p.mass_kg = map.next_value()?,
                "gravity_m_s2" => p.gravity_m_s2 = map.next_value()?,
                "k_p_m_s" => p.k_p_m_s = map.next_value()?,
                "k_i" => p.k_i = map.next_value()?,
                "obstacles" => p.obstacles = map.next_value::<Slots<N>>()?.0,
                "constant_flow" => p.constant_flow = map.next_value()?,
                "command" => p.command = map.next_value()?,
                "yaw_sp_rad" => p.yaw_sp_rad = map.next_value()?,
                "attitude_gains" => p.attitude_gains = map.next_value()?,
                "affine" => p.affine = map.next_value()?,
                "flow_cutoff_hz" => p.flow_cutoff_hz = map.next_value()?,
                "hold" => p.hold = map.next_value()?,
                "validity" => p.validity = map.next_value()?,
                "no_flow" => p.no_flow = map.next_value()?,
                "target_search" => p.target_search = map.next_value()?,
                "flow_bias" => p.flow_bias = map.next_value()?,
                _ => p.delay = map.next_value()?,
            }
        }
        Ok(p)
    }
}

impl<'de, const N: usize> Deserialize<'de> for ControllerParams<N> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_struct("ControllerParams", FIELDS, ParamsVisitor::<N>(PhantomData))
    }
}

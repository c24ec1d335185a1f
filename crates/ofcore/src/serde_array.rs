//! Serde for `[T; N]` of any `N` as a sequence of at most `N` elements, without allocation: the
//! elements a sequence leaves out keep `T::default()` (an obstacle slot left out is disabled).

use core::fmt;
use core::marker::PhantomData;
use serde::de::{Error, SeqAccess, Visitor};
use serde::ser::SerializeSeq;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// As a sequence of `N` elements.
pub fn serialize<S: Serializer, T: Serialize, const N: usize>(
    array: &[T; N],
    s: S,
) -> Result<S::Ok, S::Error> {
    let mut seq = s.serialize_seq(Some(N))?;
    for x in array {
        seq.serialize_element(x)?;
    }
    seq.end()
}

struct ArrayVisitor<T, const N: usize>(PhantomData<T>);

impl<'de, T: Deserialize<'de> + Default + Copy, const N: usize> Visitor<'de>
    for ArrayVisitor<T, N>
{
    type Value = [T; N];

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "a sequence of at most {N} elements")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut out = [T::default(); N];
        for (i, slot) in out.iter_mut().enumerate() {
            match seq.next_element()? {
                Some(x) => *slot = x,
                None => return Ok(out),
                // (the index is only for the error below)
            }
            let _ = i;
        }
        match seq.next_element::<T>()? {
            None => Ok(out),
            Some(_) => Err(A::Error::invalid_length(N + 1, &self)),
        }
    }
}

/// From a sequence of at most `N` elements; the rest are `T::default()`.
pub fn deserialize<
    'de,
    D: Deserializer<'de>,
    T: Deserialize<'de> + Default + Copy,
    const N: usize,
>(
    d: D,
) -> Result<[T; N], D::Error> {
    d.deserialize_seq(ArrayVisitor::<T, N>(PhantomData))
}

//! Integer fields that also take a float literal with a whole value: `1e8` or `2.0` is the
//! number a user means (and what a sweep's `lo:hi:n` writes), while `1.5`, `1e30` and `-1` are
//! refused with a message that says why.

use std::fmt;
use std::marker::PhantomData;

use serde::de::{Deserializer, Error, Visitor};

/// 2^64: every whole float below it converts to u64 exactly.
const TWO_POW_64: f64 = 18_446_744_073_709_551_616.0;

/// `deserialize_with` of an unsigned integer field.
pub(super) fn deserialize<'de, D, T>(d: D) -> Result<T, D::Error>
where
    D: Deserializer<'de>,
    T: TryFrom<u64>,
{
    d.deserialize_any(Whole(PhantomData))
}

struct Whole<T>(PhantomData<T>);

impl<T: TryFrom<u64>> Visitor<'_> for Whole<T> {
    type Value = T;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a whole number of at least 0 (an integer, or a float such as 1e8)")
    }

    fn visit_u64<E: Error>(self, v: u64) -> Result<T, E> {
        T::try_from(v).map_err(|_| E::custom(format!("{v} is too large for this key")))
    }

    fn visit_i64<E: Error>(self, v: i64) -> Result<T, E> {
        let v = u64::try_from(v)
            .map_err(|_| E::custom(format!("{v} is negative: expected a whole number >= 0")))?;
        self.visit_u64(v)
    }

    fn visit_f64<E: Error>(self, v: f64) -> Result<T, E> {
        if !v.is_finite() || v.fract() != 0.0 {
            return Err(E::custom(format!("{v:?} is not a whole number")));
        }
        if v < 0.0 {
            return Err(E::custom(format!(
                "{v:?} is negative: expected a whole number >= 0"
            )));
        }
        if v >= TWO_POW_64 {
            return Err(E::custom(format!(
                "{v:e} is more than the largest whole number this key takes ({})",
                u64::MAX
            )));
        }
        self.visit_u64(v as u64)
    }
}

/// `deserialize_with` of an optional unsigned integer field (with `#[serde(default)]`).
pub(super) fn deserialize_option<'de, D, T>(d: D) -> Result<Option<T>, D::Error>
where
    D: Deserializer<'de>,
    T: TryFrom<u64>,
{
    deserialize(d).map(Some)
}

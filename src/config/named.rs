//! serde for the model's enumerated parameters ([`Named`]): `#[serde(with = "named")]` on a field
//! of such a type, `#[serde(with = "named::list")]` on a list of them. A value is its spelling;
//! an unknown one is refused with the spellings that exist.

use serde::de::{Deserializer, Error as _};
use serde::ser::Serializer;
use serde::{Deserialize, Serialize};

use crate::model::names::Named;

/// Serialise a value as its spelling.
pub fn serialize<T: Named, S: Serializer>(value: &T, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(value.spelling())
}

/// Read a value from its spelling (or an alias).
pub fn deserialize<'de, T: Named, D: Deserializer<'de>>(d: D) -> Result<T, D::Error> {
    let text = String::deserialize(d)?;
    T::parse_name(&text).map_err(D::Error::custom)
}

/// A list of values, each as its spelling.
pub mod list {
    use super::*;

    /// Serialise the values as their spellings.
    pub fn serialize<T: Named, S: Serializer>(values: &[T], s: S) -> Result<S::Ok, S::Error> {
        values
            .iter()
            .map(|v| v.spelling())
            .collect::<Vec<_>>()
            .serialize(s)
    }

    /// Read values from their spellings.
    pub fn deserialize<'de, T: Named, D: Deserializer<'de>>(d: D) -> Result<Vec<T>, D::Error> {
        Vec::<String>::deserialize(d)?
            .iter()
            .map(|text| T::parse_name(text).map_err(D::Error::custom))
            .collect()
    }
}

/// An optional value as its spelling (absent: `None`; with `#[serde(default)]`).
pub mod option {
    use super::*;

    /// Serialise the value (if any) as its spelling.
    pub fn serialize<T: Named, S: Serializer>(value: &Option<T>, s: S) -> Result<S::Ok, S::Error> {
        match value {
            Some(v) => s.serialize_some(v.spelling()),
            None => s.serialize_none(),
        }
    }

    /// Read a value from its spelling.
    pub fn deserialize<'de, T: Named, D: Deserializer<'de>>(d: D) -> Result<Option<T>, D::Error> {
        let text = String::deserialize(d)?;
        T::parse_name(&text).map(Some).map_err(D::Error::custom)
    }
}

/// An optional list of values, each as its spelling (absent: `None`; with `#[serde(default)]`).
pub mod option_list {
    use super::*;

    /// Serialise the values (if any) as their spellings.
    pub fn serialize<T: Named, S: Serializer>(
        values: &Option<Vec<T>>,
        s: S,
    ) -> Result<S::Ok, S::Error> {
        match values {
            Some(v) => s.serialize_some(&v.iter().map(|x| x.spelling()).collect::<Vec<_>>()),
            None => s.serialize_none(),
        }
    }

    /// Read values from their spellings.
    pub fn deserialize<'de, T: Named, D: Deserializer<'de>>(
        d: D,
    ) -> Result<Option<Vec<T>>, D::Error> {
        super::list::deserialize(d).map(Some)
    }
}

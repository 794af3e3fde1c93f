//! Whole numbers as JSON may spell them: `3` and also `3.0`, which JSON Schema counts as the
//! same integer (a client generated from the OpenAPI document, or a JavaScript one, may send
//! either). A fraction, a negative number or one too large is refused.

use serde::{Deserialize, Deserializer};
use serde_json::Value;

/// The largest whole number a JSON float is trusted to hold exactly (2^53).
const EXACT_FLOAT: f64 = 9_007_199_254_740_992.0;

/// `v` as a non-negative whole number: an integer, or a float with no fractional part that is
/// exact (at most 2^53).
pub fn whole_number(v: &Value) -> Option<u64> {
    match v {
        Value::Number(n) => n.as_u64().or_else(|| {
            n.as_f64()
                .filter(|f| f.fract() == 0.0 && *f >= 0.0 && *f <= EXACT_FLOAT)
                .map(|f| f as u64)
        }),
        _ => None,
    }
}

/// A number that is not a whole one, for the error.
fn not_whole<E: serde::de::Error>(v: &Value) -> E {
    E::custom(format!("expected a whole number from 0 up, not {v}"))
}

/// Deserialises a `u64` that may be spelt as a whole float.
pub fn u64<'de, D: Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
    let v = Value::deserialize(d)?;
    whole_number(&v).ok_or_else(|| not_whole(&v))
}

/// Deserialises an optional `u64` that may be spelt as a whole float (`null` is `None`).
pub fn opt_u64<'de, D: Deserializer<'de>>(d: D) -> Result<Option<u64>, D::Error> {
    match Option::<Value>::deserialize(d)? {
        None | Some(Value::Null) => Ok(None),
        Some(v) => whole_number(&v).map(Some).ok_or_else(|| not_whole(&v)),
    }
}

/// Deserialises a `u32` that may be spelt as a whole float.
pub fn u32<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    let n = u64(d)?;
    u32::try_from(n)
        .map_err(|_| serde::de::Error::custom(format!("{n} is too large (at most {})", u32::MAX)))
}

/// Deserialises an optional `u32` that may be spelt as a whole float.
pub fn opt_u32<'de, D: Deserializer<'de>>(d: D) -> Result<Option<u32>, D::Error> {
    match opt_u64(d)? {
        None => Ok(None),
        Some(n) => u32::try_from(n).map(Some).map_err(|_| {
            serde::de::Error::custom(format!("{n} is too large (at most {})", u32::MAX))
        }),
    }
}

/// Deserialises an optional list of `u64`s, each of which may be spelt as a whole float.
pub fn opt_vec_u64<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Vec<u64>>, D::Error> {
    match Option::<Vec<Value>>::deserialize(d)? {
        None => Ok(None),
        Some(items) => items
            .iter()
            .map(|v| whole_number(v).ok_or_else(|| not_whole(v)))
            .collect::<Result<Vec<_>, _>>()
            .map(Some),
    }
}

#[cfg(test)]
mod tests {
    use super::whole_number;
    use serde_json::json;

    #[test]
    fn whole_floats_are_integers_and_fractions_are_not() {
        assert_eq!(whole_number(&json!(3)), Some(3));
        assert_eq!(whole_number(&json!(3.0)), Some(3));
        assert_eq!(whole_number(&json!(u64::MAX)), Some(u64::MAX));
        assert_eq!(whole_number(&json!(9007199254740992.0)), Some(1 << 53));
        for bad in [
            json!(3.5),
            json!(-1),
            json!(-1.0),
            json!(1e300),
            json!("3"),
            json!(null),
        ] {
            assert_eq!(whole_number(&bad), None, "{bad}");
        }
    }
}

//! JSON for floats that may be infinite or NaN (an execution with no step after its
//! onset has statistic -inf; a broken method gives NaN): finite values as numbers, the
//! others as the strings "inf", "-inf" and "NaN", so a results file reads back exactly
//! and a NaN stays a NaN instead of becoming `null`.

use serde::{Deserialize, Deserializer, Serializer};

#[derive(Deserialize)]
#[serde(untagged)]
enum Repr {
    Number(f64),
    Text(String),
    Null(()),
}

/// Serialises `v`.
pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    match *v {
        v if v.is_finite() => s.serialize_f64(v),
        v if v.is_nan() => s.serialize_str("NaN"),
        v if v > 0.0 => s.serialize_str("inf"),
        _ => s.serialize_str("-inf"),
    }
}

/// Deserialises a number, one of the strings above, or `null` (NaN, as older files wrote it).
pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    match Repr::deserialize(d)? {
        Repr::Number(v) => Ok(v),
        Repr::Null(()) => Ok(f64::NAN),
        Repr::Text(t) => match t.as_str() {
            "NaN" => Ok(f64::NAN),
            "inf" => Ok(f64::INFINITY),
            "-inf" => Ok(f64::NEG_INFINITY),
            other => Err(serde::de::Error::custom(format!("expected a number, \"inf\", \"-inf\" or \"NaN\", got \"{other}\""))),
        },
    }
}

/// The same for a map of floats.
pub mod map {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};
    use std::collections::BTreeMap;

    #[derive(Serialize, Deserialize)]
    struct F(#[serde(with = "super")] f64);

    /// Serialises `m`.
    pub fn serialize<S: Serializer>(m: &BTreeMap<String, f64>, s: S) -> Result<S::Ok, S::Error> {
        let wrapped: BTreeMap<&String, F> = m.iter().map(|(k, v)| (k, F(*v))).collect();
        wrapped.serialize(s)
    }

    /// Deserialises a map written by [`serialize`].
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<BTreeMap<String, f64>, D::Error> {
        let wrapped = BTreeMap::<String, F>::deserialize(d)?;
        Ok(wrapped.into_iter().map(|(k, F(v))| (k, v)).collect())
    }
}

/// The same for a list of floats (per-step margins, which may be -inf).
pub mod vec {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    struct F(#[serde(with = "super")] f64);

    /// Serialises `v`.
    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|x| F(*x)))
    }

    /// Deserialises a list written by [`serialize`].
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Ok(Vec::<F>::deserialize(d)?.into_iter().map(|F(v)| v).collect())
    }
}

#[cfg(test)]
mod tests {
    use serde::{Deserialize, Serialize};

    #[derive(Debug, Serialize, Deserialize)]
    struct T(#[serde(with = "super")] f64);

    #[test]
    fn every_float_reads_back() {
        for v in [0.25, -3.0, f64::INFINITY, f64::NEG_INFINITY] {
            let text = serde_json::to_string(&T(v)).unwrap();
            assert_eq!(serde_json::from_str::<T>(&text).unwrap().0, v, "{text}");
        }
        let nan = serde_json::to_string(&T(f64::NAN)).unwrap();
        assert_eq!(nan, "\"NaN\"");
        assert!(serde_json::from_str::<T>(&nan).unwrap().0.is_nan());
        assert!(serde_json::from_str::<T>("null").unwrap().0.is_nan(), "older files wrote NaN as null");
        assert!(serde_json::from_str::<T>("\"lots\"").is_err());
    }
}

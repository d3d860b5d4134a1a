//! Floats that JSON cannot hold, kept exactly: a finite number is written as a JSON number, an
//! infinity as `"inf"` or `"-inf"`, NaN as `"NaN"` (another NaN, its sign or payload differing, as
//! `"NaN(0x...)"` with its bits) (serde_json alone writes them all as `null`,
//! which nothing reads back). Use it on a field with `#[serde_as(as = "Lossless")]` (or
//! `"Vec<Lossless>"`, `"[Lossless; 3]"`) under `#[serde_with::serde_as]`.

use serde::{Deserialize, Deserializer, Serializer};
use serde_with::{DeserializeAs, SerializeAs};

/// The `serde_with` adapter for an `f64` that may be non-finite.
pub struct Lossless;

impl SerializeAs<f64> for Lossless {
    fn serialize_as<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else if v.is_nan() {
            if v.to_bits() == f64::NAN.to_bits() {
                s.serialize_str("NaN")
            } else {
                s.serialize_str(&format!("NaN(0x{:016x})", v.to_bits()))
            }
        } else if *v > 0.0 {
            s.serialize_str("inf")
        } else {
            s.serialize_str("-inf")
        }
    }
}

impl<'de> DeserializeAs<'de, f64> for Lossless {
    fn deserialize_as<D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged, expecting = "a number, or \"inf\", \"-inf\" or \"NaN\"")]
        enum Repr {
            Number(f64),
            Name(String),
        }
        match Repr::deserialize(d)? {
            Repr::Number(v) => Ok(v),
            Repr::Name(s) => match s.as_str() {
                "inf" => Ok(f64::INFINITY),
                "-inf" => Ok(f64::NEG_INFINITY),
                "NaN" => Ok(f64::NAN),
                other => other
                    .strip_prefix("NaN(0x")
                    .and_then(|h| h.strip_suffix(')'))
                    .and_then(|h| u64::from_str_radix(h, 16).ok())
                    .map(f64::from_bits)
                    .filter(|v| v.is_nan())
                    .ok_or_else(|| {
                        serde::de::Error::custom(format!(
                            "expected a number, \"inf\", \"-inf\" or \"NaN\", got \"{other}\""
                        ))
                    }),
            },
        }
    }
}

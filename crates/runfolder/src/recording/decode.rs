//! Reading messages back into their sample types: the inverse of [`crate::recording::Finite`]. A JSON
//! number is taken as it is (serde_json's `float_roundtrip` parses every written `f64` back
//! bit for bit, which replay relies on), and where an `f64` is expected the strings `"NaN"`,
//! `"Infinity"`, `"-Infinity"` read as those numbers (and `null`, plain serde_json's spelling
//! of all three, as NaN).

use crate::recording::NON_FINITE;
use serde::de::{self, DeserializeOwned, DeserializeSeed, IntoDeserializer, Visitor};
use serde::forward_to_deserialize_any;
use serde_json::Value;

/// Decode one message (as written by [`crate::recording::Recording::write`]) into `T`.
pub fn decode<T: DeserializeOwned>(v: &Value) -> Result<T, serde_json::Error> {
    T::deserialize(Lenient(v))
}

struct Lenient<'a>(&'a Value);

pub(crate) fn non_finite(s: &str) -> Option<f64> {
    match s {
        _ if s == NON_FINITE[0] => Some(f64::NAN),
        _ if s == NON_FINITE[1] => Some(f64::INFINITY),
        _ if s == NON_FINITE[2] => Some(f64::NEG_INFINITY),
        _ => None,
    }
}

impl<'de> de::Deserializer<'de> for Lenient<'_> {
    type Error = serde_json::Error;

    fn deserialize_any<V: Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        match self.0 {
            Value::Null => v.visit_unit(),
            Value::Bool(b) => v.visit_bool(*b),
            Value::Number(n) => {
                if let Some(u) = n.as_u64() {
                    v.visit_u64(u)
                } else if let Some(i) = n.as_i64() {
                    v.visit_i64(i)
                } else {
                    v.visit_f64(n.as_f64().unwrap_or(f64::NAN))
                }
            }
            Value::String(s) => v.visit_str(s),
            Value::Array(a) => v.visit_seq(Seq(a.iter())),
            Value::Object(m) => v.visit_map(Map {
                it: m.iter(),
                value: None,
            }),
        }
    }

    fn deserialize_f64<V: Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        match self.0 {
            Value::String(s) => match non_finite(s) {
                Some(x) => v.visit_f64(x),
                None => Err(de::Error::invalid_value(
                    de::Unexpected::Str(s),
                    &"a number, \"NaN\", \"Infinity\" or \"-Infinity\"",
                )),
            },
            Value::Number(n) => v.visit_f64(n.as_f64().unwrap_or(f64::NAN)),
            // plain serde_json writes every non-finite number as null (reports of other tools)
            Value::Null => v.visit_f64(f64::NAN),
            _ => self.deserialize_any(v),
        }
    }

    fn deserialize_f32<V: Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        self.deserialize_f64(v)
    }

    fn deserialize_option<V: Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        match self.0 {
            Value::Null => v.visit_none(),
            _ => v.visit_some(self),
        }
    }

    forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 char str string bytes byte_buf unit
        unit_struct newtype_struct seq tuple tuple_struct map struct enum identifier ignored_any
    }
}

struct Seq<'a>(std::slice::Iter<'a, Value>);

impl<'de> de::SeqAccess<'de> for Seq<'_> {
    type Error = serde_json::Error;
    fn next_element_seed<T: DeserializeSeed<'de>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, Self::Error> {
        self.0
            .next()
            .map(|v| seed.deserialize(Lenient(v)))
            .transpose()
    }
}

struct Map<'a> {
    it: serde_json::map::Iter<'a>,
    value: Option<&'a Value>,
}

impl<'de> de::MapAccess<'de> for Map<'_> {
    type Error = serde_json::Error;
    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, Self::Error> {
        match self.it.next() {
            Some((k, v)) => {
                self.value = Some(v);
                let k: de::value::StrDeserializer<'_, serde_json::Error> =
                    k.as_str().into_deserializer();
                seed.deserialize(k).map(Some)
            }
            None => Ok(None),
        }
    }
    fn next_value_seed<V: DeserializeSeed<'de>>(
        &mut self,
        seed: V,
    ) -> Result<V::Value, Self::Error> {
        match self.value.take() {
            Some(v) => seed.deserialize(Lenient(v)),
            None => Err(de::Error::custom("a value without its key")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::Finite;

    #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    struct S {
        n: u64,
        i: i32,
        x: f64,
        v: [f64; 4],
        o: Option<f64>,
    }

    #[test]
    fn every_float_and_every_non_finite_comes_back_bit_for_bit() {
        let s = S {
            n: u64::MAX,
            i: -7,
            x: 0.1 + 0.2,
            v: [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e-310],
            o: Some(-0.0),
        };
        let text = serde_json::to_string(&Finite(&s)).unwrap();
        let back: S = decode(&serde_json::from_str(&text).unwrap()).unwrap();
        assert_eq!(back.n, s.n);
        assert_eq!(back.i, s.i);
        assert_eq!(back.x.to_bits(), s.x.to_bits());
        assert!(back.v[0].is_nan());
        assert_eq!(&back.v[1..], &s.v[1..]);
        assert_eq!(back.v[3].to_bits(), s.v[3].to_bits());
        assert_eq!(back.o.map(f64::to_bits), s.o.map(f64::to_bits));
    }

    #[test]
    fn a_string_that_is_no_number_is_refused_naming_what_is_allowed() {
        let v =
            serde_json::json!({"n": 1, "i": 0, "x": "fast", "v": [0.0, 0.0, 0.0, 0.0], "o": null});
        let e = decode::<S>(&v).unwrap_err().to_string();
        assert!(e.contains("\"NaN\""), "{e}");
    }
}

//! A CDR message read by its schema alone ([`Dyn`]): deserialised from into a sample type
//! (every float bit for bit, an optional value from its bounded sequence), written back as
//! CDR (a recording altered on purpose), or shown as JSON as a viewer (Foxglove, PlotJuggler,
//! mcap-ros2-support) shows it: an optional value as the array of none or one it is in the
//! schema, non-finite numbers as the strings of [`crate::recording::NON_FINITE`].

use super::cdr::{CdrError, CDR_LE};
use super::ros2msg::{Base, Count, Field, Prim, Schema};
use serde::de::{self, DeserializeSeed, IntoDeserializer, Visitor};
use serde::ser::{Serialize, SerializeSeq, SerializeTuple, Serializer};

/// A value of a message, as its schema says.
#[derive(Debug, Clone, PartialEq)]
pub enum Dyn {
    /// `bool`.
    Bool(bool),
    /// A signed integer and its size, bytes.
    Int(i64, u8),
    /// An unsigned integer and its size, bytes.
    Uint(u64, u8),
    /// `float32`.
    F32(f32),
    /// `float64`.
    F64(f64),
    /// `string`.
    Str(String),
    /// A fixed array.
    Fixed(Vec<Dyn>),
    /// A sequence.
    Seq(Vec<Dyn>),
    /// A sequence bounded to one: an optional value.
    Opt(Option<Box<Dyn>>),
    /// A message: its fields in order.
    Msg(Vec<(String, Dyn)>),
}

/// Read one CDR message (its header first) by `schema`.
pub fn read(bytes: &[u8], schema: &Schema) -> Result<Dyn, CdrError> {
    match bytes.get(..4) {
        Some(h) if h[..2] == CDR_LE[..2] => {}
        Some(h) if h[..2] == [0, 0] => {
            return Err(CdrError(
                "big-endian CDR: only little-endian is read".into(),
            ))
        }
        _ => return Err(CdrError("no CDR header (00 01 00 00)".into())),
    }
    let mut r = Reader { b: bytes, at: 4 };
    r.msg(schema, 0)
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], CdrError> {
        self.at += (N - (self.at - 4) % N) % N;
        let end = self.at + N;
        let got = self
            .b
            .get(self.at..end)
            .ok_or_else(|| CdrError(format!("the message ends at byte {}", self.b.len())))?;
        self.at = end;
        Ok(got.try_into().expect("N bytes"))
    }

    fn len(&mut self) -> Result<usize, CdrError> {
        let n = u32::from_le_bytes(self.take()?) as usize;
        // every element is a byte at least: a length past the end is a damaged message
        if n > self.b.len() - self.at {
            return Err(CdrError(format!("a length of {n} past the message's end")));
        }
        Ok(n)
    }

    fn msg(&mut self, schema: &Schema, i: usize) -> Result<Dyn, CdrError> {
        let fields = &schema.msgs[i];
        let mut out = Vec::with_capacity(fields.len());
        for f in fields {
            out.push((f.name.clone(), self.field(schema, f)?));
        }
        Ok(Dyn::Msg(out))
    }

    fn field(&mut self, schema: &Schema, f: &Field) -> Result<Dyn, CdrError> {
        let n = match f.count {
            Count::One => return self.one(schema, f.base),
            Count::Fixed(n) => n,
            Count::Seq(_) => self.len()?,
        };
        // a damaged schema's array may claim more than the message holds: it ends first
        let mut v = Vec::with_capacity(n.min(self.b.len() - self.at));
        for _ in 0..n {
            v.push(self.one(schema, f.base)?);
        }
        Ok(match f.count {
            Count::Fixed(_) => Dyn::Fixed(v),
            Count::Seq(Some(1)) => Dyn::Opt(v.pop().map(Box::new)),
            _ => Dyn::Seq(v),
        })
    }

    fn one(&mut self, schema: &Schema, base: Base) -> Result<Dyn, CdrError> {
        Ok(match base {
            Base::Msg(i) => self.msg(schema, i)?,
            Base::Prim(p) => match p {
                Prim::Bool => Dyn::Bool(self.take::<1>()?[0] != 0),
                Prim::Int(1) => Dyn::Int(i8::from_le_bytes(self.take()?) as i64, 1),
                Prim::Int(2) => Dyn::Int(i16::from_le_bytes(self.take()?) as i64, 2),
                Prim::Int(4) => Dyn::Int(i32::from_le_bytes(self.take()?) as i64, 4),
                Prim::Int(_) => Dyn::Int(i64::from_le_bytes(self.take()?), 8),
                Prim::Uint(1) => Dyn::Uint(self.take::<1>()?[0] as u64, 1),
                Prim::Uint(2) => Dyn::Uint(u16::from_le_bytes(self.take()?) as u64, 2),
                Prim::Uint(4) => Dyn::Uint(u32::from_le_bytes(self.take()?) as u64, 4),
                Prim::Uint(_) => Dyn::Uint(u64::from_le_bytes(self.take()?), 8),
                Prim::F32 => Dyn::F32(f32::from_le_bytes(self.take()?)),
                Prim::F64 => Dyn::F64(f64::from_le_bytes(self.take()?)),
                Prim::Str => {
                    let n = self.len()?;
                    let s = &self.b[self.at..self.at + n];
                    self.at += n;
                    let s = s.strip_suffix(&[0]).unwrap_or(s);
                    Dyn::Str(String::from_utf8_lossy(s).into_owned())
                }
            },
        })
    }
}

/// Serialised as its schema says (CDR: the same bytes it was read from).
impl Serialize for Dyn {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Dyn::Bool(b) => s.serialize_bool(*b),
            Dyn::Int(v, 1) => s.serialize_i8(*v as i8),
            Dyn::Int(v, 2) => s.serialize_i16(*v as i16),
            Dyn::Int(v, 4) => s.serialize_i32(*v as i32),
            Dyn::Int(v, _) => s.serialize_i64(*v),
            Dyn::Uint(v, 1) => s.serialize_u8(*v as u8),
            Dyn::Uint(v, 2) => s.serialize_u16(*v as u16),
            Dyn::Uint(v, 4) => s.serialize_u32(*v as u32),
            Dyn::Uint(v, _) => s.serialize_u64(*v),
            Dyn::F32(v) => s.serialize_f32(*v),
            Dyn::F64(v) => s.serialize_f64(*v),
            Dyn::Str(v) => s.serialize_str(v),
            Dyn::Fixed(v) => {
                let mut t = s.serialize_tuple(v.len())?;
                v.iter().try_for_each(|x| t.serialize_element(x))?;
                t.end()
            }
            Dyn::Seq(v) => {
                let mut t = s.serialize_seq(Some(v.len()))?;
                v.iter().try_for_each(|x| t.serialize_element(x))?;
                t.end()
            }
            // the bounded sequence it is (the same CDR bytes as an Option's)
            Dyn::Opt(v) => {
                let mut t = s.serialize_seq(Some(v.is_some() as usize))?;
                v.iter().try_for_each(|x| t.serialize_element(x))?;
                t.end()
            }
            Dyn::Msg(fields) => {
                // field names are the schema's, not 'static: a map keeps them and their order
                use serde::ser::SerializeMap;
                let mut m = s.serialize_map(Some(fields.len()))?;
                for (k, v) in fields {
                    m.serialize_entry(k, v)?;
                }
                m.end()
            }
        }
    }
}

/// A sample type read from a [`Dyn`] (what a field holds is the schema's word: an integer
/// field read as a float converts, as JSON did).
impl<'de> de::Deserializer<'de> for &Dyn {
    type Error = CdrError;

    fn deserialize_any<V: Visitor<'de>>(self, v: V) -> Result<V::Value, CdrError> {
        match self {
            Dyn::Bool(b) => v.visit_bool(*b),
            Dyn::Int(i, _) => v.visit_i64(*i),
            Dyn::Uint(u, _) => v.visit_u64(*u),
            Dyn::F32(x) => v.visit_f32(*x),
            Dyn::F64(x) => v.visit_f64(*x),
            Dyn::Str(s) => v.visit_str(s),
            Dyn::Fixed(a) | Dyn::Seq(a) => v.visit_seq(Elems(a.iter())),
            Dyn::Opt(None) => v.visit_none(),
            Dyn::Opt(Some(x)) => v.visit_some(&**x),
            Dyn::Msg(m) => v.visit_map(Entries {
                it: m.iter(),
                value: None,
            }),
        }
    }

    fn deserialize_option<V: Visitor<'de>>(self, v: V) -> Result<V::Value, CdrError> {
        match self {
            Dyn::Opt(None) => v.visit_none(),
            Dyn::Opt(Some(x)) => v.visit_some(&**x),
            other => v.visit_some(other),
        }
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        unit unit_struct newtype_struct seq tuple tuple_struct map struct enum identifier
        ignored_any
    }
}

struct Elems<'a>(std::slice::Iter<'a, Dyn>);

impl<'de> de::SeqAccess<'de> for Elems<'_> {
    type Error = CdrError;
    fn next_element_seed<T: DeserializeSeed<'de>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, CdrError> {
        self.0.next().map(|v| seed.deserialize(v)).transpose()
    }
}

struct Entries<'a> {
    it: std::slice::Iter<'a, (String, Dyn)>,
    value: Option<&'a Dyn>,
}

impl<'de> de::MapAccess<'de> for Entries<'_> {
    type Error = CdrError;
    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, CdrError> {
        match self.it.next() {
            Some((k, v)) => {
                self.value = Some(v);
                let k: de::value::StrDeserializer<'_, CdrError> = k.as_str().into_deserializer();
                seed.deserialize(k).map(Some)
            }
            None => Ok(None),
        }
    }
    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, CdrError> {
        match self.value.take() {
            Some(v) => seed.deserialize(v),
            None => Err(CdrError("a value without its key".into())),
        }
    }
}

/// A message shown as JSON ([`Dyn`]'s view: an option is the array of none or one it is, or
/// `null` or its value; non-finite numbers are strings) read back by its schema, to be
/// written as CDR again.
pub fn from_json(v: &serde_json::Value, schema: &Schema) -> Result<Dyn, CdrError> {
    json_msg(v, schema, 0)
}

fn json_msg(v: &serde_json::Value, schema: &Schema, i: usize) -> Result<Dyn, CdrError> {
    let mut out = Vec::new();
    for f in &schema.msgs[i] {
        let x = v.get(&f.name).unwrap_or(&serde_json::Value::Null);
        let d = match f.count {
            Count::One => json_one(x, schema, f.base)?,
            Count::Seq(Some(1)) => {
                let one = match x.as_array() {
                    Some(a) if a.len() > 1 => return Err(not_a(&f.name, "at most one")),
                    Some(a) => a.first(),
                    None => Some(x).filter(|x| !x.is_null()),
                };
                let one = one.map(|x| json_one(x, schema, f.base)).transpose()?;
                Dyn::Opt(one.map(Box::new))
            }
            Count::Fixed(_) | Count::Seq(_) => {
                let items = x.as_array().ok_or_else(|| not_a(&f.name, "an array"))?;
                let items = items
                    .iter()
                    .map(|e| json_one(e, schema, f.base))
                    .collect::<Result<Vec<_>, _>>()?;
                match f.count {
                    Count::Fixed(n) if n != items.len() => {
                        return Err(not_a(&f.name, &format!("an array of {n}")))
                    }
                    Count::Fixed(_) => Dyn::Fixed(items),
                    _ => Dyn::Seq(items),
                }
            }
        };
        out.push((f.name.clone(), d));
    }
    Ok(Dyn::Msg(out))
}

fn json_one(x: &serde_json::Value, schema: &Schema, base: Base) -> Result<Dyn, CdrError> {
    let bad = || not_a(&x.to_string(), &format!("a {base:?}"));
    Ok(match base {
        Base::Msg(i) => json_msg(x, schema, i)?,
        Base::Prim(Prim::Bool) => Dyn::Bool(x.as_bool().ok_or_else(bad)?),
        Base::Prim(Prim::Int(n)) => Dyn::Int(x.as_i64().ok_or_else(bad)?, n),
        Base::Prim(Prim::Uint(n)) => Dyn::Uint(x.as_u64().ok_or_else(bad)?, n),
        Base::Prim(Prim::Str) => Dyn::Str(x.as_str().ok_or_else(bad)?.to_string()),
        Base::Prim(p) => {
            let f = match x {
                serde_json::Value::String(s) => super::decode::non_finite(s).ok_or_else(bad)?,
                _ => x.as_f64().ok_or_else(bad)?,
            };
            match p {
                Prim::F32 => Dyn::F32(f as f32),
                _ => Dyn::F64(f),
            }
        }
    })
}

fn not_a(what: &str, want: &str) -> CdrError {
    CdrError(format!("{what}: the schema wants {want}"))
}

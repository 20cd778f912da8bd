//! ROS 2 CDR (little-endian XCDR1, the MCAP message encoding `cdr`), written straight from a
//! sample's serde derive, so that the bytes are the sample's fields in their declared order:
//! each number aligned to its size from the start of the payload, a fixed array its elements
//! only, a sequence (and a string) a `uint32` length first, an `Option` a bounded sequence of
//! at most one element (ROS 2 messages have no optional field), a flattened struct's fields
//! in place. [`super::ros2msg`] walks the same derive to write the schema, so the two cannot
//! disagree. Floats are copied bit for bit (NaN and ±infinity included).

use serde::ser::{self, Serialize};

/// The encapsulation header of little-endian plain CDR.
pub const CDR_LE: [u8; 4] = [0, 1, 0, 0];

/// Why a value could not be written or read as CDR.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct CdrError(pub String);

impl ser::Error for CdrError {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        CdrError(msg.to_string())
    }
}

impl serde::de::Error for CdrError {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        CdrError(msg.to_string())
    }
}

/// Write `v` as one CDR message (header included) into `buf`, cleared first.
pub fn to_cdr<T: Serialize + ?Sized>(v: &T, buf: &mut Vec<u8>) -> Result<(), CdrError> {
    buf.clear();
    buf.extend_from_slice(&CDR_LE);
    v.serialize(&mut Writer(buf))
}

/// The CDR serializer: appends to the message being written.
struct Writer<'a>(&'a mut Vec<u8>);

impl Writer<'_> {
    /// Pad to a multiple of `n` bytes from the payload's start (after the 4-byte header).
    fn align(&mut self, n: usize) {
        let pad = (n - (self.0.len() - CDR_LE.len()) % n) % n;
        self.0.resize(self.0.len() + pad, 0);
    }

    fn put<const N: usize>(&mut self, bytes: [u8; N]) {
        self.align(N);
        self.0.extend_from_slice(&bytes);
    }

    fn len(&mut self, n: usize) -> Result<(), CdrError> {
        let n = u32::try_from(n).map_err(|_| CdrError(format!("{n} elements: at most 2^32")))?;
        self.put(n.to_le_bytes());
        Ok(())
    }
}

fn unsupported<T>(what: &str) -> Result<T, CdrError> {
    Err(CdrError(format!(
        "{what} has no ROS 2 message form (numbers, booleans, strings, arrays, options and structs have)"
    )))
}

macro_rules! put_le {
    ($($m:ident($t:ty)),* $(,)?) => {
        $(fn $m(self, v: $t) -> Result<(), CdrError> {
            self.put(v.to_le_bytes());
            Ok(())
        })*
    };
}

impl ser::Serializer for &mut Writer<'_> {
    type Ok = ();
    type Error = CdrError;
    type SerializeSeq = Self;
    type SerializeTuple = Self;
    type SerializeTupleStruct = Self;
    type SerializeTupleVariant = ser::Impossible<(), CdrError>;
    type SerializeMap = Self;
    type SerializeStruct = Self;
    type SerializeStructVariant = ser::Impossible<(), CdrError>;

    put_le!(
        serialize_i8(i8),
        serialize_i16(i16),
        serialize_i32(i32),
        serialize_i64(i64),
        serialize_u8(u8),
        serialize_u16(u16),
        serialize_u32(u32),
        serialize_u64(u64),
        serialize_f32(f32),
        serialize_f64(f64),
    );

    fn serialize_bool(self, v: bool) -> Result<(), CdrError> {
        self.0.push(v as u8);
        Ok(())
    }
    fn serialize_char(self, _: char) -> Result<(), CdrError> {
        unsupported("a char")
    }
    fn serialize_str(self, v: &str) -> Result<(), CdrError> {
        self.len(v.len() + 1)?;
        self.0.extend_from_slice(v.as_bytes());
        self.0.push(0);
        Ok(())
    }
    fn serialize_bytes(self, v: &[u8]) -> Result<(), CdrError> {
        self.len(v.len())?;
        self.0.extend_from_slice(v);
        Ok(())
    }
    fn serialize_none(self) -> Result<(), CdrError> {
        self.len(0)
    }
    fn serialize_some<T: ?Sized + Serialize>(self, v: &T) -> Result<(), CdrError> {
        self.len(1)?;
        v.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), CdrError> {
        unsupported("a unit value")
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<(), CdrError> {
        unsupported("a unit struct")
    }
    fn serialize_unit_variant(
        self,
        n: &'static str,
        _: u32,
        _: &'static str,
    ) -> Result<(), CdrError> {
        unsupported(&format!("the enum {n}"))
    }
    fn serialize_newtype_struct<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        v: &T,
    ) -> Result<(), CdrError> {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        n: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<(), CdrError> {
        unsupported(&format!("the enum {n}"))
    }
    fn serialize_seq(self, len: Option<usize>) -> Result<Self, CdrError> {
        match len {
            Some(n) => self.len(n).map(|_| self),
            None => unsupported("a sequence of unknown length"),
        }
    }
    fn serialize_tuple(self, _: usize) -> Result<Self, CdrError> {
        Ok(self)
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Self, CdrError> {
        Ok(self)
    }
    fn serialize_tuple_variant(
        self,
        n: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, CdrError> {
        unsupported(&format!("the enum {n}"))
    }
    // a map is a flattened struct (serde writes `#[serde(flatten)]` so): its values in place
    fn serialize_map(self, _: Option<usize>) -> Result<Self, CdrError> {
        Ok(self)
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Self, CdrError> {
        Ok(self)
    }
    fn serialize_struct_variant(
        self,
        n: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, CdrError> {
        unsupported(&format!("the enum {n}"))
    }
}

macro_rules! elements {
    ($($tr:ident::$m:ident),*) => {
        $(impl ser::$tr for &mut Writer<'_> {
            type Ok = ();
            type Error = CdrError;
            fn $m<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), CdrError> {
                v.serialize(&mut **self)
            }
            fn end(self) -> Result<(), CdrError> {
                Ok(())
            }
        })*
    };
}
elements!(
    SerializeSeq::serialize_element,
    SerializeTuple::serialize_element,
    SerializeTupleStruct::serialize_field
);

impl ser::SerializeMap for &mut Writer<'_> {
    type Ok = ();
    type Error = CdrError;
    fn serialize_key<T: ?Sized + Serialize>(&mut self, _: &T) -> Result<(), CdrError> {
        Ok(())
    }
    fn serialize_value<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), CdrError> {
        v.serialize(&mut **self)
    }
    fn end(self) -> Result<(), CdrError> {
        Ok(())
    }
}

impl ser::SerializeStruct for &mut Writer<'_> {
    type Ok = ();
    type Error = CdrError;
    fn serialize_field<T: ?Sized + Serialize>(
        &mut self,
        _: &'static str,
        v: &T,
    ) -> Result<(), CdrError> {
        v.serialize(&mut **self)
    }
    fn end(self) -> Result<(), CdrError> {
        Ok(())
    }
}

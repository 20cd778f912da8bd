//! The `ros2msg` schema of a CDR channel, written by walking an example value through the
//! same serde derive that [`super::cdr`] encodes (`float64[2] theta_rad`, `uint64 seq`, an
//! `Option` as `uint64[<=1]`, a nested struct as a `MSG: pkg/Type` block after a line of
//! `=`), each field with its description as a comment; and the schema read back
//! ([`parse`]), to decode a message without knowing its Rust type.

use super::cdr::CdrError;
use serde::ser::{self, Serialize};
use std::collections::BTreeMap;

/// The line between two message definitions of one schema.
const SEPARATOR: &str =
    "================================================================================";

/// The ROS 2 type name of a wire type name: `flexhil.SensorSample.v7` is
/// `flexhil_v7/msg/SensorSample` (a ROS 2 package name has no dot; the version stays in it).
pub fn type_name(wire_type_name: &str) -> String {
    let mut parts = wire_type_name.split('.');
    let (pkg, name, version) = (parts.next(), parts.next(), parts.next());
    match (pkg, name, version) {
        (Some(p), Some(n), Some(v)) => format!("{p}_{v}/msg/{n}"),
        (Some(p), Some(n), None) => format!("{p}/msg/{n}"),
        _ => format!("flexhil/msg/{wire_type_name}"),
    }
}

/// The `ros2msg` text of `example`'s type (every `Option` of `example` must be `Some`: a
/// `None` does not say what it would hold), its top-level fields commented with
/// `descriptions` (field → text); nested types are named in `schema_name`'s package.
pub fn schema_of<T: Serialize>(
    example: &T,
    schema_name: &str,
    descriptions: &BTreeMap<String, String>,
) -> Result<String, CdrError> {
    let pkg = schema_name
        .split('/')
        .next()
        .unwrap_or("flexhil")
        .to_string();
    let mut ctx = Ctx {
        pkg,
        defs: Vec::new(),
    };
    let root = example.serialize(TypeOf(&mut ctx))?;
    let Some(at) = ctx.defs.iter().position(|(n, _)| *n == root) else {
        return Err(CdrError(format!("a {root} is not a message: a struct is")));
    };
    let (_, fields) = ctx.defs.remove(at);
    let mut text = definition(&fields, descriptions);
    for (name, fields) in &ctx.defs {
        text.push_str(&format!("{SEPARATOR}\nMSG: {name}\n"));
        text.push_str(&definition(fields, &BTreeMap::new()));
    }
    Ok(text)
}

fn definition(fields: &[(String, String)], descriptions: &BTreeMap<String, String>) -> String {
    let mut text = String::new();
    for (name, ty) in fields {
        match descriptions.get(name) {
            Some(d) => {
                let one_line = d.split_whitespace().collect::<Vec<_>>().join(" ");
                text.push_str(&format!("{ty} {name} # {one_line}\n"));
            }
            None => text.push_str(&format!("{ty} {name}\n")),
        }
    }
    text
}

/// A ROS 2 field name: a lower-case letter, then lower-case letters, digits and single
/// underscores, not ending in one.
fn check_field(name: &str) -> Result<(), CdrError> {
    let ok = name.starts_with(|c: char| c.is_ascii_lowercase())
        && name
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        && !name.contains("__")
        && !name.ends_with('_');
    if ok {
        Ok(())
    } else {
        Err(CdrError(format!(
            "field `{name}`: a ROS 2 field name is lower-case letters, digits and single underscores, starting with a letter"
        )))
    }
}

/// The message definitions met so far: `(type name, [(field, type)])`, nested first.
struct Ctx {
    pkg: String,
    defs: Vec<(String, Vec<(String, String)>)>,
}

/// The serializer that answers a value's ROS 2 type (and records its struct definitions).
struct TypeOf<'a>(&'a mut Ctx);

fn no_form<T>(what: &str) -> Result<T, CdrError> {
    Err(CdrError(format!(
        "{what} has no ROS 2 message form (numbers, booleans, strings, arrays, options and structs have)"
    )))
}

macro_rules! prim {
    ($($m:ident($t:ty) = $name:literal),* $(,)?) => {
        $(fn $m(self, _: $t) -> Result<String, CdrError> {
            Ok($name.to_string())
        })*
    };
}

impl<'a> ser::Serializer for TypeOf<'a> {
    type Ok = String;
    type Error = CdrError;
    type SerializeSeq = Elements<'a>;
    type SerializeTuple = Elements<'a>;
    type SerializeTupleStruct = Elements<'a>;
    type SerializeTupleVariant = ser::Impossible<String, CdrError>;
    type SerializeMap = Fields<'a>;
    type SerializeStruct = Fields<'a>;
    type SerializeStructVariant = ser::Impossible<String, CdrError>;

    prim!(
        serialize_bool(bool) = "bool",
        serialize_i8(i8) = "int8",
        serialize_i16(i16) = "int16",
        serialize_i32(i32) = "int32",
        serialize_i64(i64) = "int64",
        serialize_u8(u8) = "uint8",
        serialize_u16(u16) = "uint16",
        serialize_u32(u32) = "uint32",
        serialize_u64(u64) = "uint64",
        serialize_f32(f32) = "float32",
        serialize_f64(f64) = "float64",
        serialize_str(&str) = "string",
        serialize_bytes(&[u8]) = "uint8[]",
    );

    fn serialize_char(self, _: char) -> Result<String, CdrError> {
        no_form("a char")
    }
    fn serialize_none(self) -> Result<String, CdrError> {
        Err(CdrError(
            "an Option is None in the schema's example value: every Option must be Some there"
                .into(),
        ))
    }
    fn serialize_some<T: ?Sized + Serialize>(self, v: &T) -> Result<String, CdrError> {
        let inner = v.serialize(self)?;
        if inner.contains('[') {
            return no_form("an Option of an array");
        }
        Ok(format!("{inner}[<=1]"))
    }
    fn serialize_unit(self) -> Result<String, CdrError> {
        no_form("a unit value")
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<String, CdrError> {
        no_form("a unit struct")
    }
    fn serialize_unit_variant(
        self,
        n: &'static str,
        _: u32,
        _: &'static str,
    ) -> Result<String, CdrError> {
        no_form(&format!("the enum {n}"))
    }
    fn serialize_newtype_struct<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        v: &T,
    ) -> Result<String, CdrError> {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        n: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<String, CdrError> {
        no_form(&format!("the enum {n}"))
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Elements<'a>, CdrError> {
        Ok(Elements::new(self.0, None))
    }
    fn serialize_tuple(self, n: usize) -> Result<Elements<'a>, CdrError> {
        Ok(Elements::new(self.0, Some(n)))
    }
    fn serialize_tuple_struct(self, _: &'static str, n: usize) -> Result<Elements<'a>, CdrError> {
        Ok(Elements::new(self.0, Some(n)))
    }
    fn serialize_tuple_variant(
        self,
        n: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, CdrError> {
        no_form(&format!("the enum {n}"))
    }
    // a flattened struct: its fields are the message's own (it has no name to nest under)
    fn serialize_map(self, _: Option<usize>) -> Result<Fields<'a>, CdrError> {
        Ok(Fields::new(self.0, "Message"))
    }
    fn serialize_struct(self, n: &'static str, _: usize) -> Result<Fields<'a>, CdrError> {
        Ok(Fields::new(self.0, n))
    }
    fn serialize_struct_variant(
        self,
        n: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, CdrError> {
        no_form(&format!("the enum {n}"))
    }
}

/// The elements of an array: one type for all; `fixed` its length when it has one.
struct Elements<'a> {
    ctx: &'a mut Ctx,
    fixed: Option<usize>,
    ty: Option<String>,
}

impl<'a> Elements<'a> {
    fn new(ctx: &'a mut Ctx, fixed: Option<usize>) -> Self {
        Elements {
            ctx,
            fixed,
            ty: None,
        }
    }

    fn element<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), CdrError> {
        let ty = v.serialize(TypeOf(self.ctx))?;
        if ty.contains('[') {
            return no_form("an array of arrays");
        }
        match &self.ty {
            Some(t) if *t != ty => no_form(&format!("an array of both {t} and {ty}")),
            _ => {
                self.ty = Some(ty);
                Ok(())
            }
        }
    }

    fn finish(self) -> Result<String, CdrError> {
        let Some(ty) = self.ty else {
            return Err(CdrError(
                "an empty array in the schema's example value: its element type is not known"
                    .into(),
            ));
        };
        Ok(match self.fixed {
            Some(n) => format!("{ty}[{n}]"),
            None => format!("{ty}[]"),
        })
    }
}

macro_rules! elements {
    ($($tr:ident::$m:ident),*) => {
        $(impl ser::$tr for Elements<'_> {
            type Ok = String;
            type Error = CdrError;
            fn $m<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), CdrError> {
                self.element(v)
            }
            fn end(self) -> Result<String, CdrError> {
                self.finish()
            }
        })*
    };
}
elements!(
    SerializeSeq::serialize_element,
    SerializeTuple::serialize_element,
    SerializeTupleStruct::serialize_field
);

/// The fields of a struct (or of a flattened one, a map to serde), in order.
struct Fields<'a> {
    ctx: &'a mut Ctx,
    name: &'static str,
    fields: Vec<(String, String)>,
    key: Option<String>,
}

impl<'a> Fields<'a> {
    fn new(ctx: &'a mut Ctx, name: &'static str) -> Self {
        Fields {
            ctx,
            name,
            fields: Vec::new(),
            key: None,
        }
    }

    fn field<T: ?Sized + Serialize>(&mut self, name: &str, v: &T) -> Result<(), CdrError> {
        check_field(name)?;
        let ty = v.serialize(TypeOf(self.ctx))?;
        self.fields.push((name.to_string(), ty));
        Ok(())
    }

    fn finish(self) -> Result<String, CdrError> {
        let name = format!("{}/{}", self.ctx.pkg, self.name);
        if !self.ctx.defs.iter().any(|(n, _)| *n == name) {
            self.ctx.defs.push((name.clone(), self.fields));
        }
        Ok(name)
    }
}

impl ser::SerializeStruct for Fields<'_> {
    type Ok = String;
    type Error = CdrError;
    fn serialize_field<T: ?Sized + Serialize>(
        &mut self,
        k: &'static str,
        v: &T,
    ) -> Result<(), CdrError> {
        self.field(k, v)
    }
    fn end(self) -> Result<String, CdrError> {
        self.finish()
    }
}

impl ser::SerializeMap for Fields<'_> {
    type Ok = String;
    type Error = CdrError;
    fn serialize_key<T: ?Sized + Serialize>(&mut self, k: &T) -> Result<(), CdrError> {
        // a key is a field name: a string (serde_json's own key serializer says so)
        let key = serde_json::to_value(k).map_err(|e| CdrError(e.to_string()))?;
        match key {
            serde_json::Value::String(s) => {
                self.key = Some(s);
                Ok(())
            }
            other => Err(CdrError(format!("a map key {other} is no field name"))),
        }
    }
    fn serialize_value<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), CdrError> {
        let key = self.key.take().unwrap_or_default();
        self.field(&key, v)
    }
    fn end(self) -> Result<String, CdrError> {
        self.finish()
    }
}

/// A primitive type of a message definition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Prim {
    /// `bool`.
    Bool,
    /// `int8` … `int64`: its size, bytes.
    Int(u8),
    /// `uint8` (and `byte`, `char`) … `uint64`: its size, bytes.
    Uint(u8),
    /// `float32`.
    F32,
    /// `float64`.
    F64,
    /// `string` (bounded or not).
    Str,
}

/// The type of a field: a primitive or a nested message (its index in [`Schema::msgs`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Base {
    /// A primitive.
    Prim(Prim),
    /// A nested message.
    Msg(usize),
}

/// How many of its base a field holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Count {
    /// One.
    One,
    /// A fixed array of `n` (no length written).
    Fixed(usize),
    /// A sequence (a length first); `Some(1)`: bounded to one, an optional value.
    Seq(Option<usize>),
}

/// A field of a message definition.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Field {
    /// Its name.
    pub name: String,
    /// Its type.
    pub base: Base,
    /// How many.
    pub count: Count,
}

/// A schema read back: its messages, the top-level first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Schema {
    /// Each message's fields, the top-level one at 0.
    pub msgs: Vec<Vec<Field>>,
}

/// Read a `ros2msg` schema (comments, constants and default values skipped).
pub fn parse(text: &str) -> Result<Schema, CdrError> {
    let mut names: Vec<String> = vec![String::new()];
    let mut bodies: Vec<Vec<(String, String)>> = vec![Vec::new()];
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.starts_with("===") {
            names.push(String::new());
            bodies.push(Vec::new());
        } else if let Some(name) = line.strip_prefix("MSG:") {
            *names.last_mut().expect("one at least") = name.trim().to_string();
        } else if !line.is_empty() {
            let mut words = line.split_whitespace();
            let (Some(ty), Some(name)) = (words.next(), words.next()) else {
                return Err(CdrError(format!("schema line `{line}`: a type and a name")));
            };
            // a constant (`NAME=value`) is no field; a bound (`[<=1]`) is in the type
            if !name.contains('=') {
                bodies
                    .last_mut()
                    .expect("one at least")
                    .push((ty.into(), name.into()));
            }
        }
    }
    let short: Vec<String> = names.iter().map(|n| short_name(n)).collect();
    let msgs = bodies
        .iter()
        .map(|fields| {
            fields
                .iter()
                .map(|(ty, name)| field(ty, name, &short))
                .collect()
        })
        .collect::<Result<_, _>>()?;
    let schema = Schema { msgs };
    for i in 0..schema.msgs.len() {
        if holds_itself(&schema, i, &mut vec![i]) {
            return Err(CdrError(format!(
                "schema message `{}` holds itself: no message can",
                names[i]
            )));
        }
    }
    Ok(schema)
}

/// Whether message `i` holds, through its fields, one of `path` (a damaged or hostile schema:
/// reading it would never end).
fn holds_itself(schema: &Schema, i: usize, path: &mut Vec<usize>) -> bool {
    for f in &schema.msgs[i] {
        if let Base::Msg(j) = f.base {
            if path.contains(&j) {
                return true;
            }
            path.push(j);
            let found = holds_itself(schema, j, path);
            path.pop();
            if found {
                return true;
            }
        }
    }
    false
}

/// `pkg/msg/Type` and `pkg/Type` as `pkg/Type`.
fn short_name(name: &str) -> String {
    let parts: Vec<&str> = name.split('/').collect();
    match parts.as_slice() {
        [pkg, .., ty] => format!("{pkg}/{ty}"),
        _ => name.to_string(),
    }
}

fn field(ty: &str, name: &str, msgs: &[String]) -> Result<Field, CdrError> {
    let (base, count) = match ty.split_once('[') {
        None => (ty, Count::One),
        Some((b, rest)) => {
            let n = rest.trim_end_matches(']');
            let count = if n.is_empty() {
                Count::Seq(None)
            } else if let Some(bound) = n.strip_prefix("<=") {
                Count::Seq(Some(bound.parse().map_err(|_| bad_type(ty))?))
            } else {
                Count::Fixed(n.parse().map_err(|_| bad_type(ty))?)
            };
            (b, count)
        }
    };
    let base = match prim(base) {
        Some(p) => Base::Prim(p),
        None => {
            let full = if base.contains('/') {
                short_name(base)
            } else {
                format!("{}/{base}", msgs[0].split('/').next().unwrap_or(""))
            };
            let at = msgs.iter().skip(1).position(|m| *m == full);
            Base::Msg(at.map(|i| i + 1).ok_or_else(|| bad_type(ty))?)
        }
    };
    Ok(Field {
        name: name.to_string(),
        base,
        count,
    })
}

fn prim(ty: &str) -> Option<Prim> {
    Some(match ty {
        "bool" => Prim::Bool,
        "int8" => Prim::Int(1),
        "int16" => Prim::Int(2),
        "int32" => Prim::Int(4),
        "int64" => Prim::Int(8),
        "uint8" | "byte" | "char" => Prim::Uint(1),
        "uint16" => Prim::Uint(2),
        "uint32" => Prim::Uint(4),
        "uint64" => Prim::Uint(8),
        "float32" => Prim::F32,
        "float64" => Prim::F64,
        s if s == "string" || s.starts_with("string<=") => Prim::Str,
        _ => return None,
    })
}

fn bad_type(ty: &str) -> CdrError {
    CdrError(format!(
        "schema type `{ty}`: not a primitive, an array of one, or a message of the schema"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::cdr::to_cdr;
    use crate::recording::dynamic::{read, Dyn};

    #[derive(serde::Serialize)]
    struct Inner {
        a_m: [f32; 3],
    }

    #[derive(serde::Serialize)]
    struct Outer {
        flag: bool,
        x: f64,
        inner: Inner,
        name: String,
        many: Vec<u16>,
        maybe: Option<i32>,
    }

    fn example() -> Outer {
        Outer {
            flag: true,
            x: -2.5,
            inner: Inner {
                a_m: [1.0, 2.0, 3.0],
            },
            name: "SafeAction".into(),
            many: vec![7, 8],
            maybe: Some(-3),
        }
    }

    /// A nested struct is a `MSG:` block of its own; the bytes of every kind of field read
    /// back by the schema alone, each aligned from the payload's start (a bool then a float64
    /// leaves 7 bytes of padding).
    #[test]
    fn a_nested_message_its_schema_and_its_bytes_agree() {
        let desc = BTreeMap::from([("x".to_string(), "a length,\n m".to_string())]);
        let text = schema_of(&example(), "pkg_v1/msg/Outer", &desc).unwrap();
        assert!(
            text.starts_with("bool flag\nfloat64 x # a length, m\npkg_v1/Inner inner\n"),
            "{text}"
        );
        assert!(
            text.contains("string name\nuint16[] many\nint32[<=1] maybe\n"),
            "{text}"
        );
        assert!(
            text.contains(&format!("{SEPARATOR}\nMSG: pkg_v1/Inner\nfloat32[3] a_m\n")),
            "{text}"
        );
        let schema = parse(&text).unwrap();
        let mut buf = Vec::new();
        to_cdr(&example(), &mut buf).unwrap();
        assert_eq!(&buf[4..13], &[1, 0, 0, 0, 0, 0, 0, 0, 0]);
        let Dyn::Msg(fields) = read(&buf, &schema).unwrap() else {
            panic!("not a message")
        };
        assert_eq!(fields[1].1, Dyn::F64(-2.5));
        assert_eq!(
            fields[2].1,
            Dyn::Msg(vec![(
                "a_m".into(),
                Dyn::Fixed(vec![Dyn::F32(1.0), Dyn::F32(2.0), Dyn::F32(3.0)])
            )])
        );
        assert_eq!(fields[3].1, Dyn::Str("SafeAction".into()));
        assert_eq!(
            fields[4].1,
            Dyn::Seq(vec![Dyn::Uint(7, 2), Dyn::Uint(8, 2)])
        );
        assert_eq!(fields[5].1, Dyn::Opt(Some(Box::new(Dyn::Int(-3, 4)))));
        // cut short: an error naming where it ends, never a panic
        let e = read(&buf[..buf.len() - 3], &schema)
            .unwrap_err()
            .to_string();
        assert!(e.contains("ends at byte"), "{e}");
    }

    /// What has no ROS 2 form is refused, naming it and what is allowed.
    #[test]
    fn a_none_example_a_bad_field_name_and_an_enum_are_refused_by_name() {
        let mut none = example();
        none.maybe = None;
        let e = schema_of(&none, "p/msg/O", &BTreeMap::new())
            .unwrap_err()
            .to_string();
        assert!(e.contains("every Option must be Some"), "{e}");
        #[derive(serde::Serialize)]
        struct Bad {
            #[serde(rename = "Theta")]
            theta: f64,
        }
        let e = schema_of(&Bad { theta: 0.0 }, "p/msg/B", &BTreeMap::new())
            .unwrap_err()
            .to_string();
        assert!(e.contains("`Theta`") && e.contains("lower-case"), "{e}");
        #[derive(serde::Serialize)]
        enum Mode {
            On,
        }
        #[derive(serde::Serialize)]
        struct WithEnum {
            mode: Mode,
        }
        let e = schema_of(&WithEnum { mode: Mode::On }, "p/msg/E", &BTreeMap::new())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("the enum Mode") && e.contains("numbers, booleans"),
            "{e}"
        );
        assert_eq!(
            type_name("flexhil.SensorSample.v3"),
            "flexhil_v3/msg/SensorSample"
        );
    }
}

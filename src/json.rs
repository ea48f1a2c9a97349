//! JSON with non-finite numbers. JSON has no NaN or infinity: serde_json writes a
//! non-finite number as `null`, so a reader must take `null` where a number is expected as
//! non-finite (NaN) again, or the tool could not read what it wrote. An optional value that
//! is `null` stays absent.
//!
//! [`from_json`] and [`from_value`] name the field a complaint is about (`trajectory.t` is
//! missing, `trajectory.t[3]` is a string). A layer of its own, below every reader: saved
//! solutions ([`report::read`](crate::report::read)) and shard files
//! ([`sweep::shard`](crate::sweep::shard)) both read through it.

use serde::de::{self, DeserializeOwned, DeserializeSeed, Visitor};
use serde_json::Value;
use std::cell::RefCell;

/// Why a JSON text is not the expected object, with its place when serde_json knows one.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReadError {
    /// What is wrong, in serde's words (`is missing` for a missing field).
    pub message: String,
    /// Line and column, where known.
    pub place: Option<(usize, usize)>,
    /// The path of the value the complaint is about (`trajectory.t`, `trajectory.t[3]`), where
    /// known: a missing field is named with its object's path.
    pub field: Option<String>,
}

/// The message of a missing field, after its name.
const MISSING: &str = "is missing";

impl std::fmt::Display for ReadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some((l, c)) = self.place {
            write!(f, "{l}:{c}: ")?;
        }
        match &self.field {
            Some(field) if self.message == MISSING => write!(f, "`{field}` {MISSING}"),
            Some(field) => write!(f, "`{field}`: {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}

impl std::error::Error for ReadError {}

impl ReadError {
    fn new(e: &serde_json::Error, placed: bool) -> ReadError {
        let text = e.to_string();
        let message = match text.rfind(" at line ") {
            Some(i) if e.line() > 0 => text[..i].to_string(),
            _ => text,
        };
        ReadError {
            message,
            place: (placed && e.line() > 0).then(|| (e.line(), e.column())),
            field: None,
        }
    }

    /// Names the field: `path` is where the failing value sits ("" for the whole document);
    /// serde's "missing field `x`" becomes `path.x` [`MISSING`].
    fn at(mut self, path: Option<String>) -> ReadError {
        let path = path.unwrap_or_default();
        let missing = self
            .message
            .strip_prefix("missing field `")
            .and_then(|m| m.strip_suffix('`'))
            .map(str::to_string);
        self.field = match missing {
            Some(name) => {
                self.message = MISSING.to_string();
                Some(join(&path, &name))
            }
            None => (!path.is_empty()).then_some(path),
        };
        self
    }
}

/// `path.key`, or `key` at the top.
fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

/// Parses `text` as a `T` written by this tool, `null` read as NaN where an `f64` is
/// expected; an error names the field it is about ([`ReadError::field`]).
pub fn from_json<T: DeserializeOwned>(text: &str) -> Result<T, ReadError> {
    let direct = match serde_json::from_str::<T>(text) {
        Ok(v) => return Ok(v),
        Err(e) => e,
    };
    if !direct.is_data() {
        return Err(ReadError::new(&direct, true));
    }
    let value: Value = serde_json::from_str(text).map_err(|e| ReadError::new(&e, true))?;
    let failed = RefCell::new(None);
    let read = T::deserialize(Nullable(value, Trail::root(&failed)));
    read.map_err(|e| {
        // The same complaint as the direct parse has its place from there.
        let placed = ReadError::new(&direct, true);
        let mine = ReadError::new(&e, false);
        let found = if placed.message == mine.message {
            placed
        } else {
            mine
        };
        found.at(failed.take())
    })
}

/// Deserialises a parsed JSON `value` as a `T` written by this tool, `null` read as NaN where
/// an `f64` is expected (as [`from_json`], without naming the field).
pub fn from_value<T: DeserializeOwned>(value: Value) -> Result<T, ReadError> {
    T::deserialize(Nullable(value, Trail::off())).map_err(|e| ReadError::new(&e, false))
}

/// Where a value sits in the document (`trajectory.t[3]`) while [`from_json`] reads it, and
/// the cell that keeps the path of the innermost value that failed (the first one recorded:
/// an error is recorded on its way out, innermost first). Off: no paths are built.
#[derive(Clone)]
struct Trail<'t> {
    failed: Option<&'t RefCell<Option<String>>>,
    path: String,
}

impl<'t> Trail<'t> {
    fn off() -> Trail<'t> {
        Trail {
            failed: None,
            path: String::new(),
        }
    }

    fn root(failed: &'t RefCell<Option<String>>) -> Trail<'t> {
        Trail {
            failed: Some(failed),
            path: String::new(),
        }
    }

    fn key(&self, key: &str) -> Trail<'t> {
        match self.failed {
            None => Trail::off(),
            Some(_) => Trail {
                failed: self.failed,
                path: join(&self.path, key),
            },
        }
    }

    fn index(&self, i: usize) -> Trail<'t> {
        match self.failed {
            None => Trail::off(),
            Some(_) => Trail {
                failed: self.failed,
                path: format!("{}[{i}]", self.path),
            },
        }
    }

    /// Records this place as where the document failed, unless a deeper one was.
    fn record(&self) {
        if let Some(cell) = self.failed {
            let mut at = cell.borrow_mut();
            if at.is_none() {
                *at = Some(self.path.clone());
            }
        }
    }
}

/// A JSON value that deserialises `null` as NaN where a float is asked for, and its place.
struct Nullable<'t>(Value, Trail<'t>);

impl<'de> de::Deserializer<'de> for Nullable<'_> {
    type Error = serde_json::Error;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Self::Error> {
        match self.0 {
            Value::Array(items) => visitor.visit_seq(Items {
                items: items.into_iter(),
                next: 0,
                trail: self.1,
            }),
            Value::Object(map) => visitor.visit_map(Entries {
                entries: map.into_iter(),
                value: None,
                trail: self.1,
            }),
            other => other.deserialize_any(visitor),
        }
    }

    fn deserialize_f64<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Self::Error> {
        match self.0 {
            Value::Null => visitor.visit_f64(f64::NAN),
            other => other.deserialize_f64(visitor),
        }
    }

    fn deserialize_f32<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Self::Error> {
        match self.0 {
            Value::Null => visitor.visit_f32(f32::NAN),
            other => other.deserialize_f32(visitor),
        }
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Self::Error> {
        match self.0 {
            Value::Null => visitor.visit_none(),
            other => visitor.visit_some(Nullable(other, self.1)),
        }
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        visitor: V,
    ) -> Result<V::Value, Self::Error> {
        visitor.visit_newtype_struct(self)
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        name: &'static str,
        variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, Self::Error> {
        match self.0 {
            Value::String(variant) => visitor.visit_enum(Variant {
                variant,
                value: None,
                trail: self.1,
            }),
            Value::Object(map) if map.len() == 1 => match map.into_iter().next() {
                Some((variant, value)) => visitor.visit_enum(Variant {
                    variant,
                    value: Some(value),
                    trail: self.1,
                }),
                None => Err(de::Error::custom("an enum needs one variant")),
            },
            other => other.deserialize_enum(name, variants, visitor),
        }
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 char str string bytes byte_buf unit
        unit_struct seq tuple tuple_struct map struct identifier ignored_any
    }
}

struct Items<'t> {
    items: std::vec::IntoIter<Value>,
    next: usize,
    trail: Trail<'t>,
}

impl<'de> de::SeqAccess<'de> for Items<'_> {
    type Error = serde_json::Error;

    fn next_element_seed<T: DeserializeSeed<'de>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, Self::Error> {
        let Some(value) = self.items.next() else {
            return Ok(None);
        };
        let trail = self.trail.index(self.next);
        self.next += 1;
        let place = trail.clone();
        seed.deserialize(Nullable(value, trail))
            .map(Some)
            .inspect_err(|_| place.record())
    }

    fn size_hint(&self) -> Option<usize> {
        Some(self.items.len())
    }
}

struct Entries<'t> {
    entries: serde_json::map::IntoIter,
    value: Option<(Value, Trail<'t>)>,
    trail: Trail<'t>,
}

impl<'de> de::MapAccess<'de> for Entries<'_> {
    type Error = serde_json::Error;

    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, Self::Error> {
        match self.entries.next() {
            Some((key, value)) => {
                let trail = self.trail.key(&key);
                let read = seed.deserialize(Value::String(key));
                if read.is_err() {
                    trail.record();
                }
                self.value = Some((value, trail));
                read.map(Some)
            }
            None => Ok(None),
        }
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(
        &mut self,
        seed: V,
    ) -> Result<V::Value, Self::Error> {
        let (value, trail) = self
            .value
            .take()
            .unwrap_or_else(|| (Value::Null, self.trail.clone()));
        let place = trail.clone();
        seed.deserialize(Nullable(value, trail))
            .inspect_err(|_| place.record())
    }
}

struct Variant<'t> {
    variant: String,
    value: Option<Value>,
    trail: Trail<'t>,
}

impl<'de, 't> de::EnumAccess<'de> for Variant<'t> {
    type Error = serde_json::Error;
    type Variant = Nullable<'t>;

    fn variant_seed<V: DeserializeSeed<'de>>(
        self,
        seed: V,
    ) -> Result<(V::Value, Nullable<'t>), Self::Error> {
        let trail = self.trail.key(&self.variant);
        let variant = seed.deserialize(Value::String(self.variant))?;
        Ok((variant, Nullable(self.value.unwrap_or(Value::Null), trail)))
    }
}

impl<'de> de::VariantAccess<'de> for Nullable<'_> {
    type Error = serde_json::Error;

    fn unit_variant(self) -> Result<(), Self::Error> {
        match self.0 {
            Value::Null => Ok(()),
            other => Err(de::Error::invalid_type(
                unexpected(&other),
                &"a unit variant",
            )),
        }
    }

    fn newtype_variant_seed<T: DeserializeSeed<'de>>(
        self,
        seed: T,
    ) -> Result<T::Value, Self::Error> {
        let place = self.1.clone();
        seed.deserialize(self).inspect_err(|_| place.record())
    }

    fn tuple_variant<V: Visitor<'de>>(
        self,
        _len: usize,
        visitor: V,
    ) -> Result<V::Value, Self::Error> {
        let place = self.1.clone();
        de::Deserializer::deserialize_any(self, visitor).inspect_err(|_| place.record())
    }

    fn struct_variant<V: Visitor<'de>>(
        self,
        _fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, Self::Error> {
        let place = self.1.clone();
        de::Deserializer::deserialize_any(self, visitor).inspect_err(|_| place.record())
    }
}

fn unexpected(v: &Value) -> de::Unexpected<'_> {
    match v {
        Value::Bool(b) => de::Unexpected::Bool(*b),
        Value::String(s) => de::Unexpected::Str(s),
        Value::Array(_) => de::Unexpected::Seq,
        Value::Object(_) => de::Unexpected::Map,
        _ => de::Unexpected::Other("a number or null"),
    }
}

/// Deserialises node series whose values may be `null` (non-finite when written) as NaN:
/// for maps read through serde's buffering (`flatten`), where a `null` is no longer told
/// apart from a missing number otherwise.
pub fn nan_series<'de, D: de::Deserializer<'de>>(
    d: D,
) -> Result<indexmap::IndexMap<String, Vec<f64>>, D::Error> {
    let raw: indexmap::IndexMap<String, Vec<Option<f64>>> = serde::Deserialize::deserialize(d)?;
    Ok(raw
        .into_iter()
        .map(|(k, v)| (k, v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect()))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    struct Sample {
        x: f64,
        xs: Vec<f64>,
        maybe: Option<f64>,
        named: indexmap::IndexMap<String, Vec<f64>>,
        kind: Kind,
    }

    #[derive(Debug, PartialEq, serde::Deserialize)]
    #[serde(rename_all = "snake_case")]
    enum Kind {
        Plain,
        Measured { value: f64 },
    }

    #[test]
    fn null_reads_as_nan_where_a_number_is_expected_and_as_none_where_optional() {
        let s: Sample = from_json(
            r#"{"x": null, "xs": [1, null], "maybe": null, "named": {"a": [null]}, "kind": {"measured": {"value": null}}}"#,
        )
        .unwrap();
        assert!(s.x.is_nan() && s.xs[0] == 1.0 && s.xs[1].is_nan());
        assert_eq!(s.maybe, None);
        assert!(s.named["a"][0].is_nan());
        assert!(matches!(s.kind, Kind::Measured { value } if value.is_nan()));
        let s: Sample =
            from_json(r#"{"x": 1, "xs": [], "maybe": 2, "named": {}, "kind": "plain"}"#).unwrap();
        assert_eq!((s.x, s.maybe, s.kind), (1.0, Some(2.0), Kind::Plain));
    }

    #[test]
    fn other_errors_keep_their_words_and_place() {
        let e = from_json::<Sample>("{\n\"x\": \"one\"}").unwrap_err();
        assert_eq!(e.place, Some((2, 10)), "{e}");
        assert!(e.message.starts_with("invalid type: string \"one\""), "{e}");
        let e = from_json::<Sample>("{\"x\": null, \"xs\": [true]}").unwrap_err();
        assert!(e.message.starts_with("invalid type: boolean `true`"), "{e}");
        assert!(from_json::<Sample>("{").unwrap_err().place.is_some());
    }

    #[test]
    fn an_error_names_its_field_by_its_path() {
        let e = from_json::<Sample>(
            r#"{"x": 1, "xs": [1, "two"], "maybe": null, "named": {}, "kind": "plain"}"#,
        )
        .unwrap_err();
        assert_eq!(e.field.as_deref(), Some("xs[1]"), "{e}");
        assert!(
            e.to_string().contains("`xs[1]`: invalid type: string"),
            "{e}"
        );
        let e = from_json::<Sample>(
            r#"{"x": null, "xs": [], "named": {"a": [null]}, "kind": {"measured": {}}}"#,
        )
        .unwrap_err();
        assert_eq!(e.field.as_deref(), Some("kind.measured.value"), "{e}");
        assert!(
            e.to_string().ends_with("`kind.measured.value` is missing"),
            "{e}"
        );
        let e = from_json::<Sample>(r#"{"xs": [], "named": {}, "kind": "plain"}"#).unwrap_err();
        assert!(e.to_string().ends_with("`x` is missing"), "{e}");
        // Without the path, as before.
        let e = from_value::<Sample>(serde_json::json!({"xs": []})).unwrap_err();
        assert_eq!((e.field, e.message.as_str()), (None, "missing field `x`"));
    }
}

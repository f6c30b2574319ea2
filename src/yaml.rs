//! YAML reading and writing for the whole crate, over `serde-saphyr`.
//!
//! Owns: the parser options every YAML text here is read with ([`from_str`]),
//! our error type ([`Error`]: the path inside the document, the parser's
//! message, line and column), a small untyped value tree ([`Value`], [`Map`])
//! for the code that walks documents whose shape is not a Rust type (params
//! files, bag metadata, QoS strings, calibration paths on a machine file), and
//! writing such a tree back as block YAML ([`to_string`]).
//!
//! Scalars are typed as YAML 1.2 core schema, as `serde_yaml` 0.9 typed them
//! before this module existed: only `true`/`false` (any case form the schema
//! lists) are booleans (`yes`/`on` stay strings), digits with a redundant
//! leading zero (`010`) and underscores (`1_000`) stay strings, only lowercase
//! radix prefixes (`0x1F`) are integers, `.inf`/`.nan` are floats, `1` is an
//! integer and `1.0` a float, and a quoted scalar is always a string. Merge
//! keys (`<<`) are ordinary keys; application tags (`!foo 3`) are dropped and
//! the value kept; duplicate keys are errors. A plain null written for a
//! string field reads as its text (`name: ~` is `"~"`).
//!
//! Bounds: a document is read into at most [`MAX_NODES`] nodes and
//! [`MAX_SCALAR_BYTES`] of scalar text, aliases expanded (the parser's budget), so an
//! alias bomb of a few hundred bytes ends in an error after ≈ 10 MB and 20 ms
//! (the parser's defaults, 250 000 nodes and 64 MiB, let 8 KB of text hold 70 MB);
//! nesting is at most 64 deep.
//!
//! Must not: read or write files, or know any document layout: the callers
//! own their layouts and wrap [`Error`] with the file it came from.

use std::fmt;

use serde::de::{self, DeserializeOwned, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::ser::{SerializeMap, SerializeSeq, Serializer};
use serde::{Deserialize, Serialize};
use serde_saphyr::options::{MergeKeyPolicy, NonFiniteFloatPolicy};

/// Most nodes (scalars, sequences, mappings) one document may hold, aliases
/// expanded: ≈ 90 times the largest file we ship (the fine paper rig, 542 nodes).
pub const MAX_NODES: usize = 50_000;

/// Most bytes of scalar text one document may hold, aliases expanded.
pub const MAX_SCALAR_BYTES: usize = 4 << 20;

/// The reader's options: YAML 1.2 core typing as `serde_yaml` 0.9 had it (see the
/// module doc), within the budget of [`MAX_NODES`] and [`MAX_SCALAR_BYTES`].
fn options() -> serde_saphyr::Options {
    serde_saphyr::options! {
        budget: serde_saphyr::budget! {
            max_nodes: MAX_NODES,
            max_total_scalar_bytes: MAX_SCALAR_BYTES,
        },
        strict_booleans: true,
        leading_zero_numbers_as_strings: true,
        allow_numeric_underscores: false,
        lowercase_radix_prefixes_only: true,
        non_finite_float_policy: NonFiniteFloatPolicy::PassThrough,
        null_as_string: true,
        merge_keys: MergeKeyPolicy::AsOrdinary,
        with_snippet: false,
    }
}

/// A YAML text that does not parse, or does not fit the type it is read as.
///
/// Displays as `path: message at line L column C`, each part present when known
/// (`shafts[0].elements[1]: missing field `length_mm` at line 12 column 7`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Error {
    path: Option<String>,
    message: String,
    line: Option<u64>,
    column: Option<u64>,
}

impl Error {
    fn from_parser(e: &serde_saphyr::Error, path: Option<String>) -> Self {
        // The user-facing wording (the default one gives advice on parser options).
        let text = e.render_with_formatter(&serde_saphyr::UserMessageFormatter);
        let location = e.location().map(|l| (l.line(), l.column()));
        let message = match location {
            Some((line, column)) => text
                .strip_suffix(&format!(" at line {line}, column {column}"))
                .map_or_else(|| text.clone(), str::to_string),
            None => text,
        };
        // The path of an unknown field ends in that field, which the message names
        // already, and a key not yet read shows as `?`: keep the mapping's path,
        // as serde_yaml wrote it.
        let path = path.map(|p| {
            let last = p.rsplit('.').next().unwrap_or_default();
            if last == "?" || message.starts_with(&format!("unknown field `{last}`")) {
                p[..p.len() - last.len()].trim_end_matches('.').to_string()
            } else {
                p
            }
        });
        Self {
            path: path.filter(|p| !p.is_empty() && p != "."),
            message,
            line: location.map(|l| l.0),
            column: location.map(|l| l.1),
        }
    }

    /// The message with the offending scalar of `text` echoed where the parser
    /// rejected a value (`invalid floating point (found `80mm`)`): the location
    /// points at it, the message alone does not say what was written.
    fn echoing_value(mut self, text: &str) -> Self {
        let (Some(line), Some(column)) = (self.line, self.column) else {
            return self;
        };
        if !self.message.starts_with("invalid") {
            return self;
        }
        let Some(source) = text.lines().nth(line.saturating_sub(1) as usize) else {
            return self;
        };
        let rest: String = source
            .chars()
            .skip(column.saturating_sub(1) as usize)
            .collect();
        let token = rest
            .split([',', '}', ']', '#', '\n'])
            .next()
            .unwrap_or_default()
            .trim();
        if !token.is_empty() {
            self.message = format!("{} (found `{token}`)", self.message);
        }
        self
    }

    /// Where in the document (`gear_sets[0].stiffness`), when below the top.
    pub fn path(&self) -> Option<&str> {
        self.path.as_deref()
    }

    /// The parser's message, without path and location.
    pub fn message(&self) -> &str {
        &self.message
    }

    /// 1-based line of the offending text, when known.
    pub fn line(&self) -> Option<u64> {
        self.line
    }

    /// 1-based column of the offending text, when known.
    pub fn column(&self) -> Option<u64> {
        self.column
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(path) = &self.path {
            write!(f, "{path}: ")?;
        }
        f.write_str(&self.message)?;
        match (self.line, self.column) {
            (Some(line), Some(column)) => write!(f, " at line {line} column {column}"),
            (Some(line), None) => write!(f, " at line {line}"),
            _ => Ok(()),
        }
    }
}

impl std::error::Error for Error {}

/// Reads one YAML document as `T` (a derived struct, or [`Value`]).
pub fn from_str<T: DeserializeOwned>(text: &str) -> Result<T, Error> {
    let mut path = None;
    serde_saphyr::with_deserializer_from_str_with_options(text, options(), |de| {
        serde_path_to_error::deserialize(de).map_err(|e| {
            path = Some(e.path().to_string());
            e.into_inner()
        })
    })
    .map_err(|e| Error::from_parser(&e, path).echoing_value(text))
}

/// Block YAML of `value` (ending in a newline), keys in their order; strings
/// that would read back as another type are quoted.
pub fn to_string(value: &Value) -> Result<String, Error> {
    serde_saphyr::to_string(value).map_err(|e| Error {
        path: None,
        message: e.to_string(),
        line: None,
        column: None,
    })
}

/// A YAML node of no particular Rust type.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Value {
    /// `null`, `~` or nothing.
    #[default]
    Null,
    /// `true` / `false`.
    Bool(bool),
    /// An integer (any value `i64` or `u64` holds, and beyond).
    Int(i128),
    /// A float (`1.0`, `2.1e11`, `.inf`, `.nan`).
    Float(f64),
    /// A string, quoted or not.
    String(String),
    /// A sequence.
    Seq(Vec<Value>),
    /// A mapping, in document order.
    Map(Map),
}

/// A YAML mapping that keeps its keys in insertion (document) order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Map(Vec<(Value, Value)>);

impl Map {
    /// An empty mapping.
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets `key` to `value`: in place when the key is present, else at the end.
    pub fn insert(&mut self, key: impl Into<Value>, value: impl Into<Value>) {
        let (key, value) = (key.into(), value.into());
        match self.0.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => *v = value,
            None => self.0.push((key, value)),
        }
    }

    /// The value of the string key `key`.
    pub fn get(&self, key: &str) -> Option<&Value> {
        self.0
            .iter()
            .find(|(k, _)| k.as_str() == Some(key))
            .map(|(_, v)| v)
    }

    /// The value of the string key `key`, to change it.
    pub fn get_mut(&mut self, key: &str) -> Option<&mut Value> {
        self.0
            .iter_mut()
            .find(|(k, _)| k.as_str() == Some(key))
            .map(|(_, v)| v)
    }

    /// The entries in order.
    pub fn iter(&self) -> impl Iterator<Item = (&Value, &Value)> {
        self.0.iter().map(|(k, v)| (k, v))
    }

    /// The keys in order.
    pub fn keys(&self) -> impl Iterator<Item = &Value> {
        self.0.iter().map(|(k, _)| k)
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// No entries?
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

impl<'a> IntoIterator for &'a Map {
    type Item = (&'a Value, &'a Value);
    type IntoIter = std::iter::Map<
        std::slice::Iter<'a, (Value, Value)>,
        fn(&'a (Value, Value)) -> (&'a Value, &'a Value),
    >;
    fn into_iter(self) -> Self::IntoIter {
        self.0.iter().map(|(k, v)| (k, v))
    }
}

impl Value {
    /// Is this `null`?
    pub fn is_null(&self) -> bool {
        matches!(self, Value::Null)
    }

    /// The string, if this is one.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::String(s) => Some(s),
            _ => None,
        }
    }

    /// The integer, if this is one that fits `i64`.
    pub fn as_i64(&self) -> Option<i64> {
        match self {
            Value::Int(i) => i64::try_from(*i).ok(),
            _ => None,
        }
    }

    /// The integer, if this is one that fits `u64`.
    pub fn as_u64(&self) -> Option<u64> {
        match self {
            Value::Int(i) => u64::try_from(*i).ok(),
            _ => None,
        }
    }

    /// The number as a float, if this is a number (integer or float).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Int(i) => Some(*i as f64),
            Value::Float(f) => Some(*f),
            _ => None,
        }
    }

    /// The mapping, if this is one.
    pub fn as_map(&self) -> Option<&Map> {
        match self {
            Value::Map(m) => Some(m),
            _ => None,
        }
    }

    /// The sequence, if this is one.
    pub fn as_seq(&self) -> Option<&[Value]> {
        match self {
            Value::Seq(s) => Some(s),
            _ => None,
        }
    }

    /// The value at string key `key`, if this is a mapping that has it.
    pub fn get(&self, key: &str) -> Option<&Value> {
        self.as_map().and_then(|m| m.get(key))
    }

    /// What kind of node this is, for messages: "null", "a boolean", "a number",
    /// "a string", "a list", "a mapping".
    pub fn kind(&self) -> &'static str {
        match self {
            Value::Null => "null",
            Value::Bool(_) => "a boolean",
            Value::Int(_) | Value::Float(_) => "a number",
            Value::String(_) => "a string",
            Value::Seq(_) => "a list",
            Value::Map(_) => "a mapping",
        }
    }

    /// A scalar as YAML writes it plain: `null`, `true`, `42`, `1.0`, `1e16`,
    /// `.inf`, `.nan`, or the string as is (unquoted); `None` for a collection.
    /// Floats are the shortest text that reads back as the same number, with a
    /// `.0` when integral (so they read back as floats).
    pub fn scalar_text(&self) -> Option<String> {
        match self {
            Value::Null => Some("null".into()),
            Value::Bool(b) => Some(b.to_string()),
            Value::Int(i) => Some(i.to_string()),
            Value::Float(f) => Some(float_text(*f)),
            Value::String(s) => Some(s.clone()),
            Value::Seq(_) | Value::Map(_) => None,
        }
    }
}

/// `f` as YAML float text: `.nan`, `.inf`, `-.inf`, else the shortest round-trip
/// digits (`1.0`, `0.1`, `34000000.0`, `1e16`, `1.5e-7`).
fn float_text(f: f64) -> String {
    if f.is_nan() {
        ".nan".into()
    } else if f.is_infinite() {
        if f.is_sign_negative() {
            "-.inf"
        } else {
            ".inf"
        }
        .into()
    } else {
        zmij::Buffer::new().format_finite(f).replacen("e+", "e", 1)
    }
}

impl From<bool> for Value {
    fn from(v: bool) -> Self {
        Value::Bool(v)
    }
}

impl From<i64> for Value {
    fn from(v: i64) -> Self {
        Value::Int(v.into())
    }
}

impl From<u64> for Value {
    fn from(v: u64) -> Self {
        Value::Int(v.into())
    }
}

impl From<f64> for Value {
    fn from(v: f64) -> Self {
        Value::Float(v)
    }
}

impl From<&str> for Value {
    fn from(v: &str) -> Self {
        Value::String(v.to_string())
    }
}

impl From<String> for Value {
    fn from(v: String) -> Self {
        Value::String(v)
    }
}

impl From<Vec<Value>> for Value {
    fn from(v: Vec<Value>) -> Self {
        Value::Seq(v)
    }
}

impl From<Map> for Value {
    fn from(v: Map) -> Self {
        Value::Map(v)
    }
}

impl<'de> Deserialize<'de> for Value {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(ValueVisitor)
    }
}

struct ValueVisitor;

impl<'de> Visitor<'de> for ValueVisitor {
    type Value = Value;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("any YAML value")
    }

    fn visit_unit<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }

    fn visit_none<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }

    fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Value, D::Error> {
        Value::deserialize(d)
    }

    fn visit_bool<E>(self, v: bool) -> Result<Value, E> {
        Ok(Value::Bool(v))
    }

    fn visit_i64<E>(self, v: i64) -> Result<Value, E> {
        Ok(Value::Int(v.into()))
    }

    fn visit_u64<E>(self, v: u64) -> Result<Value, E> {
        Ok(Value::Int(v.into()))
    }

    fn visit_i128<E>(self, v: i128) -> Result<Value, E> {
        Ok(Value::Int(v))
    }

    fn visit_u128<E: de::Error>(self, v: u128) -> Result<Value, E> {
        i128::try_from(v)
            .map(Value::Int)
            .map_err(|_| E::custom(format!("integer {v} is out of range")))
    }

    fn visit_f64<E>(self, v: f64) -> Result<Value, E> {
        Ok(Value::Float(v))
    }

    fn visit_str<E>(self, v: &str) -> Result<Value, E> {
        Ok(Value::String(v.to_string()))
    }

    fn visit_string<E>(self, v: String) -> Result<Value, E> {
        Ok(Value::String(v))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
        let mut items = Vec::with_capacity(seq.size_hint().unwrap_or(0));
        while let Some(item) = seq.next_element()? {
            items.push(item);
        }
        Ok(Value::Seq(items))
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
        // The parser rejects duplicate keys, so entries are kept as they come.
        let mut entries = Vec::with_capacity(map.size_hint().unwrap_or(0));
        while let Some(entry) = map.next_entry()? {
            entries.push(entry);
        }
        Ok(Value::Map(Map(entries)))
    }
}

impl Serialize for Value {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            Value::Null => serializer.serialize_unit(),
            Value::Bool(b) => serializer.serialize_bool(*b),
            Value::Int(i) => {
                if let Ok(i) = i64::try_from(*i) {
                    serializer.serialize_i64(i)
                } else if let Ok(u) = u64::try_from(*i) {
                    serializer.serialize_u64(u)
                } else {
                    serializer.serialize_i128(*i)
                }
            }
            Value::Float(f) => serializer.serialize_f64(*f),
            Value::String(s) => serializer.serialize_str(s),
            Value::Seq(items) => {
                let mut seq = serializer.serialize_seq(Some(items.len()))?;
                for item in items {
                    seq.serialize_element(item)?;
                }
                seq.end()
            }
            Value::Map(map) => {
                let mut out = serializer.serialize_map(Some(map.len()))?;
                for (k, v) in map {
                    out.serialize_entry(k, v)?;
                }
                out.end()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Value {
        from_str(text).unwrap_or_else(|e| panic!("{text:?}: {e}"))
    }

    #[test]
    fn scalars_are_typed_as_yaml_1_2_core() {
        let s = |t: &str| Value::String(t.into());
        for (text, want) in [
            ("1", Value::Int(1)),
            ("-7", Value::Int(-7)),
            ("0x1F", Value::Int(31)),
            ("0o17", Value::Int(15)),
            ("18446744073709551615", Value::Int(u64::MAX.into())),
            ("1.0", Value::Float(1.0)),
            ("2.1e11", Value::Float(2.1e11)),
            (".5", Value::Float(0.5)),
            (".inf", Value::Float(f64::INFINITY)),
            ("-.inf", Value::Float(f64::NEG_INFINITY)),
            ("true", Value::Bool(true)),
            ("FALSE", Value::Bool(false)),
            ("~", Value::Null),
            ("null", Value::Null),
            ("", Value::Null),
            ("\"0.5\"", s("0.5")),
            ("'1'", s("1")),
            ("yes", s("yes")),
            ("on", s("on")),
            ("010", s("010")),
            ("1_000", s("1_000")),
            ("0X1F", s("0X1F")),
            ("nan", s("nan")),
            ("2001-12-14", s("2001-12-14")),
            ("!custom 3", Value::Int(3)),
        ] {
            assert_eq!(parse(text), want, "{text:?}");
        }
        assert!(matches!(parse(".nan"), Value::Float(f) if f.is_nan()));
    }

    #[test]
    fn mappings_keep_document_order_and_reject_duplicates() {
        let v = parse("b: 1\na: [x, \"\"]\n<<: {c: 2}\n");
        let keys: Vec<_> = v
            .as_map()
            .map(|m| m.keys().filter_map(Value::as_str).collect())
            .unwrap_or_default();
        assert_eq!(keys, ["b", "a", "<<"]);
        assert_eq!(
            v.get("a").and_then(Value::as_seq),
            Some(&[Value::from("x"), Value::from("")][..])
        );
        let e = from_str::<Value>("a: 1\nb:\n  c: 2\n  c: 3\n").unwrap_err();
        assert_eq!((e.line(), e.column()), (Some(4), Some(3)), "{e}");
        assert_eq!(e.path(), Some("b"), "{e}");
        assert!(e.message().contains("duplicate mapping key `c`"), "{e}");
        assert!(e.to_string().contains("at line 4 column 3"), "{e}");
    }

    #[test]
    fn typed_errors_name_path_line_and_column() {
        #[derive(Debug, Deserialize)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct Item {
            name: String,
            size: f64,
        }
        #[derive(Debug, Deserialize)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct Doc {
            items: Vec<Item>,
        }
        let e = from_str::<Doc>("items:\n  - { name: a, size: 1 }\n  - { size: 2 }\n").unwrap_err();
        assert_eq!(e.path(), Some("items[1]"));
        assert_eq!(
            e.to_string(),
            "items[1]: missing field `name` at line 3 column 5"
        );
        let e = from_str::<Doc>("items:\n  - { name: a, size: big }\n").unwrap_err();
        assert_eq!(e.path(), Some("items[0].size"));
        assert_eq!((e.line(), e.column()), (Some(2), Some(22)), "{e}");
        let e = from_str::<Doc>("items:\n  - { name: a, size: 1, colour: red }\n").unwrap_err();
        assert_eq!(e.path(), Some("items[0]"), "{e}");
        assert!(e.message().starts_with("unknown field `colour`"), "{e}");
        assert_eq!((e.line(), e.column()), (Some(2), Some(25)), "{e}");
        let e = from_str::<Doc>("items: []\ncolour: red\n").unwrap_err();
        assert_eq!(e.path(), None, "{e}");
        let e = from_str::<Doc>("items: [\n").unwrap_err();
        assert_eq!(e.line(), Some(1), "{e}");
        // A plain null for a string field is its text, as serde_yaml read it.
        let d: Doc =
            from_str("items:\n  - { name: ~, size: 1 }\n").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(d.items[0].name, "~");
    }

    #[test]
    fn written_trees_read_back_and_quote_what_would_change_type() {
        let mut inner = Map::new();
        inner.insert("count", 3u64);
        inner.insert("t", -1i64);
        inner.insert("x", 1.0);
        inner.insert("big", 1e16);
        let mut root = Map::new();
        root.insert("name", "/rig/shaft_speed");
        root.insert("empty", "");
        let odd: Vec<Value> = ["yes", "1", "0.5", "null", "~", "a: b", "# c", "010", "x\ny"]
            .into_iter()
            .map(Value::from)
            .collect();
        root.insert("odd", odd);
        root.insert("inner", inner);
        root.insert("list", vec![Value::from(true), Value::Null]);
        root.insert("none", Value::Null);
        root.insert("name", "/replaced");
        let text = to_string(&Value::Map(root.clone())).unwrap_or_else(|e| panic!("{e}"));
        assert!(text.starts_with("name: /replaced\n"), "{text}");
        assert!(text.contains("\n  count: 3\n"), "{text}");
        assert!(text.contains("\nnone: null\n"), "{text}");
        assert_eq!(parse(&text), Value::Map(root));
    }

    #[test]
    fn scalar_text_is_the_plain_yaml_spelling() {
        let t = |v: Value| v.scalar_text().unwrap_or_default();
        assert_eq!(t(Value::Float(1.0)), "1.0");
        assert_eq!(t(Value::Float(34e6)), "34000000.0");
        assert_eq!(t(Value::Float(1e16)), "1e16");
        assert_eq!(t(Value::Float(1.5e-7)), "1.5e-7");
        assert_eq!(t(Value::Float(f64::NEG_INFINITY)), "-.inf");
        assert_eq!(t(Value::Int(-3)), "-3");
        assert_eq!(t(Value::Null), "null");
        assert_eq!(Value::Seq(Vec::new()).scalar_text(), None);
        for f in [0.1, 1e16, 1.5e-7, 2.1e11, 123456.789] {
            assert_eq!(parse(&t(Value::Float(f))), Value::Float(f));
        }
    }
}

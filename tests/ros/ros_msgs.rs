//! The Rust message structs agree with the `.msg` definitions: every
//! `msg/*.msg` of this package, and the standard messages the node uses
//! (their definitions embedded below). A recording serde serializer gives
//! each struct's field names and wire types in serialization order, which is
//! the CDR order; the test fails on a renamed, reordered, missing, extra or
//! retyped field, on a wrong nested type, and on constants that differ.

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

use geared_rotor_monitor::msgs::*;
use serde::ser::{self, Serialize};

#[derive(Clone, Debug, PartialEq)]
enum Ty {
    Bool,
    U8,
    I32,
    U32,
    F64,
    Str,
    Seq(Box<Ty>),
    Struct(String, Vec<(String, Ty)>),
    Other(String),
}

#[derive(Debug)]
struct Unsupported(String);
impl fmt::Display for Unsupported {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}
impl std::error::Error for Unsupported {}
impl ser::Error for Unsupported {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        Unsupported(msg.to_string())
    }
}

struct Rec;
struct SeqRec(Option<Ty>);
struct StructRec(String, Vec<(String, Ty)>);

fn other<T>(what: &str) -> Result<T, Unsupported> {
    Err(Unsupported(format!("unsupported {what}")))
}

impl ser::Serializer for Rec {
    type Ok = Ty;
    type Error = Unsupported;
    type SerializeSeq = SeqRec;
    type SerializeTuple = ser::Impossible<Ty, Unsupported>;
    type SerializeTupleStruct = ser::Impossible<Ty, Unsupported>;
    type SerializeTupleVariant = ser::Impossible<Ty, Unsupported>;
    type SerializeMap = ser::Impossible<Ty, Unsupported>;
    type SerializeStruct = StructRec;
    type SerializeStructVariant = ser::Impossible<Ty, Unsupported>;

    fn serialize_bool(self, _: bool) -> Result<Ty, Unsupported> {
        Ok(Ty::Bool)
    }
    fn serialize_i8(self, _: i8) -> Result<Ty, Unsupported> {
        Ok(Ty::Other("i8".into()))
    }
    fn serialize_i16(self, _: i16) -> Result<Ty, Unsupported> {
        Ok(Ty::Other("i16".into()))
    }
    fn serialize_i32(self, _: i32) -> Result<Ty, Unsupported> {
        Ok(Ty::I32)
    }
    fn serialize_i64(self, _: i64) -> Result<Ty, Unsupported> {
        Ok(Ty::Other("i64".into()))
    }
    fn serialize_u8(self, _: u8) -> Result<Ty, Unsupported> {
        Ok(Ty::U8)
    }
    fn serialize_u16(self, _: u16) -> Result<Ty, Unsupported> {
        Ok(Ty::Other("u16".into()))
    }
    fn serialize_u32(self, _: u32) -> Result<Ty, Unsupported> {
        Ok(Ty::U32)
    }
    fn serialize_u64(self, _: u64) -> Result<Ty, Unsupported> {
        Ok(Ty::Other("u64".into()))
    }
    fn serialize_f32(self, _: f32) -> Result<Ty, Unsupported> {
        Ok(Ty::Other("f32".into()))
    }
    fn serialize_f64(self, _: f64) -> Result<Ty, Unsupported> {
        Ok(Ty::F64)
    }
    fn serialize_char(self, _: char) -> Result<Ty, Unsupported> {
        Ok(Ty::Other("char".into()))
    }
    fn serialize_str(self, _: &str) -> Result<Ty, Unsupported> {
        Ok(Ty::Str)
    }
    fn serialize_bytes(self, _: &[u8]) -> Result<Ty, Unsupported> {
        Ok(Ty::Other("bytes".into()))
    }
    fn serialize_none(self) -> Result<Ty, Unsupported> {
        other("Option")
    }
    fn serialize_some<T: ?Sized + Serialize>(self, _: &T) -> Result<Ty, Unsupported> {
        other("Option")
    }
    fn serialize_unit(self) -> Result<Ty, Unsupported> {
        other("unit")
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<Ty, Unsupported> {
        other("unit struct")
    }
    fn serialize_unit_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
    ) -> Result<Ty, Unsupported> {
        other("enum")
    }
    fn serialize_newtype_struct<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        v: &T,
    ) -> Result<Ty, Unsupported> {
        v.serialize(Rec)
    }
    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<Ty, Unsupported> {
        other("enum")
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<SeqRec, Unsupported> {
        Ok(SeqRec(None))
    }
    fn serialize_tuple(self, _: usize) -> Result<Self::SerializeTuple, Unsupported> {
        other("tuple")
    }
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleStruct, Unsupported> {
        other("tuple struct")
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, Unsupported> {
        other("enum")
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, Unsupported> {
        other("map")
    }
    fn serialize_struct(self, name: &'static str, _: usize) -> Result<StructRec, Unsupported> {
        Ok(StructRec(name.to_string(), Vec::new()))
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, Unsupported> {
        other("enum")
    }
}

impl ser::SerializeSeq for SeqRec {
    type Ok = Ty;
    type Error = Unsupported;
    fn serialize_element<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), Unsupported> {
        let t = v.serialize(Rec)?;
        if self.0.is_none() {
            self.0 = Some(t);
        }
        Ok(())
    }
    fn end(self) -> Result<Ty, Unsupported> {
        Ok(Ty::Seq(Box::new(self.0.unwrap_or(Ty::Other(
            "empty sequence: give the sample one element".into(),
        )))))
    }
}

impl ser::SerializeStruct for StructRec {
    type Ok = Ty;
    type Error = Unsupported;
    fn serialize_field<T: ?Sized + Serialize>(
        &mut self,
        key: &'static str,
        v: &T,
    ) -> Result<(), Unsupported> {
        self.1.push((key.to_string(), v.serialize(Rec)?));
        Ok(())
    }
    fn end(self) -> Result<Ty, Unsupported> {
        Ok(Ty::Struct(self.0, self.1))
    }
}

fn schema<T: Serialize>(v: &T) -> Ty {
    v.serialize(Rec).expect("sample serializes")
}

/// Standard definitions (fields only), as in the ROS 2 interface packages.
const STD_MSGS: &[(&str, &str)] = &[
    ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"),
    ("std_msgs/Header", "builtin_interfaces/Time stamp\nstring frame_id\n"),
    ("std_msgs/Float64", "float64 data\n"),
    (
        "sensor_msgs/JointState",
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
    ),
    ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"),
    ("geometry_msgs/Wrench", "Vector3 force\nVector3 torque\n"),
    ("geometry_msgs/WrenchStamped", "std_msgs/Header header\nWrench wrench\n"),
    ("diagnostic_msgs/KeyValue", "string key\nstring value\n"),
    (
        "diagnostic_msgs/DiagnosticStatus",
        "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\nstring message\nstring hardware_id\nKeyValue[] values\n",
    ),
    ("diagnostic_msgs/DiagnosticArray", "std_msgs/Header header\nDiagnosticStatus[] status\n"),
];

struct MsgDef {
    fields: Vec<(String, String)>,
    constants: BTreeMap<String, String>,
}

fn parse_msg(text: &str) -> MsgDef {
    let mut fields = Vec::new();
    let mut constants = BTreeMap::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut parts = line.splitn(2, char::is_whitespace);
        let ty = parts.next().unwrap_or("").to_string();
        let rest = parts.next().unwrap_or("").trim();
        if let Some((name, value)) = rest.split_once('=') {
            constants.insert(name.trim().to_string(), value.trim().to_string());
        } else {
            // `type name [default]`
            let name = rest.split_whitespace().next().unwrap_or("").to_string();
            assert!(!name.is_empty(), "bad line '{line}'");
            fields.push((ty, name));
        }
    }
    MsgDef { fields, constants }
}

struct Defs {
    ours: BTreeMap<String, String>,
}

impl Defs {
    fn load() -> Defs {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("msg");
        let mut ours = BTreeMap::new();
        for entry in std::fs::read_dir(&dir).expect("msg/ exists") {
            let path = entry.expect("dir entry").path();
            if path.extension().is_some_and(|e| e == "msg") {
                let stem = path
                    .file_stem()
                    .expect("stem")
                    .to_string_lossy()
                    .to_string();
                ours.insert(stem, std::fs::read_to_string(&path).expect("read .msg"));
            }
        }
        Defs { ours }
    }

    /// (package, name) of a type written in `pkg`'s .msg.
    fn qualify(ty: &str, pkg: &str) -> (String, String) {
        match ty.split_once('/') {
            Some((p, n)) => (p.to_string(), n.to_string()),
            None => (pkg.to_string(), ty.to_string()),
        }
    }

    fn text(&self, pkg: &str, name: &str) -> String {
        if pkg == "geared_rotor_monitor_msgs" {
            return self
                .ours
                .get(name)
                .unwrap_or_else(|| panic!("no msg/{name}.msg"))
                .clone();
        }
        STD_MSGS
            .iter()
            .find(|(n, _)| *n == format!("{pkg}/{name}"))
            .map(|(_, t)| t.to_string())
            .unwrap_or_else(|| panic!("no embedded definition of {pkg}/{name}"))
    }

    /// Compares a recorded struct with a definition; returns the mismatches.
    fn check(&self, pkg: &str, name: &str, got: &Ty, path: &str, errs: &mut Vec<String>) {
        let Ty::Struct(rust_name, fields) = got else {
            errs.push(format!("{path}: expected struct {pkg}/{name}, got {got:?}"));
            return;
        };
        if rust_name != name {
            errs.push(format!(
                "{path}: Rust struct {rust_name} stands for {pkg}/{name}"
            ));
        }
        let def = parse_msg(&self.text(pkg, name));
        let want: Vec<&str> = def.fields.iter().map(|(_, n)| n.as_str()).collect();
        let have: Vec<&str> = fields.iter().map(|(n, _)| n.as_str()).collect();
        if want != have {
            errs.push(format!(
                "{path} ({pkg}/{name}): fields {have:?}, .msg has {want:?}"
            ));
            return;
        }
        for ((ty, fname), (_, got_ty)) in def.fields.iter().zip(fields) {
            self.check_type(ty, pkg, got_ty, &format!("{path}.{fname}"), errs);
        }
    }

    fn check_type(&self, ty: &str, pkg: &str, got: &Ty, path: &str, errs: &mut Vec<String>) {
        if let Some(elem) = ty.strip_suffix("[]") {
            match got {
                Ty::Seq(inner) => self.check_type(elem, pkg, inner, &format!("{path}[]"), errs),
                _ => errs.push(format!("{path}: {ty} but Rust has {got:?}")),
            }
            return;
        }
        let prim = match ty {
            "bool" => Some(Ty::Bool),
            "byte" | "uint8" | "char" => Some(Ty::U8),
            "int32" => Some(Ty::I32),
            "uint32" => Some(Ty::U32),
            "float64" => Some(Ty::F64),
            "string" => Some(Ty::Str),
            _ => None,
        };
        match prim {
            Some(p) if p == *got => {}
            Some(p) => errs.push(format!("{path}: {ty} (want {p:?}) but Rust has {got:?}")),
            None if ty.chars().next().is_some_and(|c| c.is_ascii_lowercase())
                && !ty.contains('/') =>
            {
                errs.push(format!("{path}: primitive {ty} not known to this test"))
            }
            None => {
                let (p, n) = Self::qualify(ty, pkg);
                self.check(&p, &n, got, path, errs);
            }
        }
    }
}

fn header() -> Header {
    Header::default()
}

fn samples() -> Vec<(&'static str, &'static str, Ty)> {
    let mode = Mode::default();
    let margin = CriticalSpeedMargin::default();
    let alert = CriticalSpeedAlert::default();
    vec![
        (Mode::PACKAGE, Mode::NAME, schema(&mode)),
        (
            ModalState::PACKAGE,
            ModalState::NAME,
            schema(&ModalState {
                header: header(),
                mesh_stiffness_n_per_m: vec![1.0],
                modes: vec![mode],
                ..Default::default()
            }),
        ),
        (
            CriticalSpeedMargin::PACKAGE,
            CriticalSpeedMargin::NAME,
            schema(&margin),
        ),
        (
            CriticalSpeedMargins::PACKAGE,
            CriticalSpeedMargins::NAME,
            schema(&CriticalSpeedMargins {
                margins: vec![margin],
                ..Default::default()
            }),
        ),
        (
            CriticalSpeedAlert::PACKAGE,
            CriticalSpeedAlert::NAME,
            schema(&alert),
        ),
        (
            CriticalSpeedAlerts::PACKAGE,
            CriticalSpeedAlerts::NAME,
            schema(&CriticalSpeedAlerts {
                alerts: vec![alert],
                ..Default::default()
            }),
        ),
        (Time::PACKAGE, Time::NAME, schema(&Time::default())),
        (Header::PACKAGE, Header::NAME, schema(&header())),
        (Float64::PACKAGE, Float64::NAME, schema(&Float64::default())),
        (
            JointState::PACKAGE,
            JointState::NAME,
            schema(&JointState {
                name: vec!["j".into()],
                position: vec![0.0],
                velocity: vec![0.0],
                effort: vec![0.0],
                ..Default::default()
            }),
        ),
        (Vector3::PACKAGE, Vector3::NAME, schema(&Vector3::default())),
        (Wrench::PACKAGE, Wrench::NAME, schema(&Wrench::default())),
        (
            WrenchStamped::PACKAGE,
            WrenchStamped::NAME,
            schema(&WrenchStamped::default()),
        ),
        (
            KeyValue::PACKAGE,
            KeyValue::NAME,
            schema(&KeyValue::default()),
        ),
        (
            DiagnosticStatus::PACKAGE,
            DiagnosticStatus::NAME,
            schema(&DiagnosticStatus {
                values: vec![KeyValue::default()],
                ..Default::default()
            }),
        ),
        (
            DiagnosticArray::PACKAGE,
            DiagnosticArray::NAME,
            schema(&DiagnosticArray {
                status: vec![DiagnosticStatus {
                    values: vec![KeyValue::default()],
                    ..Default::default()
                }],
                ..Default::default()
            }),
        ),
    ]
}

#[test]
fn every_struct_matches_its_msg_definition() {
    let defs = Defs::load();
    let mut errs = Vec::new();
    for (pkg, name, ty) in samples() {
        defs.check(pkg, name, &ty, &format!("{pkg}/{name}"), &mut errs);
    }
    assert!(errs.is_empty(), "mismatches:\n{}", errs.join("\n"));
}

#[test]
fn every_msg_file_has_a_struct() {
    let defs = Defs::load();
    let covered: Vec<&str> = samples()
        .iter()
        .filter(|(p, _, _)| *p == "geared_rotor_monitor_msgs")
        .map(|(_, n, _)| *n)
        .collect();
    let files: Vec<&str> = defs.ours.keys().map(String::as_str).collect();
    assert_eq!(files.len(), 6, "msg files: {files:?}");
    for f in &files {
        assert!(
            covered.contains(f),
            "msg/{f}.msg has no checked Rust struct"
        );
    }
}

#[test]
fn checker_catches_drift() {
    // A struct with two fields swapped must fail the check.
    #[derive(serde::Serialize)]
    struct Header {
        frame_id: String,
        stamp: Time,
    }
    let defs = Defs::load();
    let mut errs = Vec::new();
    let ty = schema(&Header {
        frame_id: String::new(),
        stamp: Time::default(),
    });
    defs.check("std_msgs", "Header", &ty, "swapped", &mut errs);
    assert_eq!(errs.len(), 1, "{errs:?}");
    // A retyped field too.
    #[derive(serde::Serialize)]
    struct Float64 {
        data: f32,
    }
    let mut errs = Vec::new();
    defs.check(
        "std_msgs",
        "Float64",
        &schema(&Float64 { data: 0.0 }),
        "f32",
        &mut errs,
    );
    assert_eq!(errs.len(), 1, "{errs:?}");
}

#[test]
fn constants_match() {
    let defs = Defs::load();
    for name in ["CriticalSpeedMargin", "CriticalSpeedAlert"] {
        let def = parse_msg(&defs.text("geared_rotor_monitor_msgs", name));
        let mut want: BTreeMap<String, String> = [
            ("LEVEL_OK", LEVEL_OK),
            ("LEVEL_WARN", LEVEL_WARN),
            ("LEVEL_ERROR", LEVEL_ERROR),
            ("LEVEL_STALE", LEVEL_STALE),
        ]
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
        if name == "CriticalSpeedMargin" {
            for (k, v) in [
                ("EXCITATION_UNKNOWN", EXCITATION_UNKNOWN),
                ("EXCITATION_EXCITED", EXCITATION_EXCITED),
                ("EXCITATION_NOT_EXCITED", EXCITATION_NOT_EXCITED),
            ] {
                want.insert(k.to_string(), v.to_string());
            }
        }
        assert_eq!(def.constants, want, "{name}");
    }
    let def = parse_msg(&defs.text("diagnostic_msgs", "DiagnosticStatus"));
    assert_eq!(def.constants["STALE"], DiagnosticStatus::STALE.to_string());
    assert_eq!(def.constants["WARN"], DiagnosticStatus::WARN.to_string());
}

#[test]
fn ros_type_names() {
    assert_eq!(
        CriticalSpeedAlerts::ros_type(),
        "geared_rotor_monitor_msgs/msg/CriticalSpeedAlerts"
    );
    assert_eq!(
        DiagnosticArray::ros_type(),
        "diagnostic_msgs/msg/DiagnosticArray"
    );
    assert_eq!(JointState::ros_type(), "sensor_msgs/msg/JointState");
}

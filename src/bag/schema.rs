//! Registry of the ROS 2 message definitions (`ros2msg` text) this crate
//! reads and writes, and the full MCAP schema text built from them.
//!
//! Owns: the definitions of the standard types we use (copied field for
//! field from their ROS 2 packages), ours from `msg/*.msg`, parsing field
//! types out of `.msg` text to find dependencies, and the schema text in the
//! form `ros2 bag record` writes: the type's definition, then each dependency
//! once after a line of 80 `=` and `MSG: pkg/Type`. Does not decode messages.

use std::collections::HashSet;
use std::fmt;

/// Line between definitions in a full schema text.
pub const DEFINITION_SEPARATOR: &str =
    "================================================================================";

/// A ROS 2 message type name: package and type, e.g. `std_msgs` / `Header`.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TypeName {
    /// Package, e.g. `sensor_msgs`.
    pub package: String,
    /// Type, e.g. `JointState`.
    pub name: String,
}

impl TypeName {
    /// Parses `pkg/msg/Type` (rosbag2 topics, MCAP schema names) or `pkg/Type`
    /// (`.msg` field types, `MSG:` lines).
    pub fn parse(text: &str) -> Result<Self, SchemaError> {
        let parts: Vec<&str> = text.split('/').collect();
        let (package, name) = match parts.as_slice() {
            [pkg, "msg", name] | [pkg, name] => (*pkg, *name),
            _ => return Err(SchemaError::BadTypeName(text.to_string())),
        };
        if !is_identifier(package) || !is_identifier(name) {
            return Err(SchemaError::BadTypeName(text.to_string()));
        }
        Ok(Self {
            package: package.to_string(),
            name: name.to_string(),
        })
    }

    /// `pkg/msg/Type`: the form in rosbag2 topic metadata and MCAP schema names.
    pub fn ros2_name(&self) -> String {
        format!("{}/msg/{}", self.package, self.name)
    }

    /// `pkg/Type`: the form in `.msg` fields and `MSG:` lines of a schema.
    pub fn short_name(&self) -> String {
        format!("{}/{}", self.package, self.name)
    }
}

impl fmt::Display for TypeName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/msg/{}", self.package, self.name)
    }
}

fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// What went wrong finding or parsing a definition.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SchemaError {
    /// Not of the form `pkg/msg/Type` or `pkg/Type`.
    #[error("bad message type name `{0}` (expected pkg/msg/Type or pkg/Type)")]
    BadTypeName(String),
    /// The registry has no definition of this type.
    #[error("no message definition registered for `{0}`")]
    Unknown(String),
    /// A line of a definition could not be parsed.
    #[error("definition of {type_name}, line {line}: {reason}")]
    BadLine {
        /// Type whose definition holds the line.
        type_name: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        reason: String,
    },
}

/// Array form of a field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArrayKind {
    /// A single value.
    Scalar,
    /// `T[]`.
    Unbounded,
    /// `T[N]`.
    Fixed(usize),
    /// `T[<=N]`.
    Bounded(usize),
}

/// Element type of a field.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FieldType {
    /// `bool`, `float64`, `string`, ... (the text without a string bound; see
    /// [`Field::string_bound`]).
    Primitive(String),
    /// Another message type.
    Message(TypeName),
}

/// One field (not constant) of a definition.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Field {
    /// Field name.
    pub name: String,
    /// Element type.
    pub field_type: FieldType,
    /// Array form.
    pub array: ArrayKind,
    /// `N` of a bounded string `string<=N`.
    pub string_bound: Option<usize>,
}

/// One constant of a definition, e.g. `uint8 LEVEL_OK=0`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Constant {
    /// Primitive type text.
    pub type_text: String,
    /// Constant name.
    pub name: String,
    /// Value text as written.
    pub value: String,
}

/// Fields and constants of a parsed definition.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ParsedDefinition {
    /// Fields in order.
    pub fields: Vec<Field>,
    /// Constants in order.
    pub constants: Vec<Constant>,
}

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

fn is_primitive(base: &str) -> bool {
    let stem = base.split("<=").next().unwrap_or(base);
    PRIMITIVES.contains(&stem)
}

/// Parses the field and constant lines of a `.msg` text of a type in `package`.
///
/// Handles `pkg/Type`, bare `Type` in the same package, `Header` as
/// `std_msgs/Header`, arrays `T[]`, `T[N]`, `T[<=N]`, bounded strings,
/// default values, constants `uint8 X=1` and `#` comments.
pub fn parse_definition(package: &str, text: &str) -> Result<ParsedDefinition, SchemaError> {
    let mut parsed = ParsedDefinition::default();
    for (index, raw_line) in text.lines().enumerate() {
        let bad = |reason: &str| SchemaError::BadLine {
            type_name: package.to_string(),
            line: index + 1,
            reason: reason.to_string(),
        };
        let line = match raw_line.find('#') {
            Some(pos) => &raw_line[..pos],
            None => raw_line,
        }
        .trim();
        if line.is_empty() {
            continue;
        }
        let mut parts = line.splitn(2, char::is_whitespace);
        let type_text = parts.next().unwrap_or("");
        let rest = parts.next().unwrap_or("").trim();
        if rest.is_empty() {
            return Err(bad("a type without a field name"));
        }
        // Constant: `TYPE NAME=VALUE` (the `=` may carry spaces around it).
        let name_end = rest
            .find(|c: char| c.is_whitespace() || c == '=')
            .unwrap_or(rest.len());
        let name = &rest[..name_end];
        let after_name = rest[name_end..].trim_start();
        if let Some(value) = after_name.strip_prefix('=') {
            if !is_primitive(type_text) {
                return Err(bad("a constant must have a primitive type"));
            }
            parsed.constants.push(Constant {
                type_text: type_text.to_string(),
                name: name.to_string(),
                value: value.trim().to_string(),
            });
            continue;
        }
        if !is_identifier(name) {
            return Err(bad(&format!("bad field name `{name}`")));
        }
        let (base, array) = split_array(type_text).ok_or_else(|| bad("bad array bound"))?;
        let field_type = if is_primitive(base) {
            FieldType::Primitive(base.split("<=").next().unwrap_or(base).to_string())
        } else if base == "Header" {
            FieldType::Message(TypeName {
                package: "std_msgs".into(),
                name: "Header".into(),
            })
        } else if base.contains('/') {
            FieldType::Message(TypeName::parse(base).map_err(|e| bad(&e.to_string()))?)
        } else if is_identifier(base) {
            FieldType::Message(TypeName {
                package: package.to_string(),
                name: base.to_string(),
            })
        } else {
            return Err(bad(&format!("bad field type `{type_text}`")));
        };
        let string_bound = match base.split_once("<=") {
            Some((_, n)) => Some(n.parse().map_err(|_| bad("bad string bound"))?),
            None => None,
        };
        parsed.fields.push(Field {
            name: name.to_string(),
            field_type,
            array,
            string_bound,
        });
    }
    Ok(parsed)
}

fn split_array(type_text: &str) -> Option<(&str, ArrayKind)> {
    let Some(open) = type_text.find('[') else {
        return Some((type_text, ArrayKind::Scalar));
    };
    let inner = type_text[open + 1..].strip_suffix(']')?;
    let base = &type_text[..open];
    let kind = if inner.is_empty() {
        ArrayKind::Unbounded
    } else if let Some(bound) = inner.strip_prefix("<=") {
        ArrayKind::Bounded(bound.parse().ok()?)
    } else {
        ArrayKind::Fixed(inner.parse().ok()?)
    };
    Some((base, kind))
}

// Standard definitions, field for field as in their ROS 2 packages (comments shortened).
const TIME: &str = "\
# This message communicates ROS Time defined here:
# https://design.ros2.org/articles/clock_and_time.html

# The seconds component, valid over all int32 values.
int32 sec

# The nanoseconds component, valid in the range [0, 1e9), to be added to the seconds component.
# e.g.
# The time -1.7 seconds is represented as {sec: -2, nanosec: 3e8}
# The time 1.7 seconds is represented as {sec: 1, nanosec: 7e8}
uint32 nanosec
";

const HEADER: &str = "\
# Standard metadata for higher-level stamped data types.
# This is generally used to communicate timestamped data
# in a particular coordinate frame.

# Two-integer timestamp that is expressed as seconds and nanoseconds.
builtin_interfaces/Time stamp

# Transform frame with which this data is associated.
string frame_id
";

const FLOAT64: &str = "\
# This was originally provided as an example message.
# It is deprecated as of Foxy
# It is recommended to create your own semantically meaningful message.
# However if you would like to continue using this please use the equivalent in example_msgs.

float64 data
";

const FLOAT32: &str = "\
# This was originally provided as an example message.
# It is deprecated as of Foxy
# It is recommended to create your own semantically meaningful message.
# However if you would like to continue using this please use the equivalent in example_msgs.

float32 data
";

const JOINT_STATE: &str = "\
# This is a message that holds data to describe the state of a set of torque controlled joints.
#
# The state of each joint (revolute or prismatic) is defined by:
#  * the position of the joint (rad or m),
#  * the velocity of the joint (rad/s or m/s) and
#  * the effort that is applied in the joint (Nm or N).
#
# Each joint is uniquely identified by its name
# The header specifies the time at which the joint states were recorded. All the joint states
# in one message have to be recorded at the same time.
#
# This message consists of a multiple arrays, one for each part of the joint state.
# The goal is to make each of the fields optional. When e.g. your joints have no
# effort associated with them, you can leave the effort array empty.
#
# All arrays in this message should have the same size, or be empty.
# This is the only way to uniquely associate the joint name with the correct
# states.

std_msgs/Header header

string[] name
float64[] position
float64[] velocity
float64[] effort
";

const VECTOR3: &str = "\
# This represents a vector in free space.

# This is semantically different than a point.
# A vector is always anchored at the origin.
# When a transform is applied to a vector, only the rotational component is applied.

float64 x
float64 y
float64 z
";

const WRENCH: &str = "\
# This represents force in free space, separated into its linear and angular parts.

Vector3  force
Vector3  torque
";

const WRENCH_STAMPED: &str = "\
# A wrench with reference coordinate frame and timestamp

std_msgs/Header header
Wrench wrench
";

const KEY_VALUE: &str = "\
# What to label this value when viewing.
string key
# A value to track over time.
string value
";

const DIAGNOSTIC_STATUS: &str = "\
# This message holds the status of an individual component of the robot.

# Possible levels of operations.
byte OK=0
byte WARN=1
byte ERROR=2
byte STALE=3

# Level of operation enumerated above.
byte level
# A description of the test/component reporting.
string name
# A description of the status.
string message
# A hardware unique string.
string hardware_id
# An array of values associated with the status.
KeyValue[] values
";

const DIAGNOSTIC_ARRAY: &str = "\
# This message is used to send diagnostic information about the state of the robot.
std_msgs/Header header # for timestamp
DiagnosticStatus[] status # an array of components being reported on
";

const LOG: &str = "\
##
## Severity level constants
##
## These logging levels follow the Python Standard
## https://docs.python.org/3/library/logging.html#logging-levels
## And are implemented in rcutils as well
## https://github.com/ros2/rcutils/blob/35f29850064e0c33a4063cbc947ebbfeada11dba/include/rcutils/logging.h#L164-L172
## This leaves space for other standard logging levels to be inserted in the middle in the future,
## as well as custom user defined levels.
## Since there are several other logging enumeration standard for different implementations,
## other logging implementations may need to provide level mappings to match their internal implementations.
##

# Debug is for pedantic information, which is useful when debugging issues.
byte DEBUG=10

# Info is the standard informational level and is used to report expected
# information.
byte INFO=20

# Warning is for information that may potentially cause issues or possibly unexpected
# behavior.
byte WARN=30

# Error is for information that this node cannot resolve.
byte ERROR=40

# Information about a impending node shutdown.
byte FATAL=50

##
## Fields
##

# Timestamp when this message was generated by the node.
builtin_interfaces/Time stamp

# Corresponding log level, see above definitions.
uint8 level

# The name representing the logger this message came from.
string name

# The full log message.
string msg

# The file the message came from.
string file

# The function the message came from.
string function

# The line in the file the message came from.
uint32 line
";

/// The registered definitions: (`pkg/msg/Type`, `.msg` text).
const REGISTRY: &[(&str, &str)] = &[
    ("builtin_interfaces/msg/Time", TIME),
    ("std_msgs/msg/Header", HEADER),
    ("std_msgs/msg/Float64", FLOAT64),
    ("std_msgs/msg/Float32", FLOAT32),
    ("sensor_msgs/msg/JointState", JOINT_STATE),
    ("geometry_msgs/msg/Vector3", VECTOR3),
    ("geometry_msgs/msg/Wrench", WRENCH),
    ("geometry_msgs/msg/WrenchStamped", WRENCH_STAMPED),
    ("diagnostic_msgs/msg/KeyValue", KEY_VALUE),
    ("diagnostic_msgs/msg/DiagnosticStatus", DIAGNOSTIC_STATUS),
    ("diagnostic_msgs/msg/DiagnosticArray", DIAGNOSTIC_ARRAY),
    ("rcl_interfaces/msg/Log", LOG),
    (
        "geared_rotor_monitor_msgs/msg/Mode",
        include_str!("../../msg/Mode.msg"),
    ),
    (
        "geared_rotor_monitor_msgs/msg/ModalState",
        include_str!("../../msg/ModalState.msg"),
    ),
    (
        "geared_rotor_monitor_msgs/msg/CriticalSpeedMargin",
        include_str!("../../msg/CriticalSpeedMargin.msg"),
    ),
    (
        "geared_rotor_monitor_msgs/msg/CriticalSpeedMargins",
        include_str!("../../msg/CriticalSpeedMargins.msg"),
    ),
    (
        "geared_rotor_monitor_msgs/msg/CriticalSpeedAlert",
        include_str!("../../msg/CriticalSpeedAlert.msg"),
    ),
    (
        "geared_rotor_monitor_msgs/msg/CriticalSpeedAlerts",
        include_str!("../../msg/CriticalSpeedAlerts.msg"),
    ),
];

/// Names (`pkg/msg/Type`) of every registered type.
pub fn known_types() -> impl Iterator<Item = &'static str> {
    REGISTRY.iter().map(|(name, _)| *name)
}

/// The `.msg` text of a registered type (`pkg/msg/Type` or `pkg/Type`).
pub fn definition(type_name: &str) -> Result<&'static str, SchemaError> {
    let wanted = TypeName::parse(type_name)?;
    definition_of(&wanted)
}

fn definition_of(wanted: &TypeName) -> Result<&'static str, SchemaError> {
    let full = wanted.ros2_name();
    REGISTRY
        .iter()
        .find(|(name, _)| *name == full)
        .map(|(_, text)| *text)
        .ok_or(SchemaError::Unknown(full))
}

/// Every message type `type_name` depends on, transitively, each once, in
/// depth-first order of first use (the order of the `MSG:` sections).
pub fn dependencies(type_name: &str) -> Result<Vec<TypeName>, SchemaError> {
    let root = TypeName::parse(type_name)?;
    let mut seen = HashSet::from([root.clone()]);
    let mut order = Vec::new();
    visit(&root, &mut seen, &mut order)?;
    Ok(order)
}

fn visit(
    type_name: &TypeName,
    seen: &mut HashSet<TypeName>,
    order: &mut Vec<TypeName>,
) -> Result<(), SchemaError> {
    let text = definition_of(type_name)?;
    let parsed = parse_definition(&type_name.package, text).map_err(|e| match e {
        SchemaError::BadLine { line, reason, .. } => SchemaError::BadLine {
            type_name: type_name.ros2_name(),
            line,
            reason,
        },
        other => other,
    })?;
    for field in parsed.fields {
        if let FieldType::Message(dep) = field.field_type {
            if seen.insert(dep.clone()) {
                order.push(dep.clone());
                visit(&dep, seen, order)?;
            }
        }
    }
    Ok(())
}

/// The full MCAP `ros2msg` schema text of a registered type: its definition,
/// then each dependency after a line of 80 `=` and `MSG: pkg/Type`.
pub fn full_schema_text(type_name: &str) -> Result<String, SchemaError> {
    let root = TypeName::parse(type_name)?;
    let mut text = definition_of(&root)?.to_string();
    for dep in dependencies(type_name)? {
        if !text.ends_with('\n') {
            text.push('\n');
        }
        text.push_str(DEFINITION_SEPARATOR);
        text.push_str("\nMSG: ");
        text.push_str(&dep.short_name());
        text.push('\n');
        text.push_str(definition_of(&dep)?);
    }
    Ok(text)
}

/// REP 2011 field type id of a primitive (`type_description_interfaces/FieldType`).
fn primitive_type_id(name: &str, bounded_string: bool) -> Option<u8> {
    Some(match name {
        "int8" => 2,
        "uint8" => 3,
        "int16" => 4,
        "uint16" => 5,
        "int32" => 6,
        "uint32" => 7,
        "int64" => 8,
        "uint64" => 9,
        "float32" => 10,
        "float64" => 11,
        "char" => 13,
        "bool" => 15,
        "byte" => 16,
        "string" if bounded_string => 21,
        "string" => 17,
        "wstring" if bounded_string => 22,
        "wstring" => 18,
        _ => return None,
    })
}

/// The type description JSON of one type as REP 2011 hashes it: fields in
/// order with type id, capacity, string capacity and nested type name
/// (constants and default values are not part of it; a type without fields
/// gets the placeholder `uint8 structure_needs_at_least_one_member`).
fn individual_description(type_name: &TypeName) -> Result<String, SchemaError> {
    let text = definition_of(type_name)?;
    let parsed = parse_definition(&type_name.package, text)?;
    let mut fields = Vec::new();
    for f in &parsed.fields {
        let (offset, capacity) = match f.array {
            ArrayKind::Scalar => (0, 0),
            ArrayKind::Fixed(n) => (48, n),
            ArrayKind::Bounded(n) => (96, n),
            ArrayKind::Unbounded => (144, 0),
        };
        let (base_id, nested) = match &f.field_type {
            FieldType::Message(t) => (1, t.ros2_name()),
            FieldType::Primitive(p) => (
                primitive_type_id(p, f.string_bound.is_some())
                    .ok_or_else(|| SchemaError::Unknown(format!("{p} (no REP 2011 type id)")))?,
                String::new(),
            ),
        };
        fields.push(format!(
            "{{\"name\": \"{}\", \"type\": {{\"type_id\": {}, \"capacity\": {capacity}, \"string_capacity\": {}, \"nested_type_name\": \"{nested}\"}}}}",
            f.name,
            u32::from(base_id) + offset,
            f.string_bound.unwrap_or(0),
        ));
    }
    if fields.is_empty() {
        fields.push(
            "{\"name\": \"structure_needs_at_least_one_member\", \"type\": {\"type_id\": 3, \"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": \"\"}}"
                .to_string(),
        );
    }
    Ok(format!(
        "{{\"type_name\": \"{}\", \"fields\": [{}]}}",
        type_name.ros2_name(),
        fields.join(", ")
    ))
}

/// The `RIHS01_<sha256>` type hash of a registered type (REP 2011), as
/// rosbag2 (Iron and later) stores in `type_description_hash`: the SHA-256
/// of the JSON of the type's description and of every type it references,
/// sorted by name, in Python's `json.dumps` spacing. Names are identifiers
/// and `/`, so the JSON needs no escaping.
pub fn type_hash_rihs01(type_name: &str) -> Result<String, SchemaError> {
    use sha2::{Digest, Sha256};
    let root = TypeName::parse(type_name)?;
    let mut referenced: Vec<TypeName> = dependencies(type_name)?;
    referenced.sort_by_key(|t| t.ros2_name());
    let referenced: Vec<String> = referenced
        .iter()
        .map(individual_description)
        .collect::<Result<_, _>>()?;
    let json = format!(
        "{{\"type_description\": {}, \"referenced_type_descriptions\": [{}]}}",
        individual_description(&root)?,
        referenced.join(", ")
    );
    let digest = Sha256::digest(json.as_bytes());
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    Ok(format!("RIHS01_{hex}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type_name_forms() {
        let t = TypeName::parse("sensor_msgs/msg/JointState").unwrap();
        assert_eq!(t.short_name(), "sensor_msgs/JointState");
        assert_eq!(TypeName::parse("sensor_msgs/JointState").unwrap(), t);
        assert_eq!(t.ros2_name(), "sensor_msgs/msg/JointState");
        assert!(TypeName::parse("JointState").is_err());
        assert!(TypeName::parse("a/srv/B/C").is_err());
        assert!(TypeName::parse("a/9b").is_err());
    }

    #[test]
    fn parses_arrays_constants_comments() {
        let text = "uint8 X=1 # one\nint32  Y = -2\nHeader header\nfloat64[] a\nfloat64[3] b\n\
                    string<=8[<=4] c\nOther o # same package\npkg2/T t\n# only a comment\n\
                    float64 d 0.5\n";
        let p = parse_definition("pkg", text).unwrap();
        assert_eq!(p.constants.len(), 2);
        assert_eq!(p.constants[1].name, "Y");
        assert_eq!(p.constants[1].value, "-2");
        let names: Vec<_> = p.fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["header", "a", "b", "c", "o", "t", "d"]);
        assert_eq!(
            p.fields[0].field_type,
            FieldType::Message(TypeName::parse("std_msgs/Header").unwrap())
        );
        assert_eq!(p.fields[1].array, ArrayKind::Unbounded);
        assert_eq!(p.fields[2].array, ArrayKind::Fixed(3));
        assert_eq!(p.fields[3].array, ArrayKind::Bounded(4));
        assert_eq!(
            p.fields[3].field_type,
            FieldType::Primitive("string".into())
        );
        assert_eq!(p.fields[3].string_bound, Some(8));
        assert_eq!(p.fields[2].string_bound, None);
        assert_eq!(
            p.fields[4].field_type,
            FieldType::Message(TypeName::parse("pkg/Other").unwrap())
        );
        assert!(parse_definition("pkg", "float64[x] a").is_err());
        assert!(parse_definition("pkg", "float64").is_err());
    }

    #[test]
    fn every_registered_type_resolves() {
        for name in known_types() {
            let text = full_schema_text(name).unwrap();
            assert!(text.starts_with(definition(name).unwrap()), "{name}");
        }
        assert_eq!(known_types().count(), 18);
    }

    #[test]
    fn modal_state_dependencies() {
        let deps = dependencies("geared_rotor_monitor_msgs/msg/ModalState").unwrap();
        let names: Vec<_> = deps.iter().map(TypeName::short_name).collect();
        assert_eq!(
            names,
            [
                "std_msgs/Header",
                "builtin_interfaces/Time",
                "geared_rotor_monitor_msgs/Mode"
            ]
        );
        assert!(matches!(
            full_schema_text("std_msgs/msg/String"),
            Err(SchemaError::Unknown(_))
        ));
    }

    #[test]
    fn rihs01_hashes_match_ros_2() {
        // Reference values: the hashes ROS 2 Jazzy's rosidl generates for these
        // types (identical to rosbags 0.11's `hash_rihs01`); every other type
        // is checked against rosbags by tests/bags/bag_write.rs.
        assert_eq!(
            type_hash_rihs01("std_msgs/msg/Float64").unwrap(),
            "RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a"
        );
        // rosbags 0.11 (`Stores.ROS2_JAZZY`), which gives the Float64 value above.
        assert_eq!(
            type_hash_rihs01("std_msgs/msg/Float32").unwrap(),
            "RIHS01_7170d3d8f841f7be3172ce5f4f59f3a4d7f63b0447e8b33327601ad64d83d6e2"
        );
        assert_eq!(
            type_hash_rihs01("builtin_interfaces/msg/Time").unwrap(),
            "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197"
        );
        assert!(type_hash_rihs01("nope_msgs/msg/Nothing").is_err());
    }
}

//! Offered QoS profiles as rosbag2 records them per topic
//! (`offered_qos_profiles`), reduced to what playback needs: reliability,
//! durability, history and depth.
//!
//! Owns parsing both recorded forms (a YAML string with integer enums, up to
//! metadata v8 and in MCAP channels of older recorders; a list with string
//! enums in metadata v9) and writing the v9 form, as a YAML string for MCAP
//! channel metadata and as a YAML list for `metadata.yaml`. Deadline,
//! lifespan and liveliness are written as the ROS 2 defaults (infinite,
//! automatic); they are not read back.

use crate::yaml::{self, Map, Value};

/// Reliability of a publisher.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Reliability {
    /// `system_default` (0).
    SystemDefault,
    /// `reliable` (1).
    Reliable,
    /// `best_effort` (2).
    BestEffort,
    /// `best_available` (4), Iron and later.
    BestAvailable,
    /// `unknown` (3) or anything unrecognised.
    Unknown,
}

/// Durability of a publisher.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Durability {
    /// `system_default` (0).
    SystemDefault,
    /// `transient_local` (1).
    TransientLocal,
    /// `volatile` (2).
    Volatile,
    /// `best_available` (4), Iron and later.
    BestAvailable,
    /// `unknown` (3) or anything unrecognised.
    Unknown,
}

/// History kind of a publisher.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum History {
    /// `system_default` (0).
    SystemDefault,
    /// `keep_last` (1), with [`QosProfile::depth`].
    KeepLast,
    /// `keep_all` (2).
    KeepAll,
    /// `unknown` (3) or anything unrecognised.
    Unknown,
}

/// The part of one publisher's QoS a bag player needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct QosProfile {
    /// Reliability.
    pub reliability: Reliability,
    /// Durability.
    pub durability: Durability,
    /// History kind.
    pub history: History,
    /// History depth (meaningful for keep-last).
    pub depth: u32,
}

impl QosProfile {
    /// Reliable, volatile, keep-last `depth`: the ROS 2 default for topics.
    pub fn reliable_volatile(depth: u32) -> Self {
        Self {
            reliability: Reliability::Reliable,
            durability: Durability::Volatile,
            history: History::KeepLast,
            depth,
        }
    }

    /// Reliable, transient-local, keep-last `depth` (latched state topics).
    pub fn reliable_transient_local(depth: u32) -> Self {
        Self {
            durability: Durability::TransientLocal,
            ..Self::reliable_volatile(depth)
        }
    }

    /// Best-effort, volatile, keep-last `depth` (sensor data).
    pub fn best_effort(depth: u32) -> Self {
        Self {
            reliability: Reliability::BestEffort,
            ..Self::reliable_volatile(depth)
        }
    }
}

/// Why a QoS text could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("offered_qos_profiles: {0}")]
pub struct QosError(pub String);

/// Parses `offered_qos_profiles` in either form: a YAML string (possibly
/// empty) or an already parsed YAML list.
pub fn parse_offered_qos(value: &Value) -> Result<Vec<QosProfile>, QosError> {
    match value {
        Value::Null => Ok(Vec::new()),
        Value::String(text) => parse_offered_qos_str(text),
        Value::Seq(items) => items.iter().map(parse_profile).collect(),
        other => Err(QosError(format!(
            "expected a YAML string or list, got {}",
            other.kind()
        ))),
    }
}

/// Parses `offered_qos_profiles` given as YAML text (MCAP channel metadata,
/// sqlite3 `topics.offered_qos_profiles`, metadata.yaml up to v8).
pub fn parse_offered_qos_str(text: &str) -> Result<Vec<QosProfile>, QosError> {
    if text.trim().is_empty() {
        return Ok(Vec::new());
    }
    let value: Value = yaml::from_str(text).map_err(|e| QosError(e.to_string()))?;
    match value {
        Value::String(_) => Err(QosError("a YAML string inside a YAML string".into())),
        other => parse_offered_qos(&other),
    }
}

fn parse_profile(item: &Value) -> Result<QosProfile, QosError> {
    let map = item
        .as_map()
        .ok_or_else(|| QosError(format!("a profile is {}, not a mapping", item.kind())))?;
    let field = |key: &str| map.get(key);
    let enum_of = |key: &str| -> Result<EnumValue, QosError> {
        match field(key) {
            None | Some(Value::Null) => Ok(EnumValue::Int(0)),
            Some(n @ (Value::Int(_) | Value::Float(_))) => n
                .as_i64()
                .map(EnumValue::Int)
                .ok_or_else(|| QosError(format!("{key}: not an integer"))),
            Some(Value::String(s)) => Ok(EnumValue::Name(s.to_ascii_lowercase())),
            Some(other) => Err(QosError(format!("{key}: {} is not an enum", other.kind()))),
        }
    };
    let reliability = match enum_of("reliability")? {
        EnumValue::Int(0) => Reliability::SystemDefault,
        EnumValue::Int(1) => Reliability::Reliable,
        EnumValue::Int(2) => Reliability::BestEffort,
        EnumValue::Int(4) => Reliability::BestAvailable,
        EnumValue::Name(n) => match n.as_str() {
            "system_default" => Reliability::SystemDefault,
            "reliable" => Reliability::Reliable,
            "best_effort" => Reliability::BestEffort,
            "best_available" => Reliability::BestAvailable,
            _ => Reliability::Unknown,
        },
        EnumValue::Int(_) => Reliability::Unknown,
    };
    let durability = match enum_of("durability")? {
        EnumValue::Int(0) => Durability::SystemDefault,
        EnumValue::Int(1) => Durability::TransientLocal,
        EnumValue::Int(2) => Durability::Volatile,
        EnumValue::Int(4) => Durability::BestAvailable,
        EnumValue::Name(n) => match n.as_str() {
            "system_default" => Durability::SystemDefault,
            "transient_local" => Durability::TransientLocal,
            "volatile" => Durability::Volatile,
            "best_available" => Durability::BestAvailable,
            _ => Durability::Unknown,
        },
        EnumValue::Int(_) => Durability::Unknown,
    };
    let history = match enum_of("history")? {
        EnumValue::Int(0) => History::SystemDefault,
        EnumValue::Int(1) => History::KeepLast,
        EnumValue::Int(2) => History::KeepAll,
        EnumValue::Name(n) => match n.as_str() {
            "system_default" => History::SystemDefault,
            "keep_last" => History::KeepLast,
            "keep_all" => History::KeepAll,
            _ => History::Unknown,
        },
        EnumValue::Int(_) => History::Unknown,
    };
    let depth = match field("depth") {
        None | Some(Value::Null) => 0,
        Some(n @ (Value::Int(_) | Value::Float(_))) => n
            .as_u64()
            .and_then(|d| u32::try_from(d).ok())
            .ok_or_else(|| {
                QosError(format!(
                    "depth {} is not a u32",
                    n.scalar_text().unwrap_or_default()
                ))
            })?,
        Some(other) => return Err(QosError(format!("depth is {}", other.kind()))),
    };
    Ok(QosProfile {
        reliability,
        durability,
        history,
        depth,
    })
}

enum EnumValue {
    Int(i64),
    Name(String),
}

fn reliability_name(r: Reliability) -> &'static str {
    match r {
        Reliability::SystemDefault => "system_default",
        Reliability::Reliable => "reliable",
        Reliability::BestEffort => "best_effort",
        Reliability::BestAvailable => "best_available",
        Reliability::Unknown => "unknown",
    }
}

fn durability_name(d: Durability) -> &'static str {
    match d {
        Durability::SystemDefault => "system_default",
        Durability::TransientLocal => "transient_local",
        Durability::Volatile => "volatile",
        Durability::BestAvailable => "best_available",
        Durability::Unknown => "unknown",
    }
}

fn history_name(h: History) -> &'static str {
    match h {
        History::SystemDefault => "system_default",
        History::KeepLast => "keep_last",
        History::KeepAll => "keep_all",
        History::Unknown => "unknown",
    }
}

/// "Infinite" duration as Jazzy's rosbag2 writes it (RMW_DURATION_INFINITE).
const INFINITE_SEC: u64 = 9_223_372_036;
const INFINITE_NSEC: u64 = 854_775_807;

fn duration_value(sec: u64, nsec: u64) -> Value {
    let mut m = Map::new();
    m.insert("sec", sec);
    m.insert("nsec", nsec);
    Value::Map(m)
}

/// The v9 list form (string enums) of the profiles, as a YAML value for
/// `metadata.yaml`. Key order is the one rosbag2 writes.
pub fn to_v9_value(profiles: &[QosProfile]) -> Value {
    Value::Seq(
        profiles
            .iter()
            .map(|p| {
                let mut m = Map::new();
                m.insert("history", history_name(p.history));
                m.insert("depth", u64::from(p.depth));
                m.insert("reliability", reliability_name(p.reliability));
                m.insert("durability", durability_name(p.durability));
                m.insert("deadline", duration_value(INFINITE_SEC, INFINITE_NSEC));
                m.insert("lifespan", duration_value(INFINITE_SEC, INFINITE_NSEC));
                m.insert("liveliness", "automatic");
                m.insert(
                    "liveliness_lease_duration",
                    duration_value(INFINITE_SEC, INFINITE_NSEC),
                );
                m.insert("avoid_ros_namespace_conventions", false);
                Value::Map(m)
            })
            .collect(),
    )
}

/// The v9 form as YAML text: what Jazzy's rosbag2 stores in the MCAP
/// channel metadata `offered_qos_profiles`. Empty for no profiles.
pub fn to_v9_string(profiles: &[QosProfile]) -> String {
    if profiles.is_empty() {
        return String::new();
    }
    // Serialising a plain Value cannot fail; fall back to empty (no profiles) if it did.
    yaml::to_string(&to_v9_value(profiles))
        .map(|s| s.trim_end().to_string())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    const V8_TEXT: &str = "- history: 3\n  depth: 0\n  reliability: 2\n  durability: 1\n  \
        deadline:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: 1\n  \
        avoid_ros_namespace_conventions: false";

    #[test]
    fn parses_integer_enums() {
        let q = parse_offered_qos_str(V8_TEXT).unwrap();
        assert_eq!(q.len(), 1);
        assert_eq!(q[0].reliability, Reliability::BestEffort);
        assert_eq!(q[0].durability, Durability::TransientLocal);
        assert_eq!(q[0].history, History::Unknown);
        assert_eq!(q[0].depth, 0);
    }

    #[test]
    fn v9_string_round_trips() {
        let profiles = [
            QosProfile::reliable_volatile(10),
            QosProfile::reliable_transient_local(1),
            QosProfile::best_effort(5),
        ];
        let text = to_v9_string(&profiles);
        assert!(text.contains("reliability: best_effort"), "{text}");
        assert!(text.contains("durability: transient_local"), "{text}");
        assert_eq!(parse_offered_qos_str(&text).unwrap(), profiles);
        assert_eq!(
            parse_offered_qos(&to_v9_value(&profiles)).unwrap(),
            profiles
        );
        assert_eq!(to_v9_string(&[]), "");
        assert_eq!(parse_offered_qos_str("").unwrap(), vec![]);
    }

    #[test]
    fn rejects_nonsense() {
        assert!(parse_offered_qos_str("- 3").is_err());
        assert!(parse_offered_qos_str("[unclosed").is_err());
        assert!(parse_offered_qos_str("- depth: -1").is_err());
    }
}

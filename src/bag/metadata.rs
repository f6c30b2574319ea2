//! `metadata.yaml` of a rosbag2 bag directory: reading versions 4 to 9 and
//! writing version 9 (the form Jazzy and later write).
//!
//! Owns the YAML layout only; which files to open and how to read them is the
//! reader's business. Fields a version lacks read as empty or zero.
//!
//! Bounds: the text is read within the YAML budget of [`crate::yaml`] (an alias
//! bomb ends there, with an error); the counts it gives (`message_count`, per
//! topic and per file) are reported, never used to size anything.

use std::path::Path;

use crate::yaml::{self, Map, Value};

use super::qos::{self, QosProfile};
use super::BagError;

/// Top-level key of metadata.yaml.
pub const TOP_KEY: &str = "rosbag2_bagfile_information";

/// Newest metadata version written here.
pub const WRITTEN_VERSION: u32 = 9;

/// One topic entry of `topics_with_message_count`.
#[derive(Debug, Clone, PartialEq)]
pub struct MetadataTopic {
    /// Topic name, e.g. `/rig/shaft_speed`.
    pub name: String,
    /// Message type, `pkg/msg/Type`.
    pub type_name: String,
    /// Serialization format, `cdr`.
    pub serialization_format: String,
    /// Offered QoS of the recorded publishers.
    pub offered_qos: Vec<QosProfile>,
    /// `RIHS01_<hex>` type hash (v8+), empty when unknown.
    pub type_description_hash: String,
    /// Messages of this topic in the bag.
    pub message_count: u64,
}

/// One entry of `files` (v5+).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MetadataFile {
    /// Path relative to the bag directory.
    pub path: String,
    /// First log time in the file, ns since epoch.
    pub starting_time_ns: i64,
    /// Last minus first log time, ns.
    pub duration_ns: i64,
    /// Messages in the file.
    pub message_count: u64,
}

/// The content of metadata.yaml.
#[derive(Debug, Clone, PartialEq)]
pub struct BagMetadata {
    /// Metadata format version (4..=9 read, 9 written).
    pub version: u32,
    /// `mcap` or `sqlite3`.
    pub storage_identifier: String,
    /// Storage files, relative to the bag directory.
    pub relative_file_paths: Vec<String>,
    /// First log time, ns since epoch.
    pub starting_time_ns: i64,
    /// Last minus first log time, ns.
    pub duration_ns: i64,
    /// Messages in the bag.
    pub message_count: u64,
    /// Topics with their counts.
    pub topics: Vec<MetadataTopic>,
    /// `""` or e.g. `zstd`.
    pub compression_format: String,
    /// `""`, `FILE` or `MESSAGE`.
    pub compression_mode: String,
    /// Per-file entries (v5+; empty before).
    pub files: Vec<MetadataFile>,
    /// `ros_distro` (v7+), empty when absent.
    pub ros_distro: String,
}

fn get<'a>(map: &'a Map, key: &str) -> Option<&'a Value> {
    map.get(key).filter(|v| !v.is_null())
}

fn get_str(map: &Map, key: &str) -> String {
    match get(map, key) {
        Some(Value::String(s)) => s.clone(),
        Some(n @ (Value::Int(_) | Value::Float(_))) => n.scalar_text().unwrap_or_default(),
        _ => String::new(),
    }
}

fn get_u64(map: &Map, key: &str) -> Result<u64, String> {
    match get(map, key) {
        None => Ok(0),
        Some(v) => v
            .as_u64()
            .ok_or_else(|| format!("{key} is not a non-negative integer")),
    }
}

fn get_nested_i64(map: &Map, key: &str, inner: &str) -> Result<i64, String> {
    match get(map, key) {
        None => Ok(0),
        Some(Value::Map(m)) => match get(m, inner) {
            None => Ok(0),
            Some(v) => v
                .as_i64()
                .ok_or_else(|| format!("{key}.{inner} is not an integer")),
        },
        Some(_) => Err(format!("{key} is not a mapping")),
    }
}

/// Parses the text of a metadata.yaml; `path` names it in errors.
pub fn parse_metadata(path: &Path, text: &str) -> Result<BagMetadata, BagError> {
    let invalid = |what: String| BagError::invalid(path, what);
    let root: Value = yaml::from_str(text).map_err(|e| invalid(format!("not valid YAML: {e}")))?;
    let info = root
        .as_map()
        .and_then(|m| get(m, TOP_KEY))
        .and_then(Value::as_map)
        .ok_or_else(|| invalid(format!("no `{TOP_KEY}` mapping at the top")))?;

    let version_u64 = get_u64(info, "version").map_err(&invalid)?;
    let version = u32::try_from(version_u64)
        .ok()
        .filter(|v| (4..=9).contains(v))
        .ok_or_else(|| {
            invalid(format!(
                "metadata version {version_u64} is not supported (4 to 9)"
            ))
        })?;

    let relative_file_paths = match get(info, "relative_file_paths") {
        None => Vec::new(),
        Some(Value::Seq(items)) => items
            .iter()
            .map(|v| {
                v.as_str()
                    .map(str::to_string)
                    .ok_or_else(|| invalid("relative_file_paths holds a non-string".into()))
            })
            .collect::<Result<_, _>>()?,
        Some(_) => return Err(invalid("relative_file_paths is not a list".into())),
    };

    let mut topics = Vec::new();
    if let Some(list) = get(info, "topics_with_message_count") {
        let items = list
            .as_seq()
            .ok_or_else(|| invalid("topics_with_message_count is not a list".into()))?;
        for (i, item) in items.iter().enumerate() {
            let entry = item.as_map().ok_or_else(|| {
                invalid(format!("topics_with_message_count[{i}] is not a mapping"))
            })?;
            let tm = get(entry, "topic_metadata")
                .and_then(Value::as_map)
                .ok_or_else(|| {
                    invalid(format!(
                        "topics_with_message_count[{i}] has no topic_metadata"
                    ))
                })?;
            let name = get_str(tm, "name");
            let offered_qos = match get(tm, "offered_qos_profiles") {
                None => Vec::new(),
                Some(v) => {
                    qos::parse_offered_qos(v).map_err(|e| invalid(format!("topic {name}: {e}")))?
                }
            };
            topics.push(MetadataTopic {
                type_name: get_str(tm, "type"),
                serialization_format: get_str(tm, "serialization_format"),
                offered_qos,
                type_description_hash: get_str(tm, "type_description_hash"),
                message_count: get_u64(entry, "message_count")
                    .map_err(|e| invalid(format!("topic {name}: {e}")))?,
                name,
            });
        }
    }

    let mut files = Vec::new();
    if let Some(Value::Seq(items)) = get(info, "files") {
        for (i, item) in items.iter().enumerate() {
            let entry = item
                .as_map()
                .ok_or_else(|| invalid(format!("files[{i}] is not a mapping")))?;
            let at = |e: String| invalid(format!("files[{i}]: {e}"));
            files.push(MetadataFile {
                path: get_str(entry, "path"),
                starting_time_ns: get_nested_i64(entry, "starting_time", "nanoseconds_since_epoch")
                    .map_err(at)?,
                duration_ns: get_nested_i64(entry, "duration", "nanoseconds").map_err(at)?,
                message_count: get_u64(entry, "message_count").map_err(at)?,
            });
        }
    }

    Ok(BagMetadata {
        version,
        storage_identifier: get_str(info, "storage_identifier"),
        relative_file_paths,
        starting_time_ns: get_nested_i64(info, "starting_time", "nanoseconds_since_epoch")
            .map_err(&invalid)?,
        duration_ns: get_nested_i64(info, "duration", "nanoseconds").map_err(&invalid)?,
        message_count: get_u64(info, "message_count").map_err(&invalid)?,
        topics,
        compression_format: get_str(info, "compression_format"),
        compression_mode: get_str(info, "compression_mode"),
        files,
        ros_distro: get_str(info, "ros_distro"),
    })
}

/// Reads and parses `<dir>/metadata.yaml`.
pub fn read_metadata(dir: &Path) -> Result<BagMetadata, BagError> {
    let path = dir.join("metadata.yaml");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| BagError::io(&path, "reading metadata.yaml", e))?;
    parse_metadata(&path, &text)
}

fn nested(key: &str, value: i64) -> Value {
    let mut m = Map::new();
    m.insert(key, value);
    Value::Map(m)
}

/// The inner mapping (without the top key) in version-9 layout, key order
/// as rosbag2 writes it. Always writes version 9, whatever `meta.version` says.
pub fn to_v9_value(meta: &BagMetadata) -> Value {
    let mut info = Map::new();
    info.insert("version", u64::from(WRITTEN_VERSION));
    info.insert("storage_identifier", meta.storage_identifier.clone());
    info.insert("duration", nested("nanoseconds", meta.duration_ns));
    info.insert(
        "starting_time",
        nested("nanoseconds_since_epoch", meta.starting_time_ns),
    );
    info.insert("message_count", meta.message_count);
    let topics = meta
        .topics
        .iter()
        .map(|t| {
            let mut tm = Map::new();
            tm.insert("name", t.name.clone());
            tm.insert("type", t.type_name.clone());
            tm.insert("serialization_format", t.serialization_format.clone());
            tm.insert("offered_qos_profiles", qos::to_v9_value(&t.offered_qos));
            tm.insert("type_description_hash", t.type_description_hash.clone());
            let mut entry = Map::new();
            entry.insert("topic_metadata", Value::Map(tm));
            entry.insert("message_count", t.message_count);
            Value::Map(entry)
        })
        .collect();
    info.insert("topics_with_message_count", Value::Seq(topics));
    info.insert("compression_format", meta.compression_format.clone());
    info.insert("compression_mode", meta.compression_mode.clone());
    info.insert(
        "relative_file_paths",
        Value::Seq(
            meta.relative_file_paths
                .iter()
                .map(|p| Value::from(p.as_str()))
                .collect(),
        ),
    );
    let files = meta
        .files
        .iter()
        .map(|f| {
            let mut m = Map::new();
            m.insert("path", f.path.clone());
            m.insert(
                "starting_time",
                nested("nanoseconds_since_epoch", f.starting_time_ns),
            );
            m.insert("duration", nested("nanoseconds", f.duration_ns));
            m.insert("message_count", f.message_count);
            Value::Map(m)
        })
        .collect();
    info.insert("files", Value::Seq(files));
    info.insert("custom_data", Value::Null);
    info.insert("ros_distro", meta.ros_distro.clone());
    Value::Map(info)
}

/// The `serialized_metadata` text of the MCAP `rosbag2` metadata record:
/// metadata.yaml's content without its top key.
pub fn to_serialized_metadata(meta: &BagMetadata) -> String {
    yaml::to_string(&to_v9_value(meta)).unwrap_or_default()
}

/// The full metadata.yaml text, version 9.
pub fn to_metadata_yaml(meta: &BagMetadata) -> String {
    let mut root = Map::new();
    root.insert(TOP_KEY, to_v9_value(meta));
    yaml::to_string(&Value::Map(root)).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bag::qos::{Durability, Reliability};

    const V5: &str = "rosbag2_bagfile_information:
  version: 5
  storage_identifier: sqlite3
  relative_file_paths:
    - b_0.db3
  duration:
    nanoseconds: 2000000000
  starting_time:
    nanoseconds_since_epoch: 1700000000000000000
  message_count: 3
  topics_with_message_count:
    - topic_metadata:
        name: /rig/shaft_speed
        type: std_msgs/msg/Float64
        serialization_format: cdr
        offered_qos_profiles: \"- history: 3\\n  depth: 0\\n  reliability: 1\\n  durability: 2\\n\"
      message_count: 3
  compression_format: \"\"
  compression_mode: \"\"
";

    #[test]
    fn reads_v5_with_string_qos() {
        let m = parse_metadata(Path::new("m.yaml"), V5).unwrap();
        assert_eq!(m.version, 5);
        assert_eq!(m.relative_file_paths, ["b_0.db3"]);
        assert_eq!(m.starting_time_ns, 1_700_000_000_000_000_000);
        assert_eq!(m.duration_ns, 2_000_000_000);
        assert_eq!(
            m.topics[0].offered_qos[0].reliability,
            Reliability::Reliable
        );
        assert_eq!(m.topics[0].offered_qos[0].durability, Durability::Volatile);
        assert!(m.files.is_empty());
    }

    #[test]
    fn v9_round_trips_and_rejects_versions() {
        let mut m = parse_metadata(Path::new("m.yaml"), V5).unwrap();
        m.version = 9;
        m.files.push(MetadataFile {
            path: "b_0.db3".into(),
            starting_time_ns: m.starting_time_ns,
            duration_ns: m.duration_ns,
            message_count: 3,
        });
        let text = to_metadata_yaml(&m);
        let back = parse_metadata(Path::new("m.yaml"), &text).unwrap();
        assert_eq!(back, m);
        let err = parse_metadata(
            Path::new("x/metadata.yaml"),
            &V5.replace("version: 5", "version: 3"),
        )
        .unwrap_err();
        assert!(err.to_string().contains("x/metadata.yaml"), "{err}");
        assert!(err.to_string().contains("version 3"), "{err}");
    }
}

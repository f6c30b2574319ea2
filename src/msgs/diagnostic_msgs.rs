//! `diagnostic_msgs` messages: `KeyValue`, `DiagnosticStatus`, `DiagnosticArray`.

use serde::{Deserialize, Serialize};

use super::Header;

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    /// What is measured.
    pub key: String,
    /// Its value, as text.
    pub value: String,
}
super::ros_message!(KeyValue, "diagnostic_msgs", "KeyValue");

/// `diagnostic_msgs/msg/DiagnosticStatus`. `level` is a `byte` in the .msg,
/// which ROS 2 maps to an IDL `octet`: one unsigned byte on the wire.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// [`DiagnosticStatus::OK`] .. [`DiagnosticStatus::STALE`].
    pub level: u8,
    /// Name of the component, `<node>: <part>` by convention.
    pub name: String,
    /// One readable line.
    pub message: String,
    /// Which piece of hardware this is about.
    pub hardware_id: String,
    /// Measurements.
    pub values: Vec<KeyValue>,
}
super::ros_message!(DiagnosticStatus, "diagnostic_msgs", "DiagnosticStatus");

impl DiagnosticStatus {
    /// Level OK.
    pub const OK: u8 = 0;
    /// Level WARN.
    pub const WARN: u8 = 1;
    /// Level ERROR.
    pub const ERROR: u8 = 2;
    /// Level STALE.
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/msg/DiagnosticArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// Stamp of the report.
    pub header: Header,
    /// One status per component.
    pub status: Vec<DiagnosticStatus>,
}
super::ros_message!(DiagnosticArray, "diagnostic_msgs", "DiagnosticArray");

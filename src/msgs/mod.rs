//! Message structs that mirror ROS 2 `.msg` definitions field for field.
//!
//! Owns: the serde structs for every message the node reads or writes, in
//! `.msg` field order (CDR is positional, so order *is* the wire format), and
//! each struct's ROS type name via [`RosMessage`]. Our own messages mirror
//! `msg/*.msg` in this repository; `tests/ros/ros_msgs.rs` parses those files and
//! fails when a struct drifts from them.
//!
//! Must not: contain DDS handles or node logic. These are plain data.

pub mod builtin_interfaces;
pub mod diagnostic_msgs;
pub mod geometry_msgs;
pub mod monitor;
pub mod rosgraph_msgs;
pub mod sensor_msgs;
pub mod std_msgs;

pub use builtin_interfaces::Time;
pub use diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
pub use geometry_msgs::{Vector3, Wrench, WrenchStamped};
pub use monitor::{
    CriticalSpeedAlert, CriticalSpeedAlerts, CriticalSpeedMargin, CriticalSpeedMargins, ModalState,
    Mode, EXCITATION_EXCITED, EXCITATION_NOT_EXCITED, EXCITATION_UNKNOWN, LEVEL_ERROR, LEVEL_OK,
    LEVEL_STALE, LEVEL_WARN,
};
pub use rosgraph_msgs::Clock;
pub use sensor_msgs::JointState;
pub use std_msgs::{Float32, Float64, Header};

/// A Rust struct that is the wire image of one ROS 2 message type.
pub trait RosMessage:
    serde::Serialize + serde::de::DeserializeOwned + Clone + Default + Send + Sync + 'static
{
    /// ROS package of the type, e.g. `"std_msgs"`.
    const PACKAGE: &'static str;
    /// Type name inside the package, e.g. `"Float64"`.
    const NAME: &'static str;

    /// The type as ROS tools spell it: `pkg/msg/Name`.
    fn ros_type() -> String {
        format!("{}/msg/{}", Self::PACKAGE, Self::NAME)
    }
}

/// Implements [`RosMessage`] for a struct.
macro_rules! ros_message {
    ($ty:ty, $pkg:literal, $name:literal) => {
        impl $crate::msgs::RosMessage for $ty {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = $name;
        }
    };
}
pub(crate) use ros_message;

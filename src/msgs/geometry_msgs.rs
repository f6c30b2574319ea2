//! `geometry_msgs` messages: `Vector3`, `Wrench`, `WrenchStamped`.

use serde::{Deserialize, Serialize};

use super::Header;

/// `geometry_msgs/msg/Vector3`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
}
super::ros_message!(Vector3, "geometry_msgs", "Vector3");

/// `geometry_msgs/msg/Wrench`: force (N) and torque (N·m).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    /// Force, N.
    pub force: Vector3,
    /// Torque, N·m.
    pub torque: Vector3,
}
super::ros_message!(Wrench, "geometry_msgs", "Wrench");

/// `geometry_msgs/msg/WrenchStamped`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WrenchStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The wrench.
    pub wrench: Wrench,
}
super::ros_message!(WrenchStamped, "geometry_msgs", "WrenchStamped");

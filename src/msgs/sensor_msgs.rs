//! `sensor_msgs/msg/JointState`.

use serde::{Deserialize, Serialize};

use super::Header;

/// `sensor_msgs/msg/JointState`: per joint name, position (rad), velocity
/// (rad/s) and effort (N·m); any of the three arrays may be empty.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Stamp and frame.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions, rad.
    pub position: Vec<f64>,
    /// Velocities, rad/s.
    pub velocity: Vec<f64>,
    /// Efforts, N·m for revolute joints.
    pub effort: Vec<f64>,
}
super::ros_message!(JointState, "sensor_msgs", "JointState");

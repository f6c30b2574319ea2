//! `std_msgs` messages: `Header`, `Float64`, `Float32`.

use serde::{Deserialize, Serialize};

use super::Time;

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Time of the data.
    pub stamp: Time,
    /// Coordinate frame of the data.
    pub frame_id: String,
}
super::ros_message!(Header, "std_msgs", "Header");

/// `std_msgs/msg/Float64`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Float64 {
    /// The value.
    pub data: f64,
}
super::ros_message!(Float64, "std_msgs", "Float64");

/// `std_msgs/msg/Float32` (read from bags only, e.g. a vibration amplitude).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Float32 {
    /// The value.
    pub data: f32,
}
super::ros_message!(Float32, "std_msgs", "Float32");

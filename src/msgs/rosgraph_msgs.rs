//! `rosgraph_msgs/msg/Clock`: what `ros2 bag play --clock` and simulators
//! publish on `/clock`.

use serde::{Deserialize, Serialize};

use super::Time;

/// `rosgraph_msgs/msg/Clock`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    /// The current simulated time.
    pub clock: Time,
}
super::ros_message!(Clock, "rosgraph_msgs", "Clock");

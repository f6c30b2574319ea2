//! The ROS 2 shell over loopback DDS, each test on a domain of its own: messages and
//! QoS, the node on its topics and with bad input, several publishers, bags played
//! over DDS and `/clock`, the live dashboard, launch scripts and the installed
//! package, and rclpy peers (Fast DDS) as ROS users run them.
//!
//! One test binary (one link of the library) for all of these; each module is
//! the former test file of that name.

#[path = "../common/mod.rs"]
mod common;
#[path = "../ros_common/mod.rs"]
mod ros_common;

mod bag_play;
mod dashboard_live;
mod node_bags;
mod node_launch_ros;
mod node_launch_script;
mod node_quiet_shutdown;
mod play_clock;
mod ros_config;
mod ros_interfaces_rclpy;
mod ros_interop_rclpy;
mod ros_launch_script;
mod ros_msgs;
mod ros_node_bad_input;
mod ros_node_sources;
mod ros_node_topics;
mod workspace;

//! The ROS 2 shell: everything between DDS and the engine port.
//!
//! - [`params`]: the monitor's parameters as `ros2_client` values (the table,
//!   files, `--ros-args` and validation are DDS-free, in [`crate::params`])
//! - [`param_services`]: the six parameter services, with descriptions and ranges
//! - [`context`]: DDS participant from `ROS_DOMAIN_ID` / discovery range
//! - [`qos`]: the QoS profile of each topic
//! - the engine boundary ([`crate::session::MonitorPort`]), the input rules,
//!   `/diagnostics` and the session loop shared with the replay live in
//!   [`crate::session`]; this module is the DDS side of it
//! - [`worker`]: the engine thread and its ordered input queue
//! - [`sources`]: which writers feed each input, and other-type publishers on it
//! - [`log`]: rate-limited rosout/tracing warnings
//! - [`node`]: [`node::run_node`], the node itself
//! - [`player`]: `play`, a bag published over DDS with its recorded timing and QoS
//!
//! Decisions: `docs/decisions/ros-*.md`.

pub mod context;
pub mod log;
pub mod node;
pub mod param_services;
pub mod params;
pub mod player;
pub mod qos;
pub mod sources;
pub mod worker;

pub use context::DdsEnv;
pub use node::{run_node, run_node_until, NodeError, DEFAULT_NODE_NAME};

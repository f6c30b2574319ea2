//! rosbag2 bags: reading MCAP and sqlite3 bags (files or bag directories),
//! writing MCAP bags that ROS 2 tools, `rosbags` and Foxglove open, CDR
//! payloads, the message definitions we write, and the `ros2 bag play`
//! timing rules as a pure schedule.
//!
//! This module does file I/O only: no DDS, no clocks, no physics. Message
//! structs live elsewhere; here payloads are raw CDR bytes plus
//! [`cdr::decode`]/[`cdr::encode`] for any serde type.

pub mod cdr;
mod error;
mod mcap_check;
mod mcap_file;
pub mod metadata;
pub mod play_schedule;
pub mod qos;
pub mod reader;
pub mod schema;
mod sqlite_file;
pub mod writer;

pub use error::BagError;
pub use play_schedule::{
    playback_qos, PlayError, PlayItem, PlayOptions, PlaySchedule, ScheduledMessage, StreamTiming,
};
pub use qos::{Durability, History, QosProfile, Reliability};
pub use reader::{
    read_all, Bag, Messages, RawMessage, SkippedTopic, StorageKind, TopicInfo, TypeFilter,
};
pub use writer::{BagWriter, TopicId, WriteSummary, WriterOptions};

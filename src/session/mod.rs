//! The monitor session: the shell around the engine that the live node and
//! the offline replay share.
//!
//! Owns: [`monitor_session`] (what both shells do between their inputs and
//! outputs: decoding by declared type, input counters, `/diagnostics`,
//! written to an [`OutputSink`]), [`input`] (messages → samples),
//! [`diagnostics`] (the `/diagnostics` layout), [`MonitorPort`] (the synchronous boundary the shells drive) and
//! [`EnginePort`] (the engine behind it, turning its state into our
//! messages and diagnostics), [`replay`] (a recorded bag through the port,
//! as fast as the CPU allows, into an MCAP bag and CSV), [`live`] (the contract
//! with a viewer watching a replay as it runs, paced to bag time) and
//! [`campaign`] (many bags replayed in parallel, one summary), [`search_ahead`]
//! (a replay's critical-speed searches run ahead of the samples that need them).
//!
//! Builds with the `bag` feature alone: no DDS crate below this line. The node
//! (`ros`) drives the same session over DDS; the DDS bag player is `ros::player`.
//!
//! Must not: decide anything the engine decides, or touch DDS; `bag` stays pure
//! rosbag2 I/O and `monitor` stays free of messages, DDS and files — this
//! module is where they meet.

pub mod campaign;
pub mod diagnostics;
pub mod engine_port;
pub mod input;
pub mod live;
pub mod monitor_session;
pub mod port;
pub mod replay;
pub mod search_ahead;

pub use engine_port::EnginePort;
pub use monitor_session::{
    topics, InputKind, InputMsg, Mirrored, MonitorSession, OutputMirror, OutputSink, OutputTopic,
    Severity, ShellHealth, TICK_PERIOD_NS,
};
pub use port::{MonitorPort, PortOutput, PortStatus};

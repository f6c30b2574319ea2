//! The online monitor engine: input checks, recompute policy, critical-speed
//! margins at the operating point and the alert state machine.
//!
//! Owns:
//! - [`engine::Engine`], the pure, deterministic core: it keeps the latest
//!   valid speed and load, rejects and counts bad samples, recomputes the modes
//!   when the operating point moved beyond a deadband (rate-limited in stamp
//!   time), looks up the critical speeds for the current load (cached per load
//!   bucket), and runs one [`alert::AlertMachine`] per (order, mode) pair;
//! - [`analyzer::Analyzer`], the engine's view of the physics, and
//!   [`system::SystemAnalyzer`], its implementation over `fem`/`modal`/`analysis`
//!   (with [`search`], the monitor's critical-speed search, the only places that
//!   call into `analysis`);
//! - [`port::EnginePort`], the engine behind the node's [`crate::ros::MonitorPort`]:
//!   conversion of assessments to our messages and diagnostics key/values.
//!
//! Must not: do I/O, read clocks (except [`port`] timing solves for a
//! diagnostics value that feeds no decision), spawn threads, or know DDS.
//! Time enters only as the stamps of samples and ticks.
//!
//! Decisions: `docs/decisions/monitor-*.md`.

pub mod alert;
pub mod analyzer;
pub mod config;
pub mod engine;
pub mod port;
pub mod search;
pub mod system;
pub mod trend;

pub use analyzer::{Analyzer, CriticalSpeed, ModalSnapshot, ModeInfo, Order};
pub use config::EngineConfig;
pub use engine::{Assessment, Counters, Engine, EngineError, PairAssessment, StepOutput};
pub use port::EnginePort;
pub use system::SystemAnalyzer;

#[cfg(test)]
mod tests;

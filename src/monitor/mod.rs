//! The online monitor engine: input checks, recompute policy, critical-speed
//! margins at the operating point, coverage, and the alert state machine.
//!
//! Owns:
//! - [`engine::Engine`], the pure, deterministic core: it keeps the latest valid
//!   speed and load, rejects and counts bad samples, recomputes the reported modes
//!   when the operating point moved beyond a deadband (rate-limited in stamp time),
//!   looks up the critical speeds of the current load (cached per load bucket,
//!   searched over every mode a watched order can reach), and runs one
//!   [`alert::AlertMachine`] per (order, critical speed) pair, plus a coverage pair
//!   per order the analysis cannot vouch for;
//! - the engine's vocabulary: [`Level`], [`EngineConfig`] with its defaults and
//!   validation, the typed analyzer data and errors ([`analyzer`]);
//! - [`analyzer::Analyzer`], the engine's view of the physics, and
//!   [`system::SystemAnalyzer`], its implementation over `modal` and `analysis`;
//! - the severity of each crossing travels with its critical speed
//!   ([`analyzer::CriticalCrossing::severity`], computed by `analysis::severity` in each
//!   critical-speed search); a pair judged not excited is reported, never alerted.
//!
//! The port that turns assessments into our messages and diagnostics key/values is
//! the shell's (`session::engine_port`).
//!
//! Must not: do I/O, read clocks, spawn threads, or know DDS. Time enters only as the
//! stamps of samples and ticks.
//!
//! Decisions: `docs/decisions/monitor-*.md`.

pub mod alert;
pub mod analyzer;
pub mod config;
pub mod engine;
pub mod level;
pub mod system;
pub mod trend;

pub use analyzer::{
    Analyzer, AnalyzerError, CriticalCrossing, ModalSnapshot, ModeInfo, Order, Search,
};
pub use config::{ConfigError, EngineConfig};
pub use engine::{
    Assessment, Counters, Engine, EngineError, PairAssessment, PairTarget, Rejection, StepOutput,
    Uncovered,
};
pub use level::Level;
pub use system::SystemAnalyzer;

#[cfg(test)]
pub(crate) mod tests;

//! What the engine needs of the physics, as a trait, so the alert logic can
//! be tested with synthetic modes and critical speeds.
//!
//! Owns: [`Analyzer`] and the typed data it returns ([`ModalSnapshot`],
//! [`ModeInfo`], [`Order`], [`CriticalCrossing`], [`Search`]) and its error.
//! Must not: keep state that changes results between calls beyond round-off (the
//! live node and the offline replay must agree), know messages or strings of the
//! shells.

use crate::analysis::Severity;
use crate::modal::{EnergyShares, ModeKind, Whirl};
use thiserror::Error;

/// An excitation order: excitation Hz = `per_rev` · |speed_rpm| / 60.
#[derive(Clone, Debug, PartialEq)]
pub struct Order {
    /// Readable name, e.g. "mesh A 1×".
    pub name: String,
    /// Events per revolution of the reference shaft.
    pub per_rev: f64,
}

impl Order {
    /// Excitation frequency at `speed_rpm`, Hz.
    pub fn frequency_hz(&self, speed_rpm: f64) -> f64 {
        self.per_rev * speed_rpm.abs() / 60.0
    }
}

/// One mode at the operating point.
#[derive(Clone, Debug, PartialEq)]
pub struct ModeInfo {
    /// Position in [`ModalSnapshot::modes`] (sorted by frequency).
    pub index: u32,
    /// Undamped natural frequency, Hz.
    pub frequency_hz: f64,
    /// Damped natural frequency, Hz.
    pub damped_frequency_hz: f64,
    pub damping_ratio: f64,
    pub log_dec: f64,
    /// Real eigenvalue.
    pub overdamped: bool,
    /// Zero eigenvalue.
    pub rigid_body: bool,
    pub whirl: Whirl,
    /// Forward share of the lateral orbits, 0..1.
    pub forward_fraction: f64,
    pub kind: ModeKind,
    pub energy: EnergyShares,
}

/// The modes at one operating point.
#[derive(Clone, Debug, PartialEq)]
pub struct ModalSnapshot {
    /// Reference-shaft speed of the solve, rpm.
    pub speed_rpm: f64,
    /// Input torque of the solve, N·m.
    pub load_nm: f64,
    /// Mean mesh stiffness per helix at this load, N/m.
    pub mesh_stiffness_n_per_m: Vec<f64>,
    /// By frequency.
    pub modes: Vec<ModeInfo>,
    /// Every mode passed the modal session's a-posteriori checks.
    pub verified: bool,
}

/// A critical speed: where an order line meets a mode's damped-frequency curve.
#[derive(Clone, Debug, PartialEq)]
pub struct CriticalCrossing {
    /// Name of the order ([`Order::name`]).
    pub order: String,
    /// Index of the mode at the critical speed (as `modal` lists the modes there).
    pub mode_index: u32,
    /// Reference-shaft speed of the crossing, rpm.
    pub speed_rpm: f64,
    /// Damped natural frequency there (= the order's frequency), Hz.
    pub frequency_hz: f64,
    /// Undamped natural frequency there, Hz.
    pub undamped_frequency_hz: f64,
    pub damping_ratio: f64,
    /// API 684 amplification factor.
    pub amplification_factor: f64,
    pub whirl: Whirl,
    pub kind: ModeKind,
    /// How hard the order drives the mode here (`analysis::severity`); a crossing
    /// judged not excited is reported, not alerted.
    pub severity: Severity,
}

/// The critical speeds of one load over [0, `hi_rpm`], and how far up in frequency
/// the modes behind them are complete.
#[derive(Clone, Debug, PartialEq)]
pub struct Search {
    pub criticals: Vec<CriticalCrossing>,
    /// Every mode of the model with a damped frequency up to this was examined, Hz;
    /// below the band asked for only when the model has no modes above it.
    pub covered_hz: f64,
}

/// Why the physics could not answer.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum AnalyzerError {
    #[error("modal solve at {speed_rpm:.1} rpm, {load_nm:.1} N·m: {reason}")]
    Solve {
        speed_rpm: f64,
        load_nm: f64,
        reason: String,
    },
    #[error("critical-speed search at {load_nm:.1} N·m over 0–{hi_rpm:.0} rpm: {reason}")]
    Search {
        load_nm: f64,
        hi_rpm: f64,
        reason: String,
    },
}

/// The physics the engine calls. The engine never panics on an error.
pub trait Analyzer: Send {
    /// The model's excitation orders (all of them; the engine filters).
    fn orders(&self) -> Vec<Order>;
    /// The lowest `mode_count` modes at (`speed_rpm`, `load_nm`).
    fn solve(
        &mut self,
        speed_rpm: f64,
        load_nm: f64,
        mode_count: usize,
    ) -> Result<ModalSnapshot, AnalyzerError>;
    /// Critical speeds of `orders` in [0, `hi_rpm`] at `load_nm`, of every mode whose
    /// damped frequency is at most `band_hz`. Must depend on its arguments only (the
    /// engine caches it).
    fn critical_speeds(
        &mut self,
        load_nm: f64,
        hi_rpm: f64,
        band_hz: f64,
        orders: &[Order],
    ) -> Result<Search, AnalyzerError>;
    /// Required separation margin, % (API 684 lateral from the amplification
    /// factor, API 617 torsional 10 %), for a critical lying above (`above`) or below
    /// the operating speed.
    fn required_margin_percent(&self, critical: &CriticalCrossing, above: bool) -> f64;
    /// The operating envelope, rpm (min, max of trip and maximum continuous).
    fn envelope_rpm(&self) -> (f64, f64);
    /// The machine's rated input torque, N·m, if known (prewarmed at start).
    fn rated_load_nm(&self) -> Option<f64> {
        None
    }
    /// A second analyzer over the same physics whose [`Analyzer::critical_speeds`]
    /// gives what this one's gives, to run searches on another thread (the engine's
    /// detached mode); None when there is none.
    fn searcher(&self) -> Option<Box<dyn Analyzer>> {
        None
    }
}

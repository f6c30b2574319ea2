//! What the engine needs of the physics, as a trait, so the alert logic can
//! be tested with synthetic modes and critical speeds.
//!
//! Owns: [`Analyzer`] and the plain data it returns ([`ModalSnapshot`],
//! [`ModeInfo`], [`Order`], [`CriticalSpeed`]). Must not: keep state that
//! changes results between calls (an analyzer is a pure function of its
//! arguments, so the live node and the offline replay agree).

/// An excitation order: excitation Hz = `per_rev` · speed_rpm / 60.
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
        self.per_rev * speed_rpm / 60.0
    }
}

/// One mode at the operating point, with what the messages report.
#[derive(Clone, Debug, PartialEq)]
pub struct ModeInfo {
    /// Position in [`ModalSnapshot::modes`] (sorted by frequency).
    pub index: u32,
    /// Undamped natural frequency, Hz.
    pub frequency_hz: f64,
    /// Damped natural frequency, Hz.
    pub damped_frequency_hz: f64,
    /// ζ.
    pub damping_ratio: f64,
    /// Logarithmic decrement.
    pub log_dec: f64,
    /// Real eigenvalue.
    pub overdamped: bool,
    /// Zero eigenvalue.
    pub rigid_body: bool,
    /// forward | backward | mixed | none.
    pub whirl: String,
    /// Forward share of the lateral orbits, 0..1.
    pub forward_fraction: f64,
    /// lateral | axial | torsional | coupled | rigid_body.
    pub kind: String,
    /// Energy shares.
    pub lateral_energy: f64,
    /// Energy shares.
    pub axial_energy: f64,
    /// Energy shares.
    pub torsional_energy: f64,
}

impl ModeInfo {
    /// A mode that can be excited into resonance: not rigid-body, not overdamped.
    pub fn in_band(&self) -> bool {
        !self.rigid_body
            && !self.overdamped
            && self.frequency_hz.is_finite()
            && self.frequency_hz > 0.0
    }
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
}

/// A critical speed: where an order line meets a mode's frequency curve.
#[derive(Clone, Debug, PartialEq)]
pub struct CriticalSpeed {
    /// Name of the order ([`Order::name`]).
    pub order: String,
    /// Reference-shaft speed of the crossing, rpm.
    pub speed_rpm: f64,
    /// Damped natural frequency there (= the order's frequency), Hz.
    pub frequency_hz: f64,
    /// Undamped natural frequency there, Hz (what modes are matched on).
    pub undamped_frequency_hz: f64,
    /// ζ of the mode there.
    pub damping_ratio: f64,
    /// API 684 amplification factor.
    pub amplification_factor: f64,
    /// Whirl there.
    pub whirl: String,
    /// Kind there.
    pub kind: String,
}

/// The physics the engine calls. Errors are readable texts (they end up in
/// diagnostics); the engine never panics on them.
pub trait Analyzer: Send {
    /// The model's excitation orders (all of them; the engine filters).
    fn orders(&self) -> Vec<Order>;
    /// Modes at (`speed_rpm`, `load_nm`), the lowest `mode_count`.
    fn solve(
        &self,
        speed_rpm: f64,
        load_nm: f64,
        mode_count: usize,
    ) -> Result<ModalSnapshot, String>;
    /// Critical speeds of `orders` in [`lo_rpm`, `hi_rpm`] at `load_nm`, for
    /// the modes among the lowest `mode_count`. Must depend on its arguments
    /// only (the engine caches it).
    fn critical_speeds(
        &self,
        load_nm: f64,
        lo_rpm: f64,
        hi_rpm: f64,
        orders: &[Order],
        mode_count: usize,
    ) -> Result<Vec<CriticalSpeed>, String>;
    /// Required separation margin, % (API 684 lateral from the amplification
    /// factor, API 617 torsional 10 %), for `critical` lying above
    /// (`above = true`) or below the operating speed.
    fn required_margin_percent(&self, critical: &CriticalSpeed, above: bool) -> f64;
    /// Speed window the critical-speed search always covers, rpm (the
    /// operating envelope); the engine widens it around the current speed.
    fn envelope_rpm(&self) -> (f64, f64);
    /// The machine's rated input torque, N·m, if known (prewarmed at start).
    fn rated_load_nm(&self) -> Option<f64> {
        None
    }
}

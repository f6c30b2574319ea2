//! Modal analysis of M q̈ + (C + Σ_s Ω_s G_s) q̇ + K q = 0.
//!
//! Owns the eigen-solution — the dense state-space solve ([`solve`], [`dense`]), the
//! shift-invert Arnoldi on the sparse pencil ([`arnoldi`]) and the continuation of
//! the lowest modes from one operating point to the next ([`continuation`]), chosen
//! and verified by a [`ModalSession`] ([`session`], [`verify`]) — the per-mode
//! quantities (frequency, damping, whirl, kind: [`classify`]) and the immutable
//! [`ModalResult`]. It reads matrices from `fem` and knows nothing of files, topics or
//! plots.
//!
//! Inside, the layers point one way: [`kernel`] (options, errors, roots → modes) and
//! [`classify`] at the bottom; the helpers `sparse` (factorisations of the pencil),
//! `cluster` (degenerate clusters), [`crossing`] (polishing, bordered Newton) and
//! [`verify`] above them; the solvers [`dense`], [`arnoldi`] and [`continuation`] on
//! those — the one solver that calls another is the continuation, which starts from
//! and falls back to the plain dense answer by design; [`session`] on top.

pub mod arnoldi;
pub(crate) mod banded;
pub mod classify;
pub(crate) mod cluster;
pub mod continuation;
pub mod crossing;
pub mod dense;
pub mod kernel;
pub mod session;
pub(crate) mod sparse;
pub mod verify;

pub use classify::{mac, EnergyShares, ModeKind, Whirl};
pub use continuation::{
    polish_mode, Continuation, ContinuationOptions, ContinuationStats, Fallback, UpdateKind,
};
pub use dense::{
    check_dense_fits, dense_memory_bytes, rigid_body_count, solve, solve_matrices, solve_sparse,
};
pub use kernel::{ModalError, ModalOptions};
pub use session::{Method, MethodChoice, ModalSession, SessionStats, Want};

use num_complex::Complex64;
use serde::Serialize;

/// Which eigen-solver a [`ModalSession`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Solver {
    /// The full dense state-space solve at every point ([`solve`]).
    Dense,
    /// The session's choice for the want and the model: continuation
    /// ([`continuation`]) or shift-invert Arnoldi ([`arnoldi`]) for the lowest modes,
    /// each verified and equal to the dense solve to 1e-6 on what it reports.
    #[default]
    Fast,
}

/// One mode. Frequencies in Hz.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mode {
    /// Position in [`ModalResult::modes`], sorted by `frequency_hz`.
    pub index: usize,
    /// Eigenvalue λ = σ + iω, rad/s: ω > 0 for an oscillating mode; for an overdamped
    /// root the exact value, whose ω is 0 or, for the two roots of a pair near
    /// critical damping, ±|ω| ≤ 1e-2 |λ|; 0 for a rigid-body mode.
    #[serde(skip)]
    pub eigenvalue: Complex64,
    /// Undamped natural frequency |λ|/2π.
    pub frequency_hz: f64,
    /// Damped natural frequency |ω|/2π (0 for an overdamped or rigid-body root).
    pub damped_frequency_hz: f64,
    /// ζ = −σ/|λ| (1 for an overdamped root, 0 for a rigid-body mode).
    pub damping_ratio: f64,
    /// 2πζ/√(1 − ζ²); infinite when overdamped (serialised as null).
    pub log_dec: f64,
    /// Real eigenvalue: no oscillation.
    pub overdamped: bool,
    /// Zero eigenvalue: free rigid-body motion (reported as 0 Hz).
    pub rigid_body: bool,
    pub whirl: Whirl,
    /// Energy-weighted share of the lateral orbits that turn with their shaft's spin.
    pub forward_fraction: f64,
    pub kind: ModeKind,
    pub energy: EnergyShares,
    /// Relative residual of (λ, shape) in the quadratic problem ([`verify`]): about the
    /// relative error of λ for a simple root.
    pub relative_residual: f64,
    /// ‖P(λ)φ‖ / ‖(|λ|²|M| + |λ||D| + |K|)|φ|‖: at round-off (≲ 1e-13) when the pair is
    /// exact for this problem's own entries, whatever cancellation inflates the
    /// relative residual ([`verify`]).
    pub componentwise_residual: f64,
    /// Right eigenvector, displacement part (one entry per DOF), scaled so the
    /// largest entry is 1 + 0i.
    #[serde(skip)]
    pub shape: Vec<Complex64>,
}

/// All modes at one operating point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModalResult {
    pub speed_rpm: f64,
    pub load_nm: f64,
    pub dof: usize,
    /// Every mode passed the a-posteriori checks ([`verify`]).
    pub verified: bool,
    /// Largest relative residual of an oscillating mode.
    pub worst_residual: f64,
    /// Sorted by `frequency_hz`, rigid-body modes first.
    pub modes: Vec<Mode>,
}

impl ModalResult {
    /// A result of `modes` with its verification filled in.
    pub fn checked(speed_rpm: f64, load_nm: f64, dof: usize, modes: Vec<Mode>) -> Self {
        let f = verify::check(&modes);
        Self {
            speed_rpm,
            load_nm,
            dof,
            verified: f.passed(),
            worst_residual: f.worst_residual,
            modes,
        }
    }
}

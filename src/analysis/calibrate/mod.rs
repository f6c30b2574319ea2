//! Model updating: named parameters of a machine file fitted to measured (or
//! published) modal targets by bounded Levenberg–Marquardt.
//!
//! Owns: parameter paths on the parsed YAML value tree (`bearings[0].stiffness.x_x`,
//! `shafts[1].elements[2].outer_diameter_mm`), the targets (mode frequency with an
//! optional kind / whirl / overdamped selector, damping ratio, critical speed on an
//! excitation order, a band the model must keep clear of modes), mode pairing across iterations (MAC with the last shape, or
//! nearest frequency), eigenvalue sensitivities, the fit, its identifiability
//! report and the updated file with every calibrated value marked.
//!
//! Every trial parameter vector is written into the value tree and re-parsed by
//! [`Model::from_yaml_str`], so the normal validation applies to each trial model.
//! Modes come from the modal session ([`ModalSession`]).
//!
//! **Sensitivities** (first-order perturbation of the quadratic eigenproblem
//! P(λ)φ = (λ²M + λD + K)φ = 0 with left vector ψ, ψᴴP(λ) = 0):
//!
//! dλ/dp = −ψᴴ(λ² ∂M/∂p + λ ∂D/∂p + ∂K/∂p)φ / ψᴴ(2λM + D)φ            (S1)
//!
//! with ∂M/∂p, ∂D/∂p, ∂K/∂p central differences of the *assembled matrices* (never
//! of eigenvalues). For f = |λ|/2π: df = Re(λ̄ dλ)/(2π|λ|); for ζ = −Re λ/|λ|:
//! dζ = −Re dλ/|λ| + Re λ · Re(λ̄ dλ)/|λ|³ (S2). A critical speed N on order o
//! solves g(N) = f_d(N) − oN/60 = 0 (f_d = |Im λ|/2π) and dN/dp = −(∂f_d/∂p)/(∂g/∂N)
//! (S3), with ∂f_d/∂N from (S1) with the matrices' derivative in speed.
//!
//! **Fit**: parameters move in u = ln p (every bound > 0) or u = p, each residual
//! is relative (r = w (y − y*)/|y*|; a damping ratio r = w (ζ − ζ*)/max(ζ*, 0.01)),
//! a clear band [a, b] holds `slots` residuals: the deepest modes inside, each
//! r = w (f − e)/e with e the nearer edge in ratio (b when a = 0), zero once outside —
//! "nothing was measured here" as a constraint the fit can act on;
//! and the step (JᵀJ + μ diag JᵀJ) δ = −Jᵀr is projected onto the bounds; μ grows
//! on a rejected step and shrinks on an accepted one (Levenberg–Marquardt).
//!
//! **Identifiability**: from the scaled Jacobian at the solution, the parameter
//! covariance (JᵀJ)⁻¹ (scaled by the residual variance) gives correlations; a
//! parameter is reported unidentifiable when its column is negligible (relative
//! norm < 1e-6), or it lies on a singular direction of J (singular value below
//! 1e-6 of the largest, the parameter's share of that direction ≥ 0.1).
//!
//! Must not: read or write files, print. The command does that: `report::calibrate`
//! reads the files, `cli::calibrate` prints and writes the updated file.

//!
//! Files: `paths` (YAML field paths), `targets` (the problem as given, typed
//! quantities and mode selectors), `evaluate` (one parameter vector: pairing,
//! sensitivities, residuals), `fit` (Levenberg–Marquardt, multi-start, report),
//! `writer` (the updated file).

mod evaluate;
mod fit;
mod paths;
mod targets;
#[cfg(test)]
mod tests;
mod writer;

pub use evaluate::*;
pub use fit::*;
pub use paths::*;
pub use targets::*;
pub use writer::*;

use crate::analysis::critical::{critical_speeds_in_window, CriticalOptions};
use crate::analysis::orders::{excitation_orders, find_order};
use crate::fem::{Matrices, OperatingPoint, System};
use crate::modal::{mac, ModalSession, Mode, ModeKind, Solver, Want, Whirl};
use crate::model::Model;
use crate::yaml::{self, Value};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use std::path::Path;
use thiserror::Error;

/// Why a calibration could not be set up or carried out.
#[derive(Debug, Error)]
pub enum CalibrateError {
    #[error("parameter path {path:?}: {reason}")]
    Path { path: String, reason: String },
    #[error("{what}: {reason}")]
    Input { what: String, reason: String },
    #[error("trial model (parameters {values}): {message}")]
    Model { values: String, message: String },
    #[error("modal solve at {speed_rpm} rpm: {message}")]
    Modal { speed_rpm: f64, message: String },
    #[error("target {target:?}: {reason}")]
    Target { target: String, reason: String },
}

pub(super) fn input(what: impl Into<String>, reason: impl Into<String>) -> CalibrateError {
    CalibrateError::Input {
        what: what.into(),
        reason: reason.into(),
    }
}

//! Analyses over an assembled [`System`]: excitation orders ([`orders`]), Campbell
//! diagrams with MAC mode tracking and veering detection ([`mod@campbell`]), critical
//! speeds by root finding ([`critical`]), API 684 / API 617 separation margins
//! ([`margins`]), how hard each order drives its crossing's mode ([`severity`]),
//! mesh-stiffness maps ([`mod@mesh_map`]), the mesh convergence study
//! ([`convergence`]), the unbalance response ([`response`]), mode shapes per node
//! ([`shapes`]), API 684 level I stability ([`stability`]) and, on the measured side,
//! the resonance peaks of a recorded run-up ([`resonance_peaks`]).
//!
//! Every analysis is a function of `&System` (or `&Model`, or of measured samples)
//! returning an immutable result; nothing here reads files, prints, plots or keeps
//! state between calls.
//! Frequencies and speeds at this edge carry their unit in the name (Hz, rpm).

pub mod calibrate;
pub mod campbell;
pub mod convergence;
pub mod critical;
pub mod margins;
pub mod mesh_map;
pub mod mesh_response;
pub mod orders;
pub mod resonance_peaks;
pub mod response;
pub mod severity;
pub mod shapes;
pub mod stability;
pub mod tracking;

pub use campbell::{campbell, Campbell, CampbellOptions, Track, Veering};
pub use convergence::{convergence_study, ConvergenceOptions, ConvergenceRow, ConvergenceStudy};
pub use critical::{
    critical_speeds_from_campbell, critical_speeds_in_window, CriticalOptions, CriticalSpeed,
};
pub use margins::{
    amplification_factor, assess_margin, required_margin_percent, MarginAssessment, MarginRule,
    SpeedRegion,
};
pub use mesh_map::{mesh_map, MeshMap, MeshMapCurve, MeshMapOptions, RippleBand};
pub use orders::{excitation_orders, find_order, select_orders, ExcitationOrder, OrderSource};
pub use severity::{severities, Severity, SeverityKind, SeverityOptions};

use crate::fem::{AssemblyError, OperatingPoint, System};
use crate::modal::ModalError;
use thiserror::Error;

/// Why an analysis could not be carried out.
#[derive(Debug, Error)]
pub enum AnalysisError {
    #[error("operating point {speed_rpm} rpm, {load_nm} N·m: {source}")]
    OperatingPoint {
        speed_rpm: f64,
        load_nm: f64,
        #[source]
        source: AssemblyError,
    },
    #[error("modal solve at {speed_rpm} rpm, {load_nm} N·m: {source}")]
    Modal {
        speed_rpm: f64,
        load_nm: f64,
        #[source]
        source: ModalError,
    },
    #[error("assembling the {what} model: {source}")]
    Assembly {
        what: String,
        #[source]
        source: AssemblyError,
    },
    #[error("{what}: {reason}")]
    InvalidInput { what: &'static str, reason: String },
    #[error("unknown excitation order {name:?} (known: {known})")]
    UnknownOrder { name: String, known: String },
    #[error("unknown gear set {name:?} (known: {known})")]
    UnknownGearSet { name: String, known: String },
}

impl AnalysisError {
    pub(crate) fn invalid(what: &'static str, reason: impl Into<String>) -> Self {
        Self::InvalidInput {
            what,
            reason: reason.into(),
        }
    }
}

/// How the mean mesh stiffness of the operating point is modified before a solve
/// (mesh-stiffness maps and the ripple band of a time-varying mesh stiffness).
#[derive(Debug, Clone, PartialEq, Default)]
pub enum MeshScale {
    /// Each helix at the stiffness its load law gives.
    #[default]
    Nominal,
    /// Every helix (or only those of gear set `gear_set`) times `factor`.
    Uniform {
        factor: f64,
        gear_set: Option<usize>,
    },
    /// One factor per helix, in [`crate::model::Model::meshes`] order.
    PerHelix(Vec<f64>),
}

impl MeshScale {
    /// Applies the scale to an operating point and refreshes the mesh damping.
    pub fn apply(&self, system: &System, op: &mut OperatingPoint) {
        let meshes = &system.model().meshes;
        match self {
            MeshScale::Nominal => return,
            MeshScale::Uniform { factor, gear_set } => {
                for (k, m) in op.mesh_stiffness_n_per_m.iter_mut().zip(meshes) {
                    if gear_set.is_none_or(|g| g == m.gear_set) {
                        *k *= factor;
                    }
                }
            }
            MeshScale::PerHelix(factors) => {
                for (k, f) in op.mesh_stiffness_n_per_m.iter_mut().zip(factors) {
                    *k *= f;
                }
            }
        }
        system.refresh_damping(op);
    }

    fn check(&self, system: &System) -> Result<(), AnalysisError> {
        let factors: Vec<f64> = match self {
            MeshScale::Nominal => return Ok(()),
            MeshScale::Uniform { factor, gear_set } => {
                if let Some(g) = gear_set {
                    if *g >= system.model().gear_sets.len() {
                        return Err(AnalysisError::invalid(
                            "mesh scale",
                            format!("gear set index {g} out of range"),
                        ));
                    }
                }
                vec![*factor]
            }
            MeshScale::PerHelix(f) => {
                if f.len() != system.model().meshes.len() {
                    return Err(AnalysisError::invalid(
                        "mesh scale",
                        format!(
                            "{} factors for {} helices",
                            f.len(),
                            system.model().meshes.len()
                        ),
                    ));
                }
                f.clone()
            }
        };
        if factors.iter().any(|f| !f.is_finite() || *f < 0.0) {
            return Err(AnalysisError::invalid(
                "mesh scale",
                "stiffness factors must be finite and ≥ 0",
            ));
        }
        Ok(())
    }
}

/// The operating point at reference speed `speed_rpm`, input torque `load_nm`, with
/// the mesh stiffness modified by `scale`.
pub(crate) fn operating_point_at(
    system: &System,
    load_nm: f64,
    speed_rpm: f64,
    scale: &MeshScale,
) -> Result<OperatingPoint, AnalysisError> {
    let mut op = system
        .operating_point(speed_rpm, load_nm)
        .map_err(|source| AnalysisError::OperatingPoint {
            speed_rpm,
            load_nm,
            source,
        })?;
    scale.apply(system, &mut op);
    Ok(op)
}

/// `n` equally spaced values from `a` to `b` inclusive (`n` ≥ 2; `n` = 1 gives `[a]`).
pub fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    match n {
        0 => Vec::new(),
        1 => vec![a],
        _ => (0..n)
            .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
            .collect(),
    }
}

pub(crate) fn check_speed_range(lo_rpm: f64, hi_rpm: f64) -> Result<(), AnalysisError> {
    if !lo_rpm.is_finite() || !hi_rpm.is_finite() {
        return Err(AnalysisError::invalid(
            "speed range",
            format!("{lo_rpm}..{hi_rpm} rpm is not finite"),
        ));
    }
    if hi_rpm <= lo_rpm {
        return Err(AnalysisError::invalid(
            "speed range",
            format!("upper end {hi_rpm} rpm must exceed lower end {lo_rpm} rpm"),
        ));
    }
    Ok(())
}

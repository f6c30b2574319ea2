//! Each analysis command as plain data in, a typed result and its documented JSON
//! out, shared by the CLI and the Python binding; no argument parsing, no printing.
//!
//! Owns:
//! - one request struct per command (`modal`, `campbell`, `critical-speeds`,
//!   `mesh-map`, `convergence`, `response`, `stability`, `simulate`, `calibrate`,
//!   `check-model`): the meaning of the command's arguments without clap (speeds,
//!   loads, counts, options, the solver as [`crate::modal::Solver`], the
//!   `SHAFT:NODE…` specs as the text the CLI takes);
//! - one function per command doing what the command does before it prints, on a
//!   machine file read once ([`ModelFile`]; `calibrate` reads its files itself):
//!   assemble, fill in the defaults from the model, check the request, call the
//!   analyses and post-process (Campbell → critical speeds, critical speeds →
//!   severities, …). `progress` is called as the work advances (each function says
//!   how often);
//! - one report per command with its typed results: `to_json` is the JSON the
//!   command prints with `--format json` and `to_json_pretty` its exact text (same
//!   keys, same order, numbers through [`json_number`]);
//! - [`ReportError`]: what went wrong, by kind, with the library's error as its
//!   source; its text with the sources (as `{:#}` of anyhow shows them) is the
//!   command's `error: …` line. The texts name the request fields by the CLI's
//!   flags (`--steps 1: need at least 2`).
//!
//! Must not: parse command lines, print, draw figures or write output files (the
//! CLI's `--out`, `--plot`, `--bag`, `--output` stay in `cli`, fed from the reports'
//! typed results).
//!
//! Two kinds of JSON: the reports built with `serde_json::json!` (modal, campbell,
//! critical-speeds, response, stability, simulate, an invalid check-model) print a
//! [`serde_json::Value`], whose object keys come out sorted; the others (mesh-map,
//! convergence, calibrate, a valid check-model) print a result struct in its field
//! order. For those, `to_json` holds the same keys and values with a `Value`'s
//! sorted keys, and only `to_json_pretty` (or serialising the public result field)
//! keeps the printed order.

pub mod calibrate;
pub mod campbell;
pub mod check_model;
pub mod convergence;
pub mod critical_speeds;
pub mod mesh_map;
pub mod modal;
pub mod response;
pub mod simulate;
pub mod stability;

pub use calibrate::{calibrate, CalibrateReport, CalibrateRequest, CalibrationRun};
pub use campbell::{campbell, CampbellReport, CampbellRequest, CampbellTiming};
pub use check_model::{
    check_model, check_model_file, CheckModelReport, CheckModelRequest, ModelSummary, Verdict,
};
pub use convergence::{convergence, ConvergenceReport, ConvergenceRequest};
pub use critical_speeds::{critical_speeds, CriticalSpeedsReport, CriticalSpeedsRequest};
pub use mesh_map::{mesh_map, MeshMapReport, MeshMapRequest};
pub use modal::{modal, ModalReport, ModalRequest, ModalTiming, ModeShapes};
pub use response::{response, Excitation, ResponseReport, ResponseRequest};
pub use simulate::{simulate, SimulateReport, SimulateRequest, SimulationRun, StiffnessVariation};
pub use stability::{stability, StabilityReport, StabilityRequest};

use crate::analysis::{excitation_orders, select_orders, AnalysisError, ExcitationOrder};
use crate::fem::{AssemblyError, System};
use crate::modal::ModalError;
use crate::model::{Model, ModelError};
use crate::sim::SimError;
use std::path::{Path, PathBuf};
use std::time::Instant;
use thiserror::Error;

/// Why a command could not produce its report. The text of each variant, followed by
/// its sources joined with ": ", is the CLI's `error: …` line.
#[derive(Debug, Error)]
pub enum ReportError {
    /// The machine file cannot be read, does not parse or does not validate.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The model does not assemble into a well-posed system.
    #[error("{context}")]
    Assembly {
        context: String,
        #[source]
        source: AssemblyError,
    },
    /// The operating point of the request is not one (a speed or load not finite).
    #[error(transparent)]
    OperatingPoint(AssemblyError),
    /// A request value out of range, or naming what the model does not have.
    #[error("{0}")]
    Request(String),
    /// A request value that does not parse (a node number, an amplitude).
    #[error("{context}")]
    RequestParse {
        context: String,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
    /// A request names an excitation order or gear set the model does not have.
    #[error(transparent)]
    UnknownName(AnalysisError),
    /// Counting the rigid-body modes at standstill (check-model) failed.
    #[error(transparent)]
    RigidBodyCount(ModalError),
    /// A modal solve failed.
    #[error("{context}")]
    Modal {
        context: String,
        #[source]
        source: ModalError,
    },
    /// An analysis (sweep, critical speeds, response, …) failed.
    #[error("{context}")]
    Analysis {
        context: String,
        #[source]
        source: AnalysisError,
    },
    /// A time-domain simulation could not be set up or run.
    #[error("{context}")]
    Simulation {
        context: String,
        #[source]
        source: SimError,
    },
    /// A calibration could not be set up or carried out.
    #[error(transparent)]
    Calibration(#[from] crate::analysis::calibrate::CalibrateError),
    /// An input file (calibration targets, the machine file's text) cannot be read.
    #[error("{context}")]
    Io {
        context: String,
        #[source]
        source: std::io::Error,
    },
    /// A report could not be encoded as JSON.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
}

impl ReportError {
    fn assembly(context: impl Into<String>) -> impl FnOnce(AssemblyError) -> Self {
        let context = context.into();
        move |source| Self::Assembly { context, source }
    }

    fn analysis(context: impl Into<String>) -> impl FnOnce(AnalysisError) -> Self {
        let context = context.into();
        move |source| Self::Analysis { context, source }
    }

    fn parse<E: std::error::Error + Send + Sync + 'static>(
        context: impl Into<String>,
    ) -> impl FnOnce(E) -> Self {
        let context = context.into();
        move |source| Self::RequestParse {
            context,
            source: Box::new(source),
        }
    }
}

/// A machine file read and validated, with the path its messages name.
#[derive(Debug, Clone)]
pub struct ModelFile {
    /// The file as given (named in error messages and check-model's `file`).
    pub path: PathBuf,
    pub model: Model,
    /// Wall time of reading and validating, ms (the `model_ms` of `--timing` adds the
    /// assembly to it).
    pub read_ms: f64,
}

impl ModelFile {
    /// Reads and validates `path`. The model's warnings are in `model.warnings`, for
    /// the caller to show.
    pub fn read(path: &Path) -> Result<Self, ReportError> {
        let start = Instant::now();
        let model = Model::from_file(path)?;
        Ok(Self {
            path: path.to_path_buf(),
            model,
            read_ms: ms_since(start),
        })
    }

    /// A model already in hand (read from text, or changed), named `path` in messages.
    pub fn new(path: impl Into<PathBuf>, model: Model) -> Self {
        Self {
            path: path.into(),
            model,
            read_ms: 0.0,
        }
    }
}

/// A number for JSON: non-finite values become null (JSON has no Inf/NaN).
pub fn json_number(v: f64) -> serde_json::Value {
    serde_json::Number::from_f64(v).map_or(serde_json::Value::Null, serde_json::Value::Number)
}

/// Pretty JSON text of any serialisable result, as the commands print it.
fn pretty<T: serde::Serialize + ?Sized>(value: &T) -> Result<String, ReportError> {
    Ok(serde_json::to_string_pretty(value)?)
}

/// The JSON value of a result whose printed text is its struct's serialisation (keys
/// in a `Value`'s order); `null` if it does not encode, which the result types of
/// these reports (string keys, numbers, strings) cannot do.
fn value_of<T: serde::Serialize + ?Sized>(value: &T) -> serde_json::Value {
    serde_json::to_value(value).unwrap_or(serde_json::Value::Null)
}

/// Milliseconds since `start`, for `--timing`.
fn ms_since(start: Instant) -> f64 {
    start.elapsed().as_secs_f64() * 1e3
}

/// The system and the load of a sweeping command (campbell, critical-speeds,
/// mesh-map, convergence, response): the load defaults to the rated one and must be
/// finite.
fn assemble_at_load(file: &ModelFile, load_nm: Option<f64>) -> Result<(System, f64), ReportError> {
    let system = System::new(&file.model).map_err(ReportError::assembly(format!(
        "assembling {}",
        file.path.display()
    )))?;
    let load_nm = load_nm.unwrap_or(file.model.operating.rated_load_nm);
    if !load_nm.is_finite() {
        return Err(ReportError::Request(format!(
            "--load-nm {load_nm} is not a finite number"
        )));
    }
    Ok((system, load_nm))
}

/// The speed range of a sweep, the defaults filled in from the envelope: from half the
/// minimum operating speed to 1.3 × the trip speed.
fn speed_range(
    model: &Model,
    from_rpm: Option<f64>,
    to_rpm: Option<f64>,
    steps: usize,
) -> Result<(f64, f64), ReportError> {
    let from = from_rpm.unwrap_or(0.5 * model.operating.min_speed_rpm);
    let to = to_rpm.unwrap_or(1.3 * model.operating.trip_speed_rpm);
    if !(from.is_finite() && to.is_finite() && to > from) {
        return Err(ReportError::Request(format!(
            "speed range --from-rpm {from} --to-rpm {to}: need finite values with to > from"
        )));
    }
    if steps < 2 {
        return Err(ReportError::Request(format!(
            "--steps {steps}: need at least 2"
        )));
    }
    Ok((from, to))
}

/// The excitation orders named (`"mesh A 1x"`; "x" for "×" is fine), or every order of
/// the model's excitation section when none is named.
fn select(model: &Model, names: &[String]) -> Result<Vec<ExcitationOrder>, ReportError> {
    let all = excitation_orders(model);
    if names.is_empty() {
        Ok(all)
    } else {
        select_orders(&all, names).map_err(ReportError::UnknownName)
    }
}

/// Upper edge of the band by default: 5 % above the highest order frequency at `to_rpm`.
pub fn default_band_hz(orders: &[ExcitationOrder], to_rpm: f64) -> f64 {
    let top = orders
        .iter()
        .map(|o| o.frequency_hz(to_rpm).abs())
        .fold(0.0, f64::max);
    if top > 0.0 {
        1.05 * top
    } else {
        1000.0
    }
}

/// The global node of `SHAFT:NODE` (NODE as in the file's `at:`), with the shaft's
/// index; `what` starts each message (`--probe input:2`).
fn node_of(
    model: &Model,
    shaft: &str,
    node: &str,
    what: &str,
) -> Result<(usize, crate::model::NodeId), ReportError> {
    let s = model
        .shafts
        .iter()
        .position(|s| s.name == shaft)
        .ok_or_else(|| {
            let known: Vec<&str> = model.shafts.iter().map(|s| s.name.as_str()).collect();
            ReportError::Request(format!(
                "{what}: no shaft {shaft:?} (known: {})",
                known.join(", ")
            ))
        })?;
    let k: usize = node.parse().map_err(ReportError::parse(format!(
        "{what}: node {node:?} is not a node number"
    )))?;
    let n = model.shafts[s].file_node(k).ok_or_else(|| {
        ReportError::Request(format!(
            "{what}: shaft {shaft:?} has nodes 0..={}, not {k}",
            model.shafts[s].file_nodes.len().saturating_sub(1)
        ))
    })?;
    Ok((s, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_number_turns_non_finite_values_into_null() {
        assert_eq!(json_number(1.5), serde_json::json!(1.5));
        assert!(json_number(f64::NAN).is_null());
        assert!(json_number(f64::INFINITY).is_null());
    }

    #[test]
    fn an_error_with_a_source_reads_as_the_cli_prints_it() {
        let e = ReportError::parse::<std::num::ParseIntError>(
            "--probe a:x: node \"x\" is not a node number",
        )("x".parse::<usize>().unwrap_err());
        let mut text = e.to_string();
        let mut source = std::error::Error::source(&e);
        while let Some(s) = source {
            text.push_str(&format!(": {s}"));
            source = s.source();
        }
        assert_eq!(
            text,
            "--probe a:x: node \"x\" is not a node number: invalid digit found in string"
        );
    }

    pub(super) fn rig() -> ModelFile {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/double_helical_rig.yaml");
        ModelFile::read(&path).expect("the bundled rig reads")
    }
}

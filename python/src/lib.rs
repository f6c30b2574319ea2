//! `geared_rotor_monitor._native`: the PyO3 extension module under the Python
//! package `geared_rotor_monitor` (python/pysrc).
//!
//! Owns the crossing between Python and the crate: the exception classes (one base,
//! one subclass per kind of failure, each carrying the text the CLI prints), the
//! `Model` handle (the validated model beside the document it came from, so that
//! field-path changes re-validate as the machine-file loader does), the analyses
//! (each a `report` call: the same code and the same JSON as the CLI's
//! `--format json`), the offline replay and the sample-by-sample `Engine`.
//!
//! Results cross as JSON text, written by the crate's own serialisers; the Python
//! layer turns number lists into numpy arrays. Long computations run on a worker
//! thread while the calling thread waits with the GIL released and checks for
//! signals, so Ctrl-C in a notebook raises `KeyboardInterrupt` at once (the worker
//! finishes its current job in the background and its result is dropped). A panic
//! in the crate never crosses into Python: it becomes a `GearedRotorMonitorError`.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use numpy::PyArray1;
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use geared_rotor_monitor::analysis::calibrate::set_value;
use geared_rotor_monitor::modal::Solver;
use geared_rotor_monitor::model::Model as RustModel;
use geared_rotor_monitor::params::{args::param_value_from_text, MonitorParams, DEFAULT_NODE_NAME};
use geared_rotor_monitor::report::{self, ModelFile, ReportError};
use geared_rotor_monitor::session::replay::{self, ReplayOptions, ReplayReport};
use geared_rotor_monitor::session::{EnginePort, MonitorPort, PortOutput};
use geared_rotor_monitor::yaml;

create_exception!(
    _native,
    GearedRotorMonitorError,
    PyException,
    "Base of every error raised by geared_rotor_monitor."
);
create_exception!(
    _native,
    ModelError,
    GearedRotorMonitorError,
    "A machine description that cannot be read, parsed or validated (the message names the file and the field path)."
);
create_exception!(
    _native,
    AnalysisError,
    GearedRotorMonitorError,
    "An analysis that cannot run: a bad request value, an assembly or a solve that failed."
);
create_exception!(
    _native,
    ParamsError,
    GearedRotorMonitorError,
    "Monitor parameters (params file or override) that cannot be read or are out of range."
);
create_exception!(
    _native,
    BagError,
    GearedRotorMonitorError,
    "A bag that cannot be opened, read or replayed, or an output that cannot be written."
);

/// The error's text with its causes, as the CLI prints it (`anyhow`'s `{:#}`).
fn chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let s_text = s.to_string();
        if !text.ends_with(&s_text) {
            text.push_str(": ");
            text.push_str(&s_text);
        }
        source = s.source();
    }
    text
}

fn model_err(e: &dyn std::error::Error) -> PyErr {
    ModelError::new_err(chain(e))
}

/// `message` without the parser's ` at line L column C` (and the `(found …)` token
/// quoted from that place), which point into text the user never wrote.
fn without_location(message: &str) -> String {
    let mut out = message.to_string();
    if let Some(at) = out.rfind(" at line ") {
        let tail = &out[at + " at line ".len()..];
        if tail
            .chars()
            .all(|c| c.is_ascii_digit() || c == ' ' || c.is_ascii_alphabetic())
        {
            out.truncate(at);
        }
    }
    if out.ends_with(')') {
        if let Some(found) = out.rfind(" (found `") {
            out.truncate(found);
        }
    }
    out
}

/// The unwind payload of a computation stopped at a progress point after Ctrl-C.
struct Cancelled;

/// A computation handed to a worker thread (it catches its own panics).
type Job = Box<dyn FnOnce() + Send>;

/// Worker threads waiting for a job, each by the sender of its queue. A thread is
/// kept for the next call instead of one started per call: a fresh thread's first
/// allocations fault in new pages (measured: ≈ 10 % of a 300-DOF modal solve from
/// Python in page faults and zeroing); one still busy (an interrupted sweep finishing
/// its speed) is simply not idle, and the call takes another or starts one.
static IDLE_WORKERS: Mutex<Vec<mpsc::Sender<Job>>> = Mutex::new(Vec::new());

fn run_on_worker(job: Job) -> std::io::Result<()> {
    let idle = IDLE_WORKERS.lock().ok().and_then(|mut w| w.pop());
    let job = match idle {
        Some(worker) => match worker.send(job) {
            Ok(()) => return Ok(()),
            // Its thread is gone: the job comes back, a new thread takes it.
            Err(mpsc::SendError(job)) => job,
        },
        None => job,
    };
    let (queue, jobs) = mpsc::channel::<Job>();
    queue
        .send(job)
        .map_err(|_| std::io::Error::other("worker queue closed"))?;
    std::thread::Builder::new()
        .name("geared_rotor_monitor".into())
        .spawn(move || {
            for job in jobs {
                job();
                match IDLE_WORKERS.lock() {
                    Ok(mut idle) => idle.push(queue.clone()),
                    Err(_) => return,
                }
            }
        })?;
    Ok(())
}

/// Runs `work` on a worker thread; the caller waits with the GIL released and
/// answers Ctrl-C (any pending signal) at once. `work` gets a progress callback to
/// call between steps: after an interrupt it stops the computation by unwinding
/// (`resume_unwind`, which runs no panic hook, so nothing is printed), caught in the
/// worker, so an abandoned sweep does not keep the library's threads busy for the
/// calls that follow.
fn run_interruptible<T: Send + 'static>(
    py: Python<'_>,
    work: impl FnOnce(&(dyn Fn() + Sync)) -> T + Send + 'static,
) -> PyResult<T> {
    let (tx, rx) = mpsc::channel();
    // Borrowed by the detached waits, which must be Sync.
    let rx = Mutex::new(rx);
    let cancel = Arc::new(AtomicBool::new(false));
    let cancelled = Arc::clone(&cancel);
    run_on_worker(Box::new(move || {
        let progress = move || {
            if cancelled.load(Ordering::Relaxed) {
                std::panic::resume_unwind(Box::new(Cancelled));
            }
        };
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| work(&progress)));
        if let Ok(value) = outcome {
            // The receiver may be gone (interrupted): the result is dropped then.
            let _ = tx.send(value);
        }
    }))
    .map_err(|e| GearedRotorMonitorError::new_err(format!("cannot start a worker thread: {e}")))?;
    loop {
        let answer = py.detach(|| match rx.lock() {
            Ok(rx) => rx.recv_timeout(Duration::from_millis(50)),
            Err(_) => Err(RecvTimeoutError::Disconnected),
        });
        match answer {
            Ok(v) => return Ok(v),
            Err(RecvTimeoutError::Timeout) => {
                if let Err(interrupt) = py.check_signals() {
                    cancel.store(true, Ordering::Relaxed);
                    return Err(interrupt);
                }
            }
            Err(RecvTimeoutError::Disconnected) => {
                return Err(GearedRotorMonitorError::new_err(
                    "internal error: the computation stopped without an answer (a panic in the \
                     library; please report it with the model and the call)",
                ))
            }
        }
    }
}

/// A validated machine description and the document it was read from.
#[pyclass(module = "geared_rotor_monitor._native", frozen)]
#[derive(Clone)]
pub struct Model {
    pub(crate) model: RustModel,
    document: yaml::Value,
    source: PathBuf,
}

impl Model {
    fn from_document(document: yaml::Value, source: PathBuf) -> PyResult<Model> {
        let text = yaml::to_string(&document)
            .map_err(|e| ModelError::new_err(format!("{}: {e}", source.display())))?;
        let model = RustModel::from_yaml_str(&text, &source).map_err(|e| model_err(&e))?;
        Ok(Model {
            model,
            document,
            source,
        })
    }

    /// `text_lines`: the text is the user's (a file, a string), so parse errors keep
    /// its line and column; for JSON made from a dict they mean nothing and go.
    fn parse(text: &str, source: PathBuf, text_lines: bool) -> PyResult<Model> {
        let model = RustModel::from_yaml_str(text, &source).map_err(|e| {
            let message = chain(&e);
            ModelError::new_err(if text_lines {
                message
            } else {
                without_location(&message)
            })
        })?;
        let document: yaml::Value = yaml::from_str(text)
            .map_err(|e| ModelError::new_err(format!("{}: {e}", source.display())))?;
        Ok(Model {
            model,
            document,
            source,
        })
    }
}

#[pymethods]
impl Model {
    /// Reads and validates a machine file (YAML).
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<Model> {
        let text = std::fs::read_to_string(&path)
            .map_err(|e| ModelError::new_err(format!("{}: cannot read: {e}", path.display())))?;
        Model::parse(&text, path, true)
    }

    /// Parses and validates a machine description given as YAML (or JSON) text;
    /// `source` names it in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, source = "<string>"))]
    fn from_yaml(text: &str, source: &str) -> PyResult<Model> {
        Model::parse(text, PathBuf::from(source), true)
    }

    /// As `from_yaml` for JSON text made from Python dicts and lists: the messages
    /// keep the field path and drop the line and column of the generated text.
    #[staticmethod]
    #[pyo3(signature = (text, source = "<dict>"))]
    fn from_json(text: &str, source: &str) -> PyResult<Model> {
        Model::parse(text, PathBuf::from(source), false)
    }

    /// The document as JSON text (the machine-file schema).
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.document)
            .map_err(|e| GearedRotorMonitorError::new_err(format!("model to JSON: {e}")))
    }

    /// The document as YAML text.
    fn to_yaml(&self) -> PyResult<String> {
        yaml::to_string(&self.document)
            .map_err(|e| GearedRotorMonitorError::new_err(format!("model to YAML: {e}")))
    }

    /// A new model with the numbers at the field paths replaced (the paths of
    /// `calibrate`: `bearings[0].kxx_n_per_m`, `gear_sets[0].mesh.stiffness_n_per_m`),
    /// validated again.
    fn with_changes(&self, changes: Vec<(String, f64)>) -> PyResult<Model> {
        let mut document = self.document.clone();
        for (path, value) in &changes {
            set_value(&mut document, path, *value).map_err(|e| {
                ModelError::new_err(format!("{}: {}", self.source.display(), chain(&e)))
            })?;
        }
        Model::from_document(document, self.source.clone())
    }

    /// The model's name.
    #[getter]
    fn name(&self) -> String {
        self.model.name.clone()
    }

    /// Degrees of freedom of the assembled system.
    #[getter]
    fn dof_count(&self) -> usize {
        self.model.dof_count()
    }

    /// Where the model came from (a file, `<dict>`, `<string>`).
    #[getter]
    fn source(&self) -> String {
        self.source.display().to_string()
    }

    fn __repr__(&self) -> String {
        format!(
            "Model(name={:?}, dof_count={}, source={:?})",
            self.model.name,
            self.model.dof_count(),
            self.source.display().to_string()
        )
    }
}

/// Monitor parameters: defaults, then the params files, then the overrides
/// (`name`, value as text), validated — as the node and `replay` load them.
fn load_params(files: &[PathBuf], overrides: &[(String, String)]) -> PyResult<MonitorParams> {
    let mut values = Vec::with_capacity(overrides.len());
    for (name, text) in overrides {
        let value = param_value_from_text(text)
            .map_err(|e| ParamsError::new_err(format!("parameter {name}:={text}: {e}")))?;
        values.push((name.clone(), value));
    }
    let fqn = format!("/{DEFAULT_NODE_NAME}");
    MonitorParams::load(&fqn, files, &values).map_err(|e| ParamsError::new_err(chain(&e)))
}

fn json_text<T: serde::Serialize + ?Sized>(value: &T) -> PyResult<String> {
    serde_json::to_string(value)
        .map_err(|e| GearedRotorMonitorError::new_err(format!("result to JSON: {e}")))
}

fn report_json(r: &ReplayReport) -> serde_json::Value {
    let level_names = ["OK", "WARN", "ERROR", "STALE"];
    serde_json::json!({
        "bag_start_ns": r.bag_start_ns,
        "bag_end_ns": r.bag_end_ns,
        "messages_read": r.messages_read,
        "speed_samples": r.speed_samples,
        "load_samples": r.load_samples,
        "decode_failures": r.decode_failures,
        "outputs_written": r.outputs_written,
        "skipped_out_of_order": r.skipped_out_of_order,
        "skipped_implausible": r.skipped_implausible,
        "gaps_skipped": r.gaps_skipped,
        "speed_topic": r.speed_topic,
        "load_topic": r.load_topic,
        "out_dir": r.out_dir,
        "margins_csv": r.csv_path,
        "bag_error": r.bag_error,
        "no_verdict": r.no_verdict(),
        "notes": r.notes,
        "time_at_level_s": level_names.iter().zip(r.time_at_level_s)
            .map(|(k, v)| (k.to_string(), serde_json::json!(v)))
            .collect::<serde_json::Map<_, _>>(),
        "margins_at_level": level_names.iter().zip(r.margins_at_level)
            .map(|(k, v)| (k.to_string(), serde_json::json!(v)))
            .collect::<serde_json::Map<_, _>>(),
        "transitions": r.transitions.iter().map(|t| serde_json::json!({
            "stamp_ns": t.stamp_ns,
            "bag_time_s": t.bag_time_s,
            "order": t.order,
            "mode_index": t.mode_index,
            "previous_level": t.previous_level,
            "level": t.level,
            "speed_rpm": t.speed_rpm,
            "speed_margin_percent": t.speed_margin_percent,
            "message": t.message,
        })).collect::<Vec<_>>(),
        "minimum_margins": r.minimum_margins,
        "final_diagnostics": r.final_diagnostics,
    })
}

/// Replays a recorded bag (rosbag2 directory, `.mcap` or `.db3`) through the
/// monitor engine offline into `out_dir` (output bag + margins.csv), as the CLI's
/// `replay` does; returns the report as JSON text.
#[pyfunction]
#[pyo3(signature = (bag, out_dir, params_files = Vec::new(), overrides = Vec::new(), speed_topic = None, load_topic = None, namespace = None))]
#[allow(clippy::too_many_arguments)]
fn replay_bag(
    py: Python<'_>,
    bag: PathBuf,
    out_dir: PathBuf,
    params_files: Vec<PathBuf>,
    overrides: Vec<(String, String)>,
    speed_topic: Option<String>,
    load_topic: Option<String>,
    namespace: Option<String>,
) -> PyResult<String> {
    let params = load_params(&params_files, &overrides)?;
    let options = ReplayOptions {
        speed_topic,
        load_topic,
        output_namespace: namespace,
        ..ReplayOptions::default()
    };
    // Not stopped at an interrupt: a replay cut short would leave a half-written bag.
    let report = run_interruptible(py, move |_| -> Result<ReplayReport, String> {
        let port = EnginePort::from_params_cold(&params).map_err(|e| format!("{e:#}"))?;
        replay::replay(
            &bag,
            &params,
            Box::new(port),
            &out_dir,
            &options,
            &mut |_, _| {},
        )
        .map_err(|e| format!("replaying {}: {}", bag.display(), chain(&e)))
    })?
    .map_err(BagError::new_err)?;
    json_text(&report_json(&report))
}

/// The monitor engine fed sample by sample, as the node feeds it.
#[pyclass(module = "geared_rotor_monitor._native")]
pub struct Engine {
    // Python objects must be shareable between threads; calls take turns.
    port: Mutex<EnginePort>,
}

impl Engine {
    fn with_port<T: Send>(
        &self,
        py: Python<'_>,
        f: impl FnOnce(&mut EnginePort) -> T + Send,
    ) -> PyResult<T> {
        py.detach(|| match self.port.lock() {
            Ok(mut port) => Ok(f(&mut port)),
            Err(_) => Err(GearedRotorMonitorError::new_err(
                "the engine is unusable after an internal error in an earlier call",
            )),
        })
    }
}

fn output_json(out: &PortOutput) -> PyResult<String> {
    json_text(&serde_json::json!({
        "modal_state": out.modal_state,
        "margins": out.margins,
        "alerts": out.alerts,
    }))
}

#[pymethods]
impl Engine {
    /// The engine of the monitor parameters (params files, then overrides); the
    /// critical speeds at the rated load are searched before the first sample.
    #[new]
    #[pyo3(signature = (params_files = Vec::new(), overrides = Vec::new()))]
    fn new(
        py: Python<'_>,
        params_files: Vec<PathBuf>,
        overrides: Vec<(String, String)>,
    ) -> PyResult<Engine> {
        let params = load_params(&params_files, &overrides)?;
        let port = run_interruptible(py, move |_| {
            EnginePort::from_params(&params).map_err(|e| format!("{e:#}"))
        })?
        .map_err(AnalysisError::new_err)?;
        Ok(Engine {
            port: Mutex::new(port),
        })
    }

    /// A speed sample (reference shaft, rpm) at `stamp_ns`; the outputs as JSON text.
    fn on_speed(&self, py: Python<'_>, stamp_ns: i64, speed_rpm: f64) -> PyResult<String> {
        let out = self.with_port(py, |port| port.on_speed(stamp_ns, speed_rpm))?;
        output_json(&out)
    }

    /// A mesh load sample (N·m) at `stamp_ns`; the outputs as JSON text.
    fn on_load(&self, py: Python<'_>, stamp_ns: i64, load_nm: f64) -> PyResult<String> {
        let out = self.with_port(py, |port| port.on_load(stamp_ns, load_nm))?;
        output_json(&out)
    }

    /// The clock at `now_ns` (staleness); the outputs as JSON text.
    fn on_tick(&self, py: Python<'_>, now_ns: i64) -> PyResult<String> {
        let out = self.with_port(py, |port| port.on_tick(now_ns))?;
        output_json(&out)
    }

    /// The engine's diagnostics key/values and problems, as JSON text.
    fn diagnostics(&self, py: Python<'_>) -> PyResult<String> {
        let status = self.with_port(py, |port| port.diagnostics())?;
        json_text(&serde_json::json!({
            "values": status.values,
            "problems": status.problems,
        }))
    }
}

/// A report error as the exception of its kind, with the CLI's text.
fn report_err(e: ReportError) -> PyErr {
    let text = chain(&e);
    match e {
        ReportError::Model(_) => ModelError::new_err(text),
        ReportError::Io { .. } => GearedRotorMonitorError::new_err(text),
        _ => AnalysisError::new_err(text),
    }
}

fn solver(name: &str) -> PyResult<Solver> {
    match name {
        "fast" => Ok(Solver::Fast),
        "dense" => Ok(Solver::Dense),
        other => Err(AnalysisError::new_err(format!(
            "solver {other:?}: expected \"fast\" or \"dense\""
        ))),
    }
}

impl Model {
    fn file(&self) -> ModelFile {
        ModelFile::new(self.source.clone(), self.model.clone())
    }
}

/// Runs one report on a worker thread (interruptible) and returns the JSON text the
/// CLI prints (`to_json_pretty`: the CLI's key order too, which a `serde_json::Value`
/// would sort for the commands printed from a struct).
fn run_report<R: Send + 'static>(
    py: Python<'_>,
    work: impl FnOnce(&(dyn Fn() + Sync)) -> Result<R, ReportError> + Send + 'static,
    to_text: impl FnOnce(&R) -> Result<String, ReportError>,
) -> PyResult<String> {
    let report = run_interruptible(py, work)?.map_err(report_err)?;
    to_text(&report).map_err(report_err)
}

/// `modal`: the modes at one operating point, as `modal --format json`.
#[pyfunction]
#[pyo3(signature = (model, speed_rpm, load_nm = None, modes = None, up_to_hz = None, solver_name = "fast", shapes = false, timing = false))]
#[allow(clippy::too_many_arguments)]
fn modal(
    py: Python<'_>,
    model: &Model,
    speed_rpm: f64,
    load_nm: Option<f64>,
    modes: Option<usize>,
    up_to_hz: Option<f64>,
    solver_name: &str,
    shapes: bool,
    timing: bool,
) -> PyResult<String> {
    let req = report::modal::ModalRequest {
        speed_rpm,
        load_nm,
        modes,
        up_to_hz,
        solver: solver(solver_name)?,
        shapes,
        timing,
    };
    let file = model.file();
    run_report(
        py,
        move |progress| report::modal::modal(&file, &req, progress),
        |r| r.to_json_pretty(),
    )
}

/// `campbell`: the Campbell diagram, its veerings and critical speeds, as
/// `campbell --format json`.
#[pyfunction]
#[pyo3(signature = (model, from_rpm = None, to_rpm = None, steps = 101, load_nm = None, orders = Vec::new(), modes = None, min_frequency_hz = 0.0, max_frequency_hz = None, solver_name = "fast", timing = false))]
#[allow(clippy::too_many_arguments)]
fn campbell(
    py: Python<'_>,
    model: &Model,
    from_rpm: Option<f64>,
    to_rpm: Option<f64>,
    steps: usize,
    load_nm: Option<f64>,
    orders: Vec<String>,
    modes: Option<usize>,
    min_frequency_hz: f64,
    max_frequency_hz: Option<f64>,
    solver_name: &str,
    timing: bool,
) -> PyResult<String> {
    let req = report::campbell::CampbellRequest {
        load_nm,
        from_rpm,
        to_rpm,
        steps,
        orders,
        solver: solver(solver_name)?,
        max_frequency_hz,
        min_frequency_hz,
        modes,
        timing,
    };
    let file = model.file();
    run_report(
        py,
        move |progress| report::campbell::campbell(&file, &req, progress),
        |r| r.to_json_pretty(),
    )
}

/// `critical-speeds`: every crossing with its severity and API 684 margins, as
/// `critical-speeds --format json`.
#[pyfunction]
#[pyo3(signature = (model, from_rpm = None, to_rpm = None, steps = 101, load_nm = None, orders = Vec::new(), max_frequency_hz = None, solver_name = "fast", mesh_force_threshold = None, unbalance_amplification_threshold = None, transmission_error_scale = 1.0))]
#[allow(clippy::too_many_arguments)]
fn critical_speeds(
    py: Python<'_>,
    model: &Model,
    from_rpm: Option<f64>,
    to_rpm: Option<f64>,
    steps: usize,
    load_nm: Option<f64>,
    orders: Vec<String>,
    max_frequency_hz: Option<f64>,
    solver_name: &str,
    mesh_force_threshold: Option<f64>,
    unbalance_amplification_threshold: Option<f64>,
    transmission_error_scale: f64,
) -> PyResult<String> {
    let defaults = report::critical_speeds::CriticalSpeedsRequest::default();
    let req = report::critical_speeds::CriticalSpeedsRequest {
        load_nm,
        from_rpm,
        to_rpm,
        steps,
        orders,
        solver: solver(solver_name)?,
        max_frequency_hz,
        mesh_force_threshold: mesh_force_threshold.unwrap_or(defaults.mesh_force_threshold),
        unbalance_amplification_threshold: unbalance_amplification_threshold
            .unwrap_or(defaults.unbalance_amplification_threshold),
        transmission_error_scale,
    };
    let file = model.file();
    run_report(
        py,
        move |progress| report::critical_speeds::critical_speeds(&file, &req, progress),
        |r| r.to_json_pretty(),
    )
}

fn pick<T: Copy>(what: &str, name: &str, choices: &[(&str, T)]) -> PyResult<T> {
    choices
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, v)| *v)
        .ok_or_else(|| {
            let names: Vec<&str> = choices.iter().map(|(n, _)| *n).collect();
            AnalysisError::new_err(format!(
                "{what} {name:?}: expected one of {}",
                names.join(", ")
            ))
        })
}

/// `response`: unbalance and/or mesh (STE, stiffness ripple) forced response over a
/// speed sweep, as `response --format json`.
#[pyfunction]
#[pyo3(signature = (model, from_rpm = None, to_rpm = None, steps = 101, load_nm = None, unbalances = Vec::new(), probes = Vec::new(), excitation = "unbalance", ste_um = Vec::new(), gear_sets = Vec::new(), ripple = Some("cosine".to_string()), min_peak_fraction = 0.01))]
#[allow(clippy::too_many_arguments)]
fn response(
    py: Python<'_>,
    model: &Model,
    from_rpm: Option<f64>,
    to_rpm: Option<f64>,
    steps: usize,
    load_nm: Option<f64>,
    unbalances: Vec<String>,
    probes: Vec<String>,
    excitation: &str,
    ste_um: Vec<String>,
    gear_sets: Vec<String>,
    ripple: Option<String>,
    min_peak_fraction: f64,
) -> PyResult<String> {
    use geared_rotor_monitor::analysis::mesh_response::RippleShape;
    use report::Excitation;
    let excitation = pick(
        "excitation",
        excitation,
        &[
            ("unbalance", Excitation::Unbalance),
            ("mesh", Excitation::Mesh),
            ("both", Excitation::Both),
        ],
    )?;
    let ripple = match ripple.as_deref() {
        None | Some("none") => None,
        Some(name) => Some(pick(
            "ripple",
            name,
            &[
                ("cosine", RippleShape::Cosine),
                ("rectangular", RippleShape::Rectangular),
            ],
        )?),
    };
    let req = report::ResponseRequest {
        load_nm,
        from_rpm,
        to_rpm,
        steps,
        unbalances,
        probes,
        excitation,
        ste_um,
        gear_sets,
        ripple,
        min_peak_fraction,
    };
    let file = model.file();
    run_report(
        py,
        move |progress| report::response(&file, &req, progress),
        |r| r.to_json_pretty(),
    )
}

/// `stability`: API 684 level I, the log dec of the first forward mode against the
/// cross-coupled stiffness Q added at `node`, as `stability --format json`.
#[pyfunction]
#[pyo3(signature = (model, speed_rpm, node, load_nm = None, q_max = 1.0e7, steps = 41))]
fn stability(
    py: Python<'_>,
    model: &Model,
    speed_rpm: f64,
    node: String,
    load_nm: Option<f64>,
    q_max: f64,
    steps: usize,
) -> PyResult<String> {
    let req = report::StabilityRequest {
        speed_rpm,
        load_nm,
        node,
        q_max,
        steps,
    };
    let file = model.file();
    run_report(
        py,
        move |progress| report::stability(&file, &req, progress),
        |r| r.to_json_pretty(),
    )
}

/// `simulate`: the nonlinear time response (backlash, time-varying mesh stiffness,
/// STE) at a speed or over a run-up: the summary as `simulate --format json`, and the
/// traces (what `--out` writes as CSV) as numpy arrays.
#[pyfunction]
#[pyo3(signature = (model, speed_rpm, duration_s, to_rpm = None, load_nm = None, backlash_um = None, ste_um = 0.0, stiffness_variation = "model", steps_per_mesh_cycle = 40.0, probes = Vec::new(), settle_fraction = None))]
#[allow(clippy::too_many_arguments)]
fn simulate<'py>(
    py: Python<'py>,
    model: &Model,
    speed_rpm: f64,
    duration_s: f64,
    to_rpm: Option<f64>,
    load_nm: Option<f64>,
    backlash_um: Option<f64>,
    ste_um: f64,
    stiffness_variation: &str,
    steps_per_mesh_cycle: f64,
    probes: Vec<String>,
    settle_fraction: Option<f64>,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    use report::StiffnessVariation as V;
    let stiffness_variation = pick(
        "stiffness_variation",
        stiffness_variation,
        &[
            ("model", V::Model),
            ("constant", V::Constant),
            ("rectangular", V::Rectangular),
            ("contact-line", V::ContactLine),
        ],
    )?;
    let req = report::SimulateRequest {
        speed_rpm,
        to_rpm,
        duration_s,
        load_nm,
        backlash_um,
        ste_um,
        stiffness_variation,
        steps_per_mesh_cycle,
        probes,
        settle_fraction,
    };
    let file = model.file();
    let source = model.model.clone();
    let report = run_interruptible(py, move |progress| {
        report::simulate(&file, &req, &mut |_, _| progress())
    })?
    .map_err(report_err)?;
    let summary = report.to_json_pretty().map_err(report_err)?;
    let traces = traces_dict(py, &source, report.result)?;
    Ok((summary, traces))
}

/// The simulation's traces as numpy arrays: `time_s`, `speed_rpm`, and per helix,
/// bearing and probe its series (SI units, as the names say).
fn traces_dict<'py>(
    py: Python<'py>,
    model: &RustModel,
    r: geared_rotor_monitor::sim::SimResult,
) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("time_s", PyArray1::from_vec(py, r.time_s))?;
    out.set_item("speed_rpm", PyArray1::from_vec(py, r.speed_rpm))?;
    let helices = PyDict::new(py);
    for h in r.helices {
        let d = PyDict::new(py);
        d.set_item("force_n", PyArray1::from_vec(py, h.force_n))?;
        d.set_item("dte_m", PyArray1::from_vec(py, h.dte_m))?;
        d.set_item("static_force_n", h.static_force_n)?;
        d.set_item("static_deflection_m", h.static_deflection_m)?;
        helices.set_item(h.name, d)?;
    }
    out.set_item("helices", helices)?;
    let bearings = PyDict::new(py);
    for b in r.bearings {
        let d = PyDict::new(py);
        d.set_item("fx_n", PyArray1::from_vec(py, b.fx_n))?;
        d.set_item("fy_n", PyArray1::from_vec(py, b.fy_n))?;
        d.set_item("fz_n", PyArray1::from_vec(py, b.fz_n))?;
        bearings.set_item(b.name, d)?;
    }
    out.set_item("bearings", bearings)?;
    let probes = PyDict::new(py);
    for p in r.probes {
        use geared_rotor_monitor::model::dof::Dof;
        // SI units here (m, rad); the CLI's CSV writes µm and µrad.
        let dof = match p.dof {
            Dof::X => "x_m",
            Dof::Y => "y_m",
            Dof::Z => "z_m",
            Dof::ThetaX => "rx_rad",
            Dof::ThetaY => "ry_rad",
            Dof::ThetaZ => "rz_rad",
        };
        let name = format!("{} {dof}", model.node_name(p.node));
        probes.set_item(name, PyArray1::from_vec(py, p.displacement))?;
    }
    out.set_item("probes", probes)?;
    Ok(out)
}

/// `mesh-map`: critical speeds against the mean mesh stiffness (a factor on the
/// model's), and their band under the stiffness ripple, as `mesh-map --format json`.
#[pyfunction]
#[pyo3(signature = (model, from_rpm = None, to_rpm = None, steps = 101, load_nm = None, orders = Vec::new(), from_factor = 0.5, to_factor = 1.5, factor_steps = 11, gear_set = None, max_frequency_hz = None, ripple = true, solver_name = "fast"))]
#[allow(clippy::too_many_arguments)]
fn mesh_map(
    py: Python<'_>,
    model: &Model,
    from_rpm: Option<f64>,
    to_rpm: Option<f64>,
    steps: usize,
    load_nm: Option<f64>,
    orders: Vec<String>,
    from_factor: f64,
    to_factor: f64,
    factor_steps: usize,
    gear_set: Option<String>,
    max_frequency_hz: Option<f64>,
    ripple: bool,
    solver_name: &str,
) -> PyResult<String> {
    let req = report::MeshMapRequest {
        load_nm,
        from_rpm,
        to_rpm,
        steps,
        orders,
        solver: solver(solver_name)?,
        from_factor,
        to_factor,
        factor_steps,
        gear_set,
        max_frequency_hz,
        ripple,
    };
    let file = model.file();
    run_report(
        py,
        move |progress| report::mesh_map(&file, &req, progress),
        |r| r.to_json_pretty(),
    )
}

/// `convergence`: the modes of the model refined n times, compared with the finest,
/// as `convergence --format json`.
#[pyfunction]
#[pyo3(signature = (model, refinements = vec![1, 2, 4], speed_rpm = None, load_nm = None, max_frequency_hz = None))]
fn convergence(
    py: Python<'_>,
    model: &Model,
    refinements: Vec<usize>,
    speed_rpm: Option<f64>,
    load_nm: Option<f64>,
    max_frequency_hz: Option<f64>,
) -> PyResult<String> {
    let req = report::ConvergenceRequest {
        load_nm,
        refinements,
        speed_rpm,
        max_frequency_hz,
    };
    let file = model.file();
    run_report(
        py,
        move |progress| report::convergence(&file, &req, progress),
        |r| r.to_json_pretty(),
    )
}

/// `check-model`: what the model holds (shafts, nodes, DOF, meshes, bearings, the
/// rigid-body modes at standstill), as `check-model --format json`.
#[pyfunction]
#[pyo3(signature = (model, count_rigid_max_dof = 1500))]
fn check(py: Python<'_>, model: &Model, count_rigid_max_dof: usize) -> PyResult<String> {
    let req = report::CheckModelRequest {
        count_rigid_max_dof,
    };
    let file = model.file();
    run_report(
        py,
        move |progress| report::check_model(&file, &req, progress),
        |r| r.to_json_pretty(),
    )
}

/// `calibrate`: fits named machine-file parameters to measured targets (a targets
/// file), as `calibrate --format json`; the model is written to `machine_file` first
/// (the fit edits the file's numbers by path). Returns the JSON and the updated
/// machine file's text.
#[pyfunction]
#[pyo3(signature = (model, machine_file, targets, params = Vec::new(), speed_rpm = 0.0, load_nm = 0.0, max_iterations = None, starts = None, seed = None, pairing = None, dense = false))]
#[allow(clippy::too_many_arguments)]
fn calibrate(
    py: Python<'_>,
    model: &Model,
    machine_file: PathBuf,
    targets: PathBuf,
    params: Vec<String>,
    speed_rpm: f64,
    load_nm: f64,
    max_iterations: Option<usize>,
    starts: Option<usize>,
    seed: Option<u64>,
    pairing: Option<String>,
    dense: bool,
) -> PyResult<(String, String)> {
    use geared_rotor_monitor::analysis::calibrate::Pairing;
    let pairing = match pairing.as_deref() {
        None => None,
        Some(name) => Some(pick(
            "pairing",
            name,
            &[("mac", Pairing::Mac), ("frequency", Pairing::Frequency)],
        )?),
    };
    let text = yaml::to_string(&model.document)
        .map_err(|e| ModelError::new_err(format!("{}: {e}", model.source.display())))?;
    std::fs::write(&machine_file, text).map_err(|e| {
        GearedRotorMonitorError::new_err(format!("cannot write {}: {e}", machine_file.display()))
    })?;
    let req = report::CalibrateRequest {
        targets,
        params,
        speed_rpm,
        load_nm,
        max_iterations,
        starts,
        seed,
        pairing,
        dense,
    };
    let report = run_interruptible(py, move |progress| {
        report::calibrate(&machine_file, &req, progress)
    })?
    .map_err(report_err)?;
    let updated = report.updated_machine_file().map_err(report_err)?;
    Ok((report.to_json_pretty().map_err(report_err)?, updated))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add(
        "GearedRotorMonitorError",
        py.get_type::<GearedRotorMonitorError>(),
    )?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("AnalysisError", py.get_type::<AnalysisError>())?;
    m.add("ParamsError", py.get_type::<ParamsError>())?;
    m.add("BagError", py.get_type::<BagError>())?;
    m.add_class::<Model>()?;
    m.add_class::<Engine>()?;
    m.add_function(wrap_pyfunction!(replay_bag, m)?)?;
    m.add_function(wrap_pyfunction!(modal, m)?)?;
    m.add_function(wrap_pyfunction!(campbell, m)?)?;
    m.add_function(wrap_pyfunction!(critical_speeds, m)?)?;
    m.add_function(wrap_pyfunction!(response, m)?)?;
    m.add_function(wrap_pyfunction!(stability, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(mesh_map, m)?)?;
    m.add_function(wrap_pyfunction!(convergence, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // Timings depend on it: the dev profile leaves this crate's code at opt-level 1.
    m.add(
        "__build_profile__",
        if cfg!(debug_assertions) {
            "dev"
        } else {
            "release"
        },
    )?;
    Ok(())
}

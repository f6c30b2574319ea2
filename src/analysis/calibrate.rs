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
//! Must not: read or write files, print. The command (`cli::calibrate`) does that.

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

fn input(what: impl Into<String>, reason: impl Into<String>) -> CalibrateError {
    CalibrateError::Input {
        what: what.into(),
        reason: reason.into(),
    }
}

// ---------------------------------------------------------------------------
// Parameter paths on the YAML value tree
// ---------------------------------------------------------------------------

#[derive(Debug, Clone, PartialEq)]
enum Segment {
    Key(String),
    Index(usize),
}

fn parse_path(path: &str) -> Result<Vec<Segment>, CalibrateError> {
    let err = |reason: String| CalibrateError::Path {
        path: path.to_string(),
        reason,
    };
    let mut out = Vec::new();
    for part in path.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if key.is_empty() && out.is_empty() {
            return Err(err(
                "must start with a key (e.g. bearings[0].stiffness.x_x)".into(),
            ));
        }
        if !key.is_empty() {
            out.push(Segment::Key(key.to_string()));
        } else if rest.is_empty() {
            return Err(err("empty segment".into()));
        }
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .ok_or_else(|| err(format!("unclosed '[' in {part:?}")))?;
            let index: usize = rest[1..close]
                .trim()
                .parse()
                .map_err(|_| err(format!("{:?} is not an index", &rest[1..close])))?;
            out.push(Segment::Index(index));
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return Err(err(format!("unexpected {rest:?} after an index")));
            }
        }
    }
    Ok(out)
}

fn describe(value: &Value) -> String {
    match value {
        Value::Map(m) => {
            let keys: Vec<String> = m
                .keys()
                .filter_map(|k| k.as_str().map(str::to_string))
                .collect();
            format!("a mapping with keys {}", keys.join(", "))
        }
        Value::Seq(s) => format!("a list of {} entries", s.len()),
        other => other.kind().into(),
    }
}

fn walk_mut<'a>(root: &'a mut Value, path: &str) -> Result<&'a mut Value, CalibrateError> {
    let segments = parse_path(path)?;
    let mut here = root;
    let mut at = String::new();
    for seg in segments {
        let err = |reason: String| CalibrateError::Path {
            path: path.to_string(),
            reason,
        };
        let found = describe(here);
        here = match (&seg, here) {
            (Segment::Key(k), Value::Map(m)) => m
                .get_mut(k.as_str())
                .ok_or_else(|| err(format!("no key {k:?} at {at:?} ({found})")))?,
            (Segment::Index(i), Value::Seq(s)) => {
                let n = s.len();
                s.get_mut(*i)
                    .ok_or_else(|| err(format!("index {i} out of range at {at:?} ({n} entries)")))?
            }
            (Segment::Key(k), _) => {
                return Err(err(format!("key {k:?} asked of {found} at {at:?}")))
            }
            (Segment::Index(i), _) => {
                return Err(err(format!("index [{i}] asked of {found} at {at:?}")))
            }
        };
        match seg {
            Segment::Key(k) if at.is_empty() => at = k,
            Segment::Key(k) => at = format!("{at}.{k}"),
            Segment::Index(i) => at = format!("{at}[{i}]"),
        }
    }
    Ok(here)
}

/// The number at `path` in a parsed machine file.
pub fn get_value(root: &Value, path: &str) -> Result<f64, CalibrateError> {
    let mut copy = root.clone();
    let v = walk_mut(&mut copy, path)?;
    v.as_f64().ok_or_else(|| CalibrateError::Path {
        path: path.to_string(),
        reason: format!("holds {}, not a number", describe(v)),
    })
}

/// Writes `value` at `path` (which must already hold a number).
pub fn set_value(root: &mut Value, path: &str, value: f64) -> Result<(), CalibrateError> {
    let v = walk_mut(root, path)?;
    if v.as_f64().is_none() {
        return Err(CalibrateError::Path {
            path: path.to_string(),
            reason: format!("holds {}, not a number", describe(v)),
        });
    }
    *v = Value::Float(value);
    Ok(())
}

// ---------------------------------------------------------------------------
// Problem statement
// ---------------------------------------------------------------------------

/// One fitted parameter: the number at `path` (and at every path of `also`, which
/// takes the same value: isotropic bearings, symmetric shafts), within bounds.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Parameter {
    pub path: String,
    #[serde(default)]
    pub also: Vec<String>,
    pub lower: f64,
    pub upper: f64,
    /// Start value; the file's value at `path` when absent (clamped into the bounds).
    #[serde(default)]
    pub initial: Option<f64>,
}

/// Which modes a target may be paired with.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModeSelector {
    #[serde(default)]
    pub kind: Option<String>,
    #[serde(default)]
    pub whirl: Option<String>,
    /// `true`: only real (overdamped) roots; `false`: only oscillating modes.
    #[serde(default)]
    pub overdamped: Option<bool>,
    /// The mode's position in the session's list (sorted by |λ|), if fixed.
    #[serde(default)]
    pub index: Option<usize>,
}

/// What a target measures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Quantity {
    /// |λ|/2π of a mode, and optionally its damping ratio.
    Mode {
        frequency_hz: f64,
        damping_ratio: Option<f64>,
    },
    /// The reference-shaft speed where the damped frequency of a mode meets `order`.
    Critical { order: String, speed_rpm: f64 },
    /// No mode (of the selector) inside [from_hz, to_hz]: this target is slot `slot`
    /// of the band and takes its slot-th deepest mode inside (none: satisfied).
    Clear {
        from_hz: f64,
        to_hz: f64,
        slot: usize,
    },
}

impl Quantity {
    /// The edge of a clear band a mode at `f` is pulled to: the nearer one in ratio
    /// (ln f/a against ln b/f: for [1, 615] Hz a mode at 282 Hz goes up, not to 1 Hz),
    /// the upper when the band starts at 0.
    fn clear_edge(from_hz: f64, to_hz: f64, f: f64) -> f64 {
        if from_hz <= 0.0 || to_hz / f <= f / from_hz {
            to_hz
        } else {
            from_hz
        }
    }
}

/// One target, with the operating point it is measured at.
#[derive(Debug, Clone, Serialize)]
pub struct Target {
    pub name: String,
    pub quantity: Quantity,
    pub selector: ModeSelector,
    pub speed_rpm: f64,
    pub load_nm: f64,
    pub weight: f64,
    /// Weight of the damping-ratio residual relative to `weight`.
    pub damping_weight: f64,
}

/// How a target is re-paired with a mode at each evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Pairing {
    /// Highest MAC with the target's shape of the last accepted evaluation (the
    /// first pairing is by nearest frequency among the selected modes).
    #[default]
    Mac,
    /// Nearest frequency among the selected modes at every evaluation.
    Frequency,
}

/// Settings of the fit.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FitOptions {
    pub max_iterations: usize,
    /// Stop when the relative cost decrease of an accepted step is below this.
    pub cost_tolerance: f64,
    /// Stop when no parameter moves by more than this (in ln p, or p/|p|).
    pub step_tolerance: f64,
    pub pairing: Pairing,
    /// Relative step of the central differences of the matrices.
    pub matrix_step: f64,
    pub solver_dense: bool,
    /// Fits from this many starts: the file's values, then Latin-hypercube samples of
    /// the bounds (in u); the lowest final cost wins. Many close targets give a cost
    /// with many local minima, which one start cannot get out of.
    pub starts: usize,
    /// Seed of the Latin hypercube (the same seed gives the same starts).
    pub seed: u64,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            max_iterations: 40,
            cost_tolerance: 1e-10,
            step_tolerance: 1e-9,
            pairing: Pairing::Mac,
            matrix_step: 1e-5,
            solver_dense: false,
            starts: 1,
            seed: 1,
        }
    }
}

/// A target as written in a targets file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct TargetFile {
    name: Option<String>,
    frequency_hz: Option<f64>,
    damping_ratio: Option<f64>,
    /// Critical speed on this excitation order (e.g. "mesh A 1x").
    critical_order: Option<String>,
    /// Critical speed, rpm (or give `frequency_hz`: speed = 60 f / order).
    critical_speed_rpm: Option<f64>,
    /// A band [from, to] Hz that must hold no mode of the selector.
    clear_band_hz: Option<[f64; 2]>,
    /// How many modes inside the band the fit acts on at once (default 8).
    slots: Option<usize>,
    #[serde(default, flatten)]
    selector: ModeSelector,
    speed_rpm: Option<f64>,
    load_nm: Option<f64>,
    weight: Option<f64>,
    damping_weight: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct OperatingDefaults {
    speed_rpm: f64,
    #[serde(default)]
    load_nm: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct CalibrationFile {
    operating: Option<OperatingDefaults>,
    #[serde(default)]
    parameters: Vec<Parameter>,
    targets: Vec<TargetFile>,
    #[serde(default)]
    options: Option<FitOptions>,
}

/// Everything a targets file gives.
#[derive(Debug, Clone)]
pub struct Calibration {
    pub parameters: Vec<Parameter>,
    pub targets: Vec<Target>,
    pub options: FitOptions,
}

fn finite_positive(what: &str, v: f64) -> Result<f64, CalibrateError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(input(
            what.to_string(),
            format!("must be a finite number > 0, got {v}"),
        ))
    }
}

/// Reads a YAML targets file (`operating`, `parameters`, `targets`, `options`).
/// `speed_rpm`/`load_nm` are the defaults when the file has no `operating`.
pub fn calibration_from_yaml(
    text: &str,
    file: &Path,
    default_op: Option<(f64, f64)>,
) -> Result<Calibration, CalibrateError> {
    let f: CalibrationFile =
        yaml::from_str(text).map_err(|e| input(file.display().to_string(), e.to_string()))?;
    let op = f.operating.map(|o| (o.speed_rpm, o.load_nm)).or(default_op);
    let mut targets = Vec::new();
    for (i, t) in f.targets.into_iter().enumerate() {
        targets.extend(target_of(t, i, op, file)?);
    }
    let cal = Calibration {
        parameters: f.parameters,
        targets,
        options: f.options.unwrap_or_default(),
    };
    check_parameters(&cal.parameters)?;
    Ok(cal)
}

/// The target(s) of one entry of a targets file: one, or a clear band's slots.
fn target_of(
    t: TargetFile,
    i: usize,
    op: Option<(f64, f64)>,
    file: &Path,
) -> Result<Vec<Target>, CalibrateError> {
    let name = t
        .name
        .clone()
        .unwrap_or_else(|| format!("target {}", i + 1));
    let what = format!("{}: targets[{i}] ({name})", file.display());
    let critical_target = t.critical_order.is_some();
    let speed_rpm = t
        .speed_rpm
        .or(op.map(|o| o.0))
        .or(critical_target.then_some(0.0))
        .ok_or_else(|| {
            input(
                &what,
                "no speed_rpm (give it on the target or in `operating:`)",
            )
        })?;
    let load_nm = t.load_nm.or(op.map(|o| o.1)).unwrap_or(0.0);
    if !speed_rpm.is_finite() || !load_nm.is_finite() {
        return Err(input(&what, "speed_rpm and load_nm must be finite"));
    }
    let weight = t.weight.unwrap_or(1.0);
    let damping_weight = t.damping_weight.unwrap_or(1.0);
    if !(weight.is_finite() && weight >= 0.0 && damping_weight.is_finite() && damping_weight >= 0.0)
    {
        return Err(input(&what, "weights must be finite and ≥ 0"));
    }
    if let Some(k) = &t.selector.kind {
        parse_kind(k).map_err(|r| input(&what, r))?;
    }
    if let Some(w) = &t.selector.whirl {
        parse_whirl(w).map_err(|r| input(&what, r))?;
    }
    if let Some([from_hz, to_hz]) = t.clear_band_hz {
        if t.frequency_hz.is_some()
            || t.damping_ratio.is_some()
            || t.critical_order.is_some()
            || t.critical_speed_rpm.is_some()
        {
            return Err(input(
                &what,
                "a clear band takes no frequency_hz, damping_ratio or critical speed",
            ));
        }
        if !(from_hz.is_finite() && to_hz.is_finite() && from_hz >= 0.0 && to_hz > from_hz) {
            return Err(input(
                &what,
                format!("clear_band_hz [{from_hz}, {to_hz}] must be 0 ≤ from < to"),
            ));
        }
        let slots = t.slots.unwrap_or(8);
        if !(1..=64).contains(&slots) {
            return Err(input(&what, format!("slots {slots} must be in 1..=64")));
        }
        return Ok((0..slots)
            .map(|slot| Target {
                name: name.clone(),
                quantity: Quantity::Clear {
                    from_hz,
                    to_hz,
                    slot,
                },
                selector: t.selector.clone(),
                speed_rpm,
                load_nm,
                weight,
                damping_weight,
            })
            .collect());
    }
    if t.slots.is_some() {
        return Err(input(&what, "slots belongs to a clear_band_hz target"));
    }
    let quantity = match (&t.critical_order, t.critical_speed_rpm) {
        (Some(order), speed) => {
            if t.damping_ratio.is_some() {
                return Err(input(
                    &what,
                    "a critical-speed target takes no damping_ratio",
                ));
            }
            let speed_rpm = match (speed, t.frequency_hz) {
                (Some(s), None) => finite_positive(&format!("{what}: critical_speed_rpm"), s)?,
                // Resolved against the order's per-rev count when the model is known.
                (None, Some(f)) => -finite_positive(&format!("{what}: frequency_hz"), f)?,
                _ => return Err(input(
                    &what,
                    "a critical-speed target needs exactly one of critical_speed_rpm, frequency_hz",
                )),
            };
            Quantity::Critical {
                order: order.clone(),
                speed_rpm,
            }
        }
        (None, Some(_)) => {
            return Err(input(&what, "critical_speed_rpm needs critical_order"));
        }
        (None, None) => {
            let f = t
                .frequency_hz
                .ok_or_else(|| input(&what, "needs frequency_hz (or critical_order)"))?;
            let frequency_hz = finite_positive(&format!("{what}: frequency_hz"), f)?;
            if let Some(z) = t.damping_ratio {
                if !(z.is_finite() && (0.0..=1.0).contains(&z)) {
                    return Err(input(&what, format!("damping_ratio {z} must be in [0, 1]")));
                }
            }
            Quantity::Mode {
                frequency_hz,
                damping_ratio: t.damping_ratio,
            }
        }
    };
    Ok(vec![Target {
        name,
        quantity,
        selector: t.selector,
        speed_rpm,
        load_nm,
        weight,
        damping_weight,
    }])
}

/// Reads a CSV of targets: a header naming `frequency_hz` or `critical_order` and
/// optionally `name`, `kind`, `whirl`, `damping_ratio`, `weight`, `speed_rpm`,
/// `load_nm`, `critical_speed_rpm`, `amplitude`; one target per line. A line with
/// `frequency_hz` is a mode (tap-test frequencies); a line with `critical_order` is
/// a critical speed on that order (`critical_speed_rpm`, or `frequency_hz` on the
/// order line), as the YAML form — the resonances.csv of `replay
/// --vibration-topic` is such a file. On a critical-speed line `damping_ratio` (the
/// half-power ζ of a resonance peak) is checked to be a number and not fitted: a
/// critical-speed target fits the speed only; `amplitude` is accepted and ignored.
/// `default_op` gives speed and load (a tap test is usually at rest: 0 rpm).
pub fn targets_from_csv(
    text: &str,
    file: &Path,
    default_op: (f64, f64),
) -> Result<Vec<Target>, CalibrateError> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let (_, header) = lines
        .next()
        .ok_or_else(|| input(file.display().to_string(), "empty CSV (need a header line)"))?;
    let cols: Vec<String> = header.split(',').map(|c| c.trim().to_lowercase()).collect();
    let known = [
        "name",
        "frequency_hz",
        "kind",
        "whirl",
        "damping_ratio",
        "weight",
        "speed_rpm",
        "load_nm",
        "critical_order",
        "critical_speed_rpm",
        "amplitude",
    ];
    if let Some(c) = cols.iter().find(|c| !known.contains(&c.as_str())) {
        return Err(input(
            file.display().to_string(),
            format!("unknown column {c:?} (known: {})", known.join(", ")),
        ));
    }
    if !cols
        .iter()
        .any(|c| c == "frequency_hz" || c == "critical_order")
    {
        return Err(input(
            file.display().to_string(),
            "the header has no frequency_hz or critical_order column",
        ));
    }
    let mut out = Vec::new();
    for (ln, line) in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let what = format!("{}:{}", file.display(), ln + 1);
        if cells.len() != cols.len() {
            return Err(input(
                &what,
                format!("{} fields, the header has {}", cells.len(), cols.len()),
            ));
        }
        let mut t = TargetFile {
            name: None,
            frequency_hz: None,
            damping_ratio: None,
            critical_order: None,
            critical_speed_rpm: None,
            clear_band_hz: None,
            slots: None,
            selector: ModeSelector::default(),
            speed_rpm: None,
            load_nm: None,
            weight: None,
            damping_weight: None,
        };
        for (c, cell) in cols.iter().zip(&cells) {
            if cell.is_empty() {
                continue;
            }
            let num = || -> Result<f64, CalibrateError> {
                cell.parse::<f64>()
                    .map_err(|_| input(&what, format!("{c}: {cell:?} is not a number")))
            };
            match c.as_str() {
                "name" => t.name = Some(cell.to_string()),
                "frequency_hz" => t.frequency_hz = Some(num()?),
                "damping_ratio" => t.damping_ratio = Some(num()?),
                "weight" => t.weight = Some(num()?),
                "speed_rpm" => t.speed_rpm = Some(num()?),
                "load_nm" => t.load_nm = Some(num()?),
                "kind" => t.selector.kind = Some(cell.to_string()),
                "whirl" => t.selector.whirl = Some(cell.to_string()),
                "critical_order" => t.critical_order = Some(cell.to_string()),
                "critical_speed_rpm" => t.critical_speed_rpm = Some(num()?),
                // Measured with the peak, not a target quantity.
                "amplitude" => {
                    num()?;
                }
                _ => {}
            }
        }
        if t.critical_order.is_some() {
            t.damping_ratio = None;
        }
        let i = out.len();
        out.extend(target_of(t, i, Some(default_op), Path::new(&what))?);
    }
    if out.is_empty() {
        return Err(input(file.display().to_string(), "no target lines"));
    }
    Ok(out)
}

/// Parses `PATH=LO..HI` (a parameter given on the command line).
pub fn parameter_from_arg(arg: &str) -> Result<Parameter, CalibrateError> {
    let bad = |reason: &str| input(format!("--param {arg:?}"), reason.to_string());
    let (path, range) = arg
        .split_once('=')
        .ok_or_else(|| bad("expected PATH=LOWER..UPPER"))?;
    let (lo, hi) = range
        .split_once("..")
        .ok_or_else(|| bad("expected LOWER..UPPER after '='"))?;
    let lower = lo
        .trim()
        .parse()
        .map_err(|_| bad("lower bound is not a number"))?;
    let upper = hi
        .trim()
        .parse()
        .map_err(|_| bad("upper bound is not a number"))?;
    let p = Parameter {
        path: path.trim().to_string(),
        also: Vec::new(),
        lower,
        upper,
        initial: None,
    };
    check_parameters(std::slice::from_ref(&p))?;
    Ok(p)
}

fn check_parameters(params: &[Parameter]) -> Result<(), CalibrateError> {
    for p in params {
        parse_path(&p.path)?;
        for a in &p.also {
            parse_path(a)?;
        }
        if !(p.lower.is_finite() && p.upper.is_finite() && p.lower < p.upper) {
            return Err(CalibrateError::Path {
                path: p.path.clone(),
                reason: format!(
                    "bounds [{}, {}] must be finite with lower < upper",
                    p.lower, p.upper
                ),
            });
        }
    }
    Ok(())
}

fn parse_kind(s: &str) -> Result<ModeKind, String> {
    Ok(match s.trim().to_lowercase().as_str() {
        "lateral" => ModeKind::Lateral,
        "axial" => ModeKind::Axial,
        "torsional" => ModeKind::Torsional,
        "coupled" => ModeKind::Coupled,
        other => {
            return Err(format!(
                "kind {other:?} (known: lateral, axial, torsional, coupled)"
            ))
        }
    })
}

fn parse_whirl(s: &str) -> Result<Whirl, String> {
    Ok(match s.trim().to_lowercase().as_str() {
        "forward" => Whirl::Forward,
        "backward" => Whirl::Backward,
        "mixed" => Whirl::Mixed,
        "none" => Whirl::None,
        other => {
            return Err(format!(
                "whirl {other:?} (known: forward, backward, mixed, none)"
            ))
        }
    })
}

// ---------------------------------------------------------------------------
// Evaluation of one parameter vector
// ---------------------------------------------------------------------------

/// The machine file as a value tree, and the parameters being fitted in it.
#[derive(Debug, Clone)]
pub struct Problem {
    pub base: Value,
    pub file: std::path::PathBuf,
    pub parameters: Vec<Parameter>,
    pub targets: Vec<Target>,
    pub options: FitOptions,
}

impl Problem {
    /// Checks every path and target against the machine file `text`.
    pub fn new(text: &str, file: &Path, cal: Calibration) -> Result<Self, CalibrateError> {
        let base: Value = yaml::from_str(text).map_err(|e| CalibrateError::Model {
            values: "as read".into(),
            message: format!("{}: {e}", file.display()),
        })?;
        if cal.parameters.is_empty() {
            return Err(input("calibration", "no parameters to fit"));
        }
        if cal.targets.is_empty() {
            return Err(input("calibration", "no targets"));
        }
        for p in &cal.parameters {
            for path in std::iter::once(&p.path).chain(&p.also) {
                get_value(&base, path)?;
            }
        }
        let mut problem = Self {
            base,
            file: file.to_path_buf(),
            parameters: cal.parameters,
            targets: cal.targets,
            options: cal.options,
        };
        let model = problem.model_at(&problem.initial())?;
        let orders = excitation_orders(&model);
        for t in &mut problem.targets {
            if let Quantity::Critical { order, speed_rpm } = &mut t.quantity {
                let o = find_order(&orders, order).ok_or_else(|| CalibrateError::Target {
                    target: t.name.clone(),
                    reason: format!(
                        "unknown order {order:?} (known: {})",
                        orders
                            .iter()
                            .map(|o| o.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                })?;
                if *speed_rpm < 0.0 {
                    *speed_rpm = -*speed_rpm * 60.0 / o.per_rev;
                }
                *order = o.name.clone();
            }
        }
        Ok(problem)
    }

    /// Start values: `initial`, else the file's value, clamped into the bounds.
    pub fn initial(&self) -> Vec<f64> {
        self.parameters
            .iter()
            .map(|p| {
                p.initial
                    .or_else(|| get_value(&self.base, &p.path).ok())
                    .unwrap_or(0.5 * (p.lower + p.upper))
                    .clamp(p.lower, p.upper)
            })
            .collect()
    }

    /// The value tree with `values` written in.
    pub fn tree_at(&self, values: &[f64]) -> Result<Value, CalibrateError> {
        let mut tree = self.base.clone();
        for (p, &v) in self.parameters.iter().zip(values) {
            for path in std::iter::once(&p.path).chain(&p.also) {
                set_value(&mut tree, path, v)?;
            }
        }
        Ok(tree)
    }

    /// The validated model with `values` written in.
    pub fn model_at(&self, values: &[f64]) -> Result<Model, CalibrateError> {
        let tree = self.tree_at(values)?;
        let text = yaml::to_string(&tree).map_err(|e| CalibrateError::Model {
            values: format!("{values:?}"),
            message: e.to_string(),
        })?;
        Model::from_yaml_str(&text, &self.file).map_err(|e| CalibrateError::Model {
            values: format!("{values:?}"),
            message: e.to_string(),
        })
    }

    fn log_scaled(&self, k: usize) -> bool {
        self.parameters[k].lower > 0.0
    }
}

/// The mode a target was paired with at one evaluation.
#[derive(Debug, Clone, Serialize)]
pub struct Paired {
    /// `None`: a clear-band slot with no mode inside the band.
    pub mode_index: Option<usize>,
    /// Model values: frequency |λ|/2π (or critical speed, rpm) and damping ratio.
    pub value: f64,
    pub damping_ratio: f64,
    pub kind: ModeKind,
    pub whirl: Whirl,
    pub overdamped: bool,
    /// MAC with the shape of the last accepted evaluation (1 at the first).
    pub mac: f64,
    #[serde(skip)]
    pub shape: Vec<Complex64>,
    /// d value / d p and d ζ / d p per parameter (physical p).
    pub d_value: Vec<f64>,
    pub d_damping: Vec<f64>,
}

/// The model evaluated at one parameter vector.
#[derive(Debug, Clone)]
pub struct Evaluation {
    pub values: Vec<f64>,
    pub paired: Vec<Paired>,
    /// Weighted relative residuals in [`residual_labels`] order.
    pub residuals: Vec<f64>,
    /// d residual / d u (u = ln p for log-scaled parameters), rows = residuals.
    pub jacobian: DMatrix<f64>,
}

fn dense_of(m: &faer::Mat<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

struct Mats {
    m: DMatrix<f64>,
    d: DMatrix<f64>,
    k: DMatrix<f64>,
}

fn mats_of(m: &Matrices) -> Mats {
    Mats {
        m: dense_of(&m.mass),
        d: dense_of(&m.damping),
        k: dense_of(&m.stiffness),
    }
}

/// P(λ) = λ²M + λD + K as a complex matrix.
fn pencil(a: &Mats, lambda: Complex64) -> DMatrix<Complex64> {
    let n = a.m.nrows();
    DMatrix::from_fn(n, n, |i, j| {
        lambda * lambda * a.m[(i, j)] + lambda * a.d[(i, j)] + a.k[(i, j)]
    })
}

/// Left eigenvector ψ (ψᴴP(λ) = 0) by two steps of inverse iteration on P(λ)ᴴ,
/// shifted off λ by 1e-10|λ| so the factorisation exists.
fn left_vector(a: &Mats, lambda: Complex64) -> Option<DVector<Complex64>> {
    let shift = lambda + Complex64::new(1e-10 * lambda.norm().max(1.0), 1e-10 * lambda.norm());
    let ph = pencil(a, shift).adjoint();
    let lu = ph.lu();
    let n = a.m.nrows();
    let mut y = DVector::from_fn(n, |i, _| Complex64::new(1.0 + 0.1 * (i % 7) as f64, 0.3));
    for _ in 0..3 {
        y = lu.solve(&y)?;
        let norm = y.norm();
        if !norm.is_finite() || norm == 0.0 {
            return None;
        }
        y /= Complex64::new(norm, 0.0);
    }
    Some(y)
}

/// dλ from (S1) for each derivative triple (∂M, ∂D, ∂K).
fn eigen_derivatives(
    a: &Mats,
    lambda: Complex64,
    shape: &[Complex64],
    derivs: &[Mats],
) -> Option<Vec<Complex64>> {
    let x = DVector::from_column_slice(shape);
    let y = left_vector(a, lambda)?;
    let dp = (a.m.map(|v| Complex64::new(2.0 * v, 0.0)) * lambda + a.d.map(Complex64::from)) * &x;
    let denom = y.dotc(&dp);
    if denom.norm() == 0.0 || !denom.is_finite() {
        return None;
    }
    Some(
        derivs
            .iter()
            .map(|d| {
                let dx = (d.m.map(Complex64::from) * (lambda * lambda)
                    + d.d.map(Complex64::from) * lambda
                    + d.k.map(Complex64::from))
                    * &x;
                -y.dotc(&dx) / denom
            })
            .collect(),
    )
}

fn freq_derivative(lambda: Complex64, dl: Complex64) -> f64 {
    let r = lambda.norm();
    (lambda.conj() * dl).re / (2.0 * std::f64::consts::PI * r)
}

fn zeta_derivative(lambda: Complex64, dl: Complex64) -> f64 {
    let r = lambda.norm();
    -dl.re / r + lambda.re * (lambda.conj() * dl).re / (r * r * r)
}

fn damped_derivative(lambda: Complex64, dl: Complex64) -> f64 {
    lambda.im.signum() * dl.im / (2.0 * std::f64::consts::PI)
}

fn selects(sel: &ModeSelector, m: &Mode) -> bool {
    if m.rigid_body {
        return false;
    }
    if let Some(i) = sel.index {
        return m.index == i;
    }
    if let Some(o) = sel.overdamped {
        if m.overdamped != o {
            return false;
        }
    }
    if let Some(k) = sel.kind.as_deref().and_then(|k| parse_kind(k).ok()) {
        if m.kind != k {
            return false;
        }
    }
    if let Some(w) = sel.whirl.as_deref().and_then(|w| parse_whirl(w).ok()) {
        if m.whirl != w {
            return false;
        }
    }
    true
}

struct Solved {
    system: System,
    op: OperatingPoint,
    modes: Vec<Mode>,
}

fn solve_at(
    system: System,
    speed_rpm: f64,
    load_nm: f64,
    up_to_hz: f64,
    dense: bool,
) -> Result<Solved, CalibrateError> {
    let modal_err = |message: String| CalibrateError::Modal { speed_rpm, message };
    let op = system
        .operating_point(speed_rpm, load_nm)
        .map_err(|e| modal_err(e.to_string()))?;
    let mut session = ModalSession::new(if dense { Solver::Dense } else { Solver::Fast });
    let result = session
        .solve(&system, &op, &Want::Cover { up_to_hz })
        .map_err(|e| modal_err(e.to_string()))?;
    Ok(Solved {
        system,
        op,
        modes: result.modes,
    })
}

/// Central-difference derivatives of the matrices at (speed, load) with respect to
/// each parameter (physical units) — (S1) needs ∂M, ∂D, ∂K.
fn matrix_derivatives(
    problem: &Problem,
    values: &[f64],
    speed_rpm: f64,
    load_nm: f64,
) -> Result<Vec<Mats>, CalibrateError> {
    let mut out = Vec::new();
    for k in 0..values.len() {
        let h = problem.options.matrix_step * values[k].abs().max(1e-12);
        let at = |v: f64| -> Result<Mats, CalibrateError> {
            let mut vals = values.to_vec();
            vals[k] = v;
            let model = problem.model_at(&vals)?;
            let system = System::new(&model).map_err(|e| CalibrateError::Model {
                values: format!("{vals:?}"),
                message: e.to_string(),
            })?;
            let op =
                system
                    .operating_point(speed_rpm, load_nm)
                    .map_err(|e| CalibrateError::Modal {
                        speed_rpm,
                        message: e.to_string(),
                    })?;
            Ok(mats_of(&system.matrices(&op)))
        };
        let plus = at(values[k] + h)?;
        let minus = at(values[k] - h)?;
        out.push(Mats {
            m: (&plus.m - &minus.m) / (2.0 * h),
            d: (&plus.d - &minus.d) / (2.0 * h),
            k: (&plus.k - &minus.k) / (2.0 * h),
        });
    }
    Ok(out)
}

/// Derivative of the matrices in reference speed (rpm), central differences.
fn speed_derivative(system: &System, op: &OperatingPoint) -> Result<Mats, CalibrateError> {
    let h = 1e-3 * op.speed_rpm.abs().max(1.0);
    let at = |s: f64| -> Result<Mats, CalibrateError> {
        let op2 = system
            .operating_point(s, op.load_nm)
            .map_err(|e| CalibrateError::Modal {
                speed_rpm: s,
                message: e.to_string(),
            })?;
        Ok(mats_of(&system.matrices(&op2)))
    };
    let plus = at(op.speed_rpm + h)?;
    let minus = at(op.speed_rpm - h)?;
    Ok(Mats {
        m: (&plus.m - &minus.m) / (2.0 * h),
        d: (&plus.d - &minus.d) / (2.0 * h),
        k: (&plus.k - &minus.k) / (2.0 * h),
    })
}

/// Picks, for each target index in `group`, a mode of `modes`: by MAC with the
/// previous shape where there is one and pairing is MAC, else nearest value.
fn pair_modes(
    targets: &[&Target],
    goals: &[f64],
    previous: &[Option<Vec<Complex64>>],
    modes: &[Mode],
    pairing: Pairing,
    value_of: &dyn Fn(&Mode) -> f64,
) -> Vec<Option<(usize, f64)>> {
    // Candidate scores: (score, target, mode, mac); higher score first.
    let mut cands = Vec::new();
    for (ti, t) in targets.iter().enumerate() {
        for (mi, m) in modes.iter().enumerate() {
            if !selects(&t.selector, m) {
                continue;
            }
            let goal = goals[ti];
            let dist = ((value_of(m) - goal) / goal).abs();
            let (score, mac_v) = match (&previous[ti], pairing) {
                (Some(shape), Pairing::Mac) => {
                    let v = mac(shape, &m.shape);
                    (v - 1e-3 * dist, v)
                }
                _ => (-dist, 1.0),
            };
            cands.push((score, ti, mi, mac_v));
        }
    }
    cands.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut out = vec![None; targets.len()];
    let mut used = vec![false; modes.len()];
    for (_, ti, mi, mac_v) in cands {
        if out[ti].is_none() && !used[mi] {
            out[ti] = Some((mi, mac_v));
            used[mi] = true;
        }
    }
    out
}

/// Groups targets by operating point so one solve serves each group.
fn groups(targets: &[Target]) -> Vec<((f64, f64), Vec<usize>)> {
    let mut out: Vec<((f64, f64), Vec<usize>)> = Vec::new();
    for (i, t) in targets.iter().enumerate() {
        if matches!(t.quantity, Quantity::Critical { .. }) {
            continue;
        }
        let key = (t.speed_rpm, t.load_nm);
        match out.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(i),
            None => out.push((key, vec![i])),
        }
    }
    out
}

/// Labels of the residual vector: one per target, plus one per damping ratio.
pub fn residual_labels(targets: &[Target]) -> Vec<String> {
    let mut out = Vec::new();
    for t in targets {
        match &t.quantity {
            Quantity::Mode { damping_ratio, .. } => {
                out.push(format!("{} frequency", t.name));
                if damping_ratio.is_some() {
                    out.push(format!("{} damping ratio", t.name));
                }
            }
            Quantity::Critical { .. } => out.push(format!("{} critical speed", t.name)),
            Quantity::Clear { slot, .. } => out.push(format!("{} slot {}", t.name, slot + 1)),
        }
    }
    out
}

/// The model at `values`: modes paired with the targets, residuals and Jacobian.
/// `previous` holds each target's last accepted shape and (for critical speeds) speed.
pub fn evaluate(
    problem: &Problem,
    values: &[f64],
    previous: &[Option<(Vec<Complex64>, f64)>],
) -> Result<Evaluation, CalibrateError> {
    let model = problem.model_at(values)?;
    let mut paired: Vec<Option<Paired>> = vec![None; problem.targets.len()];
    pair_mode_targets(problem, values, &model, previous, &mut paired)?;
    pair_critical_targets(problem, values, &model, previous, &mut paired)?;
    let paired: Vec<Paired> = paired.into_iter().flatten().collect();
    let (residuals, jacobian) = residuals_and_jacobian(problem, values, &paired);
    Ok(Evaluation {
        values: values.to_vec(),
        paired,
        residuals,
        jacobian,
    })
}

/// The system of trial `model` (built from parameter vector `values`).
fn system_of(model: &Model, values: &[f64]) -> Result<System, CalibrateError> {
    System::new(model).map_err(|e| CalibrateError::Model {
        values: format!("{values:?}"),
        message: e.to_string(),
    })
}

/// How far above the highest target frequency the modes are solved for pairing: a
/// start far from the truth (a multi-start sample) has the target's mode well above
/// its goal.
const COVER: f64 = 3.0;

/// Pairs each mode target (into `paired`, by target) with a mode of `model`, with its
/// sensitivities (S1, S2): one solve per operating point, up to [`COVER`] × the
/// highest target frequency.
fn pair_mode_targets(
    problem: &Problem,
    values: &[f64],
    model: &Model,
    previous: &[Option<(Vec<Complex64>, f64)>],
    paired: &mut [Option<Paired>],
) -> Result<(), CalibrateError> {
    let top_hz = problem
        .targets
        .iter()
        .map(|t| match &t.quantity {
            Quantity::Mode { frequency_hz, .. } => *frequency_hz,
            Quantity::Clear { to_hz, .. } => *to_hz,
            Quantity::Critical { .. } => 0.0,
        })
        .fold(0.0, f64::max);
    for ((speed_rpm, load_nm), idx) in groups(&problem.targets) {
        let solved = solve_at(
            system_of(model, values)?,
            speed_rpm,
            load_nm,
            COVER * top_hz,
            problem.options.solver_dense,
        )?;
        let (clear_idx, mode_idx): (Vec<usize>, Vec<usize>) = idx
            .iter()
            .partition(|&&i| matches!(problem.targets[i].quantity, Quantity::Clear { .. }));
        let mut picks = pick_group_modes(problem, &mode_idx, previous, &solved.modes);
        let used: Vec<usize> = picks.iter().flatten().map(|p| p.0).collect();
        let clear_picks = pick_clear_modes(problem, &clear_idx, &used, &solved.modes);
        let mats = mats_of(&solved.system.matrices(&solved.op));
        let derivs = matrix_derivatives(problem, values, speed_rpm, load_nm)?;
        for (&ti, pick) in clear_idx.iter().zip(&clear_picks) {
            if pick.is_none() {
                paired[ti] = Some(Paired::empty_slot(values.len()));
            }
        }
        picks.extend(clear_picks.iter().map(|p| p.map(|mi| (mi, 1.0))));
        let order: Vec<usize> = mode_idx.iter().chain(&clear_idx).copied().collect();
        for (pi, &ti) in order.iter().enumerate() {
            let t = &problem.targets[ti];
            if paired[ti].is_some() {
                continue;
            }
            let (mi, mac_v) = picks[pi].ok_or_else(|| CalibrateError::Target {
                target: t.name.clone(),
                reason: format!(
                    "no mode of the model matches its selector below {:.0} Hz at {speed_rpm} rpm",
                    COVER * top_hz
                ),
            })?;
            let m = &solved.modes[mi];
            let dl =
                eigen_derivatives(&mats, m.eigenvalue, &m.shape, &derivs).ok_or_else(|| {
                    CalibrateError::Target {
                        target: t.name.clone(),
                        reason: "eigenvalue sensitivity undefined (defective root?)".into(),
                    }
                })?;
            paired[ti] = Some(Paired::of_mode(m, mac_v, &dl, values.len()));
        }
    }
    Ok(())
}

/// The modes inside each clear band of `idx` (the band's slots, in target order),
/// deepest first — the distance to the edge they are pulled to, relative to it —
/// among the selected modes not in `used` (paired with a mode target: measured).
fn pick_clear_modes(
    problem: &Problem,
    idx: &[usize],
    used: &[usize],
    modes: &[Mode],
) -> Vec<Option<usize>> {
    let mut out = vec![None; idx.len()];
    let mut start = 0;
    while start < idx.len() {
        let first = &problem.targets[idx[start]];
        let Quantity::Clear { from_hz, to_hz, .. } = first.quantity else {
            unreachable!("only clear-band targets are passed")
        };
        // The slots of one band are consecutive targets of one entry.
        let end = (start..idx.len())
            .find(|&k| {
                let t = &problem.targets[idx[k]];
                t.name != first.name
                    || !matches!(t.quantity, Quantity::Clear { from_hz: a, to_hz: b, .. }
                        if a == from_hz && b == to_hz)
            })
            .unwrap_or(idx.len());
        let mut inside: Vec<(f64, usize)> = modes
            .iter()
            .enumerate()
            .filter(|(mi, m)| {
                !used.contains(mi)
                    && selects(&first.selector, m)
                    && m.frequency_hz > from_hz
                    && m.frequency_hz < to_hz
            })
            .map(|(mi, m)| {
                let edge = Quantity::clear_edge(from_hz, to_hz, m.frequency_hz);
                (((m.frequency_hz - edge) / edge).abs(), mi)
            })
            .collect();
        inside.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        for (slot, &(_, mi)) in inside.iter().take(end - start).enumerate() {
            out[start + slot] = Some(mi);
        }
        start = end;
    }
    out
}

/// The modes of one operating point's targets `idx` (mode, MAC), paired by the
/// problem's rule against their goals and last shapes.
fn pick_group_modes(
    problem: &Problem,
    idx: &[usize],
    previous: &[Option<(Vec<Complex64>, f64)>],
    modes: &[Mode],
) -> Vec<Option<(usize, f64)>> {
    let group: Vec<&Target> = idx.iter().map(|&i| &problem.targets[i]).collect();
    let prev: Vec<Option<Vec<Complex64>>> = idx
        .iter()
        .map(|&i| {
            previous
                .get(i)
                .and_then(|p| p.as_ref().map(|p| p.0.clone()))
        })
        .collect();
    let goals: Vec<f64> = group
        .iter()
        .map(|t| match t.quantity {
            Quantity::Mode { frequency_hz, .. } => frequency_hz,
            Quantity::Critical { .. } | Quantity::Clear { .. } => f64::NAN,
        })
        .collect();
    pair_modes(
        &group,
        &goals,
        &prev,
        modes,
        problem.options.pairing,
        &|m| m.frequency_hz,
    )
}

impl Paired {
    /// A clear-band slot without a mode inside: no residual, no sensitivity.
    fn empty_slot(np: usize) -> Paired {
        Paired {
            mode_index: None,
            value: f64::NAN,
            damping_ratio: f64::NAN,
            kind: ModeKind::Coupled,
            whirl: Whirl::None,
            overdamped: false,
            mac: 1.0,
            shape: Vec::new(),
            d_value: vec![0.0; np],
            d_damping: vec![0.0; np],
        }
    }

    /// Mode `m` as paired with a target (MAC `mac`), with its eigenvalue derivatives
    /// `dl` per parameter turned into frequency and damping-ratio ones (S2); an
    /// overdamped mode's damping ratio does not move.
    fn of_mode(m: &Mode, mac: f64, dl: &[Complex64], np: usize) -> Paired {
        Paired {
            mode_index: Some(m.index),
            value: m.frequency_hz,
            damping_ratio: m.damping_ratio,
            kind: m.kind,
            whirl: m.whirl,
            overdamped: m.overdamped,
            mac,
            shape: m.shape.clone(),
            d_value: dl
                .iter()
                .map(|d| freq_derivative(m.eigenvalue, *d))
                .collect(),
            d_damping: if m.overdamped {
                vec![0.0; np]
            } else {
                dl.iter()
                    .map(|d| zeta_derivative(m.eigenvalue, *d))
                    .collect()
            },
        }
    }
}

/// Pairs each critical-speed target (into `paired`, by target) with the critical
/// speed of its order, Newton from its last accepted speed (S3); at the first
/// evaluation from the start [`first_critical_starts`] assigns.
fn pair_critical_targets(
    problem: &Problem,
    values: &[f64],
    model: &Model,
    previous: &[Option<(Vec<Complex64>, f64)>],
    paired: &mut [Option<Paired>],
) -> Result<(), CalibrateError> {
    let orders = excitation_orders(model);
    let firsts = first_critical_starts(problem, values, model, previous)?;
    for (ti, t) in problem.targets.iter().enumerate() {
        let Quantity::Critical { order, speed_rpm } = &t.quantity else {
            continue;
        };
        let o = find_order(&orders, order).ok_or_else(|| CalibrateError::Target {
            target: t.name.clone(),
            reason: format!("unknown order {order:?}"),
        })?;
        let start = match previous.get(ti).and_then(|p| p.clone()) {
            Some((shape, n)) => (Some(shape), n),
            // `first_critical_starts` gives every such target one; its own speed else.
            None => firsts[ti].clone().unwrap_or((None, *speed_rpm)),
        };
        paired[ti] = Some(critical(problem, values, model, t, o.per_rev, start)?);
    }
    Ok(())
}

/// Where a critical target's Newton search starts: the shape of the mode to follow
/// (none: the one nearest the order line) and the speed, rpm.
type CriticalStart = (Option<Vec<Complex64>>, f64);

/// Where the Newton search of each critical target without a previous pairing
/// starts (by target; `None` for the others): the critical speeds of its order and
/// load found in 0.7–1.3 × its targets' speeds are assigned jointly — nearest speed
/// first, each to one target — so that close targets (the paper rig's 2068.5,
/// 2137.8 and 2152.4 Hz) start on distinct modes instead of all converging on the
/// one nearest each. A target left without one starts from its own speed.
fn first_critical_starts(
    problem: &Problem,
    values: &[f64],
    model: &Model,
    previous: &[Option<(Vec<Complex64>, f64)>],
) -> Result<Vec<Option<CriticalStart>>, CalibrateError> {
    let mut out = vec![None; problem.targets.len()];
    let first: Vec<usize> = (0..problem.targets.len())
        .filter(|&i| {
            matches!(problem.targets[i].quantity, Quantity::Critical { .. })
                && previous.get(i).and_then(|p| p.as_ref()).is_none()
        })
        .collect();
    if first.is_empty() {
        return Ok(out);
    }
    let orders = excitation_orders(model);
    let system = system_of(model, values)?;
    let mut done = vec![false; problem.targets.len()];
    for &ti in &first {
        if done[ti] {
            continue;
        }
        let t = &problem.targets[ti];
        let Quantity::Critical { order, .. } = &t.quantity else {
            unreachable!("only critical targets are collected")
        };
        // The targets sharing this one's order and load.
        let group: Vec<usize> = first
            .iter()
            .copied()
            .filter(|&i| {
                let u = &problem.targets[i];
                u.load_nm == t.load_nm
                    && matches!(&u.quantity, Quantity::Critical { order: o, .. } if o == order)
            })
            .collect();
        let speed_of = |i: usize| match problem.targets[i].quantity {
            Quantity::Critical { speed_rpm, .. } => speed_rpm,
            _ => unreachable!("only critical targets are grouped"),
        };
        for &i in &group {
            done[i] = true;
            out[i] = Some((None, speed_of(i)));
        }
        let Some(o) = find_order(&orders, order) else {
            continue; // `critical` names the unknown order.
        };
        let lo = group
            .iter()
            .map(|&i| speed_of(i))
            .fold(f64::INFINITY, f64::min);
        let hi = group.iter().map(|&i| speed_of(i)).fold(0.0, f64::max);
        // A failed search leaves the targets to start from their own speeds.
        let Ok(found) = critical_speeds_in_window(
            &system,
            t.load_nm,
            0.7 * lo,
            1.3 * hi,
            std::slice::from_ref(o),
            &CriticalOptions::default(),
        ) else {
            continue;
        };
        let mut cands = Vec::new();
        for &i in &group {
            let sel = &problem.targets[i].selector;
            for (ci, c) in found.iter().enumerate() {
                let kind_ok = sel
                    .kind
                    .as_deref()
                    .and_then(|k| parse_kind(k).ok())
                    .is_none_or(|k| k == c.kind);
                let whirl_ok = sel
                    .whirl
                    .as_deref()
                    .and_then(|w| parse_whirl(w).ok())
                    .is_none_or(|w| w == c.whirl);
                if kind_ok && whirl_ok {
                    let goal = speed_of(i);
                    cands.push((((c.speed_rpm - goal) / goal).abs(), i, ci));
                }
            }
        }
        cands.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut taken_target = vec![false; problem.targets.len()];
        let mut taken_critical = vec![false; found.len()];
        for (_, i, ci) in cands {
            if !taken_target[i] && !taken_critical[ci] {
                taken_target[i] = true;
                taken_critical[ci] = true;
                out[i] = Some((Some(found[ci].shape.clone()), found[ci].speed_rpm));
            }
        }
    }
    Ok(out)
}

/// The weighted relative residuals of `paired` (by target, in
/// [`residual_labels`] order) and their Jacobian in u.
fn residuals_and_jacobian(
    problem: &Problem,
    values: &[f64],
    paired: &[Paired],
) -> (Vec<f64>, DMatrix<f64>) {
    let np = values.len();
    let mut residuals = Vec::new();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    // d/du = p d/dp for a log-scaled parameter.
    let scale: Vec<f64> = (0..np)
        .map(|k| {
            if problem.log_scaled(k) {
                values[k]
            } else {
                1.0
            }
        })
        .collect();
    for (t, p) in problem.targets.iter().zip(paired) {
        let goal = match &t.quantity {
            Quantity::Mode { frequency_hz, .. } => *frequency_hz,
            Quantity::Critical { speed_rpm, .. } => *speed_rpm,
            Quantity::Clear { from_hz, to_hz, .. } => {
                // Inside the band (strictly) it is pulled to the nearer edge; an empty
                // slot has no mode (NaN) and contributes nothing.
                if p.value > *from_hz && p.value < *to_hz {
                    let edge = Quantity::clear_edge(*from_hz, *to_hz, p.value);
                    residuals.push(t.weight * (p.value - edge) / edge);
                    rows.push(
                        (0..np)
                            .map(|k| t.weight * p.d_value[k] * scale[k] / edge)
                            .collect(),
                    );
                } else {
                    residuals.push(0.0);
                    rows.push(vec![0.0; np]);
                }
                continue;
            }
        };
        residuals.push(t.weight * (p.value - goal) / goal.abs());
        rows.push(
            (0..np)
                .map(|k| t.weight * p.d_value[k] * scale[k] / goal.abs())
                .collect(),
        );
        if let Quantity::Mode {
            damping_ratio: Some(z),
            ..
        } = &t.quantity
        {
            let w = t.weight * t.damping_weight / z.max(0.01);
            residuals.push(w * (p.damping_ratio - z));
            rows.push((0..np).map(|k| w * p.d_damping[k] * scale[k]).collect());
        }
    }
    let jacobian = DMatrix::from_fn(rows.len(), np, |i, j| rows[i][j]);
    (residuals, jacobian)
}

/// Newton on g(N) = f_d(N) − oN/60 from `start.1`, the mode picked by MAC with
/// `start.0` (or nearest damped frequency to the order line at the first call).
fn critical(
    problem: &Problem,
    values: &[f64],
    model: &Model,
    t: &Target,
    per_rev: f64,
    start: (Option<Vec<Complex64>>, f64),
) -> Result<Paired, CalibrateError> {
    let np = values.len();
    let (mut shape, mut n_rpm) = start;
    let line = |n: f64| per_rev * n / 60.0;
    let fail = |reason: String| CalibrateError::Target {
        target: t.name.clone(),
        reason,
    };
    for _ in 0..30 {
        let system = System::new(model).map_err(|e| CalibrateError::Model {
            values: format!("{values:?}"),
            message: e.to_string(),
        })?;
        let solved = solve_at(
            system,
            n_rpm,
            t.load_nm,
            1.5 * line(n_rpm),
            problem.options.solver_dense,
        )?;
        let osc: Vec<Mode> = solved
            .modes
            .iter()
            .filter(|m| !m.overdamped && !m.rigid_body)
            .cloned()
            .collect();
        let pick = pair_modes(
            &[t],
            &[line(n_rpm)],
            std::slice::from_ref(&shape),
            &osc,
            problem.options.pairing,
            &|m| m.damped_frequency_hz,
        );
        // With MAC pairing the first call has no shape: nearest damped frequency.
        let (mi, mac_v) = pick[0].ok_or_else(|| {
            fail(format!(
                "no oscillating mode near the order line at {n_rpm:.1} rpm"
            ))
        })?;
        let m = &osc[mi];
        let mats = mats_of(&solved.system.matrices(&solved.op));
        let dn = speed_derivative(&solved.system, &solved.op)?;
        let dl_dn = eigen_derivatives(&mats, m.eigenvalue, &m.shape, std::slice::from_ref(&dn))
            .ok_or_else(|| fail("eigenvalue sensitivity undefined".into()))?[0];
        let dg_dn = damped_derivative(m.eigenvalue, dl_dn) - per_rev / 60.0;
        let g = m.damped_frequency_hz - line(n_rpm);
        let step = -g / dg_dn;
        if !step.is_finite() {
            return Err(fail("the mode runs parallel to the order line".into()));
        }
        shape = Some(m.shape.clone());
        if step.abs() < 1e-6 * n_rpm.abs().max(1.0) {
            let derivs = matrix_derivatives(problem, values, n_rpm, t.load_nm)?;
            let dl = eigen_derivatives(&mats, m.eigenvalue, &m.shape, &derivs)
                .ok_or_else(|| fail("eigenvalue sensitivity undefined".into()))?;
            return Ok(Paired {
                mode_index: Some(m.index),
                value: n_rpm,
                damping_ratio: m.damping_ratio,
                kind: m.kind,
                whirl: m.whirl,
                overdamped: false,
                mac: mac_v,
                shape: m.shape.clone(),
                d_value: dl
                    .iter()
                    .map(|d| -damped_derivative(m.eigenvalue, *d) / dg_dn)
                    .collect(),
                d_damping: vec![0.0; np],
            });
        }
        // Keep the Newton step within ±10 % of the speed (the window of one mode).
        n_rpm += step.clamp(-0.1 * n_rpm.abs(), 0.1 * n_rpm.abs());
    }
    Err(fail(
        "critical speed did not converge in 30 Newton steps".into(),
    ))
}

// ---------------------------------------------------------------------------
// The fit
// ---------------------------------------------------------------------------

/// A parameter at the solution.
#[derive(Debug, Clone, Serialize)]
pub struct FittedParameter {
    pub path: String,
    pub also: Vec<String>,
    pub initial: f64,
    pub value: f64,
    pub lower: f64,
    pub upper: f64,
    pub at_bound: bool,
    /// One-σ relative uncertainty from the residual scatter (NaN when unidentifiable).
    pub relative_std: f64,
    pub identifiable: bool,
    /// Why not, when it is not.
    pub note: Option<String>,
}

/// One row of the residual table.
#[derive(Debug, Clone, Serialize)]
pub struct ResidualRow {
    pub target: String,
    pub quantity: String,
    pub target_value: f64,
    pub model_value: f64,
    pub error_percent: f64,
    pub mode_index: Option<usize>,
    pub kind: ModeKind,
    pub whirl: Whirl,
    pub mac: f64,
}

/// The result of a calibration.
#[derive(Debug, Clone, Serialize)]
pub struct Fit {
    pub parameters: Vec<FittedParameter>,
    pub residuals: Vec<ResidualRow>,
    pub initial_cost: f64,
    pub cost: f64,
    pub iterations: usize,
    pub converged: bool,
    /// d(model value)/d ln p relative to the target value: %-change of each target
    /// per %-change of each parameter, rows = residuals, columns = parameters.
    pub sensitivity: Vec<Vec<f64>>,
    pub correlation: Vec<Vec<f64>>,
    pub singular_values: Vec<f64>,
    /// Every start of a multi-start fit (one entry for a single start), and which won.
    pub starts: Vec<StartOutcome>,
    pub best_start: usize,
}

/// How one start of the fit ended.
#[derive(Debug, Clone, Serialize)]
pub struct StartOutcome {
    pub initial: Vec<f64>,
    /// Cost at the start (`None` when the start's model failed).
    pub initial_cost: Option<f64>,
    /// Final cost; `None` when the start failed (its model invalid, no mode paired).
    pub cost: Option<f64>,
    pub iterations: usize,
    pub converged: bool,
    pub error: Option<String>,
}

fn cost(r: &[f64]) -> f64 {
    0.5 * r.iter().map(|v| v * v).sum::<f64>()
}

fn to_u(problem: &Problem, p: &[f64]) -> Vec<f64> {
    p.iter()
        .enumerate()
        .map(|(k, &v)| if problem.log_scaled(k) { v.ln() } else { v })
        .collect()
}

fn from_u(problem: &Problem, u: &[f64]) -> Vec<f64> {
    u.iter()
        .enumerate()
        .map(|(k, &v)| {
            let p = &problem.parameters[k];
            let x = if problem.log_scaled(k) { v.exp() } else { v };
            x.clamp(p.lower, p.upper)
        })
        .collect()
}

/// The parameters' lower and upper bounds in u.
fn bounds_u(problem: &Problem) -> (Vec<f64>, Vec<f64>) {
    let (lo, hi): (Vec<f64>, Vec<f64>) = problem
        .parameters
        .iter()
        .map(|p| (p.lower, p.upper))
        .unzip();
    (to_u(problem, &lo), to_u(problem, &hi))
}

fn memory(e: &Evaluation) -> Vec<Option<(Vec<Complex64>, f64)>> {
    e.paired
        .iter()
        .map(|p| Some((p.shape.clone(), p.value)))
        .collect()
}

/// The start vectors of a fit: the file's values, then `starts − 1` Latin-hypercube
/// samples of the bounds in u (ln p for log-scaled parameters), seeded.
pub fn start_vectors(problem: &Problem) -> Vec<Vec<f64>> {
    let n = problem.options.starts.max(1);
    let np = problem.parameters.len();
    let mut out = vec![problem.initial()];
    if n == 1 {
        return out;
    }
    // SplitMix64: a fixed, portable sequence for a given seed.
    let mut state = problem.options.seed;
    let mut next = move || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    let unit = |x: u64| (x >> 11) as f64 / (1u64 << 53) as f64;
    let samples = n - 1;
    // One stratum per sample and parameter, strata shuffled per parameter.
    let mut strata: Vec<Vec<usize>> = Vec::with_capacity(np);
    for _ in 0..np {
        let mut perm: Vec<usize> = (0..samples).collect();
        for i in (1..samples).rev() {
            let j = (next() % (i as u64 + 1)) as usize;
            perm.swap(i, j);
        }
        strata.push(perm);
    }
    let (lo, hi) = bounds_u(problem);
    let samples_u: Vec<Vec<f64>> = (0..samples)
        .map(|s| {
            strata
                .iter()
                .enumerate()
                .map(|(k, perm)| {
                    let t = (perm[s] as f64 + unit(next())) / samples as f64;
                    lo[k] + t * (hi[k] - lo[k])
                })
                .collect()
        })
        .collect();
    out.extend(samples_u.iter().map(|u| from_u(problem, u)));
    out
}

/// Fits the parameters (bounded Levenberg–Marquardt, see the module docs), from
/// every start of [`start_vectors`] (in parallel); the lowest final cost wins.
pub fn fit(problem: &Problem) -> Result<Fit, CalibrateError> {
    fit_with_progress(problem, &|| {})
}

/// [`fit`], calling `start_done` once as each start's fit ends (from the worker
/// threads, in no particular order), for a progress display.
pub fn fit_with_progress(
    problem: &Problem,
    start_done: &(dyn Fn() + Sync),
) -> Result<Fit, CalibrateError> {
    use rayon::prelude::*;
    let starts = start_vectors(problem);
    let runs: Vec<(Vec<f64>, Result<Fit, CalibrateError>)> = starts
        .into_par_iter()
        .map(|s| {
            let r = fit_from(problem, &s);
            start_done();
            (s, r)
        })
        .collect();
    let outcomes: Vec<StartOutcome> = runs
        .iter()
        .map(|(s, r)| match r {
            Ok(f) => StartOutcome {
                initial: s.clone(),
                initial_cost: Some(f.initial_cost),
                cost: Some(f.cost),
                iterations: f.iterations,
                converged: f.converged,
                error: None,
            },
            Err(e) => StartOutcome {
                initial: s.clone(),
                initial_cost: None,
                cost: None,
                iterations: 0,
                converged: false,
                error: Some(e.to_string()),
            },
        })
        .collect();
    let best = runs
        .iter()
        .enumerate()
        .filter_map(|(i, (_, r))| r.as_ref().ok().map(|f| (i, f.cost)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i);
    let mut runs = runs;
    let Some(best) = best else {
        // Every start failed: the file's start's error says why.
        return match runs.into_iter().next() {
            Some((_, first)) => first,
            None => Err(CalibrateError::Input {
                what: "starts".into(),
                reason: "no start to fit from".into(),
            }),
        };
    };
    // `best` indexes a fitted start, so this is its fit.
    let (_, best_run) = runs.swap_remove(best);
    let mut fit = best_run?;
    // "From" is the cost at the file's values, whichever start won.
    if let Some(c) = outcomes[0].initial_cost {
        fit.initial_cost = c;
    }
    fit.starts = outcomes;
    fit.best_start = best;
    Ok(fit)
}

/// One bounded Levenberg–Marquardt run from `start`.
fn fit_from(problem: &Problem, start: &[f64]) -> Result<Fit, CalibrateError> {
    let opts = &problem.options;
    let np = problem.parameters.len();
    let mut values = start.to_vec();
    let mut best = evaluate(problem, &values, &[])?;
    let initial_cost = cost(&best.residuals);
    let mut mu = 1e-3;
    let mut iterations = 0;
    let mut converged = false;
    let (lo_u, hi_u) = bounds_u(problem);
    while iterations < opts.max_iterations {
        iterations += 1;
        let j = &best.jacobian;
        let r = DVector::from_column_slice(&best.residuals);
        let jtj = j.transpose() * j;
        let g = j.transpose() * &r;
        let u = to_u(problem, &values);
        let mut accepted = false;
        for _ in 0..12 {
            let mut a = jtj.clone();
            for k in 0..np {
                a[(k, k)] += mu * jtj[(k, k)].max(1e-12);
            }
            let Some(delta) = a.clone().cholesky().map(|c| c.solve(&(-&g))) else {
                mu *= 10.0;
                continue;
            };
            let trial_u: Vec<f64> = (0..np)
                .map(|k| (u[k] + delta[k]).clamp(lo_u[k], hi_u[k]))
                .collect();
            let moved = (0..np)
                .map(|k| (trial_u[k] - u[k]).abs())
                .fold(0.0, f64::max);
            if moved < opts.step_tolerance {
                converged = true;
                break;
            }
            // A parameter that did not move keeps its value exactly (no exp∘ln round-off).
            let trial_p: Vec<f64> = from_u(problem, &trial_u)
                .into_iter()
                .enumerate()
                .map(|(k, v)| if trial_u[k] == u[k] { values[k] } else { v })
                .collect();
            let trial = match evaluate(problem, &trial_p, &memory(&best)) {
                Ok(e) => e,
                // A trial model outside validation or without a matching mode: shorter step.
                Err(_) => {
                    mu *= 10.0;
                    continue;
                }
            };
            let (c0, c1) = (cost(&best.residuals), cost(&trial.residuals));
            if c1 < c0 {
                if (c0 - c1) <= opts.cost_tolerance * c0.max(1e-300) {
                    converged = true;
                }
                values = trial_p;
                best = trial;
                mu = (mu / 3.0).max(1e-9);
                accepted = true;
                break;
            }
            mu *= 4.0;
        }
        if converged || !accepted {
            converged = converged || cost(&best.residuals) < 1e-20;
            if !accepted && !converged {
                // No damped step decreased the cost. That is a (local) minimum only where
                // the gradient, projected on the bounds, vanishes; otherwise the fit
                // stalled (a pairing that changes between trials, failing trial models)
                // and must not be reported as converged.
                converged = projected_gradient_vanishes(&g, &best.jacobian, &r, &u, &lo_u, &hi_u);
            }
            break;
        }
        if cost(&best.residuals) < 1e-24 {
            converged = true;
            break;
        }
    }
    Ok(report(problem, &best, initial_cost, iterations, converged))
}

/// First-order optimality of the bounded least-squares problem: ‖P(Jᵀr)‖ ≤ 1e-6·‖J‖·‖r‖,
/// where P drops the components whose descent direction leaves the bounds.
fn projected_gradient_vanishes(
    g: &DVector<f64>,
    j: &DMatrix<f64>,
    r: &DVector<f64>,
    u: &[f64],
    lo_u: &[f64],
    hi_u: &[f64],
) -> bool {
    let projected: f64 = (0..g.len())
        .map(|k| {
            let pushes_out = (u[k] <= lo_u[k] && g[k] > 0.0) || (u[k] >= hi_u[k] && g[k] < 0.0);
            if pushes_out {
                0.0
            } else {
                g[k] * g[k]
            }
        })
        .sum::<f64>()
        .sqrt();
    projected <= 1e-6 * j.norm() * r.norm()
}

fn report(
    problem: &Problem,
    e: &Evaluation,
    initial_cost: f64,
    iterations: usize,
    converged: bool,
) -> Fit {
    let labels = residual_labels(&problem.targets);
    let np = problem.parameters.len();
    let m = e.residuals.len();
    let (notes, sv) = identifiability_notes(&e.jacobian, np, m);
    let identifiable: Vec<bool> = notes.iter().map(Option::is_none).collect();
    let (correlation, std) = correlation_and_std(&e.jacobian, &e.residuals, &identifiable);
    let parameters = fitted_parameters(problem, e, &std, &identifiable, &notes);
    let (residuals, sensitivity) = residual_rows(problem, e);
    // One label per residual; the table leaves out a clear band's empty slots, so it
    // has a sensitivity row per table row, not per residual.
    debug_assert_eq!(labels.len(), e.residuals.len());
    debug_assert_eq!(residuals.len(), sensitivity.len());
    Fit {
        parameters,
        residuals,
        initial_cost,
        cost: cost(&e.residuals),
        iterations,
        converged,
        sensitivity,
        correlation,
        singular_values: sv,
        starts: Vec::new(),
        best_start: 0,
    }
}

/// Per parameter, why it is not identifiable from Jacobian `j` (`m` residuals by
/// `np` parameters; None: it is), and the singular values of the column-scaled `j`.
fn identifiability_notes(j: &DMatrix<f64>, np: usize, m: usize) -> (Vec<Option<String>>, Vec<f64>) {
    let col_norm: Vec<f64> = (0..np).map(|k| j.column(k).norm()).collect();
    let max_norm = col_norm.iter().cloned().fold(0.0, f64::max);
    // Column-scaled SVD: identifiability independent of the parameters' units.
    let scaled = DMatrix::from_fn(m, np, |i, k| {
        if col_norm[k] > 0.0 {
            j[(i, k)] / col_norm[k]
        } else {
            0.0
        }
    });
    let svd = scaled.clone().svd(false, true);
    let sv: Vec<f64> = svd.singular_values.iter().copied().collect();
    let smax = sv.iter().cloned().fold(0.0, f64::max);
    let mut notes: Vec<Option<String>> = vec![None; np];
    for k in 0..np {
        if max_norm == 0.0 || col_norm[k] < 1e-6 * max_norm {
            notes[k] = Some("the targets do not depend on it (sensitivity ≈ 0)".into());
        }
    }
    if let Some(vt) = &svd.v_t {
        for (s, &sigma) in sv.iter().enumerate() {
            if sigma < 1e-6 * smax || (m < np && s >= m) {
                for k in 0..np {
                    if notes[k].is_none() && vt[(s, k)].abs() >= 0.1 {
                        notes[k] = Some(format!(
                            "on a direction the targets cannot see (singular value {:.1e} of {:.1e}); correlated with the others in it",
                            sigma, smax
                        ));
                    }
                }
            }
        }
    }
    if m < np {
        for note in notes.iter_mut().filter(|n| n.is_none()) {
            *note = Some(format!("more parameters ({np}) than residuals ({m})"));
        }
    }
    (notes, sv)
}

/// Correlations and standard deviations (in u) of the `identifiable` parameters from
/// the covariance s² (JᵀJ)⁻¹, s² the residual variance; NaN for the others (a
/// parameter's correlation with itself is 1).
fn correlation_and_std(
    j: &DMatrix<f64>,
    residuals: &[f64],
    identifiable: &[bool],
) -> (Vec<Vec<f64>>, Vec<f64>) {
    let (m, np) = (residuals.len(), identifiable.len());
    let idx: Vec<usize> = (0..np).filter(|&k| identifiable[k]).collect();
    let mut correlation = vec![vec![f64::NAN; np]; np];
    let mut std = vec![f64::NAN; np];
    if !idx.is_empty() {
        let ji = DMatrix::from_fn(m, idx.len(), |i, a| j[(i, idx[a])]);
        let dof = (m as f64 - idx.len() as f64).max(1.0);
        let s2 = (2.0 * cost(residuals) / dof).max(1e-30);
        if let Some(inv) = (ji.transpose() * &ji).try_inverse() {
            for (a, &ka) in idx.iter().enumerate() {
                std[ka] = (s2 * inv[(a, a)]).sqrt();
                for (b, &kb) in idx.iter().enumerate() {
                    correlation[ka][kb] = inv[(a, b)] / (inv[(a, a)] * inv[(b, b)]).sqrt();
                }
            }
        }
    }
    for (k, row) in correlation.iter_mut().enumerate() {
        row[k] = 1.0;
    }
    (correlation, std)
}

/// Each parameter's fitted value with its bounds, spread and identifiability.
fn fitted_parameters(
    problem: &Problem,
    e: &Evaluation,
    std: &[f64],
    identifiable: &[bool],
    notes: &[Option<String>],
) -> Vec<FittedParameter> {
    let initial = problem.initial();
    problem
        .parameters
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let v = e.values[k];
            let span = p.upper - p.lower;
            FittedParameter {
                path: p.path.clone(),
                also: p.also.clone(),
                initial: initial[k],
                value: v,
                lower: p.lower,
                upper: p.upper,
                at_bound: (v - p.lower).abs() <= 1e-9 * span || (p.upper - v).abs() <= 1e-9 * span,
                // σ of ln p is already relative.
                relative_std: if problem.log_scaled(k) {
                    std[k]
                } else {
                    std[k] / v.abs().max(1e-300)
                },
                identifiable: identifiable[k],
                note: notes[k].clone(),
            }
        })
        .collect()
}

/// Target against model per residual, and each residual's unweighted sensitivity to
/// the parameters (a damping ratio's relative to the target ratio).
fn residual_rows(problem: &Problem, e: &Evaluation) -> (Vec<ResidualRow>, Vec<Vec<f64>>) {
    let np = problem.parameters.len();
    let j = &e.jacobian;
    let mut residuals = Vec::new();
    let mut row = 0;
    let mut sensitivity = Vec::new();
    for (t, p) in problem.targets.iter().zip(&e.paired) {
        if let Quantity::Clear {
            from_hz,
            to_hz,
            slot,
        } = &t.quantity
        {
            // A row per mode inside the band; a band left clear shows once, empty.
            if p.mode_index.is_some() || *slot == 0 {
                let edge = if p.mode_index.is_some() {
                    Quantity::clear_edge(*from_hz, *to_hz, p.value)
                } else {
                    *to_hz
                };
                residuals.push(ResidualRow {
                    target: t.name.clone(),
                    quantity: format!("clear {from_hz}–{to_hz} Hz"),
                    target_value: edge,
                    model_value: p.value,
                    error_percent: if p.mode_index.is_some() {
                        100.0 * (p.value - edge) / edge
                    } else {
                        0.0
                    },
                    mode_index: p.mode_index,
                    kind: p.kind,
                    whirl: p.whirl,
                    mac: p.mac,
                });
                let w = t.weight.max(1e-300);
                sensitivity.push((0..np).map(|k| j[(row, k)] / w).collect());
            }
            row += 1;
            continue;
        }
        let (goal, what) = match &t.quantity {
            Quantity::Mode { frequency_hz, .. } => (*frequency_hz, "frequency_hz"),
            Quantity::Critical { speed_rpm, .. } => (*speed_rpm, "critical_speed_rpm"),
            Quantity::Clear { .. } => unreachable!("handled above"),
        };
        let mut push = |q: &str, target_value: f64, model_value: f64| {
            residuals.push(ResidualRow {
                target: t.name.clone(),
                quantity: q.to_string(),
                target_value,
                model_value,
                error_percent: 100.0 * (model_value - target_value)
                    / target_value.abs().max(1e-300),
                mode_index: p.mode_index,
                kind: p.kind,
                whirl: p.whirl,
                mac: p.mac,
            });
        };
        push(what, goal, p.value);
        let w = t.weight.max(1e-300);
        sensitivity.push((0..np).map(|k| j[(row, k)] / w).collect());
        row += 1;
        if let Quantity::Mode {
            damping_ratio: Some(z),
            ..
        } = &t.quantity
        {
            push("damping_ratio", *z, p.damping_ratio);
            let w = (t.weight * t.damping_weight / z.max(0.01)).max(1e-300);
            sensitivity.push((0..np).map(|k| j[(row, k)] / w / z.max(1e-300)).collect());
            row += 1;
        }
    }
    (residuals, sensitivity)
}

// ---------------------------------------------------------------------------
// The updated machine file
// ---------------------------------------------------------------------------

fn scalar(v: &Value) -> String {
    match v {
        Value::String(s) if plain(s) => s.clone(),
        Value::String(s) => double_quoted(s),
        Value::Map(m) if m.is_empty() => "{}".into(),
        Value::Seq(s) if s.is_empty() => "[]".into(),
        other => other.scalar_text().unwrap_or_default(),
    }
}

/// `s` as a YAML double-quoted scalar: `"` and `\` escaped, control characters as
/// `\uXXXX` (YAML's double-quoted style accepts JSON's escapes).
fn double_quoted(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            c if c.is_control() => out.push_str(&format!("\\u{:04X}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// A string YAML reads back as the same string without quotes.
fn plain(s: &str) -> bool {
    let mut chars = s.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic())
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == ' ')
        && !s.ends_with(' ')
        && !matches!(
            s.to_ascii_lowercase().as_str(),
            "true" | "false" | "null" | "yes" | "no" | "on" | "off" | "y" | "n" | "nan" | "inf"
        )
}

fn is_leaf(v: &Value) -> bool {
    match v {
        Value::Map(m) => m.is_empty(),
        Value::Seq(s) => s.is_empty(),
        _ => true,
    }
}

fn emit(v: &Value, path: &str, indent: usize, marks: &[(String, String)], out: &mut String) {
    let pad = " ".repeat(indent);
    let mark = |p: &str| {
        marks
            .iter()
            .find(|(mp, _)| mp == p)
            .map(|(_, c)| format!("  # {c}"))
            .unwrap_or_default()
    };
    match v {
        Value::Map(m) => {
            for (k, val) in m {
                let key = scalar(k);
                let name = k.as_str().map_or_else(|| key.clone(), str::to_string);
                let sub = if path.is_empty() {
                    name
                } else {
                    format!("{path}.{name}")
                };
                if is_leaf(val) {
                    out.push_str(&format!("{pad}{key}: {}{}\n", scalar(val), mark(&sub)));
                } else {
                    out.push_str(&format!("{pad}{key}:\n"));
                    emit(val, &sub, indent + 2, marks, out);
                }
            }
        }
        Value::Seq(s) => {
            for (i, val) in s.iter().enumerate() {
                let sub = format!("{path}[{i}]");
                if is_leaf(val) {
                    out.push_str(&format!("{pad}- {}{}\n", scalar(val), mark(&sub)));
                } else {
                    let mut inner = String::new();
                    emit(val, &sub, indent + 2, marks, &mut inner);
                    // First line of the block goes after the dash.
                    let trimmed = inner.trim_start_matches(' ');
                    out.push_str(&format!("{pad}- {trimmed}"));
                }
            }
        }
        other => out.push_str(&format!("{pad}{}{}\n", scalar(other), mark(path))),
    }
}

/// The machine file with the fitted values written in, each marked by a comment
/// giving the value it replaced, its bounds and its identifiability; `header` lines
/// are written first as comments.
pub fn updated_machine_file(
    problem: &Problem,
    fit: &Fit,
    header: &[String],
) -> Result<String, CalibrateError> {
    let values: Vec<f64> = fit.parameters.iter().map(|p| p.value).collect();
    let tree = problem.tree_at(&values)?;
    let mut marks = Vec::new();
    for p in &fit.parameters {
        let was = get_value(&problem.base, &p.path).unwrap_or(f64::NAN);
        let note = format!(
            "calibrated (was {was}, bounds [{}, {}]{}{})",
            p.lower,
            p.upper,
            if p.at_bound { ", AT BOUND" } else { "" },
            if p.identifiable {
                ""
            } else {
                ", UNIDENTIFIABLE"
            }
        );
        for path in std::iter::once(&p.path).chain(&p.also) {
            marks.push((path.clone(), note.clone()));
        }
    }
    let mut out = String::new();
    for h in header {
        out.push_str(&format!("# {h}\n"));
    }
    emit(&tree, "", 0, &marks, &mut out);
    // The written file must load as the model that was fitted.
    Model::from_yaml_str(&out, &problem.file).map_err(|e| CalibrateError::Model {
        values: format!("{values:?}"),
        message: format!("the updated file does not load: {e}"),
    })?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn double_quoted_strings_read_back_unchanged() {
        for s in [
            "plain",
            "a: b",
            "quote \" and \\ back",
            "tab\tnew\nline",
            "bell\u{7}",
            "# not a comment",
            "",
        ] {
            let back: String = yaml::from_str(&double_quoted(s)).unwrap();
            assert_eq!(back, s);
        }
    }

    #[test]
    fn a_clear_band_pulls_to_the_nearer_edge_in_ratio() {
        // [1, 615] Hz: 282 Hz is nearer 615 in ratio (2.2×) than 1 Hz (282×).
        assert_eq!(Quantity::clear_edge(1.0, 615.0, 282.0), 615.0);
        assert_eq!(Quantity::clear_edge(500.0, 1000.0, 600.0), 500.0);
        assert_eq!(Quantity::clear_edge(500.0, 1000.0, 800.0), 1000.0);
        assert_eq!(Quantity::clear_edge(0.0, 615.0, 1.0), 615.0);
    }

    #[test]
    fn paths_parse_and_reject_bad_syntax() {
        assert_eq!(
            parse_path("shafts[1].elements[2].outer_diameter_mm").unwrap(),
            vec![
                Segment::Key("shafts".into()),
                Segment::Index(1),
                Segment::Key("elements".into()),
                Segment::Index(2),
                Segment::Key("outer_diameter_mm".into()),
            ]
        );
        assert!(parse_path("shafts[x].a").is_err());
        assert!(parse_path("shafts[1.a").is_err());
        assert!(parse_path("[0]").is_err());
    }

    #[test]
    fn get_and_set_walk_the_tree_and_name_what_is_missing() {
        let mut v: Value = yaml::from_str("a:\n  - { k: 2.0, s: text }\n  - { k: 3 }\n").unwrap();
        assert_eq!(get_value(&v, "a[1].k").unwrap(), 3.0);
        set_value(&mut v, "a[0].k", 5.5).unwrap();
        assert_eq!(get_value(&v, "a[0].k").unwrap(), 5.5);
        let e = get_value(&v, "a[0].q").unwrap_err().to_string();
        assert!(e.contains("no key \"q\"") && e.contains("keys k, s"), "{e}");
        let e = get_value(&v, "a[7].k").unwrap_err().to_string();
        assert!(e.contains("index 7 out of range"), "{e}");
        let e = get_value(&v, "a[0].s").unwrap_err().to_string();
        assert!(e.contains("not a number"), "{e}");
    }

    #[test]
    fn eigenvalue_derivative_of_a_single_dof_oscillator_is_analytic() {
        // m λ² + c λ + k = 0: dλ/dk = −1/(2mλ + c).
        let (m, c, k) = (2.0, 0.4, 800.0);
        let a = Mats {
            m: DMatrix::from_element(1, 1, m),
            d: DMatrix::from_element(1, 1, c),
            k: DMatrix::from_element(1, 1, k),
        };
        let disc = Complex64::new(c * c - 4.0 * m * k, 0.0).sqrt();
        let lambda = (-c + disc) / (2.0 * m);
        let dk = Mats {
            m: DMatrix::zeros(1, 1),
            d: DMatrix::zeros(1, 1),
            k: DMatrix::from_element(1, 1, 1.0),
        };
        let got = eigen_derivatives(&a, lambda, &[Complex64::new(1.0, 0.0)], &[dk]).unwrap()[0];
        let want = -1.0 / (2.0 * m * lambda + c);
        assert!((got - want).norm() < 1e-9 * want.norm(), "{got} vs {want}");
    }
}

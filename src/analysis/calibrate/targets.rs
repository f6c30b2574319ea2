//! The calibration problem as given: parameters, targets (typed quantities and
//! mode selectors), fit options, and reading them from a targets YAML, a CSV or
//! `--param PATH=LO..HI`.
//!
//! Bounds: a targets YAML is read within the YAML budget of [`crate::yaml`]; a CSV
//! line by line, its targets in proportion to its lines. Nothing is sized by a
//! number in the file (a mode index selects, it allocates nothing).

use super::*;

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

/// Which modes a target may be paired with, as the targets file writes it (names
/// checked by [`ModeSelector::from_file`]).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SelectorFile {
    #[serde(default)]
    pub(super) kind: Option<String>,
    #[serde(default)]
    pub(super) whirl: Option<String>,
    #[serde(default)]
    pub(super) overdamped: Option<bool>,
    #[serde(default)]
    pub(super) index: Option<usize>,
}

/// Which modes a target may be paired with.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ModeSelector {
    pub kind: Option<ModeKind>,
    pub whirl: Option<Whirl>,
    /// `true`: only real (overdamped) roots; `false`: only oscillating modes.
    pub overdamped: Option<bool>,
    /// The mode's position in the session's list (sorted by |λ|), if fixed.
    pub index: Option<usize>,
}

impl ModeSelector {
    /// The typed selector of a file's names; an unknown kind or whirl says which
    /// names are known.
    pub(super) fn from_file(f: &SelectorFile) -> Result<Self, String> {
        Ok(ModeSelector {
            kind: f.kind.as_deref().map(parse_kind).transpose()?,
            whirl: f.whirl.as_deref().map(parse_whirl).transpose()?,
            overdamped: f.overdamped,
            index: f.index,
        })
    }

    /// Whether mode `m` may be paired with a target of this selector (never a
    /// rigid-body mode).
    pub fn accepts(&self, m: &Mode) -> bool {
        if m.rigid_body {
            return false;
        }
        if let Some(i) = self.index {
            return m.index == i;
        }
        self.overdamped.is_none_or(|o| m.overdamped == o)
            && self.kind.is_none_or(|k| m.kind == k)
            && self.whirl.is_none_or(|w| m.whirl == w)
    }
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
    pub(super) fn clear_edge(from_hz: f64, to_hz: f64, f: f64) -> f64 {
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
pub(super) struct TargetFile {
    pub(super) name: Option<String>,
    pub(super) frequency_hz: Option<f64>,
    pub(super) damping_ratio: Option<f64>,
    /// Critical speed on this excitation order (e.g. "mesh A 1x").
    pub(super) critical_order: Option<String>,
    /// Critical speed, rpm (or give `frequency_hz`: speed = 60 f / order).
    pub(super) critical_speed_rpm: Option<f64>,
    /// A band [from, to] Hz that must hold no mode of the selector.
    pub(super) clear_band_hz: Option<[f64; 2]>,
    /// How many modes inside the band the fit acts on at once (default 8).
    pub(super) slots: Option<usize>,
    #[serde(default, flatten)]
    pub(super) selector: SelectorFile,
    pub(super) speed_rpm: Option<f64>,
    pub(super) load_nm: Option<f64>,
    pub(super) weight: Option<f64>,
    pub(super) damping_weight: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct OperatingDefaults {
    pub(super) speed_rpm: f64,
    #[serde(default)]
    pub(super) load_nm: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CalibrationFile {
    pub(super) operating: Option<OperatingDefaults>,
    #[serde(default)]
    pub(super) parameters: Vec<Parameter>,
    pub(super) targets: Vec<TargetFile>,
    #[serde(default)]
    pub(super) options: Option<FitOptions>,
}

/// Everything a targets file gives.
#[derive(Debug, Clone)]
pub struct Calibration {
    pub parameters: Vec<Parameter>,
    pub targets: Vec<Target>,
    pub options: FitOptions,
}

pub(super) fn finite_positive(what: &str, v: f64) -> Result<f64, CalibrateError> {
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
pub(super) fn target_of(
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
    let selector = ModeSelector::from_file(&t.selector).map_err(|r| input(&what, r))?;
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
                selector,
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
        selector,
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
            selector: SelectorFile::default(),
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

pub(super) fn check_parameters(params: &[Parameter]) -> Result<(), CalibrateError> {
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

pub(super) fn parse_kind(s: &str) -> Result<ModeKind, String> {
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

pub(super) fn parse_whirl(s: &str) -> Result<Whirl, String> {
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

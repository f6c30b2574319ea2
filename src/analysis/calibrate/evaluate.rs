//! One parameter vector evaluated: the trial model, its modes at each target's
//! operating point, the pairing of targets with modes (MAC or frequency, clear
//! bands, critical speeds), eigenvalue sensitivities (S1–S3) and the residuals with
//! their Jacobian.

use super::*;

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

    pub(super) fn log_scaled(&self, k: usize) -> bool {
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

pub(super) fn dense_of(m: &faer::Mat<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

pub(super) struct Mats {
    pub(super) m: DMatrix<f64>,
    pub(super) d: DMatrix<f64>,
    pub(super) k: DMatrix<f64>,
}

pub(super) fn mats_of(m: &Matrices) -> Mats {
    Mats {
        m: dense_of(&m.mass),
        d: dense_of(&m.damping),
        k: dense_of(&m.stiffness),
    }
}

/// P(λ) = λ²M + λD + K as a complex matrix.
pub(super) fn pencil(a: &Mats, lambda: Complex64) -> DMatrix<Complex64> {
    let n = a.m.nrows();
    DMatrix::from_fn(n, n, |i, j| {
        lambda * lambda * a.m[(i, j)] + lambda * a.d[(i, j)] + a.k[(i, j)]
    })
}

/// Left eigenvector ψ (ψᴴP(λ) = 0) by two steps of inverse iteration on P(λ)ᴴ,
/// shifted off λ by 1e-10|λ| so the factorisation exists.
pub(super) fn left_vector(a: &Mats, lambda: Complex64) -> Option<DVector<Complex64>> {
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
pub(super) fn eigen_derivatives(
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

pub(super) fn freq_derivative(lambda: Complex64, dl: Complex64) -> f64 {
    let r = lambda.norm();
    (lambda.conj() * dl).re / (2.0 * std::f64::consts::PI * r)
}

pub(super) fn zeta_derivative(lambda: Complex64, dl: Complex64) -> f64 {
    let r = lambda.norm();
    -dl.re / r + lambda.re * (lambda.conj() * dl).re / (r * r * r)
}

pub(super) fn damped_derivative(lambda: Complex64, dl: Complex64) -> f64 {
    lambda.im.signum() * dl.im / (2.0 * std::f64::consts::PI)
}

pub(super) struct Solved {
    pub(super) system: System,
    pub(super) op: OperatingPoint,
    pub(super) modes: Vec<Mode>,
}

pub(super) fn solve_at(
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
pub(super) fn matrix_derivatives(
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
pub(super) fn speed_derivative(
    system: &System,
    op: &OperatingPoint,
) -> Result<Mats, CalibrateError> {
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
pub(super) fn pair_modes(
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
            if !t.selector.accepts(m) {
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
pub(super) fn groups(targets: &[Target]) -> Vec<((f64, f64), Vec<usize>)> {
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
pub(super) fn system_of(model: &Model, values: &[f64]) -> Result<System, CalibrateError> {
    System::new(model).map_err(|e| CalibrateError::Model {
        values: format!("{values:?}"),
        message: e.to_string(),
    })
}

/// How far above the highest target frequency the modes are solved for pairing: a
/// start far from the truth (a multi-start sample) has the target's mode well above
/// its goal.
pub(super) const COVER: f64 = 3.0;

/// Pairs each mode target (into `paired`, by target) with a mode of `model`, with its
/// sensitivities (S1, S2): one solve per operating point, up to [`COVER`] × the
/// highest target frequency.
pub(super) fn pair_mode_targets(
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
        // The clear-band slots with their bands, and the targets paired with one mode.
        let mut slots: Vec<ClearSlot> = Vec::new();
        let mut mode_idx: Vec<usize> = Vec::new();
        for &i in &idx {
            match problem.targets[i].quantity {
                Quantity::Clear { from_hz, to_hz, .. } => slots.push(ClearSlot {
                    target: i,
                    from_hz,
                    to_hz,
                }),
                _ => mode_idx.push(i),
            }
        }
        let clear_idx: Vec<usize> = slots.iter().map(|c| c.target).collect();
        let mut picks = pick_group_modes(problem, &mode_idx, previous, &solved.modes);
        let used: Vec<usize> = picks.iter().flatten().map(|p| p.0).collect();
        let clear_picks = pick_clear_modes(problem, &slots, &used, &solved.modes);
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

/// One slot of a clear band: its target and the band.
#[derive(Clone, Copy)]
pub(super) struct ClearSlot {
    pub(super) target: usize,
    pub(super) from_hz: f64,
    pub(super) to_hz: f64,
}

/// The modes inside each clear band of `slots` (the band's slots, in target order),
/// deepest first — the distance to the edge they are pulled to, relative to it —
/// among the selected modes not in `used` (paired with a mode target: measured).
pub(super) fn pick_clear_modes(
    problem: &Problem,
    slots: &[ClearSlot],
    used: &[usize],
    modes: &[Mode],
) -> Vec<Option<usize>> {
    let mut out = vec![None; slots.len()];
    let mut start = 0;
    while start < slots.len() {
        let ClearSlot { from_hz, to_hz, .. } = slots[start];
        let first = &problem.targets[slots[start].target];
        // The slots of one band are consecutive targets of one entry.
        let end = (start..slots.len())
            .find(|&k| {
                let c = slots[k];
                problem.targets[c.target].name != first.name
                    || c.from_hz != from_hz
                    || c.to_hz != to_hz
            })
            .unwrap_or(slots.len());
        let mut inside: Vec<(f64, usize)> = modes
            .iter()
            .enumerate()
            .filter(|(mi, m)| {
                !used.contains(mi)
                    && first.selector.accepts(m)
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
pub(super) fn pick_group_modes(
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
    pub(super) fn empty_slot(np: usize) -> Paired {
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
    pub(super) fn of_mode(m: &Mode, mac: f64, dl: &[Complex64], np: usize) -> Paired {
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
pub(super) fn pair_critical_targets(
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
pub(super) type CriticalStart = (Option<Vec<Complex64>>, f64);

/// Where the Newton search of each critical target without a previous pairing
/// starts (by target; `None` for the others): the critical speeds of its order and
/// load found in 0.7–1.3 × its targets' speeds are assigned jointly — nearest speed
/// first, each to one target — so that close targets (the paper rig's 2068.5,
/// 2137.8 and 2152.4 Hz) start on distinct modes instead of all converging on the
/// one nearest each. A target left without one starts from its own speed.
pub(super) fn first_critical_starts(
    problem: &Problem,
    values: &[f64],
    model: &Model,
    previous: &[Option<(Vec<Complex64>, f64)>],
) -> Result<Vec<Option<CriticalStart>>, CalibrateError> {
    let mut out = vec![None; problem.targets.len()];
    // The critical targets without a previous pairing: (target, order, speed).
    let first: Vec<(usize, &str, f64)> = (problem.targets.iter().enumerate())
        .filter(|(i, _)| previous.get(*i).and_then(|p| p.as_ref()).is_none())
        .filter_map(|(i, t)| match &t.quantity {
            Quantity::Critical { order, speed_rpm } => Some((i, order.as_str(), *speed_rpm)),
            _ => None,
        })
        .collect();
    if first.is_empty() {
        return Ok(out);
    }
    let orders = excitation_orders(model);
    let system = system_of(model, values)?;
    let mut done = vec![false; problem.targets.len()];
    for &(ti, order, _) in &first {
        if done[ti] {
            continue;
        }
        let t = &problem.targets[ti];
        // The targets sharing this one's order and load, with their speeds.
        let group: Vec<(usize, f64)> = first
            .iter()
            .filter(|&&(i, o, _)| o == order && problem.targets[i].load_nm == t.load_nm)
            .map(|&(i, _, speed)| (i, speed))
            .collect();
        for &(i, speed) in &group {
            done[i] = true;
            out[i] = Some((None, speed));
        }
        let Some(o) = find_order(&orders, order) else {
            continue; // `critical` names the unknown order.
        };
        let lo = group.iter().map(|g| g.1).fold(f64::INFINITY, f64::min);
        let hi = group.iter().map(|g| g.1).fold(0.0, f64::max);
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
        for &(i, goal) in &group {
            let sel = &problem.targets[i].selector;
            for (ci, c) in found.iter().enumerate() {
                let kind_ok = sel.kind.is_none_or(|k| k == c.kind);
                let whirl_ok = sel.whirl.is_none_or(|w| w == c.whirl);
                if kind_ok && whirl_ok {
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
pub(super) fn residuals_and_jacobian(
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
pub(super) fn critical(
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

//! The fit: bounded Levenberg–Marquardt in u, multi-start, and the report
//! (fitted values with 1σ, residual rows, sensitivities, correlations,
//! identifiability).

use super::*;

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

pub(super) fn cost(r: &[f64]) -> f64 {
    0.5 * r.iter().map(|v| v * v).sum::<f64>()
}

pub(super) fn to_u(problem: &Problem, p: &[f64]) -> Vec<f64> {
    p.iter()
        .enumerate()
        .map(|(k, &v)| if problem.log_scaled(k) { v.ln() } else { v })
        .collect()
}

pub(super) fn from_u(problem: &Problem, u: &[f64]) -> Vec<f64> {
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
pub(super) fn bounds_u(problem: &Problem) -> (Vec<f64>, Vec<f64>) {
    let (lo, hi): (Vec<f64>, Vec<f64>) = problem
        .parameters
        .iter()
        .map(|p| (p.lower, p.upper))
        .unzip();
    (to_u(problem, &lo), to_u(problem, &hi))
}

pub(super) fn memory(e: &Evaluation) -> Vec<Option<(Vec<Complex64>, f64)>> {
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
pub(super) fn fit_from(problem: &Problem, start: &[f64]) -> Result<Fit, CalibrateError> {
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
pub(super) fn projected_gradient_vanishes(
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

pub(super) fn report(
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
pub(super) fn identifiability_notes(
    j: &DMatrix<f64>,
    np: usize,
    m: usize,
) -> (Vec<Option<String>>, Vec<f64>) {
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
pub(super) fn correlation_and_std(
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
pub(super) fn fitted_parameters(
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
pub(super) fn residual_rows(
    problem: &Problem,
    e: &Evaluation,
) -> (Vec<ResidualRow>, Vec<Vec<f64>>) {
    let np = problem.parameters.len();
    let j = &e.jacobian;
    let mut residuals = Vec::new();
    let mut row = 0;
    let mut sensitivity = Vec::new();
    for (t, p) in problem.targets.iter().zip(&e.paired) {
        let (goal, what) = match &t.quantity {
            Quantity::Mode { frequency_hz, .. } => (*frequency_hz, "frequency_hz"),
            Quantity::Critical { speed_rpm, .. } => (*speed_rpm, "critical_speed_rpm"),
            Quantity::Clear {
                from_hz,
                to_hz,
                slot,
            } => {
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

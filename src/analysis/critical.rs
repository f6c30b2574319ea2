//! Critical speeds: where an excitation order line meets a tracked natural
//! frequency, and their separation-margin verdicts. The one critical-speed pipeline:
//! `critical-speeds`, the Campbell command and the online monitor all call it.
//!
//! 1. **Brackets** come from a Campbell sweep ([`mod@super::campbell`]): the speeds
//!    between two grid points where a MAC-tracked mode's damped frequency crosses an
//!    order line, g(N) = f_mode(N) − f_order(N) changing sign.
//! 2. **Refinement** of each bracket to `tolerance_rpm`, by one of two trial solves:
//!    - *Newton* ([`Solver::Fast`], every size: sparse bordered Jacobians from
//!      [`crate::modal::continuation::SPARSE_JACOBIAN_MIN_DOF`] DOF): Newton's
//!      method on the whole system P(λ; N)φ = 0, cᴴφ = 1, Im λ = 2π f_order(N) in
//!      (φ, λ, N) at once, from the bracket end; one bordered LU per step, quadratic
//!      convergence. Its root must pass the same tests the plain pick applies (inside
//!      the bracket, in its frequency window, MAC with the bracket's shapes, backward
//!      error), or the bracket falls back to the plain refinement;
//!    - *plain*: Brent's method on g(N), each trial speed solved by a modal session
//!      (dense with [`Solver::Dense`]; else the session's fast choice covering the
//!      bracket's frequency window) and the mode picked as the oscillating root,
//!      within 5 % of the frequencies at the current bracket ends, of largest MAC with
//!      their shapes.
//! 3. **Clean-up**: one root reached from two brackets is kept once; sorted by speed.
//! 4. **Verdicts**: API 684 / API 617 margins against the operating envelope
//!    ([`super::margins`]).
//!
//! The intersection uses the **damped** natural frequency |Im λ|/2π: the frequency
//! at which the lightly damped rotor resonates. Only modes with ζ below
//! [`RESONANT_DAMPING_LIMIT`] make critical speeds.

use super::campbell::{campbell, Campbell, CampbellOptions, BAND_COVER, RESONANT_DAMPING_LIMIT};
use super::margins::{assess_margin, MarginRule, SpeedRegion};
use super::{
    check_speed_range, linspace, operating_point_at, tracking, AnalysisError, ExcitationOrder,
    MeshScale,
};
use crate::fem::System;
use crate::modal::{self, ModalSession, Mode, ModeKind, Solver, Want, Whirl};
use num_complex::Complex64;
use rayon::prelude::*;
use serde::Serialize;

/// At a trial speed the mode sought lies within this fraction of the bracket's
/// frequencies (plus their spread); the order line moves less than that in a bracket.
const FREQUENCY_WINDOW: f64 = 0.05;

/// Settings of the critical-speed search.
#[derive(Debug, Clone, PartialEq)]
pub struct CriticalOptions {
    /// Modal solves of the coarse sweep over the window (≥ 2).
    pub coarse_steps: usize,
    /// Band of natural frequencies considered, Hz.
    pub min_frequency_hz: f64,
    /// `None`: 5 % above the highest order's frequency at the window's top speed.
    pub max_frequency_hz: Option<f64>,
    /// Accuracy of each critical speed, rpm (the returned speed is within this of
    /// the root of g).
    pub tolerance_rpm: f64,
    /// Refinement iterations per critical speed before giving up on it.
    pub max_iterations: usize,
    /// MAC below which a trial-speed mode is not the bracketed one (also the
    /// tracking threshold of the coarse sweep).
    pub min_mac: f64,
    /// Solve in parallel (rayon) across speeds and roots; results are identical.
    pub parallel: bool,
    pub mesh_scale: MeshScale,
    /// Eigen-solver of the coarse sweep and of the refinement's trial speeds: with
    /// [`Solver::Fast`] a trial solves only the lowest modes up to [`BAND_COVER`] × the
    /// top of the bracket's frequency window; the mode picked is the same.
    pub solver: Solver,
}

impl Default for CriticalOptions {
    fn default() -> Self {
        Self {
            coarse_steps: 13,
            min_frequency_hz: 0.0,
            max_frequency_hz: None,
            tolerance_rpm: 0.004,
            max_iterations: 60,
            min_mac: 0.3,
            parallel: true,
            mesh_scale: MeshScale::Nominal,
            solver: Solver::Fast,
        }
    }
}

/// One critical speed with its separation-margin verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CriticalSpeed {
    /// Name of the excitation order ([`ExcitationOrder::name`]).
    pub order: String,
    pub order_per_rev: f64,
    /// Track of the sweep that bracketed it.
    pub track: usize,
    /// Index of the mode in the modal result at `speed_rpm` (as `modal` lists it).
    pub mode: usize,
    /// Reference shaft speed, rpm.
    pub speed_rpm: f64,
    /// Damped natural frequency there (= the order's frequency), Hz.
    pub frequency_hz: f64,
    pub undamped_frequency_hz: f64,
    pub damping_ratio: f64,
    pub whirl: Whirl,
    pub kind: ModeKind,
    pub amplification_factor: f64,
    pub rule: MarginRule,
    pub region: SpeedRegion,
    pub required_margin_percent: f64,
    pub margin_percent: f64,
    pub pass: bool,
    /// Modal solves spent refining this critical speed.
    pub refinement_solves: usize,
    /// How hard the order drives the mode here ([`super::severity`]); filled by
    /// [`super::severity::severities`], None until then.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub severity: Option<super::severity::Severity>,
    #[serde(skip)]
    pub shape: Vec<Complex64>,
}

/// Critical speeds whose speed lies within [lo_rpm, hi_rpm] at input torque load_nm,
/// found by a coarse sweep of `steps` solves over the window and root refinement.
///
/// `steps` is `options.coarse_steps`; the band is `options.max_frequency_hz` (by
/// default just above the highest order frequency in the window). Sorted by speed.
/// This is the entry point of the online monitor: its signature is stable.
pub fn critical_speeds_in_window(
    system: &System,
    load_nm: f64,
    lo_rpm: f64,
    hi_rpm: f64,
    orders: &[ExcitationOrder],
    options: &CriticalOptions,
) -> Result<Vec<CriticalSpeed>, AnalysisError> {
    check_speed_range(lo_rpm, hi_rpm)?;
    check_options(options)?;
    if orders.is_empty() {
        return Ok(Vec::new());
    }
    let max_frequency_hz = options.max_frequency_hz.unwrap_or_else(|| {
        let top = orders
            .iter()
            .map(|o| o.frequency_hz(hi_rpm).abs())
            .fold(0.0, f64::max);
        1.05 * top + 1.0
    });
    let sweep = campbell(
        system,
        load_nm,
        &linspace(lo_rpm, hi_rpm, options.coarse_steps),
        &CampbellOptions {
            min_frequency_hz: options.min_frequency_hz,
            max_frequency_hz,
            min_mac: options.min_mac,
            parallel: options.parallel,
            mesh_scale: options.mesh_scale.clone(),
            solver: options.solver,
            ..CampbellOptions::default()
        },
    )?;
    let mut out = critical_speeds_from_campbell(system, &sweep, orders, options)?;
    out.retain(|c| c.speed_rpm >= lo_rpm && c.speed_rpm <= hi_rpm);
    Ok(out)
}

/// Critical speeds of an existing Campbell sweep (same load and mesh scale as the
/// sweep; `options.mesh_scale` and the band settings are not used here), refined
/// to `options.tolerance_rpm`. Sorted by speed.
pub fn critical_speeds_from_campbell(
    system: &System,
    sweep: &Campbell,
    orders: &[ExcitationOrder],
    options: &CriticalOptions,
) -> Result<Vec<CriticalSpeed>, AnalysisError> {
    check_options(options)?;
    let brackets = brackets(sweep, orders);
    let refine = |b: &Bracket| refine(system, sweep, orders, b, options);
    let found: Vec<Option<CriticalSpeed>> = if options.parallel {
        brackets.par_iter().map(refine).collect::<Result<_, _>>()?
    } else {
        brackets.iter().map(refine).collect::<Result<_, _>>()?
    };
    let mut out: Vec<CriticalSpeed> = Vec::new();
    for c in found.into_iter().flatten() {
        // The same root reached from two brackets (a root on a grid point).
        let duplicate = out.iter().any(|o| {
            o.order == c.order
                && (o.speed_rpm - c.speed_rpm).abs() < 10.0 * options.tolerance_rpm.max(1e-6)
                && tracking::mac(&o.shape, &c.shape) > 0.9
        });
        if !duplicate {
            out.push(c);
        }
    }
    out.sort_by(|a, b| {
        a.speed_rpm
            .total_cmp(&b.speed_rpm)
            .then(a.frequency_hz.total_cmp(&b.frequency_hz))
    });
    Ok(out)
}

fn check_options(options: &CriticalOptions) -> Result<(), AnalysisError> {
    if options.coarse_steps < 2 {
        return Err(AnalysisError::invalid(
            "critical speed options",
            format!("coarse_steps = {} (need ≥ 2)", options.coarse_steps),
        ));
    }
    if !(options.tolerance_rpm > 0.0 && options.tolerance_rpm.is_finite()) {
        return Err(AnalysisError::invalid(
            "critical speed options",
            format!("tolerance_rpm = {} (need > 0)", options.tolerance_rpm),
        ));
    }
    if let Some(f) = options.max_frequency_hz {
        if f.is_nan() || f <= options.min_frequency_hz {
            return Err(AnalysisError::invalid(
                "critical speed options",
                format!("empty band {}..{f} Hz", options.min_frequency_hz),
            ));
        }
    }
    Ok(())
}

/// A sign change of g between two grid speeds on one track.
struct Bracket {
    track: usize,
    order: usize,
    lo: usize,
    hi: usize,
}

fn brackets(sweep: &Campbell, orders: &[ExcitationOrder]) -> Vec<Bracket> {
    let mut out = Vec::new();
    let n = sweep.speeds_rpm.len();
    for t in &sweep.tracks {
        for (oi, o) in orders.iter().enumerate() {
            let g = |k: usize| t.frequencies_hz[k] - o.frequency_hz(sweep.speeds_rpm[k]);
            for k in 0..n {
                if !t.present(k) {
                    continue;
                }
                if g(k) == 0.0 {
                    out.push(Bracket {
                        track: t.track,
                        order: oi,
                        lo: k,
                        hi: k,
                    });
                } else if k + 1 < n && t.present(k + 1) && g(k) * g(k + 1) < 0.0 {
                    out.push(Bracket {
                        track: t.track,
                        order: oi,
                        lo: k,
                        hi: k + 1,
                    });
                }
            }
        }
    }
    out
}

/// The tracked mode at one speed.
#[derive(Clone)]
struct Pick {
    index: usize,
    damped_hz: f64,
    undamped_hz: f64,
    zeta: f64,
    whirl: Whirl,
    kind: ModeKind,
    shape: Vec<Complex64>,
}

fn pick_from_track(sweep: &Campbell, track: usize, k: usize) -> Option<Pick> {
    let t = sweep.tracks.get(track)?;
    Some(Pick {
        index: t.mode_index[k]?,
        damped_hz: t.frequencies_hz[k],
        undamped_hz: t.undamped_frequencies_hz[k],
        zeta: t.damping_ratios[k],
        whirl: t.whirl[k]?,
        kind: t.kind[k]?,
        shape: t.shapes[k].clone()?,
    })
}

fn refine(
    system: &System,
    sweep: &Campbell,
    orders: &[ExcitationOrder],
    b: &Bracket,
    options: &CriticalOptions,
) -> Result<Option<CriticalSpeed>, AnalysisError> {
    let order = &orders[b.order];
    let (Some(p_lo), Some(p_hi)) = (
        pick_from_track(sweep, b.track, b.lo),
        pick_from_track(sweep, b.track, b.hi),
    ) else {
        return Ok(None);
    };
    let (n_lo, n_hi) = (sweep.speeds_rpm[b.lo], sweep.speeds_rpm[b.hi]);
    let newton = options.solver == Solver::Fast;
    let mut solves = 0usize;
    let mut found = if b.lo == b.hi {
        Some((n_lo, p_lo.clone()))
    } else if newton {
        newton_root(
            system,
            sweep,
            order,
            (n_lo, &p_lo),
            (n_hi, &p_hi),
            options,
            &mut solves,
        )?
    } else {
        None
    };
    if found.is_none() && b.lo != b.hi {
        found = plain_root(
            system,
            sweep,
            order,
            (n_lo, &p_lo),
            (n_hi, &p_hi),
            options,
            &mut solves,
        )?;
    }
    let Some((speed_rpm, p)) = found else {
        tracing::warn!(
            order = %order.name,
            track = b.track,
            lo_rpm = n_lo,
            hi_rpm = n_hi,
            "critical speed refinement lost the mode or did not converge; dropped"
        );
        return Ok(None);
    };
    let m = assess_margin(speed_rpm, p.zeta, p.kind, &system.model().operating);
    Ok(Some(CriticalSpeed {
        order: order.name.clone(),
        order_per_rev: order.per_rev,
        track: b.track,
        mode: p.index,
        speed_rpm,
        frequency_hz: p.damped_hz,
        undamped_frequency_hz: p.undamped_hz,
        damping_ratio: p.zeta,
        whirl: p.whirl,
        kind: p.kind,
        amplification_factor: m.amplification_factor,
        rule: m.rule,
        region: m.region,
        required_margin_percent: m.required_margin_percent,
        margin_percent: m.margin_percent,
        pass: m.pass,
        refinement_solves: solves,
        severity: None,
        shape: p.shape,
    }))
}

/// The pick's frequency window of a bracket: the mode sought lies within
/// [`FREQUENCY_WINDOW`] of the bracket ends' frequencies (plus their spread).
fn window(r1: &Pick, r2: &Pick) -> (f64, f64, f64) {
    let (f1, f2) = (
        r1.damped_hz.min(r2.damped_hz),
        r1.damped_hz.max(r2.damped_hz),
    );
    (f1, f2, FREQUENCY_WINDOW * f2 + (f2 - f1))
}

/// The plain pick's test: `m` is the bracketed mode if it is a resonant oscillating
/// root in the window, alike enough to the bracket ends; its score is the MAC.
fn pick_score(m: &Mode, r1: &Pick, r2: &Pick, options: &CriticalOptions) -> Option<f64> {
    let (f1, f2, slack) = window(r1, r2);
    let inside = !m.rigid_body
        && !m.overdamped
        && m.damping_ratio < RESONANT_DAMPING_LIMIT
        && (m.damped_frequency_hz - f1) >= -slack
        && (m.damped_frequency_hz - f2) <= slack;
    let score = tracking::mac(&m.shape, &r1.shape).max(tracking::mac(&m.shape, &r2.shape));
    (inside && score >= options.min_mac).then_some(score)
}

fn pick_of(m: Mode) -> Pick {
    Pick {
        index: m.index,
        damped_hz: m.damped_frequency_hz,
        undamped_hz: m.frequency_hz,
        zeta: m.damping_ratio,
        whirl: m.whirl,
        kind: m.kind,
        shape: m.shape,
    }
}

/// Plain refinement: Brent on g(N), a session solve and the pick at every trial.
fn plain_root(
    system: &System,
    sweep: &Campbell,
    order: &ExcitationOrder,
    (n_lo, p_lo): (f64, &Pick),
    (n_hi, p_hi): (f64, &Pick),
    options: &CriticalOptions,
    solves: &mut usize,
) -> Result<Option<(f64, Pick)>, AnalysisError> {
    let g = |n: f64, p: &Pick| p.damped_hz - order.frequency_hz(n);
    let (g_lo, g_hi) = (g(n_lo, p_lo), g(n_hi, p_hi));
    // One session per bracket: its trial speeds are close, so it continues between them.
    let mut session = ModalSession::new(options.solver);
    let mut eval = |n: f64, r1: &Pick, r2: &Pick| -> Result<Option<(f64, Pick)>, AnalysisError> {
        *solves += 1;
        let (_, f2, slack) = window(r1, r2);
        let op = operating_point_at(system, sweep.load_nm, n, &sweep.mesh_scale)?;
        let want = Want::Cover {
            up_to_hz: BAND_COVER * (f2 + slack),
        };
        let result = session
            .solve(system, &op, &want)
            .map_err(|source| AnalysisError::Modal {
                speed_rpm: n,
                load_nm: sweep.load_nm,
                source,
            })?;
        let best = result
            .modes
            .into_iter()
            .filter_map(|m| pick_score(&m, r1, r2, options).map(|s| (s, m)))
            .max_by(|a, b| a.0.total_cmp(&b.0));
        Ok(best.map(|(_, m)| {
            let p = pick_of(m);
            (g(n, &p), p)
        }))
    };
    brent(
        &mut eval,
        (n_lo, g_lo, p_lo.clone()),
        (n_hi, g_hi, p_hi.clone()),
        options.tolerance_rpm,
        options.max_iterations,
    )
}

/// Newton steps of the joint refinement before giving up (it converges in 3–5 from a
/// bracket end on the rig).
const MAX_JOINT_NEWTON_STEPS: usize = 12;

/// Joint Newton refinement (see the module docs); `None` when it does not converge or
/// its root fails the pick's tests.
fn newton_root(
    system: &System,
    sweep: &Campbell,
    order: &ExcitationOrder,
    (n_lo, p_lo): (f64, &Pick),
    (n_hi, p_hi): (f64, &Pick),
    options: &CriticalOptions,
    solves: &mut usize,
) -> Result<Option<(f64, Pick)>, AnalysisError> {
    let g = |n: f64, p: &Pick| p.damped_hz - order.frequency_hz(n);
    let (g_lo, g_hi) = (g(n_lo, p_lo), g(n_hi, p_hi));
    // Start from the linear interpolation of g, with the nearer end's mode.
    let t = (g_lo / (g_lo - g_hi)).clamp(0.0, 1.0);
    let speed = n_lo + t * (n_hi - n_lo);
    let near = if t <= 0.5 { p_lo } else { p_hi };
    let two_pi = 2.0 * std::f64::consts::PI;
    let lambda_of = |p: &Pick| {
        let w = two_pi * p.undamped_hz;
        Complex64::new(-p.zeta * w, two_pi * p.damped_hz)
    };
    let lambda = lambda_of(p_lo) + (lambda_of(p_hi) - lambda_of(p_lo)) * t;
    let omega_per_rpm = two_pi * order.per_rev / 60.0 * speed.signum();
    let start = modal::crossing::CrossingStart {
        lambda,
        shape: near.shape.clone(),
        speed_rpm: speed,
    };
    let slack = 0.05 * (n_hi - n_lo).abs() + options.tolerance_rpm;
    let (lo, hi) = (n_lo.min(n_hi) - slack, n_lo.max(n_hi) + slack);
    let op_at = |n: f64| operating_point_at(system, sweep.load_nm, n, &sweep.mesh_scale).ok();
    let solved = modal::crossing::solve_crossing(
        system,
        &op_at,
        start,
        omega_per_rpm,
        (lo, hi),
        options.tolerance_rpm,
        MAX_JOINT_NEWTON_STEPS,
    );
    let Some(crossing) = solved else {
        return Ok(None);
    };
    *solves += crossing.steps;
    let (n, mode) = (crossing.speed_rpm, crossing.mode);
    let inside =
        n >= n_lo.min(n_hi) - options.tolerance_rpm && n <= n_lo.max(n_hi) + options.tolerance_rpm;
    if !inside || pick_score(&mode, p_lo, p_hi, options).is_none() {
        return Ok(None);
    }
    let mut p = pick_of(mode);
    // The mode's index (as `modal` lists it) is the track's at the bracket ends when
    // they agree; otherwise a solve at the root ranks it.
    let (i_lo, i_hi) = (p_lo.index, p_hi.index);
    p.index = if i_lo == i_hi {
        i_lo
    } else {
        let op = operating_point_at(system, sweep.load_nm, n, &sweep.mesh_scale)?;
        let mut session = ModalSession::new(options.solver);
        *solves += 1;
        let r = session
            .solve(
                system,
                &op,
                &Want::Cover {
                    up_to_hz: 1.01 * p.undamped_hz,
                },
            )
            .map_err(|source| AnalysisError::Modal {
                speed_rpm: n,
                load_nm: sweep.load_nm,
                source,
            })?;
        r.modes
            .iter()
            .filter_map(|m| pick_score(m, p_lo, p_hi, options).map(|s| (s, m.index)))
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .map_or(i_lo, |(_, i)| i)
    };
    Ok(Some((n, p)))
}

type Eval<'a, T> = dyn FnMut(f64, &T, &T) -> Result<Option<(f64, T)>, AnalysisError> + 'a;

/// Brent's method (Brent 1973, "Algorithms for Minimization without Derivatives",
/// ch. 4; the zbrent form of Numerical Recipes §9.3) on a bracket with g(a)·g(b) < 0,
/// carrying a payload per point. `f(x, t_b, t_c)` evaluates at x given the payloads of
/// the current best point and of the opposite bracket end; `None` aborts. Returns the
/// point within `tol` of the root (bracket half-width ≤ 2ε|b| + tol/2).
fn brent<T: Clone>(
    f: &mut Eval<'_, T>,
    a0: (f64, f64, T),
    b0: (f64, f64, T),
    tol: f64,
    max_iter: usize,
) -> Result<Option<(f64, T)>, AnalysisError> {
    let (mut a, mut fa, mut ta) = a0;
    let (mut b, mut fb, mut tb) = b0;
    let (mut c, mut fc, mut tc) = (b, fb, tb.clone());
    let mut d = b - a;
    let mut e = d;
    for _ in 0..max_iter {
        if (fb > 0.0 && fc > 0.0) || (fb < 0.0 && fc < 0.0) {
            c = a;
            fc = fa;
            tc = ta.clone();
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
            // (ta is reassigned below before it is read.)
            std::mem::swap(&mut tb, &mut tc);
        }
        let tol1 = 2.0 * f64::EPSILON * b.abs() + 0.5 * tol;
        let xm = 0.5 * (c - b);
        if xm.abs() <= tol1 || fb == 0.0 {
            return Ok(Some((b, tb)));
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q) = if a == c {
                (2.0 * xm * s, 1.0 - s)
            } else {
                let q = fa / fc;
                let r = fb / fc;
                (
                    s * (2.0 * xm * q * (q - r) - (b - a) * (r - 1.0)),
                    (q - 1.0) * (r - 1.0) * (s - 1.0),
                )
            };
            if p > 0.0 {
                q = -q;
            }
            p = p.abs();
            let min1 = 3.0 * xm * q - (tol1 * q).abs();
            let min2 = (e * q).abs();
            if 2.0 * p < min1.min(min2) {
                e = d;
                d = p / q;
            } else {
                d = xm;
                e = d;
            }
        } else {
            d = xm;
            e = d;
        }
        a = b;
        fa = fb;
        ta = tb.clone();
        b += if d.abs() > tol1 { d } else { tol1.copysign(xm) };
        match f(b, &ta, &tc)? {
            Some((fx, tx)) => {
                fb = fx;
                tb = tx;
            }
            None => return Ok(None),
        }
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brent_finds_a_root_to_tolerance() {
        let mut calls = 0;
        let mut f = |x: f64, _: &(), _: &()| -> Result<Option<(f64, ())>, AnalysisError> {
            calls += 1;
            Ok(Some((x * x * x - 2.0 * x - 5.0, ())))
        };
        let g = |x: f64| x * x * x - 2.0 * x - 5.0;
        let r = brent(&mut f, (2.0, g(2.0), ()), (3.0, g(3.0), ()), 1e-10, 100);
        let x = r.ok().flatten().map(|v| v.0).unwrap_or(f64::NAN);
        assert!((x - 2.094_551_481_542_327).abs() < 1e-9, "{x}");
        assert!(calls < 15, "{calls} calls");
    }
}

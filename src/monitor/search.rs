//! The monitor's critical-speed search: `analysis::critical`'s method with cheaper
//! modal solves. Owns the search [`SystemAnalyzer`](super::SystemAnalyzer) runs per
//! load bucket.
//!
//! Same steps as [`crate::analysis::critical_speeds_in_window`]: a Campbell sweep of
//! `coarse_steps` speeds over the window (MAC-tracked), brackets where a track's damped
//! frequency crosses an order line, each refined to `tolerance_rpm`, duplicates (one
//! root reached from two brackets) dropped. The difference is the modal solve at a
//! trial speed: instead of a dense solve of all modes followed by picking the mode
//! most like the bracket's ends (MAC, within 5 % in frequency), the bracketed mode
//! itself is continued by Newton's method ([`modal::polish_mode`]) from the nearer
//! end, and accepted only if it passes that same pick test against the ends;
//! otherwise the trial falls back to the dense solve and the dense pick. The root
//! finder is the Illinois variant of regula falsi (superlinear, never leaves the
//! bracket), stopped when the bracket is narrower than the tolerance.

use crate::analysis::{self, AnalysisError, CriticalOptions, ExcitationOrder};
use crate::analysis::{campbell, linspace, tracking, CampbellOptions, Track};
use crate::fem::System;
use crate::modal::{self, ModalOptions, Mode};
use num_complex::Complex64;
use rayon::prelude::*;

/// As `analysis::critical`: at a trial speed the mode lies within this fraction of
/// the bracket's frequencies (plus their spread).
const FREQUENCY_WINDOW: f64 = 0.05;

/// One critical speed as the monitor needs it.
#[derive(Debug, Clone, PartialEq)]
pub struct Found {
    pub order: String,
    pub speed_rpm: f64,
    /// The mode at the critical speed.
    pub mode: Mode,
    /// Trial speeds that needed the dense fallback.
    pub dense_trials: usize,
}

/// Critical speeds of `orders` in [`lo_rpm`, `hi_rpm`] at `load_nm`, sorted by speed.
/// `options.max_frequency_hz` must be set (the monitor's band).
pub fn critical_speeds(
    system: &System,
    load_nm: f64,
    lo_rpm: f64,
    hi_rpm: f64,
    orders: &[ExcitationOrder],
    options: &CriticalOptions,
) -> Result<Vec<Found>, AnalysisError> {
    if !(lo_rpm.is_finite() && hi_rpm.is_finite() && hi_rpm > lo_rpm) {
        return Err(AnalysisError::invalid(
            "speed range",
            format!("{lo_rpm}..{hi_rpm} rpm is empty or not finite"),
        ));
    }
    if orders.is_empty() {
        return Ok(Vec::new());
    }
    let Some(max_frequency_hz) = options.max_frequency_hz else {
        return Err(AnalysisError::invalid(
            "critical speed options",
            "the monitor's search needs a frequency band".to_string(),
        ));
    };
    if options.coarse_steps < 2 || options.tolerance_rpm.is_nan() || options.tolerance_rpm <= 0.0 {
        return Err(AnalysisError::invalid(
            "critical speed options",
            format!(
                "coarse_steps = {}, tolerance_rpm = {}",
                options.coarse_steps, options.tolerance_rpm
            ),
        ));
    }
    let speeds = linspace(lo_rpm, hi_rpm, options.coarse_steps);
    let sweep = campbell(
        system,
        load_nm,
        &speeds,
        &CampbellOptions {
            min_frequency_hz: options.min_frequency_hz,
            max_frequency_hz,
            min_mac: options.min_mac,
            parallel: options.parallel,
            mesh_scale: options.mesh_scale.clone(),
            ..CampbellOptions::default()
        },
    )?;
    let mut brackets = Vec::new();
    for t in &sweep.tracks {
        for (oi, o) in orders.iter().enumerate() {
            let g = |k: usize| t.frequencies_hz[k] - o.frequency_hz(speeds[k]);
            for k in 0..speeds.len() {
                if !t.present(k) {
                    continue;
                }
                if g(k) == 0.0 {
                    brackets.push((t.track, oi, k, k));
                } else if k + 1 < speeds.len() && t.present(k + 1) && g(k) * g(k + 1) < 0.0 {
                    brackets.push((t.track, oi, k, k + 1));
                }
            }
        }
    }
    let refine = |&(track, oi, lo, hi): &(usize, usize, usize, usize)| {
        refine(
            system,
            load_nm,
            &sweep.tracks[track],
            &speeds,
            &orders[oi],
            (lo, hi),
            options,
        )
    };
    let found: Vec<Option<Found>> = if options.parallel {
        brackets.par_iter().map(refine).collect::<Result<_, _>>()?
    } else {
        brackets.iter().map(refine).collect::<Result<_, _>>()?
    };
    let mut out: Vec<Found> = Vec::new();
    for c in found.into_iter().flatten() {
        let duplicate = out.iter().any(|o| {
            o.order == c.order
                && (o.speed_rpm - c.speed_rpm).abs() < 10.0 * options.tolerance_rpm.max(1e-6)
                && tracking::mac(&o.mode.shape, &c.mode.shape) > 0.9
        });
        if !duplicate && c.speed_rpm >= lo_rpm && c.speed_rpm <= hi_rpm {
            out.push(c);
        }
    }
    out.sort_by(|a, b| {
        a.speed_rpm.total_cmp(&b.speed_rpm).then(
            a.mode
                .damped_frequency_hz
                .total_cmp(&b.mode.damped_frequency_hz),
        )
    });
    Ok(out)
}

/// A bracket end or trial point: speed, g there, and the mode.
#[derive(Clone)]
struct Point {
    speed: f64,
    g: f64,
    lambda: Complex64,
    shape: Vec<Complex64>,
    mode: Option<Mode>,
}

fn from_track(t: &Track, speeds: &[f64], k: usize, order: &ExcitationOrder) -> Option<Point> {
    let two_pi = 2.0 * std::f64::consts::PI;
    let magnitude = two_pi * t.undamped_frequencies_hz[k];
    let lambda = Complex64::new(
        -t.damping_ratios[k] * magnitude,
        two_pi * t.frequencies_hz[k],
    );
    Some(Point {
        speed: speeds[k],
        g: t.frequencies_hz[k] - order.frequency_hz(speeds[k]),
        lambda,
        shape: t.shapes[k].clone()?,
        mode: None,
    })
}

fn refine(
    system: &System,
    load_nm: f64,
    track: &Track,
    speeds: &[f64],
    order: &ExcitationOrder,
    (lo, hi): (usize, usize),
    options: &CriticalOptions,
) -> Result<Option<Found>, AnalysisError> {
    let (Some(a0), Some(b0)) = (
        from_track(track, speeds, lo, order),
        from_track(track, speeds, hi, order),
    ) else {
        return Ok(None);
    };
    let (f1, f2) = {
        let (x, y) = (a0.lambda.im, b0.lambda.im);
        let two_pi = 2.0 * std::f64::consts::PI;
        (x.min(y) / two_pi, x.max(y) / two_pi)
    };
    let slack = FREQUENCY_WINDOW * f2 + (f2 - f1);
    let mut dense_trials = 0usize;
    let mut trial = |speed: f64, a: &Point, b: &Point| -> Result<Option<Point>, AnalysisError> {
        let op = analysis::operating_point_at(system, load_nm, speed, &options.mesh_scale)?;
        let acceptable = |m: &Mode| {
            !m.rigid_body
                && !m.overdamped
                && (m.damped_frequency_hz - f1) >= -slack
                && (m.damped_frequency_hz - f2) <= slack
        };
        let score =
            |m: &Mode| tracking::mac(&m.shape, &a0.shape).max(tracking::mac(&m.shape, &b0.shape));
        let near = if (speed - a.speed).abs() <= (speed - b.speed).abs() {
            a
        } else {
            b
        };
        let polished = modal::polish_mode(system, &op, near.lambda, &near.shape).ok();
        let mode = match polished {
            // The continued mode must be the one the dense pick would take: in the
            // window, alike enough, and like its guess (it did not jump to another root).
            Some(m)
                if acceptable(&m)
                    && score(&m) >= options.min_mac
                    && tracking::mac(&m.shape, &near.shape) >= 0.9 =>
            {
                m
            }
            _ => {
                dense_trials += 1;
                let r = modal::solve(system, &op, &ModalOptions::default()).map_err(|source| {
                    AnalysisError::Modal {
                        speed_rpm: speed,
                        load_nm,
                        source,
                    }
                })?;
                match r
                    .modes
                    .into_iter()
                    .filter(acceptable)
                    .map(|m| (score(&m), m))
                    .max_by(|x, y| x.0.total_cmp(&y.0))
                {
                    Some((s, m)) if s >= options.min_mac => m,
                    _ => return Ok(None),
                }
            }
        };
        Ok(Some(Point {
            speed,
            g: mode.damped_frequency_hz - order.frequency_hz(speed),
            lambda: mode.eigenvalue,
            shape: mode.shape.clone(),
            mode: Some(mode),
        }))
    };
    let root = if lo == hi {
        trial(a0.speed, &a0, &b0)?
    } else {
        illinois(&mut trial, a0.clone(), b0.clone(), options)?
    };
    let Some(p) = root else {
        tracing::warn!(
            order = %order.name,
            track = track.track,
            "critical speed refinement lost the mode or did not converge; dropped"
        );
        return Ok(None);
    };
    let Some(mode) = p.mode else {
        return Ok(None);
    };
    Ok(Some(Found {
        order: order.name.clone(),
        speed_rpm: p.speed,
        mode,
        dense_trials,
    }))
}

type Trial<'a> = dyn FnMut(f64, &Point, &Point) -> Result<Option<Point>, AnalysisError> + 'a;

/// Regula falsi with the Illinois modification on a bracket g(a)·g(b) < 0: the end
/// kept twice in a row has its g halved, so neither end sticks. Stops when the
/// bracket is narrower than the tolerance (the returned point, the one of smaller
/// |g|, is then within it of the root) or g vanishes.
fn illinois(
    f: &mut Trial<'_>,
    mut a: Point,
    mut b: Point,
    options: &CriticalOptions,
) -> Result<Option<Point>, AnalysisError> {
    let tol = options.tolerance_rpm;
    let (mut ga, mut gb) = (a.g, b.g);
    let mut side = 0i8;
    for _ in 0..options.max_iterations {
        if (b.speed - a.speed).abs() <= tol {
            break;
        }
        let mut x = (a.speed * gb - b.speed * ga) / (gb - ga);
        // Keep the trial strictly inside, away from the ends by a fraction of the
        // tolerance, so the bracket always shrinks.
        let (lo, hi) = (a.speed.min(b.speed), a.speed.max(b.speed));
        if !x.is_finite() || x <= lo + 0.25 * tol || x >= hi - 0.25 * tol {
            x = 0.5 * (lo + hi);
        }
        let Some(p) = f(x, &a, &b)? else {
            return Ok(None);
        };
        if p.g == 0.0 {
            return Ok(Some(p));
        }
        if (p.g > 0.0) == (gb > 0.0) {
            gb = p.g;
            b = p;
            if side == -1 {
                ga *= 0.5;
            }
            side = -1;
        } else {
            ga = p.g;
            a = p;
            if side == 1 {
                gb *= 0.5;
            }
            side = 1;
        }
    }
    if (b.speed - a.speed).abs() > tol {
        return Ok(None);
    }
    // The end of smaller |g| that has a solved mode (a grid end has none yet).
    let mut ends = [a, b];
    ends.sort_by(|x, y| x.g.abs().total_cmp(&y.g.abs()));
    for e in &ends {
        if e.mode.is_some() {
            return Ok(Some(e.clone()));
        }
    }
    let [first, second] = ends;
    let x = first.speed;
    f(x, &first, &second)
}

/// Amplification factor of a found mode (API 684), as the analyzer reports it.
pub fn amplification_factor(found: &Found) -> f64 {
    analysis::amplification_factor(found.mode.damping_ratio)
}

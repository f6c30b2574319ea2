//! Campbell diagram: modal solves over a speed sweep at one load, modes followed
//! from step to step by MAC of their shapes (not by frequency order), and veerings
//! between tracks. Owns the sweep, the tracker and the veering test; critical speeds
//! are in `critical`, plotting in `crate::plot`.
//!
//! Tracking rules (documented choices):
//! - Modes taken: oscillating roots (not rigid-body, not overdamped) whose damped
//!   natural frequency lies in [`CampbellOptions::min_frequency_hz`,
//!   `max_frequency_hz`]. Overdamped real roots are dropped: they have no frequency
//!   an order line can meet.
//! - Step k → k+1: the MAC matrix between the last shapes of the tracks alive at k
//!   and the modes at k+1, optimal assignment by the Hungarian method; pairs with
//!   MAC < `min_mac` are not joined. Unmatched modes start new tracks, unmatched
//!   tracks end (their later entries are absent: NaN / `None`).
//! - A track's frequency is the damped natural frequency |Im λ|/2π.
//!
//! - Modes with ζ ≥ [`RESONANT_DAMPING_LIMIT`] are not tracked: at resonance they
//!   amplify by at most 1/(2ζ√(1−ζ²)) ≈ 1.04, so no order line makes a critical speed of
//!   them (and a fast solve need not reach past [`BAND_COVER`] × the band's top for
//!   the damped frequencies below it).
//!
//! Modal solves ([`CampbellOptions::solver`]) go through one [`ModalSession`] per
//! contiguous run of speeds, one run per worker thread: the session continues the
//! lowest modes from speed to speed on small models and runs shift-invert Arnoldi on
//! large ones, asked for every mode up to [`BAND_COVER`] × the band's top (or the
//! lowest [`CampbellOptions::mode_count`]); with [`Solver::Dense`], or with neither a
//! finite band nor a count, every speed is a full dense solve. Every answer is
//! verified by the session, and the sweep's result does not depend on how the speeds
//! were split between threads (tests/physics/modal_session.rs). A sweep may run in either
//! direction and through 0 rpm.

use super::{check_speed_range, operating_point_at, tracking, AnalysisError, MeshScale};
use crate::fem::System;
use crate::modal::{ModalSession, Mode, ModeKind, SessionStats, Solver, Want, Whirl};
use num_complex::Complex64;
use rayon::prelude::*;
use serde::Serialize;

/// Settings of a Campbell sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct CampbellOptions {
    /// Lower edge of the band of interest (damped natural frequency), Hz.
    pub min_frequency_hz: f64,
    /// Upper edge of the band of interest, Hz.
    pub max_frequency_hz: f64,
    /// Consecutive-step MAC below which two shapes are not the same mode.
    pub min_mac: f64,
    /// A valley of the gap between two tracks counts as a veering only when the
    /// smallest gap is below this fraction of their mean frequency.
    pub veering_max_gap_fraction: f64,
    /// Solve the speeds in parallel (rayon); results are the same either way.
    pub parallel: bool,
    /// Mesh stiffness modification applied at every speed.
    pub mesh_scale: MeshScale,
    /// Eigen-solver (see the module docs).
    pub solver: Solver,
    /// At most this many of the lowest modes (by |λ|, rigid-body ones counted, as
    /// `modal --modes` counts them) at each speed, as ROSS's `run_campbell` takes
    /// `frequencies`; `None`: every mode in the band.
    pub mode_count: Option<usize>,
}

impl Default for CampbellOptions {
    fn default() -> Self {
        Self {
            min_frequency_hz: 0.0,
            max_frequency_hz: f64::INFINITY,
            min_mac: 0.3,
            veering_max_gap_fraction: 0.05,
            parallel: true,
            mesh_scale: MeshScale::Nominal,
            solver: Solver::Fast,
            mode_count: None,
        }
    }
}

/// One mode followed over the sweep; every vector has one entry per speed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Track {
    pub track: usize,
    /// Damped natural frequency, Hz; NaN (JSON null) where the track is absent.
    pub frequencies_hz: Vec<f64>,
    /// Undamped natural frequency |λ|/2π, Hz.
    pub undamped_frequencies_hz: Vec<f64>,
    pub damping_ratios: Vec<f64>,
    pub whirl: Vec<Option<Whirl>>,
    pub kind: Vec<Option<ModeKind>>,
    /// The mode's number at each speed: its index in that speed's modal result, the
    /// number `modal`, `critical-speeds` and the margins messages give it (None where
    /// the track is absent). A track keeps its shape; its number changes where it
    /// passes another mode in frequency.
    pub mode_index: Vec<Option<usize>>,
    #[serde(skip)]
    pub shapes: Vec<Option<Vec<Complex64>>>,
}

impl Track {
    /// True when the track has a mode at speed step `k`.
    pub fn present(&self, k: usize) -> bool {
        self.frequencies_hz.get(k).is_some_and(|f| f.is_finite())
    }

    /// "mode 7", or "modes 6–7" where the track's number changes over the sweep.
    pub fn mode_label(&self) -> String {
        let numbers = self.mode_index.iter().flatten();
        match (numbers.clone().min(), numbers.max()) {
            (Some(a), Some(b)) if a == b => format!("mode {a}"),
            (Some(a), Some(b)) => format!("modes {a}–{b}"),
            _ => format!("track {}", self.track),
        }
    }

    /// First and last step with a mode.
    pub fn span(&self) -> Option<(usize, usize)> {
        let first = (0..self.frequencies_hz.len()).find(|&k| self.present(k))?;
        let last = (0..self.frequencies_hz.len()).rfind(|&k| self.present(k))?;
        Some((first, last))
    }

    /// (max − min)/mean of the frequency over the steps where present.
    pub fn relative_spread(&self) -> f64 {
        let f: Vec<f64> = self
            .frequencies_hz
            .iter()
            .copied()
            .filter(|f| f.is_finite())
            .collect();
        if f.is_empty() {
            return f64::NAN;
        }
        let (lo, hi) = f
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        let mean = f.iter().sum::<f64>() / f.len() as f64;
        (hi - lo) / mean
    }

    fn empty(track: usize, steps: usize) -> Self {
        Self {
            track,
            frequencies_hz: vec![f64::NAN; steps],
            undamped_frequencies_hz: vec![f64::NAN; steps],
            damping_ratios: vec![f64::NAN; steps],
            whirl: vec![None; steps],
            kind: vec![None; steps],
            mode_index: vec![None; steps],
            shapes: vec![None; steps],
        }
    }
}

/// Two tracks that approach, do not cross, and exchange mode shapes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Veering {
    /// The lower and the upper track.
    pub track_lower: usize,
    pub track_upper: usize,
    /// Speed of the smallest gap (parabola through the three grid points), rpm.
    pub speed_rpm: f64,
    /// Smallest frequency gap, Hz.
    pub gap_hz: f64,
    /// Mean frequency of the two tracks there, Hz.
    pub frequency_hz: f64,
    /// Mean MAC of each track's shape before the valley with the other's after.
    pub exchange_mac: f64,
    /// Mean MAC of each track's shape before with its own after.
    pub continuity_mac: f64,
}

/// A Campbell diagram: tracks over speed at one load.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Campbell {
    pub speeds_rpm: Vec<f64>,
    pub load_nm: f64,
    pub min_frequency_hz: f64,
    pub max_frequency_hz: f64,
    /// In order of first appearance (lowest frequency first at the first speed).
    pub tracks: Vec<Track>,
    pub veerings: Vec<Veering>,
    #[serde(skip)]
    pub mesh_scale: MeshScale,
    /// How the modal solves were obtained (methods, fallbacks, verification).
    #[serde(skip)]
    pub solver_stats: SessionStats,
}

impl Campbell {
    /// The mode numbers (as `modal` numbers them) of a veering's lower and upper
    /// track at the grid speed nearest the veering.
    pub fn veering_modes(&self, v: &Veering) -> [Option<usize>; 2] {
        let k = (0..self.speeds_rpm.len())
            .min_by(|&a, &b| {
                (self.speeds_rpm[a] - v.speed_rpm)
                    .abs()
                    .total_cmp(&(self.speeds_rpm[b] - v.speed_rpm).abs())
            })
            .unwrap_or(0);
        [v.track_lower, v.track_upper].map(|t| {
            self.tracks
                .get(t)
                .and_then(|tr| tr.mode_index.get(k).copied().flatten())
        })
    }
}

/// One mode at one speed step, as the tracker sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeSample {
    /// Index in that step's modal result.
    pub index: usize,
    pub damped_hz: f64,
    pub undamped_hz: f64,
    pub zeta: f64,
    pub whirl: Whirl,
    pub kind: ModeKind,
    pub shape: Vec<Complex64>,
}

/// Campbell diagram over `speeds_rpm` (strictly monotonic, either way, any sign) at
/// input torque `load_nm`.
pub fn campbell(
    system: &System,
    load_nm: f64,
    speeds_rpm: &[f64],
    options: &CampbellOptions,
) -> Result<Campbell, AnalysisError> {
    campbell_with_progress(system, load_nm, speeds_rpm, options, &|| {})
}

/// [`campbell`] calling `tick` once per finished speed (for progress bars).
pub fn campbell_with_progress(
    system: &System,
    load_nm: f64,
    speeds_rpm: &[f64],
    options: &CampbellOptions,
    tick: &(dyn Fn() + Sync),
) -> Result<Campbell, AnalysisError> {
    check_options(speeds_rpm, load_nm, options)?;
    options.mesh_scale.check(system)?;
    let want = want_of(options);
    let workers = if options.parallel {
        rayon::current_num_threads().max(1)
    } else {
        1
    };
    // Contiguous runs, one per worker, so each run's session continues from speed to
    // speed; a continuation pays for its dense first point, so a run gets at least
    // MIN_STEPS_PER_RUN speeds.
    let runs = workers
        .min(speeds_rpm.len().div_ceil(MIN_STEPS_PER_RUN))
        .max(1);
    let chunk = speeds_rpm.len().div_ceil(runs);
    let sweep = |speeds: &[f64]| sweep_run(system, load_nm, speeds, options, &want, tick);
    let parts: Vec<(Vec<Vec<ModeSample>>, SessionStats)> = if runs > 1 {
        speeds_rpm
            .par_chunks(chunk)
            .map(sweep)
            .collect::<Result<_, _>>()?
    } else {
        vec![sweep(speeds_rpm)?]
    };
    let mut stats = SessionStats::default();
    let mut steps: Vec<Vec<ModeSample>> = Vec::with_capacity(speeds_rpm.len());
    for (part, s) in parts {
        merge_stats(&mut stats, &s);
        steps.extend(part);
    }
    let tracks = track_modes(steps, options.min_mac);
    let veerings = find_veerings(&tracks, speeds_rpm, options.veering_max_gap_fraction);
    Ok(Campbell {
        speeds_rpm: speeds_rpm.to_vec(),
        load_nm,
        min_frequency_hz: options.min_frequency_hz,
        max_frequency_hz: options.max_frequency_hz,
        tracks,
        veerings,
        mesh_scale: options.mesh_scale.clone(),
        solver_stats: stats,
    })
}

/// A continuation needs this many speeds per run to pay for its dense first point.
pub const MIN_STEPS_PER_RUN: usize = 16;
/// Reported modes must cover |λ|/2π up to this × the band's top (see the module docs:
/// 1/√(1 − 0.6²)).
pub const BAND_COVER: f64 = 1.25;
/// Modes at least this damped are not tracked (see the module docs).
pub const RESONANT_DAMPING_LIMIT: f64 = 0.6;

/// What each speed's solve must return.
fn want_of(options: &CampbellOptions) -> Want {
    if options.solver == Solver::Dense {
        return Want::All;
    }
    match options.mode_count {
        Some(count) => Want::Lowest(count),
        None if options.max_frequency_hz.is_finite() => Want::Cover {
            up_to_hz: BAND_COVER * options.max_frequency_hz,
        },
        None => Want::All,
    }
}

/// The modes the tracker takes from one speed: oscillating, resonant (ζ below
/// [`RESONANT_DAMPING_LIMIT`]), damped frequency in the band.
fn samples(modes: Vec<Mode>, options: &CampbellOptions) -> Vec<ModeSample> {
    modes
        .into_iter()
        .filter(|m| {
            !m.rigid_body
                && !m.overdamped
                && m.damping_ratio < RESONANT_DAMPING_LIMIT
                && m.damped_frequency_hz >= options.min_frequency_hz
                && m.damped_frequency_hz <= options.max_frequency_hz
        })
        .map(|m| ModeSample {
            index: m.index,
            damped_hz: m.damped_frequency_hz,
            undamped_hz: m.frequency_hz,
            zeta: m.damping_ratio,
            whirl: m.whirl,
            kind: m.kind,
            shape: m.shape,
        })
        .collect()
}

/// One contiguous run of speeds through one modal session.
fn sweep_run(
    system: &System,
    load_nm: f64,
    speeds: &[f64],
    options: &CampbellOptions,
    want: &Want,
    tick: &(dyn Fn() + Sync),
) -> Result<(Vec<Vec<ModeSample>>, SessionStats), AnalysisError> {
    let mut session = ModalSession::new(options.solver);
    if speeds.len() > 1 {
        session = session.sweeping();
    }
    let mut out = Vec::with_capacity(speeds.len());
    for &n in speeds {
        let op = operating_point_at(system, load_nm, n, &options.mesh_scale)?;
        let mut r = session
            .solve(system, &op, want)
            .map_err(|source| AnalysisError::Modal {
                speed_rpm: n,
                load_nm,
                source,
            })?;
        if let Some(count) = options.mode_count {
            r.modes.truncate(count);
        }
        tick();
        out.push(samples(r.modes, options));
    }
    Ok((out, session.stats()))
}

/// Adds the counters of `b` to `a`.
pub(crate) fn merge_stats(a: &mut SessionStats, b: &SessionStats) {
    for (k, v) in &b.answers {
        *a.answers.entry(*k).or_insert(0) += v;
    }
    for (k, v) in &b.continuation_fallbacks {
        *a.continuation_fallbacks.entry(k).or_insert(0) += v;
    }
    a.recomputed += b.recomputed;
    a.unverified += b.unverified;
    a.worst_residual = a.worst_residual.max(b.worst_residual);
    a.newton_steps += b.newton_steps;
    a.refreshed_jacobians += b.refreshed_jacobians;
    a.cluster_updates += b.cluster_updates;
}

fn check_options(
    speeds_rpm: &[f64],
    load_nm: f64,
    options: &CampbellOptions,
) -> Result<(), AnalysisError> {
    if speeds_rpm.is_empty() {
        return Err(AnalysisError::invalid("speed sweep", "no speeds"));
    }
    if speeds_rpm.iter().any(|s| !s.is_finite()) {
        return Err(AnalysisError::invalid(
            "speed sweep",
            "a speed is not finite",
        ));
    }
    let rising = speeds_rpm.windows(2).all(|w| w[1] > w[0]);
    let falling = speeds_rpm.windows(2).all(|w| w[1] < w[0]);
    if !(rising || falling) {
        return Err(AnalysisError::invalid(
            "speed sweep",
            "speeds must be strictly increasing or strictly decreasing",
        ));
    }
    if let (Some(&a), Some(&b)) = (speeds_rpm.first(), speeds_rpm.last()) {
        if speeds_rpm.len() > 1 {
            check_speed_range(a.min(b), a.max(b))?;
        }
    }
    if !load_nm.is_finite() {
        return Err(AnalysisError::invalid(
            "load",
            format!("{load_nm} N·m is not finite"),
        ));
    }
    if options.min_frequency_hz.is_nan()
        || options.max_frequency_hz.is_nan()
        || options.max_frequency_hz <= options.min_frequency_hz
    {
        return Err(AnalysisError::invalid(
            "frequency band",
            format!(
                "{}..{} Hz is empty",
                options.min_frequency_hz, options.max_frequency_hz
            ),
        ));
    }
    Ok(())
}

/// Joins the modes of consecutive steps into tracks by optimal MAC assignment
/// (Hungarian; pairs below `min_mac` are not joined). One inner vector per step.
pub fn track_modes(steps: Vec<Vec<ModeSample>>, min_mac: f64) -> Vec<Track> {
    let n = steps.len();
    let mut tracks: Vec<Track> = Vec::new();
    // Tracks alive at the previous step, with their last shape.
    let mut alive: Vec<usize> = Vec::new();
    for (k, modes) in steps.into_iter().enumerate() {
        let previous: Vec<&[Complex64]> = alive
            .iter()
            .map(|&t| tracks[t].shapes[k - 1].as_deref().unwrap_or(&[]))
            .collect();
        let current: Vec<&[Complex64]> = modes.iter().map(|m| m.shape.as_slice()).collect();
        let score = tracking::mac_matrix(&previous, &current);
        let assignment = tracking::assign(&score, min_mac);
        let mut owner: Vec<Option<usize>> = vec![None; modes.len()];
        for (row, col) in assignment.iter().enumerate() {
            if let Some(c) = col {
                owner[*c] = Some(alive[row]);
            }
        }
        let mut next_alive = Vec::new();
        for (m, own) in modes.into_iter().zip(owner) {
            let t = match own {
                Some(t) => t,
                None => {
                    tracks.push(Track::empty(tracks.len(), n));
                    tracks.len() - 1
                }
            };
            let tr = &mut tracks[t];
            tr.frequencies_hz[k] = m.damped_hz;
            tr.undamped_frequencies_hz[k] = m.undamped_hz;
            tr.damping_ratios[k] = m.zeta;
            tr.whirl[k] = Some(m.whirl);
            tr.kind[k] = Some(m.kind);
            tr.mode_index[k] = Some(m.index);
            tr.shapes[k] = Some(m.shape);
            next_alive.push(t);
        }
        alive = next_alive;
    }
    tracks
}

/// Veering test on every pair of tracks: an interior local minimum of the gap
/// |f_a − f_b|, the order of the two curves the same on both sides of the valley (no
/// crossing), the smallest gap below `max_gap_fraction` of their mean frequency, and
/// the shapes exchanged across the valley: MAC(a_before, b_after) + MAC(b_before,
/// a_after) > MAC(a_before, a_after) + MAC(b_before, b_after). The valley runs from
/// the minimum outwards while the gap keeps growing.
pub fn find_veerings(tracks: &[Track], speeds: &[f64], max_gap_fraction: f64) -> Vec<Veering> {
    let n = speeds.len();
    let mut out = Vec::new();
    for a in 0..tracks.len() {
        for b in a + 1..tracks.len() {
            let (ta, tb) = (&tracks[a], &tracks[b]);
            let both = |k: usize| ta.present(k) && tb.present(k);
            let gap = |k: usize| (ta.frequencies_hz[k] - tb.frequencies_hz[k]).abs();
            for k in 1..n.saturating_sub(1) {
                if !(both(k - 1) && both(k) && both(k + 1)) {
                    continue;
                }
                let (g0, g1, g2) = (gap(k - 1), gap(k), gap(k + 1));
                if !(g1 < g0 && g1 <= g2) {
                    continue;
                }
                let mut lo = k - 1;
                while lo > 0 && both(lo - 1) && gap(lo - 1) > gap(lo) {
                    lo -= 1;
                }
                let mut hi = k + 1;
                while hi + 1 < n && both(hi + 1) && gap(hi + 1) > gap(hi) {
                    hi += 1;
                }
                let sign = |i: usize| (ta.frequencies_hz[i] - tb.frequencies_hz[i]).signum();
                if sign(lo) != sign(hi) || (lo..=hi).any(|i| sign(i) != sign(lo)) {
                    continue; // the curves cross: not a veering
                }
                let mean = 0.5 * (ta.frequencies_hz[k] + tb.frequencies_hz[k]);
                // Parabola through the three gaps around the minimum.
                let (x0, x1, x2) = (speeds[k - 1], speeds[k], speeds[k + 1]);
                let (speed, min_gap) = parabola_min(x0, x1, x2, g0, g1, g2);
                if min_gap > max_gap_fraction * mean {
                    continue;
                }
                let exchange = 0.5
                    * (tracking::mac(shape(ta, lo), shape(tb, hi))
                        + tracking::mac(shape(tb, lo), shape(ta, hi)));
                let continuity = 0.5
                    * (tracking::mac(shape(ta, lo), shape(ta, hi))
                        + tracking::mac(shape(tb, lo), shape(tb, hi)));
                if exchange <= continuity {
                    continue;
                }
                let (lower, upper) = if ta.frequencies_hz[k] < tb.frequencies_hz[k] {
                    (ta.track, tb.track)
                } else {
                    (tb.track, ta.track)
                };
                out.push(Veering {
                    track_lower: lower,
                    track_upper: upper,
                    speed_rpm: speed,
                    gap_hz: min_gap,
                    frequency_hz: mean,
                    exchange_mac: exchange,
                    continuity_mac: continuity,
                });
            }
        }
    }
    out.sort_by(|a, b| a.speed_rpm.total_cmp(&b.speed_rpm));
    out
}

/// Vertex of the parabola through (x0,y0), (x1,y1), (x2,y2), clamped to [x0, x2]
/// and to y ≥ 0; the middle point when the three are collinear.
fn shape(t: &Track, i: usize) -> &[Complex64] {
    t.shapes[i].as_deref().unwrap_or(&[])
}

fn parabola_min(x0: f64, x1: f64, x2: f64, y0: f64, y1: f64, y2: f64) -> (f64, f64) {
    let d0 = (y1 - y0) / (x1 - x0);
    let d1 = (y2 - y1) / (x2 - x1);
    let curv = (d1 - d0) / (x2 - x0);
    if curv <= 0.0 || !curv.is_finite() {
        return (x1, y1);
    }
    // Newton form y = y0 + d0 (x − x0) + curv (x − x0)(x − x1); y′ = 0 at the vertex.
    let slope_at_x1 = d0 + curv * (x1 - x0);
    let x = (x1 - slope_at_x1 / (2.0 * curv)).clamp(x0.min(x2), x0.max(x2));
    let y = y0 + d0 * (x - x0) + curv * (x - x0) * (x - x1);
    (x, y.max(0.0).min(y1))
}

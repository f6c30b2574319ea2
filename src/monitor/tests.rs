//! Engine behaviour with a synthetic analyzer: modes of fixed frequency
//! (slightly stiffening with load), critical speeds where each order line
//! meets them, API 684 margins.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use super::analyzer::{
    Analyzer, AnalyzerError, CriticalCrossing, ModalSnapshot, ModeInfo, Order, Search,
};
use super::engine::{
    Assessment, Engine, EngineError, PairAssessment, PairTarget, Rejection, SearchResult,
    StepOutput, Uncovered,
};
use super::{EngineConfig, Level};
use crate::modal::{EnergyShares, ModeKind, Whirl};

pub(crate) const S: i64 = 1_000_000_000;
pub(crate) const MS: i64 = 1_000_000;
pub(crate) const T0: i64 = 1_700_000_000 * S;

#[derive(Clone)]
pub(crate) struct Probe {
    solves: Arc<AtomicUsize>,
    searches: Arc<AtomicUsize>,
    fail_solves: Arc<AtomicBool>,
    fail_searches: Arc<AtomicBool>,
    /// What the fake's searches report as the model's highest mode, Hz.
    pub(crate) covered_hz: Arc<Mutex<f64>>,
    /// The window of the last search, rpm.
    last_search_hi_rpm: Arc<Mutex<f64>>,
}

impl Default for Probe {
    fn default() -> Self {
        Probe {
            solves: Arc::default(),
            searches: Arc::default(),
            fail_solves: Arc::default(),
            fail_searches: Arc::default(),
            covered_hz: Arc::new(Mutex::new(f64::INFINITY)),
            last_search_hi_rpm: Arc::new(Mutex::new(f64::NAN)),
        }
    }
}

struct Fake {
    probe: Probe,
}

/// (frequency at 0 N·m, ζ, whirl) of the fake's band modes; index 0 is a
/// rigid-body mode and index 1 an overdamped one.
const MODES: [(f64, f64, Whirl); 2] = [
    (1565.0, 0.012, Whirl::Forward),
    (1866.0, 0.25, Whirl::Backward),
];

fn api684(af: f64, above: bool) -> f64 {
    if af < 2.5 {
        return 0.0;
    }
    let t = 17.0 * (1.0 - 1.0 / (af - 1.5));
    if above {
        (10.0 + t).min(26.0)
    } else {
        t.min(16.0)
    }
}

/// The assessment's coverage pairs.
fn coverage_pairs(a: &Assessment) -> Vec<&PairAssessment> {
    a.pairs
        .iter()
        .filter(|p| p.target == PairTarget::Coverage)
        .collect()
}

fn freq(f0: f64, load_nm: f64) -> f64 {
    f0 * (1.0 + 1e-5 * load_nm)
}

fn lateral() -> EnergyShares {
    EnergyShares {
        lateral: 1.0,
        axial: 0.0,
        torsional: 0.0,
    }
}

impl Analyzer for Fake {
    fn orders(&self) -> Vec<Order> {
        vec![
            Order {
                name: "mesh A 1×".into(),
                per_rev: 31.0,
            },
            Order {
                name: "input shaft 1×".into(),
                per_rev: 1.0,
            },
        ]
    }
    fn solve(
        &mut self,
        speed_rpm: f64,
        load_nm: f64,
        _n: usize,
    ) -> Result<ModalSnapshot, AnalyzerError> {
        self.probe.solves.fetch_add(1, Ordering::Relaxed);
        if self.probe.fail_solves.load(Ordering::Relaxed) {
            return Err(AnalyzerError::Solve {
                speed_rpm,
                load_nm,
                reason: "the eigen-solver did not converge".into(),
            });
        }
        let mode = |index: u32, f: f64, z: f64, whirl: Whirl, rigid: bool, over: bool| ModeInfo {
            index,
            frequency_hz: f,
            damped_frequency_hz: f * (1.0 - z * z).max(0.0).sqrt(),
            damping_ratio: z,
            log_dec: 0.0,
            overdamped: over,
            rigid_body: rigid,
            whirl,
            forward_fraction: 1.0,
            kind: ModeKind::Lateral,
            energy: lateral(),
        };
        let mut modes = vec![
            mode(0, 0.0, 0.0, Whirl::None, true, false),
            mode(1, 40.0, 1.0, Whirl::None, false, true),
        ];
        for (i, (f0, z, w)) in MODES.iter().enumerate() {
            modes.push(mode(i as u32 + 2, freq(*f0, load_nm), *z, *w, false, false));
        }
        Ok(ModalSnapshot {
            speed_rpm,
            load_nm,
            mesh_stiffness_n_per_m: vec![1e9 + load_nm],
            modes,
            verified: true,
        })
    }
    fn critical_speeds(
        &mut self,
        load_nm: f64,
        hi: f64,
        band_hz: f64,
        orders: &[Order],
    ) -> Result<Search, AnalyzerError> {
        self.probe.searches.fetch_add(1, Ordering::Relaxed);
        *self.probe.last_search_hi_rpm.lock().expect("lock") = hi;
        if self.probe.fail_searches.load(Ordering::Relaxed) {
            return Err(AnalyzerError::Search {
                load_nm,
                hi_rpm: hi,
                reason: "no convergence".into(),
            });
        }
        // As the model's search: complete up to the band, or to the highest mode.
        let covered_hz = self.probe.covered_hz.lock().expect("lock").min(band_hz);
        let mut out = Vec::new();
        for o in orders {
            for (i, (f0, z, w)) in MODES.iter().enumerate() {
                let f = freq(*f0, load_nm);
                let n = 60.0 * f / o.per_rev;
                if n <= hi && f <= covered_hz {
                    out.push(CriticalCrossing {
                        order: o.name.clone(),
                        mode_index: i as u32 + 2,
                        speed_rpm: n,
                        frequency_hz: f,
                        undamped_frequency_hz: f,
                        damping_ratio: *z,
                        amplification_factor: 1.0 / (2.0 * z),
                        whirl: *w,
                        kind: ModeKind::Lateral,
                        severity: crate::analysis::Severity::unknown(),
                    });
                }
            }
        }
        Ok(Search {
            criticals: out,
            covered_hz,
        })
    }
    fn required_margin_percent(&self, c: &CriticalCrossing, above: bool) -> f64 {
        api684(c.amplification_factor, above)
    }
    fn envelope_rpm(&self) -> (f64, f64) {
        (2000.0, 5500.0)
    }
    fn searcher(&self) -> Option<Box<dyn Analyzer>> {
        Some(Box::new(Fake {
            probe: self.probe.clone(),
        }))
    }
}

/// Critical speed of mode 2 on the mesh line at `load_nm`, rpm (≈ 3029).
fn nc(load_nm: f64) -> f64 {
    60.0 * freq(MODES[0].0, load_nm) / 31.0
}

fn engine_with(config: EngineConfig) -> (Engine, Probe) {
    let probe = Probe::default();
    let e = Engine::with_analyzer(
        Box::new(Fake {
            probe: probe.clone(),
        }),
        config,
    )
    .expect("engine");
    (e, probe)
}

pub(crate) fn engine() -> (Engine, Probe) {
    engine_with(EngineConfig::default())
}

fn pair(e: &Engine, order: usize, mode: u32) -> super::PairAssessment {
    e.assessment()
        .expect("assessment")
        .pairs
        .iter()
        .find(|p| p.order_index == order && p.mode_index() == Some(mode))
        .expect("pair")
        .clone()
}

#[test]
fn bad_samples_are_rejected_counted_and_never_used() {
    let (mut e, _) = engine();
    e.on_load(T0, 400.0);
    assert!(e.on_speed(T0, 2500.0).assessed);
    let bad = [
        (f64::NAN, Rejection::NaN),
        (f64::INFINITY, Rejection::Infinite),
        (f64::NEG_INFINITY, Rejection::Infinite),
        (-50.0, Rejection::Negative),
        (1e7, Rejection::Absurd),
    ];
    for (k, (v, why)) in bad.iter().enumerate() {
        let out = e.on_speed(T0 + (k as i64 + 1) * 20 * MS, *v);
        assert_eq!(out.rejected, Some(*why));
        assert!(!out.assessed && !out.solved);
    }
    assert_eq!(
        e.speed(),
        Some((T0, 2500.0)),
        "the latest valid sample is kept"
    );
    let c = e.counters();
    assert_eq!(c.rejected_speed(Rejection::NaN), 1);
    assert_eq!(c.rejected_speed(Rejection::Infinite), 2);
    assert_eq!(c.rejected_speed(Rejection::Negative), 1);
    assert_eq!(c.rejected_speed(Rejection::Absurd), 1);
    for v in [f64::NAN, -1.0, 2e6] {
        assert!(e.on_load(T0 + S, v).rejected.is_some());
    }
    assert_eq!(e.counters().rejected_load(Rejection::NaN), 1);
    assert_eq!(e.counters().rejected_load(Rejection::Negative), 1);
    assert_eq!(e.counters().rejected_load(Rejection::Absurd), 1);
    assert_eq!(e.load(), Some((T0, 400.0)));
    // Older than the last accepted: out of order.
    assert_eq!(
        e.on_speed(T0 - 10 * MS, 2500.0).rejected,
        Some(Rejection::OutOfOrder)
    );
    assert_eq!(e.counters().speed_samples, 1);
}

#[test]
fn a_1_khz_burst_gives_at_most_the_configured_solves_per_second_and_the_latest_wins() {
    let (mut e, probe) = engine(); // 20 solves/s, deadband 5 rpm
    e.on_load(T0, 400.0);
    let mut last_solved = None;
    // 1 kHz for 1 s, speed rising 10 rpm per sample: every sample is beyond the deadband.
    for k in 0..1000 {
        let (t, v) = (T0 + k * MS, 2000.0 + 10.0 * k as f64);
        if e.on_speed(t, v).solved {
            last_solved = Some((t, v));
        }
    }
    let solves = probe.solves.load(Ordering::Relaxed);
    assert_eq!(solves, 20, "1 s at 20 Hz");
    let (t, v) = last_solved.expect("solved");
    assert_eq!(e.modal().map(|m| m.speed_rpm), Some(v));
    assert_eq!(e.modal_stamp_ns(), t);
    assert_eq!(t, T0 + 950 * MS, "every 50 ms of stamp time");
    // Inside the deadband nothing is solved, however long.
    let before = probe.solves.load(Ordering::Relaxed);
    for k in 0..200 {
        e.on_speed(
            T0 + 2 * S + k * 20 * MS,
            v + if k % 2 == 0 { 4.0 } else { -4.0 },
        );
    }
    assert_eq!(probe.solves.load(Ordering::Relaxed), before);
    // A load move beyond its deadband (20 N·m) solves again.
    e.on_load(T0 + 7 * S, 430.0);
    assert_eq!(probe.solves.load(Ordering::Relaxed), before + 1);
}

#[test]
fn separation_margin_and_required_margin_at_the_operating_point() {
    let (mut e, _) = engine();
    e.on_load(T0, 400.0);
    e.on_speed(T0, 2500.0);
    let p = pair(&e, 0, 2);
    let f_order = 31.0 * 2500.0 / 60.0;
    // The resonance: the mode's damped frequency at its critical speed.
    let f_mode = freq(1565.0, 400.0);
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    assert!(rel(p.excitation_frequency_hz, f_order) < 1e-12);
    assert!(
        rel(
            p.frequency_separation_percent,
            (f_mode - f_order) / f_order * 100.0
        ) < 1e-12
    );
    let c = p.critical.as_ref().expect("critical");
    assert!(
        rel(c.speed_rpm, nc(400.0)) < 1e-12,
        "searched at the bucket centre 400"
    );
    assert!(
        rel(
            p.speed_margin_percent,
            (nc(400.0) - 2500.0) / 2500.0 * 100.0
        ) < 1e-12
    );
    // AF = 1/(2·0.012) = 41.7, above: min(26, 10 + 17(1 − 1/40.2)) = 26.
    assert_eq!(p.required_margin_percent, 26.0);
    // Margin 21.2 % < 26 → ERROR straight away (first assessment, no dwell).
    assert_eq!(p.level, Level::Error);
    // The well-damped mode 3 (ζ 0.25, AF 2 < 2.5) needs no API margin: the floor (3 %) applies.
    let p3 = pair(&e, 0, 3);
    assert_eq!(p3.required_margin_percent, 0.0);
    assert!(p3.speed_margin_percent > 4.5);
    assert_eq!(p3.level, Level::Ok);
    // Input 1× meets nothing in the window (its criticals lie near 94 000 rpm):
    // no pair; a pair is a critical speed, not a mode.
    let a = e.assessment().expect("a");
    assert!(a.pairs.iter().all(|p| p.order_index == 0), "{:?}", a.pairs);
    assert_eq!(a.pairs.len(), 2);
    assert!(a.pairs.iter().all(|p| p.uncovered.is_none()));
}

#[test]
fn critical_speeds_are_searched_once_per_load_bucket() {
    let (mut e, probe) = engine(); // buckets of 20 N·m
    e.on_load(T0, 402.0);
    for k in 0..3000 {
        e.on_speed(T0 + k * 20 * MS, 2500.0 + (k % 7) as f64);
        if k % 5 == 0 {
            e.on_load(T0 + k * 20 * MS, 402.0 + (k % 3) as f64 * 3.0);
        }
    }
    assert_eq!(
        probe.searches.load(Ordering::Relaxed),
        1,
        "a steady minute: one search"
    );
    e.on_load(T0 + 61 * S, 600.0);
    // A speed of the same stamp still uses the older load; the next one the new.
    e.on_speed(T0 + 61 * S, 2500.0);
    assert_eq!(probe.searches.load(Ordering::Relaxed), 1);
    e.on_speed(T0 + 61 * S + 20 * MS, 2500.0);
    assert_eq!(probe.searches.load(Ordering::Relaxed), 2);
    assert!((pair(&e, 0, 2).critical.expect("c").speed_rpm - nc(600.0)).abs() < 1e-9);
    e.on_load(T0 + 62 * S, 395.0);
    e.on_speed(T0 + 62 * S + 20 * MS, 2500.0);
    assert_eq!(
        probe.searches.load(Ordering::Relaxed),
        2,
        "back in the 400 bucket: cached"
    );
    assert_eq!(e.cached_loads_nm(), vec![400.0, 600.0]);
    // A speed far outside the window widens it: one more search.
    e.on_speed(T0 + 63 * S, 9000.0);
    assert_eq!(probe.searches.load(Ordering::Relaxed), 3);
    let w = e.assessment().expect("a").window_rpm;
    assert!(w.0 == 0.0 && w.1 >= 9000.0 * (1.0 + e.config().judged_margin_fraction()));
    // Noise around that speed stays inside the widened window.
    for k in 0..100 {
        e.on_speed(
            T0 + 64 * S + k * 20 * MS,
            9000.0 + if k % 2 == 0 { 30.0 } else { -30.0 },
        );
    }
    assert_eq!(probe.searches.load(Ordering::Relaxed), 3);
}

#[test]
fn trend_and_time_to_critical() {
    let (mut e, _) = engine();
    e.on_load(T0, 400.0);
    // 20 rpm/s towards the critical at ≈ 3030 rpm, 50 Hz.
    for k in 0..200 {
        e.on_speed(T0 + k * 20 * MS, 2000.0 + 20.0 * k as f64 * 0.02);
    }
    let a = e.assessment().expect("a");
    assert!((a.speed_trend_rpm_per_s - 20.0).abs() < 1e-6);
    let p = pair(&e, 0, 2);
    let n = a.speed_rpm;
    let expected = (nc(400.0) - n) / 20.0;
    assert!(
        (p.time_to_critical_s - expected).abs() < 1e-6 * expected,
        "{}",
        p.time_to_critical_s
    );
    // Going away from it (coasting down): +Inf.
    for k in 200..400 {
        e.on_speed(
            T0 + k * 20 * MS,
            2000.0 + 80.0 - 20.0 * (k - 200) as f64 * 0.02,
        );
    }
    assert!(e.assessment().expect("a").speed_trend_rpm_per_s < -19.9);
    assert_eq!(pair(&e, 0, 2).time_to_critical_s, f64::INFINITY);
}

/// Run-up at 20 rpm/s from 1700 rpm at 50 Hz: (stamp of each committed
/// change, new level) of (mesh, mode 2).
fn runup_transitions(e: &mut Engine, from_rpm: f64, rate: f64, seconds: i64) -> Vec<(i64, Level)> {
    let mut out = Vec::new();
    e.on_load(T0, 400.0);
    for k in 0..seconds * 50 {
        let t = T0 + k * 20 * MS;
        let step = e.on_speed(t, from_rpm + rate * k as f64 * 0.02);
        if step.alerts_changed {
            let p = pair(e, 0, 2);
            if p.changed {
                out.push((t - T0, p.level));
            }
        }
    }
    out
}

#[test]
fn run_up_goes_warn_then_error_after_the_dwell() {
    let (mut e, _) = engine(); // warn 1.5, error 1.0, dwell 0.5 s
    let changes = runup_transitions(&mut e, 1700.0, 20.0, 70);
    let n_c = nc(400.0);
    // Required above 26 %: WARN when N > N_c/1.39, ERROR when N > N_c/1.26.
    let t_warn = (n_c / 1.39 - 1700.0) / 20.0;
    let t_error = (n_c / 1.26 - 1700.0) / 20.0;
    assert_eq!(changes.len(), 2, "{changes:?}");
    let at = |t: f64| ((t / 0.02).ceil() * 0.02 * 1e9).round() as i64;
    assert_eq!(changes[0], (at(t_warn) + 500 * MS, Level::Warn));
    assert_eq!(changes[1], (at(t_error) + 500 * MS, Level::Error));
}

#[test]
fn coast_down_clears_with_hysteresis() {
    let (mut e, _) = engine();
    // Start at 2800 rpm (ERROR), coast down at 20 rpm/s.
    let changes = runup_transitions(&mut e, 2800.0, -20.0, 60);
    let n_c = nc(400.0);
    // Improving needs 1 point more: WARN at margin 27 %, OK at 40 %.
    let t_warn = (2800.0 - n_c / 1.27) / 20.0;
    let t_ok = (2800.0 - n_c / 1.40) / 20.0;
    let at = |t: f64| ((t / 0.02).ceil() * 0.02 * 1e9).round() as i64;
    assert_eq!(
        changes.first().map(|c| c.1),
        Some(Level::Error),
        "{changes:?}"
    );
    assert_eq!(changes[1], (at(t_warn) + 500 * MS, Level::Warn));
    assert_eq!(changes[2], (at(t_ok) + 500 * MS, Level::Ok));
    assert_eq!(changes.len(), 3);
}

#[test]
fn noisy_speed_at_a_threshold_does_not_chatter() {
    let (mut e, _) = engine();
    e.on_load(T0, 400.0);
    let n_warn = nc(400.0) / 1.39; // the WARN boundary
    let mut changes = 0;
    // ±8 rpm alternating noise around the boundary for 60 s (margin ±0.4 points).
    for k in 0..3000 {
        let v = n_warn + if k % 2 == 0 { 8.0 } else { -8.0 };
        let step = e.on_speed(T0 + k * 20 * MS, v);
        if step.alerts_changed && pair(&e, 0, 2).changed {
            changes += 1;
        }
    }
    // First assessment forces the raw level (counted), after that at most
    // one change: the dwell never completes on an alternating candidate.
    assert!(changes <= 2, "{changes}");
    assert_eq!(pair(&e, 0, 2).level, Level::Warn);
}

#[test]
fn stale_after_the_timeout_on_ticks_of_another_clock_and_back() {
    let (mut e, _) = engine(); // stale 2 s
    e.on_load(T0, 400.0);
    for k in 0..50 {
        e.on_speed(T0 + k * 20 * MS, 2500.0);
    }
    let last = T0 + 49 * 20 * MS;
    assert_eq!(pair(&e, 0, 2).level, Level::Error);
    // Ticks on a wall clock that has nothing to do with the stamps.
    let wall = 5 * S;
    let mut stale_at = None;
    for k in 0..40 {
        let step = e.on_tick(wall + k * 100 * MS);
        if step.alerts_changed {
            stale_at = Some(k);
            break;
        }
    }
    // First tick anchors; 2 s later (20 ticks) the timeout has passed.
    assert_eq!(stale_at, Some(20));
    assert!(e.is_stale());
    let a = e.assessment().expect("a");
    assert_eq!(a.stamp_ns, last + 2 * S, "stamped at the deadline");
    assert!(a.pairs.iter().all(|p| p.level == Level::Stale && p.changed));
    assert_eq!(pair(&e, 0, 2).previous_level, Level::Error);
    assert_eq!(e.counters().stale_events, 1);
    // Loads alone do not clear STALE; a valid speed does, at once.
    assert!(!e.on_load(last + 5 * S, 400.0).assessed);
    let step = e.on_speed(last + 5 * S, 2500.0);
    assert!(step.alerts_changed);
    assert!(!e.is_stale());
    assert_eq!(pair(&e, 0, 2).level, Level::Error);
    assert_eq!(pair(&e, 0, 2).previous_level, Level::Stale);
    assert_eq!(pair(&e, 0, 3).level, Level::Ok);
}

#[test]
fn a_bag_gap_goes_stale_at_once_without_ticks() {
    let (mut e, _) = engine();
    e.on_load(T0, 400.0);
    e.on_speed(T0, 2500.0);
    let step = e.expire();
    assert!(step.alerts_changed && e.is_stale());
    assert_eq!(e.assessment().expect("a").stamp_ns, T0 + 2 * S);
    assert!(!e.expire().alerts_changed, "once");
}

#[test]
fn a_failed_solve_keeps_the_last_good_modes_flagged() {
    let (mut e, probe) = engine();
    e.on_load(T0, 400.0);
    e.on_speed(T0, 2500.0);
    let good = e.modal().cloned().expect("modes");
    probe.fail_solves.store(true, Ordering::Relaxed);
    let step = e.on_speed(T0 + S, 2600.0);
    assert!(step.solved && step.assessed);
    assert!(!e.solve_ok());
    assert_eq!(e.modal(), Some(&good), "last good modes kept");
    assert_eq!(e.counters().solve_failures, 1);
    assert!(e
        .counters()
        .last_solve_error
        .as_deref()
        .is_some_and(|s| s.contains("2600.0 rpm") && s.contains("converge")));
    // Margins still follow the speed with the old modes.
    let p = pair(&e, 0, 2);
    assert!((p.speed_margin_percent - (nc(400.0) - 2600.0) / 26.0).abs() < 1e-9);
    assert!(e.counters().last_solve_error.is_some());
    // Recovery.
    probe.fail_solves.store(false, Ordering::Relaxed);
    assert!(e.on_speed(T0 + 2 * S, 2610.0).solved);
    assert!(e.solve_ok());
    assert_eq!(e.modal().map(|m| m.speed_rpm), Some(2610.0));
}

#[test]
fn order_filter_by_name() {
    let config = EngineConfig {
        orders: vec!["Mesh A 1x".into()],
        ..EngineConfig::default()
    };
    let (e, _) = engine_with(config);
    assert_eq!(e.orders().len(), 1);
    assert_eq!(e.orders()[0].name, "mesh A 1×");
    let bad = EngineConfig {
        orders: vec!["mesh Z 9x".into()],
        ..EngineConfig::default()
    };
    let err = Engine::with_analyzer(
        Box::new(Fake {
            probe: Probe::default(),
        }),
        bad,
    )
    .err()
    .expect("unknown order");
    assert!(matches!(err, EngineError::UnknownOrder { .. }));
    assert!(
        err.to_string().contains("mesh A 1×, input shaft 1×"),
        "{err}"
    );
}

#[test]
fn a_jump_back_in_time_resets_timers() {
    let (mut e, _) = engine();
    e.on_load(T0, 400.0);
    for k in 0..100 {
        e.on_speed(T0 + k * 20 * MS, 2500.0 + k as f64);
    }
    // Back by 2.08 s (> stale 2 s) from the last (T0 + 1.98 s): a time reset, accepted.
    let step = e.on_speed(T0 - 100 * MS, 2500.0);
    assert_eq!(step.rejected, None);
    assert_eq!(e.counters().time_resets, 1);
    assert!(step.assessed);
    assert_eq!(e.assessment().expect("a").speed_trend_rpm_per_s, 0.0);
}

#[test]
fn an_order_reaching_above_every_mode_of_the_model_is_warn_not_ok() {
    let (mut e, probe) = engine();
    // The model's highest mode is 1700 Hz: mode 3 (1866 Hz) does not exist, and mesh
    // 1× reaches 1700 Hz at 1700·60/31 = 3290 rpm / (1 + judged margin).
    *probe.covered_hz.lock().expect("lock") = 1700.0;
    e.on_load(T0, 400.0);
    e.on_speed(T0, 1500.0);
    let a = e.assessment().expect("a");
    assert!(
        a.pairs.iter().all(|p| p.uncovered.is_none()),
        "covered at 1500 rpm"
    );
    let margin = e.config().judged_margin_fraction();
    let reach = |n: f64| 31.0 * n * (1.0 + margin) / 60.0;
    assert!(reach(1500.0) < 1700.0);
    e.on_speed(T0 + S, 2600.0);
    assert!(reach(2600.0) > 1700.0);
    let a = e.assessment().expect("a");
    let coverage = coverage_pairs(a);
    assert_eq!(coverage.len(), 1, "{:?}", a.pairs);
    assert_eq!(coverage[0].order_index, 0);
    assert_eq!(coverage[0].level, Level::Warn, "at once, no dwell");
    assert!(matches!(
        coverage[0].uncovered,
        Some(Uncovered::AboveModel { covered_hz, .. }) if covered_hz == 1700.0
    ));
    // Input 1× reaches 2600·1.445/60 ≈ 63 Hz: covered.
    assert!(coverage.iter().all(|p| p.order_index != 1));
}

#[test]
fn a_speed_past_twice_the_trip_speed_is_warn_and_searched_no_higher() {
    let (mut e, probe) = engine(); // envelope top (trip) 5500 rpm
    let margin = e.config().judged_margin_fraction();
    let ceiling_hi = 1.1 * 2.0 * 5500.0 * (1.0 + margin);
    e.on_load(T0, 400.0);
    e.on_speed(T0, 2500.0);
    let a = e.assessment().expect("a");
    assert!(a.pairs.iter().all(|p| p.uncovered.is_none()));
    // A glitch of 90 000 rpm (below max_speed_rpm): searched to the ceiling only.
    e.on_speed(T0 + 100 * S, 90_000.0);
    let hi = *probe.last_search_hi_rpm.lock().expect("lock");
    assert!(hi <= ceiling_hi * (1.0 + 1e-12), "searched to {hi} rpm");
    let a = e.assessment().expect("a");
    let coverage = coverage_pairs(a);
    // Mesh 1× reaches 31 × 90 000 × (1 + m) / 60 Hz, past the band the ceiling's
    // search examined (mesh 1× at its window): WARN. Input 1× reaches only a 31st of
    // that, below the band: still covered.
    assert_eq!(coverage.len(), 1, "{:?}", a.pairs);
    assert_eq!(coverage[0].order_index, 0);
    assert_eq!(coverage[0].level, Level::Warn);
    assert!(matches!(
        coverage[0].uncovered,
        Some(Uncovered::AboveModel { covered_hz, .. }) if covered_hz < 31.0 * ceiling_hi / 60.0 * 1.000001
    ));
    assert!(a.worst_level >= Level::Warn);
    // Faster still: the search made for the ceiling stands, no new one.
    let searches = probe.searches.load(Ordering::Relaxed);
    e.on_speed(T0 + 200 * S, 99_000.0);
    assert_eq!(probe.searches.load(Ordering::Relaxed), searches);
    // Back within the envelope: judged as before, with no coverage pair.
    e.on_speed(T0 + 300 * S, 2500.0);
    let a = e.assessment().expect("a");
    assert!(
        a.pairs.iter().all(|p| p.uncovered.is_none()),
        "{:?}",
        a.pairs
    );
}

#[test]
fn a_failed_search_makes_every_order_warn_with_the_reason() {
    let (mut e, probe) = engine();
    probe.fail_searches.store(true, Ordering::Relaxed);
    e.on_load(T0, 400.0);
    e.on_speed(T0, 2500.0);
    let a = e.assessment().expect("a");
    assert_eq!(a.pairs.len(), 2, "one coverage pair per order");
    for p in &a.pairs {
        assert_eq!(p.target, PairTarget::Coverage);
        assert_eq!(p.level, Level::Warn);
        assert!(matches!(p.uncovered, Some(Uncovered::SearchFailed(_))));
    }
    assert!(!a.criticals_ok);
    assert_eq!(e.counters().critical_search_failures, 1);
}

#[test]
fn standstill_and_crawl_speeds_search_once() {
    let (mut e, probe) = engine();
    e.on_load(T0, 400.0);
    for k in 0..2000 {
        let v = match k % 4 {
            0 => 0.0,
            1 => 0.5,
            2 => 1.0,
            _ => 0.2,
        };
        let step = e.on_speed(T0 + k * MS, v);
        assert!(step.assessed);
    }
    assert_eq!(probe.searches.load(Ordering::Relaxed), 1);
    let a = e.assessment().expect("a");
    assert!(
        a.pairs.iter().all(|p| p.level == Level::Ok),
        "{:?}",
        a.pairs
    );
}

#[test]
fn a_load_jumping_between_many_buckets_searches_at_the_bounded_rate() {
    let (mut e, probe) = engine(); // min_search_interval_s 0.5, buckets 20 N·m
    e.on_speed(T0, 2500.0);
    // 10 s at 100 Hz, every sample a different load bucket (0…980 N·m).
    for k in 0..1000 {
        let t = T0 + 10 * MS + k * 10 * MS;
        e.on_load(t, (k * 37 % 50) as f64 * 20.0);
        e.on_speed(t + 5 * MS, 2500.0);
    }
    let searches = probe.searches.load(Ordering::Relaxed);
    assert!(searches <= 21, "{searches} searches in 10 s");
    assert!(
        e.counters().searches_deferred >= 500,
        "{}",
        e.counters().searches_deferred
    );
    // A load nothing was searched near is not judged OK.
    let a = e.assessment().expect("a");
    if !a.criticals_ok && a.pairs.iter().all(|p| p.critical.is_none()) {
        assert!(a.pairs.iter().all(|p| p.level == Level::Warn));
    }
}

/// One input event of the in-place property test.
#[derive(Clone, Debug)]
enum Event {
    Speed(f64),
    Load(f64),
    Tick,
    BadSpeed,
}

impl Event {
    /// The event handed to `e` at stamp `t`.
    fn apply(&self, e: &mut Engine, t: i64) -> StepOutput {
        match self {
            Event::Speed(v) => e.on_speed(t, *v),
            Event::Load(v) => e.on_load(t, *v),
            Event::Tick => e.on_tick(t),
            Event::BadSpeed => e.on_speed(t, f64::NAN),
        }
    }
}

fn event() -> impl proptest::strategy::Strategy<Value = (i64, Event)> {
    use proptest::prelude::*;
    let speed = prop_oneof![
        // Plateaus and standstill (where the in-place update carries the load),
        // crawl, the envelope and past it, and the band where coverage flips.
        Just(0.0),
        Just(1.0),
        Just(2500.0),
        0.0..5.0f64,
        0.0..7000.0f64,
        2900.0..3200.0f64,
    ];
    let event = prop_oneof![
        6 => speed.prop_map(Event::Speed),
        2 => prop_oneof![Just(400.0), Just(410.0), 0.0..1000.0f64].prop_map(Event::Load),
        1 => Just(Event::Tick),
        1 => Just(Event::BadSpeed),
    ];
    // Steps from 1 ms up to past the stale timeout, and now and then back in time.
    let dt_ms = prop_oneof![8 => 1i64..200, 1 => 200i64..6000, 1 => -3000i64..0];
    (dt_ms, event)
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(96))]

    /// Updating the pairs in place when the layout is unchanged gives exactly what
    /// rebuilding them on every sample gives: the same outputs, assessments (levels
    /// and every number) and counters after every call, whatever the input pattern.
    #[test]
    fn pairs_updated_in_place_equal_pairs_rebuilt(
        covered_hz in proptest::prop_oneof![proptest::strategy::Just(f64::INFINITY), 1500.0..2000.0f64],
        events in proptest::collection::vec(event(), 1..400),
    ) {
        let (mut fast, fast_probe) = engine();
        let (mut plain, plain_probe) = engine();
        plain.rebuild_pairs_always();
        *fast_probe.covered_hz.lock().expect("lock") = covered_hz;
        *plain_probe.covered_hz.lock().expect("lock") = covered_hz;
        let mut t = T0;
        for (dt_ms, ev) in &events {
            t += dt_ms * MS;
            let call = |e: &mut Engine| ev.apply(e, t);
            let a = call(&mut fast);
            let b = call(&mut plain);
            proptest::prop_assert_eq!(a, b, "{:?}", ev);
            // Debug text compares every number exactly (shortest round-trip form) and
            // NaN equal to NaN, which `==` on the structs does not.
            proptest::prop_assert_eq!(
                format!("{:?}", fast.assessment()),
                format!("{:?}", plain.assessment()),
                "{:?}",
                ev
            );
            proptest::prop_assert_eq!(fast.counters(), plain.counters());
            proptest::prop_assert_eq!(fast.alerts_stamp_ns(), plain.alerts_stamp_ns());
        }
        proptest::prop_assert_eq!(plain.reused_assessments(), 0);
    }
}

/// The property above is not vacuous: on a plateau every assessment after the first
/// of a layout is an in-place update.
#[test]
fn a_plateau_updates_its_pairs_in_place() {
    let (mut e, _) = engine();
    e.on_load(T0, 400.0);
    for k in 0..100 {
        e.on_speed(T0 + MS + k * 10 * MS, 2500.0);
    }
    assert_eq!(e.reused_assessments(), 99);
}

/// A detached engine whose every search is run (with its searcher) and handed back
/// before the next input: the inline engine's path.
fn run_requested(e: &mut Engine, searcher: &mut dyn Analyzer, out: StepOutput) -> StepOutput {
    let Some(request) = e.take_search_request() else {
        return out;
    };
    assert!(out.search_requested && !out.assessed, "{out:?}");
    let done = e.complete_search(SearchResult {
        id: request.id,
        result: request.run(searcher),
    });
    StepOutput {
        searched: done.searched,
        assessed: done.assessed,
        alerts_changed: done.alerts_changed,
        search_requested: false,
        ..out
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

    /// Detached searches that end before the next input give exactly what inline
    /// searches give: the same outputs (the held sample's, once its search is in),
    /// assessments, counters and alert stamps after every input, whatever the input
    /// pattern — which is what makes the live node's levels the replay's.
    #[test]
    fn detached_searches_ending_before_the_next_input_equal_inline_ones(
        interval_s in proptest::prop_oneof![proptest::strategy::Just(0.0), proptest::strategy::Just(0.5)],
        events in proptest::collection::vec(event(), 1..300),
    ) {
        let config = EngineConfig { min_search_interval_s: interval_s, ..EngineConfig::default() };
        let (mut inline, _) = engine_with(config.clone());
        let (mut detached, _) = engine_with(config);
        let mut searcher = detached.detach_searches().expect("the fake has a searcher");
        let mut t = T0;
        let mut requested = 0;
        for (dt_ms, ev) in &events {
            t += dt_ms * MS;
            let call = |e: &mut Engine| ev.apply(e, t);
            let a = call(&mut inline);
            let first = call(&mut detached);
            requested += usize::from(first.search_requested);
            let b = run_requested(&mut detached, &mut *searcher, first);
            proptest::prop_assert!(!detached.is_holding());
            proptest::prop_assert_eq!(a, b, "{:?}", ev);
            proptest::prop_assert_eq!(
                format!("{:?}", inline.assessment()),
                format!("{:?}", detached.assessment()),
                "{:?}",
                ev
            );
            proptest::prop_assert_eq!(inline.counters(), detached.counters());
            proptest::prop_assert_eq!(inline.alerts_stamp_ns(), detached.alerts_stamp_ns());
            proptest::prop_assert_eq!(inline.cached_loads_nm(), detached.cached_loads_nm());
        }
        proptest::prop_assert_eq!(requested as u64, detached.counters().critical_searches);
    }
}

/// Detached: a sample whose search has not ended when the next input comes is judged
/// then, by what the cache has, and says so; with no neighbouring load cached it is a
/// coverage WARN, never OK. One search runs at a time; its result then serves the
/// samples after it.
#[test]
fn a_sample_judged_before_its_search_ends_says_so_and_is_never_ok() {
    let (mut e, probe) = engine();
    let mut searcher = e.detach_searches().expect("searcher");
    assert!(e.detach_searches().is_none(), "detached once");
    e.on_load(T0, 400.0);
    // The first speed sample asks for the 400 N·m search and waits for it.
    let out = e.on_speed(T0 + MS, 2500.0);
    assert!(
        out.search_requested && !out.assessed && e.is_holding(),
        "{out:?}"
    );
    assert!(e.assessment().is_none());
    let request = e.take_search_request().expect("request");
    assert_eq!(request.load_nm, 400.0);
    assert_eq!(e.search_in_flight_load_nm(), Some(400.0));
    assert!(e.take_search_request().is_none(), "handed out once");
    // The next sample comes first: the held one is judged now, not covered, pending.
    let released = e.release_held();
    assert!(released.assessed && released.alerts_changed, "{released:?}");
    let a = e.assessment().expect("the held sample's assessment");
    assert_eq!(a.stamp_ns, T0 + MS);
    assert!(a.search_pending && !a.criticals_ok && a.criticals_load_nm.is_none());
    assert!(!a.pairs.is_empty());
    for p in &a.pairs {
        assert_eq!(p.level, Level::Warn, "{p:?}");
        assert!(matches!(p.uncovered, Some(Uncovered::Pending { load_nm }) if load_nm == 400.0));
    }
    // That next sample: still pending, and no second request while one runs.
    let out = e.on_speed(T0 + 2 * MS, 2500.0);
    assert!(out.assessed && !out.search_requested, "{out:?}");
    assert!(e.assessment().expect("a").search_pending);
    assert!(e.take_search_request().is_none());
    assert_eq!(e.counters().held_released_early, 1);
    // The result arrives: cached, nothing held, the next sample judged by it.
    assert_eq!(
        probe.searches.load(Ordering::Relaxed),
        0,
        "nothing searched inline"
    );
    let done = e.complete_search(SearchResult {
        id: request.id,
        result: request.run(&mut *searcher),
    });
    assert!(done.searched && !done.assessed, "{done:?}");
    assert_eq!(e.search_in_flight_load_nm(), None);
    e.on_speed(T0 + 3 * MS, 2500.0);
    let a = e.assessment().expect("a");
    assert!(!a.search_pending && a.criticals_ok);
    assert_eq!(a.criticals_load_nm, Some(400.0));
    assert!(a.pairs.iter().any(|p| p.critical.is_some()));
    // A result answering no request is counted and ignored.
    let stray = e.complete_search(SearchResult {
        id: 99,
        result: request.run(&mut *searcher),
    });
    assert_eq!(stray, StepOutput::default());
    assert_eq!(e.counters().stray_search_results, 1);
    // A load one bucket away: its search is asked for; released early, the sample is
    // judged by the neighbour's critical speeds and says which load they are of.
    e.on_load(T0 + S, 420.0);
    let out = e.on_speed(T0 + S + MS, 2500.0);
    assert!(out.search_requested, "{out:?}");
    let next = e.take_search_request().expect("request");
    assert_eq!(next.load_nm, 420.0);
    e.on_speed(T0 + S + 2 * MS, 2500.0);
    let a = e.assessment().expect("a");
    assert_eq!(a.stamp_ns, T0 + S + 2 * MS);
    assert!(a.search_pending && !a.criticals_ok);
    assert_eq!(a.criticals_load_nm, Some(400.0));
    assert!(a
        .pairs
        .iter()
        .filter(|p| p.critical.is_some())
        .all(|p| p.from_load_nm == Some(400.0)));
    assert_eq!(e.counters().held_released_early, 2);
}

/// Detached: a tick that would make the speed STALE while a sample waits judges the
/// sample first; STALE follows at the next tick, stamped at the same deadline.
#[test]
fn a_held_sample_is_judged_before_stale() {
    let (mut e, _) = engine();
    let _searcher = e.detach_searches().expect("searcher");
    e.on_load(T0, 400.0);
    assert!(e.on_speed(T0 + MS, 2500.0).search_requested);
    assert!(e.on_tick(T0 + MS).eq(&StepOutput::default()));
    let out = e.on_tick(T0 + 5 * S);
    assert!(out.assessed && !e.is_stale(), "{out:?}");
    assert_eq!(e.assessment().expect("a").stamp_ns, T0 + MS);
    e.on_tick(T0 + 6 * S);
    assert!(e.is_stale());
    assert_eq!(e.alerts_stamp_ns(), T0 + MS + 2 * S);
}

#[test]
fn planned_searches_are_the_searches_the_engine_then_asks_for() {
    let (mut e, probe) = engine();
    // Noise within 0.75 of a bucket width (default: the 20 N·m load deadband) of a
    // bucket's centre stays in that bucket, as the engine judges it.
    let loads = [400.0, 412.0, 388.0, 1000.0, 1013.0, f64::NAN, -3.0, 5000.0];
    assert_eq!(
        e.planned_searches(&loads, 8)
            .iter()
            .map(|r| r.load_nm)
            .collect::<Vec<_>>(),
        vec![400.0, 1000.0, 5000.0]
    );
    e.prewarm(&[400.0]);
    let planned = e.planned_searches(&loads, 8);
    assert_eq!(
        planned.iter().map(|r| r.load_nm).collect::<Vec<_>>(),
        vec![1000.0, 5000.0],
        "one per bucket judged in, in order, bad loads left out"
    );
    assert_eq!(e.planned_searches(&loads, 1).len(), 1, "at most the limit");
    let mut t = T0;
    for r in &planned {
        let before = probe.searches.load(Ordering::Relaxed);
        e.on_load(t, r.load_nm);
        // A load counts from the next speed sample stamped after it.
        e.on_speed(t + MS, 2500.0);
        // Past min_search_interval_s, so the engine searches at once.
        t += 60 * S;
        assert_eq!(probe.searches.load(Ordering::Relaxed), before + 1);
        assert_eq!(*probe.last_search_hi_rpm.lock().expect("lock"), r.hi_rpm);
        assert_eq!(r.orders, e_orders(&e));
    }
    assert!(e.planned_searches(&loads, 8).is_empty(), "all cached now");
}

fn e_orders(e: &Engine) -> Vec<Order> {
    e.orders().to_vec()
}

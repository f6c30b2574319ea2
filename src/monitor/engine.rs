//! The monitor engine: samples in, assessments and alert states out.
//!
//! Pure and deterministic: no I/O, no clocks, no threads. The same sequence
//! of calls gives the same results, which is what makes the offline replay
//! of a bag agree with the live node.
//!
//! Per call:
//! - **Input checks**: NaN, ±Inf, negative and absurd (> max) values are
//!   rejected and counted by reason; so are samples stamped before the last
//!   accepted one of the same input (a jump back by more than the stale
//!   timeout is a time reset instead: trend, dwell timers and the rate limit
//!   start over, as after a bag loop).
//! - **Recompute policy**: the modes are solved when speed or load moved
//!   beyond its deadband since the last good solve, at most
//!   `max_recompute_rate_hz` in stamp time; a sample inside the rate limit is
//!   not queued — the next sample after it solves at the latest operating
//!   point. A failed solve keeps the last good modes, flagged `solve_ok = false`.
//! - **Critical speeds** for the current load come from
//!   [`Analyzer::critical_speeds`] over a window that always covers the
//!   envelope (widened by `critical_window_fraction`) and
//!   the current speed ± that fraction; results are cached per load bucket
//!   (`round(load / load_deadband)`, searched at the bucket's centre load so the
//!   result does not depend on which sample entered the bucket first; the
//!   current bucket is kept while the load stays within 0.75 of a bucket
//!   width of its centre, so noise at a bucket edge does not flip-flop).
//! - **Margins** per (order, mode in band): frequency separation, the
//!   critical speed attributed to the mode (nearest frequency), speed margin
//!   (N_c − N)/N, the API 684 required margin (upper formula for a critical
//!   above the speed, lower below), time to critical at the speed trend.
//! - **Alerts**: one [`AlertMachine`] per pair, evaluated on every valid
//!   speed sample (a load sample updates the load and may trigger a solve;
//!   the next speed sample assesses with it). STALE when no valid speed came for
//!   `stale_timeout_s`, detected on ticks and stamped at the deadline.
//!
//! Ticks: their clock (the node's) need not be the stamps' (header stamps
//! of a replayed bag). The engine measures the time since the last valid
//! speed sample in tick time from the first tick after it, so STALE works
//! with either; ticks decide nothing else (dwell is judged on samples only),
//! so live and replay agree while data flows.

use std::collections::BTreeMap;

use thiserror::Error;

use super::alert::{AlertMachine, Thresholds};
use super::analyzer::{Analyzer, CriticalSpeed, ModalSnapshot, Order};
use super::config::EngineConfig;
use super::trend::Trend;
use crate::msgs::{LEVEL_OK, LEVEL_STALE};

/// Why an engine cannot be built.
#[derive(Debug, Error, PartialEq)]
pub enum EngineError {
    /// A name in `orders` is not an order of the model.
    #[error(
        "parameter 'orders': '{name}' is not an excitation order of the model (known: {known})"
    )]
    UnknownOrder {
        /// The name given.
        name: String,
        /// The model's orders.
        known: String,
    },
    /// A setting is out of range.
    #[error("engine setting '{key}': {reason}")]
    Setting {
        /// Which.
        key: &'static str,
        /// Why.
        reason: String,
    },
}

/// Why a sample was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rejection {
    /// NaN.
    NaN,
    /// ±Inf.
    Infinite,
    /// Below zero.
    Negative,
    /// Above the configured maximum.
    Absurd,
    /// Stamped before the last accepted sample.
    OutOfOrder,
}

impl Rejection {
    /// Key suffix in diagnostics.
    pub fn as_str(self) -> &'static str {
        match self {
            Rejection::NaN => "nan",
            Rejection::Infinite => "infinite",
            Rejection::Negative => "negative",
            Rejection::Absurd => "absurd",
            Rejection::OutOfOrder => "out_of_order",
        }
    }

    /// All, in diagnostics order.
    pub const ALL: [Rejection; 5] = [
        Rejection::NaN,
        Rejection::Infinite,
        Rejection::Negative,
        Rejection::Absurd,
        Rejection::OutOfOrder,
    ];

    fn index(self) -> usize {
        self as usize
    }
}

/// Counters for diagnostics.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Counters {
    /// Accepted speed samples.
    pub speed_samples: u64,
    /// Accepted load samples.
    pub load_samples: u64,
    /// Rejected speed samples by [`Rejection`] (index = `Rejection as usize`).
    pub rejected_speed: [u64; 5],
    /// Rejected load samples by reason.
    pub rejected_load: [u64; 5],
    /// Modal solves attempted.
    pub solves: u64,
    /// Failed solves.
    pub solve_failures: u64,
    /// Last solve error.
    pub last_solve_error: Option<String>,
    /// Critical-speed searches run.
    pub critical_searches: u64,
    /// Failed searches.
    pub critical_search_failures: u64,
    /// Last search error.
    pub last_critical_error: Option<String>,
    /// Stamp time jumped back by more than the stale timeout.
    pub time_resets: u64,
    /// Times the speed went STALE.
    pub stale_events: u64,
}

impl Counters {
    /// Rejected speed samples of one reason.
    pub fn rejected_speed(&self, r: Rejection) -> u64 {
        self.rejected_speed[r.index()]
    }
    /// Rejected load samples of one reason.
    pub fn rejected_load(&self, r: Rejection) -> u64 {
        self.rejected_load[r.index()]
    }
}

/// One (order, mode) pair at the operating point.
#[derive(Clone, Debug, PartialEq)]
pub struct PairAssessment {
    /// Position of the order in [`Engine::orders`].
    pub order_index: usize,
    /// Order name.
    pub order: String,
    /// Order frequency at the current speed, Hz.
    pub excitation_frequency_hz: f64,
    /// Mode index in the modal snapshot.
    pub mode_index: u32,
    /// Hz.
    pub mode_frequency_hz: f64,
    /// (f_mode − f_order)/f_order·100; +Inf at standstill.
    pub frequency_separation_percent: f64,
    /// The critical speed attributed to this mode, if one is in the window.
    pub critical: Option<CriticalSpeed>,
    /// (N_c − N)/N·100, NaN without a critical speed.
    pub speed_margin_percent: f64,
    /// API 684 required margin (before the floor), %; NaN without a critical.
    pub required_margin_percent: f64,
    /// Damping ratio of the mode now.
    pub damping_ratio: f64,
    /// Whirl of the mode now.
    pub whirl: String,
    /// Kind of the mode now.
    pub kind: String,
    /// At the speed trend; +Inf when not heading for the critical, s.
    pub time_to_critical_s: f64,
    /// Committed alert level.
    pub level: u8,
    /// Level before the last change.
    pub previous_level: u8,
    /// The level changed in the last call.
    pub changed: bool,
}

/// Everything assessed at the latest operating point.
#[derive(Clone, Debug, PartialEq)]
pub struct Assessment {
    /// Stamp of the sample assessed (or of the STALE deadline).
    pub stamp_ns: i64,
    /// Speed, rpm.
    pub speed_rpm: f64,
    /// Load, N·m.
    pub load_nm: f64,
    /// Speed trend, rpm/s.
    pub speed_trend_rpm_per_s: f64,
    /// The pairs, by order then mode index.
    pub pairs: Vec<PairAssessment>,
    /// Worst level.
    pub worst_level: u8,
    /// Speed window the critical speeds were searched in, rpm.
    pub window_rpm: (f64, f64),
    /// False when the critical-speed search for this load failed (an older
    /// load's result or none is used).
    pub criticals_ok: bool,
    /// The speed input is STALE.
    pub stale: bool,
}

/// What a call did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepOutput {
    /// The sample was rejected.
    pub rejected: Option<Rejection>,
    /// A modal solve was attempted (see [`Engine::solve_ok`]).
    pub solved: bool,
    /// A critical-speed search ran.
    pub searched: bool,
    /// A new assessment exists.
    pub assessed: bool,
    /// Some pair's alert level changed (or this is the first assessment).
    pub alerts_changed: bool,
}

#[derive(Clone, Debug)]
struct CacheEntry {
    bucket: i64,
    window: (f64, f64),
    result: Result<Vec<CriticalSpeed>, String>,
    used: u64,
}

/// The engine. See the module docs.
pub struct Engine {
    analyzer: Box<dyn Analyzer>,
    config: EngineConfig,
    orders: Vec<Order>,
    thresholds: Thresholds,
    dwell_ns: i64,
    stale_ns: i64,
    solve_interval_ns: i64,
    speed: Option<(i64, f64)>,
    load: Option<(i64, f64)>,
    load_before: Option<(i64, f64)>,
    counters: Counters,
    modal: Option<ModalSnapshot>,
    modal_stamp_ns: i64,
    solve_ok: bool,
    last_solve_attempt_ns: Option<i64>,
    cache: Vec<CacheEntry>,
    cache_clock: u64,
    current_bucket: Option<i64>,
    trend: Trend,
    machines: BTreeMap<(usize, u32), AlertMachine>,
    assessment: Option<Assessment>,
    stale: bool,
    tick_anchor: Option<(i64, i64)>,
    alerts_stamp_ns: i64,
}

fn normalize_order_name(s: &str) -> String {
    s.to_lowercase()
        .replace('×', "x")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

fn check_validity(value: f64, max: f64) -> Result<(), Rejection> {
    if value.is_nan() {
        Err(Rejection::NaN)
    } else if value.is_infinite() {
        Err(Rejection::Infinite)
    } else if value < 0.0 {
        Err(Rejection::Negative)
    } else if value > max {
        Err(Rejection::Absurd)
    } else {
        Ok(())
    }
}

fn secs_to_ns(s: f64) -> i64 {
    (s * 1e9).round() as i64
}

impl Engine {
    /// The engine over any [`Analyzer`] (tests use synthetic ones).
    pub fn with_analyzer(
        analyzer: Box<dyn Analyzer>,
        config: EngineConfig,
    ) -> Result<Engine, EngineError> {
        let positive = |key: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(EngineError::Setting {
                    key,
                    reason: format!("must be finite and > 0, got {v}"),
                })
            }
        };
        let non_negative = |key: &'static str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(EngineError::Setting {
                    key,
                    reason: format!("must be finite and >= 0, got {v}"),
                })
            }
        };
        positive("max_recompute_rate_hz", config.max_recompute_rate_hz)?;
        positive("stale_timeout_s", config.stale_timeout_s)?;
        positive("max_speed_rpm", config.max_speed_rpm)?;
        positive("max_load_nm", config.max_load_nm)?;
        non_negative("speed_deadband_rpm", config.speed_deadband_rpm)?;
        non_negative("load_deadband_nm", config.load_deadband_nm)?;
        non_negative("min_dwell_s", config.min_dwell_s)?;
        non_negative("hysteresis_percent", config.hysteresis_percent)?;
        non_negative(
            "required_margin_floor_percent",
            config.required_margin_floor_percent,
        )?;
        positive("critical_window_fraction", config.critical_window_fraction)?;
        let all = analyzer.orders();
        let orders = if config.orders.is_empty() {
            all
        } else {
            let mut chosen = Vec::new();
            for name in &config.orders {
                let wanted = normalize_order_name(name);
                match all.iter().find(|o| normalize_order_name(&o.name) == wanted) {
                    Some(o) => chosen.push(o.clone()),
                    None => {
                        return Err(EngineError::UnknownOrder {
                            name: name.clone(),
                            known: all
                                .iter()
                                .map(|o| o.name.as_str())
                                .collect::<Vec<_>>()
                                .join(", "),
                        })
                    }
                }
            }
            chosen
        };
        let thresholds = Thresholds {
            warn_factor: config.warn_margin_factor,
            error_factor: config.error_margin_factor,
            hysteresis_percent: config.hysteresis_percent,
            floor_percent: config.required_margin_floor_percent,
        };
        Ok(Engine {
            analyzer,
            dwell_ns: secs_to_ns(config.min_dwell_s),
            stale_ns: secs_to_ns(config.stale_timeout_s),
            solve_interval_ns: secs_to_ns(1.0 / config.max_recompute_rate_hz),
            trend: Trend::new(config.trend_window_s),
            config,
            orders,
            thresholds,
            speed: None,
            load: None,
            load_before: None,
            counters: Counters::default(),
            modal: None,
            modal_stamp_ns: 0,
            solve_ok: true,
            last_solve_attempt_ns: None,
            cache: Vec::new(),
            cache_clock: 0,
            current_bucket: None,
            machines: BTreeMap::new(),
            assessment: None,
            stale: false,
            tick_anchor: None,
            alerts_stamp_ns: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &EngineConfig {
        &self.config
    }
    /// The watched orders.
    pub fn orders(&self) -> &[Order] {
        &self.orders
    }
    /// Counters.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }
    /// The last good modes.
    pub fn modal(&self) -> Option<&ModalSnapshot> {
        self.modal.as_ref()
    }
    /// Stamp of the sample that triggered the last solve attempt.
    pub fn modal_stamp_ns(&self) -> i64 {
        self.modal_stamp_ns
    }
    /// Whether the last solve attempt succeeded.
    pub fn solve_ok(&self) -> bool {
        self.solve_ok
    }
    /// The latest assessment (whole alert state included).
    pub fn assessment(&self) -> Option<&Assessment> {
        self.assessment.as_ref()
    }
    /// Stamp of the last alert change.
    pub fn alerts_stamp_ns(&self) -> i64 {
        self.alerts_stamp_ns
    }
    /// Speed input STALE.
    pub fn is_stale(&self) -> bool {
        self.stale
    }
    /// The analyzer's thresholds.
    pub fn thresholds(&self) -> &Thresholds {
        &self.thresholds
    }
    /// Latest valid speed `(stamp_ns, rpm)`.
    pub fn speed(&self) -> Option<(i64, f64)> {
        self.speed
    }
    /// Latest valid load `(stamp_ns, N·m)`.
    pub fn load(&self) -> Option<(i64, f64)> {
        self.load
    }
    /// The analyzer's envelope, rpm.
    pub fn envelope_rpm(&self) -> (f64, f64) {
        self.analyzer.envelope_rpm()
    }
    /// The analyzer's rated load, N·m.
    pub fn rated_load_nm(&self) -> Option<f64> {
        self.analyzer.rated_load_nm()
    }
    /// Load buckets in the critical-speed cache.
    pub fn cached_loads_nm(&self) -> Vec<f64> {
        self.cache
            .iter()
            .map(|e| self.bucket_load(e.bucket))
            .collect()
    }

    /// Runs the critical-speed search for these loads now (at `speed_rpm`'s
    /// window), so a later load step finds them cached. Results are the
    /// same as on demand: the search runs at the bucket centre either way.
    pub fn prewarm(&mut self, loads_nm: &[f64], speed_rpm: f64) {
        let current = self.current_bucket;
        for &l in loads_nm {
            if l.is_finite() && l >= 0.0 {
                self.current_bucket = None;
                let _ = self.criticals_for(l, speed_rpm);
            }
        }
        // Prewarming must not change which bucket the next sample picks.
        self.current_bucket = current;
    }

    /// A speed sample.
    pub fn on_speed(&mut self, stamp_ns: i64, speed_rpm: f64) -> StepOutput {
        if let Err(r) = check_validity(speed_rpm, self.config.max_speed_rpm) {
            self.counters.rejected_speed[r.index()] += 1;
            return StepOutput {
                rejected: Some(r),
                ..StepOutput::default()
            };
        }
        if let Some((last, _)) = self.speed {
            if stamp_ns < last {
                if last - stamp_ns > self.stale_ns {
                    self.time_reset();
                } else {
                    self.counters.rejected_speed[Rejection::OutOfOrder.index()] += 1;
                    return StepOutput {
                        rejected: Some(Rejection::OutOfOrder),
                        ..StepOutput::default()
                    };
                }
            }
        }
        self.counters.speed_samples += 1;
        self.speed = Some((stamp_ns, speed_rpm));
        self.tick_anchor = None;
        self.trend.push(stamp_ns, speed_rpm);
        self.step(stamp_ns)
    }

    /// A load sample.
    pub fn on_load(&mut self, stamp_ns: i64, load_nm: f64) -> StepOutput {
        if let Err(r) = check_validity(load_nm, self.config.max_load_nm) {
            self.counters.rejected_load[r.index()] += 1;
            return StepOutput {
                rejected: Some(r),
                ..StepOutput::default()
            };
        }
        if let Some((last, _)) = self.load {
            if stamp_ns < last && last - stamp_ns <= self.stale_ns {
                self.counters.rejected_load[Rejection::OutOfOrder.index()] += 1;
                return StepOutput {
                    rejected: Some(Rejection::OutOfOrder),
                    ..StepOutput::default()
                };
            }
        }
        self.counters.load_samples += 1;
        self.load_before = self.load;
        self.load = Some((stamp_ns, load_nm));
        // A load may trigger a solve but assesses nothing: alert machines
        // advance on speed samples only, so the order in which a speed and a
        // load of the same stamp arrive cannot change a decision.
        let Some((_, speed_rpm)) = self.speed else {
            return StepOutput::default();
        };
        if self.stale {
            return StepOutput::default();
        }
        StepOutput {
            solved: self.maybe_solve(stamp_ns, speed_rpm, load_nm),
            ..StepOutput::default()
        }
    }

    /// A periodic tick at `now_ns` of the tick clock: STALE detection only.
    pub fn on_tick(&mut self, now_ns: i64) -> StepOutput {
        let Some((last_ns, _)) = self.speed else {
            return StepOutput::default();
        };
        if self.stale {
            return StepOutput::default();
        }
        let (anchor_tick, anchor_stamp) = *self.tick_anchor.get_or_insert((now_ns, last_ns));
        let estimated_ns = anchor_stamp.saturating_add(now_ns.saturating_sub(anchor_tick));
        if estimated_ns.saturating_sub(last_ns) < self.stale_ns {
            return StepOutput::default();
        }
        self.go_stale(last_ns.saturating_add(self.stale_ns))
    }

    fn time_reset(&mut self) {
        self.counters.time_resets += 1;
        self.trend.clear();
        self.last_solve_attempt_ns = None;
        // Keep the load value; its stamp no longer orders anything.
        self.load = self.load.map(|(_, l)| (i64::MIN, l));
        self.load_before = None;
        for m in self.machines.values_mut() {
            m.clear_pending();
        }
    }

    fn go_stale(&mut self, deadline_ns: i64) -> StepOutput {
        self.stale = true;
        self.counters.stale_events += 1;
        self.alerts_stamp_ns = deadline_ns;
        let mut changed_any = false;
        if let Some(a) = self.assessment.as_mut() {
            a.stamp_ns = deadline_ns;
            a.stale = true;
            for p in &mut a.pairs {
                let m = self
                    .machines
                    .entry((p.order_index, p.mode_index))
                    .or_insert_with(|| AlertMachine::new(LEVEL_OK));
                p.changed = m.force(LEVEL_STALE, deadline_ns);
                p.previous_level = m.previous_level();
                p.level = m.level();
                changed_any |= p.changed;
            }
            a.worst_level = LEVEL_STALE;
        }
        StepOutput {
            assessed: false,
            alerts_changed: changed_any,
            ..StepOutput::default()
        }
    }

    /// The load a speed sample at `stamp_ns` is assessed with: the latest
    /// load stamped strictly before it. A load of the same stamp counts from
    /// the next speed sample on, whichever of the two arrived first, so the
    /// live node (arrival order of two topics is not fixed) and the replay
    /// (bag order) agree. When no load is older (clocks disagree) the latest.
    fn load_for(&self, stamp_ns: i64) -> Option<f64> {
        match (self.load, self.load_before) {
            (Some((t, l)), _) if t < stamp_ns => Some(l),
            (Some(_), Some((t, l))) if t < stamp_ns => Some(l),
            (Some((_, l)), _) => Some(l),
            (None, _) => None,
        }
    }

    fn step(&mut self, stamp_ns: i64) -> StepOutput {
        let (Some((_, speed_rpm)), Some(load_nm)) = (self.speed, self.load_for(stamp_ns)) else {
            return StepOutput::default();
        };
        let solved = self.maybe_solve(stamp_ns, speed_rpm, load_nm);
        if self.modal.is_none() {
            return StepOutput {
                solved,
                ..StepOutput::default()
            };
        }
        let (searched, alerts_changed) = self.assess(stamp_ns, speed_rpm, load_nm);
        StepOutput {
            rejected: None,
            solved,
            searched,
            assessed: true,
            alerts_changed,
        }
    }

    fn maybe_solve(&mut self, stamp_ns: i64, speed_rpm: f64, load_nm: f64) -> bool {
        let moved = match &self.modal {
            None => true,
            Some(m) => {
                (speed_rpm - m.speed_rpm).abs() > self.config.speed_deadband_rpm
                    || (load_nm - m.load_nm).abs() > self.config.load_deadband_nm
            }
        };
        if !moved {
            return false;
        }
        if let Some(t) = self.last_solve_attempt_ns {
            if stamp_ns.saturating_sub(t) < self.solve_interval_ns {
                return false;
            }
        }
        self.last_solve_attempt_ns = Some(stamp_ns);
        self.counters.solves += 1;
        self.modal_stamp_ns = stamp_ns;
        match self.analyzer.solve(speed_rpm, load_nm, self.config.modes) {
            Ok(snapshot) => {
                self.modal = Some(snapshot);
                self.solve_ok = true;
            }
            Err(e) => {
                self.counters.solve_failures += 1;
                self.counters.last_solve_error =
                    Some(format!("at {speed_rpm:.1} rpm, {load_nm:.1} N·m: {e}"));
                self.solve_ok = false;
            }
        }
        true
    }

    fn bucket_width_nm(&self) -> f64 {
        self.config
            .critical_bucket_nm
            .unwrap_or(self.config.load_deadband_nm)
    }

    fn bucket_of(&self, load_nm: f64) -> i64 {
        let width = self.bucket_width_nm();
        if width > 0.0 {
            (load_nm / width).round() as i64
        } else {
            // No width: every distinct load is its own bucket (bit pattern).
            load_nm.to_bits() as i64
        }
    }

    fn bucket_load(&self, bucket: i64) -> f64 {
        let width = self.bucket_width_nm();
        if width > 0.0 {
            bucket as f64 * width
        } else {
            f64::from_bits(bucket as u64)
        }
    }

    /// The critical speeds for `load_nm` covering `speed_rpm`; (result, searched now, window).
    fn criticals_for(
        &mut self,
        load_nm: f64,
        speed_rpm: f64,
    ) -> (Vec<CriticalSpeed>, bool, bool, (f64, f64)) {
        let w = self.config.critical_window_fraction;
        let need = (speed_rpm * (1.0 - w), speed_rpm * (1.0 + w));
        // Hysteresis: stay in the current bucket while the load is within
        // 0.75 of a bucket width of its centre, so noise at a bucket edge
        // does not alternate between two searches.
        let bucket = match self.current_bucket {
            Some(b)
                if self.bucket_width_nm() > 0.0
                    && (load_nm - self.bucket_load(b)).abs() <= 0.75 * self.bucket_width_nm() =>
            {
                b
            }
            _ => self.bucket_of(load_nm),
        };
        self.current_bucket = Some(bucket);
        self.cache_clock += 1;
        let clock = self.cache_clock;
        if let Some(e) = self
            .cache
            .iter_mut()
            .find(|e| e.bucket == bucket && e.window.0 <= need.0 && e.window.1 >= need.1)
        {
            e.used = clock;
            let window = e.window;
            return match &e.result {
                Ok(c) => (c.clone(), false, true, window),
                Err(_) => {
                    let (c, _) = self.fallback_criticals(bucket);
                    (c, false, false, window)
                }
            };
        }
        let (env_lo, env_hi) = self.analyzer.envelope_rpm();
        // 10 % of slack beyond the envelope and the need, so speed noise at
        // the envelope's edge or around a point outside it does not re-search.
        let slack = 0.1 * speed_rpm;
        let mut window = (
            (0.9 * env_lo * (1.0 - w)).min(need.0 - slack).max(1.0),
            (1.1 * env_hi * (1.0 + w)).max(need.1 + slack),
        );
        if let Some(old) = self.cache.iter().find(|e| e.bucket == bucket) {
            window = (window.0.min(old.window.0), window.1.max(old.window.1));
        }
        let centre = self.bucket_load(bucket);
        self.counters.critical_searches += 1;
        let result = self.analyzer.critical_speeds(
            centre,
            window.0,
            window.1,
            &self.orders,
            self.config.modes,
        );
        if let Err(e) = &result {
            self.counters.critical_search_failures += 1;
            self.counters.last_critical_error = Some(format!(
                "at {centre:.1} N·m over {:.0}–{:.0} rpm: {e}",
                window.0, window.1
            ));
        }
        self.cache.retain(|e| e.bucket != bucket);
        self.cache.push(CacheEntry {
            bucket,
            window,
            result: result.clone(),
            used: clock,
        });
        let capacity = self.config.critical_cache_entries.max(1);
        while self.cache.len() > capacity {
            if let Some(i) = self
                .cache
                .iter()
                .enumerate()
                .min_by_key(|(_, e)| e.used)
                .map(|(i, _)| i)
            {
                self.cache.remove(i);
            }
        }
        match result {
            Ok(c) => (c, true, true, window),
            Err(_) => {
                let (c, _) = self.fallback_criticals(bucket);
                (c, true, false, window)
            }
        }
    }

    /// The successful search of the nearest load bucket, if any.
    fn fallback_criticals(&self, bucket: i64) -> (Vec<CriticalSpeed>, bool) {
        self.cache
            .iter()
            .filter_map(|e| {
                e.result
                    .as_ref()
                    .ok()
                    .map(|c| (e.bucket.abs_diff(bucket), c))
            })
            .min_by_key(|(d, _)| *d)
            .map(|(_, c)| (c.clone(), true))
            .unwrap_or_default()
    }

    fn assess(&mut self, stamp_ns: i64, speed_rpm: f64, load_nm: f64) -> (bool, bool) {
        let (criticals, searched, criticals_ok, window) = self.criticals_for(load_nm, speed_rpm);
        let trend = self.trend.rpm_per_s();
        let Some(modal) = self.modal.as_ref() else {
            return (searched, false);
        };
        let band: Vec<_> = modal.modes.iter().filter(|m| m.in_band()).collect();
        let first = self.assessment.is_none();
        let recovering = self.stale;
        self.stale = false;
        let mut pairs = Vec::with_capacity(band.len() * self.orders.len());
        let mut changed_any = first;
        let tol = self.config.mode_match_tolerance;
        for (oi, order) in self.orders.iter().enumerate() {
            let f_order = order.frequency_hz(speed_rpm);
            // Attribute each critical of this order to the band mode of nearest
            // frequency (a different whirl counts as far); per mode keep the
            // critical nearest to the current speed.
            let mut attributed: BTreeMap<u32, &CriticalSpeed> = BTreeMap::new();
            for c in criticals.iter().filter(|c| c.order == order.name) {
                let best = band
                    .iter()
                    .map(|m| {
                        let f = c.undamped_frequency_hz;
                        let mut d = (m.frequency_hz - f).abs() / f.abs().max(1e-9);
                        let directional = |w: &str| w == "forward" || w == "backward";
                        if directional(&m.whirl) && directional(&c.whirl) && m.whirl != c.whirl {
                            d += 1.0;
                        }
                        (d, m.index)
                    })
                    .filter(|(d, _)| *d <= tol)
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                if let Some((_, idx)) = best {
                    let closer = attributed.get(&idx).is_none_or(|old| {
                        (c.speed_rpm - speed_rpm).abs() < (old.speed_rpm - speed_rpm).abs()
                    });
                    if closer {
                        attributed.insert(idx, c);
                    }
                }
            }
            for m in &band {
                let critical = attributed.get(&m.index).map(|c| (*c).clone());
                let (margin, required, ttc) = match &critical {
                    Some(c) if speed_rpm >= 1.0 => {
                        let margin = (c.speed_rpm - speed_rpm) / speed_rpm * 100.0;
                        let above = c.speed_rpm > speed_rpm;
                        let required = self.analyzer.required_margin_percent(c, above);
                        let heading = trend.abs() > self.config.trend_deadband_rpm_per_s
                            && (c.speed_rpm - speed_rpm).signum() == trend.signum();
                        let ttc = if heading {
                            (c.speed_rpm - speed_rpm) / trend
                        } else {
                            f64::INFINITY
                        };
                        (margin, required, ttc)
                    }
                    _ => (f64::NAN, f64::NAN, f64::INFINITY),
                };
                let margin_abs = (!margin.is_nan()).then_some(margin.abs());
                let key = (oi, m.index);
                let machine = self
                    .machines
                    .entry(key)
                    .or_insert_with(|| AlertMachine::new(LEVEL_OK));
                // The first assessment and the one after STALE take the level
                // as it is now: there is no committed level to dwell from.
                let changed = if first || recovering {
                    let raw = self.thresholds.raw_level(margin_abs, required);
                    machine.force(raw, stamp_ns)
                } else {
                    machine.update(
                        stamp_ns,
                        margin_abs,
                        required,
                        &self.thresholds,
                        self.dwell_ns,
                    )
                };
                changed_any |= changed;
                pairs.push(PairAssessment {
                    order_index: oi,
                    order: order.name.clone(),
                    excitation_frequency_hz: f_order,
                    mode_index: m.index,
                    mode_frequency_hz: m.frequency_hz,
                    frequency_separation_percent: if f_order > 0.0 {
                        (m.frequency_hz - f_order) / f_order * 100.0
                    } else {
                        f64::INFINITY
                    },
                    critical,
                    speed_margin_percent: margin,
                    required_margin_percent: required,
                    damping_ratio: m.damping_ratio,
                    whirl: m.whirl.clone(),
                    kind: m.kind.clone(),
                    time_to_critical_s: ttc,
                    level: machine.level(),
                    previous_level: machine.previous_level(),
                    changed,
                });
            }
        }
        // Pairs whose mode left the band are forgotten.
        let present: std::collections::BTreeSet<(usize, u32)> = pairs
            .iter()
            .map(|p| (p.order_index, p.mode_index))
            .collect();
        self.machines.retain(|k, _| present.contains(k));
        if changed_any {
            self.alerts_stamp_ns = stamp_ns;
        }
        let worst_level = pairs.iter().map(|p| p.level).max().unwrap_or(LEVEL_OK);
        self.assessment = Some(Assessment {
            stamp_ns,
            speed_rpm,
            load_nm,
            speed_trend_rpm_per_s: trend,
            pairs,
            worst_level,
            window_rpm: window,
            criticals_ok,
            stale: false,
        });
        (searched, changed_any)
    }
}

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
//!   timeout is a time reset instead: trend, dwell timers and the rate limits
//!   start over, as after a bag loop).
//! - **Modal state**: the lowest `modes` modes are solved when speed or load moved
//!   beyond its deadband since the last good solve, at most
//!   `max_recompute_rate_hz` in stamp time (latest wins). A failed solve keeps the
//!   last good modes, flagged `solve_ok = false`. The modal state is reported; no
//!   verdict depends on it.
//! - **Critical speeds** for the current load come from
//!   [`Analyzer::critical_speeds`] over [0, hi] with hi = max(envelope top, speed) ×
//!   (1 + m), m the judged margin ([`EngineConfig::judged_margin_fraction`]: beyond
//!   m no critical can make a pair other than OK), and **every mode any watched
//!   order reaches below hi** (the band is max f_order(hi), whatever `modes` says).
//!   Results are cached per load bucket (searched at the bucket's centre load; the
//!   current bucket is kept while the load stays within 0.75 bucket of its centre).
//!   A new search starts at most every `min_search_interval_s` of stamp time; in
//!   between, the nearest cached bucket within one bucket width stands in.
//! - **Detached searches** ([`Engine::detach_searches`], the live node): a search is
//!   not run inside the call but handed out as a [`SearchRequest`], one at a time, for
//!   the shell to run on another thread with the searcher it was given. The sample that
//!   asked for it is *held*: judged when the result comes back
//!   ([`Engine::complete_search`]) — exactly as the inline engine judges it, so a
//!   search that ends before the next input sample changes nothing — or, when the next
//!   input comes first, judged then with what the cache has ([`Engine::release_held`]:
//!   the neighbour bucket's critical speeds, or a coverage WARN), and every
//!   assessment made while the search runs says so ([`Assessment::search_pending`]).
//! - **Pairs**: one per (watched order, critical speed of that order in the
//!   window), keyed by the order and the mode index at the critical speed (as
//!   `critical-speeds` lists it). Margin (N_c − N)/N, required margin by API
//!   684/617 (the above- or below-speed formula), alert machine per pair.
//! - **Coverage**: when an order's frequencies within the judged window around the
//!   speed reach above the modes the search examined (the model has none there), the
//!   search failed, or no search for this load exists yet, the order gets a
//!   *coverage* pair at WARN with the reason. Never OK where nothing was looked at.
//! - **Alerts** are evaluated on every valid speed sample (a load sample updates
//!   the load and may trigger a solve; the next speed sample assesses with it).
//!   STALE when no valid speed came for `stale_timeout_s`, detected on ticks and
//!   stamped at the deadline.
//! - **Memory** is set by the model and the configuration, not by the input: the
//!   speed trend holds at most [`super::trend::MAX_SAMPLES`] samples, the cache at
//!   most `critical_cache_entries` searches, and there is one alert machine per
//!   (order, mode, meeting) the model's searches have produced; no sample is kept
//!   beyond the trend window (the `engine` fuzz target and the soak hold this).
//!
//! Ticks: their clock (the node's) need not be the stamps' (header stamps of a
//! replayed bag). The engine measures the time since the last valid speed sample in
//! tick time from the first tick after it, so STALE works with either; ticks decide
//! nothing else.

use std::collections::BTreeMap;
use std::sync::Arc;

use thiserror::Error;

use super::alert::{AlertMachine, Thresholds};
use super::analyzer::{Analyzer, AnalyzerError, CriticalCrossing, ModalSnapshot, Order, Search};
use super::config::{ConfigError, EngineConfig};
use super::system::SystemAnalyzer;
use super::trend::Trend;
use super::Level;
use crate::analysis::Severity;
use crate::fem::System;
use crate::modal::{ModeKind, Whirl};

/// Why an engine cannot be built.
#[derive(Debug, Error, Clone, PartialEq)]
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
    #[error(transparent)]
    Config(#[from] ConfigError),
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
    /// Searches put off by `min_search_interval_s`, or (detached mode) because
    /// another search was running.
    pub searches_deferred: u64,
    /// Detached mode: samples held for their search and judged before it ended (by
    /// the next input), with a neighbour's critical speeds or a coverage WARN.
    pub held_released_early: u64,
    /// Detached mode: search results that answered no request in flight (ignored).
    pub stray_search_results: u64,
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
    /// Rejected samples of either input.
    pub fn rejected_total(&self) -> u64 {
        self.rejected_speed.iter().chain(&self.rejected_load).sum()
    }
}

/// What a pair watches.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum PairTarget {
    /// A critical speed of the order: the mode index at the critical speed and, when
    /// the order line meets that mode more than once in the window, which meeting.
    Critical { mode_index: u32, occurrence: u32 },
    /// The order's coverage: WARN whenever the analysis cannot vouch for it.
    Coverage,
}

/// Why an order is not covered.
#[derive(Clone, Debug, PartialEq)]
pub enum Uncovered {
    /// The order reaches above every mode examined (`covered_hz`): the model has none
    /// above, or the speed is past the search ceiling (twice the trip speed).
    AboveModel { reach_hz: f64, covered_hz: f64 },
    /// The critical-speed search for this load failed.
    SearchFailed(String),
    /// No search for this load yet (deferred by `min_search_interval_s`).
    Pending { load_nm: f64 },
}

impl std::fmt::Display for Uncovered {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Uncovered::AboveModel {
                reach_hz,
                covered_hz,
            } => write!(
                f,
                "not covered: the order reaches {reach_hz:.0} Hz within the judged window, above the modes examined (every mode up to {covered_hz:.0} Hz: the model's highest, or the search's band for a speed above twice the trip speed)"
            ),
            Uncovered::SearchFailed(e) => write!(f, "not covered: critical-speed search failed: {e}"),
            Uncovered::Pending { load_nm } => write!(
                f,
                "not covered: critical speeds at {load_nm:.0} N·m not searched yet"
            ),
        }
    }
}

/// One (order, target) pair at the operating point.
#[derive(Clone, Debug, PartialEq)]
pub struct PairAssessment {
    /// Position of the order in [`Engine::orders`].
    pub order_index: usize,
    /// Order name.
    pub order: String,
    pub target: PairTarget,
    /// Order frequency at the current speed, Hz.
    pub excitation_frequency_hz: f64,
    /// The critical speed (None for a coverage pair).
    pub critical: Option<CriticalCrossing>,
    /// (f_resonance − f_order)/f_order·100 with f_resonance the mode's damped
    /// frequency at the critical speed; +Inf at standstill; NaN for coverage.
    pub frequency_separation_percent: f64,
    /// (N_c − N)/N·100; NaN for coverage or at standstill.
    pub speed_margin_percent: f64,
    /// API 684/617 required margin (before the floor), %; NaN for coverage.
    pub required_margin_percent: f64,
    /// At the speed trend; +Inf when not heading for the critical, s.
    pub time_to_critical_s: f64,
    /// Why the order is not covered (coverage pairs).
    pub uncovered: Option<Uncovered>,
    /// The critical speeds come from a neighbouring load bucket (the search for this
    /// one is deferred).
    pub from_load_nm: Option<f64>,
    /// Committed alert level.
    pub level: Level,
    /// Level before the last change.
    pub previous_level: Level,
    /// The level changed in the last call.
    pub changed: bool,
}

impl PairAssessment {
    /// Mode index of the pair's critical (None for coverage).
    pub fn mode_index(&self) -> Option<u32> {
        match self.target {
            PairTarget::Critical { mode_index, .. } => Some(mode_index),
            PairTarget::Coverage => None,
        }
    }
    /// Damping ratio of the critical's mode (NaN for coverage).
    pub fn damping_ratio(&self) -> f64 {
        self.critical.as_ref().map_or(f64::NAN, |c| c.damping_ratio)
    }
    /// Whirl of the critical's mode.
    pub fn whirl(&self) -> Whirl {
        self.critical.as_ref().map_or(Whirl::None, |c| c.whirl)
    }
    /// Kind of the critical's mode.
    pub fn kind(&self) -> Option<ModeKind> {
        self.critical.as_ref().map(|c| c.kind)
    }
    /// Severity of the critical (None for coverage).
    pub fn severity(&self) -> Option<&Severity> {
        self.critical.as_ref().map(|c| &c.severity)
    }
    /// The crossing is judged not excited by its order: reported, never alerted.
    pub fn not_excited(&self) -> bool {
        self.severity().is_some_and(Severity::not_excited)
    }
    /// |margin| as the alert machine judges it: none for a crossing its order does not
    /// excite (a pair without a critical speed to fear), none when undefined.
    pub fn judged_margin_abs(&self) -> Option<f64> {
        (!self.not_excited() && !self.speed_margin_percent.is_nan())
            .then_some(self.speed_margin_percent.abs())
    }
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
    /// The pairs, by order, then critical speed (mode index), coverage last.
    pub pairs: Vec<PairAssessment>,
    /// Worst level.
    pub worst_level: Level,
    /// Speed window the critical speeds were searched in, rpm.
    pub window_rpm: (f64, f64),
    /// Frequency up to which the search examined every mode, Hz.
    pub covered_hz: f64,
    /// False when the critical speeds of this load are not its own (failed,
    /// deferred, or from a neighbouring bucket).
    pub criticals_ok: bool,
    /// Load the critical speeds judged here were searched at (a bucket's centre: this
    /// load's, or a neighbour's standing in), N·m; None when no search judged it
    /// (pending with no neighbour, or failed).
    pub criticals_load_nm: Option<f64>,
    /// The search for this load has not ended (running in detached mode, or put off
    /// by `min_search_interval_s`): the pairs are judged by a neighbouring load's
    /// critical speeds or are coverage WARNs.
    pub search_pending: bool,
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
    /// A critical-speed search ran (inline), or its result was taken in (detached).
    pub searched: bool,
    /// Detached mode: the sample asked for a search and is held until it ends
    /// ([`Engine::take_search_request`] has the request).
    pub search_requested: bool,
    /// A new assessment exists.
    pub assessed: bool,
    /// Some pair's alert level changed (or this is the first assessment).
    pub alerts_changed: bool,
}

/// A search with its critical speeds listed per watched order. Shared (`Arc`) by the
/// cache and the assessments judged by it, so a sample judged by a cached search
/// copies none of it.
#[derive(Debug)]
struct IndexedSearch {
    search: Search,
    /// For each watched order (position in [`Engine::orders`]), the positions of its
    /// critical speeds in `search.criticals`, in the search's order.
    by_order: Vec<Vec<usize>>,
}

impl IndexedSearch {
    fn new(search: Search, orders: &[Order]) -> IndexedSearch {
        let by_order = orders
            .iter()
            .map(|o| {
                (search.criticals.iter().enumerate())
                    .filter(|(_, c)| c.order == o.name)
                    .map(|(i, _)| i)
                    .collect()
            })
            .collect();
        IndexedSearch { search, by_order }
    }
}

#[derive(Clone, Debug)]
struct CacheEntry {
    bucket: i64,
    /// Upper end of the searched window, rpm (it starts at 0).
    hi_rpm: f64,
    result: Result<Arc<IndexedSearch>, AnalyzerError>,
    used: u64,
}

/// The critical speeds one assessment judges by.
struct Criticals {
    search: Result<Arc<IndexedSearch>, Uncovered>,
    hi_rpm: f64,
    /// From a neighbouring bucket: its centre load.
    from_load_nm: Option<f64>,
    /// Centre load of the bucket whose search this is (None without a search).
    load_nm: Option<f64>,
}

/// What [`Engine::criticals_for`] found.
enum Lookup {
    /// Judge by these.
    Judge(Criticals),
    /// Detached mode: a search was requested; the sample waits for it.
    Requested,
}

/// A critical-speed search handed out by a detached engine ([`Engine::detach_searches`]):
/// what [`Analyzer::critical_speeds`] is to be called with. The inline engine runs the
/// same request itself ([`SearchRequest::run`]), so both give the same result.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchRequest {
    /// Sequence number (from 1), echoed by [`SearchResult::id`].
    pub id: u64,
    /// The load searched at (the centre of the sample's load bucket), N·m.
    pub load_nm: f64,
    /// Upper end of the speed window [0, hi], rpm.
    pub hi_rpm: f64,
    /// Every mode up to this damped frequency is examined, Hz.
    pub band_hz: f64,
    /// The watched orders.
    pub orders: Vec<Order>,
}

impl SearchRequest {
    /// The search, on `analyzer`.
    pub fn run(&self, analyzer: &mut dyn Analyzer) -> Result<Search, AnalyzerError> {
        analyzer.critical_speeds(self.load_nm, self.hi_rpm, self.band_hz, &self.orders)
    }
}

/// A finished [`SearchRequest`], handed back with [`Engine::complete_search`].
#[derive(Clone, Debug, PartialEq)]
pub struct SearchResult {
    /// The request's [`SearchRequest::id`].
    pub id: u64,
    /// What [`SearchRequest::run`] returned.
    pub result: Result<Search, AnalyzerError>,
}

/// The search a detached engine waits for.
#[derive(Clone, Copy, Debug)]
struct InFlight {
    id: u64,
    bucket: i64,
    hi_rpm: f64,
}

/// A speed sample waiting for its search: judged when the search ends or when the
/// next input comes, whichever first.
#[derive(Clone, Copy, Debug)]
struct Held {
    stamp_ns: i64,
    speed_rpm: f64,
    load_nm: f64,
}

/// Detached-search state (see the module docs).
#[derive(Default)]
struct Detached {
    next_id: u64,
    in_flight: Option<InFlight>,
    /// The request not yet taken by the shell.
    outbox: Option<SearchRequest>,
    held: Option<Held>,
}

/// Times in ns of stamp time.
struct Timing {
    dwell_ns: i64,
    stale_ns: i64,
    solve_interval_ns: i64,
    search_interval_ns: i64,
}

/// The latest accepted inputs.
#[derive(Default)]
struct Inputs {
    speed: Option<(i64, f64)>,
    load: Option<(i64, f64)>,
    load_before: Option<(i64, f64)>,
    /// (tick time, stamp) at the first tick after the last speed sample.
    tick_anchor: Option<(i64, i64)>,
}

/// The reported modes.
struct Modes {
    snapshot: Option<ModalSnapshot>,
    stamp_ns: i64,
    ok: bool,
    last_attempt_ns: Option<i64>,
}

/// The critical-speed cache.
#[derive(Default)]
struct Cache {
    entries: Vec<CacheEntry>,
    clock: u64,
    current_bucket: Option<i64>,
    last_search_ns: Option<i64>,
}

/// What the pairs of the last assessment were built from. A sample judged by the
/// same search, window and stand-in load, whose orders need the same coverage pairs,
/// has the same list of pairs: they are updated in place (numbers, then levels)
/// instead of rebuilt, which is what keeps a plateau or standstill cheap.
struct Layout {
    search: Arc<IndexedSearch>,
    hi_rpm: f64,
    from_load_nm: Option<f64>,
    /// Per watched order: it has an "above the model" coverage pair.
    above_model: Vec<bool>,
}

/// The alert state.
#[derive(Default)]
struct Alerts {
    machines: BTreeMap<(usize, PairTarget), AlertMachine>,
    assessment: Option<Assessment>,
    layout: Option<Layout>,
    stale: bool,
    stamp_ns: i64,
}

/// The engine. See the module docs.
pub struct Engine {
    analyzer: Box<dyn Analyzer>,
    config: EngineConfig,
    orders: Vec<Order>,
    thresholds: Thresholds,
    timing: Timing,
    inputs: Inputs,
    trend: Trend,
    modes: Modes,
    cache: Cache,
    alerts: Alerts,
    counters: Counters,
    reuse: PairReuse,
    /// Some in detached mode.
    detached: Option<Detached>,
}

/// The in-place update of the pairs (see [`Layout`]).
struct PairReuse {
    /// Update the pairs in place when the layout allows (off only in the tests that
    /// prove it gives what rebuilding gives).
    enabled: bool,
    /// Assessments whose pairs were updated in place.
    assessments: u64,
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
    /// The engine over the real physics of `system`.
    pub fn new(system: System, config: EngineConfig) -> Result<Engine, EngineError> {
        let analyzer = SystemAnalyzer::new(system).with_severity(config.severity.clone());
        Engine::with_analyzer(Box::new(analyzer), config)
    }

    /// The engine over any [`Analyzer`] (tests use synthetic ones).
    pub fn with_analyzer(
        analyzer: Box<dyn Analyzer>,
        config: EngineConfig,
    ) -> Result<Engine, EngineError> {
        config.validate()?;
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
            timing: Timing {
                dwell_ns: secs_to_ns(config.min_dwell_s),
                stale_ns: secs_to_ns(config.stale_timeout_s),
                solve_interval_ns: secs_to_ns(1.0 / config.max_recompute_rate_hz),
                search_interval_ns: secs_to_ns(config.min_search_interval_s),
            },
            trend: Trend::new(config.trend_window_s),
            config,
            orders,
            thresholds,
            inputs: Inputs::default(),
            modes: Modes {
                snapshot: None,
                stamp_ns: 0,
                ok: true,
                last_attempt_ns: None,
            },
            cache: Cache::default(),
            alerts: Alerts::default(),
            counters: Counters::default(),
            reuse: PairReuse {
                enabled: true,
                assessments: 0,
            },
            detached: None,
        })
    }

    /// Rebuild every pair on every sample instead of updating them in place (the
    /// plain path the in-place update is tested against).
    #[cfg(test)]
    pub(crate) fn rebuild_pairs_always(&mut self) {
        self.reuse.enabled = false;
    }

    /// Assessments whose pairs were updated in place rather than rebuilt.
    #[cfg(test)]
    pub(crate) fn reused_assessments(&self) -> u64 {
        self.reuse.assessments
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
        self.modes.snapshot.as_ref()
    }
    /// Stamp of the sample that triggered the last solve attempt.
    pub fn modal_stamp_ns(&self) -> i64 {
        self.modes.stamp_ns
    }
    /// Whether the last solve attempt succeeded.
    pub fn solve_ok(&self) -> bool {
        self.modes.ok
    }
    /// The latest assessment (whole alert state included).
    pub fn assessment(&self) -> Option<&Assessment> {
        self.alerts.assessment.as_ref()
    }
    /// Stamp of the last alert change.
    pub fn alerts_stamp_ns(&self) -> i64 {
        self.alerts.stamp_ns
    }
    /// Speed input STALE.
    pub fn is_stale(&self) -> bool {
        self.alerts.stale
    }
    /// The thresholds.
    pub fn thresholds(&self) -> &Thresholds {
        &self.thresholds
    }
    /// Latest valid speed `(stamp_ns, rpm)`.
    pub fn speed(&self) -> Option<(i64, f64)> {
        self.inputs.speed
    }
    /// Latest valid load `(stamp_ns, N·m)`.
    pub fn load(&self) -> Option<(i64, f64)> {
        self.inputs.load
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
            .entries
            .iter()
            .map(|e| self.bucket_load(e.bucket))
            .collect()
    }

    /// Runs the critical-speed search for these loads now, so a later load step
    /// finds them cached. Results are the same as on demand (the search runs at the
    /// bucket centre either way); the search interval is not charged.
    pub fn prewarm(&mut self, loads_nm: &[f64]) {
        let current = self.cache.current_bucket;
        let last = self.cache.last_search_ns;
        let (_, top) = self.analyzer.envelope_rpm();
        for &l in loads_nm {
            if l.is_finite() && l >= 0.0 {
                let bucket = self.bucket_of(l);
                if !self.cache.entries.iter().any(|e| e.bucket == bucket) {
                    self.search(bucket, self.search_hi_rpm(top));
                }
            }
        }
        // Prewarming must not change which bucket the next sample picks, nor when the
        // next search may run.
        self.cache.current_bucket = current;
        self.cache.last_search_ns = last;
    }

    /// The searches [`Engine::prewarm`] would run for these loads, for a shell to run
    /// ahead of time on a [`Engine::ahead_searcher`] while the samples before them are
    /// processed (the offline replay knows a bag's loads before it plays them, given
    /// here in order): one per load bucket the engine will judge them in (its bucket
    /// hysteresis followed from the current bucket) without a cached search, in order
    /// of first appearance, at most `limit`. The engine still asks its analyzer for
    /// each of them when a sample needs it, as without; an analyzer handed the result
    /// ahead answers with it, so the outputs are the same ([`Analyzer::critical_speeds`]
    /// depends on its arguments only).
    pub fn planned_searches(&self, loads_nm: &[f64], limit: usize) -> Vec<SearchRequest> {
        let (_, top) = self.analyzer.envelope_rpm();
        let hi_rpm = self.search_hi_rpm(top);
        let mut current = self.cache.current_bucket;
        let mut buckets: Vec<i64> = Vec::new();
        for &l in loads_nm {
            if buckets.len() >= limit {
                break;
            }
            if !(l.is_finite() && l >= 0.0 && l <= self.config.max_load_nm) {
                continue;
            }
            // Followed as `criticals_for` follows it, so load noise at a bucket edge
            // plans no search the engine never asks for.
            let bucket = self.judged_bucket(current, l);
            current = Some(bucket);
            if !buckets.contains(&bucket) && !self.cache.entries.iter().any(|e| e.bucket == bucket)
            {
                buckets.push(bucket);
            }
        }
        buckets
            .into_iter()
            .map(|b| self.search_request(0, b, hi_rpm))
            .collect()
    }

    /// A copy of the analyzer's physics to run [`Engine::planned_searches`] on, off
    /// this thread (None when the analyzer cannot provide one).
    pub fn ahead_searcher(&self) -> Option<Box<dyn Analyzer>> {
        self.analyzer.searcher()
    }

    /// Detached mode from now on (see the module docs): returns the searcher the shell
    /// runs each [`SearchRequest`] with, off this thread — a copy of the analyzer's
    /// physics, so its results are the ones the inline engine gets. None (and the
    /// engine stays inline) when the analyzer cannot provide one, or when already
    /// detached.
    pub fn detach_searches(&mut self) -> Option<Box<dyn Analyzer>> {
        if self.detached.is_some() {
            return None;
        }
        let searcher = self.analyzer.searcher()?;
        self.detached = Some(Detached::default());
        Some(searcher)
    }

    /// Detached mode: the search the last call asked for, once.
    pub fn take_search_request(&mut self) -> Option<SearchRequest> {
        self.detached.as_mut().and_then(|d| d.outbox.take())
    }

    /// Detached mode: the centre load of the search running, if one is.
    pub fn search_in_flight_load_nm(&self) -> Option<f64> {
        let f = self.detached.as_ref()?.in_flight?;
        Some(self.bucket_load(f.bucket))
    }

    /// Detached mode: a sample waits for its search.
    pub fn is_holding(&self) -> bool {
        self.detached.as_ref().is_some_and(|d| d.held.is_some())
    }

    /// Detached mode: the result of the search in flight. It is cached as an inline
    /// search's would be; a sample held for it is judged now, as the inline engine
    /// judged it. A result that answers no request in flight is counted and ignored.
    pub fn complete_search(&mut self, done: SearchResult) -> StepOutput {
        let Some(d) = self.detached.as_mut() else {
            self.counters.stray_search_results += 1;
            return StepOutput::default();
        };
        let flight = match d.in_flight {
            Some(f) if f.id == done.id => f,
            _ => {
                self.counters.stray_search_results += 1;
                return StepOutput::default();
            }
        };
        d.in_flight = None;
        let held = d.held.take();
        self.insert_search(flight.bucket, flight.hi_rpm, done.result);
        let mut out = StepOutput {
            searched: true,
            ..StepOutput::default()
        };
        if let Some(h) = held {
            if let Some(changed) = self.assess(h.stamp_ns, h.speed_rpm, h.load_nm, false) {
                out.assessed = true;
                out.alerts_changed = changed;
            }
        }
        out
    }

    /// Detached mode: judges the held sample now, with what the cache has (a
    /// neighbour's critical speeds or a coverage WARN, marked pending), because a newer
    /// input has come. The shell calls it before handing that input in, so the held
    /// sample's outputs are published in their place; the input calls also do it
    /// themselves.
    pub fn release_held(&mut self) -> StepOutput {
        let Some(h) = self.detached.as_mut().and_then(|d| d.held.take()) else {
            return StepOutput::default();
        };
        self.counters.held_released_early += 1;
        match self.assess(h.stamp_ns, h.speed_rpm, h.load_nm, false) {
            Some(changed) => StepOutput {
                assessed: true,
                alerts_changed: changed,
                ..StepOutput::default()
            },
            None => StepOutput::default(),
        }
    }

    /// An input call's own output after the release of a held sample (its alert
    /// change must not be lost when the shell did not release first).
    fn after_release(released: StepOutput, mut out: StepOutput) -> StepOutput {
        out.alerts_changed |= released.alerts_changed;
        out.assessed |= released.assessed;
        out
    }

    /// A speed sample.
    pub fn on_speed(&mut self, stamp_ns: i64, speed_rpm: f64) -> StepOutput {
        if self.is_holding() {
            let released = self.release_held();
            return Self::after_release(released, self.on_speed(stamp_ns, speed_rpm));
        }
        if let Err(r) = check_validity(speed_rpm, self.config.max_speed_rpm) {
            self.counters.rejected_speed[r.index()] += 1;
            return StepOutput {
                rejected: Some(r),
                ..StepOutput::default()
            };
        }
        if let Some((last, _)) = self.inputs.speed {
            if stamp_ns < last {
                if last.saturating_sub(stamp_ns) > self.timing.stale_ns {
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
        self.inputs.speed = Some((stamp_ns, speed_rpm));
        self.inputs.tick_anchor = None;
        self.trend.push(stamp_ns, speed_rpm);
        self.step(stamp_ns)
    }

    /// A load sample.
    pub fn on_load(&mut self, stamp_ns: i64, load_nm: f64) -> StepOutput {
        if self.is_holding() {
            let released = self.release_held();
            return Self::after_release(released, self.on_load(stamp_ns, load_nm));
        }
        if let Err(r) = check_validity(load_nm, self.config.max_load_nm) {
            self.counters.rejected_load[r.index()] += 1;
            return StepOutput {
                rejected: Some(r),
                ..StepOutput::default()
            };
        }
        if let Some((last, _)) = self.inputs.load {
            if stamp_ns < last && last.saturating_sub(stamp_ns) <= self.timing.stale_ns {
                self.counters.rejected_load[Rejection::OutOfOrder.index()] += 1;
                return StepOutput {
                    rejected: Some(Rejection::OutOfOrder),
                    ..StepOutput::default()
                };
            }
        }
        self.counters.load_samples += 1;
        self.inputs.load_before = self.inputs.load;
        self.inputs.load = Some((stamp_ns, load_nm));
        // A load may trigger a solve but assesses nothing: alert machines advance on
        // speed samples only, so the order in which a speed and a load of the same
        // stamp arrive cannot change a decision.
        let Some((_, speed_rpm)) = self.inputs.speed else {
            return StepOutput::default();
        };
        if self.alerts.stale {
            return StepOutput::default();
        }
        StepOutput {
            solved: self.maybe_solve(stamp_ns, speed_rpm, load_nm),
            ..StepOutput::default()
        }
    }

    /// A periodic tick at `now_ns` of the tick clock: STALE detection only.
    pub fn on_tick(&mut self, now_ns: i64) -> StepOutput {
        let Some((last_ns, _)) = self.inputs.speed else {
            return StepOutput::default();
        };
        if self.alerts.stale {
            return StepOutput::default();
        }
        let (anchor_tick, anchor_stamp) = *self.inputs.tick_anchor.get_or_insert((now_ns, last_ns));
        let estimated_ns = anchor_stamp.saturating_add(now_ns.saturating_sub(anchor_tick));
        if estimated_ns.saturating_sub(last_ns) < self.timing.stale_ns {
            return StepOutput::default();
        }
        if self.is_holding() {
            // The held sample is judged first (its own output); STALE comes at the next
            // tick, stamped at the same deadline.
            return self.release_held();
        }
        self.go_stale(last_ns.saturating_add(self.timing.stale_ns))
    }

    /// STALE now, whatever the ticks say: the shell saw the input stop (a replayed
    /// bag whose next message is farther away than the stale timeout). Stamped at
    /// the deadline after the last valid speed.
    pub fn expire(&mut self) -> StepOutput {
        if self.is_holding() {
            let released = self.release_held();
            return Self::after_release(released, self.expire());
        }
        match (self.inputs.speed, self.alerts.stale) {
            (Some((last_ns, _)), false) => {
                self.go_stale(last_ns.saturating_add(self.timing.stale_ns))
            }
            _ => StepOutput::default(),
        }
    }

    fn time_reset(&mut self) {
        self.counters.time_resets += 1;
        self.trend.clear();
        self.modes.last_attempt_ns = None;
        self.cache.last_search_ns = None;
        // Keep the load value; its stamp no longer orders anything.
        self.inputs.load = self.inputs.load.map(|(_, l)| (i64::MIN, l));
        self.inputs.load_before = None;
        for m in self.alerts.machines.values_mut() {
            m.clear_pending();
        }
    }

    fn go_stale(&mut self, deadline_ns: i64) -> StepOutput {
        self.alerts.stale = true;
        self.counters.stale_events += 1;
        self.alerts.stamp_ns = deadline_ns;
        let mut changed_any = false;
        if let Some(a) = self.alerts.assessment.as_mut() {
            a.stamp_ns = deadline_ns;
            a.stale = true;
            for p in &mut a.pairs {
                let m = self
                    .alerts
                    .machines
                    .entry((p.order_index, p.target))
                    .or_insert_with(|| AlertMachine::new(Level::Ok));
                p.changed = m.force(Level::Stale, deadline_ns);
                p.previous_level = m.previous_level();
                p.level = m.level();
                changed_any |= p.changed;
            }
            a.worst_level = Level::Stale;
        }
        StepOutput {
            assessed: false,
            alerts_changed: changed_any,
            ..StepOutput::default()
        }
    }

    /// The load a speed sample at `stamp_ns` is assessed with: the latest load
    /// stamped strictly before it. A load of the same stamp counts from the next speed
    /// sample on, whichever of the two arrived first, so the live node (arrival order
    /// of two topics is not fixed) and the replay (bag order) agree. When no load is
    /// older (clocks disagree) the latest.
    fn load_for(&self, stamp_ns: i64) -> Option<f64> {
        match (self.inputs.load, self.inputs.load_before) {
            (Some((t, l)), _) if t < stamp_ns => Some(l),
            (Some(_), Some((t, l))) if t < stamp_ns => Some(l),
            (Some((_, l)), _) => Some(l),
            (None, _) => None,
        }
    }

    fn step(&mut self, stamp_ns: i64) -> StepOutput {
        let (Some((_, speed_rpm)), Some(load_nm)) = (self.inputs.speed, self.load_for(stamp_ns))
        else {
            return StepOutput::default();
        };
        let solved = self.maybe_solve(stamp_ns, speed_rpm, load_nm);
        let searches = self.counters.critical_searches;
        match self.assess(stamp_ns, speed_rpm, load_nm, true) {
            Some(alerts_changed) => StepOutput {
                solved,
                searched: self.counters.critical_searches > searches,
                assessed: true,
                alerts_changed,
                ..StepOutput::default()
            },
            None => {
                if let Some(d) = self.detached.as_mut() {
                    d.held = Some(Held {
                        stamp_ns,
                        speed_rpm,
                        load_nm,
                    });
                }
                StepOutput {
                    solved,
                    search_requested: true,
                    ..StepOutput::default()
                }
            }
        }
    }

    fn maybe_solve(&mut self, stamp_ns: i64, speed_rpm: f64, load_nm: f64) -> bool {
        let moved = match &self.modes.snapshot {
            None => true,
            Some(m) => {
                (speed_rpm - m.speed_rpm).abs() > self.config.speed_deadband_rpm
                    || (load_nm - m.load_nm).abs() > self.config.load_deadband_nm
            }
        };
        if !moved {
            return false;
        }
        if let Some(t) = self.modes.last_attempt_ns {
            if stamp_ns.saturating_sub(t) < self.timing.solve_interval_ns {
                return false;
            }
        }
        self.modes.last_attempt_ns = Some(stamp_ns);
        self.counters.solves += 1;
        self.modes.stamp_ns = stamp_ns;
        match self.analyzer.solve(speed_rpm, load_nm, self.config.modes) {
            Ok(snapshot) => {
                self.modes.snapshot = Some(snapshot);
                self.modes.ok = true;
            }
            Err(e) => {
                self.counters.solve_failures += 1;
                self.counters.last_solve_error = Some(e.to_string());
                self.modes.ok = false;
            }
        }
        true
    }

    fn bucket_of(&self, load_nm: f64) -> i64 {
        let width = self.config.bucket_width_nm();
        if width > 0.0 {
            (load_nm / width).round() as i64
        } else {
            // No width: every distinct load is its own bucket (bit pattern).
            load_nm.to_bits() as i64
        }
    }

    /// The bucket `load_nm` is judged in after `current`: `current` while the load is
    /// within 0.75 of a bucket width of its centre, so noise at a bucket edge does not
    /// alternate two searches; else the load's own.
    fn judged_bucket(&self, current: Option<i64>, load_nm: f64) -> i64 {
        let width = self.config.bucket_width_nm();
        match current {
            Some(b) if width > 0.0 && (load_nm - self.bucket_load(b)).abs() <= 0.75 * width => b,
            _ => self.bucket_of(load_nm),
        }
    }

    fn bucket_load(&self, bucket: i64) -> f64 {
        let width = self.config.bucket_width_nm();
        if width > 0.0 {
            bucket as f64 * width
        } else {
            f64::from_bits(bucket as u64)
        }
    }

    /// Highest speed a critical-speed search is made for: twice the envelope's top
    /// (the trip speed). A speed above it (a glitch below `max_speed_rpm`, or a
    /// machine far past its trip) is judged against the search made for this speed,
    /// and every order reaching past what that search examined is WARN, not
    /// searched: one sample of 100 000 rpm searched every mode below 110 000 rpm on
    /// the bundled rig, seconds of work (found by the `engine` fuzz target).
    fn search_ceiling_rpm(&self) -> f64 {
        let (_, top) = self.analyzer.envelope_rpm();
        2.0 * top
    }

    /// Upper end of the window a search for a speed up to `speed_rpm` covers: past the
    /// envelope and the speed (at most [`Engine::search_ceiling_rpm`]) by the judged
    /// margin, with 10 % more so speed noise at the edge does not search again.
    fn search_hi_rpm(&self, speed_rpm: f64) -> f64 {
        let (_, top) = self.analyzer.envelope_rpm();
        let speed_rpm = speed_rpm.min(self.search_ceiling_rpm());
        1.1 * top.max(speed_rpm) * (1.0 + self.config.judged_margin_fraction())
    }

    /// The search of `bucket` over [0, `hi_rpm`] (`id` 0: inline).
    fn search_request(&self, id: u64, bucket: i64, hi_rpm: f64) -> SearchRequest {
        SearchRequest {
            id,
            load_nm: self.bucket_load(bucket),
            hi_rpm,
            band_hz: self
                .orders
                .iter()
                .map(|o| o.frequency_hz(hi_rpm))
                .fold(0.0, f64::max),
            orders: self.orders.clone(),
        }
    }

    /// Runs and caches the search of `bucket` over [0, `hi_rpm`].
    fn search(&mut self, bucket: i64, hi_rpm: f64) {
        let result = self
            .search_request(0, bucket, hi_rpm)
            .run(&mut *self.analyzer);
        self.insert_search(bucket, hi_rpm, result);
    }

    /// Caches the result of the search of `bucket` over [0, `hi_rpm`].
    fn insert_search(&mut self, bucket: i64, hi_rpm: f64, result: Result<Search, AnalyzerError>) {
        self.counters.critical_searches += 1;
        let result = result.map(|s| Arc::new(IndexedSearch::new(s, &self.orders)));
        if let Err(e) = &result {
            self.counters.critical_search_failures += 1;
            self.counters.last_critical_error = Some(e.to_string());
        }
        self.cache.clock += 1;
        self.cache.entries.retain(|e| e.bucket != bucket);
        self.cache.entries.push(CacheEntry {
            bucket,
            hi_rpm,
            result,
            used: self.cache.clock,
        });
        let capacity = self.config.critical_cache_entries.max(1);
        while self.cache.entries.len() > capacity {
            if let Some(i) = self
                .cache
                .entries
                .iter()
                .enumerate()
                .min_by_key(|(_, e)| e.used)
                .map(|(i, _)| i)
            {
                self.cache.entries.remove(i);
            }
        }
    }

    /// The critical speeds to judge (`speed_rpm`, `load_nm`) by, and whether a search
    /// ran for them now; in detached mode, with `may_request`, the request of a search
    /// instead when one is due and none runs.
    fn criticals_for(
        &mut self,
        stamp_ns: i64,
        load_nm: f64,
        speed_rpm: f64,
        may_request: bool,
    ) -> Lookup {
        let need_hi =
            speed_rpm.min(self.search_ceiling_rpm()) * (1.0 + self.config.judged_margin_fraction());
        let bucket = self.judged_bucket(self.cache.current_bucket, load_nm);
        self.cache.current_bucket = Some(bucket);
        self.cache.clock += 1;
        let clock = self.cache.clock;
        let usable = |e: &CacheEntry| e.hi_rpm >= need_hi;
        let centre = self.bucket_load(bucket);
        if let Some(e) = self
            .cache
            .entries
            .iter_mut()
            .find(|e| e.bucket == bucket && usable(e))
        {
            e.used = clock;
            return Lookup::Judge(Self::criticals_of(e, None, centre));
        }
        let due = self
            .cache
            .last_search_ns
            .is_none_or(|t| stamp_ns.saturating_sub(t) >= self.timing.search_interval_ns);
        // Detached, one search runs at a time: while one does, a due search waits (the
        // deferred path below), and a released sample asks for none.
        let blocked = self
            .detached
            .as_ref()
            .is_some_and(|d| d.in_flight.is_some() || !may_request);
        if due && !blocked {
            self.cache.last_search_ns = Some(stamp_ns);
            let old_hi = self
                .cache
                .entries
                .iter()
                .find(|e| e.bucket == bucket)
                .map_or(0.0, |e| e.hi_rpm);
            let hi = self.search_hi_rpm(speed_rpm).max(old_hi);
            if self.detached.is_some() {
                let id = self.detached.as_ref().map_or(1, |d| d.next_id + 1);
                let request = self.search_request(id, bucket, hi);
                if let Some(d) = self.detached.as_mut() {
                    d.next_id = id;
                    d.in_flight = Some(InFlight {
                        id,
                        bucket,
                        hi_rpm: hi,
                    });
                    d.outbox = Some(request);
                }
                return Lookup::Requested;
            }
            self.search(bucket, hi);
            let e = self
                .cache
                .entries
                .iter()
                .find(|e| e.bucket == bucket)
                .map(|e| Self::criticals_of(e, None, centre));
            return Lookup::Judge(e.unwrap_or(Criticals {
                search: Err(Uncovered::Pending { load_nm }),
                hi_rpm: need_hi,
                from_load_nm: None,
                load_nm: None,
            }));
        }
        // The search is deferred: the nearest cached bucket within one bucket width
        // stands in; beyond that this load is not covered yet.
        self.counters.searches_deferred += 1;
        let neighbour = self
            .cache
            .entries
            .iter()
            .filter(|e| usable(e) && e.result.is_ok() && e.bucket.abs_diff(bucket) <= 1)
            .min_by_key(|e| e.bucket.abs_diff(bucket))
            .map(|e| (e.bucket, e));
        let criticals = match neighbour {
            Some((b, e)) => {
                let l = self.bucket_load(b);
                Self::criticals_of(e, Some(l), l)
            }
            None => Criticals {
                search: Err(Uncovered::Pending {
                    load_nm: self.bucket_load(bucket),
                }),
                hi_rpm: need_hi,
                from_load_nm: None,
                load_nm: None,
            },
        };
        Lookup::Judge(criticals)
    }

    /// The critical speeds of cache entry `e`, searched at `centre_nm`.
    fn criticals_of(e: &CacheEntry, from_load_nm: Option<f64>, centre_nm: f64) -> Criticals {
        Criticals {
            search: e
                .result
                .clone()
                .map_err(|err| Uncovered::SearchFailed(err.to_string())),
            hi_rpm: e.hi_rpm,
            from_load_nm,
            load_nm: e.result.is_ok().then_some(centre_nm),
        }
    }

    /// Judges the operating point; the alert change, or None when (detached) the
    /// sample waits for the search it requested.
    fn assess(
        &mut self,
        stamp_ns: i64,
        speed_rpm: f64,
        load_nm: f64,
        may_request: bool,
    ) -> Option<bool> {
        let criticals = match self.criticals_for(stamp_ns, load_nm, speed_rpm, may_request) {
            Lookup::Judge(criticals) => criticals,
            Lookup::Requested => return None,
        };
        let trend = self.trend.rpm_per_s();
        let first = self.alerts.assessment.is_none();
        let recovering = self.alerts.stale;
        self.alerts.stale = false;
        let reach_rpm = speed_rpm * (1.0 + self.config.judged_margin_fraction());
        let above_model =
            |o: &Order, s: &IndexedSearch| o.frequency_hz(reach_rpm) > s.search.covered_hz;
        let same_layout = match (&self.alerts.layout, &criticals.search) {
            (Some(l), Ok(s)) => {
                Arc::ptr_eq(&l.search, s)
                    && l.hi_rpm == criticals.hi_rpm
                    && l.from_load_nm == criticals.from_load_nm
                    && (self.orders.iter().zip(&l.above_model))
                        .all(|(o, &a)| above_model(o, s) == a)
            }
            _ => false,
        };
        let previous = self.alerts.assessment.take();
        let mut pairs = match previous {
            Some(a) if same_layout && self.reuse.enabled => {
                self.reuse.assessments += 1;
                let mut pairs = a.pairs;
                for p in &mut pairs {
                    self.refresh_pair(p, speed_rpm, reach_rpm, trend);
                }
                pairs
            }
            _ => {
                let pairs = self.build_pairs(&criticals, speed_rpm, reach_rpm, trend);
                self.alerts.layout = criticals.search.as_ref().ok().map(|s| Layout {
                    search: Arc::clone(s),
                    hi_rpm: criticals.hi_rpm,
                    from_load_nm: criticals.from_load_nm,
                    above_model: self.orders.iter().map(|o| above_model(o, s)).collect(),
                });
                // Pairs no longer watched (a critical out of the window, another load's
                // criticals) are forgotten. (An unchanged layout has the same pairs.)
                let present: std::collections::BTreeSet<(usize, PairTarget)> =
                    pairs.iter().map(|p| (p.order_index, p.target)).collect();
                self.alerts.machines.retain(|k, _| present.contains(k));
                pairs
            }
        };
        let changed_any = self.commit_levels(&mut pairs, stamp_ns, first || recovering) || first;
        if changed_any {
            self.alerts.stamp_ns = stamp_ns;
        }
        let worst_level = pairs.iter().map(|p| p.level).max().unwrap_or(Level::Ok);
        let covered_hz = criticals
            .search
            .as_ref()
            .map_or(f64::NAN, |s| s.search.covered_hz);
        self.alerts.assessment = Some(Assessment {
            stamp_ns,
            speed_rpm,
            load_nm,
            speed_trend_rpm_per_s: trend,
            pairs,
            worst_level,
            window_rpm: (0.0, criticals.hi_rpm),
            covered_hz,
            criticals_ok: criticals.search.is_ok() && criticals.from_load_nm.is_none(),
            criticals_load_nm: criticals.load_nm,
            search_pending: criticals.from_load_nm.is_some()
                || matches!(criticals.search, Err(Uncovered::Pending { .. })),
            stale: false,
        });
        Some(changed_any)
    }

    /// The pairs at the operating point from scratch (levels still to set): per
    /// watched order its critical speeds, then its coverage pair if it has one.
    fn build_pairs(
        &self,
        criticals: &Criticals,
        speed_rpm: f64,
        reach_rpm: f64,
        trend: f64,
    ) -> Vec<PairAssessment> {
        let mut pairs = Vec::new();
        for (oi, order) in self.orders.iter().enumerate() {
            let f_order = order.frequency_hz(speed_rpm);
            let search = match &criticals.search {
                Ok(s) => s,
                Err(why) => {
                    pairs.push(coverage_pair(oi, order, f_order, why.clone()));
                    continue;
                }
            };
            let mut seen: BTreeMap<u32, u32> = BTreeMap::new();
            for c in search.by_order[oi]
                .iter()
                .map(|&i| &search.search.criticals[i])
            {
                let occurrence = seen.entry(c.mode_index).or_insert(0);
                let target = PairTarget::Critical {
                    mode_index: c.mode_index,
                    occurrence: *occurrence,
                };
                *occurrence += 1;
                pairs.push(self.critical_pair(oi, order, target, c, speed_rpm, trend, criticals));
            }
            let reach_hz = order.frequency_hz(reach_rpm);
            if reach_hz > search.search.covered_hz {
                pairs.push(coverage_pair(
                    oi,
                    order,
                    f_order,
                    Uncovered::AboveModel {
                        reach_hz,
                        covered_hz: search.search.covered_hz,
                    },
                ));
            }
        }
        pairs
    }

    /// A pair of an unchanged layout moved to the new operating point: the numbers
    /// [`Engine::build_pairs`] would give it (levels still to set).
    fn refresh_pair(&self, p: &mut PairAssessment, speed_rpm: f64, reach_rpm: f64, trend: f64) {
        let order = &self.orders[p.order_index];
        p.excitation_frequency_hz = order.frequency_hz(speed_rpm);
        if let Some(c) = &p.critical {
            let n = self.critical_numbers(c, p.excitation_frequency_hz, speed_rpm, trend);
            p.frequency_separation_percent = n.frequency_separation_percent;
            p.speed_margin_percent = n.speed_margin_percent;
            p.required_margin_percent = n.required_margin_percent;
            p.time_to_critical_s = n.time_to_critical_s;
        } else if let Some(Uncovered::AboveModel { reach_hz, .. }) = &mut p.uncovered {
            *reach_hz = order.frequency_hz(reach_rpm);
        }
    }

    /// Commits each pair's level through its alert machine; true when one changed.
    /// `force`: the first assessment and the one after STALE take the level as it is
    /// now (there is no committed level to dwell from).
    fn commit_levels(&mut self, pairs: &mut [PairAssessment], stamp_ns: i64, force: bool) -> bool {
        let mut changed_any = false;
        for p in pairs {
            let raw = self.raw_level(p);
            // A pair seen for the first time (a critical speed come into the window, or
            // judged at last after its load's search) has no committed level to dwell
            // from either: it starts at its level, not at an OK it was never judged.
            let mut new = false;
            let machine = self
                .alerts
                .machines
                .entry((p.order_index, p.target))
                .or_insert_with(|| {
                    new = true;
                    AlertMachine::new(Level::Ok)
                });
            // So do coverage pairs: not being covered is a state of knowledge, not a
            // noisy measurement, and must never read OK for a dwell time.
            let changed = if force || new || p.target == PairTarget::Coverage {
                machine.force(raw, stamp_ns)
            } else {
                machine.update(
                    stamp_ns,
                    p.judged_margin_abs(),
                    p.required_margin_percent,
                    &self.thresholds,
                    self.timing.dwell_ns,
                )
            };
            p.level = machine.level();
            p.previous_level = machine.previous_level();
            p.changed = changed;
            changed_any |= changed;
        }
        changed_any
    }

    /// The pair of one critical speed at the operating point (level still to set).
    #[allow(clippy::too_many_arguments)]
    fn critical_pair(
        &self,
        oi: usize,
        order: &Order,
        target: PairTarget,
        c: &CriticalCrossing,
        speed_rpm: f64,
        trend: f64,
        criticals: &Criticals,
    ) -> PairAssessment {
        let f_order = order.frequency_hz(speed_rpm);
        let n = self.critical_numbers(c, f_order, speed_rpm, trend);
        PairAssessment {
            order_index: oi,
            order: order.name.clone(),
            target,
            excitation_frequency_hz: f_order,
            critical: Some(c.clone()),
            frequency_separation_percent: n.frequency_separation_percent,
            speed_margin_percent: n.speed_margin_percent,
            required_margin_percent: n.required_margin_percent,
            time_to_critical_s: n.time_to_critical_s,
            uncovered: None,
            from_load_nm: criticals.from_load_nm,
            level: Level::Ok,
            previous_level: Level::Ok,
            changed: false,
        }
    }

    /// Where the operating point stands to critical speed `c` (order frequency
    /// `f_order`).
    fn critical_numbers(
        &self,
        c: &CriticalCrossing,
        f_order: f64,
        speed_rpm: f64,
        trend: f64,
    ) -> CriticalNumbers {
        let frequency_separation_percent = if f_order > 0.0 {
            (c.frequency_hz - f_order) / f_order * 100.0
        } else {
            f64::INFINITY
        };
        if speed_rpm > 0.0 {
            let above = c.speed_rpm > speed_rpm;
            let heading = trend.abs() > self.config.trend_deadband_rpm_per_s
                && (c.speed_rpm - speed_rpm).signum() == trend.signum();
            CriticalNumbers {
                frequency_separation_percent,
                speed_margin_percent: (c.speed_rpm - speed_rpm) / speed_rpm * 100.0,
                required_margin_percent: self.analyzer.required_margin_percent(c, above),
                time_to_critical_s: if heading {
                    (c.speed_rpm - speed_rpm) / trend
                } else {
                    f64::INFINITY
                },
            }
        } else {
            // Standstill: no excitation, every critical infinitely far in per cent.
            CriticalNumbers {
                frequency_separation_percent,
                speed_margin_percent: f64::INFINITY,
                required_margin_percent: self.analyzer.required_margin_percent(c, true),
                time_to_critical_s: f64::INFINITY,
            }
        }
    }

    /// The level a pair's numbers give, without hysteresis.
    fn raw_level(&self, p: &PairAssessment) -> Level {
        match p.target {
            PairTarget::Coverage => Level::Warn,
            PairTarget::Critical { .. } => self
                .thresholds
                .raw_level(p.judged_margin_abs(), p.required_margin_percent),
        }
    }
}

/// The numbers of a critical pair ([`PairAssessment`] has their meaning).
struct CriticalNumbers {
    frequency_separation_percent: f64,
    speed_margin_percent: f64,
    required_margin_percent: f64,
    time_to_critical_s: f64,
}

/// A coverage pair of `order` (level still to set).
fn coverage_pair(oi: usize, order: &Order, f_order: f64, why: Uncovered) -> PairAssessment {
    PairAssessment {
        order_index: oi,
        order: order.name.clone(),
        target: PairTarget::Coverage,
        excitation_frequency_hz: f_order,
        critical: None,
        frequency_separation_percent: f64::NAN,
        speed_margin_percent: f64::NAN,
        required_margin_percent: f64::NAN,
        time_to_critical_s: f64::INFINITY,
        uncovered: Some(why),
        from_load_nm: None,
        level: Level::Ok,
        previous_level: Level::Ok,
        changed: false,
    }
}

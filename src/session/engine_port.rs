//! [`EnginePort`]: the [`Engine`] behind the node's [`MonitorPort`].
//!
//! Owns: turning the engine's state into our messages — `ModalState` after
//! each solve attempt, `CriticalSpeedMargins` after each assessment,
//! `CriticalSpeedAlerts` (the whole alert state, `changed` flags on the
//! pairs that changed, one readable line each) when any level changed — and
//! the diagnostics key/values. Also building the port from node parameters.
//!
//! The one clock read here times solves and searches for the
//! `last_solve_ms` / `last_critical_search_ms` diagnostics values (a detached
//! search is timed by its runner, [`EngineSearchRunner`]); no output message and
//! no decision depends on it.
//!
//! Must not: decide anything the engine decides.

use std::collections::BTreeMap;
use std::time::Instant;

use anyhow::Context;

use super::port::{ClosestApproach, MonitorPort, PortOutput, PortStatus, SearchRunner};
use super::search_ahead::{AheadAnalyzer, AheadHandle, SearchAhead};
use crate::analysis::{Severity, SeverityKind};
use crate::fem::System;
use crate::model::Model;
use crate::monitor::engine::{Engine, Rejection, SearchRequest, SearchResult, StepOutput};
use crate::monitor::system::SystemAnalyzer;
use crate::monitor::Analyzer;
use crate::monitor::{Assessment, EngineConfig, Level, PairAssessment};
use crate::msgs::{
    CriticalSpeedAlert, CriticalSpeedAlerts, CriticalSpeedMargin, CriticalSpeedMargins, Header,
    ModalState, Mode, Time, EXCITATION_EXCITED, EXCITATION_NOT_EXCITED, EXCITATION_UNKNOWN,
};
use crate::params::MonitorParams;

/// The engine as a [`MonitorPort`].
pub struct EnginePort {
    engine: Engine,
    last_solve_ms: Option<f64>,
    last_search_ms: Option<f64>,
    /// Centre load of the last search that ended, N·m.
    last_search_load_nm: Option<f64>,
    /// Least stamp time between two margins messages, ns (0 = no limit).
    margins_period_ns: i64,
    last_margins_ns: Option<i64>,
    /// Closest approach per (order index, mode index or [`NO_MODE`]), over every
    /// assessment (the margins messages may be thinned).
    closest: BTreeMap<(usize, u32), ClosestApproach>,
    /// Where searches run ahead reach the engine's analyzer (ports built here).
    ahead: Option<AheadHandle>,
    /// The searches running ahead ([`EnginePort::search_ahead`]).
    search_ahead: Option<SearchAhead>,
}

/// Most searches [`EnginePort::search_ahead`] runs ahead (distinct load buckets).
pub const SEARCH_AHEAD_LIMIT: usize = 16;

fn header(stamp_ns: i64) -> Header {
    Header {
        stamp: Time::from_nanos(stamp_ns),
        frame_id: String::new(),
    }
}

fn fmt_rpm(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.0} rpm")
    } else {
        "n/a".into()
    }
}

/// The readable line of one pair, built from the current operating point (with the
/// level it has now, named once).
pub fn alert_message(p: &PairAssessment, speed_rpm: f64, stale_timeout_s: f64) -> String {
    let level = p.level.name();
    if p.level == Level::Stale {
        return format!(
            "{level}: {}: no valid speed for {stale_timeout_s:.1} s (last {})",
            p.order,
            fmt_rpm(speed_rpm)
        );
    }
    match (&p.critical, &p.uncovered) {
        (Some(c), _) => {
            let side = if p.speed_margin_percent >= 0.0 {
                "above"
            } else {
                "below"
            };
            let from = p
                .from_load_nm
                .map_or(String::new(), |l| format!("; from the {l:.0} N·m search"));
            let judged = if c.severity.not_excited() {
                format!("; not excited: {}", c.severity.describe())
            } else if c.severity.excited == Some(true) {
                format!("; {}", c.severity.describe())
            } else {
                String::new()
            };
            format!(
                "{level}: {} × mode {} ({:.1} Hz, {} {}): critical speed {} is {:.1} % {side} {} (required {:.1} %, AF {:.1}){judged}{from}",
                p.order,
                c.mode_index,
                c.frequency_hz,
                c.kind.as_str(),
                c.whirl.as_str(),
                fmt_rpm(c.speed_rpm),
                p.speed_margin_percent.abs(),
                fmt_rpm(speed_rpm),
                p.required_margin_percent,
                c.amplification_factor
            )
        }
        (None, Some(why)) => format!("{level}: {}: {why}", p.order),
        (None, None) => format!("{level}: {}", p.order),
    }
}

/// The severity fields of a margin (the rest default): EXCITATION_*, the ratio and
/// threshold, and the quantities of the severity's kind (NaN where they do not apply).
fn severity_fields(s: Option<&Severity>) -> CriticalSpeedMargin {
    let unknown = Severity::unknown();
    let s = s.unwrap_or(&unknown);
    let of = |kind: SeverityKind, v: f64| if s.kind == kind { v } else { f64::NAN };
    CriticalSpeedMargin {
        excitation: match s.excited {
            None => EXCITATION_UNKNOWN,
            Some(true) => EXCITATION_EXCITED,
            Some(false) => EXCITATION_NOT_EXCITED,
        },
        severity_ratio: s.ratio,
        severity_threshold: s.threshold,
        dynamic_mesh_force_n: of(SeverityKind::MeshForce, s.value),
        dynamic_factor: of(SeverityKind::MeshForce, s.dynamic_factor),
        mesh_energy_share: of(SeverityKind::MeshForce, s.mesh_energy_share),
        unbalance_response_m: of(SeverityKind::Unbalance, s.value),
        ..CriticalSpeedMargin::default()
    }
}

/// `mode_index` of a coverage pair in our messages: no mode.
pub const NO_MODE: u32 = u32::MAX;

/// The engine's searcher behind a [`SearchRunner`]: runs a detached search and times it.
pub struct EngineSearchRunner(Box<dyn Analyzer>);

impl SearchRunner for EngineSearchRunner {
    fn run(&mut self, request: &SearchRequest) -> (SearchResult, f64) {
        let start = Instant::now();
        let result = request.run(&mut *self.0);
        (
            SearchResult {
                id: request.id,
                result,
            },
            start.elapsed().as_secs_f64(),
        )
    }
}

impl EnginePort {
    /// Wraps an engine.
    pub fn new(engine: Engine) -> EnginePort {
        EnginePort {
            engine,
            last_solve_ms: None,
            last_search_ms: None,
            last_search_load_nm: None,
            margins_period_ns: 0,
            last_margins_ns: None,
            closest: BTreeMap::new(),
            ahead: None,
            search_ahead: None,
        }
    }

    /// Starts the critical-speed searches the engine will need for `loads_nm` (a
    /// bag's loads, in order) on a thread of their own, while the samples before them
    /// are processed ([`super::search_ahead`]); every output stays what it is without.
    /// At most [`SEARCH_AHEAD_LIMIT`] searches, once per port, and only after the
    /// engine's first search (the rated load's, at start).
    pub fn search_ahead(&mut self, loads_nm: &[f64]) {
        let Some(handle) = &self.ahead else {
            return;
        };
        if self.search_ahead.is_some() {
            return;
        }
        let requests = self.engine.planned_searches(loads_nm, SEARCH_AHEAD_LIMIT);
        if requests.is_empty() {
            return;
        }
        if let Some(searcher) = self.engine.ahead_searcher() {
            self.search_ahead = SearchAhead::start(handle, searcher, requests);
        }
    }

    /// At most `hz` margins messages per second of stamp time (`margins_rate_hz`;
    /// 0 = every assessment). A margins message also goes out with every alert
    /// change, and after a jump back in time. Both shells build the port this
    /// way, so the node and the replay thin the same samples.
    pub fn set_margins_rate_hz(&mut self, hz: f64) {
        self.margins_period_ns = if hz > 0.0 && hz.is_finite() {
            (1e9 / hz).round() as i64
        } else {
            0
        };
    }

    fn margins_due(&mut self, stamp_ns: i64, alerts_changed: bool) -> bool {
        let due = self.margins_period_ns == 0
            || alerts_changed
            || self.last_margins_ns.is_none_or(|last| {
                stamp_ns < last || stamp_ns.saturating_sub(last) >= self.margins_period_ns
            });
        if due {
            self.last_margins_ns = Some(stamp_ns);
        }
        due
    }

    /// Loads `model_file`, assembles the system and builds the engine from
    /// the parameters; then searches the critical speeds at the model's rated
    /// load so the first samples do not wait for it.
    pub fn from_params(params: &MonitorParams) -> anyhow::Result<EnginePort> {
        let mut port = EnginePort::from_params_cold(params)?;
        if let Some(rated) = port.engine.rated_load_nm() {
            port.prewarm(&[rated]);
        }
        Ok(port)
    }

    /// As [`EnginePort::from_params`] without the initial search.
    pub fn from_params_cold(params: &MonitorParams) -> anyhow::Result<EnginePort> {
        EnginePort::with_config(params, params.engine_config())
    }

    /// As [`EnginePort::from_params_cold`] with every modal solve dense (no
    /// continuation): the baseline of the benches.
    pub fn from_params_cold_dense(params: &MonitorParams) -> anyhow::Result<EnginePort> {
        EnginePort::build(params, params.engine_config(), true)
    }

    /// The model of `params.model_file` with an explicit engine configuration.
    pub fn with_config(params: &MonitorParams, config: EngineConfig) -> anyhow::Result<EnginePort> {
        EnginePort::build(params, config, false)
    }

    fn build(
        params: &MonitorParams,
        config: EngineConfig,
        dense_only: bool,
    ) -> anyhow::Result<EnginePort> {
        let file = params.model_file.as_ref().context(
            "parameter 'model_file' is not set: the monitor needs a machine model (e.g. -p model_file:=config/double_helical_rig.yaml)",
        )?;
        let model = Model::from_file(file)
            .with_context(|| format!("loading the machine model {}", file.display()))?;
        for w in &model.warnings {
            tracing::warn!("{}: {w}", file.display());
        }
        let system = System::new(&model)
            .with_context(|| format!("assembling the machine model {}", file.display()))?;
        let analyzer = if dense_only {
            SystemAnalyzer::dense_only(system)
        } else {
            SystemAnalyzer::new(system)
        };
        let (analyzer, ahead) = AheadAnalyzer::wrap(Box::new(analyzer));
        let engine = Engine::with_analyzer(Box::new(analyzer), config)
            .with_context(|| format!("monitor engine for {}", file.display()))?;
        let mut port = EnginePort::new(engine);
        port.ahead = Some(ahead);
        port.set_margins_rate_hz(params.margins_rate_hz);
        Ok(port)
    }

    /// The engine.
    pub fn engine(&self) -> &Engine {
        &self.engine
    }

    /// Runs the critical-speed search for `loads_nm` now (see [`Engine::prewarm`]).
    pub fn prewarm(&mut self, loads_nm: &[f64]) {
        let start = Instant::now();
        self.engine.prewarm(loads_nm);
        if let Some(&last) = loads_nm.last() {
            self.last_search_ms = Some(start.elapsed().as_secs_f64() * 1e3 / loads_nm.len() as f64);
            self.last_search_load_nm = Some(last);
        }
    }

    fn modal_state(&self) -> Option<ModalState> {
        let m = self.engine.modal()?;
        Some(ModalState {
            header: header(self.engine.modal_stamp_ns()),
            speed_rpm: m.speed_rpm,
            load_nm: m.load_nm,
            mesh_stiffness_n_per_m: m.mesh_stiffness_n_per_m.clone(),
            solve_ok: self.engine.solve_ok(),
            solve_count: self.engine.counters().solves.min(u32::MAX as u64) as u32,
            modes: m
                .modes
                .iter()
                .map(|x| Mode {
                    index: x.index,
                    frequency_hz: x.frequency_hz,
                    damped_frequency_hz: x.damped_frequency_hz,
                    damping_ratio: x.damping_ratio,
                    log_dec: x.log_dec,
                    overdamped: x.overdamped,
                    whirl: x.whirl.as_str().to_string(),
                    forward_fraction: x.forward_fraction,
                    kind: if x.rigid_body {
                        "rigid_body".to_string()
                    } else {
                        x.kind.as_str().to_string()
                    },
                    lateral_energy: x.energy.lateral,
                    axial_energy: x.energy.axial,
                    torsional_energy: x.energy.torsional,
                })
                .collect(),
        })
    }

    fn margins(a: &Assessment) -> CriticalSpeedMargins {
        CriticalSpeedMargins {
            header: header(a.stamp_ns),
            speed_rpm: a.speed_rpm,
            speed_trend_rpm_per_s: a.speed_trend_rpm_per_s,
            load_nm: a.load_nm,
            worst_level: a.worst_level.as_u8(),
            critical_speeds_load_nm: a.criticals_load_nm.unwrap_or(f64::NAN),
            critical_search_pending: a.search_pending,
            margins: a
                .pairs
                .iter()
                .map(|p| CriticalSpeedMargin {
                    order: p.order.clone(),
                    excitation_frequency_hz: p.excitation_frequency_hz,
                    mode_index: p.mode_index().unwrap_or(NO_MODE),
                    mode_frequency_hz: p.critical.as_ref().map_or(f64::NAN, |c| c.frequency_hz),
                    frequency_separation_percent: p.frequency_separation_percent,
                    has_critical_speed: p.critical.is_some(),
                    critical_speed_rpm: p.critical.as_ref().map_or(f64::NAN, |c| c.speed_rpm),
                    speed_margin_percent: p.speed_margin_percent,
                    required_margin_percent: p.required_margin_percent,
                    amplification_factor: p
                        .critical
                        .as_ref()
                        .map_or(f64::NAN, |c| c.amplification_factor),
                    damping_ratio: p.damping_ratio(),
                    whirl: p.whirl().as_str().to_string(),
                    kind: p.kind().map_or("coverage", |k| k.as_str()).to_string(),
                    time_to_critical_s: p.time_to_critical_s,
                    level: p.level.as_u8(),
                    ..severity_fields(p.severity())
                })
                .collect(),
        }
    }

    fn alerts(&self, a: &Assessment) -> CriticalSpeedAlerts {
        let stale_s = self.engine.config().stale_timeout_s;
        CriticalSpeedAlerts {
            header: header(self.engine.alerts_stamp_ns()),
            worst_level: a.worst_level.as_u8(),
            alerts: a
                .pairs
                .iter()
                .map(|p| CriticalSpeedAlert {
                    order: p.order.clone(),
                    mode_index: p.mode_index().unwrap_or(NO_MODE),
                    level: p.level.as_u8(),
                    previous_level: p.previous_level.as_u8(),
                    changed: p.changed,
                    speed_rpm: a.speed_rpm,
                    critical_speed_rpm: p.critical.as_ref().map_or(f64::NAN, |c| c.speed_rpm),
                    speed_margin_percent: p.speed_margin_percent,
                    frequency_separation_percent: p.frequency_separation_percent,
                    message: alert_message(p, a.speed_rpm, stale_s),
                })
                .collect(),
        }
    }

    /// Folds the latest assessment into the closest approaches.
    fn track_closest(&mut self) {
        let Some(a) = self.engine.assessment() else {
            return;
        };
        for p in &a.pairs {
            let mode_index = p.mode_index().unwrap_or(NO_MODE);
            let severity = severity_fields(p.severity());
            let record = || ClosestApproach {
                order: p.order.clone(),
                mode_index,
                critical_speed_rpm: p.critical.as_ref().map_or(f64::NAN, |c| c.speed_rpm),
                speed_margin_percent: p.speed_margin_percent,
                required_margin_percent: p.required_margin_percent,
                stamp_ns: a.stamp_ns,
                speed_rpm: a.speed_rpm,
                worst_level: p.level.as_u8(),
                excitation: severity.excitation,
                severity_ratio: severity.severity_ratio,
                severity: p
                    .severity()
                    .filter(|s| s.excited.is_some())
                    .map_or(String::new(), Severity::describe),
            };
            match self.closest.get_mut(&(p.order_index, mode_index)) {
                Some(c) if p.speed_margin_percent.abs() < c.speed_margin_percent.abs() => {
                    let worst = c.worst_level.max(p.level.as_u8());
                    *c = record();
                    c.worst_level = worst;
                }
                Some(c) => c.worst_level = c.worst_level.max(p.level.as_u8()),
                None => {
                    let mut first = record();
                    if !first.speed_margin_percent.is_finite() {
                        // Standstill, coverage: no distance yet.
                        first.speed_margin_percent = f64::INFINITY;
                    }
                    self.closest.insert((p.order_index, mode_index), first);
                }
            }
        }
    }

    fn output(&mut self, step: StepOutput, elapsed_ms: f64) -> PortOutput {
        if step.assessed {
            self.track_closest();
        }
        if step.searched {
            self.last_search_ms = Some(elapsed_ms);
            self.last_search_load_nm = self.engine.cached_loads_nm().last().copied();
        } else if step.solved {
            self.last_solve_ms = Some(elapsed_ms);
        }
        let stamp = self.engine.assessment().map(|a| a.stamp_ns);
        let margins_due =
            step.assessed && stamp.is_some_and(|t| self.margins_due(t, step.alerts_changed));
        let assessment = self.engine.assessment();
        PortOutput {
            modal_state: if step.solved {
                self.modal_state()
            } else {
                None
            },
            margins: if margins_due {
                assessment.map(Self::margins)
            } else {
                None
            },
            alerts: if step.alerts_changed {
                assessment.map(|a| self.alerts(a))
            } else {
                None
            },
        }
    }
}

impl MonitorPort for EnginePort {
    fn search_ahead(&mut self, loads_nm: &[f64]) {
        EnginePort::search_ahead(self, loads_nm);
    }

    fn on_speed(&mut self, stamp_ns: i64, speed_rpm: f64) -> PortOutput {
        let start = Instant::now();
        let step = self.engine.on_speed(stamp_ns, speed_rpm);
        self.output(step, start.elapsed().as_secs_f64() * 1e3)
    }

    fn on_load(&mut self, stamp_ns: i64, load_nm: f64) -> PortOutput {
        let start = Instant::now();
        let step = self.engine.on_load(stamp_ns, load_nm);
        self.output(step, start.elapsed().as_secs_f64() * 1e3)
    }

    fn on_tick(&mut self, now_ns: i64) -> PortOutput {
        let step = self.engine.on_tick(now_ns);
        self.output(step, 0.0)
    }

    fn detach_searches(&mut self) -> Option<Box<dyn SearchRunner>> {
        let searcher = self.engine.detach_searches()?;
        Some(Box::new(EngineSearchRunner(searcher)))
    }

    fn take_search_request(&mut self) -> Option<SearchRequest> {
        self.engine.take_search_request()
    }

    fn on_search_done(&mut self, done: SearchResult, elapsed_s: f64) -> PortOutput {
        let step = self.engine.complete_search(done);
        self.output(step, elapsed_s * 1e3)
    }

    fn holding(&self) -> bool {
        self.engine.is_holding()
    }

    fn release_held(&mut self) -> PortOutput {
        let step = self.engine.release_held();
        self.output(step, 0.0)
    }

    fn closest_approaches(&self) -> Option<Vec<ClosestApproach>> {
        let mut all: Vec<ClosestApproach> = self.closest.values().cloned().collect();
        all.sort_by(|a, b| (a.order.as_str(), a.mode_index).cmp(&(b.order.as_str(), b.mode_index)));
        Some(all)
    }

    fn diagnostics(&self) -> PortStatus {
        let c = self.engine.counters();
        let mut out: Vec<(String, String)> = Vec::new();
        let mut problems = Vec::new();
        let mut push = |k: String, v: String| out.push((k, v));
        for r in Rejection::ALL {
            push(
                format!("rejected_speed_{}", r.as_str()),
                c.rejected_speed(r).to_string(),
            );
        }
        for r in Rejection::ALL {
            push(
                format!("rejected_load_{}", r.as_str()),
                c.rejected_load(r).to_string(),
            );
        }
        push("engine_speed_samples".into(), c.speed_samples.to_string());
        push("engine_load_samples".into(), c.load_samples.to_string());
        push("solves".into(), c.solves.to_string());
        push("solve_failures".into(), c.solve_failures.to_string());
        push(
            "solve_ok".into(),
            u8::from(self.engine.solve_ok()).to_string(),
        );
        push(
            "last_solve_ms".into(),
            self.last_solve_ms
                .map_or("NaN".into(), |v| format!("{v:.3}")),
        );
        push(
            "last_solve_stamp_s".into(),
            format!("{:.3}", self.engine.modal_stamp_ns() as f64 * 1e-9),
        );
        if let Some(e) = &c.last_solve_error {
            problems.push(format!("last failed solve: {e}"));
        }
        push("critical_searches".into(), c.critical_searches.to_string());
        push(
            "critical_searches_deferred".into(),
            c.searches_deferred.to_string(),
        );
        push(
            "critical_search_failures".into(),
            c.critical_search_failures.to_string(),
        );
        push(
            "last_critical_search_ms".into(),
            self.last_search_ms
                .map_or("NaN".into(), |v| format!("{v:.1}")),
        );
        push(
            "last_critical_search_load_nm".into(),
            self.last_search_load_nm
                .map_or("NaN".into(), |v| format!("{v:.1}")),
        );
        let running = self.engine.search_in_flight_load_nm();
        push(
            "critical_search_running".into(),
            u8::from(running.is_some()).to_string(),
        );
        push(
            "critical_search_running_load_nm".into(),
            running.map_or("NaN".into(), |v| format!("{v:.1}")),
        );
        push(
            "samples_judged_before_their_search".into(),
            c.held_released_early.to_string(),
        );
        if let Some(e) = &c.last_critical_error {
            problems.push(format!("last failed critical-speed search: {e}"));
        }
        push("time_resets".into(), c.time_resets.to_string());
        push("stale".into(), u8::from(self.engine.is_stale()).to_string());
        push("stale_events".into(), c.stale_events.to_string());
        if let Some(a) = self.engine.assessment() {
            push("watched_pairs".into(), a.pairs.len().to_string());
            push(
                "pairs_with_critical_speed".into(),
                a.pairs
                    .iter()
                    .filter(|p| p.critical.is_some())
                    .count()
                    .to_string(),
            );
            push(
                "critical_window_lo_rpm".into(),
                format!("{:.0}", a.window_rpm.0),
            );
            push(
                "critical_window_hi_rpm".into(),
                format!("{:.0}", a.window_rpm.1),
            );
            push("covered_hz".into(), format!("{:.0}", a.covered_hz));
            push(
                "critical_speeds_load_nm".into(),
                a.criticals_load_nm
                    .map_or("NaN".into(), |v| format!("{v:.1}")),
            );
            push(
                "critical_search_pending".into(),
                u8::from(a.search_pending).to_string(),
            );
            push(
                "pairs_not_covered".into(),
                a.pairs
                    .iter()
                    .filter(|p| p.uncovered.is_some())
                    .count()
                    .to_string(),
            );
            push(
                "speed_trend_rpm_per_s".into(),
                format!("{:.2}", a.speed_trend_rpm_per_s),
            );
        }
        PortStatus {
            values: out,
            problems,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::monitor::engine::PairTarget;
    use crate::monitor::tests::{engine, MS, S, T0};
    use crate::session::MonitorPort;

    #[test]
    fn port_messages_carry_the_whole_state() {
        let (e, _) = engine();
        let mut port = EnginePort::new(e);
        assert!(port.on_load(T0, 400.0).is_empty());
        let out = port.on_speed(T0, 2500.0);
        let modal = out.modal_state.expect("modal");
        assert_eq!(modal.modes.len(), 4);
        assert_eq!(modal.modes[0].kind, "rigid_body");
        assert!(modal.solve_ok);
        assert_eq!(modal.solve_count, 1);
        assert_eq!(modal.header.stamp.to_nanos(), T0);
        let margins = out.margins.expect("margins");
        assert_eq!(margins.margins.len(), 2);
        assert_eq!(margins.worst_level, Level::Error.as_u8());
        let alerts = out.alerts.expect("first state is published");
        assert_eq!(alerts.alerts.len(), 2);
        let a = &alerts.alerts[0];
        assert_eq!(
            (a.order.as_str(), a.mode_index, a.level),
            ("mesh A 1×", 2, Level::Error.as_u8())
        );
        assert!(a.changed);
        assert!(
            a.message.starts_with("ERROR: mesh A 1× × mode 2"),
            "{}",
            a.message
        );
        assert!(a.message.contains("required 26.0 %"), "{}", a.message);
        // The next sample changes nothing: margins yes, alerts no.
        let out = port.on_speed(T0 + 20 * MS, 2501.0);
        assert!(out.margins.is_some() && out.alerts.is_none() && out.modal_state.is_none());
        port.on_speed(T0 + 40 * MS, f64::NAN);
        let status = port.diagnostics();
        assert!(status.problems.is_empty(), "{:?}", status.problems);
        let d = status.values;
        let get = |k: &str| d.iter().find(|(key, _)| key == k).map(|(_, v)| v.clone());
        assert_eq!(get("rejected_speed_nan").as_deref(), Some("1"));
        assert_eq!(get("solves").as_deref(), Some("1"));
        assert_eq!(get("critical_searches").as_deref(), Some("1"));
        assert_eq!(get("stale").as_deref(), Some("0"));
        assert_eq!(get("solve_ok").as_deref(), Some("1"));
        for (k, v) in &d {
            assert!(v.parse::<f64>().is_ok(), "{k} = {v} is not a number");
        }
        assert_eq!(get("watched_pairs").as_deref(), Some("2"));
        assert_eq!(get("critical_window_lo_rpm").as_deref(), Some("0"));
    }

    #[test]
    fn a_coverage_alert_reads_not_covered_with_one_prefix() {
        let (mut e, probe) = engine();
        *probe.covered_hz.lock().expect("lock") = 1700.0;
        e.on_load(T0, 400.0);
        e.on_speed(T0 + S, 2600.0);
        let a = e.assessment().expect("a");
        let coverage = a
            .pairs
            .iter()
            .find(|p| p.target == PairTarget::Coverage)
            .expect("a coverage pair at 2600 rpm");
        let text = alert_message(coverage, 2600.0, 2.0);
        assert!(text.starts_with("WARN: mesh A 1×: not covered"), "{text}");
        assert_eq!(text.matches("WARN").count(), 1, "one prefix: {text}");
    }

    #[test]
    fn margins_are_thinned_to_the_rate_in_stamp_time_and_alerts_are_not() {
        let (e, _) = engine();
        let mut port = EnginePort::new(e);
        port.set_margins_rate_hz(10.0);
        port.on_load(T0, 400.0);
        // 50 speed samples 20 ms apart (1 s): margins at most every 100 ms.
        let mut stamps = Vec::new();
        let mut alerts = 0;
        for k in 0..50 {
            let out = port.on_speed(T0 + k * 20 * MS, 2500.0 + k as f64 * 0.01);
            if let Some(m) = out.margins {
                stamps.push(m.header.stamp.to_nanos() - T0);
            }
            alerts += usize::from(out.alerts.is_some());
        }
        assert_eq!(alerts, 1, "the first state is published at once");
        assert_eq!(stamps.len(), 10, "{stamps:?}");
        assert!(
            stamps.windows(2).all(|w| w[1] - w[0] >= 100 * MS),
            "{stamps:?}"
        );
        // Unlimited (0): every assessed sample.
        let (e, _) = engine();
        let mut port = EnginePort::new(e);
        port.on_load(T0, 400.0);
        let n = (0..50)
            .filter(|k| port.on_speed(T0 + k * 20 * MS, 2500.0).margins.is_some())
            .count();
        assert_eq!(n, 50);
    }
}

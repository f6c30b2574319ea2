//! [`SystemAnalyzer`]: the engine's [`Analyzer`] over the real physics — a modal
//! session on an assembled [`System`] for the reported modes, the critical-speed
//! pipeline of `analysis::critical` for the verdicts, `analysis::margins` for the
//! required margins. The only place in `monitor` that calls into `modal` and
//! `analysis`.
//!
//! Coverage: a search is asked for every mode whose damped frequency a watched order
//! reaches (the engine's band); the modes exist up to the model's highest mode, which
//! is found once (dense) on models small enough for that and taken as unbounded on
//! larger ones, whose highest mode lies decades above any excitation. The engine turns
//! a band above it into "not covered".
//!
//! Must not: cache results (the engine does), read clocks or files.

use super::analyzer::{
    Analyzer, AnalyzerError, CriticalCrossing, ModalSnapshot, ModeInfo, Order, Search,
};
use crate::analysis::{
    self, CriticalOptions, ExcitationOrder, MarginRule, Severity, SeverityOptions, SpeedRegion,
};
use crate::fem::System;
use crate::modal::session::CONTINUATION_MAX_DOF;
use crate::modal::{self, ModalSession, ModeKind, SessionStats, Solver, Want};

/// Coarse Campbell steps of a monitor search over [0, hi]: with the window from
/// standstill to 1.1 × (top speed) × (1 + judged margin), ~5 % of the top speed per
/// step (MAC tracking and brackets; every bracket is then refined to 0.004 rpm).
pub const MONITOR_COARSE_STEPS: usize = 33;

/// The real physics of one machine.
pub struct SystemAnalyzer {
    system: System,
    orders: Vec<ExcitationOrder>,
    solver: Solver,
    /// Session of the reported modes: it continues from solve to solve.
    session: ModalSession,
    /// Highest mode of the model, Hz (+∞ when not computed).
    highest_mode_hz: Option<f64>,
    /// How each critical speed's severity is computed and judged; None: not computed
    /// (every severity unknown — the baseline the benches measure its cost against).
    severity: Option<SeverityOptions>,
}

impl SystemAnalyzer {
    /// Over `system`, with the session's own choice of solver.
    pub fn new(system: System) -> SystemAnalyzer {
        SystemAnalyzer::with_solver(system, Solver::Fast)
    }

    /// As [`SystemAnalyzer::new`] with every modal solve dense (the baseline the
    /// benches compare against).
    pub fn dense_only(system: System) -> SystemAnalyzer {
        SystemAnalyzer::with_solver(system, Solver::Dense)
    }

    fn with_solver(system: System, solver: Solver) -> SystemAnalyzer {
        let orders = analysis::excitation_orders(system.model());
        SystemAnalyzer {
            session: ModalSession::new(solver),
            system,
            orders,
            solver,
            highest_mode_hz: None,
            severity: Some(SeverityOptions::default()),
        }
    }

    /// The same analyzer judging severities with `severity`.
    pub fn with_severity(mut self, severity: SeverityOptions) -> SystemAnalyzer {
        self.severity = Some(severity);
        self
    }

    /// The same analyzer computing no severity (every crossing judged by its margin
    /// alone, as before severities existed): the baseline of the benches.
    pub fn without_severity(mut self) -> SystemAnalyzer {
        self.severity = None;
        self
    }

    /// The system.
    pub fn system(&self) -> &System {
        &self.system
    }

    /// Counters of the reported modes' session.
    pub fn session_stats(&self) -> SessionStats {
        self.session.stats()
    }

    /// The model's highest mode, Hz (dense, once, at standstill and the rated load, or
    /// 0 N·m where the model states none), or +∞ on a model too large for a dense
    /// solve to be worth it. A function of the model alone, so every search's coverage
    /// is the same whichever load was searched first and on which copy of the analyzer
    /// (the node's searcher thread, a replay's searches run ahead).
    fn highest_mode_hz(&mut self) -> f64 {
        if let Some(f) = self.highest_mode_hz {
            return f;
        }
        let load_nm = self.rated_load_nm().unwrap_or(0.0);
        let f = if self.system.dof_count() <= CONTINUATION_MAX_DOF {
            self.system
                .operating_point(0.0, load_nm)
                .ok()
                .and_then(|op| {
                    ModalSession::new(Solver::Fast)
                        .solve(&self.system, &op, &Want::All)
                        .ok()
                })
                .and_then(|r| {
                    r.modes
                        .iter()
                        .filter(|m| !m.overdamped && !m.rigid_body)
                        .map(|m| m.damped_frequency_hz)
                        .reduce(f64::max)
                })
                .unwrap_or(f64::INFINITY)
        } else {
            f64::INFINITY
        };
        self.highest_mode_hz = Some(f);
        f
    }
}

/// The engine's view of one modal mode.
pub fn mode_info(m: &modal::Mode) -> ModeInfo {
    ModeInfo {
        index: m.index as u32,
        frequency_hz: m.frequency_hz,
        damped_frequency_hz: m.damped_frequency_hz,
        damping_ratio: m.damping_ratio,
        log_dec: m.log_dec,
        overdamped: m.overdamped,
        rigid_body: m.rigid_body,
        whirl: m.whirl,
        forward_fraction: m.forward_fraction,
        kind: m.kind,
        energy: m.energy,
    }
}

impl Analyzer for SystemAnalyzer {
    fn orders(&self) -> Vec<Order> {
        self.orders
            .iter()
            .map(|o| Order {
                name: o.name.clone(),
                per_rev: o.per_rev,
            })
            .collect()
    }

    fn solve(
        &mut self,
        speed_rpm: f64,
        load_nm: f64,
        mode_count: usize,
    ) -> Result<ModalSnapshot, AnalyzerError> {
        let error = |reason: String| AnalyzerError::Solve {
            speed_rpm,
            load_nm,
            reason,
        };
        let op = self
            .system
            .operating_point(speed_rpm, load_nm)
            .map_err(|e| error(e.to_string()))?;
        let result = self
            .session
            .solve(&self.system, &op, &Want::Lowest(mode_count))
            .map_err(|e| error(e.to_string()))?;
        Ok(ModalSnapshot {
            speed_rpm,
            load_nm,
            mesh_stiffness_n_per_m: op.mesh_stiffness_n_per_m.clone(),
            modes: result.modes.iter().map(mode_info).collect(),
            verified: result.verified,
        })
    }

    fn critical_speeds(
        &mut self,
        load_nm: f64,
        hi_rpm: f64,
        band_hz: f64,
        orders: &[Order],
    ) -> Result<Search, AnalyzerError> {
        let wanted: Vec<ExcitationOrder> = self
            .orders
            .iter()
            .filter(|o| orders.iter().any(|w| w.name == o.name))
            .cloned()
            .collect();
        let highest = self.highest_mode_hz();
        let options = CriticalOptions {
            coarse_steps: MONITOR_COARSE_STEPS,
            // 5 % above the band: a critical at the band's edge is still bracketed.
            max_frequency_hz: Some(1.05 * band_hz.max(1.0)),
            solver: self.solver,
            ..CriticalOptions::default()
        };
        let search_error = |e: analysis::AnalysisError| AnalyzerError::Search {
            load_nm,
            hi_rpm,
            reason: e.to_string(),
        };
        let found = analysis::critical_speeds_in_window(
            &self.system,
            load_nm,
            0.0,
            hi_rpm,
            &wanted,
            &options,
        )
        .map_err(search_error)?;
        let severities = match &self.severity {
            Some(options) => analysis::severities(&self.system, load_nm, &found, &wanted, options)
                .map_err(search_error)?,
            None => vec![Severity::unknown(); found.len()],
        };
        Ok(Search {
            criticals: found
                .into_iter()
                .zip(severities)
                .map(|(c, severity)| CriticalCrossing {
                    order: c.order,
                    mode_index: c.mode as u32,
                    speed_rpm: c.speed_rpm,
                    frequency_hz: c.frequency_hz,
                    undamped_frequency_hz: c.undamped_frequency_hz,
                    damping_ratio: c.damping_ratio,
                    amplification_factor: c.amplification_factor,
                    whirl: c.whirl,
                    kind: c.kind,
                    severity,
                })
                .collect(),
            covered_hz: highest,
        })
    }

    fn required_margin_percent(&self, critical: &CriticalCrossing, above: bool) -> f64 {
        let region = if above {
            SpeedRegion::AboveUpper
        } else {
            SpeedRegion::BelowMinimum
        };
        analysis::required_margin_percent(
            MarginRule::for_kind(if critical.kind == ModeKind::Torsional {
                ModeKind::Torsional
            } else {
                ModeKind::Lateral
            }),
            region,
            critical.amplification_factor,
            above,
        )
    }

    fn searcher(&self) -> Option<Box<dyn Analyzer>> {
        // The same system, solver, severity options and highest mode (a function of the
        // model, copied so it is not solved again); a session of its own, which no
        // search uses.
        Some(Box::new(SystemAnalyzer {
            system: self.system.clone(),
            orders: self.orders.clone(),
            solver: self.solver,
            session: ModalSession::new(self.solver),
            highest_mode_hz: self.highest_mode_hz,
            severity: self.severity.clone(),
        }))
    }

    fn rated_load_nm(&self) -> Option<f64> {
        let l = self.system.model().operating.rated_load_nm;
        (l.is_finite() && l >= 0.0).then_some(l)
    }

    fn envelope_rpm(&self) -> (f64, f64) {
        let e = &self.system.model().operating;
        (
            e.min_speed_rpm,
            e.trip_speed_rpm.max(e.max_continuous_speed_rpm),
        )
    }
}

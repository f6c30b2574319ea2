//! [`SystemAnalyzer`]: the engine's [`Analyzer`] over the real physics — the
//! modal solver on an assembled [`System`] and `analysis` (excitation orders,
//! API 684/617 margins; critical speeds by `super::search`, which is
//! `analysis::critical`'s method with continued modal solves). With
//! `super::search`, the only place in `monitor` that calls into `analysis`.
//!
//! Modal solves go through one [`Continuation`] (continuation from the last
//! solve, dense re-solve when a check fails: `modal::continuation`). It keeps the last
//! solution only as a starting guess: results equal the dense solve to 1e-6 (in
//! practice 1e-9) whatever the history, so the analyzer stays a function of its
//! arguments in everything the engine decides on.
//!
//! Must not: cache results (the engine does), read clocks or files.

use super::analyzer::{Analyzer, CriticalSpeed, ModalSnapshot, ModeInfo, Order};
use super::config::EngineConfig;
use super::engine::{Engine, EngineError};
use crate::analysis::{self, CriticalOptions, ExcitationOrder, MarginRule, SpeedRegion};
use crate::fem::System;
use crate::modal::{self, ModalOptions, ModeKind, ContinuationOptions, Continuation, ContinuationStats};
use std::sync::Mutex;

/// The real physics of one machine.
pub struct SystemAnalyzer {
    system: System,
    orders: Vec<ExcitationOrder>,
    options: CriticalOptions,
    /// Behind a mutex because [`Analyzer::solve`] takes `&self`; only the engine's
    /// thread ever locks it.
    online: Mutex<Continuation>,
    /// Every solve dense (the baseline the benches compare against).
    dense_only: bool,
}

impl SystemAnalyzer {
    /// Over `system` with the default critical-speed search settings.
    pub fn new(system: System) -> SystemAnalyzer {
        let orders = analysis::excitation_orders(system.model());
        SystemAnalyzer {
            system,
            orders,
            options: CriticalOptions::default(),
            online: Mutex::new(Continuation::new(ContinuationOptions::default())),
            dense_only: false,
        }
    }

    /// As [`SystemAnalyzer::new`] with every modal solve dense (no continuation).
    pub fn dense_only(system: System) -> SystemAnalyzer {
        SystemAnalyzer {
            dense_only: true,
            ..SystemAnalyzer::new(system)
        }
    }

    /// Counters of the online solver (continued vs dense solves).
    pub fn online_stats(&self) -> ContinuationStats {
        self.lock().stats()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Continuation> {
        // A panic while holding the lock cannot leave the solver inconsistent in a way
        // that matters: its state is only a starting guess, and every result is checked.
        self.online.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The dense solve of the lowest `mode_count` modes (no continuation state).
    fn solve_dense(
        &self,
        speed_rpm: f64,
        load_nm: f64,
        mode_count: usize,
    ) -> Result<ModalSnapshot, String> {
        let op = self
            .system
            .operating_point(speed_rpm, load_nm)
            .map_err(|e| e.to_string())?;
        let result = modal::solve(
            &self.system,
            &op,
            &ModalOptions {
                mode_count: Some(mode_count),
            },
        )
        .map_err(|e| e.to_string())?;
        Ok(snapshot(speed_rpm, load_nm, &op, &result))
    }
}

fn snapshot(
    speed_rpm: f64,
    load_nm: f64,
    op: &crate::fem::OperatingPoint,
    result: &modal::ModalResult,
) -> ModalSnapshot {
    ModalSnapshot {
        speed_rpm,
        load_nm,
        mesh_stiffness_n_per_m: op.mesh_stiffness_n_per_m.clone(),
        modes: result.modes.iter().map(mode_info).collect(),
    }
}

impl SystemAnalyzer {
    /// The system.
    pub fn system(&self) -> &System {
        &self.system
    }
}

impl Engine {
    /// The engine over the real physics of `system`.
    pub fn new(system: System, config: EngineConfig) -> Result<Engine, EngineError> {
        Engine::with_analyzer(Box::new(SystemAnalyzer::new(system)), config)
    }
}

/// Our message fields of one modal mode.
pub fn mode_info(m: &modal::Mode) -> ModeInfo {
    ModeInfo {
        index: m.index as u32,
        frequency_hz: m.frequency_hz,
        damped_frequency_hz: m.damped_frequency_hz,
        damping_ratio: m.damping_ratio,
        log_dec: m.log_dec,
        overdamped: m.overdamped,
        rigid_body: m.rigid_body,
        whirl: m.whirl.as_str().to_string(),
        forward_fraction: m.forward_fraction,
        kind: m.kind.as_str().to_string(),
        lateral_energy: m.energy.lateral,
        axial_energy: m.energy.axial,
        torsional_energy: m.energy.torsional,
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
        &self,
        speed_rpm: f64,
        load_nm: f64,
        mode_count: usize,
    ) -> Result<ModalSnapshot, String> {
        if self.dense_only {
            return self.solve_dense(speed_rpm, load_nm, mode_count);
        }
        let op = self
            .system
            .operating_point(speed_rpm, load_nm)
            .map_err(|e| e.to_string())?;
        let mut online = self.lock();
        if online.options().mode_count != mode_count {
            *online = Continuation::new(ContinuationOptions {
                mode_count,
                ..ContinuationOptions::default()
            });
        }
        let (result, _) = online.solve(&self.system, &op).map_err(|e| e.to_string())?;
        Ok(snapshot(speed_rpm, load_nm, &op, &result))
    }

    fn critical_speeds(
        &self,
        load_nm: f64,
        lo_rpm: f64,
        hi_rpm: f64,
        orders: &[Order],
        mode_count: usize,
    ) -> Result<Vec<CriticalSpeed>, String> {
        let wanted: Vec<ExcitationOrder> = self
            .orders
            .iter()
            .filter(|o| orders.iter().any(|w| w.name == o.name))
            .cloned()
            .collect();
        // Band: up to 10 % above the highest of the reported modes at the
        // window's low end (a deterministic solve, so the cached result
        // depends on the arguments only). Modes above it are not watched.
        // Dense, not the online solver: a one-off point far from the running one.
        let low = self.solve_dense(lo_rpm, load_nm, mode_count)?;
        let top_hz = low.modes.iter().map(|m| m.frequency_hz).fold(0.0, f64::max);
        let options = CriticalOptions {
            max_frequency_hz: Some(1.1 * top_hz + 1.0),
            ..self.options.clone()
        };
        let found = super::search::critical_speeds(
            &self.system,
            load_nm,
            lo_rpm,
            hi_rpm,
            &wanted,
            &options,
        )
        .map_err(|e| e.to_string())?;
        Ok(found
            .into_iter()
            .map(|c| CriticalSpeed {
                amplification_factor: super::search::amplification_factor(&c),
                order: c.order,
                speed_rpm: c.speed_rpm,
                frequency_hz: c.mode.damped_frequency_hz,
                undamped_frequency_hz: c.mode.frequency_hz,
                damping_ratio: c.mode.damping_ratio,
                whirl: c.mode.whirl.as_str().to_string(),
                kind: c.mode.kind.as_str().to_string(),
            })
            .collect())
    }

    fn required_margin_percent(&self, critical: &CriticalSpeed, above: bool) -> f64 {
        let kind = if critical.kind == ModeKind::Torsional.as_str() {
            ModeKind::Torsional
        } else {
            ModeKind::Lateral
        };
        let region = if above {
            SpeedRegion::AboveUpper
        } else {
            SpeedRegion::BelowMinimum
        };
        analysis::required_margin_percent(
            MarginRule::for_kind(kind),
            region,
            critical.amplification_factor,
            above,
        )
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

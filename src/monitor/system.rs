//! [`SystemAnalyzer`]: the engine's [`Analyzer`] over the real physics — the
//! modal solver on an assembled [`System`] and `analysis` (excitation orders,
//! critical speeds by root finding, API 684/617 margins). The only place in
//! `monitor` that calls into `analysis`.
//!
//! Must not: cache (the engine does), read clocks or files.

use super::analyzer::{Analyzer, CriticalSpeed, ModalSnapshot, ModeInfo, Order};
use super::config::EngineConfig;
use super::engine::{Engine, EngineError};
use crate::analysis::{self, CriticalOptions, ExcitationOrder, MarginRule, SpeedRegion};
use crate::fem::System;
use crate::modal::{self, ModalOptions, ModeKind};

/// The real physics of one machine.
pub struct SystemAnalyzer {
    system: System,
    orders: Vec<ExcitationOrder>,
    options: CriticalOptions,
}

impl SystemAnalyzer {
    /// Over `system` with the default critical-speed search settings.
    pub fn new(system: System) -> SystemAnalyzer {
        let orders = analysis::excitation_orders(system.model());
        SystemAnalyzer {
            system,
            orders,
            options: CriticalOptions::default(),
        }
    }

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
        Ok(ModalSnapshot {
            speed_rpm,
            load_nm,
            mesh_stiffness_n_per_m: op.mesh_stiffness_n_per_m.clone(),
            modes: result.modes.iter().map(mode_info).collect(),
        })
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
        let low = self.solve(lo_rpm, load_nm, mode_count)?;
        let top_hz = low.modes.iter().map(|m| m.frequency_hz).fold(0.0, f64::max);
        let options = CriticalOptions {
            max_frequency_hz: Some(1.1 * top_hz + 1.0),
            ..self.options.clone()
        };
        let found = analysis::critical_speeds_in_window(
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
                order: c.order,
                speed_rpm: c.speed_rpm,
                frequency_hz: c.frequency_hz,
                undamped_frequency_hz: c.undamped_frequency_hz,
                damping_ratio: c.damping_ratio,
                amplification_factor: c.amplification_factor,
                whirl: c.whirl.as_str().to_string(),
                kind: c.kind.as_str().to_string(),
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

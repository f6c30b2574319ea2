//! The engine's settings: the node parameters it uses plus a few engine
//! constants that are not ROS parameters (documented in
//! `docs/decisions/monitor-0001-engine.md`).
//!
//! Must not: read files or parameters itself; [`EngineConfig::from_params`]
//! takes the already validated [`MonitorParams`].

use crate::ros::MonitorParams;

/// Settings of [`super::Engine`]. Times in seconds of stamp time.
#[derive(Clone, Debug, PartialEq)]
pub struct EngineConfig {
    /// Speed change that triggers a new modal solve, rpm.
    pub speed_deadband_rpm: f64,
    /// Load change that triggers a new modal solve, N·m; also the width of
    /// a load bucket of the critical-speed cache.
    pub load_deadband_nm: f64,
    /// At most this many solves per second of stamp time.
    pub max_recompute_rate_hz: f64,
    /// No valid speed for this long → STALE, s.
    pub stale_timeout_s: f64,
    /// WARN below this × the required margin.
    pub warn_margin_factor: f64,
    /// ERROR below this × the required margin.
    pub error_margin_factor: f64,
    /// Hysteresis of level improvements, margin percentage points.
    pub hysteresis_percent: f64,
    /// A new level must hold this long before it is committed, s.
    pub min_dwell_s: f64,
    /// Orders to watch by name; empty = all.
    pub orders: Vec<String>,
    /// Number of modes solved and reported.
    pub modes: usize,
    /// Speeds above this are absurd, rpm.
    pub max_speed_rpm: f64,
    /// Loads above this are absurd, N·m.
    pub max_load_nm: f64,
    /// Required margin used when API 684 requires less (AF < 2.5 gives 0),
    /// so a well-damped mode still warns when the speed sits on it, %.
    pub required_margin_floor_percent: f64,
    /// Length of the speed-trend regression window, s.
    pub trend_window_s: f64,
    /// |trend| below this counts as steady (time-to-critical +Inf), rpm/s.
    pub trend_deadband_rpm_per_s: f64,
    /// Half-width of the critical-speed search around the current speed as
    /// a fraction of it (the search also always covers the envelope).
    pub critical_window_fraction: f64,
    /// Width of a load bucket of the critical-speed cache, N·m; `None`: the
    /// load deadband.
    pub critical_bucket_nm: Option<f64>,
    /// Load buckets kept in the critical-speed cache.
    pub critical_cache_entries: usize,
    /// A critical speed is attributed to the current mode of nearest
    /// frequency when within this relative distance.
    pub mode_match_tolerance: f64,
}

impl Default for EngineConfig {
    fn default() -> Self {
        EngineConfig::from_params(&MonitorParams::default())
    }
}

impl EngineConfig {
    /// The engine settings of the node parameters.
    pub fn from_params(p: &MonitorParams) -> EngineConfig {
        // The widest WARN threshold is warn_factor × 26 % (API 684 upper cap);
        // beyond it plus the hysteresis no pair can be above OK, so the search
        // window needs no more than that (plus 5 points of slack).
        let window = (p.warn_margin_factor * 26.0 + p.hysteresis_percent + 5.0) / 100.0;
        EngineConfig {
            speed_deadband_rpm: p.speed_deadband_rpm,
            load_deadband_nm: p.load_deadband_nm,
            max_recompute_rate_hz: p.max_recompute_rate_hz,
            stale_timeout_s: p.stale_timeout_s,
            warn_margin_factor: p.warn_margin_factor,
            error_margin_factor: p.error_margin_factor,
            hysteresis_percent: p.hysteresis_percent,
            min_dwell_s: p.min_dwell_s,
            orders: p.orders.clone(),
            modes: p.modes as usize,
            max_speed_rpm: p.max_speed_rpm,
            max_load_nm: p.max_load_nm,
            required_margin_floor_percent: 3.0,
            trend_window_s: 2.0,
            trend_deadband_rpm_per_s: 0.5,
            critical_window_fraction: window.clamp(0.1, 0.9),
            critical_bucket_nm: None,
            critical_cache_entries: 8,
            mode_match_tolerance: 0.10,
        }
    }
}

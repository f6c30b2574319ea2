//! The engine's settings: their meaning, defaults and validation. The node and
//! `replay` fill them from parameters; the engine reads nothing else.
//!
//! Must not: know parameter names, files or messages (the shells map those).

use crate::analysis::SeverityOptions;
use thiserror::Error;

/// Settings of [`super::Engine`]. Times in seconds of stamp time.
#[derive(Clone, Debug, PartialEq)]
pub struct EngineConfig {
    /// Speed change that triggers a new modal solve, rpm.
    pub speed_deadband_rpm: f64,
    /// Load change that triggers a new modal solve, N·m; also the width of a load
    /// bucket of the critical-speed cache unless [`Self::critical_bucket_nm`] is set.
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
    /// Number of modes reported in the modal state (the critical-speed search solves
    /// as many as its band needs, whatever this is).
    pub modes: usize,
    /// Speeds above this are absurd, rpm.
    pub max_speed_rpm: f64,
    /// Loads above this are absurd, N·m.
    pub max_load_nm: f64,
    /// Required margin used when API 684 requires less (AF < 2.5 gives 0), so a
    /// well-damped mode still warns when the speed sits on it, %.
    pub required_margin_floor_percent: f64,
    /// Length of the speed-trend regression window, s.
    pub trend_window_s: f64,
    /// |trend| below this counts as steady (time-to-critical +Inf), rpm/s.
    pub trend_deadband_rpm_per_s: f64,
    /// Width of a load bucket of the critical-speed cache, N·m; `None`: the load
    /// deadband.
    pub critical_bucket_nm: Option<f64>,
    /// Load buckets kept in the critical-speed cache.
    pub critical_cache_entries: usize,
    /// A new critical-speed search starts at most this often, s of stamp time; in
    /// between, a load that needs one is judged from the nearest cached load when that
    /// is within one bucket, and is "not covered" (WARN) otherwise. Bounds the work
    /// per sample whatever the load does.
    pub min_search_interval_s: f64,
    /// How the severity of each critical speed is computed and judged: a pair whose
    /// crossing its order does not excite is reported but not alerted.
    pub severity: SeverityOptions,
}

impl Default for EngineConfig {
    fn default() -> Self {
        EngineConfig {
            speed_deadband_rpm: 5.0,
            load_deadband_nm: 20.0,
            max_recompute_rate_hz: 20.0,
            stale_timeout_s: 2.0,
            warn_margin_factor: 1.5,
            error_margin_factor: 1.0,
            hysteresis_percent: 1.0,
            min_dwell_s: 0.5,
            orders: Vec::new(),
            modes: 30,
            max_speed_rpm: 100_000.0,
            max_load_nm: 1_000_000.0,
            required_margin_floor_percent: 3.0,
            trend_window_s: 2.0,
            trend_deadband_rpm_per_s: 0.5,
            critical_bucket_nm: None,
            critical_cache_entries: 8,
            min_search_interval_s: 0.5,
            severity: SeverityOptions::default(),
        }
    }
}

/// A setting out of range.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("engine setting '{key}': {reason}")]
pub struct ConfigError {
    /// Which (the field name).
    pub key: &'static str,
    /// Why.
    pub reason: String,
}

/// The one cross-field rule of the alert levels: ERROR is at most as wide as WARN
/// (`error_margin_factor` ≤ `warn_margin_factor`). The params layer checks its
/// values with this same function.
pub fn check_margin_factors(warn: f64, error: f64) -> Result<(), ConfigError> {
    if error > warn {
        return Err(ConfigError {
            key: "error_margin_factor",
            reason: format!("must not exceed warn_margin_factor ({warn}), got {error}"),
        });
    }
    Ok(())
}

/// Largest API 684 required margin (the upper-region cap), %.
const LARGEST_REQUIRED_MARGIN_PERCENT: f64 = 26.0;

impl EngineConfig {
    /// Checks every setting; the first one out of range is the error.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let positive = |key: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ConfigError {
                    key,
                    reason: format!("must be finite and > 0, got {v}"),
                })
            }
        };
        let non_negative = |key: &'static str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(ConfigError {
                    key,
                    reason: format!("must be finite and >= 0, got {v}"),
                })
            }
        };
        positive("max_recompute_rate_hz", self.max_recompute_rate_hz)?;
        positive("stale_timeout_s", self.stale_timeout_s)?;
        positive("max_speed_rpm", self.max_speed_rpm)?;
        positive("max_load_nm", self.max_load_nm)?;
        positive("warn_margin_factor", self.warn_margin_factor)?;
        positive("error_margin_factor", self.error_margin_factor)?;
        non_negative("speed_deadband_rpm", self.speed_deadband_rpm)?;
        non_negative("load_deadband_nm", self.load_deadband_nm)?;
        non_negative("min_dwell_s", self.min_dwell_s)?;
        non_negative("hysteresis_percent", self.hysteresis_percent)?;
        non_negative(
            "required_margin_floor_percent",
            self.required_margin_floor_percent,
        )?;
        non_negative("trend_window_s", self.trend_window_s)?;
        non_negative("trend_deadband_rpm_per_s", self.trend_deadband_rpm_per_s)?;
        non_negative("min_search_interval_s", self.min_search_interval_s)?;
        if let Some(w) = self.critical_bucket_nm {
            non_negative("critical_bucket_nm", w)?;
        }
        check_margin_factors(self.warn_margin_factor, self.error_margin_factor)?;
        if self.modes == 0 {
            return Err(ConfigError {
                key: "modes",
                reason: "must be at least 1".into(),
            });
        }
        self.severity.check().map_err(|e| ConfigError {
            key: "severity",
            reason: e.to_string(),
        })?;
        Ok(())
    }

    /// How far (as a fraction of the speed) a critical speed can be from the speed and
    /// still make a pair other than OK: the widest WARN threshold, warn_factor × the
    /// largest required margin (26 % or the floor), plus the hysteresis, plus 5
    /// points so a search window that ends there is never the deciding edge.
    pub fn judged_margin_fraction(&self) -> f64 {
        let widest = self.warn_margin_factor
            * LARGEST_REQUIRED_MARGIN_PERCENT.max(self.required_margin_floor_percent);
        (widest + self.hysteresis_percent + 5.0) / 100.0
    }

    /// Width of a load bucket, N·m.
    pub fn bucket_width_nm(&self) -> f64 {
        self.critical_bucket_nm.unwrap_or(self.load_deadband_nm)
    }
}

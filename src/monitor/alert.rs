//! The alert state machine of one (order, critical speed) pair.
//!
//! Levels: OK < WARN < ERROR (< STALE, set from outside by [`AlertMachine::force`]). With `req = max(required, floor)`:
//! ERROR when |margin| < error_factor·req, WARN when < warn_factor·req.
//! Worsening uses those thresholds; improving needs the margin to exceed
//! the threshold by `hysteresis_percent` points. A new level must be the
//! candidate for `min_dwell` of stamp time (every evaluation in between
//! agreeing on the direction, worse or better) before it is committed;
//! the level committed is the candidate at that moment.
//!
//! Must not: read clocks; time is the stamps passed in.

use super::Level;

/// Thresholds shared by all pairs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Thresholds {
    /// WARN below this × required.
    pub warn_factor: f64,
    /// ERROR below this × required.
    pub error_factor: f64,
    /// Margin points needed beyond a threshold to improve.
    pub hysteresis_percent: f64,
    /// Required margin at least this, %.
    pub floor_percent: f64,
}

impl Thresholds {
    /// The required margin actually used, %.
    pub fn effective_required(&self, required_percent: f64) -> f64 {
        if required_percent.is_finite() {
            required_percent.max(self.floor_percent)
        } else {
            self.floor_percent
        }
    }

    /// Level of |margin| with the thresholds shifted up by `shift` points.
    fn level(&self, margin_abs: f64, required_percent: f64, shift: f64) -> Level {
        let req = self.effective_required(required_percent);
        if margin_abs < self.error_factor * req + shift {
            Level::Error
        } else if margin_abs < self.warn_factor * req + shift {
            Level::Warn
        } else {
            Level::Ok
        }
    }

    /// Level without hysteresis (`None` margin = no critical speed = OK).
    pub fn raw_level(&self, margin_abs: Option<f64>, required_percent: f64) -> Level {
        match margin_abs {
            Some(m) if !m.is_nan() => self.level(m, required_percent, 0.0),
            _ => Level::Ok,
        }
    }

    /// The level a pair at `current` moves towards.
    pub fn candidate(
        &self,
        current: Level,
        margin_abs: Option<f64>,
        required_percent: f64,
    ) -> Level {
        let raw = self.raw_level(margin_abs, required_percent);
        if raw >= current {
            return raw;
        }
        let with_hysteresis = match margin_abs {
            Some(m) if !m.is_nan() => self.level(m, required_percent, self.hysteresis_percent),
            _ => Level::Ok,
        };
        with_hysteresis.min(current)
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Pending {
    since_ns: i64,
    worse: bool,
}

/// State of one pair.
#[derive(Clone, Debug, PartialEq)]
pub struct AlertMachine {
    level: Level,
    previous_level: Level,
    pending: Option<Pending>,
    last_change_ns: Option<i64>,
}

impl AlertMachine {
    /// Starting at `level`.
    pub fn new(level: Level) -> AlertMachine {
        AlertMachine {
            level,
            previous_level: level,
            pending: None,
            last_change_ns: None,
        }
    }

    /// Committed level.
    pub fn level(&self) -> Level {
        self.level
    }

    /// Level before the last change.
    pub fn previous_level(&self) -> Level {
        self.previous_level
    }

    /// Stamp of the last committed change.
    pub fn last_change_ns(&self) -> Option<i64> {
        self.last_change_ns
    }

    /// Since when a change is pending, if one is.
    pub fn pending_since_ns(&self) -> Option<i64> {
        self.pending.map(|p| p.since_ns)
    }

    /// Drops a pending change (time jumped).
    pub fn clear_pending(&mut self) {
        self.pending = None;
    }

    /// Sets the level at once (STALE, recovery, first assessment); true when it changed.
    pub fn force(&mut self, level: Level, stamp_ns: i64) -> bool {
        self.pending = None;
        if level == self.level {
            return false;
        }
        self.previous_level = self.level;
        self.level = level;
        self.last_change_ns = Some(stamp_ns);
        true
    }

    /// One evaluation at `stamp_ns`; true when the level changed.
    pub fn update(
        &mut self,
        stamp_ns: i64,
        margin_abs: Option<f64>,
        required_percent: f64,
        thresholds: &Thresholds,
        dwell_ns: i64,
    ) -> bool {
        let target = thresholds.candidate(self.level, margin_abs, required_percent);
        if target == self.level {
            self.pending = None;
            return false;
        }
        let worse = target > self.level;
        let since_ns = match self.pending {
            Some(p) if p.worse == worse => p.since_ns,
            _ => {
                self.pending = Some(Pending {
                    since_ns: stamp_ns,
                    worse,
                });
                stamp_ns
            }
        };
        if stamp_ns.saturating_sub(since_ns) >= dwell_ns {
            self.force(target, stamp_ns)
        } else {
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TH: Thresholds = Thresholds {
        warn_factor: 1.5,
        error_factor: 1.0,
        hysteresis_percent: 1.0,
        floor_percent: 3.0,
    };
    const MS: i64 = 1_000_000;

    #[test]
    fn thresholds_floor_and_hysteresis() {
        // required 10 %: ERROR < 10, WARN < 15.
        assert_eq!(TH.raw_level(Some(9.9), 10.0), Level::Error);
        assert_eq!(TH.raw_level(Some(10.0), 10.0), Level::Warn);
        assert_eq!(TH.raw_level(Some(14.9), 10.0), Level::Warn);
        assert_eq!(TH.raw_level(Some(15.0), 10.0), Level::Ok);
        assert_eq!(TH.raw_level(None, 10.0), Level::Ok);
        // required 0 (AF < 2.5): floor 3 % → ERROR < 3, WARN < 4.5.
        assert_eq!(TH.raw_level(Some(2.9), 0.0), Level::Error);
        assert_eq!(TH.raw_level(Some(4.4), 0.0), Level::Warn);
        assert_eq!(TH.raw_level(Some(4.5), 0.0), Level::Ok);
        // From ERROR, 10.5 is not enough to improve (needs 11), 11 is.
        assert_eq!(TH.candidate(Level::Error, Some(10.5), 10.0), Level::Error);
        assert_eq!(TH.candidate(Level::Error, Some(11.0), 10.0), Level::Warn);
        assert_eq!(TH.candidate(Level::Warn, Some(15.5), 10.0), Level::Warn);
        assert_eq!(TH.candidate(Level::Warn, Some(16.0), 10.0), Level::Ok);
        assert_eq!(TH.candidate(Level::Error, Some(50.0), 10.0), Level::Ok);
    }

    #[test]
    fn dwell_delays_a_change_and_a_blip_does_not_change_the_level() {
        let mut m = AlertMachine::new(Level::Ok);
        // A 60 ms dip below the WARN threshold with a 500 ms dwell: no change.
        assert!(!m.update(0, Some(12.0), 10.0, &TH, 500 * MS));
        assert_eq!(m.pending_since_ns(), Some(0));
        assert!(!m.update(60 * MS, Some(12.0), 10.0, &TH, 500 * MS));
        assert!(!m.update(80 * MS, Some(20.0), 10.0, &TH, 500 * MS));
        assert_eq!(m.pending_since_ns(), None);
        assert_eq!(m.level(), Level::Ok);
        // Held for 500 ms: WARN committed at exactly 500 ms after it began.
        for k in 0..=25 {
            let changed = m.update(1000 * MS + k * 20 * MS, Some(12.0), 10.0, &TH, 500 * MS);
            assert_eq!(changed, k == 25, "k = {k}");
        }
        assert_eq!(m.level(), Level::Warn);
        assert_eq!(m.last_change_ns(), Some(1500 * MS));
        // Worsening further to ERROR while a worsening is pending keeps the start.
        let mut m = AlertMachine::new(Level::Ok);
        m.update(0, Some(12.0), 10.0, &TH, 500 * MS);
        m.update(300 * MS, Some(5.0), 10.0, &TH, 500 * MS);
        assert!(m.update(500 * MS, Some(5.0), 10.0, &TH, 500 * MS));
        assert_eq!(m.level(), Level::Error);
        assert_eq!(m.previous_level(), Level::Ok);
    }

    #[test]
    fn noisy_margin_at_a_threshold_does_not_chatter() {
        let mut m = AlertMachine::new(Level::Ok);
        let mut changes = 0;
        // Margin oscillating ±0.8 points around the WARN threshold (15 %) every sample.
        for k in 0..1000 {
            let margin = 15.0 + if k % 2 == 0 { 0.8 } else { -0.8 };
            if m.update(k * 20 * MS, Some(margin), 10.0, &TH, 0) {
                changes += 1;
            }
        }
        // Dwell 0: first dip → WARN; the peaks at 15.8 < 16 never clear it.
        assert_eq!(changes, 1);
        assert_eq!(m.level(), Level::Warn);
    }

    #[test]
    fn force_sets_stale_and_back() {
        let mut m = AlertMachine::new(Level::Warn);
        assert!(m.force(Level::Stale, 7));
        assert_eq!((m.level(), m.previous_level()), (Level::Stale, Level::Warn));
        assert!(!m.force(Level::Stale, 8));
        assert!(m.force(Level::Ok, 9));
        assert_eq!(m.last_change_ns(), Some(9));
    }
}

//! Speed trend: least-squares slope of the speed over a sliding window of
//! stamp time (rpm/s). A regression, not a differentiated EWMA, because the
//! sample-to-sample difference of a noisy encoder is mostly noise: over 2 s
//! at 50 Hz with σ = 2 rpm the slope's σ is about 0.35 rpm/s.
//!
//! Memory: at most [`MAX_SAMPLES`] samples (2 s at 4 kHz), whatever the stamps:
//! samples that share a stamp never age out of the window, so the count is
//! bounded as well, the oldest going first.
//!
//! Must not: read clocks; time is the samples' stamps.

use std::collections::VecDeque;

/// Most samples the window holds.
pub const MAX_SAMPLES: usize = 8192;

/// Sliding-window slope estimator.
#[derive(Clone, Debug)]
pub struct Trend {
    window_ns: i64,
    samples: VecDeque<(i64, f64)>,
}

impl Trend {
    /// A window of `window_s` seconds.
    pub fn new(window_s: f64) -> Trend {
        Trend {
            window_ns: (window_s.max(0.0) * 1e9) as i64,
            samples: VecDeque::new(),
        }
    }

    /// Adds a sample; drops those older than the window.
    pub fn push(&mut self, stamp_ns: i64, speed_rpm: f64) {
        if self.samples.len() >= MAX_SAMPLES {
            self.samples.pop_front();
        }
        self.samples.push_back((stamp_ns, speed_rpm));
        while let Some(&(t, _)) = self.samples.front() {
            if stamp_ns.saturating_sub(t) > self.window_ns {
                self.samples.pop_front();
            } else {
                break;
            }
        }
    }

    /// Forgets everything (time jumped).
    pub fn clear(&mut self) {
        self.samples.clear();
    }

    /// Slope in rpm/s; 0 with fewer than two samples or no time span.
    pub fn rpm_per_s(&self) -> f64 {
        let n = self.samples.len();
        if n < 2 {
            return 0.0;
        }
        let Some(&(t_ref, _)) = self.samples.back() else {
            return 0.0;
        };
        let nf = n as f64;
        let (mut st, mut sv) = (0.0, 0.0);
        for &(t, v) in &self.samples {
            st += (t - t_ref) as f64 * 1e-9;
            sv += v;
        }
        let (mt, mv) = (st / nf, sv / nf);
        let (mut stt, mut stv) = (0.0, 0.0);
        for &(t, v) in &self.samples {
            let dt = (t - t_ref) as f64 * 1e-9 - mt;
            stt += dt * dt;
            stv += dt * (v - mv);
        }
        // Guards a window whose samples share one stamp.
        if stt < 1e-12 {
            0.0
        } else {
            stv / stt
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_of_a_ramp_and_window() {
        let mut t = Trend::new(2.0);
        for k in 0..500 {
            // 21.7 rpm/s ramp, 50 Hz
            t.push(k * 20_000_000, 2000.0 + 21.7 * k as f64 * 0.02);
        }
        assert!((t.rpm_per_s() - 21.7).abs() < 1e-9, "{}", t.rpm_per_s());
        assert_eq!(t.samples.len(), 101, "2 s at 50 Hz, both ends kept");
        t.clear();
        assert_eq!(t.rpm_per_s(), 0.0);
        t.push(0, 1.0);
        t.push(0, 2.0);
        assert_eq!(t.rpm_per_s(), 0.0, "no time span");
    }

    #[test]
    fn a_stuck_stamp_keeps_the_window_bounded() {
        // A publisher whose header stamp never moves: nothing ages out by time.
        let mut t = Trend::new(2.0);
        for k in 0..3 * MAX_SAMPLES {
            t.push(1_000, k as f64);
        }
        assert_eq!(t.samples.len(), MAX_SAMPLES);
        assert_eq!(
            t.samples.front().map(|s| s.1),
            Some((2 * MAX_SAMPLES) as f64)
        );
        assert_eq!(t.rpm_per_s(), 0.0, "no time span");
        // Stamps at the ends of the i64 range: no overflow, the old one ages out.
        t.clear();
        t.push(i64::MIN, 1.0);
        t.push(i64::MAX, 2.0);
        assert_eq!(t.samples.len(), 1);
    }
}

//! The Campbell diagram as the dashboard shows it: the tracks of one sweep at
//! one load, the excitation-order lines, and the current operating point, in
//! a JSON message a Foxglove Plot panel draws with one shared x array.
//!
//! Owns the sweep grid of the dashboard and the message layout; the modes come
//! from [`mod@crate::analysis::campbell`] unchanged (same solver session, same
//! checks as the `campbell` command).
//!
//! Plot layout (`plot`): Foxglove's Plot panel in "current custom" x mode pairs
//! every series with one x array index by index and leaves a gap at a `null`.
//! So `plot.x_rpm` is the concatenation of one segment per track (the sweep
//! speeds), one per order line (0 and the top speed) and one for the operating
//! point (the current speed once per order), each segment followed by a `null`;
//! `plot.modes_hz`, `plot.orders_hz` and `plot.operating_point_hz` hold values
//! only on their own segments. Three series draw the whole diagram.

use crate::analysis::campbell::{campbell, Campbell, CampbellOptions};
use crate::analysis::orders::{excitation_orders, ExcitationOrder};
use crate::analysis::{linspace, AnalysisError};
use crate::fem::System;
use crate::modal::Solver;
use serde::Serialize;

/// Speed steps of the dashboard's sweep (0 to the top speed).
pub const SWEEP_STEPS: usize = 121;
/// The sweep reaches this multiple of the envelope's trip speed.
pub const TOP_SPEED_FACTOR: f64 = 1.15;
/// The frequency band reaches this multiple of the highest order at the top speed.
pub const BAND_FACTOR: f64 = 1.2;

/// One track as the dashboard shows it.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewTrack {
    /// "mode 14 torsional", "modes 27–28 lateral forward": the mode numbers the
    /// track has over the sweep, as `modal`, `critical-speeds` and
    /// `CriticalSpeedMargin.mode_index` number modes.
    pub label: String,
    /// Damped frequency per sweep speed (NaN where absent), Hz.
    pub frequencies_hz: Vec<f64>,
    /// The mode number at each sweep speed (None where absent).
    pub mode_index: Vec<Option<u32>>,
}

/// One sweep at one load, ready to be shown with any operating point.
#[derive(Clone, Debug, PartialEq)]
pub struct CampbellView {
    /// Input torque of the sweep, N·m.
    pub load_nm: f64,
    /// Reference-shaft speeds, rpm.
    pub speeds_rpm: Vec<f64>,
    /// Every track of the sweep.
    pub tracks: Vec<ViewTrack>,
    /// The model's excitation orders.
    pub orders: Vec<ExcitationOrder>,
}

impl CampbellView {
    /// The sweep of `system` at `load_nm` over 0 ‥ [`TOP_SPEED_FACTOR`] × trip speed,
    /// every mode in the band up to [`BAND_FACTOR`] × the highest order at the top
    /// speed — so every mode a margins entry can name (the engine judges the
    /// critical speeds of every order over the envelope) — on the fast solver path
    /// (checked as always).
    pub fn compute(system: &System, load_nm: f64) -> Result<Self, AnalysisError> {
        let model = system.model();
        let top = TOP_SPEED_FACTOR * model.operating.trip_speed_rpm;
        let orders = excitation_orders(model);
        let band = BAND_FACTOR
            * orders
                .iter()
                .map(|o| o.frequency_hz(top))
                .fold(0.0_f64, f64::max);
        let options = CampbellOptions {
            max_frequency_hz: if band > 0.0 { band } else { f64::INFINITY },
            solver: Solver::Fast,
            // The node's own solves keep the other core; the dashboard waits.
            parallel: false,
            ..CampbellOptions::default()
        };
        let sweep = campbell(system, load_nm, &linspace(0.0, top, SWEEP_STEPS), &options)?;
        Ok(Self::from_sweep(&sweep, orders))
    }

    /// The view of a finished sweep.
    pub fn from_sweep(sweep: &Campbell, orders: Vec<ExcitationOrder>) -> Self {
        let tracks = sweep
            .tracks
            .iter()
            .map(|t| ViewTrack {
                label: track_label(t),
                frequencies_hz: t.frequencies_hz.clone(),
                mode_index: t.mode_index.iter().map(|i| i.map(|i| i as u32)).collect(),
            })
            .collect();
        CampbellView {
            load_nm: sweep.load_nm,
            speeds_rpm: sweep.speeds_rpm.clone(),
            tracks,
            orders,
        }
    }

    /// The message at an operating point (speed in rpm, load in N·m, as the latest
    /// margins message states them).
    pub fn message(&self, speed_rpm: f64, load_nm: f64) -> CampbellMessage {
        let top = self.speeds_rpm.last().copied().unwrap_or(0.0);
        let mut plot = PlotSeries::default();
        for t in &self.tracks {
            for (s, f) in self.speeds_rpm.iter().zip(&t.frequencies_hz) {
                plot.point(*s, Some(*f).filter(|f| f.is_finite()), None, None);
            }
            plot.gap();
        }
        for o in &self.orders {
            plot.point(0.0, None, Some(0.0), None);
            plot.point(top, None, Some(o.frequency_hz(top)), None);
            plot.gap();
        }
        let at_speed: Vec<OrderAtSpeed> = self
            .orders
            .iter()
            .map(|o| OrderAtSpeed {
                name: o.name.clone(),
                frequency_hz: o.frequency_hz(speed_rpm),
            })
            .collect();
        for o in &at_speed {
            plot.point(speed_rpm.abs(), None, None, Some(o.frequency_hz));
        }
        plot.gap();
        CampbellMessage {
            sweep_load_nm: self.load_nm,
            speed_rpm,
            load_nm,
            speeds_rpm: self.speeds_rpm.clone(),
            tracks: self
                .tracks
                .iter()
                .map(|t| TrackSeries {
                    label: t.label.clone(),
                    frequency_hz: t
                        .frequencies_hz
                        .iter()
                        .map(|f| Some(*f).filter(|f| f.is_finite()))
                        .collect(),
                    mode_index: t.mode_index.clone(),
                })
                .collect(),
            orders: at_speed,
            plot,
        }
    }
}

/// "mode n kind whirl" (or "modes a–b …" where the track's mode number changes
/// over the sweep) of a track, from its most frequent kind and whirl.
fn track_label(t: &crate::analysis::campbell::Track) -> String {
    fn most<T: Copy + PartialEq>(items: impl Iterator<Item = T>) -> Option<T> {
        let all: Vec<T> = items.collect();
        all.iter()
            .copied()
            .max_by_key(|a| all.iter().filter(|b| *b == a).count())
    }
    let kind = most(t.kind.iter().flatten().copied()).map_or("", |k| k.as_str());
    let whirl = most(t.whirl.iter().flatten().copied())
        .filter(|w| *w != crate::modal::Whirl::None)
        .map_or(String::new(), |w| format!(" {}", w.as_str()));
    format!("{} {kind}{whirl}", t.mode_label())
}

/// The JSON message of the Campbell channel.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CampbellMessage {
    /// Input torque the tracks were computed at, N·m.
    pub sweep_load_nm: f64,
    /// Current reference-shaft speed, rpm.
    pub speed_rpm: f64,
    /// Current input torque, N·m.
    pub load_nm: f64,
    /// Sweep speeds, rpm.
    pub speeds_rpm: Vec<f64>,
    /// Damped frequency of each track per sweep speed, Hz (null where absent).
    pub tracks: Vec<TrackSeries>,
    /// Each order's frequency at the current speed.
    pub orders: Vec<OrderAtSpeed>,
    /// The three Plot-panel series on one x array (module docs).
    pub plot: PlotSeries,
}

/// One track of the sweep.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrackSeries {
    pub label: String,
    pub frequency_hz: Vec<Option<f64>>,
    /// Mode number per sweep speed, as `CriticalSpeedMargin.mode_index` numbers modes.
    pub mode_index: Vec<Option<u32>>,
}

/// One excitation order at the current speed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OrderAtSpeed {
    pub name: String,
    pub frequency_hz: f64,
}

/// Series sharing `x_rpm` index by index; `null` ends a segment.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PlotSeries {
    pub x_rpm: Vec<Option<f64>>,
    pub modes_hz: Vec<Option<f64>>,
    pub orders_hz: Vec<Option<f64>>,
    pub operating_point_hz: Vec<Option<f64>>,
}

impl PlotSeries {
    fn point(&mut self, x: f64, mode: Option<f64>, order: Option<f64>, op: Option<f64>) {
        self.x_rpm.push(Some(x));
        self.modes_hz.push(mode);
        self.orders_hz.push(order);
        self.operating_point_hz.push(op);
    }

    fn gap(&mut self) {
        self.x_rpm.push(None);
        self.modes_hz.push(None);
        self.orders_hz.push(None);
        self.operating_point_hz.push(None);
    }
}

/// JSON schema of [`CampbellMessage`] (for the channel advertisement).
pub const CAMPBELL_JSON_SCHEMA: &str = r#"{
  "title": "geared_rotor_monitor Campbell diagram",
  "type": "object",
  "properties": {
    "sweep_load_nm": {"type": "number"},
    "speed_rpm": {"type": "number"},
    "load_nm": {"type": "number"},
    "speeds_rpm": {"type": "array", "items": {"type": "number"}},
    "tracks": {"type": "array", "items": {"type": "object", "properties": {
      "label": {"type": "string"},
      "frequency_hz": {"type": "array", "items": {"type": ["number", "null"]}},
      "mode_index": {"type": "array", "items": {"type": ["integer", "null"]}}}}},
    "orders": {"type": "array", "items": {"type": "object", "properties": {
      "name": {"type": "string"}, "frequency_hz": {"type": "number"}}}},
    "plot": {"type": "object", "properties": {
      "x_rpm": {"type": "array", "items": {"type": ["number", "null"]}},
      "modes_hz": {"type": "array", "items": {"type": ["number", "null"]}},
      "orders_hz": {"type": "array", "items": {"type": ["number", "null"]}},
      "operating_point_hz": {"type": "array", "items": {"type": ["number", "null"]}}}}
  }
}"#;

#[cfg(test)]
mod tests {
    use super::*;

    fn view() -> CampbellView {
        CampbellView {
            load_nm: 100.0,
            speeds_rpm: vec![0.0, 500.0, 1000.0],
            tracks: vec![
                ViewTrack {
                    label: "mode 2 lateral forward".into(),
                    frequencies_hz: vec![10.0, 11.0, 12.0],
                    mode_index: vec![Some(2); 3],
                },
                ViewTrack {
                    label: "modes 3–4 torsional".into(),
                    frequencies_hz: vec![f64::NAN, 30.0, 31.0],
                    mode_index: vec![None, Some(3), Some(4)],
                },
            ],
            orders: vec![
                ExcitationOrder {
                    name: "mesh A 1×".into(),
                    per_rev: 30.0,
                    source: Default::default(),
                },
                ExcitationOrder {
                    name: "input shaft 1×".into(),
                    per_rev: 1.0,
                    source: Default::default(),
                },
            ],
        }
    }

    #[test]
    fn plot_series_share_one_x_array_and_break_at_nulls() {
        let m = view().message(600.0, 90.0);
        let p = &m.plot;
        // 2 tracks × (3 + gap) + 2 orders × (2 + gap) + (2 points + gap).
        assert_eq!(p.x_rpm.len(), 2 * 4 + 2 * 3 + 3);
        for s in [&p.modes_hz, &p.orders_hz, &p.operating_point_hz] {
            assert_eq!(s.len(), p.x_rpm.len());
            // No value where x is a gap.
            assert!(s
                .iter()
                .zip(&p.x_rpm)
                .all(|(v, x)| x.is_some() || v.is_none()));
        }
        // Exactly one series has a value at each x.
        for i in 0..p.x_rpm.len() {
            let n = [&p.modes_hz, &p.orders_hz, &p.operating_point_hz]
                .iter()
                .filter(|s| s[i].is_some())
                .count();
            assert!(n <= 1, "index {i}");
        }
        // The absent first point of track 1 is a gap, not a zero.
        assert_eq!(p.modes_hz[4], None);
        assert_eq!(p.modes_hz[5], Some(30.0));
        // The operating point: the current speed once per order, at f = per_rev·N/60.
        let op: Vec<(f64, f64)> = p
            .x_rpm
            .iter()
            .zip(&p.operating_point_hz)
            .filter_map(|(x, y)| Some(((*x)?, (*y)?)))
            .collect();
        assert_eq!(op, vec![(600.0, 300.0), (600.0, 10.0)]);
        // Order lines from 0 to the top speed.
        assert_eq!(p.orders_hz[8..10], [Some(0.0), Some(500.0)]);
        assert_eq!(m.orders[0].frequency_hz, 300.0);
        assert_eq!(m.tracks[1].frequency_hz[0], None);
    }
}

//! Resonance peaks of a measured run-up (or coast-down): vibration amplitude against
//! reference shaft speed, binned, and the peaks that stand out, each with its speed
//! refined by a parabola and a damping ratio from its half-power width.
//!
//! Owns: the speed bins ([`RunUpBins`], filled one sample at a time so memory grows
//! with the speed range, not the recording's length), the peak rule
//! ([`PeakRule`]) and the peak measures ([`ResonancePeak`]).
//!
//! **Bins**: |speed| / `bin_width_rpm`, floored; a bin keeps its largest amplitude,
//! the speed of that sample, its sample count and the mean of the loads known at
//! its samples. Only occupied bins count below ("neighbours" skip empty bins).
//!
//! **Run-up**: the occupied bins span at least [`PeakRule::min_sweep_bins`] bins
//! (default 10: 100 rpm at the default 10 rpm bins); otherwise the speed never
//! moved and there is nothing to find ([`RunUp::swept`] false, no peaks).
//!
//! **Peak rule**: a bin is a resonance peak when
//! 1. it is a local maximum with an occupied neighbour on each side (larger than the
//!    lower neighbour, at least the upper one: a plateau counts once), so a maximum
//!    at either end of the run is not a resonance found *in* the run;
//! 2. its prominence — its amplitude minus the higher of the lowest amplitudes
//!    between it and the nearest higher bin on either side (or the run's end) — is
//!    positive and at least [`PeakRule::prominence_factor`] (default 2) × the median
//!    bin amplitude: it stands out of the run's background, and the small wiggles
//!    of noise on the flank of a larger peak do not;
//! 3. its top — the contiguous bins around it at or above the half-power level
//!    (peak / √2) — has at least [`PeakRule::min_top_bins`] bins (default 2) and
//!    [`PeakRule::min_top_samples`] samples (default 5): one outlier sample lifts one
//!    bin only and makes no resonance.
//!
//! **Speed and amplitude**: the vertex of the parabola through the three points
//! (speed of the maximum sample, maximum amplitude) of the peak bin and its two
//! neighbours, clamped between the neighbours; the peak bin's own point when the
//! three are not concave. Each point is a measured sample, so the vertex is not
//! biased by where a maximum falls in its bin.
//!
//! **Damping** (half-power method, single-degree-of-freedom): the half-power speeds
//! N₁ < N₂ where the amplitude falls to peak / √2, linearly interpolated between
//! bin points, and ζ ≈ (N₂ − N₁) / (2 N) (exact to O(ζ²) for |H| = 1/√((1−r²)² +
//! (2ζr)²)). Given only when both half-power points lie inside the run and each is
//! reached before any bin higher than the peak; the level is measured from zero, so
//! a peak on a high background gives too large a ζ.
//!
//! **Load**: the mean load of the samples in the three bins of the parabola.
//!
//! Must not: read bags, decode messages, write files or print (the replay shell
//! does); nothing here knows about topics.

use std::collections::BTreeMap;

use serde::Serialize;

use super::AnalysisError;

/// Which peaks count (see the module doc for the rule).
#[derive(Debug, Clone, PartialEq)]
pub struct PeakRule {
    /// A peak's prominence must be at least this × the median bin amplitude.
    pub prominence_factor: f64,
    /// Bins of a peak's top (at or above its half-power level), at least.
    pub min_top_bins: usize,
    /// Samples in those bins, at least.
    pub min_top_samples: u64,
    /// Bins the occupied speed range must span to be a run-up.
    pub min_sweep_bins: usize,
}

impl Default for PeakRule {
    fn default() -> Self {
        PeakRule {
            prominence_factor: 2.0,
            min_top_bins: 2,
            min_top_samples: 5,
            min_sweep_bins: 10,
        }
    }
}

/// One speed bin.
#[derive(Debug, Clone, Copy)]
struct Bin {
    max_amplitude: f64,
    /// Speed of the sample with the largest amplitude, rpm.
    speed_at_max_rpm: f64,
    samples: u64,
    load_sum_nm: f64,
    load_samples: u64,
}

/// Vibration amplitude against reference shaft speed, binned as samples arrive.
#[derive(Debug, Clone)]
pub struct RunUpBins {
    bin_width_rpm: f64,
    bins: BTreeMap<i64, Bin>,
    samples: u64,
    rejected: u64,
    /// Lowest and highest |speed| binned, rpm.
    speed_range_rpm: Option<(f64, f64)>,
}

/// One resonance peak of a run-up.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResonancePeak {
    /// Reference shaft speed of the peak (parabola vertex), rpm.
    pub speed_rpm: f64,
    /// Amplitude at the vertex, in the vibration topic's unit.
    pub amplitude: f64,
    /// Prominence above the surrounding background, same unit.
    pub prominence: f64,
    /// The half-power speeds (N₁, N₂), rpm, when both lie inside the run.
    pub half_power_rpm: Option<(f64, f64)>,
    /// ζ ≈ (N₂ − N₁) / (2 N), when both half-power points lie inside the run.
    pub damping_ratio: Option<f64>,
    /// Mean load of the samples in the peak's three bins, N·m (`None`: no load known).
    pub load_nm: Option<f64>,
    /// Samples in the peak's top (the bins at or above its half-power level).
    pub top_samples: u64,
}

/// What a run-up shows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunUp {
    /// The speed moved over at least [`PeakRule::min_sweep_bins`] bins.
    pub swept: bool,
    /// Lowest and highest |speed| of a sample, rpm (`None`: no samples).
    pub speed_range_rpm: Option<(f64, f64)>,
    /// Samples binned.
    pub samples: u64,
    /// Occupied bins.
    pub bins: usize,
    /// Median of the bins' amplitudes (the background the prominence is measured by).
    pub median_amplitude: f64,
    /// The peaks, by speed.
    pub peaks: Vec<ResonancePeak>,
}

impl RunUpBins {
    /// Empty bins of `bin_width_rpm` (finite, > 0).
    pub fn new(bin_width_rpm: f64) -> Result<RunUpBins, AnalysisError> {
        if !(bin_width_rpm.is_finite() && bin_width_rpm > 0.0) {
            return Err(AnalysisError::invalid(
                "speed bin width",
                format!("{bin_width_rpm} rpm must be a finite number > 0"),
            ));
        }
        Ok(RunUpBins {
            bin_width_rpm,
            bins: BTreeMap::new(),
            samples: 0,
            rejected: 0,
            speed_range_rpm: None,
        })
    }

    /// Bin width, rpm.
    pub fn bin_width_rpm(&self) -> f64 {
        self.bin_width_rpm
    }

    /// Adds one sample: `amplitude` measured at reference speed `speed_rpm` (binned
    /// by magnitude: either direction of rotation) under `load_nm` if known.
    /// Returns false (and counts it) when the speed or amplitude is not finite or
    /// the amplitude is negative: an amplitude is a magnitude.
    pub fn add(&mut self, speed_rpm: f64, amplitude: f64, load_nm: Option<f64>) -> bool {
        if !(speed_rpm.is_finite() && amplitude.is_finite() && amplitude >= 0.0) {
            self.rejected += 1;
            return false;
        }
        let speed = speed_rpm.abs();
        // `as` saturates: absurd speeds land in the last bin rather than wrap.
        let key = (speed / self.bin_width_rpm).floor() as i64;
        let bin = self.bins.entry(key).or_insert(Bin {
            max_amplitude: amplitude,
            speed_at_max_rpm: speed,
            samples: 0,
            load_sum_nm: 0.0,
            load_samples: 0,
        });
        if amplitude > bin.max_amplitude {
            bin.max_amplitude = amplitude;
            bin.speed_at_max_rpm = speed;
        }
        bin.samples += 1;
        if let Some(load) = load_nm.filter(|l| l.is_finite()) {
            bin.load_sum_nm += load;
            bin.load_samples += 1;
        }
        self.samples += 1;
        self.speed_range_rpm = Some(
            self.speed_range_rpm
                .map_or((speed, speed), |(lo, hi)| (lo.min(speed), hi.max(speed))),
        );
        true
    }

    /// Samples binned.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Samples refused by [`RunUpBins::add`].
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// The run-up and its resonance peaks under `rule`.
    pub fn peaks(&self, rule: &PeakRule) -> RunUp {
        let bins: Vec<Bin> = self.bins.values().copied().collect();
        let speed_range_rpm = self.speed_range_rpm;
        let span_bins = match (self.bins.keys().next(), self.bins.keys().next_back()) {
            (Some(lo), Some(hi)) => hi.saturating_sub(*lo).saturating_add(1),
            _ => 0,
        };
        let swept = span_bins >= rule.min_sweep_bins as i64;
        let median_amplitude = median(bins.iter().map(|b| b.max_amplitude).collect());
        let mut run_up = RunUp {
            swept,
            speed_range_rpm,
            samples: self.samples,
            bins: bins.len(),
            median_amplitude,
            peaks: Vec::new(),
        };
        if !swept {
            return run_up;
        }
        let a: Vec<f64> = bins.iter().map(|b| b.max_amplitude).collect();
        for i in 1..bins.len().saturating_sub(1) {
            if !(a[i] > a[i - 1] && a[i] >= a[i + 1]) {
                continue;
            }
            let prominence = prominence(&a, i);
            if !(prominence > 0.0 && prominence >= rule.prominence_factor * median_amplitude) {
                continue;
            }
            let (speed_rpm, amplitude) = vertex(&bins[i - 1..=i + 1]);
            let level = amplitude / std::f64::consts::SQRT_2;
            let (mut lo, mut hi) = (i, i);
            while lo > 0 && a[lo - 1] >= level {
                lo -= 1;
            }
            while hi + 1 < a.len() && a[hi + 1] >= level {
                hi += 1;
            }
            let top_samples: u64 = bins[lo..=hi].iter().map(|b| b.samples).sum();
            if hi - lo + 1 < rule.min_top_bins || top_samples < rule.min_top_samples {
                continue;
            }
            let half_power_rpm = half_power(&bins, i, amplitude, level);
            let damping_ratio = half_power_rpm.map(|(n1, n2)| (n2 - n1) / (2.0 * speed_rpm));
            let (load_sum, load_n) = bins[i - 1..=i + 1].iter().fold((0.0, 0u64), |(s, n), b| {
                (s + b.load_sum_nm, n + b.load_samples)
            });
            run_up.peaks.push(ResonancePeak {
                speed_rpm,
                amplitude,
                prominence,
                half_power_rpm,
                damping_ratio,
                load_nm: (load_n > 0).then(|| load_sum / load_n as f64),
                top_samples,
            });
        }
        run_up
    }
}

/// Median of `v` (0 for none).
fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Topographic prominence of `a[i]`: its height above the higher of the two
/// lowest points between it and the nearest higher value (or the end) each side.
fn prominence(a: &[f64], i: usize) -> f64 {
    let mut left_min = a[i];
    for &v in a[..i].iter().rev() {
        if v > a[i] {
            break;
        }
        left_min = left_min.min(v);
    }
    let mut right_min = a[i];
    for &v in &a[i + 1..] {
        if v > a[i] {
            break;
        }
        right_min = right_min.min(v);
    }
    a[i] - left_min.max(right_min)
}

/// Vertex (speed, amplitude) of the parabola through the three bins' points, with
/// the speeds taken relative to the middle one (no cancellation at 10⁴ rpm).
fn vertex(three: &[Bin]) -> (f64, f64) {
    let x1 = three[1].speed_at_max_rpm;
    let (x0, x2) = (
        three[0].speed_at_max_rpm - x1,
        three[2].speed_at_max_rpm - x1,
    );
    let (y0, y1, y2) = (
        three[0].max_amplitude,
        three[1].max_amplitude,
        three[2].max_amplitude,
    );
    // y = c2 x² + c1 x + y1 through (x0, y0), (0, y1), (x2, y2).
    let d0 = (y0 - y1) / x0;
    let d2 = (y2 - y1) / x2;
    let c2 = (d2 - d0) / (x2 - x0);
    let c1 = d0 - c2 * x0;
    if !(c2 < 0.0 && c2.is_finite() && c1.is_finite()) {
        return (x1, y1);
    }
    let x = (-c1 / (2.0 * c2)).clamp(x0.min(x2), x0.max(x2));
    (x1 + x, y1 + c1 * x + c2 * x * x)
}

/// The half-power speeds around peak bin `i` (peak `amplitude`, `level` = amplitude/√2):
/// each the first fall below `level` walking outwards, interpolated linearly between
/// the bin points; `None` when a side reaches the run's end, or a bin above the
/// peak, first.
fn half_power(bins: &[Bin], i: usize, amplitude: f64, level: f64) -> Option<(f64, f64)> {
    // The first bin j below the level walking outwards (through `outward`), and the
    // crossing between it and its inner neighbour `inner(j)`.
    let side = |outward: &mut dyn Iterator<Item = usize>, inner: fn(usize) -> usize| {
        for j in outward {
            let b = &bins[j];
            if b.max_amplitude > amplitude {
                return None;
            }
            if b.max_amplitude < level {
                let a = &bins[inner(j)];
                let (xa, ya) = (a.speed_at_max_rpm, a.max_amplitude);
                let (xb, yb) = (b.speed_at_max_rpm, b.max_amplitude);
                return Some(xa + (level - ya) * (xb - xa) / (yb - ya));
            }
        }
        None
    };
    let n1 = side(&mut (0..i).rev(), |j| j + 1)?;
    let n2 = side(&mut (i + 1..bins.len()), |j| j - 1)?;
    Some((n1, n2))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// |H| of a single-degree-of-freedom resonance at `critical_rpm` with `zeta`.
    fn sdof(speed_rpm: f64, critical_rpm: f64, zeta: f64) -> f64 {
        let r = speed_rpm / critical_rpm;
        1.0 / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2)).sqrt()
    }

    /// The exact peak of |H| (r = √(1 − 2ζ²)) and exact half-power ζ estimate
    /// (from r² = 1 − 2ζ² ∓ 2ζ√(1 − ζ²)): the references of the tests.
    fn sdof_peak_and_half_power_zeta(critical_rpm: f64, zeta: f64) -> (f64, f64) {
        let peak = critical_rpm * (1.0 - 2.0 * zeta * zeta).sqrt();
        let root = 2.0 * zeta * (1.0 - zeta * zeta).sqrt();
        let r1 = (1.0 - 2.0 * zeta * zeta - root).sqrt();
        let r2 = (1.0 - 2.0 * zeta * zeta + root).sqrt();
        (peak, (r2 - r1) * critical_rpm / (2.0 * peak))
    }

    fn ramp(from: f64, to: f64, n: usize, f: impl Fn(f64) -> f64) -> RunUpBins {
        let mut bins = RunUpBins::new(10.0).unwrap();
        for k in 0..n {
            let s = from + (to - from) * k as f64 / (n - 1) as f64;
            assert!(bins.add(s, f(s), Some(100.0 + s / 100.0)));
        }
        bins
    }

    #[test]
    fn two_resonances_found_at_their_peaks_with_half_power_damping() {
        let (n1, z1, n2, z2) = (2820.0, 0.017, 7870.0, 0.045);
        let bins = ramp(1500.0, 9000.0, 6000, |s| sdof(s, n1, z1) + sdof(s, n2, z2));
        let run = bins.peaks(&PeakRule::default());
        assert!(run.swept);
        assert_eq!(run.peaks.len(), 2, "{:#?}", run.peaks);
        for (p, (n, z)) in run.peaks.iter().zip([(n1, z1), (n2, z2)]) {
            let (peak, zeta_hp) = sdof_peak_and_half_power_zeta(n, z);
            // 1.25 rpm between samples and a parabola on 10 rpm bins: well within
            // 0.05 % of the speed.
            assert!((p.speed_rpm / peak - 1.0).abs() < 5e-4, "{p:?} vs {peak}");
            // The other resonance's tail lifts the flanks a little: 5 %.
            let zeta = p.damping_ratio.expect("both half-power points inside");
            assert!((zeta / zeta_hp - 1.0).abs() < 0.05, "{zeta} vs {zeta_hp}");
            // Load = 100 + speed/100 in the three bins around the peak.
            let load = p.load_nm.expect("load known");
            assert!((load - (100.0 + p.speed_rpm / 100.0)).abs() < 0.2, "{load}");
            assert!(p.top_samples >= 5);
        }
    }

    #[test]
    fn a_steady_run_is_no_run_up_and_has_no_peaks() {
        // ±30 rpm of speed noise at 3000 rpm: 7 bins, fewer than 10.
        let bins = ramp(2970.0, 3030.0, 500, |s| sdof(s, 3000.0, 0.01));
        let run = bins.peaks(&PeakRule::default());
        assert!(!run.swept);
        assert!(run.peaks.is_empty());
        assert_eq!(run.samples, 500);
        assert_eq!(run.speed_range_rpm, Some((2970.0, 3030.0)));
        let empty = RunUpBins::new(10.0).unwrap().peaks(&PeakRule::default());
        assert!(!empty.swept && empty.peaks.is_empty() && empty.speed_range_rpm.is_none());
    }

    #[test]
    fn a_flat_run_and_a_single_outlier_make_no_peak() {
        let flat = ramp(1000.0, 5000.0, 2000, |_| 1.0);
        assert!(flat.peaks(&PeakRule::default()).peaks.is_empty());
        // One sample ten times the background: one bin lifted, no resonance.
        let mut spike = ramp(1000.0, 5000.0, 2000, |s| 1.0 + 0.1 * (s / 500.0).sin());
        assert!(spike.add(3005.0, 10.0, None));
        let run = spike.peaks(&PeakRule::default());
        assert!(run.peaks.is_empty(), "{:#?}", run.peaks);
        // …whereas the rule without the top requirement takes it.
        let loose = PeakRule {
            min_top_bins: 1,
            min_top_samples: 1,
            ..PeakRule::default()
        };
        assert_eq!(spike.peaks(&loose).peaks.len(), 1);
    }

    #[test]
    fn a_peak_cut_by_the_end_of_the_run_has_no_damping_and_one_at_the_end_is_none() {
        // A sharp resonance (ζ = 0.005: half-power points at ±15 rpm) and a run that
        // stops 10 rpm past it: the upper half-power point is not in the run.
        let (n, z) = (3000.0, 0.005);
        let run = ramp(2000.0, 3010.0, 2000, |s| sdof(s, n, z)).peaks(&PeakRule::default());
        assert_eq!(run.peaks.len(), 1, "{:#?}", run.peaks);
        let (peak, _) = sdof_peak_and_half_power_zeta(n, z);
        assert!((run.peaks[0].speed_rpm / peak - 1.0).abs() < 5e-4);
        assert_eq!(run.peaks[0].damping_ratio, None);
        assert_eq!(run.peaks[0].half_power_rpm, None);
        // Stopping below the peak: the maximum is the run's last bin, not a peak.
        let run = ramp(2000.0, 2950.0, 2000, |s| sdof(s, n, z)).peaks(&PeakRule::default());
        assert!(run.peaks.is_empty(), "{:#?}", run.peaks);
    }

    #[test]
    fn noise_on_the_flanks_is_not_a_peak_and_the_speed_holds() {
        // ±3 % deterministic multiplicative noise (an LCG), 1 resonance.
        let mut state: u64 = 12345;
        let mut noise = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.06
        };
        let mut bins = RunUpBins::new(10.0).unwrap();
        for k in 0..6000 {
            let s = 1000.0 + 4000.0 * k as f64 / 5999.0;
            bins.add(s, sdof(s, 3500.0, 0.03) * (1.0 + noise()), None);
        }
        let run = bins.peaks(&PeakRule::default());
        assert_eq!(run.peaks.len(), 1, "{:#?}", run.peaks);
        let (peak, zeta_hp) = sdof_peak_and_half_power_zeta(3500.0, 0.03);
        assert!((run.peaks[0].speed_rpm / peak - 1.0).abs() < 5e-3);
        let zeta = run.peaks[0].damping_ratio.unwrap();
        assert!((zeta / zeta_hp - 1.0).abs() < 0.15, "{zeta} vs {zeta_hp}");
        assert_eq!(run.peaks[0].load_nm, None);
    }

    #[test]
    fn bad_samples_and_widths_are_refused() {
        assert!(RunUpBins::new(0.0).is_err());
        assert!(RunUpBins::new(f64::NAN).is_err());
        let mut bins = RunUpBins::new(5.0).unwrap();
        assert!(!bins.add(f64::NAN, 1.0, None));
        assert!(!bins.add(100.0, f64::INFINITY, None));
        assert!(!bins.add(100.0, -1.0, None));
        assert!(bins.add(-100.0, 1.0, Some(f64::NAN)));
        assert_eq!((bins.samples(), bins.rejected()), (1, 3));
        // A negative speed is binned by magnitude.
        assert_eq!(
            bins.peaks(&PeakRule::default()).speed_range_rpm,
            Some((100.0, 100.0))
        );
    }

    #[test]
    fn parabola_vertex_of_three_points_is_exact_for_a_parabola() {
        let p = |x: f64| Bin {
            max_amplitude: 5.0 - 0.01 * (x - 1003.0).powi(2),
            speed_at_max_rpm: x,
            samples: 1,
            load_sum_nm: 0.0,
            load_samples: 0,
        };
        let (x, y) = vertex(&[p(992.0), p(1001.0), p(1013.0)]);
        assert!(
            (x - 1003.0).abs() < 1e-9 && (y - 5.0).abs() < 1e-9,
            "{x} {y}"
        );
    }
}

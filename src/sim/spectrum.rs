//! Amplitude spectra of simulated signals and order labels for their peaks.
//!
//! Owns a radix-2 FFT, the Hann window with its coherent-gain correction, peak
//! picking, and naming a peak by mesh order and shaft order. It must not know
//! where a signal came from beyond the orders it is handed.

use num_complex::Complex64;
use serde::Serialize;
use std::f64::consts::PI;

/// Single-sided amplitude spectrum.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum {
    pub frequency_hz: Vec<f64>,
    /// Amplitude of a sinusoid at each bin (Hann coherent gain removed), signal units.
    pub amplitude: Vec<f64>,
    /// Bin spacing of the zero-padded transform, Hz.
    pub resolution_hz: f64,
}

/// In-place iterative radix-2 FFT (Cooley–Tukey); `x.len()` must be a power of two.
fn fft(x: &mut [Complex64]) {
    let n = x.len();
    let mut j = 0;
    for i in 1..n {
        let mut bit = n >> 1;
        while j & bit != 0 {
            j ^= bit;
            bit >>= 1;
        }
        j |= bit;
        if i < j {
            x.swap(i, j);
        }
    }
    let mut len = 2;
    while len <= n {
        let w = Complex64::from_polar(1.0, -2.0 * PI / len as f64);
        for start in (0..n).step_by(len) {
            let mut wk = Complex64::new(1.0, 0.0);
            for k in 0..len / 2 {
                let u = x[start + k];
                let v = x[start + k + len / 2] * wk;
                x[start + k] = u + v;
                x[start + k + len / 2] = u - v;
                wk *= w;
            }
        }
        len <<= 1;
    }
}

/// Hann-windowed amplitude spectrum of `signal` sampled every `dt_s`, mean removed,
/// zero-padded to a power of two. Empty for fewer than 8 samples.
pub fn amplitude_spectrum(signal: &[f64], dt_s: f64) -> Spectrum {
    let n = signal.len();
    if n < 8 || dt_s.is_nan() || dt_s <= 0.0 {
        return Spectrum {
            frequency_hz: Vec::new(),
            amplitude: Vec::new(),
            resolution_hz: 0.0,
        };
    }
    let mean = signal.iter().sum::<f64>() / n as f64;
    let window: Vec<f64> = (0..n)
        .map(|k| 0.5 - 0.5 * (2.0 * PI * k as f64 / (n - 1) as f64).cos())
        .collect();
    let gain: f64 = window.iter().sum();
    let m = n.next_power_of_two();
    let mut x = vec![Complex64::new(0.0, 0.0); m];
    for k in 0..n {
        x[k] = Complex64::new((signal[k] - mean) * window[k], 0.0);
    }
    fft(&mut x);
    let df = 1.0 / (m as f64 * dt_s);
    let half = m / 2;
    Spectrum {
        frequency_hz: (0..=half).map(|k| k as f64 * df).collect(),
        amplitude: (0..=half)
            .map(|k| {
                let s = if k == 0 || k == half { 1.0 } else { 2.0 };
                s * x[k].norm() / gain
            })
            .collect(),
        resolution_hz: df,
    }
}

/// An excitation order a peak can be named after.
#[derive(Debug, Clone, PartialEq)]
pub struct OrderLine {
    /// e.g. `mesh A` or `shaft input`.
    pub name: String,
    /// Frequency of order 1, Hz (at the start of a sweep).
    pub fundamental_hz: f64,
    /// Frequency of order 1 at the end of a sweep; equal to `fundamental_hz` at constant speed.
    pub fundamental_end_hz: f64,
}

/// A labelled spectral peak.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Peak {
    pub frequency_hz: f64,
    pub amplitude: f64,
    /// `mesh A 1×`, `shaft input 2×`, `mesh A 1× − shaft input 1×`, or `unmatched`.
    pub label: String,
    /// Order of the matched line (frequency / its fundamental), null when unmatched.
    pub order: Option<f64>,
}

/// The `count` largest local maxima, at least `min_separation_hz` apart, each labelled.
pub fn peaks(
    spec: &Spectrum,
    count: usize,
    min_separation_hz: f64,
    lines: &[OrderLine],
) -> Vec<Peak> {
    let a = &spec.amplitude;
    let mut cand: Vec<usize> = (1..a.len().saturating_sub(1))
        .filter(|&k| a[k] >= a[k - 1] && a[k] > a[k + 1] && a[k] > 0.0)
        .collect();
    cand.sort_by(|&i, &j| a[j].total_cmp(&a[i]));
    let mut picked: Vec<usize> = Vec::new();
    for k in cand {
        if picked.len() >= count {
            break;
        }
        let f = spec.frequency_hz[k];
        if picked
            .iter()
            .all(|&p| (spec.frequency_hz[p] - f).abs() >= min_separation_hz)
        {
            picked.push(k);
        }
    }
    picked
        .into_iter()
        .map(|k| {
            // Parabolic interpolation of the peak bin on the amplitude.
            let (y0, y1, y2) = (a[k - 1], a[k], a[k + 1]);
            let den = y0 - 2.0 * y1 + y2;
            let off = if den != 0.0 {
                0.5 * (y0 - y2) / den
            } else {
                0.0
            };
            let f = spec.frequency_hz[k] + off.clamp(-0.5, 0.5) * spec.resolution_hz;
            let (label, order) = label(f, 2.0 * spec.resolution_hz, lines);
            Peak {
                frequency_hz: f,
                amplitude: y1,
                label,
                order,
            }
        })
        .collect()
}

/// Names frequency `f` by the nearest order of a line (shafts 1…8, meshes 1…20: the
/// mesh-stiffness wave of a contact ratio near 1.5 has strong odd harmonics far up),
/// or a mesh order ± one shaft order (a sideband), within `tolerance_hz` (at least
/// 1 % of f).
pub fn label(f: f64, tolerance_hz: f64, lines: &[OrderLine]) -> (String, Option<f64>) {
    let tol = tolerance_hz.max(0.01 * f);
    let mut best: Option<(f64, String, f64)> = None;
    let consider = |best: &mut Option<(f64, String, f64)>, err: f64, name: String, order: f64| {
        if err <= tol && best.as_ref().is_none_or(|b| err < b.0) {
            *best = Some((err, name, order));
        }
    };
    for l in lines.iter().filter(|l| l.fundamental_hz > 0.0) {
        let (lo, hi) = (
            l.fundamental_hz.min(l.fundamental_end_hz),
            l.fundamental_hz.max(l.fundamental_end_hz),
        );
        let highest = if l.name.starts_with("mesh") { 20 } else { 8 };
        for j in 1..=highest {
            let jf = f64::from(j);
            if hi > lo * (1.0 + 1e-9) {
                // A swept line covers a band: any peak inside it is that order passing by.
                let err = if f < jf * lo {
                    jf * lo - f
                } else if f > jf * hi {
                    f - jf * hi
                } else {
                    0.0
                };
                consider(&mut best, err, format!("{} {j}× (swept)", l.name), jf);
            } else {
                let fj = jf * l.fundamental_hz;
                consider(
                    &mut best,
                    (f - fj).abs(),
                    format!("{} {j}×", l.name),
                    f / l.fundamental_hz,
                );
            }
        }
    }
    if best.is_none() {
        for m in lines
            .iter()
            .filter(|l| l.name.starts_with("mesh") && l.fundamental_hz > 0.0)
        {
            for s in lines
                .iter()
                .filter(|l| l.name.starts_with("shaft") && l.fundamental_hz > 0.0)
            {
                for j in 1..=4u32 {
                    let base = f64::from(j) * m.fundamental_hz;
                    for (sign, sym) in [(1.0, '+'), (-1.0, '−')] {
                        let fs = base + sign * s.fundamental_hz;
                        consider(
                            &mut best,
                            (f - fs).abs(),
                            format!("{} {j}× {sym} {} 1×", m.name, s.name),
                            f / m.fundamental_hz,
                        );
                    }
                }
            }
        }
    }
    match best {
        Some((_, name, order)) => (name, Some(order)),
        None => ("unmatched".to_string(), None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hann_spectrum_recovers_amplitude_and_frequency() {
        let dt = 1e-4;
        let sig: Vec<f64> = (0..4096)
            .map(|k| 3.0 * (2.0 * PI * 625.0 * k as f64 * dt).sin() + 1.0)
            .collect();
        let s = amplitude_spectrum(&sig, dt);
        let lines = [OrderLine {
            name: "mesh A".into(),
            fundamental_hz: 625.0,
            fundamental_end_hz: 625.0,
        }];
        let p = peaks(&s, 1, 10.0, &lines);
        assert!((p[0].frequency_hz - 625.0).abs() < 0.5 * s.resolution_hz);
        assert!((p[0].amplitude - 3.0).abs() < 0.03, "{}", p[0].amplitude);
        assert_eq!(p[0].label, "mesh A 1×");
    }

    #[test]
    fn labels_sidebands() {
        let lines = [
            OrderLine {
                name: "mesh A".into(),
                fundamental_hz: 1000.0,
                fundamental_end_hz: 1000.0,
            },
            OrderLine {
                name: "shaft input".into(),
                fundamental_hz: 37.0,
                fundamental_end_hz: 37.0,
            },
        ];
        assert_eq!(label(1963.0, 1.0, &lines).0, "mesh A 2× − shaft input 1×");
        assert_eq!(label(74.2, 1.0, &lines).0, "shaft input 2×");
        assert_eq!(label(555.0, 1.0, &lines).0, "unmatched");
        // High mesh harmonics are named too (the rig's 9× and 11× at 5000 rpm were not).
        assert_eq!(label(11_004.0, 1.0, &lines).0, "mesh A 11×");
        assert_eq!(label(20_000.0, 1.0, &lines).0, "mesh A 20×");
        let swept = [OrderLine {
            name: "mesh A".into(),
            fundamental_hz: 1000.0,
            fundamental_end_hz: 1500.0,
        }];
        assert_eq!(label(1230.0, 1.0, &swept).0, "mesh A 1× (swept)");
    }
}

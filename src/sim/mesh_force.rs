//! Per-helix nonlinear mesh force: backlash dead zone, time-varying mesh
//! stiffness over the mesh cycle, mesh damping only in contact, and the static
//! transmission error (paper eqs. 27–30).
//!
//! Owns the scalar force law of one helix as a function of its line-of-action
//! deflection δ = g·q, its rate, and the mesh phase (in mesh cycles). It must
//! not know DOF vectors, matrices or time stepping: `integrate` projects with
//! g and supplies the phase.
//!
//! Origin of δ. q = 0 is the unloaded mesh with the teeth just touching on the
//! drive flank, so the gap of width 2B spans −2B ≤ δ − e ≤ 0. This is the
//! paper's eq. 29 with its gap-centred deflection δ₂₉ = δ − e + B: drive-flank
//! contact for δ₂₉ > B, back-flank contact for δ₂₉ < −B.

use std::f64::consts::PI;

/// Which flank, if any, carries the load.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Contact {
    /// Drive flank in contact (δ − e > 0).
    Drive,
    /// Teeth apart inside the backlash (−2B ≤ δ − e ≤ 0).
    Gap,
    /// Back flank in contact (δ − e < −2B): the teeth crossed the gap.
    Back,
}

impl Contact {
    /// True unless the drive flank carries the load.
    pub fn is_loss(self) -> bool {
        self != Contact::Drive
    }
}

/// Relative variation k(φ)/k_mean − 1 of the mesh stiffness over one mesh
/// cycle (φ in cycles); zero mean by construction.
#[derive(Debug, Clone, PartialEq)]
pub enum StiffnessVariation {
    /// k(φ) = k_mean.
    Constant,
    /// Rectangular wave between n + 1 and n tooth pairs, n = ⌊ε_α⌋: the high level for the
    /// fraction frac(ε_α) of the cycle from φ = 0 (rotordynamics notes, "rectangular wave
    /// from the contact ratio").
    Rectangular {
        /// Fraction of the cycle with the extra pair, frac(ε_α).
        high_fraction: f64,
        /// (k_max − k_min)/k_mean.
        peak_to_peak: f64,
    },
    /// Stiffness proportional to the total contact-line length in the plane of action,
    /// a Fourier series in ε_α, ε_β (Gu, Velex et al. 2015): coefficient
    /// c_n = S(nε_α) S(nε_β) e^{−iπn(ε_α+ε_β)}, S(x) = sin πx/(πx), times `scale`.
    ContactLine {
        /// (Re c_n, Im c_n) for n = 1, 2, …, already scaled.
        coefficients: Vec<(f64, f64)>,
    },
}

/// Harmonics kept in the contact-line series: the spur limit is a square wave, whose
/// Gibbs overshoot with 64 terms sits within 0.2 % of the cycle around each step.
const CONTACT_LINE_HARMONICS: usize = 64;

fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-12 {
        1.0
    } else {
        (PI * x).sin() / (PI * x)
    }
}

impl StiffnessVariation {
    /// Rectangular wave with the peak-to-peak of the contact-ratio model, 1/ε_α:
    /// per-pair stiffness k_p gives k_max = (n+1)k_p, k_min = n k_p, k_mean = ε_α k_p.
    pub fn rectangular_from_contact_ratio(transverse_contact_ratio: f64) -> Self {
        Self::rectangular(transverse_contact_ratio, 1.0 / transverse_contact_ratio)
    }

    /// Rectangular wave of ε_α with a given peak-to-peak (k_max − k_min)/k_mean.
    pub fn rectangular(transverse_contact_ratio: f64, peak_to_peak: f64) -> Self {
        let high_fraction = transverse_contact_ratio - transverse_contact_ratio.floor();
        if high_fraction == 0.0 || peak_to_peak == 0.0 {
            return Self::Constant;
        }
        Self::Rectangular {
            high_fraction,
            peak_to_peak,
        }
    }

    /// k(φ)/k_mean − 1 = ½ peak_to_peak · cos 2πφ: a single mesh harmonic, the
    /// ripple the frequency-domain mesh response linearises (`analysis::mesh_response`).
    pub fn cosine(peak_to_peak: f64) -> Self {
        if peak_to_peak == 0.0 {
            return Self::Constant;
        }
        // relative() sums 2 Re(c₁ e^{i2πφ}): c₁ = p/4 gives ½p cos 2πφ.
        Self::ContactLine {
            coefficients: vec![(0.25 * peak_to_peak, 0.0)],
        }
    }

    /// Contact-line-length model; `peak_to_peak` rescales the series to a given
    /// (k_max − k_min)/k_mean, `None` keeps the model's own ripple.
    pub fn contact_line(
        transverse_contact_ratio: f64,
        overlap_ratio: f64,
        peak_to_peak: Option<f64>,
    ) -> Self {
        let (ea, eb) = (transverse_contact_ratio, overlap_ratio);
        let mut coefficients: Vec<(f64, f64)> = (1..=CONTACT_LINE_HARMONICS)
            .map(|n| {
                let n = n as f64;
                let mag = sinc(n * ea) * sinc(n * eb);
                let arg = -PI * n * (ea + eb);
                (mag * arg.cos(), mag * arg.sin())
            })
            .collect();
        let this = Self::ContactLine {
            coefficients: coefficients.clone(),
        };
        if let Some(target) = peak_to_peak {
            let natural = this.peak_to_peak();
            // Below this the ripple is round-off (integer ε_β): nothing to scale.
            if natural > 1e-9 {
                let s = target / natural;
                for c in &mut coefficients {
                    c.0 *= s;
                    c.1 *= s;
                }
                return Self::ContactLine { coefficients };
            }
        }
        this
    }

    /// k(φ)/k_mean − 1 at mesh phase φ (cycles).
    pub fn relative(&self, phase_cycles: f64) -> f64 {
        match self {
            Self::Constant => 0.0,
            Self::Rectangular {
                high_fraction,
                peak_to_peak,
            } => {
                let x = phase_cycles - phase_cycles.floor();
                if x < *high_fraction {
                    peak_to_peak * (1.0 - high_fraction)
                } else {
                    -peak_to_peak * high_fraction
                }
            }
            Self::ContactLine { coefficients } => {
                let x = phase_cycles - phase_cycles.floor();
                let (s1, c1) = (2.0 * PI * x).sin_cos();
                // e^{i2πnx} by recurrence.
                let (mut c, mut s) = (c1, s1);
                let mut sum = 0.0;
                for &(re, im) in coefficients {
                    sum += re * c - im * s;
                    let next_c = c * c1 - s * s1;
                    s = s * c1 + c * s1;
                    c = next_c;
                }
                2.0 * sum
            }
        }
    }

    /// (max − min) of [`Self::relative`] over a cycle, sampled at 4096 points.
    pub fn peak_to_peak(&self) -> f64 {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for k in 0..4096 {
            let v = self.relative(k as f64 / 4096.0);
            lo = lo.min(v);
            hi = hi.max(v);
        }
        hi - lo
    }
}

/// One harmonic of the static transmission error.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SteHarmonic {
    /// Multiple of the mesh frequency (1 = mesh order).
    pub order: u32,
    /// Amplitude along the tooth normal, m.
    pub amplitude_m: f64,
    /// Phase, rad.
    pub phase_rad: f64,
}

/// Static transmission error e(φ) = Σ_j A_j sin(2π j φ + ψ_j), φ the mesh phase in cycles
/// (paper eq. 27's e_ste(t), as a Fourier series over the mesh cycle).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TransmissionError {
    pub harmonics: Vec<SteHarmonic>,
}

impl TransmissionError {
    /// A single harmonic at the mesh order.
    pub fn mesh_order(amplitude_m: f64) -> Self {
        Self {
            harmonics: vec![SteHarmonic {
                order: 1,
                amplitude_m,
                phase_rad: 0.0,
            }],
        }
    }

    /// (e, de/dt) at mesh phase φ (cycles) with phase rate `mesh_rate_hz` (cycles/s).
    pub fn at(&self, phase_cycles: f64, mesh_rate_hz: f64) -> (f64, f64) {
        let x = phase_cycles - phase_cycles.floor();
        let mut e = 0.0;
        let mut rate = 0.0;
        for h in &self.harmonics {
            let w = 2.0 * PI * f64::from(h.order);
            let (s, c) = (w * x + h.phase_rad).sin_cos();
            e += h.amplitude_m * s;
            rate += h.amplitude_m * w * mesh_rate_hz * c;
        }
        (e, rate)
    }

    /// Highest order present (0 when empty).
    pub fn max_order(&self) -> u32 {
        self.harmonics.iter().map(|h| h.order).max().unwrap_or(0)
    }
}

/// Everything the force law of one helix needs.
#[derive(Debug, Clone, PartialEq)]
pub struct HelixLaw {
    /// Mean mesh stiffness along the tooth normal at the run's load, N/m.
    pub mean_stiffness_n_per_m: f64,
    /// Mesh damping, N·s/m, acting only in contact.
    pub damping_n_s_per_m: f64,
    /// Half the circumferential play along the tooth normal, B of eq. 29, m.
    pub backlash_m: f64,
    pub variation: StiffnessVariation,
    /// Added to the gear set's mesh phase, cycles (helix stagger of a double-helical set).
    pub phase_offset_cycles: f64,
    pub ste: TransmissionError,
}

/// The force of one helix at one instant and its derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshForce {
    /// Force along the tooth normal (positive compresses the drive flank), N.
    pub force_n: f64,
    /// ∂F/∂δ: k(t) in contact, 0 in the gap.
    pub stiffness_n_per_m: f64,
    /// ∂F/∂δ̇: c in contact, 0 in the gap.
    pub damping_n_s_per_m: f64,
    pub contact: Contact,
}

impl HelixLaw {
    /// k(t) at the gear set's mesh phase (cycles).
    pub fn stiffness_at(&self, set_phase_cycles: f64) -> f64 {
        let phi = set_phase_cycles + self.phase_offset_cycles;
        self.mean_stiffness_n_per_m * (1.0 + self.variation.relative(phi))
    }

    /// Contact state of the compression x = δ − e.
    pub fn contact_of(&self, compression_m: f64) -> Contact {
        if compression_m > 0.0 {
            Contact::Drive
        } else if compression_m >= -2.0 * self.backlash_m && self.backlash_m > 0.0 {
            Contact::Gap
        } else {
            Contact::Back
        }
    }

    /// Static transmission error (e, ė) of this helix at the set's mesh phase.
    pub fn ste_at(&self, set_phase_cycles: f64, mesh_rate_hz: f64) -> (f64, f64) {
        self.ste
            .at(set_phase_cycles + self.phase_offset_cycles, mesh_rate_hz)
    }

    /// Mesh force with the dead zone of paper eqs. 28–29: k(t)(δ − e) + c(δ̇ − ė) on the
    /// drive flank, 0 in the gap, k(t)(δ − e + 2B) + c(δ̇ − ė) on the back flank.
    pub fn force(
        &self,
        delta_m: f64,
        delta_rate_m_s: f64,
        set_phase_cycles: f64,
        mesh_rate_hz: f64,
    ) -> MeshForce {
        let (e, e_rate) = self.ste_at(set_phase_cycles, mesh_rate_hz);
        let x = delta_m - e;
        let contact = self.contact_of(x);
        self.force_in_state(contact, x, delta_rate_m_s - e_rate, set_phase_cycles)
    }

    /// The affine law of one contact state, evaluated at compression x and its rate.
    pub fn force_in_state(
        &self,
        contact: Contact,
        compression_m: f64,
        compression_rate_m_s: f64,
        set_phase_cycles: f64,
    ) -> MeshForce {
        let (offset, active) = match contact {
            Contact::Drive => (0.0, true),
            Contact::Gap => (0.0, false),
            Contact::Back => (2.0 * self.backlash_m, true),
        };
        if !active {
            return MeshForce {
                force_n: 0.0,
                stiffness_n_per_m: 0.0,
                damping_n_s_per_m: 0.0,
                contact,
            };
        }
        let k = self.stiffness_at(set_phase_cycles);
        let c = self.damping_n_s_per_m;
        MeshForce {
            force_n: k * (compression_m + offset) + c * compression_rate_m_s,
            stiffness_n_per_m: k,
            damping_n_s_per_m: c,
            contact,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law(backlash_m: f64) -> HelixLaw {
        HelixLaw {
            mean_stiffness_n_per_m: 1e8,
            damping_n_s_per_m: 100.0,
            backlash_m,
            variation: StiffnessVariation::Constant,
            phase_offset_cycles: 0.0,
            ste: TransmissionError::default(),
        }
    }

    #[test]
    fn dead_zone_of_width_two_b() {
        let l = law(10e-6);
        let f = l.force(5e-6, 0.0, 0.0, 0.0);
        assert_eq!(f.contact, Contact::Drive);
        assert!((f.force_n - 500.0).abs() < 1e-9);
        let g = l.force(-15e-6, 1.0, 0.0, 0.0);
        assert_eq!(g.contact, Contact::Gap);
        assert_eq!(g.force_n, 0.0);
        assert_eq!(g.damping_n_s_per_m, 0.0);
        let b = l.force(-25e-6, 0.0, 0.0, 0.0);
        assert_eq!(b.contact, Contact::Back);
        assert!((b.force_n + 500.0).abs() < 1e-9);
    }

    #[test]
    fn zero_backlash_is_linear_on_both_sides() {
        let l = law(0.0);
        assert!((l.force(-1e-6, 0.0, 0.0, 0.0).force_n + 100.0).abs() < 1e-9);
        assert!((l.force(1e-6, 0.0, 0.0, 0.0).force_n - 100.0).abs() < 1e-9);
    }

    #[test]
    fn rectangular_wave_has_zero_mean_and_contact_ratio_levels() {
        let v = StiffnessVariation::rectangular_from_contact_ratio(1.6);
        let mean: f64 = (0..1000)
            .map(|k| v.relative((k as f64 + 0.5) / 1000.0))
            .sum::<f64>()
            / 1000.0;
        assert!(mean.abs() < 1e-12, "mean {mean}");
        // 2 pairs / 1.6 = 1.25, 1 pair / 1.6 = 0.625.
        assert!((v.relative(0.3) - 0.25).abs() < 1e-12);
        assert!((v.relative(0.8) + 0.375).abs() < 1e-12);
        assert!((v.peak_to_peak() - 0.625).abs() < 1e-12);
    }

    #[test]
    fn contact_line_model_limits() {
        // ε_β → 0: the rectangular wave of ε_α (away from the steps).
        let spur = StiffnessVariation::contact_line(1.6, 0.0, None);
        assert!(
            (spur.relative(0.3) - 0.25).abs() < 0.02,
            "{}",
            spur.relative(0.3)
        );
        assert!(
            (spur.relative(0.8) + 0.375).abs() < 0.02,
            "{}",
            spur.relative(0.8)
        );
        // integer ε_β: constant contact length.
        let flat = StiffnessVariation::contact_line(1.6, 2.0, None);
        assert!(flat.peak_to_peak() < 1e-12);
        // large ε_β: small, smooth ripple.
        let smooth = StiffnessVariation::contact_line(1.6, 2.5, None);
        assert!(smooth.peak_to_peak() < 0.2 && smooth.peak_to_peak() > 0.0);
        let scaled = StiffnessVariation::contact_line(1.6, 2.5, Some(0.1));
        assert!((scaled.peak_to_peak() - 0.1).abs() < 1e-9);
    }

    #[test]
    fn ste_rate_is_the_derivative() {
        let s = TransmissionError::mesh_order(2e-6);
        let (_, r0) = s.at(0.1, 500.0);
        // Central difference over ±1 µs of time at 500 cycles/s.
        let dt = 1e-6;
        let (ep, _) = s.at(0.1 + 500.0 * dt, 500.0);
        let (em, _) = s.at(0.1 - 500.0 * dt, 500.0);
        assert!(((ep - em) / (2.0 * dt) - r0).abs() < 1e-5 * r0.abs());
    }
}

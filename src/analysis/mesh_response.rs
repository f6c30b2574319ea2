//! Harmonic forced response to gear-mesh excitation: the dynamic mesh force, the
//! dynamic transmission error and the bearing forces over a speed sweep, from the
//! static transmission error (STE) and the mesh-stiffness ripple, linearised about
//! the loaded static state.
//!
//! Mesh law (paper eq. 27, the same as `sim::mesh_force` in contact): helix j with
//! line-of-action vector g_j (`fem::mesh::line_of_action`) carries
//! F_j = k_j(t)(g_j·q − e_j) + c_j(g_j·q̇ − ė_j), k_j(t) = k̄_j(1 + ρ_j(t)).
//! With q = q_s + q_d, δ_s = g_j·q_s the static deflection (F_j,s = k̄_j δ_s) and
//! the product ρ(δ_d − e) dropped (second order), the dynamic part is
//!
//! F_j,d = k̄_j(δ_d − e_j) + c_j(δ̇_d − ė_j) + k̄_j ρ_j δ_s,   δ_d = g_j·q_d,        (M1)
//!
//! and the harmonic balance at ω = h z_a |Ω_a| (mesh harmonic h of the set, z_a
//! teeth on gear a, Ω_a its shaft's spin) is the direct solve
//!
//! (−ω²M + iω(C + Σ_s Ω_s G_s) + K) q = Σ_j [(k̄_j + iωc_j) E_j − k̄_j P_j δ_s,j] g_j  (M2)
//!
//! on the sparse complex LU the unbalance response uses (K holds k̄_j g_j g_jᵀ).
//! Time runs as e^{iωt}; the mesh phase of helix j is φ_j = ω_m t/2π + φ₀,j (cycles,
//! φ₀ the model's `variation_phase`, the double-helical stagger), as in `sim`.
//!
//! Sources, as complex amplitudes at harmonic h:
//! * STE e_j = A sin(2πhφ_j + ψ) along each helix's tooth normal:
//!   E_j = −i A e^{i(2πhφ₀,j + ψ)}.
//! * Ripple, from the model's peak-to-peak p = (k_max − k_min)/k̄:
//!   - [`RippleShape::Cosine`], ρ = ½p cos 2πφ: only h = 1 carries it,
//!     P_j = ½p e^{i2πφ₀,j}; every h ≥ 2 is zero.
//!   - [`RippleShape::Rectangular`], the wave between ⌈ε_α⌉ and ⌊ε_α⌋ tooth pairs of
//!     `sim`'s `FromModel` (high for the fraction f = frac ε_α of the cycle from
//!     φ = 0, zero mean): ρ = Σ_h 2 Re(c_h e^{i2πhφ}) with
//!     c_h = ∫₀¹ρ e^{−i2πhx}dx = p(1 − e^{−i2πhf})/(i2πh), so P_j = 2c_h e^{i2πhφ₀,j},
//!     |P_j| = 2p|sin πhf|/(πh).
//!
//! Static deflection. δ_s,j = g_j·q_s with K q_s = T e_in, the input torque T on θz
//! of the reference shaft's first node and θz of the last node of the last other
//! shaft held (its reaction is the load torque); T's sense makes Σ_j δ_s,j > 0 (the
//! drive flanks loaded), the convention of `sim` (decision sim-0001 §2–3). So
//! δ_s,j = W_j/k̄_j with W_j the helix's share of the load, including the unequal
//! share of two helices on a shaft that twists between them.
//!
//! Outputs per gear set and harmonic (a "line"): (M1) per helix and its sum over the
//! set (0-peak N), the DTE δ_d per helix, the bearing force K_b q + iωC_b q (q relative to the pedestal for x, y when on one) of each
//! bearing as the major semi-axis of its lateral (x, y) force orbit, and probe
//! displacements as the unbalance response reads them. Lines are solved one by one:
//! the relative phasing of different gear sets' teeth is not in the model, so two
//! sets at the same frequency are reported apart, not summed. Peaks of each line's
//! set force are refined like unbalance peaks (golden section and half-power
//! bisection on (M2)) and carry the mode nearest the excitation frequency.
//!
//! Backlash and contact loss are outside a linear answer: `sim` owns them.
//! Owns the computation only: no file, print or plot here.

use super::response::{peak_indices, probe_reading, refine_maximum, unwrap_deg, Probe};
use super::response::{ProbeDirection, ProbeResponse};
use super::{operating_point_at, AnalysisError, MeshScale};
use crate::fem::{Dof, OperatingPoint, System};
use crate::modal::sparse::SparseSpace;
use crate::modal::{ModalSession, ModeKind, Solver, Want};
use num_complex::Complex64;
use serde::Serialize;
use std::f64::consts::{PI, TAU};

/// Which periodic shape the mesh-stiffness ripple has over a mesh cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RippleShape {
    /// ρ = ½p cos 2πφ: harmonic 1 only.
    Cosine,
    /// The contact-ratio rectangular wave of `sim` (`VariationModel::FromModel`).
    Rectangular,
}

/// One STE harmonic of one gear set: e = A sin(2πhφ + ψ) on every helix of the set
/// (each at its own phase φ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteAmplitude {
    pub gear_set: usize,
    /// Mesh harmonic h ≥ 1.
    pub harmonic: u32,
    /// A along the tooth normal, m.
    pub amplitude_m: f64,
    /// ψ, rad.
    pub phase_rad: f64,
}

/// The mesh sources.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshExcitation {
    pub ste: Vec<SteAmplitude>,
    /// The ripple from each helix's `variation_peak_to_peak`; None: no ripple.
    pub ripple: Option<RippleShape>,
}

/// What to compute.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshResponseOptions {
    /// Input torque on the reference shaft: mesh stiffness law and static deflection.
    pub load_nm: f64,
    /// Reference-shaft speeds, increasing.
    pub speeds_rpm: Vec<f64>,
    /// Gear sets to excite (indices into `Model::gear_sets`).
    pub gear_sets: Vec<usize>,
    /// Mesh harmonics to solve (the model's `excitation.mesh_harmonics` by default);
    /// a harmonic without any source is skipped.
    pub harmonics: Vec<u32>,
    /// Local maxima of a line's set force below this fraction of its largest are
    /// not peaks.
    pub min_peak_fraction: f64,
}

/// One helix over the sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HelixSeries {
    pub name: String,
    /// Static mesh force k̄ δ_s at each speed, N.
    pub static_force_n: Vec<f64>,
    /// 0-peak dynamic mesh force (M1), N.
    pub force_n: Vec<f64>,
    /// 0-peak dynamic transmission error g·q_d, m.
    pub dte_m: Vec<f64>,
}

/// One bearing over the sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BearingSeries {
    pub name: String,
    /// Major semi-axis of the lateral force orbit, N.
    pub force_n: Vec<f64>,
}

/// The response to one mesh harmonic of one gear set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeshLine {
    pub gear_set: String,
    pub harmonic: u32,
    /// Excitation frequency h z_a |Ω_a| at each speed, Hz.
    pub frequency_hz: Vec<f64>,
    /// 0-peak of the sum of the set's helix forces (M1), N.
    pub set_force_n: Vec<f64>,
    pub helices: Vec<HelixSeries>,
    pub bearings: Vec<BearingSeries>,
    pub probes: Vec<ProbeResponse>,
}

/// The mode nearest a mesh-force peak in frequency.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeshPeakMode {
    pub frequency_hz: f64,
    pub damping_ratio: f64,
    pub kind: ModeKind,
}

/// A peak of a line's set force.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeshForcePeak {
    pub gear_set: String,
    pub harmonic: u32,
    pub speed_rpm: f64,
    pub frequency_hz: f64,
    pub force_n: f64,
    pub half_power_rpm: Option<(f64, f64)>,
    pub amplification_factor: Option<f64>,
    pub nearest_mode: Option<MeshPeakMode>,
}

/// The mesh-excitation response over a sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeshResponse {
    pub speeds_rpm: Vec<f64>,
    pub lines: Vec<MeshLine>,
    pub peaks: Vec<MeshForcePeak>,
}

/// Complex amplitudes of one line at one speed.
#[derive(Debug, Clone, PartialEq)]
pub struct LineAt {
    pub frequency_hz: f64,
    /// Per helix of the set: static force k̄ δ_s, N.
    pub static_force_n: Vec<f64>,
    /// Per helix of the set: (M1), N.
    pub helix_force: Vec<Complex64>,
    /// Per helix of the set: δ_d, m.
    pub helix_dte: Vec<Complex64>,
    pub set_force: Complex64,
    /// Per bearing: (F_x, F_y), N.
    pub bearing_force: Vec<(Complex64, Complex64)>,
    /// Per probe: (amplitude m, phase rad).
    pub probes: Vec<(f64, f64)>,
}

/// Ripple amplitude P (complex, relative to k̄) of harmonic h at mesh phase 0 of a
/// helix with peak-to-peak `p` and transverse contact ratio `contact_ratio`.
pub fn ripple_coefficient(shape: RippleShape, p: f64, contact_ratio: f64, h: u32) -> Complex64 {
    match shape {
        RippleShape::Cosine => {
            if h == 1 {
                Complex64::new(0.5 * p, 0.0)
            } else {
                Complex64::new(0.0, 0.0)
            }
        }
        RippleShape::Rectangular => {
            let f = contact_ratio - contact_ratio.floor();
            if f == 0.0 {
                // An integer contact ratio: the pair count never changes (sim: constant).
                return Complex64::new(0.0, 0.0);
            }
            let w = TAU * f64::from(h);
            let c = p * (Complex64::new(1.0, 0.0) - Complex64::from_polar(1.0, -w * f))
                / Complex64::new(0.0, w);
            2.0 * c
        }
    }
}

/// Static deflection δ_s of every helix at the operating point's load (module docs),
/// with `stiffness` the operating point's K on the pattern of `space`: zeros at zero
/// load.
fn static_deflections(
    system: &System,
    op: &OperatingPoint,
    space: &SparseSpace,
    stiffness: &[f64],
) -> Result<Vec<f64>, AnalysisError> {
    let model = system.model();
    let nh = model.meshes.len();
    if op.load_nm == 0.0 || nh == 0 {
        return Ok(vec![0.0; nh]);
    }
    let reference = model.reference_shaft;
    let input = model.shafts[reference].first_node.dof(Dof::ThetaZ);
    let Some(output_shaft) = model
        .shafts
        .iter()
        .enumerate()
        .rev()
        .find(|(i, _)| *i != reference)
        .map(|(_, s)| s)
    else {
        return Err(AnalysisError::invalid(
            "static mesh load",
            "a single-shaft model has no output shaft to react the torque",
        ));
    };
    let held = output_shaft
        .node(output_shaft.node_count() - 1)
        .dof(Dof::ThetaZ);
    // K with the held torsion's row and column replaced by the identity row: the
    // torsional rigid-body mode is then fixed and the torque has a reaction.
    let pattern = system.pattern();
    let mut held_k = stiffness.to_vec();
    let scale = (0..pattern.n)
        .map(|i| pattern.diagonal(&held_k, i).abs())
        .fold(0.0, f64::max)
        .max(1.0);
    for j in 0..pattern.n {
        let span = pattern.col_ptr[j]..pattern.col_ptr[j + 1];
        for (value, &i) in held_k[span.clone()].iter_mut().zip(&pattern.row_idx[span]) {
            if i == held || j == held {
                *value = if i == j { scale } else { 0.0 };
            }
        }
    }
    let singular = || {
        AnalysisError::invalid(
            "static mesh load",
            format!(
                "the stiffness with the output torsion (DOF {held}) held is singular: \
                 every DOF but the shafts' rotation needs a bearing or a mesh"
            ),
        )
    };
    let lu = space.lu(&held_k).map_err(|_| singular())?;
    let mut q = vec![0.0; pattern.n];
    q[input] = 1.0;
    lu.solve_in_place(&mut q);
    // The residual guards against a near-singular factor that still returns numbers.
    let mut residual = vec![0.0; pattern.n];
    pattern.mul_add(&held_k, &q, &mut residual);
    residual[input] -= 1.0;
    let resid = residual.iter().fold(0.0f64, |a, r| a.max(r.abs()));
    if q.iter().any(|v| !v.is_finite()) || resid > 1e-6 {
        return Err(singular());
    }
    let unit: Vec<f64> = system
        .couplings()
        .iter()
        .map(|c| c.deflection(&q))
        .collect();
    let sense = if unit.iter().sum::<f64>() < 0.0 {
        -1.0
    } else {
        1.0
    };
    Ok(unit.iter().map(|u| u * sense * op.load_nm.abs()).collect())
}

/// Per helix of gear set `set` (in its order): (k̄, c, E, P) of harmonic `h` at `op` —
/// the mesh stiffness and damping, the complex STE and ripple amplitudes (module docs).
pub(crate) fn helix_sources(
    system: &System,
    op: &OperatingPoint,
    excitation: &MeshExcitation,
    set: usize,
    h: u32,
) -> Vec<(f64, f64, Complex64, Complex64)> {
    let model = system.model();
    model.gear_sets[set]
        .helices
        .iter()
        .map(|&j| {
            let m = &model.meshes[j];
            let turn = TAU * f64::from(h) * m.variation_phase;
            let e: Complex64 = excitation
                .ste
                .iter()
                .filter(|s| s.gear_set == set && s.harmonic == h)
                .map(|s| {
                    Complex64::new(0.0, -s.amplitude_m)
                        * Complex64::from_polar(1.0, turn + s.phase_rad)
                })
                .sum();
            let p = excitation.ripple.map_or(Complex64::new(0.0, 0.0), |shape| {
                ripple_coefficient(
                    shape,
                    m.variation_peak_to_peak,
                    m.geometry.transverse_contact_ratio(),
                    h,
                ) * Complex64::from_polar(1.0, turn)
            });
            (
                op.mesh_stiffness_n_per_m[j],
                op.mesh_damping_n_s_per_m[j],
                e,
                p,
            )
        })
        .collect()
}

/// The right-hand side of (M2) on every DOF: the STE through each helix's spring and
/// damper and the ripple on its static deflection `delta_s` (per helix, model order).
pub(crate) fn source_vector(
    system: &System,
    helices: &[usize],
    sources: &[(f64, f64, Complex64, Complex64)],
    w: f64,
    delta_s: &[f64],
) -> Vec<Complex64> {
    let mut q = vec![Complex64::new(0.0, 0.0); system.dof_count()];
    for (&j, &(k, c, e, p)) in helices.iter().zip(sources) {
        let amp = Complex64::new(k, w * c) * e - k * p * delta_s[j];
        let cpl = &system.couplings()[j];
        for (&i, &g) in cpl.dofs.iter().zip(&cpl.direction) {
            q[i] += amp * g;
        }
    }
    q
}

/// (k̄ + iωc) g·q summed over `helices`: the dynamic mesh force that a motion `q` alone
/// makes (the part of (M1) that depends on the response).
pub(crate) fn mesh_force_of(
    system: &System,
    helices: &[usize],
    sources: &[(f64, f64, Complex64, Complex64)],
    w: f64,
    q: &[Complex64],
) -> Complex64 {
    helices
        .iter()
        .zip(sources)
        .map(|(&j, &(k, c, _, _))| Complex64::new(k, w * c) * system.couplings()[j].deflection(q))
        .sum()
}

/// Static mesh force k̄_j δ_s,j of every helix (model order) at input torque
/// `load_nm` and reference speed `speed_rpm` (speed enters only through
/// speed-dependent bearings), N: the load each helix carries (module docs).
pub fn static_mesh_forces_n(
    system: &System,
    load_nm: f64,
    speed_rpm: f64,
) -> Result<Vec<f64>, AnalysisError> {
    let op = operating_point_at(system, load_nm, speed_rpm, &MeshScale::Nominal)?;
    let mats = system.sparse_matrices(&op);
    let stiffness = mats.stiffness.clone();
    let space = SparseSpace::new(mats).map_err(|source| AnalysisError::Modal {
        speed_rpm,
        load_nm,
        source,
    })?;
    let delta_s = static_deflections(system, &op, &space, &stiffness)?;
    Ok(delta_s
        .iter()
        .zip(&op.mesh_stiffness_n_per_m)
        .map(|(d, k)| d * k)
        .collect())
}

/// Mesh frequency z_a |Ω_a| of gear set `set` at an operating point, rad/s.
pub fn mesh_frequency_rad_s(system: &System, op: &OperatingPoint, set: usize) -> f64 {
    let s = &system.model().gear_sets[set];
    f64::from(s.teeth_a) * op.shaft_speeds_rad_s[s.shaft_a].abs()
}

/// The lines with a source: (gear set, harmonic), sets outer, harmonics inner.
fn lines_of(
    system: &System,
    excitation: &MeshExcitation,
    options: &MeshResponseOptions,
) -> Vec<(usize, u32)> {
    let model = system.model();
    let mut out = Vec::new();
    for &set in &options.gear_sets {
        for &h in &options.harmonics {
            let ste = excitation
                .ste
                .iter()
                .any(|s| s.gear_set == set && s.harmonic == h && s.amplitude_m > 0.0);
            let ripple = excitation.ripple.is_some_and(|shape| {
                model.gear_sets[set].helices.iter().any(|&j| {
                    let m = &model.meshes[j];
                    ripple_coefficient(
                        shape,
                        m.variation_peak_to_peak,
                        m.geometry.transverse_contact_ratio(),
                        h,
                    )
                    .norm()
                        > 0.0
                })
            });
            if ste || ripple {
                out.push((set, h));
            }
        }
    }
    out
}

/// Complex amplitudes of every `(gear set, harmonic)` line at `speed_rpm`.
pub fn mesh_response_at(
    system: &System,
    load_nm: f64,
    speed_rpm: f64,
    excitation: &MeshExcitation,
    lines: &[(usize, u32)],
    probes: &[Probe],
) -> Result<Vec<LineAt>, AnalysisError> {
    let model = system.model();
    let op = operating_point_at(system, load_nm, speed_rpm, &MeshScale::Nominal)?;
    let modal = |source| AnalysisError::Modal {
        speed_rpm,
        load_nm,
        source,
    };
    let mats = system.sparse_matrices(&op);
    let stiffness = mats.stiffness.clone();
    let space = SparseSpace::new(mats).map_err(modal)?;
    let delta_s = if excitation.ripple.is_some() {
        static_deflections(system, &op, &space, &stiffness)?
    } else {
        vec![0.0; model.meshes.len()]
    };
    let bearings: Vec<_> = model
        .bearings
        .iter()
        .map(|b| {
            let shaft_rpm = op.shaft_speeds_rad_s[b.shaft] * 30.0 / PI;
            let pedestal = b.pedestal.as_ref().map(|p| model.pedestal_dofs(p));
            (b.node, pedestal, b.at(shaft_rpm))
        })
        .collect();
    let mut out = Vec::with_capacity(lines.len());
    for &(set, h) in lines {
        let w = f64::from(h) * mesh_frequency_rad_s(system, &op, set);
        let helices = &model.gear_sets[set].helices;
        let sources = helix_sources(system, &op, excitation, set, h);
        let mut q = source_vector(system, helices, &sources, w, &delta_s);
        if w > 0.0 {
            let lu = space.complex_lu(Complex64::new(0.0, w)).map_err(modal)?;
            lu.solve_in_place(&mut q);
        } else {
            // Standing still: no mesh cycle, no excitation.
            q.iter_mut().for_each(|v| *v = Complex64::new(0.0, 0.0));
        }
        if q.iter().any(|v| !v.re.is_finite() || !v.im.is_finite()) {
            return Err(AnalysisError::invalid(
                "mesh response",
                format!(
                    "the dynamic stiffness is singular at {speed_rpm} rpm ({:.3} Hz): \
                     an undamped mode at the mesh frequency",
                    w / TAU
                ),
            ));
        }
        let mut helix_force = Vec::with_capacity(helices.len());
        let mut helix_dte = Vec::with_capacity(helices.len());
        let mut static_force_n = Vec::with_capacity(helices.len());
        for (&j, &(k, c, e, p)) in helices.iter().zip(&sources) {
            let d = system.couplings()[j].deflection(&q);
            let (e, p) = if w > 0.0 {
                (e, p)
            } else {
                (Complex64::new(0.0, 0.0), Complex64::new(0.0, 0.0))
            };
            // (M1).
            helix_force.push(Complex64::new(k, w * c) * (d - e) + k * p * delta_s[j]);
            helix_dte.push(d);
            static_force_n.push(k * delta_s[j]);
        }
        let bearing_force = bearings
            .iter()
            .map(|(node, pedestal, (kb, cb))| {
                // On a pedestal the bearing acts on the node's x, y relative to it.
                let relative = |col: usize| -> Complex64 {
                    let under = match (pedestal, col) {
                        (Some(p), 0 | 1) => q[p[col]],
                        _ => Complex64::new(0.0, 0.0),
                    };
                    q[node.first_dof() + col] - under
                };
                let row = |r: usize| -> Complex64 {
                    (0..6)
                        .map(|col| relative(col) * Complex64::new(kb[r][col], w * cb[r][col]))
                        .sum()
                };
                (row(0), row(1))
            })
            .collect();
        let probe_values = probes
            .iter()
            .map(|p| probe_reading(p.direction, q[p.node.dof(Dof::X)], q[p.node.dof(Dof::Y)]))
            .collect();
        out.push(LineAt {
            frequency_hz: w / TAU,
            static_force_n,
            set_force: helix_force.iter().sum(),
            helix_force,
            helix_dte,
            bearing_force,
            probes: probe_values,
        });
    }
    Ok(out)
}

fn check_inputs(
    system: &System,
    excitation: &MeshExcitation,
    probes: &[Probe],
    options: &MeshResponseOptions,
) -> Result<(), AnalysisError> {
    let model = system.model();
    if model.gear_sets.is_empty() {
        return Err(AnalysisError::invalid(
            "mesh response",
            "the model has no gear set",
        ));
    }
    if options.gear_sets.is_empty() {
        return Err(AnalysisError::invalid("mesh response", "no gear set given"));
    }
    if let Some(g) = options
        .gear_sets
        .iter()
        .find(|&&g| g >= model.gear_sets.len())
    {
        return Err(AnalysisError::invalid(
            "mesh response",
            format!("gear set index {g} is not in the model"),
        ));
    }
    if options.harmonics.contains(&0) {
        return Err(AnalysisError::invalid(
            "mesh harmonic",
            "harmonic 0 is the static load, not an excitation; harmonics start at 1",
        ));
    }
    for s in &excitation.ste {
        if s.gear_set >= model.gear_sets.len() {
            return Err(AnalysisError::invalid(
                "transmission error",
                format!("gear set index {} is not in the model", s.gear_set),
            ));
        }
        if s.harmonic == 0 {
            return Err(AnalysisError::invalid(
                "transmission error",
                "harmonic 0 is a constant offset, not an excitation; harmonics start at 1",
            ));
        }
        if !(s.amplitude_m.is_finite() && s.amplitude_m >= 0.0 && s.phase_rad.is_finite()) {
            return Err(AnalysisError::invalid(
                "transmission error",
                format!(
                    "amplitude {} m at phase {} rad: need a finite amplitude ≥ 0",
                    s.amplitude_m, s.phase_rad
                ),
            ));
        }
    }
    if let Some(p) = probes.iter().find(|p| p.node.0 >= model.node_count) {
        return Err(AnalysisError::invalid(
            "probe",
            format!("{}: node {} is not in the model", p.name, p.node.0),
        ));
    }
    let s = &options.speeds_rpm;
    if s.is_empty() {
        return Err(AnalysisError::invalid("speed sweep", "no speed given"));
    }
    if s.iter().any(|v| !v.is_finite()) || s.windows(2).any(|w| w[1] <= w[0]) {
        return Err(AnalysisError::invalid(
            "speed sweep",
            "speeds must be finite and strictly increasing",
        ));
    }
    if !(0.0..1.0).contains(&options.min_peak_fraction) {
        return Err(AnalysisError::invalid(
            "mesh response",
            format!(
                "min_peak_fraction {} is not in [0, 1)",
                options.min_peak_fraction
            ),
        ));
    }
    Ok(())
}

/// The mesh-excitation response over `options.speeds_rpm`, with the set-force peaks.
/// Errors when no gear set and harmonic has a source (nothing would be computed).
pub fn mesh_response(
    system: &System,
    excitation: &MeshExcitation,
    probes: &[Probe],
    options: &MeshResponseOptions,
) -> Result<MeshResponse, AnalysisError> {
    check_inputs(system, excitation, probes, options)?;
    let model = system.model();
    let lines = lines_of(system, excitation, options);
    if lines.is_empty() {
        return Err(AnalysisError::invalid(
            "mesh response",
            "no source: no transmission error given for the chosen gear sets and \
             harmonics, and no stiffness ripple (variation peak-to-peak 0, ripple off, or \
             none at these harmonics)",
        ));
    }
    let load = options.load_nm;
    let mut at_speeds = Vec::with_capacity(options.speeds_rpm.len());
    for &speed in &options.speeds_rpm {
        at_speeds.push(mesh_response_at(
            system, load, speed, excitation, &lines, probes,
        )?);
    }
    let mut out_lines = Vec::with_capacity(lines.len());
    let mut peaks = Vec::new();
    for (l, &(set, h)) in lines.iter().enumerate() {
        let series = |f: &dyn Fn(&LineAt) -> f64| -> Vec<f64> {
            at_speeds.iter().map(|a| f(&a[l])).collect()
        };
        let set_force_n = series(&|a| a.set_force.norm());
        let helices = model.gear_sets[set]
            .helices
            .iter()
            .enumerate()
            .map(|(k, &j)| HelixSeries {
                name: model.meshes[j].name.clone(),
                static_force_n: series(&|a| a.static_force_n[k]),
                force_n: series(&|a| a.helix_force[k].norm()),
                dte_m: series(&|a| a.helix_dte[k].norm()),
            })
            .collect();
        let bearings = model
            .bearings
            .iter()
            .enumerate()
            .map(|(b, bearing)| BearingSeries {
                name: bearing.name.clone(),
                force_n: series(&|a| {
                    let (fx, fy) = a.bearing_force[b];
                    probe_reading(ProbeDirection::Major, fx, fy).0
                }),
            })
            .collect();
        let probe_series = probes
            .iter()
            .enumerate()
            .map(|(k, p)| ProbeResponse {
                name: p.name.clone(),
                direction: p.direction,
                amplitude_m: series(&|a| a.probes[k].0),
                phase_deg: unwrap_deg(
                    &series(&|a| a.probes[k].1),
                    if p.direction == ProbeDirection::Major {
                        180.0
                    } else {
                        360.0
                    },
                ),
            })
            .collect();
        let one = |speed: f64| -> Result<f64, AnalysisError> {
            let at = mesh_response_at(system, load, speed, excitation, &[(set, h)], &[])?;
            Ok(at[0].set_force.norm())
        };
        for i in peak_indices(&set_force_n, options.min_peak_fraction) {
            let refined = refine_maximum(&options.speeds_rpm, &set_force_n, i, &one)?;
            let op = operating_point_at(system, load, refined.speed_rpm, &MeshScale::Nominal)?;
            let f_hz = f64::from(h) * mesh_frequency_rad_s(system, &op, set) / TAU;
            peaks.push(MeshForcePeak {
                gear_set: model.gear_sets[set].name.clone(),
                harmonic: h,
                speed_rpm: refined.speed_rpm,
                frequency_hz: f_hz,
                force_n: refined.amplitude,
                half_power_rpm: refined.half_power_rpm,
                amplification_factor: refined.amplification_factor,
                nearest_mode: nearest_mode(system, &op, f_hz)?,
            });
        }
        out_lines.push(MeshLine {
            gear_set: model.gear_sets[set].name.clone(),
            harmonic: h,
            frequency_hz: series(&|a| a.frequency_hz),
            set_force_n,
            helices,
            bearings,
            probes: probe_series,
        });
    }
    Ok(MeshResponse {
        speeds_rpm: options.speeds_rpm.clone(),
        lines: out_lines,
        peaks,
    })
}

/// The oscillating mode whose natural frequency is nearest `f_hz` at `op`.
fn nearest_mode(
    system: &System,
    op: &OperatingPoint,
    f_hz: f64,
) -> Result<Option<MeshPeakMode>, AnalysisError> {
    let result = ModalSession::new(Solver::Fast)
        .solve(
            system,
            op,
            &Want::Cover {
                up_to_hz: (2.0 * f_hz).max(1.0),
            },
        )
        .map_err(|source| AnalysisError::Modal {
            speed_rpm: op.speed_rpm,
            load_nm: op.load_nm,
            source,
        })?;
    Ok(result
        .modes
        .iter()
        .filter(|m| !m.overdamped && !m.rigid_body)
        .min_by(|a, b| {
            (a.frequency_hz - f_hz)
                .abs()
                .total_cmp(&(b.frequency_hz - f_hz).abs())
        })
        .map(|m| MeshPeakMode {
            frequency_hz: m.frequency_hz,
            damping_ratio: m.damping_ratio,
            kind: m.kind,
        }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Fourier coefficient of the rectangular wave against a direct quadrature
    /// of the same wave as `sim` evaluates it.
    #[test]
    fn rectangular_ripple_coefficients_are_the_waves_fourier_series() {
        let (p, ea) = (0.2, 1.63);
        let wave = crate::sim::StiffnessVariation::rectangular(ea, p);
        let n = 200_000;
        for h in 1..=4u32 {
            let mut c = Complex64::new(0.0, 0.0);
            for k in 0..n {
                let x = (k as f64 + 0.5) / n as f64;
                c += wave.relative(x) * Complex64::from_polar(1.0, -TAU * f64::from(h) * x);
            }
            let quadrature = 2.0 * c / n as f64;
            let closed = ripple_coefficient(RippleShape::Rectangular, p, ea, h);
            // Midpoint rule on a step: error ~ p/n.
            assert!(
                (quadrature - closed).norm() < 1e-5,
                "h {h}: {quadrature} vs {closed}"
            );
        }
        assert_eq!(
            ripple_coefficient(RippleShape::Cosine, p, ea, 2),
            Complex64::new(0.0, 0.0)
        );
        assert!((ripple_coefficient(RippleShape::Cosine, p, ea, 1).re - 0.1).abs() < 1e-15);
    }
}

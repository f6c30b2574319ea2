//! Severity of a critical speed: how hard its order drives the mode at the crossing,
//! from the forced response of the model itself. A separation margin says where a
//! critical speed is; the severity says whether it matters.
//!
//! For a crossing of order o with mode r at speed N_c, input torque T:
//!
//! * **Mesh order** (harmonic h of gear set s): the dynamic mesh force of the set,
//!   F_dyn = |Σ_j F_j,d| (0-peak, `mesh_response` eq. M1), for the set's static
//!   transmission error A_h at that harmonic (the machine file's
//!   `transmission_error_um`, default 1/h µm) and, at h = 1, the cosine stiffness
//!   ripple of the model's `variation` — the sources `response --excitation mesh`
//!   takes by default. Judged against the static mesh force of the set at the rated
//!   load, F_rated (the tooth load the gears are rated for): the crossing is excited
//!   when F_dyn ≥ `mesh_force_threshold` · F_rated, i.e. when the dynamic factor at the
//!   rated load K_v = 1 + F_dyn/F_rated (ISO 6336-1 §6) reaches 1 + threshold. Also
//!   reported: K_v at the operating load, and the share of the mode's strain energy
//!   stored in the set's mesh springs, κ = Σ_j k_j |g_jᵀφ|² / Re(φᴴKφ).
//! * **Shaft 1×** (shaft s): the unbalance response to U_s on shaft s, the machine
//!   file's `excitation.unbalance_g_mm` or API 684's analysis unbalance
//!   U = 6350·W/N g·mm (W the shaft's mass with everything on it, kg; N its maximum
//!   continuous speed, rpm), placed at the node of shaft s where the mode's lateral
//!   motion is largest (API 684: where it excites the mode most). The severity is the
//!   largest 0-peak orbit (major semi-axis) along shaft s over the eccentricity
//!   e = U/W: for a Jeffcott rotor that is the amplification factor 1/(2ζ) at the
//!   critical, so the default threshold is API 684's AF 2.5, below which no separation
//!   margin is required.
//! * Any other order (shaft 2×, …): no source the model can state — severity unknown,
//!   the separation margin alone decides.
//!
//! **The verdict's number is the resonant part of the direct solve.** The direct
//! solve — one sparse complex LU of the dynamic stiffness at the crossing's frequency
//! (`mesh_response_at`, `response_at`: the `response` command's solver) — gives the
//! whole response there, exact whatever the neighbouring modes do; but much of it can
//! be the background of other modes (a strongly driven mode a few hundred rpm away
//! lifts the response at every crossing near it), which a separation margin to *this*
//! crossing cannot cure. The part an isolated crossing's own resonance makes is its
//! single-mode term q_r = φ (ψᴴf)/((iω − λ) ψᴴP′(λ)φ) + its conjugate term,
//! P′ = 2λM + D, from the mode's left and right eigenvectors ψ, φ. Where other
//! crossings of the same order lie within its half-power band N_c(1 ± ζ) (its
//! cluster: the modes resonate together, and their terms interfere — a peak can stand
//! between two crossings, or cancel at one), no single term says what the resonance
//! does, and the direct solve decides:
//!
//! > value = min(|q_r|, |direct|) for an isolated crossing, |direct| in a cluster;
//! > judged against the threshold.
//!
//! So a crossing whose direct response is small is never excited (no over-reporting),
//! and one that makes a resonance peak is (the single-mode estimate is within 10 % of
//! the direct peak at every isolated resonance of the rig, and every prominent direct
//! peak has an excited crossing: tests/physics/severity.rs). Computing ψ costs a factorisation
//! of P(λ), the same as the direct solve. The decision record
//! docs/decisions/analysis-0003-crossing-severity.md gives the thresholds' reasoning.
//!
//! Computed once per critical speed (per load the critical speeds are searched at),
//! never per input sample. Owns the computation only: no file, print or plot here.

use super::critical::CriticalSpeed;
use super::mesh_response::{
    helix_sources, mesh_force_of, mesh_response_at, source_vector, static_mesh_forces_n,
    MeshExcitation, RippleShape, SteAmplitude,
};
use super::orders::{ExcitationOrder, OrderSource};
use super::response::{
    add_unbalance_force, probe_reading, response_at, Probe, ProbeDirection, Unbalance,
};
use super::{operating_point_at, AnalysisError, MeshScale};
use crate::fem::{Dof, System};
use crate::modal::sparse::SparseSpace;
use crate::model::{Model, NodeId};
use num_complex::Complex64;
use rayon::prelude::*;
use serde::Serialize;
use std::f64::consts::TAU;

/// Default of [`SeverityOptions::mesh_force_threshold`]: a mesh crossing matters when
/// its dynamic mesh force reaches 5 % of the rated static mesh force (K_v at rated
/// load ≥ 1.05); docs/decisions/analysis-0003-crossing-severity.md.
pub const DEFAULT_MESH_FORCE_THRESHOLD: f64 = 0.05;
/// Default of [`SeverityOptions::unbalance_amplification_threshold`]: API 684's
/// amplification factor below which no separation margin is required.
pub const DEFAULT_UNBALANCE_AMPLIFICATION_THRESHOLD: f64 = super::margins::AF_NO_MARGIN;
/// API 684 analysis unbalance U = 6350 · W / N g·mm (W kg, N rpm).
pub const API_684_UNBALANCE_G_MM_RPM_PER_KG: f64 = 6350.0;

/// How severities are computed and judged.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeverityOptions {
    /// Factor on the static transmission error the machine file gives (or its
    /// default) for every gear set and harmonic.
    pub transmission_error_scale: f64,
    /// Stiffness ripple of the mesh excitation (the model's `variation`); None: STE only.
    pub ripple: Option<RippleShape>,
    /// A mesh crossing is excited when F_dyn ≥ this × the set's static mesh force at
    /// the rated load.
    pub mesh_force_threshold: f64,
    /// A shaft 1× crossing is excited when its unbalance response reaches this ×
    /// the unbalance eccentricity U/W.
    pub unbalance_amplification_threshold: f64,
}

impl Default for SeverityOptions {
    fn default() -> Self {
        Self {
            transmission_error_scale: 1.0,
            ripple: Some(RippleShape::Cosine),
            mesh_force_threshold: DEFAULT_MESH_FORCE_THRESHOLD,
            unbalance_amplification_threshold: DEFAULT_UNBALANCE_AMPLIFICATION_THRESHOLD,
        }
    }
}

impl SeverityOptions {
    /// Checks the settings.
    pub fn check(&self) -> Result<(), AnalysisError> {
        for (name, v) in [
            ("transmission error scale", self.transmission_error_scale),
            ("mesh force threshold", self.mesh_force_threshold),
            (
                "unbalance amplification threshold",
                self.unbalance_amplification_threshold,
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(AnalysisError::invalid(
                    "severity",
                    format!("{name} {v}: need a finite value ≥ 0"),
                ));
            }
        }
        Ok(())
    }

    /// The STE amplitude of gear set `set` at harmonic `h`, m.
    pub fn transmission_error_m(&self, model: &Model, set: usize, h: u32) -> f64 {
        self.transmission_error_scale * model.gear_sets[set].transmission_error_m(h)
    }
}

/// What the severity of a crossing measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SeverityKind {
    /// Dynamic mesh force of a gear set (mesh orders).
    MeshForce,
    /// Unbalance response along a shaft (shaft 1×).
    Unbalance,
    /// No source the model can state: the margin alone decides.
    Unknown,
}

impl SeverityKind {
    pub fn as_str(self) -> &'static str {
        match self {
            SeverityKind::MeshForce => "mesh_force",
            SeverityKind::Unbalance => "unbalance",
            SeverityKind::Unknown => "unknown",
        }
    }
}

/// How hard a crossing's order drives its mode (module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Severity {
    pub kind: SeverityKind,
    /// Mesh: F_dyn, N (0-peak). Unbalance: largest 0-peak orbit on the shaft, m. NaN
    /// when unknown.
    pub value: f64,
    /// `value` over its reference (mesh: F_rated; unbalance: U/W), compared with
    /// `threshold`. NaN when unknown.
    pub ratio: f64,
    /// The threshold `ratio` is judged against.
    pub threshold: f64,
    /// `ratio ≥ threshold`; None when unknown.
    pub excited: Option<bool>,
    /// The direct solve's response at the crossing (same unit as `value`): the
    /// resonant part plus everything else the excitation drives there; NaN when unknown.
    pub direct: f64,
    /// The single-mode estimate of the crossing's own mode alone (module docs); NaN
    /// when unknown.
    pub modal_estimate: f64,
    /// Crossings of this order resonating together with this one (overlapping
    /// half-power bands), itself included; 0 when unknown.
    pub cluster_size: usize,
    /// The source: STE amplitude, m (mesh), or unbalance, kg·m; NaN when unknown.
    pub source_amplitude: f64,
    /// Mesh: the set's static mesh force at the operating load, N (NaN otherwise).
    pub static_force_n: f64,
    /// Mesh: the set's static mesh force at the rated load, N (NaN otherwise).
    pub rated_static_force_n: f64,
    /// Mesh: 1 + F_dyn / F_static at the operating load (∞ unloaded; NaN otherwise).
    pub dynamic_factor: f64,
    /// Mesh: share of the mode's strain energy in the set's mesh springs (NaN
    /// otherwise).
    pub mesh_energy_share: f64,
}

impl Severity {
    /// An order without a source the model can state.
    pub fn unknown() -> Severity {
        Severity {
            kind: SeverityKind::Unknown,
            value: f64::NAN,
            ratio: f64::NAN,
            threshold: f64::NAN,
            excited: None,
            direct: f64::NAN,
            modal_estimate: f64::NAN,
            cluster_size: 0,
            source_amplitude: f64::NAN,
            static_force_n: f64::NAN,
            rated_static_force_n: f64::NAN,
            dynamic_factor: f64::NAN,
            mesh_energy_share: f64::NAN,
        }
    }

    /// The crossing is judged not excited (reported, not alerted).
    pub fn not_excited(&self) -> bool {
        self.excited == Some(false)
    }

    /// One line in words, e.g. "F_dyn 75 N = 0.5 % of the rated mesh force
    /// (threshold 5 %)".
    pub fn describe(&self) -> String {
        match self.kind {
            SeverityKind::MeshForce => format!(
                "F_dyn {:.0} N = {:.1} % of the rated mesh force (threshold {:.1} %)",
                self.value,
                100.0 * self.ratio,
                100.0 * self.threshold
            ),
            SeverityKind::Unbalance => format!(
                "unbalance response {:.2} µm = {:.2} × U/W (threshold {:.2})",
                self.value * 1e6,
                self.ratio,
                self.threshold
            ),
            SeverityKind::Unknown => "severity unknown (no source in the model)".into(),
        }
    }
}

/// The severity of every critical speed in `criticals` (each found at `load_nm`),
/// in their order; `orders` holds every order the criticals name. Parallel over the
/// criticals (rayon); results are the same as one by one.
pub fn severities(
    system: &System,
    load_nm: f64,
    criticals: &[CriticalSpeed],
    orders: &[ExcitationOrder],
    options: &SeverityOptions,
) -> Result<Vec<Severity>, AnalysisError> {
    options.check()?;
    let model = system.model();
    let rated = model.operating.rated_load_nm;
    let needs_mesh = criticals.iter().any(|c| {
        matches!(
            order_source(orders, &c.order),
            Some(OrderSource::Mesh { .. })
        )
    });
    // The static mesh forces do not depend on the crossing: once at the load and once
    // at the rated load (the operating load when no rating is given).
    let statics = if needs_mesh {
        let at_load = static_mesh_forces_n(system, load_nm, 0.0)?;
        let at_rated = if rated > 0.0 && rated != load_nm {
            static_mesh_forces_n(system, rated, 0.0)?
        } else {
            at_load.clone()
        };
        StaticForces { at_load, at_rated }
    } else {
        StaticForces {
            at_load: Vec::new(),
            at_rated: Vec::new(),
        }
    };
    let prepared: Vec<Option<Crossing>> = criticals
        .par_iter()
        .map(|c| {
            Crossing::new(
                system,
                load_nm,
                c,
                order_source(orders, &c.order),
                &statics,
                options,
            )
        })
        .collect::<Result<_, _>>()?;
    let clusters = clusters(criticals, &prepared);
    Ok((0..criticals.len())
        .into_par_iter()
        .map(|i| match &prepared[i] {
            None => Severity::unknown(),
            Some(x) => x.severity(system, &clusters[i], &prepared, options),
        })
        .collect())
}

fn order_source(orders: &[ExcitationOrder], name: &str) -> Option<OrderSource> {
    orders.iter().find(|o| o.name == name).map(|o| o.source)
}

/// Static mesh force per helix at the operating and at the rated load, N.
struct StaticForces {
    at_load: Vec<f64>,
    at_rated: Vec<f64>,
}

/// The crossing's mode as the single-mode term of the resolvent needs it (module
/// docs): λ, right vector φ, y = ψ̄ (ψ the left vector) and a = ψᴴP′(λ)φ.
struct ModalTerm {
    lambda: Complex64,
    phi: Vec<Complex64>,
    y: Vec<Complex64>,
    a: Complex64,
}

impl ModalTerm {
    /// The mode's left vector at its crossing, by inverse iteration on P(λ)ᵀ.
    fn new(space: &SparseSpace, c: &CriticalSpeed) -> Result<ModalTerm, AnalysisError> {
        let modal = |source| AnalysisError::Modal {
            speed_rpm: c.speed_rpm,
            load_nm: f64::NAN,
            source,
        };
        let wn = TAU * c.undamped_frequency_hz;
        let lambda = Complex64::new(-c.damping_ratio * wn, TAU * c.frequency_hz);
        let phi = c.shape.clone();
        let n = phi.len();
        // ψᴴP(λ) = 0 ⇔ P(λ)ᵀ ψ̄ = 0. Shifted off λ by 1e-9 |λ| so the factor exists;
        // from ψ̄ ≈ φ̄ (nearly symmetric pencils) two steps suffice.
        let lu = space
            .complex_lu(lambda * Complex64::new(1.0 + 1e-9, 1e-9))
            .map_err(modal)?;
        let mut y: Vec<Complex64> = phi.iter().map(|v| v.conj()).collect();
        for _ in 0..2 {
            lu.solve_transpose_in_place(&mut y);
            let norm = y.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt();
            if !(norm.is_finite() && norm > 0.0) {
                return Err(AnalysisError::invalid(
                    "severity",
                    format!(
                        "the left eigenvector of the {:.1} Hz mode at {:.1} rpm is not finite",
                        c.frequency_hz, c.speed_rpm
                    ),
                ));
            }
            y.iter_mut().for_each(|v| *v /= norm);
        }
        let mats = &space.mats;
        let (mut mphi, mut dphi) = (
            vec![Complex64::new(0.0, 0.0); n],
            vec![Complex64::new(0.0, 0.0); n],
        );
        mats.pattern.mul_add(&mats.mass, &phi, &mut mphi);
        mats.pattern.mul_add(&mats.damping, &phi, &mut dphi);
        let a: Complex64 = (0..n)
            .map(|i| y[i] * (2.0 * lambda * mphi[i] + dphi[i]))
            .sum();
        if !(a.is_finite() && a.norm() > 0.0) {
            return Err(AnalysisError::invalid(
                "severity",
                format!(
                    "the {:.1} Hz mode at {:.1} rpm is defective (ψᴴP′φ = 0)",
                    c.frequency_hz, c.speed_rpm
                ),
            ));
        }
        Ok(ModalTerm { lambda, phi, y, a })
    }

    /// q_r(ω) = φ (ψᴴf)/((iω − λ) a) + φ̄ (ψᵀf)/((iω − λ̄) ā), added to `q`.
    fn add_response(&self, f: &[Complex64], w: f64, q: &mut [Complex64]) {
        let iw = Complex64::new(0.0, w);
        let psi_h_f: Complex64 = self.y.iter().zip(f).map(|(y, f)| y * f).sum();
        let psi_t_f: Complex64 = self.y.iter().zip(f).map(|(y, f)| y.conj() * f).sum();
        let here = psi_h_f / ((iw - self.lambda) * self.a);
        let mirror = psi_t_f / ((iw - self.lambda.conj()) * self.a.conj());
        for (q, p) in q.iter_mut().zip(&self.phi) {
            *q += p * here + p.conj() * mirror;
        }
    }
}

/// What drives a crossing, with everything the direct solve found there.
enum Drive {
    /// A gear set's mesh harmonic: the complex set force of the direct solve.
    Mesh {
        set: usize,
        sources: Vec<(f64, f64, Complex64, Complex64)>,
        set_force: Complex64,
        amplitude_m: f64,
        static_force_n: f64,
        rated_static_force_n: f64,
        mesh_energy_share: f64,
    },
    /// A shaft's unbalance: the complex (x, y) response of the direct solve at each
    /// node of the shaft.
    Unbalance {
        nodes: Vec<NodeId>,
        motion: Vec<(Complex64, Complex64)>,
        unbalance_kg_m: f64,
        eccentricity_m: f64,
    },
}

/// One crossing with a source: its excitation force f, the direct response and the
/// mode's single-mode term.
struct Crossing {
    drive: Drive,
    force: Vec<Complex64>,
    w: f64,
    term: ModalTerm,
}

impl Crossing {
    fn new(
        system: &System,
        load_nm: f64,
        c: &CriticalSpeed,
        source: Option<OrderSource>,
        statics: &StaticForces,
        options: &SeverityOptions,
    ) -> Result<Option<Crossing>, AnalysisError> {
        let model = system.model();
        let op = operating_point_at(system, load_nm, c.speed_rpm, &MeshScale::Nominal)?;
        // For the left vector's LU of P(λ) alone: no Cholesky check of M (the mode was
        // found, and M checked, by the modal solve at this point).
        let space = || {
            SparseSpace::without_mass_check(system.sparse_matrices(&op)).map_err(|source| {
                AnalysisError::Modal {
                    speed_rpm: c.speed_rpm,
                    load_nm,
                    source,
                }
            })
        };
        match source {
            Some(OrderSource::Mesh { gear_set, harmonic }) => {
                let amplitude_m = options.transmission_error_m(model, gear_set, harmonic);
                let excitation = MeshExcitation {
                    ste: vec![SteAmplitude {
                        gear_set,
                        harmonic,
                        amplitude_m,
                        phase_rad: 0.0,
                    }],
                    ripple: options.ripple,
                };
                // The direct solve: the `response` command's own function.
                let at = mesh_response_at(
                    system,
                    load_nm,
                    c.speed_rpm,
                    &excitation,
                    &[(gear_set, harmonic)],
                    &[],
                )?;
                let w = TAU * at[0].frequency_hz;
                let helices = &model.gear_sets[gear_set].helices;
                let sources = helix_sources(system, &op, &excitation, gear_set, harmonic);
                let delta_s: Vec<f64> = (statics.at_load.iter().zip(&op.mesh_stiffness_n_per_m))
                    .map(|(f, k)| if *k > 0.0 { f / k } else { 0.0 })
                    .collect();
                let delta_s = if options.ripple.is_some() {
                    delta_s
                } else {
                    vec![0.0; delta_s.len()]
                };
                let force = source_vector(system, helices, &sources, w, &delta_s);
                let sum = |v: &[f64]| helices.iter().map(|&j| v[j]).sum::<f64>();
                Ok(Some(Crossing {
                    drive: Drive::Mesh {
                        set: gear_set,
                        set_force: at[0].set_force,
                        amplitude_m,
                        static_force_n: sum(&statics.at_load),
                        rated_static_force_n: sum(&statics.at_rated),
                        mesh_energy_share: mesh_energy_share(system, &op, &c.shape, helices),
                        sources,
                    },
                    force,
                    w,
                    term: ModalTerm::new(&space()?, c)?,
                }))
            }
            Some(OrderSource::Shaft { shaft, multiple: 1 }) => {
                let s = &model.shafts[shaft];
                let nodes: Vec<NodeId> = (0..s.node_count()).map(|k| s.node(k)).collect();
                let lateral = |node: NodeId| {
                    c.shape[node.dof(Dof::X)].norm_sqr() + c.shape[node.dof(Dof::Y)].norm_sqr()
                };
                let at = nodes
                    .iter()
                    .copied()
                    .max_by(|a, b| lateral(*a).total_cmp(&lateral(*b)))
                    .unwrap_or(s.first_node);
                let unbalance = Unbalance {
                    shaft,
                    node: at,
                    mass_eccentricity_kg_m: analysis_unbalance_kg_m(system, shaft),
                    phase_deg: 0.0,
                };
                let probes: Vec<Probe> = nodes
                    .iter()
                    .flat_map(|&node| {
                        [ProbeDirection::X, ProbeDirection::Y].map(|direction| Probe {
                            name: String::new(),
                            node,
                            direction,
                        })
                    })
                    .collect();
                // The direct solve: the `response` command's own function.
                let readings = response_at(
                    system,
                    load_nm,
                    c.speed_rpm,
                    std::slice::from_ref(&unbalance),
                    &probes,
                )?;
                let motion = readings
                    .chunks(2)
                    .map(|xy| {
                        (
                            Complex64::from_polar(xy[0].0, finite_or_zero(xy[0].1)),
                            Complex64::from_polar(xy[1].0, finite_or_zero(xy[1].1)),
                        )
                    })
                    .collect();
                let mut force = vec![Complex64::new(0.0, 0.0); system.dof_count()];
                add_unbalance_force(&op, &unbalance, &mut force);
                let mass = shaft_mass_kg(system, shaft);
                Ok(Some(Crossing {
                    drive: Drive::Unbalance {
                        nodes,
                        motion,
                        unbalance_kg_m: unbalance.mass_eccentricity_kg_m,
                        eccentricity_m: if mass > 0.0 {
                            unbalance.mass_eccentricity_kg_m / mass
                        } else {
                            f64::NAN
                        },
                    },
                    force,
                    w: op.shaft_speeds_rad_s[shaft].abs(),
                    term: ModalTerm::new(&space()?, c)?,
                }))
            }
            _ => Ok(None),
        }
    }

    /// The severity with the crossing's cluster `members` (indices into `all`,
    /// itself included): their single-mode terms make the resonant part of the
    /// direct response, the rest is background (module docs).
    fn severity(
        &self,
        system: &System,
        members: &[usize],
        all: &[Option<Crossing>],
        options: &SeverityOptions,
    ) -> Severity {
        let n = self.force.len();
        let mut own = vec![Complex64::new(0.0, 0.0); n];
        self.term.add_response(&self.force, self.w, &mut own);
        let mut resonant = vec![Complex64::new(0.0, 0.0); n];
        for x in members.iter().filter_map(|&j| all[j].as_ref()) {
            x.term.add_response(&self.force, self.w, &mut resonant);
        }
        match &self.drive {
            Drive::Mesh {
                set,
                sources,
                set_force,
                amplitude_m,
                static_force_n,
                rated_static_force_n,
                mesh_energy_share,
            } => {
                let helices = &system.model().gear_sets[*set].helices;
                let force_of = |q: &[Complex64]| mesh_force_of(system, helices, sources, self.w, q);
                let modal_estimate = force_of(&own).norm();
                let cluster = force_of(&resonant);
                let direct = set_force.norm();
                // Isolated: the resonant part, never more than the direct solve found.
                // Clustered: the direct solve decides (module docs).
                let value = if members.len() > 1 {
                    direct
                } else {
                    cluster.norm().min(direct)
                };
                let ratio = value / rated_static_force_n;
                Severity {
                    kind: SeverityKind::MeshForce,
                    value,
                    direct,
                    ratio: if ratio.is_finite() { ratio } else { f64::NAN },
                    threshold: options.mesh_force_threshold,
                    excited: ratio
                        .is_finite()
                        .then_some(ratio >= options.mesh_force_threshold),
                    modal_estimate,
                    cluster_size: members.len(),
                    source_amplitude: *amplitude_m,
                    static_force_n: *static_force_n,
                    rated_static_force_n: *rated_static_force_n,
                    dynamic_factor: 1.0 + direct / static_force_n,
                    mesh_energy_share: *mesh_energy_share,
                }
            }
            Drive::Unbalance {
                nodes,
                motion,
                unbalance_kg_m,
                eccentricity_m,
            } => {
                let orbit =
                    |q: (Complex64, Complex64)| probe_reading(ProbeDirection::Major, q.0, q.1).0;
                let at = |q: &[Complex64], node: NodeId| (q[node.dof(Dof::X)], q[node.dof(Dof::Y)]);
                let (mut direct, mut value, mut modal_estimate) = (0.0f64, 0.0f64, 0.0f64);
                for (&node, &d) in nodes.iter().zip(motion) {
                    let r = at(&resonant, node);
                    direct = direct.max(orbit(d));
                    value = value.max(if members.len() > 1 {
                        orbit(d)
                    } else {
                        orbit(r).min(orbit(d))
                    });
                    modal_estimate = modal_estimate.max(orbit(at(&own, node)));
                }
                let ratio = value / eccentricity_m;
                Severity {
                    kind: SeverityKind::Unbalance,
                    value,
                    direct,
                    ratio: if ratio.is_finite() { ratio } else { f64::NAN },
                    threshold: options.unbalance_amplification_threshold,
                    excited: ratio
                        .is_finite()
                        .then_some(ratio >= options.unbalance_amplification_threshold),
                    modal_estimate,
                    cluster_size: members.len(),
                    source_amplitude: *unbalance_kg_m,
                    static_force_n: f64::NAN,
                    rated_static_force_n: f64::NAN,
                    dynamic_factor: f64::NAN,
                    mesh_energy_share: f64::NAN,
                }
            }
        }
    }
}

fn finite_or_zero(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

/// For each crossing, the crossings of its order whose half-power band in speed,
/// N_c(1 ± ζ), overlaps its own (itself included): the modes that resonate with it.
/// Not transitive: a chain of overlapping bands does not make far modes one cluster.
fn clusters(criticals: &[CriticalSpeed], prepared: &[Option<Crossing>]) -> Vec<Vec<usize>> {
    let overlap = |a: &CriticalSpeed, b: &CriticalSpeed| {
        a.order == b.order
            && (a.speed_rpm - b.speed_rpm).abs()
                <= a.damping_ratio * a.speed_rpm + b.damping_ratio * b.speed_rpm
    };
    (0..criticals.len())
        .map(|i| {
            (0..criticals.len())
                .filter(|&j| {
                    j == i || (prepared[j].is_some() && overlap(&criticals[i], &criticals[j]))
                })
                .collect()
        })
        .collect()
}

/// κ = Σ_j k_j |g_jᵀφ|² / Re(φᴴKφ) over `helices` at `op`.
pub fn mesh_energy_share(
    system: &System,
    op: &crate::fem::OperatingPoint,
    shape: &[Complex64],
    helices: &[usize],
) -> f64 {
    let mats = system.sparse_matrices(op);
    let mut k_phi = vec![Complex64::new(0.0, 0.0); shape.len()];
    mats.pattern.mul_add(&mats.stiffness, shape, &mut k_phi);
    let total: f64 = shape
        .iter()
        .zip(&k_phi)
        .map(|(p, kp)| (p.conj() * kp).re)
        .sum();
    let mesh: f64 = helices
        .iter()
        .map(|&j| op.mesh_stiffness_n_per_m[j] * system.couplings()[j].deflection(shape).norm_sqr())
        .sum();
    if total > 0.0 {
        mesh / total
    } else {
        f64::NAN
    }
}

/// Mass of shaft `shaft` with everything on it (disks, gears, bearing masses), kg: the
/// rigid x-translation of its nodes through the assembled mass matrix.
pub fn shaft_mass_kg(system: &System, shaft: usize) -> f64 {
    let model = system.model();
    let s = &model.shafts[shaft];
    let pattern = system.pattern();
    let mass = system.mass_values();
    let nodes = s.first_node.0..s.first_node.0 + s.node_count();
    let on_shaft = |i: usize| {
        i < model.node_dof_count()
            && Dof::of_index(i) == Dof::X
            && nodes.contains(&(i / crate::fem::DOF_PER_NODE))
    };
    let mut total = 0.0;
    for j in (0..pattern.n).filter(|&j| on_shaft(j)) {
        let column = pattern.col_ptr[j]..pattern.col_ptr[j + 1];
        total += (pattern.row_idx[column.clone()].iter().zip(&mass[column]))
            .filter(|(&i, _)| on_shaft(i))
            .map(|(_, m)| m)
            .sum::<f64>();
    }
    total
}

/// The unbalance a shaft-order severity is judged with, kg·m: the machine file's, or
/// API 684's 6350·W/N g·mm with W the shaft's mass and N its maximum continuous speed.
pub fn analysis_unbalance_kg_m(system: &System, shaft: usize) -> f64 {
    let model = system.model();
    if let Some(u) = model
        .excitation
        .unbalance_kg_m
        .get(shaft)
        .copied()
        .flatten()
    {
        return u;
    }
    let n_rpm = model.shafts[shaft].speed_ratio.abs() * model.operating.max_continuous_speed_rpm;
    API_684_UNBALANCE_G_MM_RPM_PER_KG * shaft_mass_kg(system, shaft) / n_rpm * 1e-6
}

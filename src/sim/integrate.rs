//! Implicit time integration of the geared rotor with nonlinear meshes:
//! M q̈ + (C + Σ_s Ω_s G_s) q̇ + K_lin q + Σ_h f_h(g_h·q, g_h·q̇, t) g_h = F (paper eq. 38).
//!
//! Owns the Newmark average-acceleration scheme (β = 1/4, γ = 1/2), the Newton
//! iteration on the mesh forces, step bisection at contact loss and re-contact,
//! the speed profile, the loaded static state and the recorded traces. It must
//! not read files, print or plot: `cli::simulate` does that with [`SimResult`]
//! (from `report::simulate`).
//!
//! Linear part. `K_lin` and `C + Σ Ω_s G_s` come from [`System::matrices`] with
//! every mesh stiffness and damping set to zero; the meshes enter only through
//! their rank-1 forces f_h g_h. The effective matrix K̂ = K_lin + (4/h²) M + (2/h) D
//! is factored once per (step, speed); with Z = K̂⁻¹ G (G = [g_1 … g_H]) a step
//! reduces to H scalar unknowns δ_h = g_h·q: δ = Gᵀ K̂⁻¹ b − (GᵀZ) f(δ), solved by
//! Newton (tangent ∂f/∂δ = k + (2/h) c in contact, 0 in the gap), then
//! q = K̂⁻¹ b − Z f.
//!
//! Load. The input torque acts on θz of the reference shaft's first node, the
//! load torque on θz of the last node of the output shaft (the last non-reference
//! shaft). The static state solves (K_lin + Σ k_mean g gᵀ) q_s = T_in e_in with the
//! output θz held: the reaction there is the load torque, applied from then on as a
//! constant, so q_s is an equilibrium of the free (torsionally unrestrained) system
//! and the rigid-body torsion mode is neither loaded nor excited (g is orthogonal
//! to it). The run starts at rest in q_s. The sense of T_in is the one that
//! compresses the drive flank (static δ > 0).
//!
//! Speed. Ω_s(t) = ratio_s · Ω_ref(t) sets the gyroscopic matrices (frozen within a
//! step, refactored when Ω_ref moved by more than a relative tolerance; no dΩ/dt
//! terms) and the mesh phase φ = z_a θ_a / 2π with θ_a = ∫ Ω_a dt.

use super::mesh_force::{Contact, HelixLaw, MeshForce, StiffnessVariation, TransmissionError};
use crate::fem::{AssemblyError, Dof, OperatingPoint, System};
use crate::model::{Coefficients, HelixMesh, Model, NodeId};
use faer::linalg::solvers::{PartialPivLu, Solve};
use faer::Mat;
use std::f64::consts::PI;
use thiserror::Error;

/// Why a simulation could not be set up or run.
#[derive(Debug, Error)]
pub enum SimError {
    #[error("simulation option {what}: {reason}")]
    InvalidOption { what: String, reason: String },
    #[error("assembling the operating point: {0}")]
    Assembly(#[from] AssemblyError),
    #[error("static loaded state: {0}")]
    StaticSolve(String),
    #[error(
        "t = {time_s:.6e} s: the mesh-force Newton iteration did not converge at the smallest step"
    )]
    NoConvergence { time_s: f64 },
    #[error(
        "t = {time_s:.6e} s: the state is no longer finite (step too large or model unstable)"
    )]
    NotFinite { time_s: f64 },
}

/// Reference-shaft speed over the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SpeedProfile {
    Constant {
        speed_rpm: f64,
    },
    /// Linear ramp from `from_rpm` at t = 0 to `to_rpm` at `duration_s`, constant after.
    Ramp {
        from_rpm: f64,
        to_rpm: f64,
        duration_s: f64,
    },
}

impl SpeedProfile {
    /// Reference speed at `t`, rpm.
    pub fn speed_rpm(&self, time_s: f64) -> f64 {
        match *self {
            Self::Constant { speed_rpm } => speed_rpm,
            Self::Ramp {
                from_rpm,
                to_rpm,
                duration_s,
            } => {
                let x = if duration_s > 0.0 {
                    (time_s / duration_s).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                from_rpm + (to_rpm - from_rpm) * x
            }
        }
    }

    /// Reference shaft angle ∫₀ᵗ Ω dt, rad.
    pub fn angle_rad(&self, time_s: f64) -> f64 {
        let w = |rpm: f64| rpm * PI / 30.0;
        match *self {
            Self::Constant { speed_rpm } => w(speed_rpm) * time_s,
            Self::Ramp {
                from_rpm,
                to_rpm,
                duration_s,
            } => {
                let tr = time_s.min(duration_s).max(0.0);
                let alpha = if duration_s > 0.0 {
                    (w(to_rpm) - w(from_rpm)) / duration_s
                } else {
                    0.0
                };
                w(from_rpm) * tr + 0.5 * alpha * tr * tr + w(to_rpm) * (time_s - tr).max(0.0)
            }
        }
    }

    /// Largest |speed| of the profile, rpm.
    pub fn max_abs_rpm(&self) -> f64 {
        match *self {
            Self::Constant { speed_rpm } => speed_rpm.abs(),
            Self::Ramp {
                from_rpm, to_rpm, ..
            } => from_rpm.abs().max(to_rpm.abs()),
        }
    }
}

/// Which time-varying mesh stiffness every helix gets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VariationModel {
    /// Rectangular wave of the helix's ε_α with the model's `variation_peak_to_peak`
    /// (constant when that is 0).
    FromModel,
    /// k(t) = k_mean.
    Constant,
    /// Rectangular wave of ε_α; peak-to-peak given, or 1/ε_α (contact-ratio model) when `None`.
    Rectangular { peak_to_peak: Option<f64> },
    /// Contact-line-length model in ε_α, ε_β; rescaled to a peak-to-peak when given.
    ContactLine { peak_to_peak: Option<f64> },
    /// ½ peak-to-peak · cos 2πφ (one harmonic); the model's `variation_peak_to_peak`
    /// when `None`.
    Cosine { peak_to_peak: Option<f64> },
}

/// Everything a run needs beyond the model.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOptions {
    pub speed: SpeedProfile,
    pub duration_s: f64,
    /// Input torque on the reference shaft, N·m (sets the mesh stiffness law's load too).
    pub load_nm: f64,
    /// Fixed output step; `None`: from `steps_per_mesh_cycle` at the highest mesh frequency.
    pub time_step_s: Option<f64>,
    pub steps_per_mesh_cycle: f64,
    /// Overrides every helix's backlash B (half play), m.
    pub backlash_m: Option<f64>,
    /// Static transmission error of every helix (shifted by the helix phase).
    pub ste: TransmissionError,
    pub variation: VariationModel,
    /// Halvings of a step allowed to land near a contact event.
    pub max_event_bisections: u32,
    /// Refactor when Ω_ref moved by more than this fraction since the last factorization.
    pub speed_refactor_tolerance: f64,
    pub input_node: Option<NodeId>,
    pub output_node: Option<NodeId>,
    /// DOFs whose displacement is recorded.
    pub probes: Vec<(NodeId, Dof)>,
    /// Added to the static state at t = 0, m / rad (one per DOF).
    pub initial_displacement: Option<Vec<f64>>,
    /// Initial velocity, m/s / rad/s (one per DOF).
    pub initial_velocity: Option<Vec<f64>>,
    /// Record every this many output steps.
    pub record_every: usize,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            speed: SpeedProfile::Constant { speed_rpm: 0.0 },
            duration_s: 0.1,
            load_nm: 0.0,
            time_step_s: None,
            steps_per_mesh_cycle: 40.0,
            backlash_m: None,
            ste: TransmissionError::default(),
            variation: VariationModel::FromModel,
            max_event_bisections: 6,
            speed_refactor_tolerance: 1e-3,
            input_node: None,
            output_node: None,
            probes: Vec::new(),
            initial_displacement: None,
            initial_velocity: None,
            record_every: 1,
        }
    }
}

/// State at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    pub time_s: f64,
    /// Displacement from the unloaded, touching mesh (m, rad).
    pub q: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
    pub contacts: Vec<Contact>,
    pub forces: Vec<MeshForce>,
}

/// Recorded trace of one helix.
#[derive(Debug, Clone, PartialEq)]
pub struct HelixTrace {
    pub name: String,
    pub gear_set: usize,
    /// Static mesh deflection δ_s = g·q_s, m.
    pub static_deflection_m: f64,
    /// Static mesh force k_mean δ_s, N.
    pub static_force_n: f64,
    pub mean_stiffness_n_per_m: f64,
    /// Mesh force along the tooth normal, N.
    pub force_n: Vec<f64>,
    /// Dynamic transmission error g·q − δ_s, m.
    pub dte_m: Vec<f64>,
    pub contact: Vec<Contact>,
}

/// Force a bearing transmits to ground, K_b q + C_b q̇ (x, y, z), N.
#[derive(Debug, Clone, PartialEq)]
pub struct BearingTrace {
    pub name: String,
    pub fx_n: Vec<f64>,
    pub fy_n: Vec<f64>,
    pub fz_n: Vec<f64>,
}

/// Displacement of one DOF over time.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeTrace {
    pub node: NodeId,
    pub dof: Dof,
    pub displacement: Vec<f64>,
}

/// A change of contact state of one helix (landed within the smallest bisected step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactEvent {
    pub time_s: f64,
    pub speed_rpm: f64,
    pub helix: usize,
    pub from: Contact,
    pub to: Contact,
}

/// Work counters of a run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepStats {
    pub output_steps: u64,
    pub substeps: u64,
    pub factorizations: u64,
    pub newton_iterations: u64,
    pub enumerated_steps: u64,
}

/// Events kept in [`SimResult::events`]; later ones are only counted.
const MAX_EVENTS_KEPT: usize = 100_000;

/// The recorded run.
#[derive(Debug, Clone, PartialEq)]
pub struct SimResult {
    pub time_s: Vec<f64>,
    pub speed_rpm: Vec<f64>,
    pub helices: Vec<HelixTrace>,
    pub bearings: Vec<BearingTrace>,
    pub probes: Vec<ProbeTrace>,
    pub events: Vec<ContactEvent>,
    pub event_count: u64,
    pub time_step_s: f64,
    pub input_torque_nm: f64,
    pub output_torque_nm: f64,
    pub stats: StepStats,
}

/// One factorization of K̂ at a step size.
struct Factor {
    h: f64,
    lu: PartialPivLu<f64>,
    /// Z_h = K̂⁻¹ g_h (dense, one per helix).
    z: Vec<Vec<f64>>,
    /// S = Gᵀ Z, row-major H×H.
    s: Vec<f64>,
}

/// A bearing's first DOF and its (K, C) at the current speed.
/// A bearing's first node DOF, its pedestal's x, y DOFs (if on one), stiffness, damping.
type BearingAt = (usize, Option<[usize; 2]>, Coefficients, Coefficients);

/// Linear matrices at the speed of the last factorization.
struct Linear {
    omega_ref_rad_s: f64,
    /// Row-major n×n.
    damping: Vec<f64>,
    stiffness: Vec<f64>,
    stiffness_mat: Mat<f64>,
    damping_mat: Mat<f64>,
    /// (first DOF, K_b, C_b) per bearing.
    bearings: Vec<BearingAt>,
    factors: Vec<Factor>,
}

/// A time-domain run in progress.
pub struct Simulation<'a> {
    system: &'a System,
    opts: SimOptions,
    n: usize,
    laws: Vec<HelixLaw>,
    /// Dense g_h (length n).
    g: Vec<Vec<f64>>,
    /// Per helix: (teeth of gear a, ratio of shaft a).
    mesh_kinematics: Vec<(f64, f64)>,
    mass: Vec<f64>,
    mass_mat: Mat<f64>,
    force: Vec<f64>,
    q_static: Vec<f64>,
    static_delta: Vec<f64>,
    input_torque_nm: f64,
    output_torque_nm: f64,
    h: f64,
    linear: Linear,
    state: State,
    step_index: u64,
    result: SimResult,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// y += A x for row-major A.
fn mat_vec_add(a: &[f64], x: &[f64], y: &mut [f64]) {
    let n = x.len();
    for (i, yi) in y.iter_mut().enumerate() {
        *yi += dot(&a[i * n..(i + 1) * n], x);
    }
}

fn row_major(m: &Mat<f64>) -> Vec<f64> {
    let (r, c) = (m.nrows(), m.ncols());
    let mut out = vec![0.0; r * c];
    for i in 0..r {
        for j in 0..c {
            out[i * c + j] = m[(i, j)];
        }
    }
    out
}

fn col(v: &[f64]) -> Mat<f64> {
    Mat::from_fn(v.len(), 1, |i, _| v[i])
}

/// Solves a small dense system in place by Gaussian elimination with partial pivoting;
/// false when singular.
fn small_solve(a: &mut [f64], b: &mut [f64]) -> bool {
    let n = b.len();
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[i * n + k].abs().total_cmp(&a[j * n + k].abs()))
            .unwrap_or(k);
        if a[p * n + k] == 0.0 || !a[p * n + k].is_finite() {
            return false;
        }
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
            b.swap(k, p);
        }
        for i in k + 1..n {
            let f = a[i * n + k] / a[k * n + k];
            for j in k..n {
                a[i * n + j] -= f * a[k * n + j];
            }
            b[i] -= f * b[k];
        }
    }
    for k in (0..n).rev() {
        let s: f64 = (k + 1..n).map(|j| a[k * n + j] * b[j]).sum();
        b[k] = (b[k] - s) / a[k * n + k];
    }
    true
}

/// A [`SimError::InvalidOption`] for option `what`.
fn invalid(what: &str, reason: String) -> SimError {
    SimError::InvalidOption {
        what: what.to_string(),
        reason,
    }
}

/// Checks the options that need no assembly: durations, speeds, transmission error,
/// initial state and probes, against a model of `n` DOFs.
fn check_options(opts: &SimOptions, model: &Model, n: usize) -> Result<(), SimError> {
    if !(opts.duration_s.is_finite() && opts.duration_s > 0.0) {
        return Err(invalid(
            "duration_s",
            format!("{} is not > 0", opts.duration_s),
        ));
    }
    if !opts.load_nm.is_finite() {
        return Err(invalid(
            "load_nm",
            format!("{} is not finite", opts.load_nm),
        ));
    }
    if !(opts.steps_per_mesh_cycle.is_finite() && opts.steps_per_mesh_cycle >= 4.0) {
        return Err(invalid(
            "steps_per_mesh_cycle",
            format!("{} is below 4", opts.steps_per_mesh_cycle),
        ));
    }
    let speeds_ok = match opts.speed {
        SpeedProfile::Constant { speed_rpm } => speed_rpm.is_finite(),
        SpeedProfile::Ramp {
            from_rpm,
            to_rpm,
            duration_s,
        } => from_rpm.is_finite() && to_rpm.is_finite() && duration_s >= 0.0,
    };
    if !speeds_ok {
        return Err(invalid("speed", format!("{:?} is not finite", opts.speed)));
    }
    if let Some(b) = opts.backlash_m {
        if !(b.is_finite() && b >= 0.0) {
            return Err(invalid("backlash_m", format!("{b} is not ≥ 0")));
        }
    }
    for h in &opts.ste.harmonics {
        if !(h.amplitude_m.is_finite() && h.phase_rad.is_finite()) || h.order == 0 {
            return Err(invalid("ste", format!("harmonic {h:?} is not valid")));
        }
    }
    if model.meshes.is_empty() {
        return Err(invalid(
            "model",
            "the model has no gear mesh to simulate".to_string(),
        ));
    }
    for (what, v) in [
        ("initial_displacement", &opts.initial_displacement),
        ("initial_velocity", &opts.initial_velocity),
    ] {
        if let Some(v) = v {
            if v.len() != n || v.iter().any(|x| !x.is_finite()) {
                return Err(invalid(
                    what,
                    format!("needs {n} finite values, got {}", v.len()),
                ));
            }
        }
    }
    for (node, _) in &opts.probes {
        if node.0 >= model.node_count {
            return Err(invalid("probes", format!("node {} does not exist", node.0)));
        }
    }
    Ok(())
}

/// The force law of every helix at the run's load: mean stiffness and damping of the
/// operating point at t = 0, the chosen stiffness variation, backlash and STE.
fn helix_laws(system: &System, opts: &SimOptions) -> Result<Vec<HelixLaw>, SimError> {
    let model = system.model();
    let op_load = system.operating_point(opts.speed.speed_rpm(0.0), opts.load_nm)?;
    let laws: Vec<HelixLaw> = model
        .meshes
        .iter()
        .enumerate()
        .map(|(i, m)| HelixLaw {
            mean_stiffness_n_per_m: op_load.mesh_stiffness_n_per_m[i],
            damping_n_s_per_m: op_load.mesh_damping_n_s_per_m[i],
            backlash_m: opts.backlash_m.unwrap_or(m.backlash_m),
            variation: stiffness_variation(opts.variation, m),
            phase_offset_cycles: m.variation_phase,
            ste: opts.ste.clone(),
        })
        .collect();
    for (i, l) in laws.iter().enumerate() {
        if !(l.mean_stiffness_n_per_m.is_finite() && l.mean_stiffness_n_per_m > 0.0) {
            return Err(invalid(
                "model",
                format!(
                    "helix {} has mean stiffness {} N/m",
                    model.meshes[i].name, l.mean_stiffness_n_per_m
                ),
            ));
        }
    }
    Ok(laws)
}

/// The stiffness variation of helix `m` under the run's variation model.
fn stiffness_variation(model: VariationModel, m: &HelixMesh) -> StiffnessVariation {
    let ea = m.geometry.transverse_contact_ratio();
    let eb = m.geometry.overlap_ratio();
    match model {
        VariationModel::Constant => StiffnessVariation::Constant,
        VariationModel::FromModel => StiffnessVariation::rectangular(ea, m.variation_peak_to_peak),
        VariationModel::Rectangular { peak_to_peak } => match peak_to_peak {
            Some(p) => StiffnessVariation::rectangular(ea, p),
            None => StiffnessVariation::rectangular_from_contact_ratio(ea),
        },
        VariationModel::ContactLine { peak_to_peak } => {
            StiffnessVariation::contact_line(ea, eb, peak_to_peak)
        }
        VariationModel::Cosine { peak_to_peak } => {
            StiffnessVariation::cosine(peak_to_peak.unwrap_or(m.variation_peak_to_peak))
        }
    }
}

/// Dense g_h of every helix coupling (length `n`).
fn mesh_directions(system: &System, n: usize) -> Vec<Vec<f64>> {
    system
        .couplings()
        .iter()
        .map(|c| {
            let mut v = vec![0.0; n];
            for (&i, &gi) in c.dofs.iter().zip(&c.direction) {
                v[i] += gi;
            }
            v
        })
        .collect()
}

/// Per helix: (teeth of gear a, speed ratio of shaft a), which set its mesh phase.
fn mesh_kinematics(model: &Model) -> Vec<(f64, f64)> {
    model
        .meshes
        .iter()
        .map(|m| {
            let set = &model.gear_sets[m.gear_set];
            (
                f64::from(set.teeth_a),
                model.shafts[set.shaft_a].speed_ratio,
            )
        })
        .collect()
}

/// The output step: the one given, or `steps_per_mesh_cycle` steps per cycle of the
/// highest mesh frequency (times the highest STE order) over the run.
fn pick_time_step_s(opts: &SimOptions, model: &Model) -> Result<f64, SimError> {
    match opts.time_step_s {
        Some(h) if h.is_finite() && h > 0.0 => Ok(h),
        Some(h) => Err(invalid("time_step_s", format!("{h} is not > 0"))),
        None => {
            let n_max = opts.speed.max_abs_rpm();
            let f_mesh = model
                .gear_sets
                .iter()
                .map(|s| f64::from(s.teeth_a) * model.shafts[s.shaft_a].speed_ratio.abs())
                .fold(0.0, f64::max)
                * n_max
                / 60.0;
            let orders = f64::from(opts.ste.max_order().max(1));
            // Floor: a standing rig still resolves 50 Hz.
            Ok(1.0 / (opts.steps_per_mesh_cycle * (f_mesh * orders).max(50.0)))
        }
    }
}

/// The nodes the input and the output torque act on (see the module docs).
fn torque_stations(opts: &SimOptions, model: &Model) -> Result<(NodeId, NodeId), SimError> {
    let reference = model.reference_shaft;
    let input_node = opts
        .input_node
        .unwrap_or(model.shafts[reference].first_node);
    let output_node = match opts.output_node {
        Some(nd) => nd,
        None => {
            let Some((_, s)) = model
                .shafts
                .iter()
                .enumerate()
                .rev()
                .find(|(i, _)| *i != reference)
            else {
                return Err(invalid(
                    "output_node",
                    "the model has a single shaft; name the output node".to_string(),
                ));
            };
            s.node(s.node_count() - 1)
        }
    };
    for (what, nd) in [("input_node", input_node), ("output_node", output_node)] {
        if nd.0 >= model.node_count {
            return Err(invalid(what, format!("node {} does not exist", nd.0)));
        }
    }
    if input_node == output_node {
        return Err(invalid(
            "output_node",
            "input and output torque act on the same node".to_string(),
        ));
    }
    Ok((input_node, output_node))
}

/// The mesh-force problem of one step in the H helix deflections,
/// δ = d0 − S f(δ) (see the module docs), with the step's start state, mesh phases
/// and STE fixed.
struct MeshStep<'s> {
    laws: &'s [HelixLaw],
    /// S = Gᵀ Z, row-major H×H.
    s: &'s [f64],
    /// H.
    nh: usize,
    /// 2/h.
    a1: f64,
    /// δ of the linear response K̂⁻¹ b.
    d0: Vec<f64>,
    /// δ and δ̇ at the start of the step.
    dn: Vec<f64>,
    dvn: Vec<f64>,
    /// Per helix: (mesh phase, cycles; mesh rate, Hz) at the end of the step.
    kin: Vec<(f64, f64)>,
    /// Per helix: the STE and its rate at the end of the step.
    ste: Vec<(f64, f64)>,
}

/// The deflections a step's contact search ended with.
struct ContactSolution {
    /// None: no set of contact states is consistent with its solution.
    delta: Option<Vec<f64>>,
    newton_iterations: u64,
    /// Newton did not settle and the contact states were enumerated.
    enumerated: bool,
}

impl MeshStep<'_> {
    /// The mesh forces at deflections `delta`, in the given contact states or, with
    /// None, in those the deflections put each helix in.
    fn eval(&self, delta: &[f64], states: Option<&[Contact]>) -> Vec<MeshForce> {
        (0..self.nh)
            .map(|k| {
                let x = delta[k] - self.ste[k].0;
                let xr = self.a1 * (delta[k] - self.dn[k]) - self.dvn[k] - self.ste[k].1;
                let c = match states {
                    Some(s) => s[k],
                    None => self.laws[k].contact_of(x),
                };
                self.laws[k].force_in_state(c, x, xr, self.kin[k].0)
            })
            .collect()
    }

    /// The contact states deflections `delta` put each helix in.
    fn contacts(&self, delta: &[f64]) -> Vec<Contact> {
        self.eval(delta, None).iter().map(|f| f.contact).collect()
    }

    /// Affine solve for a fixed set of contact states, from δ.
    fn affine(&self, delta: &[f64], states: &[Contact]) -> Option<Vec<f64>> {
        let nh = self.nh;
        let f = self.eval(delta, Some(states));
        let mut r: Vec<f64> = (0..nh)
            .map(|a| {
                delta[a] - self.d0[a]
                    + (0..nh)
                        .map(|c| self.s[a * nh + c] * f[c].force_n)
                        .sum::<f64>()
            })
            .collect();
        let mut j = vec![0.0; nh * nh];
        for a in 0..nh {
            for c in 0..nh {
                j[a * nh + c] = self.s[a * nh + c]
                    * (f[c].stiffness_n_per_m + self.a1 * f[c].damping_n_s_per_m)
                    + if a == c { 1.0 } else { 0.0 };
            }
        }
        if !small_solve(&mut j, &mut r) {
            return None;
        }
        Some((0..nh).map(|k| delta[k] - r[k]).collect())
    }

    /// Newton from `predictor`, then, if it did not settle, every combination of
    /// contact states from where it stopped.
    fn solve(&self, predictor: Vec<f64>) -> ContactSolution {
        let (delta, newton_iterations, converged) = self.newton(predictor);
        if converged {
            return ContactSolution {
                delta: Some(delta),
                newton_iterations,
                enumerated: false,
            };
        }
        ContactSolution {
            delta: self.enumerate_contacts(&delta),
            newton_iterations,
            enumerated: true,
        }
    }

    /// Newton on δ: (the last iterate, iterations, converged). The law is piecewise
    /// affine, so an iteration whose contact states do not change lands on the
    /// solution.
    fn newton(&self, mut delta: Vec<f64>) -> (Vec<f64>, u64, bool) {
        let mut iterations = 0;
        for _ in 0..25 {
            iterations += 1;
            let states = self.contacts(&delta);
            let Some(next) = self.affine(&delta, &states) else {
                break;
            };
            delta = next;
            if self.contacts(&delta) == states {
                return (delta, iterations, true);
            }
        }
        (delta, iterations, false)
    }

    /// Newton cycles between active sets: the first combination of contact states
    /// (of at most 8 helices) whose affine solution from `delta` keeps them.
    fn enumerate_contacts(&self, delta: &[f64]) -> Option<Vec<f64>> {
        let choices = [Contact::Drive, Contact::Gap, Contact::Back];
        let combos = 3usize.pow(self.nh.min(8) as u32);
        for code in 0..combos {
            let mut c = code;
            let states: Vec<Contact> = (0..self.nh)
                .map(|_| {
                    let s = choices[c % 3];
                    c /= 3;
                    s
                })
                .collect();
            let Some(cand) = self.affine(delta, &states) else {
                continue;
            };
            if self.contacts(&cand) == states {
                return Some(cand);
            }
        }
        None
    }
}

impl Linear {
    /// Before the first factorization (NaN speed: the first step refactors).
    fn unfactored() -> Linear {
        Linear {
            omega_ref_rad_s: f64::NAN,
            damping: Vec::new(),
            stiffness: Vec::new(),
            stiffness_mat: Mat::zeros(0, 0),
            damping_mat: Mat::zeros(0, 0),
            bearings: Vec::new(),
            factors: Vec::new(),
        }
    }
}

impl State {
    /// No state yet (set by the static and initial state).
    fn empty() -> State {
        State {
            time_s: 0.0,
            q: Vec::new(),
            v: Vec::new(),
            a: Vec::new(),
            contacts: Vec::new(),
            forces: Vec::new(),
        }
    }
}

impl SimResult {
    /// Nothing recorded yet, at output step `time_step_s`.
    fn empty(time_step_s: f64) -> SimResult {
        SimResult {
            time_s: Vec::new(),
            speed_rpm: Vec::new(),
            helices: Vec::new(),
            bearings: Vec::new(),
            probes: Vec::new(),
            events: Vec::new(),
            event_count: 0,
            time_step_s,
            input_torque_nm: 0.0,
            output_torque_nm: 0.0,
            stats: StepStats::default(),
        }
    }
}

impl<'a> Simulation<'a> {
    /// Sets up a run: helix laws, loaded static state, initial state at t = 0.
    pub fn new(system: &'a System, opts: SimOptions) -> Result<Self, SimError> {
        let model = system.model();
        let n = system.dof_count();
        check_options(&opts, model, n)?;
        let laws = helix_laws(system, &opts)?;
        let g = mesh_directions(system, n);
        let mesh_kinematics = mesh_kinematics(model);
        let h = pick_time_step_s(&opts, model)?;
        let (input_node, output_node) = torque_stations(&opts, model)?;

        let mass_mat = system.mass_matrix();
        let mut sim = Self {
            system,
            n,
            laws,
            g,
            mesh_kinematics,
            mass: row_major(&mass_mat),
            mass_mat,
            force: vec![0.0; n],
            q_static: vec![0.0; n],
            static_delta: Vec::new(),
            input_torque_nm: 0.0,
            output_torque_nm: 0.0,
            h,
            linear: Linear::unfactored(),
            state: State::empty(),
            step_index: 0,
            result: SimResult::empty(h),
            opts,
        };
        sim.refresh_linear(sim.omega_ref(0.0))?;
        sim.static_state(input_node, output_node)?;
        sim.initial_state()?;
        sim.start_result();
        Ok(sim)
    }

    fn omega_ref(&self, t: f64) -> f64 {
        self.opts.speed.speed_rpm(t) * PI / 30.0
    }

    /// Linear matrices (meshes removed) at reference speed `omega`.
    fn refresh_linear(&mut self, omega: f64) -> Result<(), SimError> {
        let mut op: OperatingPoint = self
            .system
            .operating_point(omega * 30.0 / PI, self.opts.load_nm)?;
        op.mesh_stiffness_n_per_m.iter_mut().for_each(|k| *k = 0.0);
        op.mesh_damping_n_s_per_m.iter_mut().for_each(|c| *c = 0.0);
        let mats = self.system.matrices(&op);
        let model = self.system.model();
        self.linear.bearings = model
            .bearings
            .iter()
            .map(|b| {
                let rpm = op.shaft_speeds_rad_s[b.shaft] * 30.0 / PI;
                let (k, c) = b.at(rpm);
                let pedestal = b.pedestal.as_ref().map(|p| model.pedestal_dofs(p));
                (b.node.first_dof(), pedestal, k, c)
            })
            .collect();
        self.linear.damping = row_major(&mats.damping);
        self.linear.stiffness = row_major(&mats.stiffness);
        self.linear.stiffness_mat = mats.stiffness;
        self.linear.damping_mat = mats.damping;
        self.linear.omega_ref_rad_s = omega;
        self.linear.factors.clear();
        Ok(())
    }

    fn static_state(&mut self, input: NodeId, output: NodeId) -> Result<(), SimError> {
        let n = self.n;
        let mut k = self.linear.stiffness_mat.clone();
        for (gh, law) in self.g.iter().zip(&self.laws) {
            let km = law.mean_stiffness_n_per_m;
            for i in 0..n {
                if gh[i] == 0.0 {
                    continue;
                }
                for j in 0..n {
                    k[(i, j)] += km * gh[i] * gh[j];
                }
            }
        }
        let pin = output.dof(Dof::ThetaZ);
        let din = input.dof(Dof::ThetaZ);
        let mut kp = k.clone();
        for j in 0..n {
            kp[(pin, j)] = 0.0;
            kp[(j, pin)] = 0.0;
        }
        kp[(pin, pin)] = 1.0;
        let mut rhs = vec![0.0; n];
        rhs[din] = 1.0;
        let x = kp.partial_piv_lu().solve(col(&rhs));
        let unit: Vec<f64> = (0..n).map(|i| x[(i, 0)]).collect();
        // A DOF without stiffness other than the held torsion (a shaft without thrust
        // bearing under spur gears) makes K singular: the solve gives non-finite values
        // or a residual far above round-off.
        let mut resid = 0.0f64;
        let scale = (0..n).map(|i| kp[(i, i)].abs()).fold(0.0, f64::max);
        for i in 0..n {
            let r: f64 = (0..n).map(|j| kp[(i, j)] * unit[j]).sum::<f64>() - rhs[i];
            resid = resid.max(r.abs());
        }
        if unit.iter().any(|v| !v.is_finite()) || resid > 1e-6 {
            return Err(SimError::StaticSolve(format!(
                "the stiffness with the output torsion (node {} θz) held is singular \
                 (residual {resid:.3e}, diagonal scale {scale:.3e}): every DOF but the \
                 shafts' rotation needs a bearing or a mesh",
                output.0
            )));
        }
        let delta_unit: Vec<f64> = self.g.iter().map(|gh| dot(gh, &unit)).collect();
        let mean_unit = delta_unit.iter().sum::<f64>();
        let sense = if mean_unit < 0.0 { -1.0 } else { 1.0 };
        let t_in = sense * self.opts.load_nm.abs();
        self.q_static = unit.iter().map(|u| u * t_in).collect();
        // Reaction at the held DOF = applied load torque.
        let reaction: f64 = (0..n).map(|j| k[(pin, j)] * self.q_static[j]).sum();
        self.force = vec![0.0; n];
        self.force[din] = t_in;
        self.force[pin] += reaction;
        self.input_torque_nm = t_in;
        self.output_torque_nm = reaction;
        self.static_delta = self.g.iter().map(|gh| dot(gh, &self.q_static)).collect();
        Ok(())
    }

    /// Phase (cycles) and rate (Hz) of helix `h`'s gear set at `t`.
    fn mesh_phase(&self, helix: usize, t: f64) -> (f64, f64) {
        let (teeth, ratio) = self.mesh_kinematics[helix];
        let angle = (ratio * self.opts.speed.angle_rad(t)).abs();
        let rate = (ratio * self.omega_ref(t)).abs() * teeth / (2.0 * PI);
        (teeth * angle / (2.0 * PI), rate)
    }

    fn mesh_forces(&self, q: &[f64], v: &[f64], t: f64) -> Vec<MeshForce> {
        self.laws
            .iter()
            .enumerate()
            .map(|(h, law)| {
                let (phase, rate) = self.mesh_phase(h, t);
                law.force(dot(&self.g[h], q), dot(&self.g[h], v), phase, rate)
            })
            .collect()
    }

    fn initial_state(&mut self) -> Result<(), SimError> {
        let n = self.n;
        let mut q = self.q_static.clone();
        if let Some(u) = &self.opts.initial_displacement {
            q.iter_mut().zip(u).for_each(|(a, b)| *a += b);
        }
        let v = self
            .opts
            .initial_velocity
            .clone()
            .unwrap_or_else(|| vec![0.0; n]);
        let forces = self.mesh_forces(&q, &v, 0.0);
        // M a = F − D v − K q − Σ f g
        let mut r = self.force.clone();
        let mut kq = vec![0.0; n];
        mat_vec_add(&self.linear.stiffness, &q, &mut kq);
        mat_vec_add(&self.linear.damping, &v, &mut kq);
        for (i, ri) in r.iter_mut().enumerate() {
            *ri -= kq[i];
            for (gh, f) in self.g.iter().zip(&forces) {
                *ri -= f.force_n * gh[i];
            }
        }
        let a = self.mass_mat.partial_piv_lu().solve(col(&r));
        let a: Vec<f64> = (0..n).map(|i| a[(i, 0)]).collect();
        if a.iter().any(|x| !x.is_finite()) {
            return Err(SimError::NotFinite { time_s: 0.0 });
        }
        self.state = State {
            time_s: 0.0,
            contacts: forces.iter().map(|f| f.contact).collect(),
            forces,
            q,
            v,
            a,
        };
        Ok(())
    }

    fn start_result(&mut self) {
        let model = self.system.model();
        self.result.input_torque_nm = self.input_torque_nm;
        self.result.output_torque_nm = self.output_torque_nm;
        self.result.helices = model
            .meshes
            .iter()
            .zip(&self.laws)
            .zip(&self.static_delta)
            .map(|((m, l), &d)| HelixTrace {
                name: m.name.clone(),
                gear_set: m.gear_set,
                static_deflection_m: d,
                static_force_n: l.mean_stiffness_n_per_m * d,
                mean_stiffness_n_per_m: l.mean_stiffness_n_per_m,
                force_n: Vec::new(),
                dte_m: Vec::new(),
                contact: Vec::new(),
            })
            .collect();
        self.result.bearings = model
            .bearings
            .iter()
            .map(|b| BearingTrace {
                name: b.name.clone(),
                fx_n: Vec::new(),
                fy_n: Vec::new(),
                fz_n: Vec::new(),
            })
            .collect();
        self.result.probes = self
            .opts
            .probes
            .iter()
            .map(|&(node, dof)| ProbeTrace {
                node,
                dof,
                displacement: Vec::new(),
            })
            .collect();
        self.record();
    }

    fn record(&mut self) {
        let s = &self.state;
        let r = &mut self.result;
        r.time_s.push(s.time_s);
        r.speed_rpm.push(self.opts.speed.speed_rpm(s.time_s));
        for (h, tr) in r.helices.iter_mut().enumerate() {
            tr.force_n.push(s.forces[h].force_n);
            tr.dte_m.push(dot(&self.g[h], &s.q) - self.static_delta[h]);
            tr.contact.push(s.contacts[h]);
        }
        for (tr, (base, pedestal, k, c)) in r.bearings.iter_mut().zip(&self.linear.bearings) {
            // On a pedestal the bearing acts on the node's motion relative to it.
            let relative = |x: &[f64], col: usize| -> f64 {
                let under = match pedestal {
                    Some(p) if col < 2 => x[p[col]],
                    _ => 0.0,
                };
                x[base + col] - under
            };
            let mut f = [0.0; 3];
            for (row, fr) in f.iter_mut().enumerate() {
                for col in 0..6 {
                    *fr += k[row][col] * relative(&s.q, col) + c[row][col] * relative(&s.v, col);
                }
            }
            tr.fx_n.push(f[0]);
            tr.fy_n.push(f[1]);
            tr.fz_n.push(f[2]);
        }
        for p in &mut r.probes {
            p.displacement.push(s.q[p.node.dof(p.dof)]);
        }
    }

    /// Current state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Output step, s.
    pub fn time_step_s(&self) -> f64 {
        self.h
    }

    /// Loaded static state q_s.
    pub fn static_displacement(&self) -> &[f64] {
        &self.q_static
    }

    /// Static mesh deflection of each helix, m.
    pub fn static_deflection_m(&self) -> &[f64] {
        &self.static_delta
    }

    /// The helix force laws of this run.
    pub fn laws(&self) -> &[HelixLaw] {
        &self.laws
    }

    /// Dense line-of-action vector of each helix (length = DOF count).
    pub fn directions(&self) -> &[Vec<f64>] {
        &self.g
    }

    /// Number of output steps of the whole run.
    pub fn step_count(&self) -> u64 {
        (self.opts.duration_s / self.h).round().max(1.0) as u64
    }

    fn factor_index(&mut self, h: f64) -> Result<usize, SimError> {
        if let Some(i) = self.linear.factors.iter().position(|f| f.h == h) {
            return Ok(i);
        }
        let n = self.n;
        let (a0, a1) = (4.0 / (h * h), 2.0 / h);
        let kh = Mat::from_fn(n, n, |i, j| {
            self.linear.stiffness_mat[(i, j)]
                + a0 * self.mass_mat[(i, j)]
                + a1 * self.linear.damping_mat[(i, j)]
        });
        let lu = kh.partial_piv_lu();
        let nh = self.g.len();
        let gm = Mat::from_fn(n, nh, |i, j| self.g[j][i]);
        let zm = lu.solve(&gm);
        let z: Vec<Vec<f64>> = (0..nh)
            .map(|j| (0..n).map(|i| zm[(i, j)]).collect())
            .collect();
        if z.iter().flatten().any(|x| !x.is_finite()) {
            return Err(SimError::NotFinite {
                time_s: self.state.time_s,
            });
        }
        let mut s = vec![0.0; nh * nh];
        for a in 0..nh {
            for b in 0..nh {
                s[a * nh + b] = dot(&self.g[a], &z[b]);
            }
        }
        self.result.stats.factorizations += 1;
        self.linear.factors.push(Factor { h, lu, z, s });
        Ok(self.linear.factors.len() - 1)
    }

    /// One Newmark step of size `h` from the current state, not applied.
    fn try_step(&mut self, h: f64) -> Result<Option<State>, SimError> {
        let t1 = self.state.time_s + h;
        let fi = self.factor_for_step(h, t1)?;
        let y0 = self.linear_response(fi, h);
        let mesh = self.mesh_step(fi, h, t1, &y0);
        // Newton from the predictor δ_n + h δ̇_n.
        let predictor: Vec<f64> = (0..mesh.nh).map(|k| mesh.dn[k] + h * mesh.dvn[k]).collect();
        let solution = mesh.solve(predictor);
        let forces = solution.delta.map(|delta| mesh.eval(&delta, None));
        self.result.stats.newton_iterations += solution.newton_iterations;
        self.result.stats.enumerated_steps += u64::from(solution.enumerated);
        let Some(forces) = forces else {
            return Ok(None);
        };
        self.state_after(fi, h, t1, y0, forces).map(Some)
    }

    /// The factorization of K̂ for a step of `h` ending at `t1`, the linear matrices
    /// refreshed first when Ω_ref moved past the refactor tolerance.
    fn factor_for_step(&mut self, h: f64, t1: f64) -> Result<usize, SimError> {
        let omega = self.omega_ref(t1);
        let w0 = self.linear.omega_ref_rad_s;
        if (omega - w0).abs() > self.opts.speed_refactor_tolerance * w0.abs().max(1.0) {
            self.refresh_linear(omega)?;
        }
        self.factor_index(h)
    }

    /// K̂⁻¹ b: the step's displacement without mesh forces, with
    /// b = F + M (4/h² q_n + 4/h v_n + a_n) + D (2/h q_n + v_n).
    fn linear_response(&self, fi: usize, h: f64) -> Vec<f64> {
        let n = self.n;
        let (a0, a1, a2) = (4.0 / (h * h), 2.0 / h, 4.0 / h);
        let s0 = &self.state;
        let w1: Vec<f64> = (0..n)
            .map(|i| a0 * s0.q[i] + a2 * s0.v[i] + s0.a[i])
            .collect();
        let w2: Vec<f64> = (0..n).map(|i| a1 * s0.q[i] + s0.v[i]).collect();
        let mut b = self.force.clone();
        mat_vec_add(&self.mass, &w1, &mut b);
        mat_vec_add(&self.linear.damping, &w2, &mut b);
        let y = self.linear.factors[fi].lu.solve(col(&b));
        (0..n).map(|i| y[(i, 0)]).collect()
    }

    /// The mesh-force problem of a step of `h` to `t1` whose linear response is `y0`.
    fn mesh_step(&self, fi: usize, h: f64, t1: f64, y0: &[f64]) -> MeshStep<'_> {
        let nh = self.g.len();
        let s0 = &self.state;
        let kin: Vec<(f64, f64)> = (0..nh).map(|k| self.mesh_phase(k, t1)).collect();
        let ste: Vec<(f64, f64)> = (0..nh)
            .map(|k| self.laws[k].ste_at(kin[k].0, kin[k].1))
            .collect();
        MeshStep {
            laws: &self.laws,
            s: &self.linear.factors[fi].s,
            nh,
            a1: 2.0 / h,
            d0: self.g.iter().map(|gh| dot(gh, y0)).collect(),
            dn: self.g.iter().map(|gh| dot(gh, &s0.q)).collect(),
            dvn: self.g.iter().map(|gh| dot(gh, &s0.v)).collect(),
            kin,
            ste,
        }
    }

    /// The state at `t1` from the linear response `y0` and the converged mesh forces:
    /// q = K̂⁻¹ b − Z f, then v and a by the Newmark relations.
    fn state_after(
        &self,
        fi: usize,
        h: f64,
        t1: f64,
        y0: Vec<f64>,
        forces: Vec<MeshForce>,
    ) -> Result<State, SimError> {
        let n = self.n;
        let (a0, a1, a2) = (4.0 / (h * h), 2.0 / h, 4.0 / h);
        let mut q1 = y0;
        for (zh, f) in self.linear.factors[fi].z.iter().zip(&forces) {
            for (qi, zi) in q1.iter_mut().zip(zh) {
                *qi -= zi * f.force_n;
            }
        }
        let s0 = &self.state;
        let v1: Vec<f64> = (0..n).map(|i| a1 * (q1[i] - s0.q[i]) - s0.v[i]).collect();
        let acc1: Vec<f64> = (0..n)
            .map(|i| a0 * (q1[i] - s0.q[i]) - a2 * s0.v[i] - s0.a[i])
            .collect();
        if q1.iter().chain(&v1).any(|x| !x.is_finite()) {
            return Err(SimError::NotFinite { time_s: t1 });
        }
        Ok(State {
            time_s: t1,
            q: q1,
            v: v1,
            a: acc1,
            contacts: forces.iter().map(|f| f.contact).collect(),
            forces,
        })
    }

    /// Advances by `h`, halving it (down to 2^-max_event_bisections of the output
    /// step) so that a contact change lands within the smallest step.
    fn advance(&mut self, h: f64, depth: u32) -> Result<(), SimError> {
        self.result.stats.substeps += 1;
        let trial = self.try_step(h)?;
        let can_split = depth < self.opts.max_event_bisections;
        match trial {
            None if can_split => {
                self.advance(0.5 * h, depth + 1)?;
                self.advance(0.5 * h, depth + 1)
            }
            None => Err(SimError::NoConvergence {
                time_s: self.state.time_s,
            }),
            // A flank change with zero backlash keeps the force law continuous (same
            // affine law on both flanks): nothing to land on.
            Some(s)
                if can_split
                    && s.contacts
                        .iter()
                        .zip(&self.state.contacts)
                        .zip(&self.laws)
                        .any(|((a, b), l)| a != b && l.backlash_m > 0.0) =>
            {
                self.advance(0.5 * h, depth + 1)?;
                self.advance(0.5 * h, depth + 1)
            }
            Some(s) => {
                for (k, (&from, &to)) in self.state.contacts.iter().zip(&s.contacts).enumerate() {
                    if from != to {
                        self.result.event_count += 1;
                        if self.result.events.len() < MAX_EVENTS_KEPT {
                            self.result.events.push(ContactEvent {
                                time_s: s.time_s,
                                speed_rpm: self.opts.speed.speed_rpm(s.time_s),
                                helix: k,
                                from,
                                to,
                            });
                        }
                    }
                }
                self.state = s;
                Ok(())
            }
        }
    }

    /// One output step; records when due. Returns false once the run is complete.
    pub fn step(&mut self) -> Result<bool, SimError> {
        if self.step_index >= self.step_count() {
            return Ok(false);
        }
        self.advance(self.h, 0)?;
        self.step_index += 1;
        // Land exactly on the output grid (no drift from the substep sums).
        self.state.time_s = self.step_index as f64 * self.h;
        self.result.stats.output_steps += 1;
        if self
            .step_index
            .is_multiple_of(self.opts.record_every.max(1) as u64)
        {
            self.record();
        }
        Ok(self.step_index < self.step_count())
    }

    /// Runs to the end; `progress(done, total)` is called every 1024 output steps.
    pub fn run(mut self, progress: &mut dyn FnMut(u64, u64)) -> Result<SimResult, SimError> {
        let total = self.step_count();
        while self.step()? {
            if self.step_index.is_multiple_of(1024) {
                progress(self.step_index, total);
            }
        }
        progress(total, total);
        Ok(self.result)
    }

    /// The traces recorded so far.
    pub fn result(&self) -> &SimResult {
        &self.result
    }
}

/// Sets up and runs a simulation without progress reporting.
pub fn simulate(system: &System, opts: SimOptions) -> Result<SimResult, SimError> {
    Simulation::new(system, opts)?.run(&mut |_, _| {})
}

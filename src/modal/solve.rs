//! Dense state-space eigen-solution with faer.
//!
//! A = [[0, I], [−M⁻¹K, −M⁻¹D]] (M is positive definite: every node carries
//! shaft mass in all six DOFs), eigenvalues by faer's real Schur-based solver,
//! conjugate pairs folded to one mode, real roots reported as overdamped modes
//! (ζ = 1, as the paper's Table 2 does), zero roots as 0 Hz rigid-body modes.

use super::{classify, EnergyShares, ModalResult, Mode, Whirl};
use crate::fem::{Matrices, OperatingPoint, System};
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use num_complex::Complex64;
use thiserror::Error;

/// Why a modal solve failed.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModalError {
    #[error("the mass matrix is not positive definite (a DOF without mass?)")]
    MassNotPositiveDefinite,
    #[error("the eigen-solver did not converge")]
    NoConvergence,
    #[error("the matrices contain NaN or infinite entries")]
    NotFinite,
    #[error("the shifted matrix K + σD + σ²M could not be factored: {0}")]
    Factorization(String),
}

/// What to compute.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ModalOptions {
    /// Keep the lowest this many modes (after sorting by frequency); `None`: all.
    pub mode_count: Option<usize>,
}

/// Roots with |λ| below this times [`frequency_scale`] are zero: a double zero root
/// (free rigid-body motion) is perturbed by round-off to about √(ε‖A‖), far above ε.
const RIGID_BODY_RELATIVE: f64 = 1e-7;
/// |Im λ| below this times |λ| (ζ > 0.99995) marks a real, overdamped root: equal real
/// roots (one per bearing when c = k·1 s) split under round-off into pairs with small
/// imaginary parts, and a root that damped is not an oscillation worth a frequency.
pub(crate) const REAL_ROOT_RELATIVE: f64 = 1e-2;

/// Modes of the system at an operating point.
pub fn solve(
    system: &System,
    op: &OperatingPoint,
    options: &ModalOptions,
) -> Result<ModalResult, ModalError> {
    at_operating_point(system, op, |mats, spin| {
        solve_matrices(system, mats, spin, options)
    })
}

/// Builds the matrices of `op`, runs a solver on them and wraps its modes in a result.
pub(crate) fn at_operating_point(
    system: &System,
    op: &OperatingPoint,
    solver: impl FnOnce(&Matrices, &[f64]) -> Result<Vec<Mode>, ModalError>,
) -> Result<ModalResult, ModalError> {
    let mats = system.matrices(op);
    let spin = spin_signs(system, op);
    Ok(ModalResult {
        speed_rpm: op.speed_rpm,
        load_nm: op.load_nm,
        dof: system.dof_count(),
        modes: solver(&mats, &spin)?,
    })
}

/// Direction of each shaft's spin; at standstill, the direction it would turn.
pub fn spin_signs(system: &System, op: &OperatingPoint) -> Vec<f64> {
    system
        .model()
        .shafts
        .iter()
        .zip(&op.shaft_speeds_rad_s)
        .map(|(s, &w)| {
            if w != 0.0 {
                w.signum()
            } else {
                s.speed_ratio.signum()
            }
        })
        .collect()
}

/// Modes of given matrices (the model supplies the node layout for whirl).
pub fn solve_matrices(
    system: &System,
    mats: &Matrices,
    spin_signs: &[f64],
    options: &ModalOptions,
) -> Result<Vec<Mode>, ModalError> {
    let n = mats.mass.nrows();
    let llt = checked_mass_factor(mats)?;
    let mk = llt.solve(&mats.stiffness);
    let md = llt.solve(&mats.damping);
    // Balance the blocks: with velocities scaled by s every block of A is O(s) instead
    // of 1 beside 1e12, which the Schur iteration needs to converge on models with many
    // rigid-body roots. Eigenvalues are unchanged; the displacement half of each
    // eigenvector is too.
    let scale = frequency_scale(mats);
    let mut a = Mat::<f64>::zeros(2 * n, 2 * n);
    for i in 0..n {
        a[(i, n + i)] = scale;
        for j in 0..n {
            a[(n + i, j)] = -mk[(i, j)] / scale;
            a[(n + i, n + j)] = -md[(i, j)];
        }
    }
    let evd = a.eigen().map_err(|_| ModalError::NoConvergence)?;
    let values = evd.S();
    let vectors = evd.U();
    let roots = (0..2 * n).map(|k| {
        (
            values[k],
            (0..n).map(|i| vectors[(i, k)]).collect::<Vec<_>>(),
        )
    });
    modes_from_roots(system, mats, &llt, spin_signs, roots, options)
}

/// Rejects non-finite matrices and returns the Cholesky factor of M.
pub(crate) fn checked_mass_factor(
    mats: &Matrices,
) -> Result<faer::linalg::solvers::Llt<f64>, ModalError> {
    let n = mats.mass.nrows();
    for m in [&mats.mass, &mats.damping, &mats.stiffness] {
        if (0..n).any(|j| (0..n).any(|i| !m[(i, j)].is_finite())) {
            return Err(ModalError::NotFinite);
        }
    }
    mats.mass
        .llt(Side::Lower)
        .map_err(|_| ModalError::MassNotPositiveDefinite)
}

/// √max(K_ii / M_ii), rad/s: the scale of the stiffest DOF's frequency. It balances the
/// state matrix and sets the threshold below which a root counts as zero.
pub(crate) fn frequency_scale(mats: &Matrices) -> f64 {
    let n = mats.mass.nrows();
    (0..n)
        .map(|i| (mats.stiffness[(i, i)] / mats.mass[(i, i)]).abs())
        .fold(0.0f64, f64::max)
        .sqrt()
        .max(1.0)
}

/// How a root becomes a mode: zero roots pair up into rigid-body modes, real roots are
/// overdamped modes each, and of a conjugate pair the upper root is the mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum RootClass {
    Zero,
    Real,
    Upper,
    Lower,
}

impl RootClass {
    /// The class of λ, with `zero` from [`zero_root_threshold`].
    pub(crate) fn of(lambda: Complex64, zero: f64) -> Self {
        let magnitude = lambda.norm();
        if magnitude < zero {
            RootClass::Zero
        } else if lambda.im.abs() <= REAL_ROOT_RELATIVE * magnitude {
            RootClass::Real
        } else if lambda.im > 0.0 {
            RootClass::Upper
        } else {
            RootClass::Lower
        }
    }
}

/// |λ| below which a root is zero (see [`RIGID_BODY_RELATIVE`]).
pub(crate) fn zero_root_threshold(space: &impl ModeSpace) -> f64 {
    RIGID_BODY_RELATIVE * space.frequency_scale()
}

/// What turning roots into modes needs from the matrices, whether they are held dense
/// (the full solve) or sparse (the fast path).
pub(crate) trait ModeSpace {
    /// See [`frequency_scale`].
    fn frequency_scale(&self) -> f64;
    /// Kinetic-energy shares of a shape ([`classify::energy_shares`]).
    fn energy_shares(&self, shape: &[Complex64]) -> EnergyShares;
    /// `count` M-orthonormal shapes spanning the null space of K, each rotated to be
    /// as pure a DOF family as it can be.
    fn rigid_body_shapes(&self, count: usize) -> Result<Vec<Vec<Complex64>>, ModalError>;
}

/// Dense M, D, K and the Cholesky factor of M.
struct DenseSpace<'a> {
    mats: &'a Matrices,
    llt: &'a faer::linalg::solvers::Llt<f64>,
}

impl ModeSpace for DenseSpace<'_> {
    fn frequency_scale(&self) -> f64 {
        frequency_scale(self.mats)
    }
    fn energy_shares(&self, shape: &[Complex64]) -> EnergyShares {
        classify::energy_shares(&self.mats.mass, shape)
    }
    fn rigid_body_shapes(&self, count: usize) -> Result<Vec<Vec<Complex64>>, ModalError> {
        rigid_body_shapes(self.llt, &self.mats.stiffness, count)
    }
}

/// Turns eigenpairs (λ, displacement part of the eigenvector) of the state problem into
/// modes: conjugate pairs folded, real roots overdamped, zero roots rigid-body modes
/// (shapes from the null space of K), sorted by frequency and truncated.
pub(crate) fn modes_from_roots(
    system: &System,
    mats: &Matrices,
    llt: &faer::linalg::solvers::Llt<f64>,
    spin_signs: &[f64],
    roots: impl Iterator<Item = (Complex64, Vec<Complex64>)>,
    options: &ModalOptions,
) -> Result<Vec<Mode>, ModalError> {
    modes_from_roots_in(
        system,
        &DenseSpace { mats, llt },
        spin_signs,
        roots,
        options,
    )
}

/// [`modes_from_roots`] for matrices held in any [`ModeSpace`].
pub(crate) fn modes_from_roots_in(
    system: &System,
    space: &impl ModeSpace,
    spin_signs: &[f64],
    roots: impl Iterator<Item = (Complex64, Vec<Complex64>)>,
    options: &ModalOptions,
) -> Result<Vec<Mode>, ModalError> {
    let zero = zero_root_threshold(space);
    let mut modes = Vec::new();
    let mut zero_roots = 0usize;
    for (lambda, vector) in roots {
        let is_real = match RootClass::of(lambda, zero) {
            RootClass::Zero => {
                zero_roots += 1;
                continue;
            }
            RootClass::Lower => continue, // the conjugate of a mode already counted
            RootClass::Real => true,
            RootClass::Upper => false,
        };
        let shape = normalised(vector);
        let energy = space.energy_shares(&shape);
        modes.push(describe(
            system, spin_signs, lambda, is_real, false, shape, energy,
        ));
    }
    // A free rigid-body mode is a double zero root (q = a + b t): one mode per pair. The
    // eigenvectors of a defective zero root are unreliable, so the shapes come from the
    // null space of K instead.
    if zero_roots > 0 {
        for shape in space.rigid_body_shapes(zero_roots.div_ceil(2))? {
            let shape = normalised(shape);
            let energy = space.energy_shares(&shape);
            modes.push(describe(
                system,
                spin_signs,
                Complex64::new(0.0, 0.0),
                true,
                true,
                shape,
                energy,
            ));
        }
    }
    modes.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    if let Some(count) = options.mode_count {
        modes.truncate(count);
    }
    for (i, m) in modes.iter_mut().enumerate() {
        m.index = i;
    }
    Ok(modes)
}

/// The family weights of the rigid-body rotation: distinct, so a repeated zero root's
/// shapes separate by family.
pub(crate) fn rigid_body_family_weight(i: usize) -> f64 {
    match crate::fem::Dof::of_index(i).family() {
        crate::fem::DofFamily::Lateral => 1.0,
        crate::fem::DofFamily::Axial => 2.0,
        crate::fem::DofFamily::Torsional => 3.0,
    }
}

/// The `count` M-orthonormal shapes spanning the (near) null space of K.
fn rigid_body_shapes(
    llt: &faer::linalg::solvers::Llt<f64>,
    stiffness: &Mat<f64>,
    count: usize,
) -> Result<Vec<Vec<Complex64>>, ModalError> {
    use faer::linalg::triangular_solve::{
        solve_lower_triangular_in_place, solve_upper_triangular_in_place,
    };
    let n = stiffness.nrows();
    let l = llt.L();
    // X = L⁻¹ K, then S = L⁻¹ Xᵀ = L⁻¹ K L⁻ᵀ (K symmetric).
    let mut x = stiffness.clone();
    solve_lower_triangular_in_place(l, x.as_mut(), faer::Par::Seq);
    let mut sym = x.transpose().to_owned();
    solve_lower_triangular_in_place(l, sym.as_mut(), faer::Par::Seq);
    for i in 0..n {
        for j in 0..i {
            let avg = 0.5 * (sym[(i, j)] + sym[(j, i)]);
            sym[(i, j)] = avg;
            sym[(j, i)] = avg;
        }
    }
    let evd = sym
        .self_adjoint_eigen(Side::Lower)
        .map_err(|_| ModalError::NoConvergence)?;
    // φ = L⁻ᵀ v for the smallest eigenvalues (sorted ascending by faer).
    let count = count.min(n);
    let mut v = evd.U().subcols(0, count).to_owned();
    solve_upper_triangular_in_place(l.transpose(), v.as_mut(), faer::Par::Seq);
    // A repeated zero root has no preferred basis; rotate it so each shape is as pure a
    // family (lateral, axial, torsional) as it can be: eigenvectors of Σ_f w_f Vᵀ M_f V
    // with distinct weights w_f, where M_f is M restricted to family f.
    let mass = llt.L() * llt.L().transpose();
    let weight = rigid_body_family_weight;
    let mut w = nalgebra::DMatrix::<f64>::zeros(count, count);
    for a in 0..count {
        for b in 0..count {
            let mut acc = 0.0;
            for i in 0..n {
                for j in 0..n {
                    if crate::fem::Dof::of_index(i).family()
                        == crate::fem::Dof::of_index(j).family()
                    {
                        acc += v[(i, a)] * weight(i) * mass[(i, j)] * v[(j, b)];
                    }
                }
            }
            w[(a, b)] = acc;
        }
    }
    let rot = w.symmetric_eigen().eigenvectors;
    Ok((0..count)
        .map(|c| {
            (0..n)
                .map(|i| Complex64::new((0..count).map(|k| v[(i, k)] * rot[(k, c)]).sum(), 0.0))
                .collect()
        })
        .collect())
}

/// Scales a shape so its largest entry is 1 + 0i.
pub(crate) fn normalised(mut shape: Vec<Complex64>) -> Vec<Complex64> {
    let peak = shape
        .iter()
        .copied()
        .max_by(|a, b| a.norm().total_cmp(&b.norm()))
        .unwrap_or(Complex64::new(1.0, 0.0));
    if peak.norm() > 0.0 {
        for v in &mut shape {
            *v /= peak;
        }
    }
    shape
}

/// A [`Mode`] from a root: real roots overdamped (ζ = 1, log dec ∞), rigid-body
/// roots at 0 Hz, round-off ζ reported as 0; whirl and kind from the shape.
pub(crate) fn describe(
    system: &System,
    spin_signs: &[f64],
    lambda: Complex64,
    is_real: bool,
    rigid_body: bool,
    shape: Vec<Complex64>,
    energy: EnergyShares,
) -> Mode {
    let two_pi = 2.0 * std::f64::consts::PI;
    let magnitude = lambda.norm();
    let (damping_ratio, damped, log_dec) = if rigid_body {
        (0.0, 0.0, 0.0)
    } else if is_real {
        (1.0, 0.0, f64::INFINITY)
    } else {
        // Round-off leaves undamped modes at |ζ| ≲ 1e-10; report those as exactly 0.
        let z = -lambda.re / magnitude;
        let z = if z.abs() < 1e-9 { 0.0 } else { z };
        (
            z,
            lambda.im.abs() / two_pi,
            two_pi * z / (1.0 - z * z).sqrt(),
        )
    };
    let (whirl, forward_fraction) = if is_real || rigid_body {
        (Whirl::None, 0.0)
    } else {
        classify::whirl(system.model(), spin_signs, &shape, energy.lateral)
    };
    Mode {
        index: 0,
        eigenvalue: if is_real {
            Complex64::new(lambda.re, 0.0)
        } else {
            lambda
        },
        frequency_hz: magnitude / two_pi,
        damped_frequency_hz: damped,
        damping_ratio,
        log_dec,
        overdamped: is_real && !rigid_body,
        rigid_body,
        whirl,
        forward_fraction,
        kind: classify::kind(&energy),
        energy,
        shape,
    }
}

//! Dense state-space eigen-solution with faer: the plain answer every faster path is
//! checked against.
//!
//! A = [[0, I], [−M⁻¹K, −M⁻¹D]] (M is positive definite: every node carries
//! shaft mass in all six DOFs), eigenvalues by faer's real Schur-based solver,
//! conjugate pairs folded to one mode, real roots reported as overdamped modes
//! (ζ = 1, as the paper's Table 2 does), zero roots as 0 Hz rigid-body modes.
//! Degenerate clusters (an isotropic rotor at standstill) get an orthonormal basis of
//! their eigenspace split the way speed splits it (`modal::cluster`); every mode
//! leaves with its backward error ([`super::verify`]).
//!
//! Owns also the memory estimate of a dense solve, so a caller can refuse one that
//! would not fit before allocating it.

use super::{classify, cluster, verify, EnergyShares, ModalResult, Mode, Whirl};
use crate::fem::{Matrices, OperatingPoint, SparseMatrices, System};
use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{evd_real, evd_scratch, ComputeEigenvectors};
use faer::{Mat, Par, Side};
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
    #[error(
        "a dense solve of {dof} DOF needs about {needed_gib:.1} GiB, more than the {limit_gib:.1} GiB allowed; \
         ask for the lowest modes (--modes K or a frequency band) so the sparse solver is used"
    )]
    DenseTooLarge {
        dof: usize,
        needed_gib: f64,
        limit_gib: f64,
    },
}

/// Bytes a dense solve of `dof` DOF holds at its peak: the dense M, D, K and M⁻¹K,
/// M⁻¹D (5n² reals), the 2n × 2n state matrix, its Schur workspace and real
/// eigenvectors (3·4n² reals) and the complex eigenvectors (4n² complex): 61n² · 8 B.
pub fn dense_memory_bytes(dof: usize) -> u64 {
    let n = dof as u64;
    61 * 8 * n * n
}

/// The most memory a dense solve may take (a third of this kind of machine's 24 GiB):
/// beyond it the allocation, not the answer, is what the user would get.
pub const DENSE_MEMORY_LIMIT_BYTES: u64 = 8 << 30;
const GIB: f64 = (1u64 << 30) as f64;

/// Below this state dimension (2n) the eigen-solution runs on the calling thread:
/// faer's threads cost more than they save on small matrices (on the 72-DOF rig, 4.5
/// against 2.2 ms), and sweeps already run one solve per core.
const SEQUENTIAL_STATE_DIMENSION: usize = 600;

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
    let sparse = system.sparse_matrices(op);
    let spin = spin_signs(system, op);
    Ok(ModalResult::checked(
        op.speed_rpm,
        op.load_nm,
        system.dof_count(),
        solve_sparse(system, &sparse, &spin, options)?,
    ))
}

/// The dense solve of sparse matrices (densified here, after the memory check), with
/// the degenerate-cluster split and the backward errors.
pub fn solve_sparse(
    system: &System,
    sparse: &SparseMatrices,
    spin_signs: &[f64],
    options: &ModalOptions,
) -> Result<Vec<Mode>, ModalError> {
    check_dense_fits(sparse.n())?;
    let mats = sparse.to_dense();
    let llt = checked_mass_factor(&mats)?;
    let space = DenseSpace {
        mats: &mats,
        sparse,
        llt: &llt,
    };
    let roots = state_space_roots(&mats, &llt)?;
    let mut modes = modes_from_roots_in(
        system,
        &space,
        spin_signs,
        roots.into_iter(),
        &ModalOptions::default(),
    )?;
    let split = system.gyroscopic_direction();
    let resolve_dense = |values: &[Complex64], centre, spread, start: &[Vec<Complex64>]| {
        // The cluster's space from the SVD of P at the cluster's mean (small models), or
        // by block inverse iteration from the dense vectors (larger ones).
        cluster::resolve_by_svd(sparse, values, Some(&split)).or_else(|| {
            let shifted = cluster::DenseShifted::new(sparse, cluster::shift_near(centre, spread));
            cluster::resolve(sparse, &shifted, values, start, Some(&split))
        })
    };
    split_degenerate_clusters(
        system,
        &space,
        spin_signs,
        &mut modes,
        &resolve_dense,
        false,
    );
    if let Some(count) = options.mode_count {
        modes.truncate(count);
    }
    for (i, m) in modes.iter_mut().enumerate() {
        m.index = i;
    }
    verify::annotate(sparse, &mut modes);
    polish_inaccurate(system, &mats, sparse, &space, spin_signs, &mut modes);
    Ok(modes)
}

/// Oscillating simple roots whose dense eigenvectors the Schur form gave less well than
/// the fast paths' convergence (a lightly damped torsional mode near standstill, a high
/// mode of a badly scaled model: relative residuals up to 1e-6) are refined by Newton's
/// method on the quadratic problem (models up to [`cluster::SVD_MAX_DOF`] DOF). A root
/// with a neighbour within 1e-8 is left as it is (the cluster handling owns it), and so
/// is a refinement that moved the root by more than 1e-6 (it went elsewhere).
fn polish_inaccurate(
    system: &System,
    mats: &Matrices,
    sparse: &SparseMatrices,
    space: &impl ModeSpace,
    spin_signs: &[f64],
    modes: &mut [Mode],
) {
    if mats.mass.nrows() > cluster::SVD_MAX_DOF {
        return;
    }
    for k in 0..modes.len() {
        let m = &modes[k];
        if m.rigid_body || m.overdamped || m.relative_residual <= verify::CONVERGED_RESIDUAL {
            continue;
        }
        let lambda = m.eigenvalue;
        let crowded = modes.iter().enumerate().any(|(j, o)| {
            j != k && (o.eigenvalue - lambda).norm() <= DENSE_CLUSTER_RELATIVE * lambda.norm()
        });
        if crowded {
            continue;
        }
        let Some((mu, phi, _)) =
            super::crossing::polish(mats, lambda, &m.shape, verify::CONVERGED_RESIDUAL, 6)
        else {
            continue;
        };
        if (mu - lambda).norm() > 1e-6 * lambda.norm() || mu.im <= 0.0 {
            continue;
        }
        let shape = normalised(phi);
        let energy = space.energy_shares(&shape);
        let index = m.index;
        modes[k] = describe(system, spin_signs, mu, false, false, shape, energy);
        modes[k].index = index;
        verify::annotate(sparse, std::slice::from_mut(&mut modes[k]));
    }
}

/// `Err(DenseTooLarge)` when a dense solve of `dof` DOF would exceed
/// [`DENSE_MEMORY_LIMIT_BYTES`].
pub fn check_dense_fits(dof: usize) -> Result<(), ModalError> {
    let needed = dense_memory_bytes(dof);
    if needed > DENSE_MEMORY_LIMIT_BYTES {
        return Err(ModalError::DenseTooLarge {
            dof,
            needed_gib: needed as f64 / GIB,
            limit_gib: DENSE_MEMORY_LIMIT_BYTES as f64 / GIB,
        });
    }
    Ok(())
}

/// Oscillating roots closer than this (relative) are examined as one cluster by the
/// dense solve: faer's eigenvectors of roots that close carry errors of order
/// ε/separation, and exactly degenerate ones come back in no particular basis. The
/// same bound as the verification's, so what the check calls one root is what the
/// dense solve resolves as one.
const DENSE_CLUSTER_RELATIVE: f64 = super::verify::REPEATED_ROOT_RELATIVE;

/// Finds the eigenpairs of one cluster: (its values, their centre, their relative
/// spread, the shapes it has now) → the pairs, or `None` when it does not settle.
pub(crate) type ClusterResolver<'a> = dyn Fn(&[Complex64], Complex64, f64, &[Vec<Complex64>]) -> Option<Vec<(Complex64, Vec<Complex64>)>>
    + 'a;

/// Replaces the shapes of each degenerate or same-shaped cluster of oscillating modes
/// (and, with `inaccurate_too`, of each cluster with a member failing its residual
/// check: annotated modes only) by the eigenpairs `resolve` finds for it (kept as they
/// are when it does not settle: the verification then reports them).
pub(crate) fn split_degenerate_clusters(
    system: &System,
    space: &impl ModeSpace,
    spin_signs: &[f64],
    modes: &mut [Mode],
    resolve: &ClusterResolver<'_>,
    inaccurate_too: bool,
) {
    let oscillating: Vec<usize> = (0..modes.len())
        .filter(|&k| !modes[k].rigid_body && !modes[k].overdamped)
        .collect();
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for &k in &oscillating {
        let lambda = modes[k].eigenvalue;
        match groups.last_mut() {
            Some(g)
                if g.iter().any(|&j| {
                    (modes[j].eigenvalue - lambda).norm() <= DENSE_CLUSTER_RELATIVE * lambda.norm()
                }) =>
            {
                g.push(k)
            }
            _ => groups.push(vec![k]),
        }
    }
    for group in groups.into_iter().filter(|g| g.len() > 1) {
        let values: Vec<Complex64> = group.iter().map(|&k| modes[k].eigenvalue).collect();
        let centre = values.iter().sum::<Complex64>() / values.len() as f64;
        let spread = values
            .iter()
            .map(|v| (v - centre).norm())
            .fold(0.0, f64::max)
            / centre.norm();
        let same_shape = group.iter().enumerate().any(|(a, &i)| {
            group[a + 1..]
                .iter()
                .any(|&j| classify::mac(&modes[i].shape, &modes[j].shape) > verify::MAX_CLUSTER_MAC)
        });
        let inaccurate = inaccurate_too
            && group.iter().any(|&k| {
                let m = &modes[k];
                m.relative_residual > verify::allowed_residual(m)
                    && m.componentwise_residual > verify::ROUND_OFF_COMPONENTWISE
            });
        if spread > cluster::DEGENERATE_RELATIVE && !same_shape && !inaccurate {
            continue;
        }
        let start: Vec<Vec<Complex64>> = group.iter().map(|&k| modes[k].shape.clone()).collect();
        let Some(pairs) = resolve(&values, centre, spread, &start) else {
            tracing::debug!(
                frequency_hz = centre.norm() / (2.0 * std::f64::consts::PI),
                "degenerate cluster did not settle; shapes kept"
            );
            continue;
        };
        for (&k, (lambda, shape)) in group.iter().zip(pairs) {
            // Keep the upper root of the pair (ω ≥ 0), as every mode is stored.
            let lambda = if lambda.im < 0.0 {
                lambda.conj()
            } else {
                lambda
            };
            let shape = if modes[k].eigenvalue.im * lambda.im < 0.0 {
                shape.iter().map(|v| v.conj()).collect()
            } else {
                shape
            };
            let shape = normalised(shape);
            let energy = space.energy_shares(&shape);
            let index = modes[k].index;
            modes[k] = describe(system, spin_signs, lambda, false, false, shape, energy);
            modes[k].index = index;
        }
    }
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

/// Modes of given dense matrices (the model supplies the node layout for whirl).
pub fn solve_matrices(
    system: &System,
    mats: &Matrices,
    spin_signs: &[f64],
    options: &ModalOptions,
) -> Result<Vec<Mode>, ModalError> {
    solve_sparse(
        system,
        &mats.to_sparse(system.model().node_dof_count()),
        spin_signs,
        options,
    )
}

/// Every root (λ, displacement part of its eigenvector) of the state-space problem.
fn state_space_roots(
    mats: &Matrices,
    llt: &faer::linalg::solvers::Llt<f64>,
) -> Result<Vec<(Complex64, Vec<Complex64>)>, ModalError> {
    let n = mats.mass.nrows();
    let par = if 2 * n < SEQUENTIAL_STATE_DIMENSION {
        Par::Seq
    } else {
        faer::get_global_parallelism()
    };
    let mk = solve_with_mass(llt, &mats.stiffness, par);
    let md = solve_with_mass(llt, &mats.damping, par);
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
    // Then balance A by a diagonal similarity (Parlett & Reinsch 1969, as LAPACK's
    // gebal): rotations (rad) and translations (m) differ by orders of magnitude in
    // scale, and the Schur form of an unbalanced A loses that many digits on the
    // roots most sensitive to it (near-coalescing overdamped pairs, at 1e-9 backward
    // error before, round-off after).
    let d = balance(&mut a);
    let (values, vectors) = real_eigen(&a, par)?;
    Ok((0..2 * n)
        .map(|k| (values[k], (0..n).map(|i| vectors[(i, k)] * d[i]).collect()))
        .collect())
}

/// Balances `a` in place to D⁻¹AD (powers of two, so exact) and returns D's diagonal:
/// an eigenvector v of the balanced matrix is D v of the original.
fn balance(a: &mut Mat<f64>) -> Vec<f64> {
    const RADIX: f64 = 2.0;
    let m = a.nrows();
    let mut d = vec![1.0f64; m];
    for _ in 0..100 {
        let mut done = true;
        for i in 0..m {
            let (mut c, mut r) = (0.0f64, 0.0f64);
            for j in 0..m {
                if j != i {
                    c += a[(j, i)].abs();
                    r += a[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / RADIX;
            while c < g {
                f *= RADIX;
                c *= RADIX * RADIX;
            }
            g = r * RADIX;
            while c > g {
                f /= RADIX;
                c /= RADIX * RADIX;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                d[i] *= f;
                for j in 0..m {
                    a[(i, j)] /= f;
                    a[(j, i)] *= f;
                }
            }
        }
        if done {
            break;
        }
    }
    d
}

/// M⁻¹B = L⁻ᵀ L⁻¹ B with the given parallelism.
fn solve_with_mass(llt: &faer::linalg::solvers::Llt<f64>, b: &Mat<f64>, par: Par) -> Mat<f64> {
    use faer::linalg::triangular_solve::{
        solve_lower_triangular_in_place, solve_upper_triangular_in_place,
    };
    let mut x = b.clone();
    solve_lower_triangular_in_place(llt.L(), x.as_mut(), par);
    solve_upper_triangular_in_place(llt.L().transpose(), x.as_mut(), par);
    x
}

/// Eigenvalues and right eigenvectors of a real matrix with the given parallelism
/// (faer's `Mat::eigen` takes the global setting, which spreads small matrices over
/// threads at a loss). Complex pairs come back as conjugate columns, as `Mat::eigen`
/// gives them.
pub(crate) fn real_eigen(
    a: &Mat<f64>,
    par: Par,
) -> Result<(Vec<Complex64>, Mat<Complex64>), ModalError> {
    let m = a.nrows();
    let mut u = Mat::<f64>::zeros(m, m);
    let mut s_re = Diag::<f64>::zeros(m);
    let mut s_im = Diag::<f64>::zeros(m);
    let mut scratch = MemBuffer::try_new(evd_scratch::<f64>(
        m,
        ComputeEigenvectors::No,
        ComputeEigenvectors::Yes,
        par,
        Default::default(),
    ))
    .map_err(|_| ModalError::NoConvergence)?;
    evd_real(
        a.as_ref(),
        s_re.as_mut(),
        s_im.as_mut(),
        None,
        Some(u.as_mut()),
        par,
        MemStack::new(&mut scratch),
        Default::default(),
    )
    .map_err(|_| ModalError::NoConvergence)?;
    let (s_re, s_im) = (s_re.column_vector(), s_im.column_vector());
    let mut values = Vec::with_capacity(m);
    let mut vectors = Mat::<Complex64>::zeros(m, m);
    let mut j = 0;
    while j < m {
        if s_im[j] == 0.0 || j + 1 == m {
            values.push(Complex64::new(s_re[j], 0.0));
            for i in 0..m {
                vectors[(i, j)] = Complex64::new(u[(i, j)], 0.0);
            }
            j += 1;
        } else {
            // A pair: columns j and j + 1 hold the real and imaginary parts.
            values.push(Complex64::new(s_re[j], s_im[j]));
            values.push(Complex64::new(s_re[j + 1], s_im[j + 1]));
            for i in 0..m {
                let (re, im) = (u[(i, j)], u[(i, j + 1)]);
                vectors[(i, j)] = Complex64::new(re, im);
                vectors[(i, j + 1)] = Complex64::new(re, -im);
            }
            j += 2;
        }
    }
    Ok((values, vectors))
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
    /// M-orthonormal shapes spanning the null space of K, each rotated to be as pure a
    /// DOF family as it can be, given `zero_roots` zero roots of the state problem: as
    /// many as K has eigenvalues ω² below the square of the zero-root threshold, but
    /// at least ⌈zero_roots / 2⌉ and at most `zero_roots` (see [`rigid_body_mode_count`]).
    fn rigid_body_shapes(&self, zero_roots: usize) -> Result<Vec<Vec<Complex64>>, ModalError>;
}

/// Dense M, D, K (with their sparse form, for the O(nnz) energy shares) and the
/// Cholesky factor of M.
pub(crate) struct DenseSpace<'a> {
    pub mats: &'a Matrices,
    pub sparse: &'a SparseMatrices,
    pub llt: &'a faer::linalg::solvers::Llt<f64>,
}

impl ModeSpace for DenseSpace<'_> {
    fn frequency_scale(&self) -> f64 {
        frequency_scale(self.mats)
    }
    fn energy_shares(&self, shape: &[Complex64]) -> EnergyShares {
        super::sparse::energy_shares(self.sparse, shape)
    }
    fn rigid_body_shapes(&self, zero_roots: usize) -> Result<Vec<Vec<Complex64>>, ModalError> {
        let zero = zero_root_threshold(self);
        rigid_body_shapes(
            self.llt,
            self.sparse.pattern.node_dof_count,
            &self.mats.mass,
            &self.mats.stiffness,
            zero_roots,
            zero,
        )
    }
}

/// Turns eigenpairs (λ, displacement part of the eigenvector) of the state problem into
/// modes, for matrices held in any [`ModeSpace`]: conjugate pairs folded, real roots
/// overdamped, zero roots rigid-body modes (shapes from the null space of K), sorted by
/// frequency and truncated.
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
    // A free direction is a double zero root (q = a + b t) when nothing damps it, a
    // single one (and a real root −c/m) when a damper holds it to ground: the number of
    // rigid-body modes is the null space of K, not the zero roots halved. The
    // eigenvectors of a defective zero root are unreliable, so the shapes come from
    // the null space of K too.
    if zero_roots > 0 {
        for shape in space.rigid_body_shapes(zero_roots)? {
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
pub(crate) fn rigid_body_family_weight(family: crate::fem::DofFamily) -> f64 {
    match family {
        crate::fem::DofFamily::Lateral => 1.0,
        crate::fem::DofFamily::Axial => 2.0,
        crate::fem::DofFamily::Torsional => 3.0,
    }
}

/// The number of rigid-body modes at `op`: the dimension of the null space of K (its
/// symmetric part), as M-normalised eigenvalues ω² of L⁻¹ K L⁻ᵀ below the square of
/// the zero-root threshold. Damping does not enter: a free direction with a damper to
/// ground is still free (one zero root instead of two). Dense: for models whose
/// dense matrices fit ([`check_dense_fits`]).
pub fn rigid_body_count(system: &System, op: &OperatingPoint) -> Result<usize, ModalError> {
    check_dense_fits(system.dof_count())?;
    let mats = system.matrices(op);
    let llt = checked_mass_factor(&mats)?;
    let values = reduced_stiffness(&llt, &mats.stiffness)
        .self_adjoint_eigenvalues(Side::Lower)
        .map_err(|_| ModalError::NoConvergence)?;
    let zero = RIGID_BODY_RELATIVE * frequency_scale(&mats);
    Ok(values.iter().filter(|w2| w2.abs() < zero * zero).count())
}

/// The symmetric part of L⁻¹ K L⁻ᵀ (M = L Lᵀ): its eigenvalues are the ω² of the
/// undamped problem, its null space the rigid-body directions. X = L⁻¹ K, then
/// S = L⁻¹ Xᵀ, then the mean of S and Sᵀ (the cross-coupled part of K drops out, as
/// it would from sym(K) first).
fn reduced_stiffness(llt: &faer::linalg::solvers::Llt<f64>, stiffness: &Mat<f64>) -> Mat<f64> {
    use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
    let n = stiffness.nrows();
    let l = llt.L();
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
    sym
}

/// How many rigid-body modes `zero_roots` zero roots of the state problem make, given
/// how many eigenvalues ω² of K (M-normalised, ascending) lie below `zero²`: each
/// free direction gives one or two zero roots (two undamped, one with a damper to
/// ground), so the count lies in [⌈zero_roots/2⌉, zero_roots]; within that, the null
/// space of K decides.
pub(crate) fn rigid_body_mode_count(
    zero_roots: usize,
    ascending_omega2: &[f64],
    zero: f64,
) -> usize {
    let below = ascending_omega2
        .iter()
        .take_while(|w2| w2.abs() < zero * zero)
        .count();
    below.clamp(zero_roots.div_ceil(2), zero_roots)
}

/// The M-orthonormal shapes spanning the (near) null space of K, as many as
/// [`rigid_body_mode_count`] gives for `zero_roots` and the threshold `zero`.
fn rigid_body_shapes(
    llt: &faer::linalg::solvers::Llt<f64>,
    node_dof_count: usize,
    mass: &Mat<f64>,
    stiffness: &Mat<f64>,
    zero_roots: usize,
    zero: f64,
) -> Result<Vec<Vec<Complex64>>, ModalError> {
    use faer::linalg::triangular_solve::solve_upper_triangular_in_place;
    let n = stiffness.nrows();
    let l = llt.L();
    let evd = reduced_stiffness(llt, stiffness)
        .self_adjoint_eigen(Side::Lower)
        .map_err(|_| ModalError::NoConvergence)?;
    // (faer's global parallelism here: this runs once per solve with rigid-body modes.)
    // φ = L⁻ᵀ v for the smallest eigenvalues (sorted ascending by faer).
    let omega2: Vec<f64> = (0..n).map(|i| evd.S()[i]).collect();
    let count = rigid_body_mode_count(zero_roots, &omega2, zero).min(n);
    let mut v = evd.U().subcols(0, count).to_owned();
    solve_upper_triangular_in_place(l.transpose(), v.as_mut(), faer::Par::Seq);
    // A repeated zero root has no preferred basis; rotate it so each shape is as pure a
    // family (lateral, axial, torsional) as it can be: eigenvectors of Σ_f w_f Vᵀ M_f V
    // with distinct weights w_f, where M_f is M restricted to family f.
    let weight = rigid_body_family_weight;
    let mut w = nalgebra::DMatrix::<f64>::zeros(count, count);
    for a in 0..count {
        for b in 0..count {
            let mut acc = 0.0;
            for i in 0..n {
                for j in 0..n {
                    let family = crate::fem::dof_family(i, node_dof_count);
                    if family == crate::fem::dof_family(j, node_dof_count) {
                        acc += v[(i, a)] * weight(family) * mass[(i, j)] * v[(j, b)];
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
        .max_by(|a, b| a.norm_sqr().total_cmp(&b.norm_sqr()))
        .unwrap_or(Complex64::new(1.0, 0.0));
    if peak.norm_sqr() > 0.0 {
        let inverse = Complex64::new(1.0, 0.0) / peak;
        for v in &mut shape {
            *v *= inverse;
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
        // Kept exactly, also for a real-class root: near critical damping a pair of
        // roots has a small imaginary part (up to 1e-2 |λ|) that its frequency |λ|,
        // its residual and any continuation from it need.
        eigenvalue: if rigid_body {
            Complex64::new(0.0, 0.0)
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
        relative_residual: f64::NAN,
        componentwise_residual: f64::NAN,
        shape,
    }
}

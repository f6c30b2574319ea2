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

use super::cluster::{split_degenerate_clusters, DENSE_CLUSTER_RELATIVE};
use super::kernel::{
    checked_mass_factor, describe, frequency_scale, modes_from_roots_in, normalised, real_eigen,
    rigid_body_family_weight, rigid_body_mode_count, spin_signs, zero_root_threshold, ModalError,
    ModalOptions, ModeSpace, RIGID_BODY_RELATIVE,
};
use super::{cluster, verify, EnergyShares, ModalResult, Mode};
use crate::fem::{Matrices, OperatingPoint, SparseMatrices, System};
use faer::{Mat, Par, Side};
use num_complex::Complex64;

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

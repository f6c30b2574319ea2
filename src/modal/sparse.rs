//! Sparse matrix work of the fast modal path: products, checks and factorisations
//! on the shared [`SparsePattern`] of M, D and K, and the per-mode quantities
//! (energy shares, rigid-body shapes) computed in O(nnz) instead of O(n²) or O(n³).
//!
//! Owns no solver logic: [`super::arnoldi`] drives the Arnoldi iteration and
//! [`super::solve`] turns roots into modes through [`ModeSpace`], which the dense
//! solve implements with its n×n matrices and [`SparseSpace`] implements here.

use super::banded::{BandLu, BandPlan};
use super::classify::{family_index, shares_of};
use super::kernel::{rigid_body_family_weight, ModalError, ModeSpace};
use super::session::CONTINUATION_MAX_DOF;
use super::EnergyShares;
use crate::fem::{SparseMatrices, SparsePattern};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::lu::{
    factorize_symbolic_lu, LuRef, LuSymbolicParams, NumericLu, SymbolicLu,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par, Side};
use nalgebra::DMatrix;
use num_complex::Complex64;
use std::sync::{Arc, Mutex, Weak};

/// Shift of the rigid-body inverse iteration, rad²/s² ((2π · 1 Hz)²): K + τM is
/// regular, and every elastic mode above a few Hz is damped out of the iterate by
/// τ/(ω² + τ) per step, so a handful of steps leave only the null space of K.
const RIGID_BODY_SHIFT: f64 = 4.0 * std::f64::consts::PI * std::f64::consts::PI;
/// Extra columns of the rigid-body block iteration beyond the wanted shapes: the
/// convergence rate is set by the first elastic mode outside the block.
const RIGID_BODY_GUARD: usize = 6;
/// A rigid-body shape is converged when ‖K φ − μ M φ‖ ≤ this × ‖K‖₁ ‖φ‖.
const RIGID_BODY_RESIDUAL: f64 = 1e-10;
/// Bound on the rigid-body iteration; it converges in a few steps on every model
/// whose first elastic mode is above ~1 Hz.
const RIGID_BODY_MAX_STEPS: usize = 60;
/// Steps after the residual test passes. ‖Kφ‖ hides what is left of the soft elastic
/// modes (a bearing-supported bounce at 24 Hz moves K φ by only ω²‖Mφ‖), which the
/// continuation's freeness test ‖Dφ‖ ≤ 1e-10 ‖D‖‖φ‖ then sees through the gyroscopic
/// coupling (the torsional rigid mode of the ROSS single rotor: 2.9e-10 without these
/// steps); each step damps them by τ/(ω² + τ) again.
const RIGID_BODY_POLISH_STEPS: usize = 2;

/// M, D, K at an operating point on a pattern faer can factor.
pub(crate) struct SparseSpace {
    pub mats: SparseMatrices,
    analysis: Arc<Analysis>,
}

/// The symbolic analyses of one pattern: a function of the pattern alone, so made
/// once per pattern (every operating point of a system shares its pattern's `Arc`)
/// and kept in [`ANALYSES`] while the pattern lives.
struct Analysis {
    pattern: Weak<SparsePattern>,
    symbolic: SymbolicSparseColMat<usize>,
    /// faer's choice of method (simplicial up to a few hundred DOF): for LUs that
    /// serve many solves (the shift-invert Arnoldi's, the rigid-body iteration's, the
    /// continuation's bordered Jacobians, each used for chord steps over many points).
    many_solves: Arc<SymbolicLu<usize>>,
    /// Supernodal: for LUs factored for a few solves (a crossing's Newton step, whose
    /// answer is checked by its residual and recomputed by bisection when it fails). At 252 DOF faer's supernodal numeric LU of P(σ)
    /// takes 215 µs against the simplicial one's 476 µs, but in a chord-Newton loop
    /// its solves cost more (the bundled run-up's online updates 1.2–1.5 ms a point
    /// with simplicial factors against 1.4–2.1 ms) (`docs/decisions/modal-0001-modal-session.md`).
    few_solves: Arc<SymbolicLu<usize>>,
    /// The pattern's reverse Cuthill–McKee band where it is narrow enough
    /// ([`BAND_MAX_WIDTH`]): the complex LUs of P(λ) are then banded ones
    /// ([`super::banded`]), ≈ 2× faster to factor than faer's at 72–12,006 DOF with
    /// solves as fast or faster.
    band: Option<Arc<BandPlan>>,
    /// Results of pure functions of the values on this pattern, kept for the next call
    /// with bit-for-bit the same values (see [`ValueMemo`]).
    memo: Mutex<ValueMemo>,
}

/// What an Arnoldi answer recomputes at every point although, in a sweep at one load,
/// its inputs repeat: K and M do not change with speed unless a bearing's coefficients
/// do. Each entry is used only when its inputs are bit for bit those it was computed
/// from, so an answer with it is exactly the answer without it. Measured on the
/// 12,006-DOF shaft's 51-speed Campbell: the rigid-body block iteration was 12 % of the
/// sweep. The rigid-body shapes are kept only past [`CONTINUATION_MAX_DOF`], where
/// every point of a sweep is an Arnoldi answer: on the 42-node rig (two Arnoldi answers
/// in a 201-speed Campbell, the rest continued) keeping them made the continued points
/// twice as slow with the same calls and bit-for-bit the same answers — an effect of
/// where the later buffers were allocated, measured and not understood further.
#[derive(Default)]
struct ValueMemo {
    /// M values whose sparse Cholesky succeeded.
    mass_checked: Option<Vec<f64>>,
    /// The last rigid-body shapes and what they were computed from.
    rigid_body: Option<RigidBodyMemo>,
}

struct RigidBodyMemo {
    zero_roots: usize,
    stiffness: Vec<f64>,
    mass: Vec<f64>,
    shapes: Vec<Vec<Complex64>>,
}

fn same_values(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

impl Analysis {
    fn memo(&self) -> std::sync::MutexGuard<'_, ValueMemo> {
        // Every entry is replaced whole, so a panic elsewhere while the lock was held
        // leaves nothing half-written.
        self.memo.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// Widest band (lower + upper bandwidth of the reordered pattern) factored as a band.
/// The band LU's work grows with the square of its width while a general sparse LU's
/// fill does not: at a width of 58 (the 42-node rig, the generated gearboxes) the band
/// is still ≈ 2× faster to factor; the bound keeps a model with a far wider band
/// (many meshes across many shafts) on faer's LU.
const BAND_MAX_WIDTH: usize = 80;

/// What a complex LU is factored for (which symbolic analysis serves it best).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Solves {
    /// Many solves per factorisation.
    Many,
    /// A few.
    Few,
}

/// Analyses of the patterns in use (a handful per process: one per system).
static ANALYSES: Mutex<Vec<Arc<Analysis>>> = Mutex::new(Vec::new());

impl Analysis {
    /// The analysis of `pattern`, made on first use.
    fn of(pattern: &Arc<SparsePattern>) -> Result<Arc<Analysis>, ModalError> {
        let found = |list: &[Arc<Analysis>]| {
            list.iter()
                .find(|a| {
                    a.pattern
                        .upgrade()
                        .is_some_and(|p| Arc::ptr_eq(&p, pattern))
                })
                .cloned()
        };
        if let Some(a) = found(&ANALYSES.lock().unwrap_or_else(|e| e.into_inner())) {
            return Ok(a);
        }
        let SparsePattern {
            n,
            col_ptr,
            row_idx,
            ..
        } = &**pattern;
        let symbolic =
            SymbolicSparseColMat::new_checked(*n, *n, col_ptr.clone(), None, row_idx.clone());
        let analyse = |threshold: SupernodalThreshold| {
            factorize_symbolic_lu(
                symbolic.as_ref(),
                LuSymbolicParams {
                    supernodal_flop_ratio_threshold: threshold,
                    ..Default::default()
                },
            )
            .map(Arc::new)
            .map_err(|e| ModalError::Factorization(format!("{e:?}")))
        };
        let band = Some(Arc::new(BandPlan::of(pattern))).filter(|plan| {
            let (lower, upper) = plan.bandwidths();
            lower + upper <= BAND_MAX_WIDTH
        });
        let analysis = Arc::new(Analysis {
            band,
            pattern: Arc::downgrade(pattern),
            many_solves: analyse(SupernodalThreshold::AUTO)?,
            few_solves: analyse(SupernodalThreshold::FORCE_SUPERNODAL)?,
            symbolic,
            memo: Mutex::default(),
        });
        let mut list = ANALYSES.lock().unwrap_or_else(|e| e.into_inner());
        list.retain(|a| a.pattern.strong_count() > 0);
        if let Some(a) = found(&list) {
            return Ok(a);
        }
        list.push(Arc::clone(&analysis));
        Ok(analysis)
    }
}

impl SparseSpace {
    /// Checks the matrices (finite entries, M positive definite) and analyses the
    /// pattern once for all factorisations on it.
    pub fn new(mats: SparseMatrices) -> Result<Self, ModalError> {
        let space = Self::without_mass_check(mats)?;
        let checked = |memo: &ValueMemo| {
            memo.mass_checked
                .as_ref()
                .is_some_and(|m| same_values(m, &space.mats.mass))
        };
        if checked(&space.analysis.memo()) {
            return Ok(space);
        }
        // The sparse Cholesky is the positive-definiteness check the dense path's LLᵀ is.
        SparseColMatRef::new(space.analysis.symbolic.as_ref(), &space.mats.mass)
            .sp_cholesky(Side::Lower)
            .map_err(|_| ModalError::MassNotPositiveDefinite)?;
        space.analysis.memo().mass_checked = Some(space.mats.mass.clone());
        Ok(space)
    }

    /// As [`SparseSpace::new`] without the check of M: for the factorisations of
    /// P(σ) alone (bordered Jacobians, a crossing's Newton step), which need none.
    pub fn without_mass_check(mats: SparseMatrices) -> Result<Self, ModalError> {
        if [&mats.mass, &mats.damping, &mats.stiffness]
            .iter()
            .any(|v| v.iter().any(|x| !x.is_finite()))
        {
            return Err(ModalError::NotFinite);
        }
        let analysis = Analysis::of(&mats.pattern)?;
        Ok(Self { mats, analysis })
    }

    pub fn n(&self) -> usize {
        self.mats.pattern.n
    }

    /// LU of the matrix with these values on the pattern. Sequential: the matrices of
    /// one solve are small enough that threads cost more than they save.
    pub fn lu(&self, values: &[f64]) -> Result<Factor<'_>, ModalError> {
        let mut numeric = NumericLu::new();
        let mut scratch = MemBuffer::try_new(
            self.analysis
                .many_solves
                .factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()),
        )
        .map_err(|e| ModalError::Factorization(format!("{e:?}")))?;
        self.analysis
            .many_solves
            .factorize_numeric_lu(
                &mut numeric,
                SparseColMatRef::new(self.analysis.symbolic.as_ref(), values),
                Par::Seq,
                MemStack::new(&mut scratch),
                Default::default(),
            )
            .map_err(|e| ModalError::Factorization(format!("{e:?}")))?;
        Ok(Factor {
            symbolic: &self.analysis.many_solves,
            numeric,
            n: self.n(),
        })
    }

    /// LU of P(λ) = K + λD + λ²M for a complex λ: banded where the pattern's band is
    /// narrow, else on faer's choice of analysis (the block inverse iterations of
    /// clusters and the Newton polishes of Arnoldi answers on the 12,006-DOF shaft at
    /// standstill fail their checks on faer's supernodal factors).
    pub fn complex_lu(&self, lambda: Complex64) -> Result<ComplexFactor, ModalError> {
        self.owned_complex_lu(lambda, Solves::Many)
    }

    /// LU of P(λ), a factor that outlives the space: kept from one operating point to
    /// the next of the same system (the pattern, so the symbolic analysis, is the same
    /// at every point). For many solves banded where the pattern's band is narrow (its
    /// solves are the faster ones), else on the faer analysis that `solves` calls for
    /// (for a few solves faer's supernodal factorisation is the fastest).
    pub fn owned_complex_lu(
        &self,
        lambda: Complex64,
        solves: Solves,
    ) -> Result<ComplexFactor, ModalError> {
        if let (Some(plan), Solves::Many) = (&self.analysis.band, solves) {
            let s = &self.mats;
            return plan
                .factor_quadratic(lambda, &s.stiffness, &s.damping, &s.mass)
                .map(ComplexFactor::Band)
                .ok_or_else(|| {
                    ModalError::Factorization(format!("P(λ) is singular at λ = {lambda}"))
                });
        }
        let symbolic = match solves {
            Solves::Many => &self.analysis.many_solves,
            Solves::Few => &self.analysis.few_solves,
        };
        Ok(ComplexFactor::Sparse {
            numeric: self.complex_numeric(lambda, symbolic)?,
            symbolic: Arc::clone(symbolic),
            n: self.n(),
        })
    }

    fn complex_numeric(
        &self,
        lambda: Complex64,
        symbolic: &SymbolicLu<usize>,
    ) -> Result<NumericLu<usize, Complex64>, ModalError> {
        let s = &self.mats;
        let l2 = lambda * lambda;
        let values: Vec<Complex64> = s
            .stiffness
            .iter()
            .zip(&s.damping)
            .zip(&s.mass)
            .map(|((k, d), m)| *k + lambda * *d + l2 * *m)
            .collect();
        let mut numeric = NumericLu::new();
        let mut scratch = MemBuffer::try_new(
            symbolic.factorize_numeric_lu_scratch::<Complex64>(Par::Seq, Default::default()),
        )
        .map_err(|e| ModalError::Factorization(format!("{e:?}")))?;
        symbolic
            .factorize_numeric_lu(
                &mut numeric,
                SparseColMatRef::new(self.analysis.symbolic.as_ref(), &values),
                Par::Seq,
                MemStack::new(&mut scratch),
                Default::default(),
            )
            .map_err(|e| ModalError::Factorization(format!("{e:?}")))?;
        Ok(numeric)
    }

    /// a·A + b·B + c·C entrywise on the pattern, with A, B, C = K, D, M.
    pub fn combine(&self, k: f64, d: f64, m: f64) -> Vec<f64> {
        let s = &self.mats;
        s.stiffness
            .iter()
            .zip(&s.damping)
            .zip(&s.mass)
            .map(|((kv, dv), mv)| k * kv + d * dv + m * mv)
            .collect()
    }

    /// y += A x for A with `values` on the pattern.
    pub fn mul_add(&self, values: &[f64], x: &[f64], y: &mut [f64]) {
        let p = &self.mats.pattern;
        for (j, &xj) in x.iter().enumerate().take(p.n) {
            if xj == 0.0 {
                continue;
            }
            // Row indices and values as zipped slices: one bounds check (of y) an entry.
            let range = p.col_ptr[j]..p.col_ptr[j + 1];
            for (&i, &v) in p.row_idx[range.clone()].iter().zip(&values[range]) {
                y[i] += v * xj;
            }
        }
    }

    /// y += A x + B z for A, B with values on the pattern: one pass over the pattern
    /// for both products (the Arnoldi step's M v₂ + (D + σM) v₁).
    pub fn mul_add_pair(&self, a: &[f64], x: &[f64], b: &[f64], z: &[f64], y: &mut [f64]) {
        let p = &self.mats.pattern;
        for j in 0..p.n {
            let (xj, zj) = (x[j], z[j]);
            let range = p.col_ptr[j]..p.col_ptr[j + 1];
            for ((&i, &av), &bv) in p.row_idx[range.clone()]
                .iter()
                .zip(&a[range.clone()])
                .zip(&b[range])
            {
                y[i] += av * xj + bv * zj;
            }
        }
    }

    /// ‖A‖₁ (largest column sum) of the values on the pattern.
    fn norm_1(&self, values: &[f64]) -> f64 {
        let p = &self.mats.pattern;
        (0..p.n)
            .map(|j| {
                values[p.col_ptr[j]..p.col_ptr[j + 1]]
                    .iter()
                    .map(|v| v.abs())
                    .sum::<f64>()
            })
            .fold(0.0, f64::max)
    }

    /// Diagonal entry (i, i) of the values.
    fn diagonal(&self, values: &[f64], i: usize) -> f64 {
        self.mats.pattern.position(i, i).map_or(0.0, |p| values[p])
    }

    /// M-orthonormalises the columns of `v` (Cholesky of VᵀMV); `None` when they are
    /// (numerically) dependent.
    fn m_orthonormal(&self, v: &DMatrix<f64>) -> Option<DMatrix<f64>> {
        let mv = self.mul_block(&self.mats.mass, v);
        let gram = v.transpose() * &mv;
        let gram = 0.5 * (&gram + gram.transpose());
        let chol = gram.cholesky()?;
        let l = chol.l();
        // V L⁻ᵀ: solve L Xᵀ = Vᵀ.
        let xt = l.solve_lower_triangular(&v.transpose())?;
        Some(xt.transpose())
    }

    /// A V for a block of columns.
    fn mul_block(&self, values: &[f64], v: &DMatrix<f64>) -> DMatrix<f64> {
        let n = self.n();
        let mut out = DMatrix::<f64>::zeros(n, v.ncols());
        for c in 0..v.ncols() {
            let x: Vec<f64> = v.column(c).iter().copied().collect();
            let mut y = vec![0.0; n];
            self.mul_add(values, &x, &mut y);
            out.column_mut(c).copy_from_slice(&y);
        }
        out
    }
}

/// A numeric sparse LU on a [`SparseSpace`]'s pattern.
pub(crate) struct Factor<'a> {
    symbolic: &'a SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    n: usize,
}

impl Factor<'_> {
    /// x ← A⁻¹ x.
    pub fn solve_in_place(&self, x: &mut [f64]) {
        let mut scratch = MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
        LuRef::new_unchecked(self.symbolic, &self.numeric).solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(x, self.n, 1),
            Par::Seq,
            MemStack::new(&mut scratch),
        );
    }
}

/// A numeric complex LU of P(λ) on a [`SparseSpace`]'s pattern, owning (a share of)
/// its analysis, so it may outlive the space.
pub(crate) enum ComplexFactor {
    /// On the pattern's band ([`super::banded`]).
    Band(BandLu),
    /// faer's sparse LU.
    Sparse {
        symbolic: Arc<SymbolicLu<usize>>,
        numeric: NumericLu<usize, Complex64>,
        n: usize,
    },
}

impl ComplexFactor {
    /// x ← A⁻¹ x.
    pub fn solve_in_place(&self, x: &mut [Complex64]) {
        match self {
            ComplexFactor::Band(lu) => lu.solve_in_place(x),
            ComplexFactor::Sparse {
                symbolic,
                numeric,
                n,
            } => sparse_solve(symbolic, numeric, *n, x, false),
        }
    }

    /// x ← A⁻ᵀ x (the transpose, not the adjoint: left eigenvectors of a real pencil).
    pub fn solve_transpose_in_place(&self, x: &mut [Complex64]) {
        match self {
            ComplexFactor::Band(lu) => lu.solve_transpose_in_place(x),
            ComplexFactor::Sparse {
                symbolic,
                numeric,
                n,
            } => sparse_solve(symbolic, numeric, *n, x, true),
        }
    }
}

/// x ← A⁻¹ x, or A⁻ᵀ x when `transpose`, with faer's complex factors.
fn sparse_solve(
    symbolic: &SymbolicLu<usize>,
    numeric: &NumericLu<usize, Complex64>,
    n: usize,
    x: &mut [Complex64],
    transpose: bool,
) {
    let mut scratch = MemBuffer::new(symbolic.solve_in_place_scratch::<Complex64>(1, Par::Seq));
    let lu = LuRef::new_unchecked(symbolic, numeric);
    let rhs = MatMut::from_column_major_slice_mut(x, n, 1);
    let stack = MemStack::new(&mut scratch);
    if transpose {
        lu.solve_transpose_in_place_with_conj(Conj::No, rhs, Par::Seq, stack);
    } else {
        lu.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, stack);
    }
}

/// φᴴ M_f φ per family f, M restricted to the family's DOF pairs (O(nnz)), as shares.
pub(crate) fn energy_shares(mats: &SparseMatrices, shape: &[Complex64]) -> EnergyShares {
    let p = &mats.pattern;
    let mut e = [0.0f64; 3];
    for (j, &sj) in shape.iter().enumerate().take(p.n) {
        let fj = family_index(p.family(j));
        for q in p.col_ptr[j]..p.col_ptr[j + 1] {
            let i = p.row_idx[q];
            let m = mats.mass[q];
            if m != 0.0 && family_index(p.family(i)) == fj {
                e[fj] += (shape[i].conj() * sj * m).re;
            }
        }
    }
    shares_of(e)
}

impl ModeSpace for SparseSpace {
    fn frequency_scale(&self) -> f64 {
        (0..self.n())
            .map(|i| {
                (self.diagonal(&self.mats.stiffness, i) / self.diagonal(&self.mats.mass, i)).abs()
            })
            .fold(0.0f64, f64::max)
            .sqrt()
            .max(1.0)
    }

    fn energy_shares(&self, shape: &[Complex64]) -> EnergyShares {
        energy_shares(&self.mats, shape)
    }

    /// [`SparseSpace::compute_rigid_body_shapes`], or its last result where K, M and
    /// the zero-root count are those it was computed from ([`ValueMemo`]).
    fn rigid_body_shapes(&self, zero_roots: usize) -> Result<Vec<Vec<Complex64>>, ModalError> {
        // A function of the pattern, K, M and the zero-root count alone (the zero-root
        // threshold is one of K's and M's diagonals).
        let memo_hit = |memo: &ValueMemo| {
            memo.rigid_body
                .as_ref()
                .filter(|r| {
                    r.zero_roots == zero_roots
                        && same_values(&r.stiffness, &self.mats.stiffness)
                        && same_values(&r.mass, &self.mats.mass)
                })
                .map(|r| r.shapes.clone())
        };
        if self.n() <= CONTINUATION_MAX_DOF {
            return self.compute_rigid_body_shapes(zero_roots);
        }
        if let Some(shapes) = memo_hit(&self.analysis.memo()) {
            return Ok(shapes);
        }
        let shapes = self.compute_rigid_body_shapes(zero_roots)?;
        self.analysis.memo().rigid_body = Some(RigidBodyMemo {
            zero_roots,
            stiffness: self.mats.stiffness.clone(),
            mass: self.mats.mass.clone(),
            shapes: shapes.clone(),
        });
        Ok(shapes)
    }
}

impl SparseSpace {
    /// Block inverse iteration with (K + τM)⁻¹M and a Rayleigh–Ritz step on the
    /// symmetric part of K (as the dense path's L⁻¹KL⁻ᵀ), then the same family rotation
    /// as the dense path. The null space, not its basis, is what both paths agree on;
    /// the rotation makes the basis the same too.
    fn compute_rigid_body_shapes(
        &self,
        zero_roots: usize,
    ) -> Result<Vec<Vec<Complex64>>, ModalError> {
        let n = self.n();
        // Converge the fewest there can be (⌈zero roots / 2⌉); further null directions
        // share the eigenvalue 0 and so the rate of convergence, and their Ritz values
        // decide the count (the guard columns leave room for up to six more).
        let count = zero_roots.div_ceil(2).min(n);
        if count == 0 {
            return Ok(Vec::new());
        }
        let block = (count + RIGID_BODY_GUARD).min(n);
        let shifted = self.combine(1.0, 0.0, RIGID_BODY_SHIFT);
        let lu = self.lu(&shifted)?;
        let k_norm = self.norm_1(&self.mats.stiffness).max(f64::MIN_POSITIVE);
        // Fixed, non-special start columns keep results deterministic.
        let mut v = DMatrix::<f64>::from_fn(n, block, |i, c| {
            1.0 + (((i + 1) * (c + 3) * 7919) % 101) as f64 / 101.0
        });
        let mut polished = 0;
        for _ in 0..RIGID_BODY_MAX_STEPS + RIGID_BODY_POLISH_STEPS {
            let mut w = self.mul_block(&self.mats.mass, &v);
            for c in 0..block {
                let mut col: Vec<f64> = w.column(c).iter().copied().collect();
                lu.solve_in_place(&mut col);
                w.column_mut(c).copy_from_slice(&col);
            }
            let Some(q) = self.m_orthonormal(&w) else {
                return Err(ModalError::NoConvergence);
            };
            // Rayleigh–Ritz: QᵀMQ = I, so the projected problem is the symmetric
            // eigenproblem of sym(QᵀKQ); eigenvalues ascending below.
            let kq = self.mul_block(&self.mats.stiffness, &q);
            let small = q.transpose() * &kq;
            let small = 0.5 * (&small + small.transpose());
            let evd = small.symmetric_eigen();
            let mut order: Vec<usize> = (0..block).collect();
            order.sort_by(|&a, &b| evd.eigenvalues[a].total_cmp(&evd.eigenvalues[b]));
            let ritz =
                &q * DMatrix::<f64>::from_fn(block, block, |r, c| evd.eigenvectors[(r, order[c])]);
            if !ritz.iter().all(|x| x.is_finite()) {
                return Err(ModalError::NoConvergence);
            }
            let lowest = ritz.columns(0, count).into_owned();
            let k_ritz = self.mul_block(&self.mats.stiffness, &lowest);
            let m_ritz = self.mul_block(&self.mats.mass, &lowest);
            let converged = order.iter().take(count).enumerate().all(|(c, &o)| {
                let mu = evd.eigenvalues[o];
                let residual = (k_ritz.column(c) - mu * m_ritz.column(c)).norm();
                residual <= RIGID_BODY_RESIDUAL * k_norm * lowest.column(c).norm()
            });
            v = ritz;
            if converged {
                polished += 1;
            }
            if polished > RIGID_BODY_POLISH_STEPS {
                let omega2: Vec<f64> = order.iter().map(|&o| evd.eigenvalues[o]).collect();
                let zero = super::kernel::zero_root_threshold(self);
                let kept = super::kernel::rigid_body_mode_count(zero_roots, &omega2, zero);
                return Ok(self.family_rotation(&v.columns(0, kept.min(block)).into_owned()));
            }
        }
        Err(ModalError::NoConvergence)
    }
}

impl SparseSpace {
    /// Rotates M-orthonormal null-space shapes to the eigenvectors of Σ_f w_f Vᵀ M_f V:
    /// a repeated zero root has no preferred basis, and distinct family weights make each
    /// shape as pure a family (lateral, axial, torsional) as it can be.
    fn family_rotation(&self, v: &DMatrix<f64>) -> Vec<Vec<Complex64>> {
        let p = &self.mats.pattern;
        let count = v.ncols();
        let mut w = DMatrix::<f64>::zeros(count, count);
        for j in 0..p.n {
            let fj = p.family(j);
            for q in p.col_ptr[j]..p.col_ptr[j + 1] {
                let i = p.row_idx[q];
                let m = self.mats.mass[q];
                if m == 0.0 || p.family(i) != fj {
                    continue;
                }
                let wm = rigid_body_family_weight(fj) * m;
                for a in 0..count {
                    for b in 0..count {
                        w[(a, b)] += v[(i, a)] * wm * v[(j, b)];
                    }
                }
            }
        }
        let rot = w.symmetric_eigen().eigenvectors;
        let shapes = v * rot;
        (0..count)
            .map(|c| {
                shapes
                    .column(c)
                    .iter()
                    .map(|&x| Complex64::new(x, 0.0))
                    .collect()
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::System;
    use crate::model::Model;

    /// A torsionally free 606-DOF shaft (past the size where the rigid-body shapes are
    /// kept): one rigid-body mode, two zero roots.
    fn shaft_matrices() -> SparseMatrices {
        let text = "name: memo shaft\nreference_shaft: s\nmaterials:\n  steel: { youngs_modulus_pa: 2.1e11, poisson_ratio: 0.3, density_kg_m3: 7800 }\n\
            shafts:\n  - name: s\n    material: steel\n    elements:\n      - { length_mm: 5000, outer_diameter_mm: 100, subdivide: 100 }\n\
            bearings:\n  - { name: left, at: { shaft: s, node: 0 }, stiffness: { x_x: 1.0e12, y_y: 1.0e12, z_z: 1.0e10 } }\n\
            \x20 - { name: right, at: { shaft: s, node: 1 }, stiffness: { x_x: 1.0e12, y_y: 1.0e12 } }\n\
            operating: { min_speed_rpm: 0, max_continuous_speed_rpm: 2500, trip_speed_rpm: 2750 }\n";
        let model = Model::from_yaml_str(text, std::path::Path::new("memo_shaft.yaml"))
            .expect("test model");
        let system = System::new(&model).expect("system");
        assert!(system.dof_count() > CONTINUATION_MAX_DOF);
        system.sparse_matrices(&system.operating_point(500.0, 0.0).expect("point"))
    }

    fn bits(shapes: &[Vec<Complex64>]) -> Vec<(u64, u64)> {
        shapes
            .iter()
            .flatten()
            .map(|v| (v.re.to_bits(), v.im.to_bits()))
            .collect()
    }

    /// The kept rigid-body shapes are the computed ones, bit for bit, for the same K and
    /// M, and are not reused when M or K changes (and back again).
    #[test]
    fn kept_rigid_body_shapes_equal_the_computed_ones_and_follow_k_and_m() {
        let first = shaft_matrices();
        // Four times the mass: the M-orthonormal rigid shape halves, so a stale reuse
        // would show.
        let mut heavier = first.clone();
        heavier.mass.iter_mut().for_each(|m| *m *= 4.0);
        let mut stiffer = first.clone();
        stiffer.stiffness.iter_mut().for_each(|k| *k *= 2.0);
        let mut kept_bits = Vec::new();
        for mats in [first.clone(), heavier, first.clone(), stiffer, first] {
            let space = SparseSpace::new(mats).expect("space");
            let kept = space.rigid_body_shapes(2).expect("kept");
            let computed = space.compute_rigid_body_shapes(2).expect("computed");
            assert_eq!(kept.len(), 1);
            assert_eq!(bits(&kept), bits(&computed));
            // Twice in a row: the second answer comes from the memo.
            assert_eq!(
                bits(&space.rigid_body_shapes(2).expect("again")),
                bits(&computed)
            );
            kept_bits.push(bits(&kept));
        }
        // The heavier shaft's shape differs, so a stale memo could not pass above.
        assert_ne!(kept_bits[0], kept_bits[1]);
        assert_eq!(kept_bits[0], kept_bits[2]);
        assert_eq!(kept_bits[0], kept_bits[4]);
    }
}

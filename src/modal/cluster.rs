//! Clusters of close eigenvalues, resolved as one invariant subspace.
//!
//! Near a (nearly) repeated eigenvalue no solver defines the individual eigenvectors
//! well, while the space they span is well defined. [`resolve`] finds it by block
//! inverse iteration with the shifted matrix P(σ) = σ²M + σD + K: for an eigenpair
//! (λ, x), P(σ)⁻¹((σ + λ)M + D)x = x/(σ − λ), so the map X ↦ P(σ)⁻¹(2σM + D)X
//! amplifies the eigenvectors with λ near σ over all others. The eigenpairs are then
//! the Rayleigh–Ritz pairs of the projected quadratic problem VᴴP(λ)Vy = 0 on an
//! orthonormal basis V of that space (exact when the space holds them: P(λᵢ)Vyᵢ = 0).
//!
//! An exactly degenerate cluster (standstill of an isotropic rotor: forward and
//! backward whirl coincide) has no preferred basis at all. It gets the basis the
//! pair takes when the speed rises from here: the Ritz vectors of the problem with
//! the damping matrix moved a little along the gyroscopic direction ∂D/∂Ω, made
//! orthonormal — forward and backward whirl, so the labels and a continuation that
//! starts here follow the pair as it splits.
//!
//! Owns: that iteration, the small dense complex LU it uses, and the split rule.
//! Must not: decide which roots are a cluster (callers do), read files.

use super::kernel::{describe, normalised, ModeSpace};
use super::{classify, verify, Mode};
use crate::fem::{Matrices, SparseMatrices, System};
use faer::linalg::matmul::matmul;
use faer::linalg::solvers::Solve;
use faer::{c64, Accum, Mat, Par};
use num_complex::Complex64;

/// Ritz values of one cluster closer than this (relative) are one degenerate
/// eigenvalue: the dense solve resolves nothing finer (its round-off on these roots
/// is ~1e-13 relative), so no basis of the space is preferred by the problem itself.
pub const DEGENERATE_RELATIVE: f64 = 1e-10;
/// Block iteration sweeps before giving up.
const MAX_SWEEPS: usize = 12;
/// The iteration has converged when the Ritz values moved less than this (relative)
/// in the last sweep and the relative residuals are at the fast paths' convergence.
const VALUE_TOLERANCE: f64 = 1e-11;

/// LU with partial pivoting of a dense complex matrix (faer's), solved on the
/// calling thread.
pub(crate) struct DenseComplexLu {
    lu: faer::linalg::solvers::PartialPivLu<c64>,
    n: usize,
}

impl DenseComplexLu {
    pub fn factor(a: Mat<c64>) -> Self {
        let n = a.nrows();
        Self {
            lu: a.partial_piv_lu(),
            n,
        }
    }

    /// x ← A⁻¹ x.
    pub fn solve_in_place(&self, x: &mut [Complex64]) {
        use faer::linalg::solvers::SolveCore;
        let mut rhs = faer::MatMut::from_column_major_slice_mut(x, self.n, 1);
        self.lu
            .solve_in_place_with_conj(faer::Conj::No, rhs.as_mut());
    }
}

/// P(σ) = σ²M + σD + K, dense.
pub(crate) fn shifted_dense(mats: &SparseMatrices, sigma: Complex64) -> Mat<c64> {
    let p = &mats.pattern;
    let mut a = Mat::<c64>::zeros(p.n, p.n);
    let s2 = sigma * sigma;
    for j in 0..p.n {
        for q in p.col_ptr[j]..p.col_ptr[j + 1] {
            a[(p.row_idx[q], j)] = s2 * mats.mass[q] + sigma * mats.damping[q] + mats.stiffness[q];
        }
    }
    a
}

/// A solver of P(σ)x = b for one shift.
pub(crate) trait ShiftedSolve {
    fn shift(&self) -> Complex64;
    fn solve_in_place(&self, x: &mut [Complex64]);
}

/// P(σ)⁻¹ by a dense complex LU.
pub(crate) struct DenseShifted {
    sigma: Complex64,
    lu: DenseComplexLu,
}

impl DenseShifted {
    pub fn new(mats: &SparseMatrices, sigma: Complex64) -> Self {
        Self {
            sigma,
            lu: DenseComplexLu::factor(shifted_dense(mats, sigma)),
        }
    }
}

impl ShiftedSolve for DenseShifted {
    fn shift(&self) -> Complex64 {
        self.sigma
    }
    fn solve_in_place(&self, x: &mut [Complex64]) {
        self.lu.solve_in_place(x);
    }
}

/// P(σ)⁻¹ by a complex sparse LU on the model's pattern (large models).
pub(crate) struct SparseShifted {
    sigma: Complex64,
    lu: super::sparse::ComplexFactor,
}

impl SparseShifted {
    pub fn new(
        space: &super::sparse::SparseSpace,
        sigma: Complex64,
    ) -> Result<Self, super::ModalError> {
        Ok(Self {
            sigma,
            lu: space.complex_lu(sigma)?,
        })
    }
}

impl ShiftedSolve for SparseShifted {
    fn shift(&self) -> Complex64 {
        self.sigma
    }
    fn solve_in_place(&self, x: &mut [Complex64]) {
        self.lu.solve_in_place(x);
    }
}

/// A shift next to a cluster centred at `centre` of relative spread `spread`: off the
/// cluster by more than its spread and by at least 1e-5 relative — close enough that
/// the block iteration gains ~1e3 per sweep over roots a percent away, far enough that
/// P(σ) is not so nearly singular that the solves' round-off (ε × 1e5) spoils the
/// shapes — and off the real axis's conjugate symmetry.
pub(crate) fn shift_near(centre: Complex64, spread: f64) -> Complex64 {
    let offset = (4.0 * spread).max(1e-5) * centre.norm().max(1.0);
    centre + Complex64::new(offset, offset) * std::f64::consts::FRAC_1_SQRT_2
}

/// The eigenpairs (λ, x) of the cluster of `targets.len()` roots near `targets`, each
/// x of unit 2-norm: see the module docs. `start` seeds the block (may be empty or
/// dependent); `split` is ∂D/∂Ω on the pattern (the gyroscopic direction) or `None`.
/// `None` when the iteration does not settle.
pub(crate) fn resolve(
    mats: &SparseMatrices,
    shifted: &dyn ShiftedSolve,
    targets: &[Complex64],
    start: &[Vec<Complex64>],
    split: Option<&[f64]>,
) -> Option<Vec<(Complex64, Vec<Complex64>)>> {
    let n = mats.n();
    let c = targets.len();
    if c == 0 {
        return Some(Vec::new());
    }
    // Two columns per member: the block converges to the 2c roots nearest σ, and the
    // members are among them even when a neighbour is almost as near. The iteration
    // runs on state vectors u = [x; y] (y = λx for an eigenvector): the map below is
    // T = (A − σB)⁻¹B of the companion form, whose eigenvectors are [x; λx] with
    // eigenvalues 1/(λ − σ); on displacements alone there is no such operator.
    let width = (2 * c).min(n);
    let sigma = shifted.shift();
    let mut block: Vec<(Vec<Complex64>, Vec<Complex64>)> = Vec::with_capacity(width);
    for (k, x) in start.iter().take(width).enumerate() {
        let l = targets.get(k).copied().unwrap_or(sigma);
        block.push((x.clone(), x.iter().map(|v| v * l).collect()));
    }
    let mut seed = 0usize;
    while block.len() < width {
        let x = pseudo_random(n, seed);
        let y = x.iter().map(|v| v * sigma).collect();
        block.push((x, y));
        seed += 1;
    }
    let mut previous: Option<(Vec<Complex64>, f64)> = None;
    for _ in 0..MAX_SWEEPS {
        // [x; y] ← [x′; x + σx′] with P(σ)x′ = −(M y + (D + σM) x).
        for (x, y) in block.iter_mut() {
            let mut rhs = vec![Complex64::new(0.0, 0.0); n];
            let mut mx = vec![Complex64::new(0.0, 0.0); n];
            mats.pattern.mul_add(&mats.mass, y, &mut rhs);
            mats.pattern.mul_add(&mats.damping, x, &mut rhs);
            mats.pattern.mul_add(&mats.mass, x, &mut mx);
            for i in 0..n {
                rhs[i] = -(rhs[i] + mx[i] * sigma);
            }
            shifted.solve_in_place(&mut rhs);
            let new_y: Vec<Complex64> = x.iter().zip(&rhs).map(|(a, b)| a + b * sigma).collect();
            *x = rhs;
            *y = new_y;
        }
        // Columns that collapsed onto the others (the block holds more columns than the
        // cluster has roots near σ) are dropped; the space keeps what it holds.
        block = independent_states(&block);
        let displacements: Vec<Vec<Complex64>> = block.iter().map(|(x, _)| x.clone()).collect();
        let basis = independent_columns(&displacements);
        if basis.len() < c {
            return None;
        }
        let (values, vectors) = ritz(mats, &basis, targets, None)?;
        let worst = worst_unsettled_residual(mats, &values, &vectors);
        if let Some((p, previous_worst)) = &previous {
            if settled(p, &values, worst, *previous_worst, ROUND_OFF_RESIDUAL) {
                return Some(finish(mats, &basis, targets, values, vectors, split));
            }
        }
        previous = Some((values, worst));
    }
    None
}

/// The largest relative residual of the pairs, a pair exact to round-off for the
/// problem's own entries (componentwise residual at
/// [`super::verify::ROUND_OFF_COMPONENTWISE`]) counting as 0: on a long, finely meshed
/// shaft the low bending modes' relative residual cannot fall below ~1e-5 in double
/// precision (their elastic forces are differences of entries 1e8 times larger).
fn worst_unsettled_residual(
    mats: &SparseMatrices,
    values: &[Complex64],
    vectors: &[Vec<Complex64>],
) -> f64 {
    values
        .iter()
        .zip(vectors)
        .map(|(l, x)| {
            let (relative, componentwise) = super::verify::residuals(mats, *l, x);
            if componentwise <= super::verify::ROUND_OFF_COMPONENTWISE {
                0.0
            } else {
                relative
            }
        })
        .fold(0.0, f64::max)
}

/// Subspace sweeps of [`follow`] before giving up.
const MAX_CORRECTIONS: usize = 10;

/// The eigenpairs of a cluster that moved since `shifted` was factored (the
/// continuation's case): generalised Davidson on the quadratic problem. The space
/// starts from `start` (the members' predicted shapes) and grows by the corrections
/// t = P(σ)⁻¹ P(θ) x of each Ritz pair (θ, x); P(σ) from an earlier point only
/// preconditions, the Rayleigh–Ritz step on the current matrices decides, so the
/// result is the current problem's whatever σ is. Stops as [`resolve`] does; `None`
/// when it does not settle.
///
/// `floor` is the worst relative residual the dense solve left on these roots (at the
/// reference): an ill-conditioned cluster cannot be resolved better by anyone. When the
/// Ritz pairs of the start space are already within twice that floor and moved less
/// than [`ILL_CONDITIONED_TOLERANCE`] from `targets`, they are taken as they are: for
/// a near-defective cluster (the relaxation roots of c = k·1 s bearings) corrections
/// only stir its values within the ~1e-7 its conditioning allows.
pub(crate) fn follow(
    mats: &SparseMatrices,
    shifted: &dyn ShiftedSolve,
    targets: &[Complex64],
    start: &[Vec<Complex64>],
    split: Option<&[f64]>,
    floor: f64,
) -> Option<Vec<(Complex64, Vec<Complex64>)>> {
    let c = targets.len();
    if c == 0 {
        return Some(Vec::new());
    }
    let n = mats.n();
    let mut basis = independent_columns(start);
    let mut seed = 0usize;
    while basis.len() < c {
        basis.push(pseudo_random(n, seed));
        basis = independent_columns(&basis);
        seed += 1;
    }
    let mut previous: Option<(Vec<Complex64>, f64)> = None;
    for _iteration in 0..MAX_CORRECTIONS {
        let (values, vectors) = ritz(mats, &basis, targets, None)?;
        let (residuals, relative): (Vec<Vec<Complex64>>, Vec<f64>) = values
            .iter()
            .zip(&vectors)
            .map(|(l, x)| super::verify::residual_and_relative(mats, *l, x))
            .unzip();
        let worst = relative.iter().copied().fold(0.0, f64::max);
        let floor = (2.0 * floor).max(1e-13);
        if previous.is_none()
            && worst <= floor
            && relative_change(targets, &values) <= ILL_CONDITIONED_TOLERANCE
        {
            return Some(finish(mats, &basis, targets, values, vectors, split));
        }
        if let Some((p, previous_worst)) = &previous {
            // At the dense solve's own floor, a cluster whose values stopped moving by
            // more than its conditioning allows is as resolved as any solver has it.
            let at_floor =
                worst <= floor && relative_change(p, &values) <= ILL_CONDITIONED_TOLERANCE;
            if at_floor || settled(p, &values, worst, *previous_worst, floor) {
                return Some(finish(mats, &basis, targets, values, vectors, split));
            }
        }
        previous = Some((values, worst));
        // Restart from the Ritz vectors when the space has grown large.
        let mut grown = if basis.len() + c > 4 * c + 4 {
            vectors.clone()
        } else {
            basis.clone()
        };
        for mut r in residuals {
            shifted.solve_in_place(&mut r);
            grown.push(r);
        }
        basis = independent_columns(&grown);
        if basis.len() < c {
            return None;
        }
    }
    None
}

/// P(σ) for a real σ, factored in real arithmetic: the preconditioner of
/// [`follow_real`].
pub(crate) struct RealShifted {
    lu: faer::linalg::solvers::PartialPivLu<f64>,
}

impl RealShifted {
    pub fn new(mats: &Matrices, sigma: f64) -> Self {
        let n = mats.mass.nrows();
        let a = Mat::<f64>::from_fn(n, n, |i, j| {
            sigma * sigma * mats.mass[(i, j)]
                + sigma * mats.damping[(i, j)]
                + mats.stiffness[(i, j)]
        });
        Self {
            lu: a.partial_piv_lu(),
        }
    }

    /// Columns of `x` ← P(σ)⁻¹ columns.
    fn solve_in_place(&self, x: &mut Mat<f64>) {
        use faer::linalg::solvers::SolveCore;
        self.lu.solve_in_place_with_conj(faer::Conj::No, x.as_mut());
    }
}

/// A real shift next to a cluster of real-class roots centred at `centre`, beyond
/// its spread (on the side away from zero, so P(σ) stays regular near rigid bodies).
pub(crate) fn real_shift_near(centre: Complex64, spread: f64) -> f64 {
    let offset = (4.0 * spread).max(1e-7) * centre.norm().max(1.0);
    centre.re - offset * centre.re.signum()
}

/// [`follow`] for a cluster of real-class roots (overdamped, |Im λ| ≤ 1e-2 |λ|) of a
/// small model: the same generalised Davidson in real arithmetic on the dense
/// matrices. The space is real — the real and imaginary parts of the shapes and the
/// corrections — so the projected problem is real and its Ritz values come in exact
/// conjugate pairs: a pair of real roots that coalesces into a critically damped
/// mode and splits into a complex pair (a Newton iteration started on the real axis
/// stays there) is followed through the coalescence.
///
/// `unresolvable` marks a cluster whose members no solver tells apart (spread below
/// [`UNRESOLVABLE_SPREAD`] at the reference: the 8–9 equal relaxation roots of
/// c = k·1 s bearings): its first Ritz pairs are taken when their backward errors are
/// within twice the dense solve's `floor`, since corrections only stir the members
/// within that spread.
pub(crate) fn follow_real(
    mats: &Matrices,
    shifted: &RealShifted,
    targets: &[Complex64],
    start: &[Vec<Complex64>],
    floor: f64,
    unresolvable: bool,
) -> Option<Vec<(Complex64, Vec<Complex64>)>> {
    let c = targets.len();
    if c == 0 {
        return Some(Vec::new());
    }
    let n = mats.mass.nrows();
    let floor = (2.0 * floor).max(1e-13);
    // An unresolvable cluster that has not moved: the members as they are still have
    // the residual the dense solve left on them (the relaxation roots move by
    // ~1e-7 over the whole speed range, inside their own spread).
    if unresolvable
        && start.len() >= c
        && targets
            .iter()
            .zip(start)
            .all(|(l, x)| dense_residual(mats, *l, x).1 <= floor)
    {
        return Some(targets.iter().copied().zip(start.iter().cloned()).collect());
    }
    let mut columns: Vec<Vec<f64>> = Vec::with_capacity(2 * c);
    for x in start {
        columns.push(x.iter().map(|v| v.re).collect());
        columns.push(x.iter().map(|v| v.im).collect());
    }
    let mut basis = independent_real(&columns);
    if basis.ncols() < c {
        return None;
    }
    let mut previous: Option<(Vec<Complex64>, f64)> = None;
    for _ in 0..MAX_CORRECTIONS {
        let (values, vectors) = ritz_real(mats, &basis, targets)?;
        let (residuals, relative): (Vec<Vec<Complex64>>, Vec<f64>) = values
            .iter()
            .zip(&vectors)
            .map(|(l, x)| dense_residual(mats, *l, x))
            .unzip();
        let worst = relative.iter().copied().fold(0.0, f64::max);
        let accept = match &previous {
            None => unresolvable && worst <= floor,
            Some((p, previous_worst)) => settled(p, &values, worst, *previous_worst, floor),
        };
        if accept {
            return Some(values.into_iter().zip(vectors).collect());
        }
        previous = Some((values, worst));
        // Corrections: real and imaginary parts of P(σ)⁻¹ r, one solve for the block.
        let mut t = Mat::<f64>::from_fn(n, 2 * residuals.len(), |i, k| {
            let v = residuals[k / 2][i];
            if k % 2 == 0 {
                v.re
            } else {
                v.im
            }
        });
        shifted.solve_in_place(&mut t);
        // Restart from the Ritz vectors when the space has grown large.
        let mut grown: Vec<Vec<f64>> = Vec::new();
        if basis.ncols() + 2 * c > 4 * c + 4 {
            for x in &vectors {
                grown.push(x.iter().map(|v| v.re).collect());
                grown.push(x.iter().map(|v| v.im).collect());
            }
        } else {
            for j in 0..basis.ncols() {
                grown.push(basis.col(j).iter().copied().collect());
            }
        }
        for k in 0..t.ncols() {
            grown.push(t.col(k).iter().copied().collect());
        }
        basis = independent_real(&grown);
        if basis.ncols() < c {
            return None;
        }
    }
    None
}

fn l2(v: &[Complex64]) -> f64 {
    v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt()
}

/// P(λ)x on dense matrices, by real products of the real and imaginary parts, and the
/// relative residual of (λ, x) ([`super::verify`]).
fn dense_residual(mats: &Matrices, lambda: Complex64, x: &[Complex64]) -> (Vec<Complex64>, f64) {
    let n = x.len();
    let parts = Mat::<f64>::from_fn(n, 2, |i, k| if k == 0 { x[i].re } else { x[i].im });
    let product = |a: &Mat<f64>| {
        let mut out = Mat::<f64>::zeros(n, 2);
        matmul(out.as_mut(), Accum::Replace, a, &parts, 1.0, Par::Seq);
        (0..n)
            .map(|i| Complex64::new(out[(i, 0)], out[(i, 1)]))
            .collect::<Vec<_>>()
    };
    let (mx, dx, kx) = (
        product(&mats.mass),
        product(&mats.damping),
        product(&mats.stiffness),
    );
    let l2 = lambda * lambda;
    let r = (0..n)
        .map(|i| l2 * mx[i] + lambda * dx[i] + kx[i])
        .collect();
    (
        r,
        super::verify::relative_residual_of(lambda, &mx, &dx, &kx),
    )
}

/// Rayleigh–Ritz of the quadratic problem on the real orthonormal `basis` (n × p):
/// the Ritz pairs nearest `targets`, one each, shapes of unit 2-norm.
fn ritz_real(
    mats: &Matrices,
    basis: &Mat<f64>,
    targets: &[Complex64],
) -> Option<(Vec<Complex64>, Vec<Vec<Complex64>>)> {
    let (n, p) = (basis.nrows(), basis.ncols());
    let project = |a: &Mat<f64>| {
        let mut ab = Mat::<f64>::zeros(n, p);
        matmul(ab.as_mut(), Accum::Replace, a, basis, 1.0, Par::Seq);
        let mut out = Mat::<f64>::zeros(p, p);
        matmul(
            out.as_mut(),
            Accum::Replace,
            basis.transpose(),
            &ab,
            1.0,
            Par::Seq,
        );
        out
    };
    let (mr, dr, kr) = (
        project(&mats.mass),
        project(&mats.damping),
        project(&mats.stiffness),
    );
    let lu = mr.partial_piv_lu();
    let mk = lu.solve(&kr);
    let md = lu.solve(&dr);
    let mut a = Mat::<f64>::zeros(2 * p, 2 * p);
    for i in 0..p {
        a[(i, p + i)] = 1.0;
        for j in 0..p {
            a[(p + i, j)] = -mk[(i, j)];
            a[(p + i, p + j)] = -md[(i, j)];
        }
    }
    if !a.as_ref().is_all_finite() {
        return None;
    }
    let (s, u) = super::kernel::real_eigen(&a, Par::Seq).ok()?;
    let mut used = vec![false; 2 * p];
    let mut values = Vec::with_capacity(targets.len());
    let mut vectors = Vec::with_capacity(targets.len());
    for t in targets {
        let k = (0..2 * p)
            .filter(|&k| !used[k])
            .min_by(|&a, &b| (s[a] - t).norm().total_cmp(&(s[b] - t).norm()))?;
        used[k] = true;
        let mut x = vec![Complex64::new(0.0, 0.0); n];
        for r in 0..p {
            let y = u[(r, k)];
            for (i, xi) in x.iter_mut().enumerate() {
                *xi += y * basis[(i, r)];
            }
        }
        let norm = l2(&x);
        if !(norm > 0.0 && norm.is_finite()) {
            return None;
        }
        x.iter_mut().for_each(|v| *v /= norm);
        values.push(s[k]);
        vectors.push(x);
    }
    Some((values, vectors))
}

/// Orthonormal real columns (n × p) spanning `columns`, dependent ones left out.
fn independent_real(columns: &[Vec<f64>]) -> Mat<f64> {
    let mut out: Vec<Vec<f64>> = Vec::with_capacity(columns.len());
    for v in columns {
        let mut w = v.clone();
        let before = w.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !(before > 0.0 && before.is_finite()) {
            continue;
        }
        for _ in 0..2 {
            for q in &out {
                let h: f64 = q.iter().zip(&w).map(|(a, b)| a * b).sum();
                w.iter_mut().zip(q).for_each(|(x, y)| *x -= h * y);
            }
        }
        let after = w.iter().map(|x| x * x).sum::<f64>().sqrt();
        if after > 1e-10 * before {
            w.iter_mut().for_each(|x| *x /= after);
            out.push(w);
        }
    }
    let n = columns.first().map_or(0, Vec::len);
    Mat::<f64>::from_fn(n, out.len(), |i, j| out[j][i])
}

/// Largest model (DOF) whose cluster spaces [`resolve_by_svd`] finds: its SVD costs
/// O(n³) (~2 ms at 72 DOF).
pub const SVD_MAX_DOF: usize = 400;

/// The eigenpairs of a cluster of roots within ~1e-8 of each other (an isotropic rotor
/// at standstill): the space they span is the null space of P(λ̄) at their mean, read
/// off the SVD as the right singular vectors of the `targets.len()` smallest singular
/// values — accurate to round-off, where the dense eigenvectors of a (numerically)
/// repeated root are not (one of a pair may come back with a 1e-2 residual) and an
/// inverse iteration stalls at the conditioning of its shift. The pairs are then the
/// Ritz pairs on that space, split along speed when exactly degenerate ([`finish`]).
pub(crate) fn resolve_by_svd(
    mats: &SparseMatrices,
    targets: &[Complex64],
    split: Option<&[f64]>,
) -> Option<Vec<(Complex64, Vec<Complex64>)>> {
    let (n, c) = (mats.n(), targets.len());
    if c == 0 || c > n || n > SVD_MAX_DOF {
        return None;
    }
    let mean = targets.iter().sum::<Complex64>() / c as f64;
    let svd = shifted_dense(mats, mean).svd().ok()?;
    let v = svd.V();
    let basis: Vec<Vec<Complex64>> = (n - c..n)
        .map(|j| (0..n).map(|i| v[(i, j)]).collect())
        .collect();
    let (values, vectors) = ritz(mats, &basis, targets, None)?;
    Some(finish(mats, &basis, targets, values, vectors, split))
}

/// Orthonormal state columns spanning `block` (Gram–Schmidt, twice, in the 2n-space),
/// leaving out each column whose part outside the earlier ones is below 1e-10 of it.
fn independent_states(
    block: &[(Vec<Complex64>, Vec<Complex64>)],
) -> Vec<(Vec<Complex64>, Vec<Complex64>)> {
    let stacked: Vec<Vec<Complex64>> = block
        .iter()
        .map(|(x, y)| x.iter().chain(y.iter()).copied().collect())
        .collect();
    let n = block.first().map_or(0, |(x, _)| x.len());
    independent_columns(&stacked)
        .into_iter()
        .map(|u| (u[..n].to_vec(), u[n..].to_vec()))
        .collect()
}

/// Relative residual below which an oscillating cluster member is a root as far as
/// round-off lets the subspace tell.
const ROUND_OFF_RESIDUAL: f64 = 1e-9;
/// A member of an ill-conditioned (near-defective) cluster moves between sweeps by up
/// to this much relative while its backward error sits at round-off: its value is
/// then known to this accuracy and no better, in any solver (the 8–9 equal relaxation
/// roots of the rig spread by ~1e-7 in the dense solve too).
const ILL_CONDITIONED_TOLERANCE: f64 = 5e-7;

/// True when a sweep has settled the cluster: every value moved less than
/// [`VALUE_TOLERANCE`] with relative residuals at the fast paths' convergence, or —
/// an ill-conditioned cluster, whose values wander under round-off — every value moved
/// less than [`ILL_CONDITIONED_TOLERANCE`], the worst relative residual is at round-off
/// and stopped falling (it fell by less than half in the last sweep: a cluster still
/// converging keeps going).
fn settled(
    previous: &[Complex64],
    values: &[Complex64],
    worst: f64,
    previous_worst: f64,
    round_off: f64,
) -> bool {
    let change = relative_change(previous, values);
    if change <= VALUE_TOLERANCE && worst <= super::verify::CONVERGED_RESIDUAL {
        return true;
    }
    // Every member exact to round-off componentwise (worst counted 0): the values are
    // as good as the problem's conditioning lets any solver make them.
    if worst == 0.0 && change <= ILL_CONDITIONED_TOLERANCE {
        return true;
    }
    change <= ILL_CONDITIONED_TOLERANCE
        && worst <= round_off.max(ROUND_OFF_RESIDUAL)
        && worst > 0.5 * previous_worst
}

/// A real cluster whose members spread less than this (relative) at the reference is
/// not resolved member by member (see [`follow_real`]).
pub(crate) const UNRESOLVABLE_SPREAD: f64 = 1e-4;

/// Largest |a − b| over the pairs, relative to the largest |b|.
fn relative_change(a: &[Complex64], b: &[Complex64]) -> f64 {
    let scale = b.iter().map(|v| v.norm()).fold(f64::MIN_POSITIVE, f64::max);
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).norm() / scale)
        .fold(0.0, f64::max)
}

/// The chosen Ritz pairs, with an exactly degenerate cluster given the split basis.
fn finish(
    mats: &SparseMatrices,
    basis: &[Vec<Complex64>],
    targets: &[Complex64],
    values: Vec<Complex64>,
    vectors: Vec<Vec<Complex64>>,
    split: Option<&[f64]>,
) -> Vec<(Complex64, Vec<Complex64>)> {
    let centre = values.iter().sum::<Complex64>() / values.len() as f64;
    let degenerate = values.len() > 1
        && values
            .iter()
            .all(|v| (v - centre).norm() <= DEGENERATE_RELATIVE * centre.norm());
    if !degenerate {
        return values.into_iter().zip(vectors).collect();
    }
    // Perturb D along ∂D/∂Ω by a relative 1e-6 of the inertia term: the split of the
    // eigenvalues is first order in it, the eigenvectors' limit is what is wanted.
    let split_vectors = split.and_then(|g| {
        let g_norm = mats.pattern.norm_1(g);
        if g_norm == 0.0 {
            return None;
        }
        let m_norm = mats.pattern.norm_1(&mats.mass);
        let epsilon = 1e-6 * centre.norm() * m_norm / g_norm;
        ritz(mats, basis, targets, Some((g, epsilon))).map(|(_, v)| v)
    });
    // The perturbed problem's vectors are eigenvectors of the perturbed problem only;
    // their projections on the eigenspace (spanned by the unperturbed Ritz vectors)
    // are eigenvectors of this one, split the way speed splits them.
    let Some(space) = orthonormal(&vectors) else {
        return values.into_iter().zip(vectors).collect();
    };
    let chosen: Vec<Vec<Complex64>> = match split_vectors {
        Some(split) => split
            .iter()
            .map(|s| {
                let mut p = vec![Complex64::new(0.0, 0.0); s.len()];
                for q in &space {
                    let h: Complex64 = q.iter().zip(s).map(|(a, b)| a.conj() * b).sum();
                    p.iter_mut().zip(q).for_each(|(x, y)| *x += h * y);
                }
                p
            })
            .collect(),
        None => space.clone(),
    };
    let orthonormal_shapes = orthonormal(&chosen).unwrap_or(space);
    values.into_iter().zip(orthonormal_shapes).collect()
}

/// Rayleigh–Ritz on `basis` (orthonormal columns): the Ritz pairs nearest `targets`,
/// one per target, distinct; `perturb` adds ε·G to D.
fn ritz(
    mats: &SparseMatrices,
    basis: &[Vec<Complex64>],
    targets: &[Complex64],
    perturb: Option<(&[f64], f64)>,
) -> Option<(Vec<Complex64>, Vec<Vec<Complex64>>)> {
    let n = mats.n();
    let p = basis.len();
    let project = |values: &[f64]| -> Mat<c64> {
        let av: Vec<Vec<Complex64>> = basis
            .iter()
            .map(|v| {
                let mut y = vec![Complex64::new(0.0, 0.0); n];
                mats.pattern.mul_add(values, v, &mut y);
                y
            })
            .collect();
        Mat::<c64>::from_fn(p, p, |r, c| {
            basis[r]
                .iter()
                .zip(&av[c])
                .map(|(a, b)| a.conj() * b)
                .sum::<Complex64>()
        })
    };
    let mr = project(&mats.mass);
    let mut dr = project(&mats.damping);
    if let Some((g, epsilon)) = perturb {
        let gr = project(g);
        dr = &dr + faer::Scale(c64::new(epsilon, 0.0)) * &gr;
    }
    let kr = project(&mats.stiffness);
    // Companion form of the p×p problem: [[0, I], [−Mr⁻¹Kr, −Mr⁻¹Dr]].
    let lu = mr.partial_piv_lu();
    let mk = lu.solve(&kr);
    let md = lu.solve(&dr);
    let mut a = Mat::<c64>::zeros(2 * p, 2 * p);
    for i in 0..p {
        a[(i, p + i)] = c64::new(1.0, 0.0);
        for j in 0..p {
            a[(p + i, j)] = -mk[(i, j)];
            a[(p + i, p + j)] = -md[(i, j)];
        }
    }
    if !a.as_ref().is_all_finite() {
        return None;
    }
    let evd = a.eigen().ok()?;
    let s = evd.S();
    let u = evd.U();
    // Greedy matching: each target takes the nearest unused Ritz value.
    let mut used = vec![false; 2 * p];
    let mut values = Vec::with_capacity(targets.len());
    let mut vectors = Vec::with_capacity(targets.len());
    for t in targets {
        let k = (0..2 * p)
            .filter(|&k| !used[k])
            .min_by(|&a, &b| (s[a] - t).norm().total_cmp(&(s[b] - t).norm()))?;
        used[k] = true;
        let mut x = vec![Complex64::new(0.0, 0.0); n];
        for (r, v) in basis.iter().enumerate() {
            let y = u[(r, k)];
            for i in 0..n {
                x[i] += v[i] * y;
            }
        }
        let norm = x.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt();
        if !(norm > 0.0 && norm.is_finite()) {
            return None;
        }
        x.iter_mut().for_each(|v| *v /= norm);
        values.push(s[k]);
        vectors.push(x);
    }
    Some((values, vectors))
}

/// Orthonormal columns spanning `block` (Gram–Schmidt, twice), leaving out each column
/// whose part outside the earlier ones is below 1e-10 of its norm.
fn independent_columns(block: &[Vec<Complex64>]) -> Vec<Vec<Complex64>> {
    let mut out: Vec<Vec<Complex64>> = Vec::with_capacity(block.len());
    for v in block {
        let mut w = v.clone();
        let before = w.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
        if !(before > 0.0 && before.is_finite()) {
            continue;
        }
        for _ in 0..2 {
            for q in &out {
                let h: Complex64 = q.iter().zip(&w).map(|(a, b)| a.conj() * b).sum();
                w.iter_mut().zip(q).for_each(|(x, y)| *x -= h * y);
            }
        }
        let after = w.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
        if after > 1e-10 * before {
            w.iter_mut().for_each(|x| *x /= after);
            out.push(w);
        }
    }
    out
}

/// Orthonormal columns spanning `block` (modified Gram–Schmidt, twice); `None` when
/// the block is numerically rank deficient.
pub(crate) fn orthonormal(block: &[Vec<Complex64>]) -> Option<Vec<Vec<Complex64>>> {
    let mut out: Vec<Vec<Complex64>> = Vec::with_capacity(block.len());
    for v in block {
        let mut w = v.clone();
        let before = w.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
        if !(before > 0.0 && before.is_finite()) {
            return None;
        }
        for _ in 0..2 {
            for q in &out {
                let h: Complex64 = q.iter().zip(&w).map(|(a, b)| a.conj() * b).sum();
                w.iter_mut().zip(q).for_each(|(x, y)| *x -= h * y);
            }
        }
        let after = w.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
        if after <= 1e-10 * before {
            return None;
        }
        w.iter_mut().for_each(|x| *x /= after);
        out.push(w);
    }
    Some(out)
}

/// A fixed, non-special complex vector: results stay deterministic.
fn pseudo_random(n: usize, seed: usize) -> Vec<Complex64> {
    (0..n)
        .map(|i| {
            let a = ((i + 1) * 7919 + seed * 104_729) % 997;
            let b = ((i + 3) * 6151 + seed * 15_485_863) % 991;
            Complex64::new(1.0 + a as f64 / 997.0, b as f64 / 991.0 - 0.5)
        })
        .collect()
}

/// Oscillating roots closer than this (relative) are examined as one cluster by the
/// dense solve: faer's eigenvectors of roots that close carry errors of order
/// ε/separation, and exactly degenerate ones come back in no particular basis. The
/// same bound as the verification's, so what the check calls one root is what the
/// dense solve resolves as one.
pub(crate) const DENSE_CLUSTER_RELATIVE: f64 = super::verify::REPEATED_ROOT_RELATIVE;

/// Finds the eigenpairs of one cluster: (its values, their centre, their relative
/// spread, the shapes it has now) → the pairs, or `None` when it does not settle.
pub(crate) type ClusterResolver<'a> = dyn Fn(&[Complex64], Complex64, f64, &[Vec<Complex64>]) -> Option<Vec<(Complex64, Vec<Complex64>)>>
    + 'a;

/// Replaces the shapes of each degenerate or same-shaped cluster of oscillating modes
/// (and, with `inaccurate_too`, of each cluster with a member failing its residual
/// check: annotated modes only) by the eigenpairs `resolve` finds for it (kept as they
/// are when it does not settle: the verification then reports them). Returns how many
/// modes it replaced (a replaced mode carries no residuals until annotated again).
pub(crate) fn split_degenerate_clusters(
    system: &System,
    space: &impl ModeSpace,
    spin_signs: &[f64],
    modes: &mut [Mode],
    resolve: &ClusterResolver<'_>,
    inaccurate_too: bool,
) -> usize {
    let mut replaced = 0;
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
        if spread > DEGENERATE_RELATIVE && !same_shape && !inaccurate {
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
            replaced += 1;
        }
    }
    replaced
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::{SparseMatrices, SparsePattern};
    use std::sync::Arc;

    /// Uncoupled undamped oscillators of stiffness `k` (M = I, D = 0, dense pattern),
    /// and a gyroscopic coupling of the first two.
    fn diagonal(k: &[f64], g: Option<f64>) -> (SparseMatrices, Vec<f64>) {
        let n = k.len();
        let pattern = SparsePattern {
            n,
            node_dof_count: n,
            col_ptr: (0..=n).map(|j| j * n).collect(),
            row_idx: (0..n).flat_map(|_| 0..n).collect(),
        };
        let at = |i: usize, j: usize| j * n + i;
        let mut mass = vec![0.0; n * n];
        let mut stiffness = vec![0.0; n * n];
        let damping = vec![0.0; n * n];
        let mut gyro = vec![0.0; n * n];
        for i in 0..n {
            mass[at(i, i)] = 1.0;
            stiffness[at(i, i)] = k[i];
        }
        if let Some(g) = g {
            gyro[at(0, 1)] = g;
            gyro[at(1, 0)] = -g;
        }
        (
            SparseMatrices {
                pattern: Arc::new(pattern),
                mass,
                damping,
                stiffness,
            },
            gyro,
        )
    }

    #[test]
    fn a_double_root_gets_two_orthonormal_shapes_split_by_the_gyroscopic_direction() {
        let (mats, gyro) = diagonal(&[1.0, 1.0, 4.0, 9.0, 16.0, 25.0], Some(1.0));
        let lambda = Complex64::new(0.0, 1.0);
        let shifted = DenseShifted::new(&mats, shift_near(lambda, 0.0));
        let pairs =
            resolve(&mats, &shifted, &[lambda, lambda], &[], Some(&gyro)).expect("resolves");
        assert_eq!(pairs.len(), 2);
        for (l, _) in &pairs {
            assert!((l - lambda).norm() < 1e-12, "{l}");
        }
        let (a, b) = (&pairs[0].1, &pairs[1].1);
        let dot: Complex64 = a.iter().zip(b).map(|(x, y)| x.conj() * y).sum();
        assert!(dot.norm() < 1e-12, "not orthogonal: {dot}");
        // The split basis is the circular pair x ± iy: |x| = |y| in both shapes and
        // nothing in the other two DOFs.
        for s in [a, b] {
            assert!((s[0].norm() - s[1].norm()).abs() < 1e-9, "{s:?}");
            assert!(s[2..].iter().all(|v| v.norm() < 1e-9), "{s:?}");
        }
    }

    #[test]
    fn a_near_double_root_is_resolved_to_its_own_eigenpairs() {
        let (mats, _) = diagonal(&[1.0, 1.0 + 1e-6, 4.0, 9.0, 16.0, 25.0], None);
        let l1 = Complex64::new(0.0, 1.0);
        let l2 = Complex64::new(0.0, (1.0f64 + 1e-6).sqrt());
        let shifted = DenseShifted::new(&mats, shift_near(l1, 1e-6));
        let pairs = resolve(&mats, &shifted, &[l1, l2], &[], None).expect("resolves");
        assert!((pairs[0].0 - l1).norm() < 1e-12, "{}", pairs[0].0);
        assert!((pairs[1].0 - l2).norm() < 1e-12, "{}", pairs[1].0);
        // Each shape is the unit vector of its own DOF.
        assert!(pairs[0].1[0].norm() > 1.0 - 1e-9);
        assert!(pairs[1].1[1].norm() > 1.0 - 1e-9);
    }
}

//! Fast path for the lowest modes: shift-and-invert Arnoldi on the companion
//! form of the quadratic eigenproblem, in real arithmetic.
//!
//! A u = λ B u with A = [[0, I], [−K, −D]], B = [[I, 0], [0, M]], u = [q; λq]. For a
//! real shift σ the operator T = (A − σB)⁻¹B needs one LU of the n×n matrix
//! P(σ) = K + σD + σ²M per operating point: T[v₁; v₂] = [x₁; v₁ + σx₁] with
//! P(σ) x₁ = −(M v₂ + (D + σM) v₁). T's dominant eigenvalues θ = 1/(λ − σ) are the
//! roots nearest σ, so a Krylov space of modest size holds the lowest modes.
//! Results are checked, not trusted: a Ritz pair counts only when its Arnoldi
//! residual is small, the set is complete up to the radius the converged pairs
//! cover, and when fewer than the requested modes are certain the Krylov space
//! grows — up to the full dimension, where the answer is the dense one's.
//!
//! Nothing here is n×n dense: the matrices are assembled sparse
//! ([`System::sparse_matrices`]), P(σ) is factored by faer's sparse LU, products
//! with M and D are sparse, the Krylov basis is one 2n × m block orthogonalised
//! with matrix–vector products, and the per-mode work is O(nnz) (`modal::sparse`).

use super::cluster;
use super::cluster::split_degenerate_clusters;
use super::kernel::{
    describe, modes_from_roots_in, normalised, spin_signs, zero_root_threshold, ModalError,
    ModalOptions, ModeSpace, RootClass,
};
use super::sparse::{Factor, SparseSpace};
use super::verify;
use super::{ModalResult, Mode};
use crate::fem::{Matrices, OperatingPoint, SparseMatrices, System};
use faer::linalg::matmul::matmul;
use faer::{Accum, Col, Mat, Par};
use num_complex::Complex64;

/// Shift of the inverted operator, rad/s. Above zero so the free rigid-body roots
/// (λ = 0) stay apart from it; low enough that the lowest roots are the nearest.
const SHIFT_RAD_S: f64 = 2.0 * std::f64::consts::PI * 20.0;
/// Weight γ of the displacement half of the Krylov vectors, rad/s: the shift itself.
///
/// In the plain coordinates [q; λq] a mode's velocity half outweighs its displacement
/// half |λ| to one, so a Ritz pair accurate to 1e-12 of ‖u‖ carried displacement errors
/// (neighbouring modes mixed in) that the relative residual of P(λ)φ saw as ~1e-7 on a
/// 300-DOF shaft: 4 of its lowest 14 modes failed their check and took a Newton polish
/// (a complex LU each), and the 20 m line shaft's lowest modes needed one step of
/// iterative refinement in every solve. Weighted by γ the two halves of a mode balance
/// at |λ| = γ; the error of the displacement half grows as |λ|/γ + γ/|λ| away from it
/// (the velocity half's round-off, γ/|λ| larger, enters the next solve through M). The
/// shift is placed where the lowest modes are (they are the roots nearest it), so it
/// balances them. Measured on the lowest 14 modes at 3000 rpm (worst relative
/// residual, plain → balanced): the ROSS comparison's single rotor 4e-7 → 2e-10 (4
/// polished → none), its spur pair → 2.5e-10, the 42-node rig → 1.6e-10. The Ritz
/// values are those of a similar operator; only the inner product that orthogonalises
/// the basis changes.
const BALANCE_RAD_S: f64 = SHIFT_RAD_S;
/// A Ritz pair is accurate when its residual ‖T̃ y − θ y‖ ≤ this × |θ| in the balanced
/// coordinates: its displacement part then meets the relative residual check of
/// [`verify`] with a margin (measured: worst 2.3e-8 against 2e-7, the spur pair's 14th
/// mode; the others ~1e-10) and its eigenvalue the 1e-6 the fast path promises against
/// the dense solve (the envelope tests hold it); what does not is polished below. Tighter (1e-12) only grew the Krylov space for the
/// highest wanted mode: 16 columns and a second Hessenberg eigen-solution on the spur
/// pair.
const ACCURATE_RESIDUAL: f64 = 1e-10;
/// A Ritz pair is located (it exists, near this value) below this residual. Roots in
/// near-defective clusters (the equal relaxation roots of c = k·1 s bearings) stall
/// between the two, as inaccurate in the dense solver; they are reported when located.
const LOCATED_RESIDUAL: f64 = 1e-6;
/// Located real or zero roots closer than this (relative) to another located root form
/// a cluster.
const CLUSTER_RELATIVE: f64 = 1e-3;
/// Rows of the Krylov basis a Gram–Schmidt block holds (≤ 96 columns × 512 rows × 8 B
/// = 393 KB: in a core's L2 between the two products that share it).
const GRAM_SCHMIDT_ROWS: usize = 512;

/// The lowest `options.mode_count` modes (default 30) by the shift-invert Arnoldi path.
pub fn solve_lowest(
    system: &System,
    op: &OperatingPoint,
    options: &ModalOptions,
) -> Result<ModalResult, ModalError> {
    let wanted = options.mode_count.unwrap_or(30);
    let spin = spin_signs(system, op);
    Ok(ModalResult::checked(
        op.speed_rpm,
        op.load_nm,
        system.dof_count(),
        solve_sparse_lowest(system, system.sparse_matrices(op), &spin, wanted)?,
    ))
}

/// The lowest `wanted` modes of given dense matrices (taken to their nonzero pattern).
pub fn solve_matrices_lowest(
    system: &System,
    mats: &Matrices,
    spin_signs: &[f64],
    wanted: usize,
) -> Result<Vec<Mode>, ModalError> {
    solve_sparse_lowest(
        system,
        mats.to_sparse(system.model().node_dof_count()),
        spin_signs,
        wanted,
    )
}

/// The lowest `wanted` modes of given sparse matrices.
pub fn solve_sparse_lowest(
    system: &System,
    mats: SparseMatrices,
    spin_signs: &[f64],
    wanted: usize,
) -> Result<Vec<Mode>, ModalError> {
    solve_sparse_covering(system, mats, spin_signs, wanted, |_| true, |_| None)
}

/// The lowest modes at `op`: at least `wanted`, and more (the same Krylov space,
/// grown) until `enough` accepts them or there are no more modes, e.g. until they
/// reach past a frequency band. Each answer `enough` sees is a complete lowest set.
/// `estimate` of an answer that is not enough may say how many modes would be (e.g.
/// from how far its highest mode is from the band's top); the space is then grown to
/// that (up to twice as many) rather than by half again each time, each step costing one more
/// Hessenberg eigen-solution of the grown space.
/// The modes carry their residuals ([`verify::annotate`] on the sparse matrices at `op`).
pub fn solve_lowest_covering(
    system: &System,
    op: &OperatingPoint,
    wanted: usize,
    enough: impl Fn(&[Mode]) -> bool,
    estimate: impl Fn(&[Mode]) -> Option<usize>,
) -> Result<Vec<Mode>, ModalError> {
    let spin = spin_signs(system, op);
    solve_sparse_covering(
        system,
        system.sparse_matrices(op),
        &spin,
        wanted,
        enough,
        estimate,
    )
}

fn solve_sparse_covering(
    system: &System,
    mats: SparseMatrices,
    spin_signs: &[f64],
    mut wanted: usize,
    enough: impl Fn(&[Mode]) -> bool,
    estimate: impl Fn(&[Mode]) -> Option<usize>,
) -> Result<Vec<Mode>, ModalError> {
    let space = SparseSpace::new(mats)?;
    let n = space.n();
    // Each mode is one conjugate pair (or one real root): room for both, and as much
    // again for the Ritz values to settle (with 2× + 20 the rotor models needed a
    // second pass, whose extra Hessenberg eigen-solution cost more than the columns);
    // the space then grows in small steps, keeping what it has.
    let mut target = (3 * wanted + 20).min(2 * n);
    // Room for four growth steps beyond the first target before the basis is copied
    // (at 12,006 DOF a copy is 12–24 MB moved and as much freshly faulted in).
    let mut krylov = Krylov::new(&space, SHIFT_RAD_S, target + 17)?;
    loop {
        krylov.extend_to(target);
        if let Some(roots) = krylov.roots(wanted)? {
            let mut modes = modes_from_roots_in(
                system,
                &space,
                spin_signs,
                roots.into_iter(),
                &ModalOptions::default(),
            )?;
            // Polished before the cut: a degenerate pair at the edge is split as a pair.
            polish_inaccurate(system, &space, spin_signs, &mut modes)?;
            modes.truncate(wanted);
            for (i, m) in modes.iter_mut().enumerate() {
                m.index = i;
            }
            if modes.len() < wanted || enough(&modes) {
                return Ok(modes);
            }
            // Not far enough: as many as the estimate says, else half as many again, in
            // a space grown to match.
            // At most doubled: the spectrum's density far above the modes found is a
            // guess (the lowest modes of a geared rig crowd below its first mesh modes).
            wanted = estimate(&modes)
                .unwrap_or(wanted + wanted / 2 + 4)
                .clamp(wanted + 4, 2 * wanted + 4);
            target = target.max(3 * wanted + 20).min(2 * n);
            continue;
        }
        if krylov.exhausted() {
            return Err(ModalError::NoConvergence);
        }
        // Four columns a step: the 12,006-DOF shaft's 20 modes settle at 84–92 columns,
        // and steps of 16 built up to 12 columns more than needed (≈ 4 ms each there)
        // to save a Hessenberg eigen-solution of ≈ 90 columns (1–3 ms).
        target = (target + 4).min(2 * n);
    }
}

/// Newton steps of a polish before it gives up.
const POLISH_STEPS: usize = 4;
/// Oscillating roots closer than this (relative) are left to the cluster handling: their
/// eigenvectors are not determined one by one.
const POLISH_CROWDED: f64 = 1e-8;

/// Refines every elastic mode that would fail its check ([`verify::allowed_residual`],
/// componentwise residual above round-off) to [`verify::CONVERGED_RESIDUAL`]
/// by Newton's method on [P(λ)φ; cᴴφ − 1] = 0 (one complex sparse LU of P(λ) a step, on
/// the shared symbolic analysis). The Ritz pairs of a long, finely meshed shaft come
/// out of the Krylov space at relative residuals up to ~1e-6 however far it converged
/// (the torsional and axial modes most: their stiffness entries are the largest), the
/// accuracy of the operator's solves; one or two Newton steps take them to round-off.
/// A refinement that moved the root by more than 1e-6 (it went elsewhere) is dropped.
fn polish_inaccurate(
    system: &System,
    space: &SparseSpace,
    spin_signs: &[f64],
    modes: &mut [Mode],
) -> Result<(), ModalError> {
    verify::annotate(&space.mats, modes);
    // Clusters first: a Krylov space holds a degenerate pair (an isotropic rotor at
    // standstill) only as round-off lets it in, and Newton cannot tell its members
    // apart; block inverse iteration on the pair's space can.
    let split = system.gyroscopic_direction();
    let resolve_sparse = |values: &[Complex64], centre, spread, start: &[Vec<Complex64>]| {
        let shifted =
            cluster::SparseShifted::new(space, cluster::shift_near(centre, spread)).ok()?;
        cluster::resolve(&space.mats, &shifted, values, start, Some(&split))
    };
    // Only a replaced mode lacks its residuals; the others keep the ones just computed.
    if split_degenerate_clusters(system, space, spin_signs, modes, &resolve_sparse, true) > 0 {
        verify::annotate(&space.mats, modes);
    }
    for k in 0..modes.len() {
        let m = &modes[k];
        let settled = m.relative_residual <= verify::allowed_residual(m)
            || m.componentwise_residual <= verify::ROUND_OFF_COMPONENTWISE;
        if m.rigid_body || settled {
            continue;
        }
        let lambda = m.eigenvalue;
        let crowded = modes.iter().enumerate().any(|(j, o)| {
            j != k && (o.eigenvalue - lambda).norm() <= POLISH_CROWDED * lambda.norm()
        });
        if crowded {
            continue;
        }
        let Some((mu, phi)) = newton_polish(space, lambda, &m.shape)? else {
            continue;
        };
        let is_real = m.overdamped;
        let left_its_class = if is_real {
            mu.im.abs() > 1e-12 * mu.norm()
        } else {
            mu.im <= 0.0
        };
        if (mu - lambda).norm() > 1e-6 * lambda.norm() || left_its_class {
            continue;
        }
        let mu = if is_real {
            Complex64::new(mu.re, 0.0)
        } else {
            mu
        };
        let shape = normalised(phi);
        let energy = space.energy_shares(&shape);
        let index = m.index;
        modes[k] = describe(system, spin_signs, mu, is_real, false, shape, energy);
        modes[k].index = index;
        verify::annotate(&space.mats, std::slice::from_mut(&mut modes[k]));
    }
    Ok(())
}

/// Newton on F(φ, λ) = [P(λ)φ; cᴴφ − 1] with c = φ₀/‖φ₀‖²: with x = P(λ)⁻¹P′(λ)φ the
/// step is λ ← λ − 1/(cᴴx), φ ← x/(cᴴx) (the bordered system solved through P(λ)
/// alone, so the LU stays on the pattern). `None` when no step met the residual.
fn newton_polish(
    space: &SparseSpace,
    lambda: Complex64,
    shape: &[Complex64],
) -> Result<Option<(Complex64, Vec<Complex64>)>, ModalError> {
    let n = space.n();
    let norm2: f64 = shape.iter().map(|v| v.norm_sqr()).sum();
    if norm2 == 0.0 || !norm2.is_finite() {
        return Ok(None);
    }
    let c: Vec<Complex64> = shape.iter().map(|v| v / norm2).collect();
    let (mut mu, mut phi) = (lambda, shape.to_vec());
    let mats = &space.mats;
    for _ in 0..POLISH_STEPS {
        let lu = space.complex_lu(mu)?;
        // P′(μ)φ = (2μM + D)φ.
        let mut x = vec![Complex64::new(0.0, 0.0); n];
        let two_mu_phi: Vec<Complex64> = phi.iter().map(|v| 2.0 * mu * v).collect();
        mats.pattern.mul_add(&mats.mass, &two_mu_phi, &mut x);
        mats.pattern.mul_add(&mats.damping, &phi, &mut x);
        lu.solve_in_place(&mut x);
        let cx: Complex64 = c.iter().zip(&x).map(|(c, x)| c.conj() * x).sum();
        if !cx.is_finite() || cx.norm() == 0.0 {
            return Ok(None);
        }
        mu -= 1.0 / cx;
        phi = x.iter().map(|v| v / cx).collect();
        let (relative, componentwise) = verify::residuals(mats, mu, &phi);
        if relative <= verify::CONVERGED_RESIDUAL
            || componentwise <= verify::ROUND_OFF_COMPONENTWISE
        {
            return Ok(Some((mu, phi)));
        }
    }
    Ok(None)
}

/// An eigenvalue and the displacement part of its eigenvector.
type Root = (Complex64, Vec<Complex64>);

/// An Arnoldi factorisation T̃ V_m = V_{m+1} H_m of the shift-inverted operator, grown
/// column by column, in the balanced coordinates ũ = [γq; λq] (T̃ = S T S⁻¹ with
/// S = diag(γI, I), γ = [`BALANCE_RAD_S`]).
struct Krylov<'a> {
    space: &'a SparseSpace,
    lu: Factor<'a>,
    /// D + σM on the pattern.
    d_sigma_m: Vec<f64>,
    /// P(σ) = K + σD + σ²M on the pattern (the residual of each solve).
    p_sigma: Vec<f64>,
    sigma: f64,
    /// γ: the weight of the displacement half.
    top_scale: f64,
    /// Orthonormal basis, 2n × capacity; the first steps + 1 columns are in use.
    basis: Mat<f64>,
    /// Hessenberg entries: column j holds h[0..=j+1][j].
    h: Vec<Vec<f64>>,
    /// True once the space is invariant (a zero subdiagonal) or full.
    invariant: bool,
}

impl<'a> Krylov<'a> {
    /// The factorisation at `sigma` and a basis with room for `capacity` columns.
    fn new(space: &'a SparseSpace, sigma: f64, capacity: usize) -> Result<Self, ModalError> {
        let n = space.n();
        let p_sigma = space.combine(1.0, sigma, sigma * sigma);
        let lu = space.lu(&p_sigma)?;
        // A fixed, non-special start vector keeps results deterministic.
        let mut start: Vec<f64> = (0..2 * n)
            .map(|i| 1.0 + ((i * 7919) % 97) as f64 / 97.0)
            .collect();
        let norm = start.iter().map(|v| v * v).sum::<f64>().sqrt();
        start.iter_mut().for_each(|v| *v /= norm);
        let mut basis = Mat::<f64>::zeros(2 * n, capacity.clamp(2, 2 * n + 1));
        basis
            .col_mut(0)
            .iter_mut()
            .zip(&start)
            .for_each(|(b, s)| *b = *s);
        Ok(Self {
            space,
            lu,
            d_sigma_m: space.combine(0.0, 1.0, sigma),
            p_sigma,
            sigma,
            top_scale: BALANCE_RAD_S,
            basis,
            h: Vec::new(),
            invariant: false,
        })
    }

    fn steps(&self) -> usize {
        self.h.len()
    }

    fn exhausted(&self) -> bool {
        self.invariant || self.steps() >= 2 * self.space.n()
    }

    /// T̃ ṽ = [γx₁; v₁ + σx₁] with v₁ = ṽ₁/γ and P(σ) x₁ = −(M ṽ₂ + (D + σM) v₁).
    fn apply(&self, v: &[f64]) -> Col<f64> {
        let n = self.space.n();
        let (v1_scaled, v2) = v.split_at(n);
        let gamma = self.top_scale;
        let v1: Vec<f64> = v1_scaled.iter().map(|x| x / gamma).collect();
        let v1 = &v1[..];
        let mut x1 = vec![0.0; n];
        self.space
            .mul_add_pair(&self.space.mats.mass, v2, &self.d_sigma_m, v1, &mut x1);
        x1.iter_mut().for_each(|x| *x = -*x);
        let rhs = x1.clone();
        self.lu.solve_in_place(&mut x1);
        // One step of iterative refinement: on a long, finely meshed shaft P(σ) holds
        // axial and torsional entries ~1e6 times the lateral ones, and the LU's error
        // in the small lateral components alone would leave the modes at a relative
        // residual of ~1e-6; the refined solve is accurate to round-off componentwise.
        // Still needed in the balanced coordinates: without it the 12 006-DOF line
        // shaft's lowest pair at standstill fails its check in two of four scales tried.
        let mut r = rhs;
        let mut px = vec![0.0; n];
        self.space.mul_add(&self.p_sigma, &x1, &mut px);
        r.iter_mut().zip(&px).for_each(|(r, p)| *r -= p);
        self.lu.solve_in_place(&mut r);
        x1.iter_mut().zip(&r).for_each(|(x, d)| *x += d);
        Col::from_fn(2 * n, |i| {
            if i < n {
                gamma * x1[i]
            } else {
                v1[i - n] + self.sigma * x1[i - n]
            }
        })
    }

    fn extend_to(&mut self, target: usize) {
        while self.steps() < target && !self.exhausted() {
            let j = self.steps();
            if j + 2 > self.basis.ncols() {
                // Room for more columns; the basis is copied, not rebuilt.
                let cap = (2 * self.basis.ncols())
                    .min(2 * self.space.n() + 1)
                    .max(j + 2);
                let old = &self.basis;
                self.basis = Mat::from_fn(
                    old.nrows(),
                    cap,
                    |r, c| if c <= j { old[(r, c)] } else { 0.0 },
                );
            }
            let vj: Vec<f64> = self.basis.col(j).iter().copied().collect();
            let mut w = self.apply(&vj);
            let mut col = vec![0.0; j + 2];
            // Classical Gram–Schmidt with the DGKS test: c₁ = Vᵀw, w −= Vc₁, and once more
            // when that cancelled most of w (in shift-invert Arnoldi it nearly always
            // does: every column of the 12,006-DOF shaft's 92). The basis (18 MB there)
            // streams from memory, so the subtraction of the first pass and the
            // projection of the second share one read of it, row block by row block:
            // three passes over V where four were, the same sums in another order.
            // Sequential: on vectors this short, threads cost more than they save.
            let v = self.basis.subcols(0, j + 1);
            let before = w.norm_l2();
            let mut c1 = Col::<f64>::zeros(j + 1);
            matmul(&mut c1, Accum::Replace, v.transpose(), &w, 1.0, Par::Seq);
            let mut c2 = Col::<f64>::zeros(j + 1);
            let rows = v.nrows();
            let mut beta_sq = 0.0;
            for r0 in (0..rows).step_by(GRAM_SCHMIDT_ROWS) {
                let len = GRAM_SCHMIDT_ROWS.min(rows - r0);
                let vb = v.subrows(r0, len);
                let mut wb = w.as_mut().subrows_mut(r0, len);
                matmul(&mut wb, Accum::Add, vb, &c1, -1.0, Par::Seq);
                matmul(&mut c2, Accum::Add, vb.transpose(), &wb, 1.0, Par::Seq);
                beta_sq += wb.iter().map(|x| x * x).sum::<f64>();
            }
            col.iter_mut().zip(c1.iter()).for_each(|(a, b)| *a += b);
            let mut beta = beta_sq.sqrt();
            if beta <= std::f64::consts::FRAC_1_SQRT_2 * before {
                matmul(&mut w, Accum::Add, v, &c2, -1.0, Par::Seq);
                col.iter_mut().zip(c2.iter()).for_each(|(a, b)| *a += b);
                beta = w.norm_l2();
            }
            col[j + 1] = beta;
            let scale = col[..=j].iter().fold(0.0f64, |a, v| a.max(v.abs()));
            self.h.push(col);
            if !beta.is_finite() || beta <= 1e-14 * scale {
                self.invariant = true;
            } else {
                let inv = 1.0 / beta;
                self.basis
                    .col_mut(j + 1)
                    .iter_mut()
                    .zip(w.iter())
                    .for_each(|(b, x)| *b = x * inv);
            }
        }
    }

    /// The roots (λ, displacement part of u) of the lowest `wanted` modes and their
    /// conjugates, or `None` when the space does not yet settle them.
    fn roots(&self, wanted: usize) -> Result<Option<Vec<Root>>, ModalError> {
        let n = self.space.n();
        let steps = self.steps();
        let hm = Mat::<f64>::from_fn(steps, steps, |r, c| {
            self.h[c].get(r).copied().unwrap_or(0.0)
        });
        if !hm.as_ref().is_all_finite() {
            return Err(ModalError::NoConvergence);
        }
        let (theta, s) = super::kernel::real_eigen(&hm, Par::Seq)?;
        let beta = if self.invariant {
            0.0
        } else {
            self.h[steps - 1][steps]
        };
        let sigma = self.sigma;
        // Located pairs set how far the search is complete; accurate ones (or members
        // of a cluster, whose accuracy no solver has) are reported.
        let mut located: Vec<(usize, Complex64, bool)> = Vec::new();
        let mut unlocated_radius = f64::INFINITY;
        for k in 0..steps {
            let t = theta[k];
            let norm = (0..steps).map(|r| s[(r, k)].norm_sqr()).sum::<f64>().sqrt();
            let residual = beta * s[(steps - 1, k)].norm() / norm.max(f64::MIN_POSITIVE);
            let lambda = Complex64::new(sigma, 0.0) + Complex64::new(1.0, 0.0) / t;
            if residual <= LOCATED_RESIDUAL * t.norm() {
                located.push((k, lambda, residual <= ACCURATE_RESIDUAL * t.norm()));
            } else {
                unlocated_radius = unlocated_radius.min(1.0 / t.norm()); // |λ − σ|
            }
        }
        // Every root with |λ − σ| below the nearest unlocated Ritz value is in the
        // space (shift-invert captures the dominant θ first); so is every |λ| < radius − σ.
        let radius = unlocated_radius - sigma;
        let mut candidates: Vec<(usize, Complex64, bool)> = located
            .iter()
            .copied()
            .filter(|(_, l, _)| l.norm() < radius)
            .collect();
        candidates.sort_by(|a, b| a.1.norm().total_cmp(&b.1.norm()));
        // The wanted-th mode's |λ| bounds what is reported, modes counted as
        // `modes_from_roots_in` makes them (a conjugate pair once, two zero roots one
        // rigid-body mode); conjugate partners share |λ| and come along.
        let zero = zero_root_threshold(self.space);
        let (mut zeros, mut others) = (0usize, 0usize);
        let mut cutoff = f64::INFINITY;
        for (_, lambda, _) in &candidates {
            match RootClass::of(*lambda, zero) {
                RootClass::Zero => zeros += 1,
                RootClass::Real | RootClass::Upper => others += 1,
                RootClass::Lower => continue,
            }
            if zeros.div_ceil(2) + others >= wanted {
                cutoff = lambda.norm() * (1.0 + 1e-9);
                break;
            }
        }
        let modes = zeros.div_ceil(2) + others;
        let exhausted = self.exhausted();
        if modes < wanted && !exhausted {
            return Ok(None);
        }
        let mut chosen = Vec::new();
        for &(k, lambda, accurate) in candidates.iter().filter(|c| c.1.norm() <= cutoff) {
            // Only real (overdamped) and zero roots get the cluster exemption: those are the
            // near-defective ones. Close oscillating pairs (the x/y lateral twins of a
            // near-isotropic rotor) are not defective and converge with more columns.
            let defective_kind = matches!(
                RootClass::of(lambda, zero),
                RootClass::Real | RootClass::Zero
            );
            let clustered = defective_kind
                && located.iter().any(|&(j, other, _)| {
                    j != k
                        && (other - lambda).norm() <= CLUSTER_RELATIVE * lambda.norm().max(1e-300)
                });
            if !accurate && !clustered && !exhausted {
                return Ok(None); // located but not yet accurate: more columns settle it
            }
            chosen.push((k, lambda));
        }
        // Displacement parts of the chosen Ritz vectors, V₁ S as two real products.
        let top = self.basis.subrows(0, n).subcols(0, steps);
        let s_re = Mat::<f64>::from_fn(steps, chosen.len(), |r, c| s[(r, chosen[c].0)].re);
        let s_im = Mat::<f64>::from_fn(steps, chosen.len(), |r, c| s[(r, chosen[c].0)].im);
        let mut y_re = Mat::<f64>::zeros(n, chosen.len());
        let mut y_im = Mat::<f64>::zeros(n, chosen.len());
        matmul(&mut y_re, Accum::Replace, top, &s_re, 1.0, Par::Seq);
        matmul(&mut y_im, Accum::Replace, top, &s_im, 1.0, Par::Seq);
        Ok(Some(
            chosen
                .iter()
                .enumerate()
                .map(|(c, &(_, lambda))| {
                    let vector = (0..n)
                        .map(|i| Complex64::new(y_re[(i, c)], y_im[(i, c)]) / self.top_scale)
                        .collect();
                    (lambda, vector)
                })
                .collect(),
        ))
    }
}

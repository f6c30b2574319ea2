//! A-posteriori checks of computed modes, whatever solver produced them.
//!
//! Owns the **relative residual** of an eigenpair of the quadratic problem
//!
//! ```text
//! ρ(λ, φ) = ‖P(λ)φ‖ / (|λ|²‖Mφ‖ + |λ|‖Dφ‖ + ‖Kφ‖),   P(λ) = λ²M + λD + K,
//! ```
//!
//! the residual measured against the size of the three forces it balances for this
//! mode (2-norms). For a simple, well-separated root it is close to the relative
//! error of λ; unlike the normwise backward error (which divides by ‖M‖, ‖D‖, ‖K‖ and
//! so by the stiffest axial and torsional entries of the whole model) it does not
//! hide a 1e-6 error of a lateral mode behind a 1e-10. A pair whose componentwise
//! residual ‖P(λ)φ‖ / ‖(|λ|²|M| + |λ||D| + |K|)|φ|‖ is at round-off passes too: it is
//! exact for the problem's own entries, and only cancellation in Kφ (stiff elements
//! moving together in a high mode) inflates its relative residual. A rigid-body mode (λ = 0) is
//! checked by ‖Kφ‖/(‖K‖₁‖φ‖), the condition for a free motion. And the shape check
//! of a cluster: two oscillating modes of (nearly) equal eigenvalue must not return
//! (nearly) the same shape.
//!
//! O(nnz) per mode on the sparse matrices (all modes in one pass), so every answer can
//! afford it. Must not: decide what to do about a failure; the session does.

use super::classify::mac as tracking_mac;
use super::Mode;
use crate::fem::SparseMatrices;
use num_complex::Complex64;

/// Relative residual an oscillating mode may have. The dense solve leaves oscillating
/// roots at 1e-16…5e-8 on the bundled models (the worst: a lightly damped torsional
/// root of the rig near standstill, whose eigenvector the Schur form gives less well
/// than its eigenvalue); a fast path converges to [`CONVERGED_RESIDUAL`].
pub const MAX_RELATIVE_RESIDUAL: f64 = 2e-7;
/// Relative residual an overdamped root may have: the near-defective roots of
/// c = k·1 s bearings (the equal relaxation roots, the pairs coalescing into critically
/// damped modes) sit at up to ~3e-7 in the dense solve, the accuracy those roots have
/// in any solver.
pub const MAX_OVERDAMPED_RESIDUAL: f64 = 1e-5;
/// ‖Kφ‖/(‖K‖₁‖φ‖) a rigid-body shape may have (the dense null vector: 1e-16 on the
/// rig, 5e-10 on a 312-DOF gearbox).
pub const MAX_RIGID_BODY_RESIDUAL: f64 = 1e-8;
/// Componentwise residual at which a pair is exact to round-off for the problem's own
/// entries: it passes whatever its relative residual (a high mode of a badly scaled
/// model, whose relative residual cancellation inflates to 1e-6 in any solver).
pub const ROUND_OFF_COMPONENTWISE: f64 = 1e-13;
/// What the fast paths iterate a simple root to.
pub const CONVERGED_RESIDUAL: f64 = 1e-9;
/// Oscillating roots closer than this (relative) are numerically one root: their
/// eigenvectors are not determined one by one, and must come as distinct shapes of the
/// space they span. Farther apart each has its own eigenvector, and two of them may be
/// nearly parallel (a damped pair near coalescence): no shape check applies there.
pub const REPEATED_ROOT_RELATIVE: f64 = 1e-8;
/// Two oscillating members of such a cluster may not share a shape beyond this MAC
/// (a degenerate pair is returned as an orthonormal basis of its eigenspace).
pub const MAX_CLUSTER_MAC: f64 = 0.5;

/// ‖K‖₁ of one operating point (the rigid-body check's scale).
fn stiffness_norm(mats: &SparseMatrices) -> f64 {
    mats.pattern.norm_1(&mats.stiffness)
}

fn l2(v: &[Complex64]) -> f64 {
    v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt()
}

/// P(λ)φ on the sparse matrices.
pub fn residual(mats: &SparseMatrices, lambda: Complex64, phi: &[Complex64]) -> Vec<Complex64> {
    let (mphi, dphi, kphi) = products(mats, phi);
    let l2 = lambda * lambda;
    (0..mats.n())
        .map(|i| l2 * mphi[i] + lambda * dphi[i] + kphi[i])
        .collect()
}

/// Mφ, Dφ, Kφ.
fn products(
    mats: &SparseMatrices,
    phi: &[Complex64],
) -> (Vec<Complex64>, Vec<Complex64>, Vec<Complex64>) {
    let n = mats.n();
    let z = Complex64::new(0.0, 0.0);
    let (mut mphi, mut dphi, mut kphi) = (vec![z; n], vec![z; n], vec![z; n]);
    mats.pattern.mul_add(&mats.mass, phi, &mut mphi);
    mats.pattern.mul_add(&mats.damping, phi, &mut dphi);
    mats.pattern.mul_add(&mats.stiffness, phi, &mut kphi);
    (mphi, dphi, kphi)
}

/// ρ(λ, φ) of the module docs from Mφ, Dφ, Kφ; +∞ for a zero or non-finite input.
pub fn relative_residual_of(
    lambda: Complex64,
    mphi: &[Complex64],
    dphi: &[Complex64],
    kphi: &[Complex64],
) -> f64 {
    let l2 = lambda * lambda;
    let r2: f64 = (0..mphi.len())
        .map(|i| (l2 * mphi[i] + lambda * dphi[i] + kphi[i]).norm_sqr())
        .sum();
    let sq = |v: &[Complex64]| v.iter().map(|x| x.norm_sqr()).sum::<f64>();
    relative_from_sums(lambda, r2, sq(mphi), sq(dphi), sq(kphi))
}

/// ρ(λ, φ) from the sums of squares of P(λ)φ (`r2`) and of Mφ, Dφ, Kφ: for callers
/// that hold the products in other layouts (one pass over a block of shapes).
pub fn relative_from_sums(lambda: Complex64, r2: f64, m2: f64, d2: f64, k2: f64) -> f64 {
    let r = r2.sqrt();
    let scale = lambda.norm_sqr() * m2.sqrt() + lambda.norm() * d2.sqrt() + k2.sqrt();
    if scale > 0.0 && scale.is_finite() && r.is_finite() {
        r / scale
    } else {
        f64::INFINITY
    }
}

/// P(λ)φ and ρ(λ, φ) together (one set of products).
pub fn residual_and_relative(
    mats: &SparseMatrices,
    lambda: Complex64,
    phi: &[Complex64],
) -> (Vec<Complex64>, f64) {
    let (m, d, k) = products(mats, phi);
    let l2 = lambda * lambda;
    let r = (0..mats.n())
        .map(|i| l2 * m[i] + lambda * d[i] + k[i])
        .collect();
    (r, relative_residual_of(lambda, &m, &d, &k))
}

/// ρ(λ, φ) of the module docs on the sparse matrices.
pub fn relative_residual(mats: &SparseMatrices, lambda: Complex64, phi: &[Complex64]) -> f64 {
    if phi.len() != mats.n() || !lambda.is_finite() {
        return f64::INFINITY;
    }
    let (m, d, k) = products(mats, phi);
    relative_residual_of(lambda, &m, &d, &k)
}

/// The relative and the componentwise residual of one pair (λ, φ).
pub fn residuals(mats: &SparseMatrices, lambda: Complex64, phi: &[Complex64]) -> (f64, f64) {
    if phi.len() != mats.n() || !lambda.is_finite() {
        return (f64::INFINITY, f64::INFINITY);
    }
    let (m, d, k) = products(mats, phi);
    let relative = relative_residual_of(lambda, &m, &d, &k);
    let moduli: Vec<Complex64> = phi.iter().map(|v| Complex64::new(v.norm(), 0.0)).collect();
    let abs_product = |values: &[f64]| {
        let a: Vec<f64> = values.iter().map(|v| v.abs()).collect();
        let mut y = vec![Complex64::new(0.0, 0.0); phi.len()];
        mats.pattern.mul_add(&a, &moduli, &mut y);
        y
    };
    let (ma, da, ka) = (
        abs_product(&mats.mass),
        abs_product(&mats.damping),
        abs_product(&mats.stiffness),
    );
    let l2c = lambda * lambda;
    let (mut r2, mut s2) = (0.0, 0.0);
    for i in 0..phi.len() {
        r2 += (l2c * m[i] + lambda * d[i] + k[i]).norm_sqr();
        let a = lambda.norm_sqr() * ma[i].re + lambda.norm() * da[i].re + ka[i].re;
        s2 += a * a;
    }
    let componentwise = if s2 > 0.0 {
        (r2 / s2).sqrt()
    } else {
        f64::INFINITY
    };
    (relative, componentwise)
}

/// Fills in every mode's `relative_residual` (rigid-body modes: ‖Kφ‖/(‖K‖₁‖φ‖)). All
/// shapes go through M, D and K in one pass over the pattern (a sparse times row-major
/// block product), so checking every answer costs a few matrix–vector products' time.
pub fn annotate(mats: &SparseMatrices, modes: &mut [Mode]) {
    let (n, m) = (mats.n(), modes.len());
    if m == 0 {
        return;
    }
    let w = 2 * m;
    // X[i][2k], X[i][2k + 1]: real and imaginary part of mode k's entry i; |X|[i][k]
    // its modulus (for the componentwise residual).
    let mut x = vec![0.0f64; n * w];
    let mut moduli = vec![0.0f64; n * m];
    for (k, mode) in modes.iter().enumerate() {
        if mode.shape.len() != n {
            continue;
        }
        for (i, v) in mode.shape.iter().enumerate() {
            x[i * w + 2 * k] = v.re;
            x[i * w + 2 * k + 1] = v.im;
            moduli[i * m + k] = v.norm_sqr().sqrt();
        }
    }
    // M X, D X, K X and |M||X|, |D||X|, |K||X| in one pass over the pattern.
    let (mut mx, mut dx, mut kx) = (
        vec![0.0f64; n * w],
        vec![0.0f64; n * w],
        vec![0.0f64; n * w],
    );
    let (mut ma, mut da, mut ka) = (
        vec![0.0f64; n * m],
        vec![0.0f64; n * m],
        vec![0.0f64; n * m],
    );
    let p = &mats.pattern;
    let add = |y: &mut [f64], a: f64, xj: &[f64]| {
        if a != 0.0 {
            y.iter_mut().zip(xj).for_each(|(yi, xv)| *yi += a * xv);
        }
    };
    for j in 0..n {
        let (xj, aj) = (&x[j * w..(j + 1) * w], &moduli[j * m..(j + 1) * m]);
        for q in p.col_ptr[j]..p.col_ptr[j + 1] {
            let i = p.row_idx[q];
            let (wide, narrow) = (i * w..(i + 1) * w, i * m..(i + 1) * m);
            let (mv, dv, kv) = (mats.mass[q], mats.damping[q], mats.stiffness[q]);
            add(&mut mx[wide.clone()], mv, xj);
            add(&mut dx[wide.clone()], dv, xj);
            add(&mut kx[wide], kv, xj);
            add(&mut ma[narrow.clone()], mv.abs(), aj);
            add(&mut da[narrow.clone()], dv.abs(), aj);
            add(&mut ka[narrow], kv.abs(), aj);
        }
    }
    let k_norm = stiffness_norm(mats);
    let at = |y: &[f64], i: usize, k: usize| Complex64::new(y[i * w + 2 * k], y[i * w + 2 * k + 1]);
    for (k, mode) in modes.iter_mut().enumerate() {
        if mode.shape.len() != n {
            mode.relative_residual = f64::INFINITY;
            continue;
        }
        let lambda = if mode.rigid_body {
            Complex64::new(0.0, 0.0)
        } else {
            mode.eigenvalue
        };
        let l2c = lambda * lambda;
        // |λ|² and |λ| once: |λ| is a call of libm's hypot, which the optimiser does not
        // always hoist out of the loop (when it did not, the 42-node rig's Campbell
        // spent a tenth of its time in it).
        let (abs2, abs) = (lambda.norm_sqr(), lambda.norm());
        let (mut r2, mut s2) = (0.0, 0.0);
        let (mut m2, mut d2, mut k2) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let (mphi, dphi, kphi) = (at(&mx, i, k), at(&dx, i, k), at(&kx, i, k));
            r2 += (l2c * mphi + lambda * dphi + kphi).norm_sqr();
            let a = abs2 * ma[i * m + k] + abs * da[i * m + k] + ka[i * m + k];
            s2 += a * a;
            m2 += mphi.norm_sqr();
            d2 += dphi.norm_sqr();
            k2 += kphi.norm_sqr();
        }
        mode.componentwise_residual = if s2 > 0.0 {
            (r2 / s2).sqrt()
        } else {
            f64::INFINITY
        };
        mode.relative_residual = if mode.rigid_body {
            let scale = k_norm * l2(&mode.shape);
            if scale > 0.0 {
                k2.sqrt() / scale
            } else {
                0.0
            }
        } else {
            relative_from_sums(lambda, r2, m2, d2, k2)
        };
    }
}

/// The largest relative residual `mode` may have (see the constants).
pub fn allowed_residual(mode: &Mode) -> f64 {
    if mode.rigid_body {
        MAX_RIGID_BODY_RESIDUAL
    } else if mode.overdamped {
        MAX_OVERDAMPED_RESIDUAL
    } else {
        MAX_RELATIVE_RESIDUAL
    }
}

/// What the checks found in one set of modes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Findings {
    /// Modes whose relative residual exceeds what their class allows (positions).
    pub inaccurate: Vec<usize>,
    /// Pairs of oscillating cluster members with the same shape (MAC above
    /// [`MAX_CLUSTER_MAC`]).
    pub same_shape: Vec<(usize, usize)>,
    /// Largest relative residual of an oscillating mode.
    pub worst_residual: f64,
}

impl Findings {
    pub fn passed(&self) -> bool {
        self.inaccurate.is_empty() && self.same_shape.is_empty()
    }
}

/// Checks annotated modes (see [`annotate`]).
pub fn check(modes: &[Mode]) -> Findings {
    let mut f = Findings::default();
    for (k, m) in modes.iter().enumerate() {
        if !m.rigid_body && !m.overdamped {
            f.worst_residual = f.worst_residual.max(m.relative_residual);
        }
        let exact = m.componentwise_residual <= ROUND_OFF_COMPONENTWISE;
        if !(m.relative_residual <= allowed_residual(m) || exact) {
            f.inaccurate.push(k);
        }
    }
    let oscillating = |m: &Mode| !m.rigid_body && !m.overdamped;
    for i in 0..modes.len() {
        if !oscillating(&modes[i]) {
            continue;
        }
        for j in i + 1..modes.len() {
            let (a, b) = (&modes[i], &modes[j]);
            if !oscillating(b) {
                continue;
            }
            if (a.eigenvalue - b.eigenvalue).norm() > REPEATED_ROOT_RELATIVE * a.eigenvalue.norm() {
                continue;
            }
            if tracking_mac(&a.shape, &b.shape) > MAX_CLUSTER_MAC {
                f.same_shape.push((i, j));
            }
        }
    }
    f
}

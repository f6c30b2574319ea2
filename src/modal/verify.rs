//! A-posteriori checks of computed modes, whatever solver produced them.
//!
//! Owns the backward error of an eigenpair of the quadratic problem
//!
//! ```text
//! η(λ, φ) = ‖P(λ)φ‖₂ / ((|λ|²‖M‖₁ + |λ|‖D‖₁ + ‖K‖₁) ‖φ‖₂),   P(λ) = λ²M + λD + K,
//! ```
//!
//! (Tisseur 2000, "Backward error and condition of polynomial eigenvalue problems":
//! the smallest relative perturbation of M, D, K that makes (λ, φ) exact, up to the
//! choice of norms), and the shape check of a cluster: two modes of (nearly) equal
//! eigenvalue must not return (nearly) the same shape. O(nnz) per mode on the sparse
//! matrices, so every answer can afford it.
//!
//! Must not: decide what to do about a failure; the session does.

use super::classify::mac as tracking_mac;
use super::Mode;
use crate::fem::SparseMatrices;
use num_complex::Complex64;

/// Backward error a returned mode may have. The dense solve leaves well-separated
/// roots at 1e-16…1e-13 and the near-defective relaxation roots of c = k·1 s bearings
/// (eight or nine equal real roots) at up to ~1e-8, which is the accuracy those roots
/// have in any solver; a root beyond this is not a root.
pub const MAX_BACKWARD_ERROR: f64 = 5e-8;
/// Roots closer than this (relative) form a cluster whose shapes are checked.
pub const CLUSTER_RELATIVE: f64 = 1e-3;
/// Two oscillating members of a cluster may not share a shape beyond this MAC: the
/// members of a degenerate pair span a two-dimensional space and are returned as an
/// orthonormal basis of it, near-degenerate ones as their own (distinct) shapes.
pub const MAX_CLUSTER_MAC: f64 = 0.5;

/// ‖M‖₁, ‖D‖₁, ‖K‖₁ of one operating point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Norms {
    pub mass: f64,
    pub damping: f64,
    pub stiffness: f64,
}

impl Norms {
    pub fn of(mats: &SparseMatrices) -> Self {
        let p = &mats.pattern;
        Self {
            mass: p.norm_1(&mats.mass),
            damping: p.norm_1(&mats.damping),
            stiffness: p.norm_1(&mats.stiffness),
        }
    }
}

/// P(λ)φ on the sparse matrices.
pub fn residual(mats: &SparseMatrices, lambda: Complex64, phi: &[Complex64]) -> Vec<Complex64> {
    let n = mats.n();
    let mut mphi = vec![Complex64::new(0.0, 0.0); n];
    let mut dphi = vec![Complex64::new(0.0, 0.0); n];
    let mut kphi = vec![Complex64::new(0.0, 0.0); n];
    mats.pattern.mul_add(&mats.mass, phi, &mut mphi);
    mats.pattern.mul_add(&mats.damping, phi, &mut dphi);
    mats.pattern.mul_add(&mats.stiffness, phi, &mut kphi);
    let l2 = lambda * lambda;
    (0..n)
        .map(|i| l2 * mphi[i] + lambda * dphi[i] + kphi[i])
        .collect()
}

/// η(λ, φ) of the module docs; +∞ for a zero or non-finite shape.
pub fn backward_error(
    mats: &SparseMatrices,
    norms: &Norms,
    lambda: Complex64,
    phi: &[Complex64],
) -> f64 {
    let phi_norm = phi.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt();
    if !(phi_norm > 0.0 && phi_norm.is_finite() && lambda.is_finite()) {
        return f64::INFINITY;
    }
    let r = residual(mats, lambda, phi);
    let r_norm = r.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt();
    let a = lambda.norm();
    let scale = (a * a * norms.mass + a * norms.damping + norms.stiffness) * phi_norm;
    if scale > 0.0 {
        r_norm / scale
    } else {
        f64::INFINITY
    }
}

/// Fills in every mode's `backward_error` (rigid-body modes at λ = 0: ‖Kφ‖ relative).
/// All shapes go through M, D and K in one pass over the pattern (a sparse times
/// row-major block product), so checking every answer costs a few matrix–vector
/// products' time.
pub fn annotate(mats: &SparseMatrices, modes: &mut [Mode]) {
    let norms = Norms::of(mats);
    let (n, m) = (mats.n(), modes.len());
    if m == 0 {
        return;
    }
    let w = 2 * m;
    // X[i][2k], X[i][2k + 1]: real and imaginary part of mode k's entry i.
    let mut x = vec![0.0f64; n * w];
    for (k, mode) in modes.iter().enumerate() {
        if mode.shape.len() != n {
            continue;
        }
        for (i, v) in mode.shape.iter().enumerate() {
            x[i * w + 2 * k] = v.re;
            x[i * w + 2 * k + 1] = v.im;
        }
    }
    let product = |values: &[f64]| {
        let p = &mats.pattern;
        let mut y = vec![0.0f64; n * w];
        for j in 0..n {
            let xj = &x[j * w..(j + 1) * w];
            for q in p.col_ptr[j]..p.col_ptr[j + 1] {
                let a = values[q];
                if a == 0.0 {
                    continue;
                }
                let i = p.row_idx[q];
                for (yi, xv) in y[i * w..(i + 1) * w].iter_mut().zip(xj) {
                    *yi += a * xv;
                }
            }
        }
        y
    };
    let (mx, dx, kx) = (product(&mats.mass), product(&mats.damping), product(&mats.stiffness));
    for (k, mode) in modes.iter_mut().enumerate() {
        if mode.shape.len() != n {
            mode.backward_error = f64::INFINITY;
            continue;
        }
        let lambda = if mode.rigid_body {
            Complex64::new(0.0, 0.0)
        } else {
            mode.eigenvalue
        };
        let l2 = lambda * lambda;
        let at = |y: &[f64], i: usize| Complex64::new(y[i * w + 2 * k], y[i * w + 2 * k + 1]);
        let (mut r2, mut p2) = (0.0, 0.0);
        for i in 0..n {
            let r = l2 * at(&mx, i) + lambda * at(&dx, i) + at(&kx, i);
            r2 += r.norm_sqr();
            p2 += mode.shape[i].norm_sqr();
        }
        let a = lambda.norm();
        let scale = (a * a * norms.mass + a * norms.damping + norms.stiffness) * p2.sqrt();
        mode.backward_error = if scale > 0.0 && lambda.is_finite() && p2 > 0.0 {
            r2.sqrt() / scale
        } else {
            f64::INFINITY
        };
    }
}

/// What the checks found in one set of modes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Findings {
    /// Modes whose backward error exceeds [`MAX_BACKWARD_ERROR`] (positions in the set).
    pub inaccurate: Vec<usize>,
    /// Pairs of oscillating cluster members with the same shape (MAC above
    /// [`MAX_CLUSTER_MAC`]).
    pub same_shape: Vec<(usize, usize)>,
    /// Largest backward error seen.
    pub worst_backward_error: f64,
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
        f.worst_backward_error = f.worst_backward_error.max(m.backward_error);
        if !(m.backward_error <= MAX_BACKWARD_ERROR) {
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
            if (a.eigenvalue - b.eigenvalue).norm() > CLUSTER_RELATIVE * a.eigenvalue.norm() {
                continue;
            }
            if tracking_mac(&a.shape, &b.shape) > MAX_CLUSTER_MAC {
                f.same_shape.push((i, j));
            }
        }
    }
    f
}

//! An eigenpair on an order line: the speed N at which a mode's damped frequency
//! equals an excitation frequency proportional to speed, found with the mode itself.
//!
//! Owns [`solve_crossing`]: Newton's method on the whole system
//!
//! ```text
//! P(λ; N) φ = 0,   cᴴφ = 1,   Im λ = ω′·N          (P = λ²M + λD(N) + K(N))
//! ```
//!
//! in (φ, λ, N), N real. A step solves the bordered Jacobian J = [[P, P′(λ)φ], [cᴴ, 0]]
//! for two right-hand sides, −[Pφ; cᴴφ − 1] and −[(∂P/∂N)φ; 0], giving the corrections
//! of (φ, λ) at fixed N and their sensitivity to N; the speed step then makes the
//! linearised frequency condition hold: δN = −(Im λ − ω′N + Im μ₀)/(Im μ₁ − ω′). One LU
//! per step, quadratic convergence from a bracket end of a Campbell sweep.
//! (∂P/∂N)φ is the difference of P at N + h and N: exact for the gyroscopic part (linear
//! in speed) and for speed-table bearings between table points.
//!
//! At every size: from [`super::continuation::SPARSE_JACOBIAN_MIN_DOF`] the bordered
//! Jacobian is eliminated on a sparse LU of P(λ), below it factored dense. The
//! critical-speed pipeline checks the answer and falls back to its plain refinement
//! otherwise.

use super::cluster::DenseComplexLu;
use super::continuation::{jacobian_space, BorderedLu};
use super::kernel::{describe, normalised, spin_signs, REAL_ROOT_RELATIVE};
use super::session::CONTINUATION_MAX_DOF;
use super::sparse::Solves;
use super::{verify, Mode};
use crate::fem::{Matrices, OperatingPoint, System};
use faer::{c64, Mat};
use num_complex::Complex64;

/// Where Newton starts: a mode near the crossing and a speed.
#[derive(Debug, Clone)]
pub struct CrossingStart {
    pub lambda: Complex64,
    pub shape: Vec<Complex64>,
    pub speed_rpm: f64,
}

/// The converged crossing.
#[derive(Debug, Clone)]
pub struct Crossing {
    pub speed_rpm: f64,
    /// The mode at that speed (index 0: its rank is the caller's to find).
    pub mode: Mode,
    /// Newton steps taken.
    pub steps: usize,
}

/// Speed step of the finite difference (∂P/∂N)φ, rpm.
const DERIVATIVE_STEP_RPM: f64 = 1.0;
/// |δλ|/|λ| below which (with the speed step below a tenth of the tolerance) Newton
/// has converged.
const LAMBDA_TOLERANCE: f64 = 1e-11;

/// Newton on the system of the module docs from `start`, the excitation at
/// ω′ = `omega_per_rpm` rad/s per rpm, N kept within `bounds`; `None` when it leaves
/// them, stops converging, or its answer fails the backward-error check. `op_at(N)`
/// gives the operating point at reference speed N (the caller's load and mesh
/// scaling).
#[allow(clippy::too_many_arguments)]
pub fn solve_crossing(
    system: &System,
    op_at: &dyn Fn(f64) -> Option<OperatingPoint>,
    start: CrossingStart,
    omega_per_rpm: f64,
    bounds: (f64, f64),
    tolerance_rpm: f64,
    max_steps: usize,
) -> Option<Crossing> {
    let n = system.dof_count();
    let CrossingStart {
        mut lambda,
        shape,
        speed_rpm: mut speed,
    } = start;
    let norm2: f64 = shape.iter().map(|v| v.norm_sqr()).sum();
    if shape.len() != n || !(norm2 > 0.0 && norm2.is_finite()) || !lambda.is_finite() {
        return None;
    }
    let c: Vec<Complex64> = shape.iter().map(|v| v / norm2).collect();
    let mut phi = shape;
    for step in 1..=max_steps {
        let op = op_at(speed)?;
        let sparse = system.sparse_matrices(&op);
        let ahead = system.sparse_matrices(&op_at(speed + DERIVATIVE_STEP_RPM)?);
        // (∂P/∂N)φ by the difference of P(λ) at N + h and N.
        let r0 = verify::residual(&sparse, lambda, &phi);
        let r1 = verify::residual(&ahead, lambda, &phi);
        let dp: Vec<Complex64> = r1
            .iter()
            .zip(&r0)
            .map(|(a, b)| (a - b) / DERIVATIVE_STEP_RPM)
            .collect();
        // The bordered Jacobian of the eigenpair: on a sparse LU next to λ where the
        // model is large enough (as the continuation's), else dense — and never a dense
        // (n+1)² factorisation of a model past the continuation's size (12,006 DOF:
        // 2.3 GB); there a step the sparse LU cannot take ends Newton, and the caller's
        // plain refinement takes over.
        let lu = match jacobian_space(&sparse)
            .and_then(|space| BorderedLu::sparse(&space, lambda, &phi, &c, Solves::Few))
        {
            Some(lu) => lu,
            None if n <= CONTINUATION_MAX_DOF => BorderedLu::Dense(DenseComplexLu::factor(
                bordered(&sparse.to_dense(), lambda, &phi, &c),
            )),
            None => return None,
        };
        let mut x0: Vec<Complex64> = r0.iter().map(|v| -v).collect();
        let ctphi: Complex64 = c.iter().zip(&phi).map(|(a, b)| a.conj() * b).sum();
        x0.push(Complex64::new(1.0, 0.0) - ctphi);
        lu.solve_in_place(&mut x0, &c);
        let mut x1: Vec<Complex64> = dp.iter().map(|v| -v).collect();
        x1.push(Complex64::new(0.0, 0.0));
        lu.solve_in_place(&mut x1, &c);
        let (mu0, mu1) = (x0[n], x1[n]);
        let residual = lambda.im - omega_per_rpm * speed;
        let denominator = mu1.im - omega_per_rpm;
        if denominator == 0.0 || !denominator.is_finite() {
            return None;
        }
        let dn = -(residual + mu0.im) / denominator;
        let dl = mu0 + mu1 * dn;
        for (p, (a, b)) in phi.iter_mut().zip(x0.iter().zip(&x1)) {
            *p += a + b * dn;
        }
        lambda += dl;
        speed += dn;
        if !(lambda.is_finite() && speed.is_finite()) || speed < bounds.0 || speed > bounds.1 {
            return None;
        }
        if dn.abs() <= 0.1 * tolerance_rpm && dl.norm() <= LAMBDA_TOLERANCE * lambda.norm() {
            let op = op_at(speed)?;
            let sparse = system.sparse_matrices(&op);
            let spin = spin_signs(system, &op);
            let energy = super::sparse::energy_shares(&sparse, &phi);
            let is_real = lambda.im.abs() <= REAL_ROOT_RELATIVE * lambda.norm();
            let mut mode = describe(
                system,
                &spin,
                lambda,
                is_real,
                false,
                normalised(phi),
                energy,
            );
            verify::annotate(&sparse, std::slice::from_mut(&mut mode));
            // NaN fails too.
            let accurate = mode.relative_residual <= verify::allowed_residual(&mode);
            if !accurate {
                return None;
            }
            return Some(Crossing {
                speed_rpm: speed,
                mode,
                steps: step,
            });
        }
    }
    None
}

/// Newton's method on a simple eigenpair (φ, λ) of the dense matrices, a fresh
/// bordered Jacobian at every step (quadratic convergence), until the relative
/// residual is at `residual` or `max_steps` steps were taken; `None` when it does not
/// get there. Returns the pair and the steps taken.
pub(crate) fn polish(
    mats: &Matrices,
    lambda: Complex64,
    shape: &[Complex64],
    residual: f64,
    max_steps: usize,
) -> Option<(Complex64, Vec<Complex64>, usize)> {
    let n = mats.mass.nrows();
    let norm2: f64 = shape.iter().map(|v| v.norm_sqr()).sum();
    if shape.len() != n || !(norm2 > 0.0 && norm2.is_finite()) || !lambda.is_finite() {
        return None;
    }
    let c: Vec<Complex64> = shape.iter().map(|v| v / norm2).collect();
    let (mut mu, mut phi) = (lambda, shape.to_vec());
    for step in 0..=max_steps {
        let (r, relative) = dense_residual(mats, mu, &phi);
        if relative <= residual {
            return Some((mu, phi, step));
        }
        if !relative.is_finite() || step == max_steps {
            return None;
        }
        let lu = DenseComplexLu::factor(bordered(mats, mu, &phi, &c));
        let mut delta: Vec<Complex64> = r.iter().map(|x| -x).collect();
        let ctphi: Complex64 = c.iter().zip(&phi).map(|(a, b)| a.conj() * b).sum();
        delta.push(Complex64::new(1.0, 0.0) - ctphi);
        lu.solve_in_place(&mut delta);
        mu += delta[n];
        for (p, d) in phi.iter_mut().zip(&delta) {
            *p += d;
        }
        if !mu.is_finite() {
            return None;
        }
    }
    None
}

/// P(μ)φ on dense matrices and the relative residual of (μ, φ).
pub(crate) fn dense_residual(
    mats: &Matrices,
    mu: Complex64,
    phi: &[Complex64],
) -> (Vec<Complex64>, f64) {
    let n = mats.mass.nrows();
    let z = Complex64::new(0.0, 0.0);
    let (mut m, mut d, mut k) = (vec![z; n], vec![z; n], vec![z; n]);
    for (j, p) in phi.iter().enumerate() {
        for i in 0..n {
            m[i] += *p * mats.mass[(i, j)];
            d[i] += *p * mats.damping[(i, j)];
            k[i] += *p * mats.stiffness[(i, j)];
        }
    }
    let mu2 = mu * mu;
    let r = (0..n).map(|i| mu2 * m[i] + mu * d[i] + k[i]).collect();
    (r, verify::relative_residual_of(mu, &m, &d, &k))
}

/// [[P(λ), P′(λ)φ], [cᴴ, 0]], (n + 1)², P′(λ) = 2λM + D.
pub(crate) fn bordered(
    mats: &Matrices,
    lambda: Complex64,
    phi: &[Complex64],
    c: &[Complex64],
) -> Mat<c64> {
    let n = mats.mass.nrows();
    let mut j = Mat::<c64>::zeros(n + 1, n + 1);
    let l2 = lambda * lambda;
    for col in 0..n {
        for row in 0..n {
            let (m, d, k) = (
                mats.mass[(row, col)],
                mats.damping[(row, col)],
                mats.stiffness[(row, col)],
            );
            j[(row, col)] = l2 * m + lambda * d + k;
        }
    }
    for row in 0..n {
        let mut pphi = Complex64::new(0.0, 0.0);
        for (col, p) in phi.iter().enumerate() {
            pphi += (2.0 * lambda * mats.mass[(row, col)] + mats.damping[(row, col)]) * p;
        }
        j[(row, n)] = pphi;
    }
    for col in 0..n {
        j[(n, col)] = c[col].conj();
    }
    j
}

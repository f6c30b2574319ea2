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

use super::solve::{modes_from_roots, spin_signs, ModalError, ModalOptions};
use super::{ModalResult, Mode};
use crate::fem::{Matrices, OperatingPoint, System};
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use num_complex::Complex64;

/// Shift of the inverted operator, rad/s. Above zero so the free rigid-body roots
/// (λ = 0) stay apart from it; low enough that the lowest roots are the nearest.
const SHIFT_RAD_S: f64 = 2.0 * std::f64::consts::PI * 20.0;
/// A Ritz pair is converged when its residual ‖T y − θ y‖ ≤ this × |θ|.
const RESIDUAL_TOLERANCE: f64 = 1e-11;

/// The lowest `options.mode_count` modes (default 30) by the shift-invert Arnoldi path.
pub fn solve_lowest(
    system: &System,
    op: &OperatingPoint,
    options: &ModalOptions,
) -> Result<ModalResult, ModalError> {
    let mats = system.matrices(op);
    let spin = spin_signs(system, op);
    let wanted = options.mode_count.unwrap_or(30);
    let modes = solve_matrices_lowest(system, &mats, &spin, wanted)?;
    Ok(ModalResult {
        speed_rpm: op.speed_rpm,
        load_nm: op.load_nm,
        dof: system.dof_count(),
        modes,
    })
}

/// The lowest `wanted` modes of given matrices.
pub fn solve_matrices_lowest(
    system: &System,
    mats: &Matrices,
    spin_signs: &[f64],
    wanted: usize,
) -> Result<Vec<Mode>, ModalError> {
    let n = mats.mass.nrows();
    for m in [&mats.mass, &mats.damping, &mats.stiffness] {
        if (0..n).any(|j| (0..n).any(|i| !m[(i, j)].is_finite())) {
            return Err(ModalError::NotFinite);
        }
    }
    let llt = mats
        .mass
        .llt(Side::Lower)
        .map_err(|_| ModalError::MassNotPositiveDefinite)?;
    let sigma = SHIFT_RAD_S;
    let mut p = mats.stiffness.clone();
    let mut d_sigma_m = mats.damping.clone();
    for j in 0..n {
        for i in 0..n {
            p[(i, j)] += sigma * mats.damping[(i, j)] + sigma * sigma * mats.mass[(i, j)];
            d_sigma_m[(i, j)] += sigma * mats.mass[(i, j)];
        }
    }
    let lu = p.partial_piv_lu();
    // Each mode is one conjugate pair (or one real root): ask for room for both, plus slack.
    let mut krylov = (2 * wanted + 20).min(2 * n);
    loop {
        if let Some(roots) = arnoldi(mats, &lu, &d_sigma_m, sigma, krylov, wanted)? {
            let mut modes = modes_from_roots(
                system,
                mats,
                &llt,
                spin_signs,
                roots.into_iter(),
                &ModalOptions::default(),
            )?;
            if modes.len() >= wanted || krylov == 2 * n {
                modes.truncate(wanted);
                for (i, m) in modes.iter_mut().enumerate() {
                    m.index = i;
                }
                return Ok(modes);
            }
        }
        if krylov == 2 * n {
            return Err(ModalError::NoConvergence);
        }
        krylov = (krylov + krylov / 2).min(2 * n);
    }
}

/// m steps of Arnoldi with T; returns the certain roots (λ, displacement part of u),
/// or `None` when too few are certain for `wanted` modes.
fn arnoldi(
    mats: &Matrices,
    lu: &faer::linalg::solvers::PartialPivLu<f64>,
    d_sigma_m: &Mat<f64>,
    sigma: f64,
    m: usize,
    wanted: usize,
) -> Result<Option<Vec<(Complex64, Vec<Complex64>)>>, ModalError> {
    let n = mats.mass.nrows();
    let dim = 2 * n;
    let mut basis = Mat::<f64>::zeros(dim, m + 1);
    let mut h = Mat::<f64>::zeros(m + 1, m);
    // A fixed, non-special start vector keeps the result deterministic.
    let mut norm = 0.0;
    for i in 0..dim {
        let v = 1.0 + ((i * 7919) % 97) as f64 / 97.0;
        basis[(i, 0)] = v;
        norm += v * v;
    }
    let norm = norm.sqrt();
    for i in 0..dim {
        basis[(i, 0)] /= norm;
    }
    let mut rhs = Mat::<f64>::zeros(n, 1);
    let mut w = vec![0.0; dim];
    let mut steps = m;
    for j in 0..m {
        // rhs = −(M v₂ + (D + σM) v₁)
        for i in 0..n {
            let mut acc = 0.0;
            for k in 0..n {
                acc += mats.mass[(i, k)] * basis[(n + k, j)] + d_sigma_m[(i, k)] * basis[(k, j)];
            }
            rhs[(i, 0)] = -acc;
        }
        let x1 = lu.solve(&rhs);
        for i in 0..n {
            w[i] = x1[(i, 0)];
            w[n + i] = basis[(i, j)] + sigma * x1[(i, 0)];
        }
        // Classical Gram–Schmidt, twice (keeps the basis orthogonal to round-off).
        for _ in 0..2 {
            for k in 0..=j {
                let c: f64 = (0..dim).map(|i| basis[(i, k)] * w[i]).sum();
                h[(k, j)] += c;
                for (i, wi) in w.iter_mut().enumerate() {
                    *wi -= c * basis[(i, k)];
                }
            }
        }
        let beta = w.iter().map(|v| v * v).sum::<f64>().sqrt();
        h[(j + 1, j)] = beta;
        if beta <= 1e-14 * (0..=j).map(|k| h[(k, j)].abs()).fold(0.0, f64::max) {
            // Invariant subspace: every Ritz pair of the first j + 1 columns is exact.
            steps = j + 1;
            break;
        }
        for i in 0..dim {
            basis[(i, j + 1)] = w[i] / beta;
        }
    }
    let hm = h.submatrix(0, 0, steps, steps).to_owned();
    let evd = hm.eigen().map_err(|_| ModalError::NoConvergence)?;
    let (theta, s) = (evd.S(), evd.U());
    let beta = h[(steps, steps - 1)];
    // Certain pairs: small residual |β s_m| relative to |θ|.
    let mut certain: Vec<(f64, usize)> = Vec::new();
    let mut uncertain_radius = f64::INFINITY;
    for k in 0..steps {
        let t = theta[k];
        let residual = beta * s[(steps - 1, k)].norm();
        let distance = 1.0 / t.norm(); // |λ − σ|
        if residual <= RESIDUAL_TOLERANCE * t.norm() {
            certain.push((distance, k));
        } else {
            uncertain_radius = uncertain_radius.min(distance);
        }
    }
    // Every root with |λ − σ| below the nearest unconverged Ritz value is found (Krylov
    // spaces of T capture the dominant θ first); so is every root with |λ| < radius − σ.
    let radius = uncertain_radius - sigma;
    let mut out = Vec::new();
    for &(_, k) in &certain {
        let lambda = Complex64::new(sigma, 0.0) + Complex64::new(1.0, 0.0) / theta[k];
        if lambda.norm() >= radius {
            continue;
        }
        let vector: Vec<Complex64> = (0..n)
            .map(|i| (0..steps).map(|c| s[(c, k)] * basis[(i, c)]).sum())
            .collect();
        out.push((lambda, vector));
    }
    // Modes: a conjugate pair counts once.
    let modes = out.iter().filter(|(l, _)| l.im >= 0.0).count();
    if modes < wanted && steps == m && m < 2 * n {
        return Ok(None);
    }
    Ok(Some(out))
}

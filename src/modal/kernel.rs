//! The modal kernel every solver shares: what a solve is asked ([`ModalOptions`])
//! and how it fails ([`ModalError`]); how roots become modes (zero roots to rigid-body
//! modes, real roots to overdamped ones, the upper root of a conjugate pair to an
//! oscillating mode: `RootClass`, `ModeSpace`, `modes_from_roots_in`,
//! `describe`); the real eigen-solution, the mass factor and the frequency scale.
//!
//! Must not: solve anything itself. The solvers (`dense`, `arnoldi`, `continuation`)
//! and their helpers (`sparse`, `cluster`, `crossing`, `verify`) build on this and
//! none of them on another solver's module for these.

use super::{classify, EnergyShares, Mode, Whirl};
use crate::fem::{Matrices, OperatingPoint, System};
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

/// What to compute.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ModalOptions {
    /// Keep the lowest this many modes (after sorting by frequency); `None`: all.
    pub mode_count: Option<usize>,
}

/// Roots with |λ| below this times [`frequency_scale`] are zero: a double zero root
/// (free rigid-body motion) is perturbed by round-off to about √(ε‖A‖), far above ε.
pub(crate) const RIGID_BODY_RELATIVE: f64 = 1e-7;

/// |Im λ| below this times |λ| (ζ > 0.99995) marks a real, overdamped root: equal real
/// roots (one per bearing when c = k·1 s) split under round-off into pairs with small
/// imaginary parts, and a root that damped is not an oscillation worth a frequency.
pub(crate) const REAL_ROOT_RELATIVE: f64 = 1e-2;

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

//! Online update of the lowest modes: continuation of each mode from the last
//! accepted operating point, polished on the quadratic problem, with a dense
//! re-solve whenever a check fails.
//!
//! Owns [`OnlineSolver`], the stateful solver the monitor and the Campbell sweep use
//! when the operating point moves in small steps. It holds the last solution: every
//! tracked mode's eigenvalue λ and right eigenvector φ of
//! P(λ)φ = (λ²M + λD + K)φ = 0, and, per mode, the LU factor of the bordered Jacobian
//!
//! ```text
//! J = [[P(λ₀), P′(λ₀)φ₀], [cᴴ, 0]],   P′(λ) = 2λM + D,   c = φ₀/‖φ₀‖²,
//! ```
//!
//! taken at the last *reference* point (a dense solve, [`super::solve_matrices`]). At a
//! new point each simple mode is found by chord-Newton on F(φ, μ) = [P(μ)φ; cᴴφ − 1]
//! with that fixed J (one pair of triangular solves per step, no factorisation); the
//! residuals of all modes come from three real matrix products. A mode whose chord
//! iteration contracts slowly gets a fresh J at the current iterate (true Newton).
//!
//! # What is reported, and why it equals the dense solve
//!
//! - Accuracy. A simple mode is accepted when the error left after its last step,
//!   ρ/(1 − ρ) times that step with ρ the measured contraction (< [`MAX_CONTRACTION`]),
//!   is below [`STEP_TOLERANCE`] × |μ| (1e-9 relative, three orders inside the 1e-6
//!   promised against the dense solve, whose own round-off on these roots is ~1e-12),
//!   and the shape's below [`SHAPE_TOLERANCE`]. Damping ratios inherit it:
//!   |Δζ| ≤ |Δλ|/|λ|.
//! - Rigid-body modes (a defective double zero root) are not iterated: the stored
//!   null vector φ of K is kept while ‖Kφ‖ and ‖Dφ‖ stay at round-off, which is the
//!   exact condition for q = φ(a + bt) to solve the equations of motion.
//! - Clusters (roots closer than [`CLUSTER_RELATIVE`], e.g. the equal relaxation roots
//!   of c = k·1 s bearings, split only by round-off) have no individually defined
//!   eigenvectors, so Newton is not used on them: each member keeps its value while its
//!   backward error ‖P(λ)φ‖/((|λ|²‖M‖ + |λ|‖D‖ + ‖K‖)‖φ‖) stays below
//!   [`CLUSTER_BACKWARD_ERROR`]; the dense solver resolves them no better, and their
//!   frequencies are compared to 2e-3 only (as `fast` does).
//!
//! # Why no mode is missed
//!
//! The reference is complete (all 2n roots of the dense solve). It tracks the wanted
//! modes plus [`OnlineOptions::guard_modes`] more; the lowest untracked root there has
//! |λ| = R. Roots move continuously with speed and load, so an untracked root can only
//! enter the reported range by crossing the guard band. Each update checks that
//! 1. every tracked simple root converged to a distinct root (no two iterations met on
//!    one root) that is the continuation of its own: it moved less than half its
//!    distance to the nearest other tracked root at the previous point;
//! 2. the drift since the reference, δ = max |λ − λ_ref|/|λ_ref| over the tracked roots,
//!    is below [`OnlineOptions::max_drift`] (a trust region: beyond it, re-reference);
//! 3. the highest reported |λ| is below R·(1 − [`GUARD_FACTOR`]·δ − [`GUARD_MARGIN`]):
//!    an untracked root would have had to move [`GUARD_FACTOR`] times further, relative
//!    to its size, than any tracked root did.
//!
//! Check 3 is an assumption about how differently roots can move (all speed dependence
//! enters through Ω·G and the bearings, all load dependence through the rank-1 mesh
//! springs, which act on the low and the high roots alike), not a proof: a rigorous
//! count of roots inside |λ| < R for the non-normal damped gyroscopic problem would
//! cost a dense Schur form. The trust region bounds how far the assumption is
//! stretched, and any failed check falls back to the dense solve, which also becomes
//! the new reference.

use super::classify::{self, EnergyShares};
use super::solve::{
    describe, normalised, solve_matrices, spin_signs, ModalError, ModalOptions, REAL_ROOT_RELATIVE,
};
use super::{ModalResult, Mode};
use crate::fem::{Dof, Matrices, OperatingPoint, System};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use num_complex::Complex64;

/// A chord or Newton step below this × |μ| ends the iteration (see the module docs).
pub const STEP_TOLERANCE: f64 = 1e-9;
/// Relative accuracy of the shapes (the ∞-norm of the last shape step).
pub const SHAPE_TOLERANCE: f64 = 1e-7;
/// A chord iteration contracting slower than this gets a fresh Jacobian.
pub const MAX_CONTRACTION: f64 = 0.3;
/// Chord steps before the Jacobian is refreshed, then Newton steps before giving up.
const MAX_CHORD_STEPS: usize = 4;
const MAX_NEWTON_STEPS: usize = 5;
/// Roots closer than this (relative) to another root are a cluster (as `fast` has it).
pub const CLUSTER_RELATIVE: f64 = 1e-3;
/// Backward error up to which a cluster member is still a root. The dense solve itself
/// leaves the 9-fold relaxation cluster of the rig at ~2e-9 (its members spread by
/// ~1e-7 relative); a cluster member's frequency is promised to 2e-3 only.
pub const CLUSTER_BACKWARD_ERROR: f64 = 1e-7;
/// ‖Kφ‖/(‖K‖‖φ‖) and ‖Dφ‖/(‖D‖‖φ‖) up to which a rigid-body shape is still free
/// (the dense null vector sits at ~1e-16).
pub const RIGID_BODY_BACKWARD_ERROR: f64 = 1e-10;
/// Check 3 of the module docs: untracked roots may move this many times the largest
/// relative drift of the tracked ones, plus [`GUARD_MARGIN`].
pub const GUARD_FACTOR: f64 = 3.0;
pub const GUARD_MARGIN: f64 = 0.01;

/// Settings of an [`OnlineSolver`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnlineOptions {
    /// Modes reported (the lowest by |λ|, as [`super::solve`] sorts them).
    pub mode_count: usize,
    /// Extra modes tracked above the reported ones (the guard band).
    pub guard_modes: usize,
    /// Trust region: largest relative drift of a tracked root from the reference.
    pub max_drift: f64,
}

impl Default for OnlineOptions {
    fn default() -> Self {
        Self {
            mode_count: 30,
            guard_modes: 6,
            max_drift: 0.05,
        }
    }
}

/// How an update was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UpdateKind {
    /// Continued from the last solution.
    Continued,
    /// Dense solve: no solution yet, the mode count changed, or a check failed.
    Dense(Fallback),
}

/// Why an update fell back to the dense solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fallback {
    /// No previous solution (or a different mode count).
    NoReference,
    /// A mode's iteration did not converge.
    NotConverged,
    /// Two tracked modes reached the same root, or a root jumped to a neighbour's.
    LostTrack,
    /// Drift beyond the trust region.
    Drift,
    /// The guard band may have been crossed (check 3).
    Guard,
    /// A rigid-body mode or cluster member stopped being a root.
    Cluster,
}

/// Counters of an [`OnlineSolver`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct OnlineStats {
    pub continued: u64,
    pub dense: u64,
    /// Jacobians refreshed at a continued point.
    pub refreshed_jacobians: u64,
    /// Chord/Newton steps over all modes and updates.
    pub steps: u64,
}

/// What a tracked root is.
enum Root {
    RigidBody,
    /// A cluster member: kept at its value while its backward error stays small.
    Fixed,
    /// A simple root: chord-Newton with the bordered Jacobian's LU.
    Simple {
        lu: ComplexLu,
        /// Normalisation cᴴφ = 1.
        c: Vec<Complex64>,
    },
}

struct Tracked {
    root: Root,
    lambda: Complex64,
    /// λ at the reference (drift).
    lambda_ref: Complex64,
    /// λ one accepted point earlier (predictor), with the parameter it was at.
    lambda_prev: Option<Complex64>,
    phi: Vec<Complex64>,
    phi_prev: Option<Vec<Complex64>>,
}

struct State {
    count: usize,
    tracked: Vec<Tracked>,
    /// |λ| of the lowest untracked root at the reference.
    untracked_floor: f64,
    /// (speed, load) of the last accepted point and of the one before.
    point: (f64, f64),
    point_prev: Option<(f64, f64)>,
}

/// The stateful online solver (see the module docs). One per stream of operating
/// points; results do not depend on the history beyond round-off (≤ 1e-9 relative).
pub struct OnlineSolver {
    options: OnlineOptions,
    state: Option<State>,
    stats: OnlineStats,
    /// The mass matrix couples no two DOF families (checked once), so energy shares
    /// can come from Mφ, which the residual needs anyway.
    mass_family_diagonal: Option<bool>,
}

impl OnlineSolver {
    pub fn new(options: OnlineOptions) -> Self {
        Self {
            options,
            state: None,
            stats: OnlineStats::default(),
            mass_family_diagonal: None,
        }
    }

    pub fn options(&self) -> &OnlineOptions {
        &self.options
    }

    pub fn stats(&self) -> OnlineStats {
        self.stats
    }

    /// Forgets the last solution: the next update is a dense solve.
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// The lowest `options.mode_count` modes at `op`, and how they were obtained.
    pub fn solve(
        &mut self,
        system: &System,
        op: &OperatingPoint,
    ) -> Result<(ModalResult, UpdateKind), ModalError> {
        let mats = system.matrices(op);
        let spin = spin_signs(system, op);
        if self.mass_family_diagonal.is_none() {
            self.mass_family_diagonal = Some(mass_couples_no_families(&mats));
        }
        let point = (op.speed_rpm, op.load_nm);
        let fallback = match self.state.as_ref() {
            Some(s) if s.count == self.options.mode_count => {
                match self.continue_to(system, &mats, &spin, point) {
                    Ok(modes) => {
                        self.stats.continued += 1;
                        return Ok((result(system, op, modes), UpdateKind::Continued));
                    }
                    Err(f) => f,
                }
            }
            _ => Fallback::NoReference,
        };
        let modes = self.reference(system, &mats, &spin, point)?;
        self.stats.dense += 1;
        Ok((result(system, op, modes), UpdateKind::Dense(fallback)))
    }

    /// A dense solve at `op` that becomes the reference, with the mode count chosen by
    /// `choose` from all the modes there (e.g. enough to cover a frequency band).
    pub fn solve_dense_choosing(
        &mut self,
        system: &System,
        op: &OperatingPoint,
        choose: impl FnOnce(&[Mode]) -> usize,
    ) -> Result<ModalResult, ModalError> {
        let mats = system.matrices(op);
        let spin = spin_signs(system, op);
        if self.mass_family_diagonal.is_none() {
            self.mass_family_diagonal = Some(mass_couples_no_families(&mats));
        }
        let all = solve_matrices(system, &mats, &spin, &ModalOptions::default())?;
        self.options.mode_count = choose(&all);
        let modes = self.adopt_reference(&mats, all, (op.speed_rpm, op.load_nm));
        self.stats.dense += 1;
        Ok(result(system, op, modes))
    }

    /// Dense solve at `point`; it becomes the reference.
    fn reference(
        &mut self,
        system: &System,
        mats: &Matrices,
        spin: &[f64],
        point: (f64, f64),
    ) -> Result<Vec<Mode>, ModalError> {
        self.state = None;
        let all = solve_matrices(system, mats, spin, &ModalOptions::default())?;
        Ok(self.adopt_reference(mats, all, point))
    }

    /// Makes the complete dense solution `all` at `point` the reference; returns the
    /// reported modes.
    fn adopt_reference(
        &mut self,
        mats: &Matrices,
        mut all: Vec<Mode>,
        point: (f64, f64),
    ) -> Vec<Mode> {
        self.state = None;
        let count = self.options.mode_count.min(all.len());
        let tracked_count = (count + self.options.guard_modes).min(all.len());
        let untracked_floor = all
            .get(tracked_count)
            .map_or(f64::INFINITY, |m| m.eigenvalue.norm());
        let lambdas: Vec<Complex64> = all.iter().map(|m| m.eigenvalue).collect();
        let mut tracked = Vec::with_capacity(tracked_count);
        for (k, m) in all.iter().take(tracked_count).enumerate() {
            let lambda = m.eigenvalue;
            let clustered = lambdas.iter().enumerate().any(|(j, &o)| {
                j != k && (o - lambda).norm() <= CLUSTER_RELATIVE * lambda.norm().max(1e-300)
            });
            let phi = m.shape.clone();
            let root = if m.rigid_body {
                Root::RigidBody
            } else if clustered {
                Root::Fixed
            } else {
                let norm2: f64 = phi.iter().map(|v| v.norm_sqr()).sum();
                let c: Vec<Complex64> = phi.iter().map(|v| v / norm2).collect();
                Root::Simple {
                    lu: ComplexLu::factor(bordered(mats, lambda, &phi, &c)),
                    c,
                }
            };
            tracked.push(Tracked {
                root,
                lambda,
                lambda_ref: lambda,
                lambda_prev: None,
                phi,
                phi_prev: None,
            });
        }
        self.state = Some(State {
            count: self.options.mode_count,
            tracked,
            untracked_floor,
            point,
            point_prev: None,
        });
        all.truncate(count);
        all
    }

    /// Continuation from the stored solution; `Err` names the failed check.
    fn continue_to(
        &mut self,
        system: &System,
        mats: &Matrices,
        spin: &[f64],
        point: (f64, f64),
    ) -> Result<Vec<Mode>, Fallback> {
        let options = self.options;
        let family_diagonal = self.mass_family_diagonal.unwrap_or(false);
        let Some(state) = self.state.as_mut() else {
            return Err(Fallback::NoReference);
        };
        let n = mats.mass.nrows();
        let scales = Scales::of(mats);
        // Predictor: linear extrapolation along the last step when the new step goes
        // the same way at a similar size (a run-up, a sweep); else the last solution.
        let extrapolate = state.point_prev.and_then(|prev| {
            let a = (state.point.0 - prev.0, (state.point.1 - prev.1) / 10.0);
            let b = (point.0 - state.point.0, (point.1 - state.point.1) / 10.0);
            let aa = a.0 * a.0 + a.1 * a.1;
            let bb = b.0 * b.0 + b.1 * b.1;
            let ab = a.0 * b.0 + a.1 * b.1;
            (aa > 0.0 && ab > 0.999 * (aa * bb).sqrt() && bb <= 4.0 * aa).then(|| ab / aa)
        });
        let mut lambda: Vec<Complex64> = Vec::with_capacity(state.tracked.len());
        let mut phi: Vec<Vec<Complex64>> = Vec::with_capacity(state.tracked.len());
        for t in &state.tracked {
            match (extrapolate, &t.root, t.lambda_prev, &t.phi_prev) {
                (Some(s), Root::Simple { .. }, Some(lp), Some(pp)) => {
                    lambda.push(t.lambda + (t.lambda - lp) * s);
                    phi.push(t.phi.iter().zip(pp).map(|(a, b)| a + (a - b) * s).collect());
                }
                _ => {
                    lambda.push(t.lambda);
                    phi.push(t.phi.clone());
                }
            }
        }
        // Products with M, D, K of every shape at once: the residual P(μ)φ, the
        // energy shares (Mφ) and the rigid-body/cluster checks all come from them.
        let mut active: Vec<usize> = (0..state.tracked.len()).collect();
        let mut products = Products::new(n, state.tracked.len());
        let mut previous_step = vec![f64::NAN; state.tracked.len()];
        let mut newton_steps = vec![0usize; state.tracked.len()];
        let mut chord_steps = vec![0usize; state.tracked.len()];
        let mut first = true;
        while !active.is_empty() {
            products.compute(mats, &phi, &active);
            let mut still = Vec::new();
            for &k in &active {
                let t = &mut state.tracked[k];
                let (mu, v) = (lambda[k], &mut phi[k]);
                let (mv, dv, kv) = products.get(k);
                let r: Vec<Complex64> = (0..n)
                    .map(|i| mu * mu * mv[i] + mu * dv[i] + kv[i])
                    .collect();
                match &mut t.root {
                    Root::RigidBody => {
                        // K φ = 0 and D φ = 0 keep q = φ(a + bt) a solution.
                        let phin = inf_norm(v);
                        if inf_norm_c(&kv) > RIGID_BODY_BACKWARD_ERROR * scales.k * phin
                            || inf_norm_c(&dv)
                                > RIGID_BODY_BACKWARD_ERROR * scales.d.max(1.0) * phin
                        {
                            return Err(Fallback::Cluster);
                        }
                    }
                    Root::Fixed => {
                        if !first {
                            continue;
                        }
                        if scales.backward_error(mu, &r, v) > CLUSTER_BACKWARD_ERROR {
                            return Err(Fallback::Cluster);
                        }
                    }
                    Root::Simple { lu, c } => {
                        // F = [P(μ)φ; cᴴφ − 1]; J δ = −F.
                        let mut delta: Vec<Complex64> = r.iter().map(|x| -x).collect();
                        let ctphi: Complex64 =
                            c.iter().zip(v.iter()).map(|(a, b)| a.conj() * b).sum();
                        delta.push(Complex64::new(1.0, 0.0) - ctphi);
                        lu.solve_in_place(&mut delta);
                        let dmu = delta[n];
                        for i in 0..n {
                            v[i] += delta[i];
                        }
                        lambda[k] = mu + dmu;
                        self.stats.steps += 1;
                        let step = dmu.norm() / lambda[k].norm().max(1e-300);
                        let shape_step = inf_norm(&delta[..n]) / inf_norm(v).max(1e-300);
                        // Shapes need less accuracy than λ (MAC, energy shares, whirl).
                        let size = step.max(shape_step * STEP_TOLERANCE / SHAPE_TOLERANCE);
                        let ratio = size / previous_step[k]; // NaN after the first step
                        previous_step[k] = size;
                        // Error left after this step: ρ/(1 − ρ) of it, with ρ measured
                        // from the last two steps; after a single step ρ is unknown, so
                        // the step itself must be ten times smaller.
                        let converged = if ratio.is_finite() {
                            ratio <= MAX_CONTRACTION
                                && size * ratio / (1.0 - ratio) <= STEP_TOLERANCE
                        } else {
                            size <= 0.1 * STEP_TOLERANCE
                        };
                        if converged {
                            continue;
                        }
                        if newton_steps[k] > 0 {
                            newton_steps[k] += 1;
                            if newton_steps[k] > MAX_NEWTON_STEPS {
                                return Err(Fallback::NotConverged);
                            }
                            *lu = ComplexLu::factor(bordered(mats, lambda[k], v, c));
                        } else {
                            chord_steps[k] += 1;
                            if chord_steps[k] >= MAX_CHORD_STEPS
                                || (chord_steps[k] >= 2 && ratio > MAX_CONTRACTION)
                            {
                                // Slow chord: Newton from here, with a fresh Jacobian
                                // that also serves the following updates.
                                newton_steps[k] = 1;
                                self.stats.refreshed_jacobians += 1;
                                *lu = ComplexLu::factor(bordered(mats, lambda[k], v, c));
                            }
                        }
                        if !lambda[k].is_finite() {
                            return Err(Fallback::NotConverged);
                        }
                        still.push(k);
                    }
                }
            }
            first = false;
            active = still;
        }
        // Check 1: distinct roots, each the continuation of its own.
        let count = state.tracked.len();
        for k in 0..count {
            if !matches!(state.tracked[k].root, Root::Simple { .. }) {
                continue;
            }
            let old = state.tracked[k].lambda;
            let nearest = (0..count)
                .filter(|&j| j != k)
                .map(|j| (state.tracked[j].lambda - old).norm())
                .fold(f64::INFINITY, f64::min);
            if (lambda[k] - old).norm() > 0.5 * nearest {
                return Err(Fallback::LostTrack);
            }
            for j in 0..k {
                if (lambda[j] - lambda[k]).norm() <= CLUSTER_RELATIVE * lambda[k].norm() {
                    return Err(Fallback::LostTrack);
                }
            }
        }
        // Check 2: the trust region.
        let drift = state
            .tracked
            .iter()
            .zip(&lambda)
            .filter(|(t, _)| matches!(t.root, Root::Simple { .. }))
            .map(|(t, l)| (l - t.lambda_ref).norm() / t.lambda_ref.norm())
            .fold(0.0, f64::max);
        if drift > options.max_drift {
            return Err(Fallback::Drift);
        }
        // Check 3: the guard band.
        let mut order: Vec<usize> = (0..count).collect();
        order.sort_by(|&a, &b| lambda[a].norm().total_cmp(&lambda[b].norm()));
        let reported = state.count.min(count);
        let top = order[..reported]
            .iter()
            .map(|&k| lambda[k].norm())
            .fold(0.0, f64::max);
        if top >= state.untracked_floor * (1.0 - GUARD_FACTOR * drift - GUARD_MARGIN) {
            return Err(Fallback::Guard);
        }
        // Accepted: describe the reported modes and store the new solution.
        let mut modes = Vec::with_capacity(reported);
        if family_diagonal {
            products.compute_mass(mats, &phi, &order[..reported]);
        }
        for &k in &order[..reported] {
            let t = &state.tracked[k];
            let rigid = matches!(t.root, Root::RigidBody);
            let energy = if family_diagonal {
                energy_from_products(&phi[k], products.mass_of(k))
            } else {
                classify::energy_shares(&mats.mass, &phi[k])
            };
            modes.push(describe_root(
                system,
                spin,
                if rigid {
                    Complex64::new(0.0, 0.0)
                } else {
                    lambda[k]
                },
                rigid,
                &phi[k],
                energy,
            ));
        }
        for (k, t) in state.tracked.iter_mut().enumerate() {
            t.lambda_prev = Some(t.lambda);
            t.phi_prev = Some(std::mem::take(&mut t.phi));
            t.lambda = lambda[k];
            t.phi = std::mem::take(&mut phi[k]);
        }
        state.point_prev = Some(state.point);
        state.point = point;
        for (i, m) in modes.iter_mut().enumerate() {
            m.index = i;
        }
        Ok(modes)
    }
}

/// One simple mode at `op` by Newton's method on the quadratic problem from a guess
/// (λ, φ) — e.g. the same mode at a nearby speed — with a fresh bordered Jacobian at
/// every step (quadratic convergence). Converged when the error left after a step,
/// estimated as for [`OnlineSolver`], is below [`STEP_TOLERANCE`]; `NoConvergence`
/// otherwise. Which root it reaches is the caller's to check (e.g. by MAC with the
/// guess): Newton converges to the root nearest the guess only when the guess is close.
pub fn polish_mode(
    system: &System,
    op: &OperatingPoint,
    lambda: Complex64,
    shape: &[Complex64],
) -> Result<Mode, ModalError> {
    let mats = system.matrices(op);
    let n = mats.mass.nrows();
    if shape.len() != n || !lambda.is_finite() || lambda.norm() == 0.0 {
        return Err(ModalError::NoConvergence);
    }
    let norm2: f64 = shape.iter().map(|v| v.norm_sqr()).sum();
    if !(norm2 > 0.0 && norm2.is_finite()) {
        return Err(ModalError::NoConvergence);
    }
    let c: Vec<Complex64> = shape.iter().map(|v| v / norm2).collect();
    let (mut mu, mut phi) = (lambda, shape.to_vec());
    let mut previous = f64::NAN;
    for _ in 0..MAX_NEWTON_STEPS + MAX_CHORD_STEPS {
        let lu = ComplexLu::factor(bordered(&mats, mu, &phi, &c));
        let mut delta = residual(&mats, mu, &phi);
        delta.iter_mut().for_each(|x| *x = -*x);
        let ctphi: Complex64 = c.iter().zip(&phi).map(|(a, b)| a.conj() * b).sum();
        delta.push(Complex64::new(1.0, 0.0) - ctphi);
        lu.solve_in_place(&mut delta);
        mu += delta[n];
        for (p, d) in phi.iter_mut().zip(&delta) {
            *p += d;
        }
        if !mu.is_finite() {
            return Err(ModalError::NoConvergence);
        }
        let size = (delta[n].norm() / mu.norm().max(1e-300)).max(
            inf_norm(&delta[..n]) / inf_norm(&phi).max(1e-300) * STEP_TOLERANCE / SHAPE_TOLERANCE,
        );
        let ratio = size / previous;
        previous = size;
        let converged = if ratio.is_finite() {
            ratio <= MAX_CONTRACTION && size * ratio / (1.0 - ratio) <= STEP_TOLERANCE
        } else {
            size <= 0.1 * STEP_TOLERANCE
        };
        if converged {
            let spin = spin_signs(system, op);
            let energy = classify::energy_shares(&mats.mass, &phi);
            return Ok(describe_root(system, &spin, mu, false, &phi, energy));
        }
    }
    Err(ModalError::NoConvergence)
}

/// P(μ)φ.
fn residual(mats: &Matrices, mu: Complex64, phi: &[Complex64]) -> Vec<Complex64> {
    let n = mats.mass.nrows();
    let mu2 = mu * mu;
    (0..n)
        .map(|i| {
            let mut acc = Complex64::new(0.0, 0.0);
            for (j, p) in phi.iter().enumerate() {
                acc +=
                    (mu2 * mats.mass[(i, j)] + mu * mats.damping[(i, j)] + mats.stiffness[(i, j)])
                        * p;
            }
            acc
        })
        .collect()
}

fn result(system: &System, op: &OperatingPoint, modes: Vec<Mode>) -> ModalResult {
    ModalResult {
        speed_rpm: op.speed_rpm,
        load_nm: op.load_nm,
        dof: system.dof_count(),
        modes,
    }
}

/// [[P(λ), P′(λ)φ], [cᴴ, 0]], row-major, (n + 1)².
fn bordered(mats: &Matrices, lambda: Complex64, phi: &[Complex64], c: &[Complex64]) -> Dense {
    let n = mats.mass.nrows();
    let w = n + 1;
    let mut j = vec![Complex64::new(0.0, 0.0); w * w];
    let l2 = lambda * lambda;
    for row in 0..n {
        let mut pphi = Complex64::new(0.0, 0.0);
        for col in 0..n {
            let (m, d, k) = (
                mats.mass[(row, col)],
                mats.damping[(row, col)],
                mats.stiffness[(row, col)],
            );
            j[row * w + col] = l2 * m + lambda * d + k;
            pphi += (2.0 * lambda * m + d) * phi[col];
        }
        j[row * w + n] = pphi;
    }
    for col in 0..n {
        j[n * w + col] = c[col].conj();
    }
    Dense { n: w, a: j }
}

/// A square complex matrix, row-major.
struct Dense {
    n: usize,
    a: Vec<Complex64>,
}

/// LU with partial pivoting of the bordered Jacobian (faer's; below its parallel
/// threshold, so a factor and its solves stay on the calling thread).
struct ComplexLu {
    lu: faer::linalg::solvers::PartialPivLu<faer::c64>,
}

impl ComplexLu {
    fn factor(m: Dense) -> Self {
        let n = m.n;
        let a = Mat::<faer::c64>::from_fn(n, n, |i, j| m.a[i * n + j]);
        Self {
            lu: a.partial_piv_lu(),
        }
    }

    /// x ← J⁻¹ x.
    fn solve_in_place(&self, x: &mut [Complex64]) {
        use faer::linalg::solvers::SolveCore;
        let mut rhs = faer::MatMut::from_column_major_slice_mut(x, x.len(), 1);
        self.lu
            .solve_in_place_with_conj(faer::Conj::No, rhs.as_mut());
    }
}

/// Norms that make a residual a backward error.
struct Scales {
    m: f64,
    d: f64,
    k: f64,
}

impl Scales {
    fn of(mats: &Matrices) -> Self {
        let inf = |a: &Mat<f64>| {
            (0..a.nrows())
                .map(|i| (0..a.ncols()).map(|j| a[(i, j)].abs()).sum::<f64>())
                .fold(0.0, f64::max)
        };
        Self {
            m: inf(&mats.mass),
            d: inf(&mats.damping),
            k: inf(&mats.stiffness),
        }
    }

    fn backward_error(&self, mu: Complex64, r: &[Complex64], phi: &[Complex64]) -> f64 {
        let a = mu.norm();
        let denom = (a * a * self.m + a * self.d + self.k) * inf_norm(phi);
        inf_norm_c(r) / denom.max(1e-300)
    }
}

fn inf_norm(v: &[Complex64]) -> f64 {
    v.iter().map(|x| x.norm_sqr()).fold(0.0, f64::max).sqrt()
}

fn inf_norm_c(v: &[Complex64]) -> f64 {
    inf_norm(v)
}

/// M φ, D φ, K φ for many φ by three real matrix products (real and imaginary parts
/// as separate columns).
struct Products {
    n: usize,
    /// Column of each tracked mode's real part in the last product (imaginary: +1).
    column: Vec<Option<usize>>,
    mv: Mat<f64>,
    dv: Mat<f64>,
    kv: Mat<f64>,
}

impl Products {
    fn new(n: usize, count: usize) -> Self {
        Self {
            n,
            column: vec![None; count],
            mv: Mat::zeros(0, 0),
            dv: Mat::zeros(0, 0),
            kv: Mat::zeros(0, 0),
        }
    }

    fn compute(&mut self, mats: &Matrices, phi: &[Vec<Complex64>], which: &[usize]) {
        self.compute_some(mats, phi, which, true);
    }

    /// Mφ only (D φ and K φ are left stale: only [`Self::mass_of`] may follow).
    fn compute_mass(&mut self, mats: &Matrices, phi: &[Vec<Complex64>], which: &[usize]) {
        self.compute_some(mats, phi, which, false);
    }

    fn compute_some(
        &mut self,
        mats: &Matrices,
        phi: &[Vec<Complex64>],
        which: &[usize],
        all: bool,
    ) {
        let n = self.n;
        let x = Mat::<f64>::from_fn(n, 2 * which.len(), |i, c| {
            let v = phi[which[c / 2]][i];
            if c % 2 == 0 {
                v.re
            } else {
                v.im
            }
        });
        self.column.iter_mut().for_each(|c| *c = None);
        for (c, &k) in which.iter().enumerate() {
            self.column[k] = Some(2 * c);
        }
        // Sequential: these products are small, and a sweep runs one chunk per core.
        let product = |a: &Mat<f64>| {
            let mut out = Mat::<f64>::zeros(n, x.ncols());
            matmul(out.as_mut(), Accum::Replace, a, &x, 1.0, Par::Seq);
            out
        };
        self.mv = product(&mats.mass);
        if all {
            self.dv = product(&mats.damping);
            self.kv = product(&mats.stiffness);
        }
    }

    /// Mφ of tracked mode `k` (zeros if it was not in the last product).
    fn mass_of(&self, k: usize) -> Vec<Complex64> {
        match self.column[k] {
            Some(c) => (0..self.n)
                .map(|i| Complex64::new(self.mv[(i, c)], self.mv[(i, c + 1)]))
                .collect(),
            None => vec![Complex64::new(0.0, 0.0); self.n],
        }
    }

    /// (Mφ, Dφ, Kφ) of tracked mode `k` (zeros if it was not in the last product).
    fn get(&self, k: usize) -> (Vec<Complex64>, Vec<Complex64>, Vec<Complex64>) {
        let Some(c) = self.column[k] else {
            let z = vec![Complex64::new(0.0, 0.0); self.n];
            return (z.clone(), z.clone(), z);
        };
        let col = |a: &Mat<f64>| -> Vec<Complex64> {
            (0..self.n)
                .map(|i| Complex64::new(a[(i, c)], a[(i, c + 1)]))
                .collect()
        };
        (col(&self.mv), col(&self.dv), col(&self.kv))
    }
}

/// True when M has no entry between DOFs of different families.
fn mass_couples_no_families(mats: &Matrices) -> bool {
    let n = mats.mass.nrows();
    (0..n).all(|i| {
        (0..n).all(|j| {
            Dof::of_index(i).family() == Dof::of_index(j).family() || mats.mass[(i, j)] == 0.0
        })
    })
}

/// [`classify::energy_shares`] from a precomputed Mφ (valid when M couples no families).
fn energy_from_products(phi: &[Complex64], mphi: Vec<Complex64>) -> EnergyShares {
    let mut e = [0.0f64; 3];
    for (i, (p, m)) in phi.iter().zip(&mphi).enumerate() {
        e[classify::family_index(Dof::of_index(i).family())] += (p.conj() * m).re;
    }
    classify::shares_of(e)
}

/// A [`Mode`] from a converged root by the dense solver's rules (real roots
/// overdamped, zero roots rigid-body), shape scaled as the dense solver does.
fn describe_root(
    system: &System,
    spin: &[f64],
    lambda: Complex64,
    rigid_body: bool,
    phi: &[Complex64],
    energy: EnergyShares,
) -> Mode {
    let is_real = rigid_body || lambda.im.abs() <= REAL_ROOT_RELATIVE * lambda.norm();
    describe(
        system,
        spin,
        lambda,
        is_real,
        rigid_body,
        normalised(phi.to_vec()),
        energy,
    )
}

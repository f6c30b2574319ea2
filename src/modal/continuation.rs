//! Continuation of the lowest modes from the last accepted operating point, with a
//! dense re-solve whenever a check fails.
//!
//! Owns [`Continuation`], the stateful solver the modal session uses on small models
//! when the operating point moves in small steps (the monitor, Campbell sweeps). It
//! holds the last solution of P(λ)φ = (λ²M + λD + K)φ = 0 for the wanted modes plus a
//! guard band, taken at a *reference* point (a complete dense solve,
//! [`super::dense::solve_sparse`]) and carried from point to point. At a new point:
//!
//! - a **simple root** (no other root within [`CLUSTER_RELATIVE`] at the reference) is
//!   found by chord-Newton on F(φ, μ) = [P(μ)φ; cᴴφ − 1] with the LU of the bordered
//!   Jacobian J = [[P(λ₀), P′(λ₀)φ₀], [cᴴ, 0]] taken at the reference (one pair of
//!   triangular solves a step; a slow chord gets a fresh J: true Newton). It is
//!   accepted when its relative residual ‖P(μ)φ‖/(|μ|²‖Mφ‖ + |μ|‖Dφ‖ + ‖Kφ‖) is at
//!   [`verify::CONVERGED_RESIDUAL`] (1e-9, three orders inside the 1e-6 promised
//!   against the dense solve; the residual, not a step-size estimate, is the test);
//! - a **cluster** (roots within [`CLUSTER_RELATIVE`] of each other at the reference:
//!   the near-degenerate whirl pairs of a rotor at low speed, the equal relaxation
//!   roots of c = k·1 s bearings) has no individually well-defined eigenvectors, so
//!   Newton is not used on it: the cluster is followed as one invariant subspace by
//!   block inverse iteration and Rayleigh–Ritz (`modal::cluster::resolve`, with the
//!   LU of P(σ) at the reference), until its Ritz values stop moving (1e-11 relative).
//!   A cluster that splits as the speed rises splits inside that subspace, so each
//!   member follows its own root; an exactly degenerate one keeps the split basis;
//! - a **rigid-body mode** (a defective double zero root) is kept while ‖Kφ‖ and ‖Dφ‖
//!   stay at round-off, the exact condition for q = φ(a + bt) to solve the equations.
//!
//! # Why no mode is missed
//!
//! The reference is complete: all 2n roots, or (past
//! [`super::session::FIRST_ANSWER_ARNOLDI_DOF`], [`Continuation::adopt_lowest`]) a
//! verified Arnoldi answer that is a complete lowest set reaching at least one root
//! past the tracked ones. It tracks the wanted modes plus
//! [`ContinuationOptions::guard_modes`] more (and whole clusters at the edge); the
//! lowest untracked root there has |λ| = R. Roots move continuously with speed and
//! load, so an untracked root can only enter the reported range by crossing the guard
//! band. Each update checks that
//! 1. every tracked root converged to a distinct root that is the continuation of its
//!    own (it moved less than half its distance to the nearest other tracked root);
//! 2. the drift since the reference, δ = max |λ − λ_ref|/|λ_ref| over the tracked
//!    roots, is below [`ContinuationOptions::max_drift`] (a trust region);
//! 3. the highest reported |λ| is below R·(1 − [`GUARD_FACTOR`]·δ − [`GUARD_MARGIN`]):
//!    an untracked root would have had to move [`GUARD_FACTOR`] times further,
//!    relative to its size, than any tracked root did.
//!
//! Check 3 is an assumption about how differently roots move (all speed dependence
//! enters through Ω·G and the bearings, all load dependence through the rank-1 mesh
//! springs), not a proof; the trust region bounds how far it is stretched, any failed
//! check falls back to the dense solve (which becomes the new reference), and the
//! session verifies every returned mode independently ([`super::verify`]).
//! `tests/physics/modal_session.rs` holds the whole thing to the dense solve over random
//! sweeps.

use super::classify::{self, EnergyShares};
use super::cluster::{self, DenseComplexLu, DenseShifted};
use super::crossing::bordered;
use super::dense::solve_sparse;
use super::kernel::{describe, normalised, spin_signs, ModalError, REAL_ROOT_RELATIVE};
use super::sparse::{ComplexFactor, Solves, SparseSpace};
use super::{verify, ModalOptions, ModalResult, Mode};
use crate::fem::{Matrices, OperatingPoint, SparseMatrices, System};
use num_complex::Complex64;
use std::collections::VecDeque;

/// Accepted points before the last one that the predictor fits its model to.
const PREDICTOR_HISTORY: usize = 6;
/// Largest Σ|wᵢ| of the predictor's weights ([`predictor_weights`]).
const MAX_PREDICTOR_GAIN: f64 = 8.0;
/// A predictor direction whose column keeps less than this fraction of its norm off
/// the span of the others is not fitted.
const PREDICTOR_DEPENDENCE: f64 = 0.05;
/// A chord iteration contracting slower than this gets a fresh Jacobian.
pub const MAX_CONTRACTION: f64 = 0.3;
/// Chord steps before the Jacobian is refreshed, then Newton steps before giving up.
const MAX_CHORD_STEPS: usize = 4;
const MAX_NEWTON_STEPS: usize = 5;
/// Roots closer than this (relative) to another root at the reference are followed as
/// one cluster. Farther apart, chord-Newton tells them apart (a predictor in a sweep is
/// off by far less), and check 1 catches a jump to a neighbour.
pub const CLUSTER_RELATIVE: f64 = 1e-5;
/// A cluster member this far (relative) from every other member is polished by Newton
/// after the subspace step: the Ritz values of the subspace are only as accurate as the
/// backward error lets a badly scaled problem be (rotations and translations in one
/// vector), while Newton's step measures the error itself.
const POLISH_SEPARATION: f64 = 1e-7;
/// Overdamped (real-class) roots closer than this (relative) are one cluster: a pair
/// about to coalesce into a critically damped mode, or just split from one, is
/// near-defective, where Newton's Jacobian is nearly singular and a Newton iteration
/// started on the real axis cannot leave it for the complex pair the roots become.
/// Farther apart, Newton follows each; if they coalesce before the next reference,
/// Newton stops converging and the dense solve re-references with them grouped.
pub const REAL_CLUSTER_RELATIVE: f64 = 1e-3;
/// ‖Kφ‖/(‖K‖‖φ‖) and ‖Dφ‖/(‖D‖‖φ‖) up to which a rigid-body shape is still free
/// (the dense null vector sits at ~1e-16).
pub const RIGID_BODY_BACKWARD_ERROR: f64 = 1e-10;
/// Check 3 of the module docs: untracked roots may move this many times the largest
/// relative drift of the tracked ones, plus [`GUARD_MARGIN`].
pub const GUARD_FACTOR: f64 = 3.0;
pub const GUARD_MARGIN: f64 = 0.01;

/// Settings of a [`Continuation`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContinuationOptions {
    /// Modes reported (the lowest by |λ|, as [`super::solve`] sorts them).
    pub mode_count: usize,
    /// Extra modes tracked above the reported ones (the guard band).
    pub guard_modes: usize,
    /// Trust region: largest relative drift of a tracked root from the reference.
    pub max_drift: f64,
}

impl Default for ContinuationOptions {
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
    /// A cluster did not settle, or a rigid-body mode stopped being free.
    Cluster,
    /// A root crossed between oscillating and overdamped (|Im λ| against 1e-2 |λ|):
    /// the dense solve counts such a pair as one mode on one side and two on the other,
    /// so the modes are counted afresh.
    ClassChange,
}

impl Fallback {
    /// Name in logs and `--timing`.
    pub fn as_str(self) -> &'static str {
        match self {
            Fallback::NoReference => "no_reference",
            Fallback::NotConverged => "not_converged",
            Fallback::LostTrack => "lost_track",
            Fallback::Drift => "drift",
            Fallback::Guard => "guard",
            Fallback::Cluster => "cluster",
            Fallback::ClassChange => "class_change",
        }
    }
}

/// Counters of a [`Continuation`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ContinuationStats {
    pub continued: u64,
    pub dense: u64,
    /// Jacobians refreshed at a continued point.
    pub refreshed_jacobians: u64,
    /// Chord/Newton steps over all simple modes and updates.
    pub steps: u64,
    /// Cluster subspace iterations run.
    pub cluster_updates: u64,
}

/// What a tracked root is.
enum Root {
    RigidBody,
    /// A simple root: chord-Newton with the bordered Jacobian's LU.
    Simple {
        lu: Box<BorderedLu>,
        /// Normalisation cᴴφ = 1.
        c: Vec<Complex64>,
    },
    /// A member of cluster `group`.
    Member {
        group: usize,
    },
}

/// Models above this many DOF factor the bordered Jacobian of a simple root through a
/// sparse LU of P(σ) (block elimination, `BorderedLu::Sparse`); smaller ones factor
/// the (n+1)² matrix densely, which there costs less than the sparse analysis.
pub const SPARSE_JACOBIAN_MIN_DOF: usize = 120;

/// Relative distance of the sparse Jacobian's shift σ from the root it is formed at:
/// P(λ) is singular at a root, so the block elimination factors P(σ) next to it.
/// 1e-7 keeps P(σ)'s condition near 1e7 (the cancellation in x = x₀ − t·y loses about
/// that much of the 1e-16 working precision, far below the chord's own tolerance)
/// while the chord's contraction, of order |σ − λ|/|λ|, stays negligible.
const SPARSE_JACOBIAN_SHIFT: f64 = 1e-7;

/// The factored bordered Jacobian J = [P(μ), P′(μ)φ; cᴴ, 0] of a simple root
/// (chord-Newton's, module docs).
pub(super) enum BorderedLu {
    /// The (n+1)² matrix, dense LU.
    Dense(DenseComplexLu),
    /// Block elimination on a sparse LU of P(σ), σ = μ(1 + [`SPARSE_JACOBIAN_SHIFT`]):
    /// with y = P(σ)⁻¹w, w = P′(μ)φ, the system [P(σ), w; cᴴ, 0][x; t] = [f; g] is
    /// x₀ = P(σ)⁻¹f, t = (cᴴx₀ − g)/(cᴴy), x = x₀ − t·y. One sparse solve per step.
    Sparse {
        lu: Box<ComplexFactor>,
        y: Vec<Complex64>,
        c_y: Complex64,
    },
}

impl BorderedLu {
    /// J at (μ, φ) with normalisation c: sparse where `space` is given (the system's
    /// matrices at the current point) and the block elimination is well posed, dense
    /// otherwise.
    fn factor(
        mats: &Matrices,
        space: Option<&SparseSpace>,
        mu: Complex64,
        phi: &[Complex64],
        c: &[Complex64],
    ) -> BorderedLu {
        if let Some(space) = space {
            if let Some(sparse) = Self::sparse(space, mu, phi, c, Solves::Many) {
                return sparse;
            }
        }
        BorderedLu::Dense(DenseComplexLu::factor(bordered(mats, mu, phi, c)))
    }

    /// As [`BorderedLu::factor`], the dense matrices made only if the dense LU serves.
    fn factor_on_demand(
        mats: &DenseOnDemand<'_>,
        space: Option<&SparseSpace>,
        mu: Complex64,
        phi: &[Complex64],
        c: &[Complex64],
    ) -> BorderedLu {
        if let Some(sparse) = space.and_then(|space| Self::sparse(space, mu, phi, c, Solves::Many))
        {
            return sparse;
        }
        Self::factor(mats.get(), None, mu, phi, c)
    }

    /// J by block elimination on a sparse LU of P(σ) next to μ; None when that LU or
    /// the elimination is not well posed.
    pub(super) fn sparse(
        space: &SparseSpace,
        mu: Complex64,
        phi: &[Complex64],
        c: &[Complex64],
        solves: Solves,
    ) -> Option<BorderedLu> {
        let sigma = mu * (1.0 + SPARSE_JACOBIAN_SHIFT);
        let lu = space.owned_complex_lu(sigma, solves).ok()?;
        let n = phi.len();
        let mats = &space.mats;
        // w = P′(μ)φ = (2μM + D)φ.
        let (mut m_phi, mut d_phi) = (
            vec![Complex64::new(0.0, 0.0); n],
            vec![Complex64::new(0.0, 0.0); n],
        );
        mats.pattern.mul_add(&mats.mass, phi, &mut m_phi);
        mats.pattern.mul_add(&mats.damping, phi, &mut d_phi);
        let mut y: Vec<Complex64> = (0..n).map(|i| 2.0 * mu * m_phi[i] + d_phi[i]).collect();
        lu.solve_in_place(&mut y);
        let c_y: Complex64 = c.iter().zip(&y).map(|(a, b)| a.conj() * b).sum();
        (y.iter().all(|v| v.is_finite()) && c_y.is_finite() && c_y.norm() > 0.0).then(|| {
            BorderedLu::Sparse {
                lu: Box::new(lu),
                y,
                c_y,
            }
        })
    }

    /// [x; t] ← J⁻¹ [f; g] (`rhs` has n + 1 entries), `c` the normalisation J was
    /// factored with.
    pub(super) fn solve_in_place(&self, rhs: &mut [Complex64], c: &[Complex64]) {
        match self {
            BorderedLu::Dense(lu) => lu.solve_in_place(rhs),
            BorderedLu::Sparse { lu, y, c_y } => {
                let n = y.len();
                let g = rhs[n];
                let x = &mut rhs[..n];
                lu.solve_in_place(x);
                let c_x: Complex64 = c.iter().zip(x.iter()).map(|(a, b)| a.conj() * b).sum();
                let t = (c_x - g) / c_y;
                for (xi, yi) in x.iter_mut().zip(y) {
                    *xi -= t * yi;
                }
                rhs[n] = t;
            }
        }
    }
}

/// The dense matrices of one point, made the first time a dense step asks for them: a
/// continued point that needs none (every root on sparse Jacobians, no cluster step on
/// dense matrices) costs no O(n²) work.
struct DenseOnDemand<'a> {
    sparse: &'a SparseMatrices,
    dense: std::cell::OnceCell<Matrices>,
}

impl<'a> DenseOnDemand<'a> {
    fn new(sparse: &'a SparseMatrices) -> Self {
        Self {
            sparse,
            dense: std::cell::OnceCell::new(),
        }
    }

    fn get(&self) -> &Matrices {
        self.dense.get_or_init(|| self.sparse.to_dense())
    }
}

/// The sparse space of `sparse` when the model is large enough for sparse Jacobians
/// ([`SPARSE_JACOBIAN_MIN_DOF`]); None otherwise or when it cannot be analysed (the
/// dense Jacobians then serve).
pub(super) fn jacobian_space(sparse: &SparseMatrices) -> Option<SparseSpace> {
    (sparse.pattern.n >= SPARSE_JACOBIAN_MIN_DOF)
        .then(|| SparseSpace::without_mass_check(sparse.clone()).ok())
        .flatten()
}

struct Tracked {
    root: Root,
    lambda: Complex64,
    /// λ at the reference (drift).
    lambda_ref: Complex64,
    phi: Vec<Complex64>,
    /// (λ, φ) at the earlier accepted points of [`State::past_points`], newest first
    /// (the predictor's history).
    past: VecDeque<(Complex64, Vec<Complex64>)>,
}

/// How a cluster's correction equation is preconditioned: P(σ) factored at the
/// reference next to it, in real arithmetic for a cluster of real-class roots.
enum Shift {
    Complex(DenseShifted),
    Real(cluster::RealShifted),
}

/// A cluster: its members (positions in `State::tracked`) and its preconditioner.
struct Group {
    members: Vec<usize>,
    shift: Shift,
    /// Every member a real (overdamped) root at the reference.
    real: bool,
    /// Worst backward error of the members in the dense solve at the reference.
    floor: f64,
    /// Largest distance of a member from the members' mean at the reference, relative.
    spread: f64,
}

struct State {
    count: usize,
    tracked: Vec<Tracked>,
    groups: Vec<Group>,
    /// |λ| of the lowest untracked root at the reference.
    untracked_floor: f64,
    /// (speed, load) of the last accepted point.
    point: (f64, f64),
    /// (speed, load) of the accepted points before it, newest first, at most
    /// [`PREDICTOR_HISTORY`].
    past_points: VecDeque<(f64, f64)>,
}

/// The stateful continuation solver (see the module docs). One per stream of
/// operating points; results do not depend on the history beyond round-off.
pub struct Continuation {
    options: ContinuationOptions,
    state: Option<State>,
    stats: ContinuationStats,
    /// The mass matrix couples no two DOF families (checked once), so energy shares
    /// can come from Mφ, which the residual needs anyway.
    mass_family_diagonal: Option<bool>,
}

impl Continuation {
    pub fn new(options: ContinuationOptions) -> Self {
        Self {
            options,
            state: None,
            stats: ContinuationStats::default(),
            mass_family_diagonal: None,
        }
    }

    pub fn options(&self) -> &ContinuationOptions {
        &self.options
    }

    pub fn stats(&self) -> ContinuationStats {
        self.stats
    }

    /// Simple roots of the held reference (each chord-Newton's Jacobian is one LU).
    pub fn simple_root_count(&self) -> usize {
        self.state.as_ref().map_or(0, |s| {
            s.tracked
                .iter()
                .filter(|t| matches!(t.root, Root::Simple { .. }))
                .count()
        })
    }

    /// True when a reference is held (the next update may continue).
    pub fn has_reference(&self) -> bool {
        self.state.is_some()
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
        let sparse = system.sparse_matrices(op);
        let spin = spin_signs(system, op);
        self.check_families(&sparse);
        let on_demand = DenseOnDemand::new(&sparse);
        let point = (op.speed_rpm, op.load_nm);
        let fallback = match self.state.as_ref() {
            Some(s) if s.count == self.options.mode_count => {
                match self.continue_to(system, &sparse, &on_demand, &spin, point) {
                    Ok(modes) => {
                        self.stats.continued += 1;
                        return Ok((result(system, op, modes), UpdateKind::Continued));
                    }
                    Err(f) => f,
                }
            }
            _ => Fallback::NoReference,
        };
        tracing::trace!(
            speed_rpm = op.speed_rpm,
            load_nm = op.load_nm,
            reason = fallback.as_str(),
            "continuation falls back to the dense solve"
        );
        let all = solve_sparse(system, &sparse, &spin, &ModalOptions::default())?;
        let modes = self.adopt_reference(system, &sparse, on_demand.get(), all, point);
        self.stats.dense += 1;
        Ok((result(system, op, modes), UpdateKind::Dense(fallback)))
    }

    /// The continuation from the held reference to `op`, without a fallback: `Err`
    /// names the failed check (or [`Fallback::NoReference`]), and the caller chooses
    /// what replaces the answer (the session: Arnoldi past
    /// [`super::session::FIRST_ANSWER_ARNOLDI_DOF`], whose answer becomes the next
    /// reference through [`Continuation::adopt_lowest`]).
    pub fn try_continue(
        &mut self,
        system: &System,
        op: &OperatingPoint,
    ) -> Result<ModalResult, Fallback> {
        if self
            .state
            .as_ref()
            .is_none_or(|s| s.count != self.options.mode_count)
        {
            return Err(Fallback::NoReference);
        }
        let sparse = system.sparse_matrices(op);
        let spin = spin_signs(system, op);
        self.check_families(&sparse);
        let mats = DenseOnDemand::new(&sparse);
        let modes = self.continue_to(system, &sparse, &mats, &spin, (op.speed_rpm, op.load_nm))?;
        self.stats.continued += 1;
        Ok(result(system, op, modes))
    }

    /// True when `lowest`, a complete lowest set at one point (the lowest roots by |λ|
    /// with none left out, e.g. a verified Arnoldi answer), can serve as a reference
    /// reporting its lowest `count`: it holds the guard band and at least one root above
    /// it (the untracked floor of check 3), or every root of the model (`all_modes`).
    pub fn can_adopt(&self, lowest: &[Mode], count: usize, all_modes: bool) -> bool {
        let count = count.min(lowest.len());
        all_modes || tracked_count(lowest, count, self.options.guard_modes) < lowest.len()
    }

    /// Makes `lowest` at `op` the reference (see [`Continuation::can_adopt`]; a set
    /// that does not pass it is not adopted and the next update has no reference),
    /// reporting its lowest `count` modes, which are returned. The set comes from
    /// another solver (Arnoldi): its roots seed the chord-Newton iterations and the
    /// cluster subspaces as a dense reference's would, and the check-3 floor is the
    /// lowest root above the tracked ones in it.
    pub fn adopt_lowest(
        &mut self,
        system: &System,
        op: &OperatingPoint,
        lowest: Vec<Mode>,
        count: usize,
        all_modes: bool,
    ) -> ModalResult {
        if !self.can_adopt(&lowest, count, all_modes) {
            self.state = None;
            let mut modes = lowest;
            modes.truncate(count);
            return result(system, op, modes);
        }
        let sparse = system.sparse_matrices(op);
        let mats = sparse.to_dense();
        self.check_families(&sparse);
        self.options.mode_count = count;
        let modes =
            self.adopt_reference(system, &sparse, &mats, lowest, (op.speed_rpm, op.load_nm));
        result(system, op, modes)
    }

    /// A dense solve at `op` that becomes the reference, with the mode count chosen by
    /// `choose` from all the modes there (e.g. enough to cover a frequency band).
    pub fn solve_dense_choosing(
        &mut self,
        system: &System,
        op: &OperatingPoint,
        choose: impl FnOnce(&[Mode]) -> usize,
    ) -> Result<ModalResult, ModalError> {
        let sparse = system.sparse_matrices(op);
        let mats = sparse.to_dense();
        let spin = spin_signs(system, op);
        self.check_families(&sparse);
        let all = solve_sparse(system, &sparse, &spin, &ModalOptions::default())?;
        self.options.mode_count = choose(&all);
        let modes = self.adopt_reference(system, &sparse, &mats, all, (op.speed_rpm, op.load_nm));
        self.stats.dense += 1;
        Ok(result(system, op, modes))
    }

    fn check_families(&mut self, sparse: &SparseMatrices) {
        if self.mass_family_diagonal.is_none() {
            self.mass_family_diagonal = Some(mass_couples_no_families(sparse));
        }
    }

    /// Makes the complete dense solution `all` at `point` the reference; returns the
    /// reported modes.
    fn adopt_reference(
        &mut self,
        system: &System,
        sparse: &SparseMatrices,
        mats: &Matrices,
        mut all: Vec<Mode>,
        point: (f64, f64),
    ) -> Vec<Mode> {
        self.state = None;
        let count = self.options.mode_count.min(all.len());
        let tracked_count = tracked_count(&all, count, self.options.guard_modes);
        let untracked_floor = all
            .get(tracked_count)
            .map_or(f64::INFINITY, |m| m.eigenvalue.norm());
        let (group_of, clusters) = clusters_among(&all[..tracked_count]);
        let (group_index, groups) = cluster_groups(sparse, mats, &all, clusters);
        let space = jacobian_space(sparse);
        let tracked = all
            .iter()
            .take(tracked_count)
            .enumerate()
            .map(|(k, m)| {
                tracked_at_reference(
                    mats,
                    space.as_ref(),
                    m,
                    group_of[k].and_then(|g| group_index[g]),
                )
            })
            .collect();
        let _ = system;
        self.state = Some(State {
            count: self.options.mode_count,
            tracked,
            groups,
            untracked_floor,
            point,
            past_points: VecDeque::new(),
        });
        all.truncate(count);
        all
    }

    /// Continuation from the stored solution; `Err` names the failed check.
    fn continue_to(
        &mut self,
        system: &System,
        sparse: &SparseMatrices,
        mats: &DenseOnDemand<'_>,
        spin: &[f64],
        point: (f64, f64),
    ) -> Result<Vec<Mode>, Fallback> {
        let options = self.options;
        let family_diagonal = self.mass_family_diagonal.unwrap_or(false);
        let Some(state) = self.state.as_mut() else {
            return Err(Fallback::NoReference);
        };
        let (mut lambda, mut phi) = predict(state, point);
        let mut products = Products::new(sparse, state.tracked.len());
        check_rigid_bodies(state, sparse, &phi, &mut products)?;
        newton_simple_roots(
            state,
            mats,
            &mut lambda,
            &mut phi,
            &mut products,
            &mut self.stats,
        )?;
        let mut clusters = ClusterStep {
            system,
            sparse,
            mats,
            gyroscopic: None,
        };
        for group in &state.groups {
            let pairs = clusters.follow(state, group, &lambda, &phi)?;
            self.stats.cluster_updates += 1;
            polish_members(
                mats.get(),
                group,
                pairs,
                &mut lambda,
                &mut phi,
                &mut self.stats,
            )?;
        }
        check_classes(state, &lambda)?;
        check_tracks(state, &lambda)?;
        let drift = check_drift(state, &lambda, options.max_drift)?;
        let order = check_guard(state, &lambda, drift)?;
        // Accepted: describe the reported modes and store the new solution.
        let reported = &order[..state.count.min(order.len())];
        let energies = reported_energies(sparse, &phi, reported, family_diagonal, &mut products);
        let mut modes: Vec<Mode> = reported
            .iter()
            .zip(energies)
            .map(|(&k, energy)| {
                let rigid = matches!(state.tracked[k].root, Root::RigidBody);
                let l = if rigid {
                    Complex64::new(0.0, 0.0)
                } else {
                    lambda[k]
                };
                describe_root(system, spin, l, rigid, &phi[k], energy)
            })
            .collect();
        state.accept(lambda, phi, point);
        for (i, m) in modes.iter_mut().enumerate() {
            m.index = i;
        }
        Ok(modes)
    }
}

/// Two roots near enough at the reference to be followed as one cluster.
fn near_modes(a: &Mode, b: &Mode) -> bool {
    let relative = if a.overdamped && b.overdamped {
        REAL_CLUSTER_RELATIVE
    } else {
        CLUSTER_RELATIVE
    };
    let (a, b) = (a.eigenvalue, b.eigenvalue);
    (a - b).norm() <= relative * a.norm().max(b.norm()).max(1e-300)
}

/// How many of the lowest roots `all` to track for `count` reported ones: the guard
/// band, extended while the next root is a cluster partner of the last tracked one
/// (whole clusters are tracked).
fn tracked_count(all: &[Mode], count: usize, guard_modes: usize) -> usize {
    let mut tracked_count = (count + guard_modes).min(all.len());
    while tracked_count > 0
        && tracked_count < all.len()
        && !all[tracked_count].rigid_body
        && near_modes(&all[tracked_count], &all[tracked_count - 1])
    {
        tracked_count += 1;
    }
    tracked_count
}

/// Clusters among the non-rigid roots of `tracked`: connected components of
/// [`near_modes`]. Per root its component (None: simple or rigid), and the
/// components' members, some emptied by merges.
fn clusters_among(tracked: &[Mode]) -> (Vec<Option<usize>>, Vec<Vec<usize>>) {
    let mut group_of: Vec<Option<usize>> = vec![None; tracked.len()];
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for k in 0..tracked.len() {
        if tracked[k].rigid_body {
            continue;
        }
        for j in 0..k {
            if tracked[j].rigid_body || !near_modes(&tracked[j], &tracked[k]) {
                continue;
            }
            match (group_of[j], group_of[k]) {
                (Some(g), None) => {
                    group_of[k] = Some(g);
                    groups[g].push(k);
                }
                (Some(g), Some(h)) if g != h => {
                    let moved = std::mem::take(&mut groups[h]);
                    for &m in &moved {
                        group_of[m] = Some(g);
                    }
                    groups[g].extend(moved);
                }
                (None, None) => {
                    group_of[j] = Some(groups.len());
                    group_of[k] = Some(groups.len());
                    groups.push(vec![j, k]);
                }
                _ => {}
            }
        }
    }
    (group_of, groups)
}

/// The non-empty `clusters` as [`Group`]s with their preconditioners, and for each
/// cluster its position among them.
fn cluster_groups(
    sparse: &SparseMatrices,
    mats: &Matrices,
    all: &[Mode],
    clusters: Vec<Vec<usize>>,
) -> (Vec<Option<usize>>, Vec<Group>) {
    let mut group_index: Vec<Option<usize>> = vec![None; clusters.len()];
    let mut kept_groups = Vec::new();
    for (g, members) in clusters.into_iter().enumerate() {
        if members.is_empty() {
            continue;
        }
        group_index[g] = Some(kept_groups.len());
        kept_groups.push(Group::at_reference(sparse, mats, all, members));
    }
    (group_index, kept_groups)
}

impl Group {
    /// The cluster of roots `members` of the dense solution `all`, preconditioned by
    /// P(σ) at a shift next to the members' mean.
    fn at_reference(
        sparse: &SparseMatrices,
        mats: &Matrices,
        all: &[Mode],
        members: Vec<usize>,
    ) -> Group {
        let values: Vec<Complex64> = members.iter().map(|&m| all[m].eigenvalue).collect();
        let centre = values.iter().sum::<Complex64>() / values.len() as f64;
        let spread = values
            .iter()
            .map(|v| (v - centre).norm())
            .fold(0.0, f64::max)
            / centre.norm().max(1e-300);
        let real = members.iter().all(|&m| all[m].overdamped);
        Group {
            shift: if real {
                Shift::Real(cluster::RealShifted::new(
                    mats,
                    cluster::real_shift_near(centre, spread),
                ))
            } else {
                Shift::Complex(DenseShifted::new(
                    sparse,
                    cluster::shift_near(centre, spread),
                ))
            },
            real,
            spread,
            floor: members
                .iter()
                .map(|&m| all[m].relative_residual)
                .fold(0.0, f64::max),
            members,
        }
    }
}

/// Reference root `m` as tracked: rigid, a member of kept cluster `group`, or simple
/// with the LU of its bordered Jacobian.
fn tracked_at_reference(
    mats: &Matrices,
    space: Option<&SparseSpace>,
    m: &Mode,
    group: Option<usize>,
) -> Tracked {
    let lambda = m.eigenvalue;
    let phi = m.shape.clone();
    let root = if m.rigid_body {
        Root::RigidBody
    } else if let Some(g) = group {
        Root::Member { group: g }
    } else {
        let norm2: f64 = phi.iter().map(|v| v.norm_sqr()).sum();
        let c: Vec<Complex64> = phi.iter().map(|v| v / norm2).collect();
        Root::Simple {
            lu: Box::new(BorderedLu::factor(mats, space, lambda, &phi, &c)),
            c,
        }
    };
    Tracked {
        root,
        lambda,
        lambda_ref: lambda,
        phi,
        past: VecDeque::new(),
    }
}

impl State {
    /// Stores the accepted solution (`lambda`, `phi`) at `point`, the previous ones
    /// kept for the predictor.
    fn accept(&mut self, lambda: Vec<Complex64>, mut phi: Vec<Vec<Complex64>>, point: (f64, f64)) {
        for (k, t) in self.tracked.iter_mut().enumerate() {
            let old = (t.lambda, std::mem::take(&mut t.phi));
            if t.past.len() == PREDICTOR_HISTORY {
                t.past.pop_back();
            }
            t.past.push_front(old);
            t.lambda = lambda[k];
            t.phi = std::mem::take(&mut phi[k]);
        }
        if self.past_points.len() == PREDICTOR_HISTORY {
            self.past_points.pop_back();
        }
        self.past_points.push_front(self.point);
        self.point = point;
    }
}

/// What the cluster subspace steps at one new point share.
struct ClusterStep<'a> {
    system: &'a System,
    sparse: &'a SparseMatrices,
    mats: &'a DenseOnDemand<'a>,
    /// The gyroscopic direction, computed for the first complex cluster.
    gyroscopic: Option<Vec<f64>>,
}

impl ClusterStep<'_> {
    /// The subspace step of cluster `group` from the predicted (`lambda`, `phi`): its
    /// members' (λ, φ) in member order.
    fn follow(
        &mut self,
        state: &State,
        group: &Group,
        lambda: &[Complex64],
        phi: &[Vec<Complex64>],
    ) -> Result<Vec<(Complex64, Vec<Complex64>)>, Fallback> {
        let targets: Vec<Complex64> = group.members.iter().map(|&k| lambda[k]).collect();
        // The predicted shapes and (for a cluster resolved member by member) the
        // ones a point earlier: the space then holds the shapes' first-order change,
        // and the Ritz step starts second-order close.
        let mut start: Vec<Vec<Complex64>> =
            group.members.iter().map(|&k| phi[k].clone()).collect();
        if group.spread >= cluster::UNRESOLVABLE_SPREAD {
            start.extend(
                group
                    .members
                    .iter()
                    .filter_map(|&k| state.tracked[k].past.front().map(|p| p.1.clone())),
            );
        }
        let pairs = match &group.shift {
            Shift::Complex(shifted) => {
                let system = self.system;
                cluster::follow(
                    self.sparse,
                    shifted,
                    &targets,
                    &start,
                    Some(
                        self.gyroscopic
                            .get_or_insert_with(|| system.gyroscopic_direction()),
                    ),
                    group.floor,
                )
            }
            Shift::Real(shifted) => cluster::follow_real(
                self.mats.get(),
                shifted,
                &targets,
                &start,
                group.floor,
                group.spread < cluster::UNRESOLVABLE_SPREAD,
            ),
        };
        pairs.ok_or(Fallback::Cluster)
    }
}

/// Takes the subspace step's `pairs` for the members of `group`; a complex member
/// well apart from the others is then polished by Newton, and must stay that member.
fn polish_members(
    mats: &Matrices,
    group: &Group,
    pairs: Vec<(Complex64, Vec<Complex64>)>,
    lambda: &mut [Complex64],
    phi: &mut [Vec<Complex64>],
    stats: &mut ContinuationStats,
) -> Result<(), Fallback> {
    let values: Vec<Complex64> = pairs.iter().map(|p| p.0).collect();
    for (m, (&k, (l, x))) in group.members.iter().zip(pairs).enumerate() {
        // Real roots keep their Ritz value as it is: a "real" root is one with
        // |Im λ| ≤ 1e-2 |λ| (the dense rule), and its frequency is |λ|.
        lambda[k] = l;
        phi[k] = x;
        let separation = values
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != m)
            .map(|(_, v)| (v - l).norm())
            .fold(f64::INFINITY, f64::min)
            / l.norm().max(1e-300);
        if !group.real && separation > POLISH_SEPARATION {
            let (pl, px) = newton(mats, l, &phi[k], stats).ok_or(Fallback::Cluster)?;
            // It must stay this member: nearer its Ritz value than any other.
            if (pl - l).norm() > 0.25 * separation * l.norm() {
                return Err(Fallback::LostTrack);
            }
            lambda[k] = pl;
            phi[k] = px;
        }
    }
    Ok(())
}

/// Energy shares of the `reported` roots: from Mφ when the mass matrix couples no
/// two DOF families (the residual's products already hold it), else from the
/// sparse matrices.
fn reported_energies(
    sparse: &SparseMatrices,
    phi: &[Vec<Complex64>],
    reported: &[usize],
    family_diagonal: bool,
    products: &mut Products<'_>,
) -> Vec<EnergyShares> {
    if family_diagonal {
        products.compute_mass(phi, reported);
    }
    reported
        .iter()
        .map(|&k| {
            if family_diagonal {
                energy_from_products(sparse, &phi[k], products.mass_of(k))
            } else {
                super::sparse::energy_shares(sparse, &phi[k])
            }
        })
        .collect()
}

/// Predictor: λ and φ of every movable root from the model of [`predictor_weights`]
/// over the last accepted points (the last solution alone when there is only one).
fn predict(state: &State, point: (f64, f64)) -> (Vec<Complex64>, Vec<Vec<Complex64>>) {
    let weights = predictor_weights(state.point, &state.past_points, point);
    let mut lambda = Vec::with_capacity(state.tracked.len());
    let mut phi = Vec::with_capacity(state.tracked.len());
    for t in &state.tracked {
        let movable = !matches!(t.root, Root::RigidBody);
        if !movable || weights.len() < 2 || t.past.len() + 1 < weights.len() {
            lambda.push(t.lambda);
            phi.push(t.phi.clone());
            continue;
        }
        let mut l = t.lambda * weights[0];
        let mut v: Vec<Complex64> = t.phi.iter().map(|a| a * weights[0]).collect();
        for (w, (lp, pp)) in weights[1..].iter().zip(&t.past) {
            l += lp * w;
            for (a, b) in v.iter_mut().zip(pp) {
                *a += b * w;
            }
        }
        lambda.push(l);
        phi.push(v);
    }
    (lambda, phi)
}

/// Weights of the predictor at `target`: the prediction of any quantity y known at
/// `current` and the `past` points (newest first) is w₀ y(current) + Σ wᵢ y(pastᵢ),
/// the least-squares affine model y ≈ a + b·Δspeed + c·Δload of those points evaluated
/// at `target` (load counts a tenth of speed, rpm against N·m). A direction the points
/// do not span (a constant load, one point only) is left out of the model, so the
/// prediction is of order zero along it; a model whose weights would amplify the
/// history (Σ|wᵢ| > [`MAX_PREDICTOR_GAIN`]: the target far outside the points' span)
/// loses its last direction until it does not. Speed and load inputs are noisy (a
/// speed that steps back, a load that changes while the speed does), so a model over
/// the plane, not along one line, is what predicts most steps.
fn predictor_weights(
    current: (f64, f64),
    past: &VecDeque<(f64, f64)>,
    target: (f64, f64),
) -> Vec<f64> {
    let used = past.len();
    let rows = used + 1;
    let delta = |p: (f64, f64)| (p.0 - current.0, (p.1 - current.1) / 10.0);
    let points: Vec<(f64, f64)> = std::iter::once((0.0, 0.0))
        .chain(past.iter().take(used).map(|&p| delta(p)))
        .collect();
    let t = delta(target);
    let scale = |f: fn(&(f64, f64)) -> f64| {
        points
            .iter()
            .map(f)
            .chain(std::iter::once(f(&t)))
            .map(f64::abs)
            .fold(0.0, f64::max)
    };
    let (hs, hl) = (scale(|p| p.0), scale(|p| p.1));
    // Candidate columns, constant first; each with the target's entry.
    let mut columns: Vec<(Vec<f64>, f64)> = vec![(vec![1.0; rows], 1.0)];
    if hs > 0.0 {
        columns.push((points.iter().map(|p| p.0 / hs).collect(), t.0 / hs));
    }
    if hl > 0.0 {
        columns.push((points.iter().map(|p| p.1 / hl).collect(), t.1 / hl));
    }
    // Second order along each direction (a run-up's speed, the mesh stiffness's
    // curved load law), no cross term: a step rarely changes both much.
    if hl > 0.0 {
        columns.push((
            points.iter().map(|p| (p.1 / hl).powi(2)).collect(),
            (t.1 / hl).powi(2),
        ));
    }
    if hs > 0.0 {
        columns.push((
            points.iter().map(|p| (p.0 / hs).powi(2)).collect(),
            (t.0 / hs).powi(2),
        ));
    }
    while !columns.is_empty() {
        if let Some(w) = affine_weights(&columns) {
            if w.iter().map(|v| v.abs()).sum::<f64>() <= MAX_PREDICTOR_GAIN {
                return w;
            }
        }
        columns.pop();
    }
    vec![1.0]
}

/// w = A (AᵀA)⁻¹ e for the columns of A with target row e (Gram–Schmidt QR); None when
/// a column is within [`PREDICTOR_DEPENDENCE`] of the span of the ones before it.
fn affine_weights(columns: &[(Vec<f64>, f64)]) -> Option<Vec<f64>> {
    let rows = columns[0].0.len();
    let p = columns.len();
    if p > rows {
        return None;
    }
    let mut q: Vec<Vec<f64>> = Vec::with_capacity(p);
    let mut r = vec![vec![0.0; p]; p];
    for (j, (a, _)) in columns.iter().enumerate() {
        let mut v = a.clone();
        let norm0 = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        for (i, qi) in q.iter().enumerate() {
            let d: f64 = qi.iter().zip(&v).map(|(x, y)| x * y).sum();
            r[i][j] = d;
            v.iter_mut().zip(qi).for_each(|(x, y)| *x -= d * y);
        }
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        // NaN (a non-finite point) fails too.
        if norm.is_nan() || norm <= PREDICTOR_DEPENDENCE * norm0 {
            return None;
        }
        r[j][j] = norm;
        v.iter_mut().for_each(|x| *x /= norm);
        q.push(v);
    }
    // z = R⁻ᵀ e, w = Q z.
    let mut z = vec![0.0; p];
    for j in 0..p {
        let mut e = columns[j].1;
        for i in 0..j {
            e -= r[i][j] * z[i];
        }
        z[j] = e / r[j][j];
    }
    Some(
        (0..rows)
            .map(|i| (0..p).map(|j| q[j][i] * z[j]).sum())
            .collect(),
    )
}

/// K φ = 0 and D φ = 0 keep q = φ(a + bt) a solution for every rigid-body mode.
fn check_rigid_bodies(
    state: &State,
    sparse: &SparseMatrices,
    phi: &[Vec<Complex64>],
    products: &mut Products<'_>,
) -> Result<(), Fallback> {
    let rigid: Vec<usize> = (0..state.tracked.len())
        .filter(|&k| matches!(state.tracked[k].root, Root::RigidBody))
        .collect();
    if rigid.is_empty() {
        return Ok(());
    }
    let scales = Scales::of(sparse);
    products.compute(phi, &rigid);
    for &k in &rigid {
        let (_, dv, kv) = products.get(k);
        let phin = inf_norm(&phi[k]);
        if inf_norm(&kv) > RIGID_BODY_BACKWARD_ERROR * scales.k * phin
            || inf_norm(&dv) > RIGID_BODY_BACKWARD_ERROR * scales.d.max(1.0) * phin
        {
            return Err(Fallback::Cluster);
        }
    }
    Ok(())
}

/// Chord-Newton on every simple root (see the module docs), in place, until each
/// one's relative residual ([`verify`]) is at [`verify::CONVERGED_RESIDUAL`]: the
/// residual is the test, measured on the iterate itself, so a slowly contracting chord
/// cannot pass for converged. All active shapes' products come from one pass over the
/// pattern per round.
fn newton_simple_roots(
    state: &mut State,
    mats: &DenseOnDemand<'_>,
    lambda: &mut [Complex64],
    phi: &mut [Vec<Complex64>],
    products: &mut Products<'_>,
    stats: &mut ContinuationStats,
) -> Result<(), Fallback> {
    let n = products.sparse().n();
    let count = state.tracked.len();
    let mut active: Vec<usize> = (0..count)
        .filter(|&k| matches!(state.tracked[k].root, Root::Simple { .. }))
        .collect();
    let mut previous = vec![f64::NAN; count];
    let mut newton_steps = vec![0usize; count];
    let mut chord_steps = vec![0usize; count];
    // The sparse space of this point, made on the first refreshed Jacobian.
    let mut space: Option<Option<SparseSpace>> = None;
    while !active.is_empty() {
        products.compute(phi, &active);
        let mut still = Vec::new();
        for &k in &active {
            let Root::Simple { lu, c, .. } = &mut state.tracked[k].root else {
                continue;
            };
            let (mu, v) = (lambda[k], &mut phi[k]);
            let relative = products.relative_residual(k, mu);
            if relative <= verify::CONVERGED_RESIDUAL {
                continue;
            }
            if !relative.is_finite() {
                return Err(Fallback::NotConverged);
            }
            let ratio = relative / previous[k]; // NaN before the first step
            previous[k] = relative;
            if newton_steps[k] > 0 {
                newton_steps[k] += 1;
                if newton_steps[k] > MAX_NEWTON_STEPS {
                    return Err(Fallback::NotConverged);
                }
                let space = space.get_or_insert_with(|| jacobian_space(products.sparse()));
                **lu = BorderedLu::factor_on_demand(mats, space.as_ref(), mu, v, c);
            } else if chord_steps[k] >= MAX_CHORD_STEPS
                || (chord_steps[k] >= 2 && ratio > MAX_CONTRACTION)
            {
                // Slow chord: Newton from here, with a fresh Jacobian that also serves
                // the following updates.
                newton_steps[k] = 1;
                stats.refreshed_jacobians += 1;
                let space = space.get_or_insert_with(|| jacobian_space(products.sparse()));
                **lu = BorderedLu::factor_on_demand(mats, space.as_ref(), mu, v, c);
            } else {
                chord_steps[k] += 1;
            }
            // F = [P(μ)φ; cᴴφ − 1]; J δ = −F.
            let mut delta = products.negated_residual(k, mu);
            let ctphi: Complex64 = c.iter().zip(v.iter()).map(|(a, b)| a.conj() * b).sum();
            delta.push(Complex64::new(1.0, 0.0) - ctphi);
            lu.solve_in_place(&mut delta, c);
            for i in 0..n {
                v[i] += delta[i];
            }
            lambda[k] = mu + delta[n];
            stats.steps += 1;
            if !lambda[k].is_finite() {
                return Err(Fallback::NotConverged);
            }
            still.push(k);
        }
        active = still;
    }
    Ok(())
}

/// Newton's method with a fresh bordered Jacobian at every step from (λ, φ), until
/// the relative residual is at [`verify::CONVERGED_RESIDUAL`]; `None` when it does not
/// get there.
fn newton(
    mats: &Matrices,
    lambda: Complex64,
    shape: &[Complex64],
    stats: &mut ContinuationStats,
) -> Option<(Complex64, Vec<Complex64>)> {
    let (mu, phi, steps) = super::crossing::polish(
        mats,
        lambda,
        shape,
        verify::CONVERGED_RESIDUAL,
        MAX_NEWTON_STEPS + MAX_CHORD_STEPS,
    )?;
    stats.steps += steps as u64;
    Some((mu, phi))
}

/// Every tracked root is still of the class (oscillating, overdamped, conjugate) it
/// had at the reference.
fn check_classes(state: &State, lambda: &[Complex64]) -> Result<(), Fallback> {
    let class = |l: Complex64| {
        if l.im.abs() <= REAL_ROOT_RELATIVE * l.norm() {
            0
        } else if l.im > 0.0 {
            1
        } else {
            -1
        }
    };
    for (t, &l) in state.tracked.iter().zip(lambda) {
        if !matches!(t.root, Root::RigidBody) && class(l) != class(t.lambda_ref) {
            return Err(Fallback::ClassChange);
        }
    }
    Ok(())
}

/// Check 1: distinct roots, each the continuation of its own.
fn check_tracks(state: &State, lambda: &[Complex64]) -> Result<(), Fallback> {
    let count = state.tracked.len();
    for k in 0..count {
        if matches!(state.tracked[k].root, Root::RigidBody) {
            continue;
        }
        let old = state.tracked[k].lambda;
        let group = match state.tracked[k].root {
            Root::Member { group } => Some(group),
            _ => None,
        };
        let partner = |j: usize| matches!(state.tracked[j].root, Root::Member { group: g } if Some(g) == group);
        // Members of one cluster may come as close as they like; anything else is at
        // least half a step's distance away.
        // Squared distances: this runs over every pair of tracked roots.
        let nearest2 = (0..count)
            .filter(|&j| j != k && !partner(j))
            .map(|j| (state.tracked[j].lambda - old).norm_sqr())
            .fold(f64::INFINITY, f64::min);
        if (lambda[k] - old).norm_sqr() > 0.25 * nearest2 {
            return Err(Fallback::LostTrack);
        }
        if group.is_none() {
            let limit2 = 1e-12 * lambda[k].norm_sqr();
            for j in 0..k {
                if (lambda[j] - lambda[k]).norm_sqr() <= limit2 {
                    return Err(Fallback::LostTrack);
                }
            }
        }
    }
    Ok(())
}

/// Check 2: the trust region; returns the drift δ.
fn check_drift(state: &State, lambda: &[Complex64], max_drift: f64) -> Result<f64, Fallback> {
    let drift = state
        .tracked
        .iter()
        .zip(lambda)
        .filter(|(t, _)| !matches!(t.root, Root::RigidBody))
        .map(|(t, l)| (l - t.lambda_ref).norm() / t.lambda_ref.norm().max(1e-300))
        .fold(0.0, f64::max);
    if drift > max_drift {
        Err(Fallback::Drift)
    } else {
        Ok(drift)
    }
}

/// Check 3: the guard band; returns the tracked roots in order of |λ|.
fn check_guard(state: &State, lambda: &[Complex64], drift: f64) -> Result<Vec<usize>, Fallback> {
    let magnitude = |k: usize| {
        if matches!(state.tracked[k].root, Root::RigidBody) {
            0.0
        } else {
            lambda[k].norm()
        }
    };
    let mut order: Vec<usize> = (0..state.tracked.len()).collect();
    order.sort_by(|&a, &b| magnitude(a).total_cmp(&magnitude(b)));
    let reported = state.count.min(order.len());
    let top = order[..reported]
        .iter()
        .map(|&k| magnitude(k))
        .fold(0.0, f64::max);
    if top >= state.untracked_floor * (1.0 - GUARD_FACTOR * drift - GUARD_MARGIN) {
        return Err(Fallback::Guard);
    }
    Ok(order)
}

/// One simple mode at `op` by Newton's method on the quadratic problem from a guess
/// (λ, φ) — e.g. the same mode at a nearby speed — with a fresh bordered Jacobian at
/// every step (quadratic convergence). Converged when the relative residual is at
/// [`verify::CONVERGED_RESIDUAL`]; `NoConvergence`
/// otherwise. Which root it reaches is the caller's to check (e.g. by MAC with the
/// guess): Newton converges to the root nearest the guess only when the guess is close.
pub fn polish_mode(
    system: &System,
    op: &OperatingPoint,
    lambda: Complex64,
    shape: &[Complex64],
) -> Result<Mode, ModalError> {
    let sparse = system.sparse_matrices(op);
    let mats = sparse.to_dense();
    if shape.len() != mats.mass.nrows() || !lambda.is_finite() || lambda.norm() == 0.0 {
        return Err(ModalError::NoConvergence);
    }
    let (mu, phi) = newton(&mats, lambda, shape, &mut ContinuationStats::default())
        .ok_or(ModalError::NoConvergence)?;
    let spin = spin_signs(system, op);
    let energy = super::sparse::energy_shares(&sparse, &phi);
    let mut mode = describe_root(system, &spin, mu, false, &phi, energy);
    super::verify::annotate(&sparse, std::slice::from_mut(&mut mode));
    Ok(mode)
}

fn result(system: &System, op: &OperatingPoint, modes: Vec<Mode>) -> ModalResult {
    ModalResult::checked(op.speed_rpm, op.load_nm, system.dof_count(), modes)
}

/// Norms that make a residual a backward error.
struct Scales {
    d: f64,
    k: f64,
}

impl Scales {
    /// ‖D‖∞ and ‖K‖∞ (largest row sum of moduli).
    fn of(sparse: &SparseMatrices) -> Self {
        let p = &sparse.pattern;
        let inf = |values: &[f64]| {
            let mut rows = vec![0.0f64; p.n];
            for (v, &i) in values.iter().zip(&p.row_idx) {
                rows[i] += v.abs();
            }
            rows.into_iter().fold(0.0, f64::max)
        };
        Self {
            d: inf(&sparse.damping),
            k: inf(&sparse.stiffness),
        }
    }
}

fn inf_norm(v: &[Complex64]) -> f64 {
    v.iter().map(|x| x.norm_sqr()).fold(0.0, f64::max).sqrt()
}

/// M φ, D φ, K φ for many φ in one pass over the sparse pattern: the shapes as a
/// row-major block of real and imaginary parts, every stored entry applied to a whole
/// row of the block (contiguous, so the inner loop vectorises).
struct Products<'a> {
    mats: &'a SparseMatrices,
    n: usize,
    /// Column of each tracked mode's real part in the last product (imaginary: +1).
    column: Vec<Option<usize>>,
    /// Block width (2 × modes in the last product).
    width: usize,
    mv: Vec<f64>,
    dv: Vec<f64>,
    kv: Vec<f64>,
}

impl<'a> Products<'a> {
    /// The matrices the products are taken with (the current point's).
    fn sparse(&self) -> &'a SparseMatrices {
        self.mats
    }

    fn new(mats: &'a SparseMatrices, count: usize) -> Self {
        Self {
            mats,
            n: mats.n(),
            column: vec![None; count],
            width: 0,
            mv: Vec::new(),
            dv: Vec::new(),
            kv: Vec::new(),
        }
    }

    fn compute(&mut self, phi: &[Vec<Complex64>], which: &[usize]) {
        self.compute_some(phi, which, true);
    }

    /// Mφ only (D φ and K φ are left stale: only [`Self::mass_of`] may follow).
    fn compute_mass(&mut self, phi: &[Vec<Complex64>], which: &[usize]) {
        self.compute_some(phi, which, false);
    }

    fn compute_some(&mut self, phi: &[Vec<Complex64>], which: &[usize], all: bool) {
        let (n, w) = (self.n, 2 * which.len());
        let mut x = vec![0.0f64; n * w];
        self.column.iter_mut().for_each(|c| *c = None);
        for (c, &k) in which.iter().enumerate() {
            self.column[k] = Some(2 * c);
            for (i, v) in phi[k].iter().enumerate() {
                x[i * w + 2 * c] = v.re;
                x[i * w + 2 * c + 1] = v.im;
            }
        }
        self.width = w;
        self.mv = vec![0.0; n * w];
        if all {
            self.dv = vec![0.0; n * w];
            self.kv = vec![0.0; n * w];
        }
        let p = &self.mats.pattern;
        for j in 0..n {
            let xj = &x[j * w..(j + 1) * w];
            for q in p.col_ptr[j]..p.col_ptr[j + 1] {
                let i = p.row_idx[q];
                let rows = i * w..(i + 1) * w;
                let m = self.mats.mass[q];
                if m != 0.0 {
                    self.mv[rows.clone()]
                        .iter_mut()
                        .zip(xj)
                        .for_each(|(y, v)| *y += m * v);
                }
                if all {
                    let (d, k) = (self.mats.damping[q], self.mats.stiffness[q]);
                    if d != 0.0 {
                        self.dv[rows.clone()]
                            .iter_mut()
                            .zip(xj)
                            .for_each(|(y, v)| *y += d * v);
                    }
                    if k != 0.0 {
                        self.kv[rows]
                            .iter_mut()
                            .zip(xj)
                            .for_each(|(y, v)| *y += k * v);
                    }
                }
            }
        }
    }

    fn at(&self, values: &[f64], i: usize, c: usize) -> Complex64 {
        Complex64::new(values[i * self.width + c], values[i * self.width + c + 1])
    }

    /// Relative residual of (μ, φ_k) from the last product ([`verify`]).
    fn relative_residual(&self, k: usize, mu: Complex64) -> f64 {
        let Some(c) = self.column[k] else {
            return f64::INFINITY;
        };
        // `verify::relative_residual_of` on the columns, read in place.
        let mu2 = mu * mu;
        let (mut r2, mut m2, mut d2, mut k2) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..self.n {
            let (m, d, k) = (
                self.at(&self.mv, i, c),
                self.at(&self.dv, i, c),
                self.at(&self.kv, i, c),
            );
            r2 += (mu2 * m + mu * d + k).norm_sqr();
            m2 += m.norm_sqr();
            d2 += d.norm_sqr();
            k2 += k.norm_sqr();
        }
        verify::relative_from_sums(mu, r2, m2, d2, k2)
    }

    /// −P(μ)φ of tracked mode `k` from the last product, with room for one more entry.
    fn negated_residual(&self, k: usize, mu: Complex64) -> Vec<Complex64> {
        let mut out = Vec::with_capacity(self.n + 1);
        let Some(c) = self.column[k] else {
            out.resize(self.n, Complex64::new(0.0, 0.0));
            return out;
        };
        let mu2 = mu * mu;
        for i in 0..self.n {
            out.push(
                -(mu2 * self.at(&self.mv, i, c)
                    + mu * self.at(&self.dv, i, c)
                    + self.at(&self.kv, i, c)),
            );
        }
        out
    }

    /// Mφ of tracked mode `k` (zeros if it was not in the last product).
    fn mass_of(&self, k: usize) -> Vec<Complex64> {
        match self.column[k] {
            Some(c) => (0..self.n).map(|i| self.at(&self.mv, i, c)).collect(),
            None => vec![Complex64::new(0.0, 0.0); self.n],
        }
    }

    /// (Mφ, Dφ, Kφ) of tracked mode `k` (zeros if it was not in the last product).
    fn get(&self, k: usize) -> (Vec<Complex64>, Vec<Complex64>, Vec<Complex64>) {
        let Some(c) = self.column[k] else {
            let z = vec![Complex64::new(0.0, 0.0); self.n];
            return (z.clone(), z.clone(), z);
        };
        let col = |a: &[f64]| -> Vec<Complex64> { (0..self.n).map(|i| self.at(a, i, c)).collect() };
        (col(&self.mv), col(&self.dv), col(&self.kv))
    }
}

/// True when M has no entry between DOFs of different families.
fn mass_couples_no_families(sparse: &SparseMatrices) -> bool {
    let p = &sparse.pattern;
    (0..p.n).all(|j| {
        (p.col_ptr[j]..p.col_ptr[j + 1])
            .all(|q| sparse.mass[q] == 0.0 || p.family(p.row_idx[q]) == p.family(j))
    })
}

/// [`classify::energy_shares`] from a precomputed Mφ (valid when M couples no families).
fn energy_from_products(
    sparse: &SparseMatrices,
    phi: &[Complex64],
    mphi: Vec<Complex64>,
) -> EnergyShares {
    let mut e = [0.0f64; 3];
    for (i, (p, m)) in phi.iter().zip(&mphi).enumerate() {
        e[classify::family_index(sparse.pattern.family(i))] += (p.conj() * m).re;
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

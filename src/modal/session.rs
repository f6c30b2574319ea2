//! The modal session: the one way every caller gets modes.
//!
//! Owns the choice of eigen-solver, the state carried from one solve to the next,
//! the check of every answer and what happens when a check fails. A caller says
//! what it needs ([`Want`]: all modes, the lowest k, or every mode up to a frequency)
//! and at which operating point; the session picks
//!
//! | model | want | method | why |
//! |---|---|---|---|
//! | any | all modes | dense ([`super::dense`]) | only the full solve has them all |
//! | ≤ [`FIRST_ANSWER_ARNOLDI_DOF`] DOF | lowest / up to f | continuation ([`super::continuation`]), dense at the first point and whenever a check fails | on the 72-DOF rig a continued point costs a fraction of a dense solve (benches/online.rs) |
//! | ≤ [`CONTINUATION_MAX_DOF`] DOF | lowest / up to f | continuation whose references are Arnoldi answers (with the guard band and the root above it): Arnoldi at the first point and wherever a check fails, never dense; after [`MAX_FAILED_CONTINUATIONS`] failed checks or costly points (Jacobians of more than half the simple roots refreshed) Arnoldi alone | at 300 DOF a dense reference costs ≈ 15–20 Arnoldi answers (it was the larger part of the ROSS comparison's Campbell); the spur pair continues 20 of 21 points at ≈ 1.5 ms against ≈ 5–9 ms by Arnoldi, the single rotor's gyroscopic pairs refresh ≈ 14 of 20 Jacobians a point, no cheaper than Arnoldi |
//! | larger | lowest / up to f | shift-invert Arnoldi ([`super::arnoldi`]), mode count carried from the last point | continuation's dense references and (n+1)² factorisations cost more than they save past a few hundred DOF |
//!
//! `Solver::Dense` overrides the choice (every point dense, all modes, then trimmed to
//! the want). A dense solve that would not fit in memory is refused up front with
//! the estimate ([`super::dense::check_dense_fits`]).
//!
//! **Every answer is verified** ([`super::verify`]): each returned mode carries its
//! backward error, and oscillating members of a cluster must not share a shape. An
//! answer of the continuation or of Arnoldi that fails is recomputed by the next safer
//! method (dense where it fits; else Arnoldi in a larger space) and counted; a dense
//! answer that fails is returned marked unverified ([`ModalResult::verified`]) for the
//! caller to report, never silently. The choice of each solve and the counters are in
//! [`ModalSession::last_choice`] and [`ModalSession::stats`] (`--timing`, debug logs).
//!
//! Must not: read files, know about commands, keep results between calls beyond the
//! solver state (each answer is a function of the operating point to the verified
//! accuracy, whatever the history).

use super::continuation::{Continuation, ContinuationOptions, Fallback, UpdateKind};
use super::dense::{self, check_dense_fits};
use super::kernel::{spin_signs, ModalError, ModalOptions};
use super::{arnoldi, verify, ModalResult, Mode, Solver};
use crate::fem::{OperatingPoint, System};
use serde::Serialize;
use std::collections::BTreeMap;

/// Largest model (DOF) whose lowest modes are continued from point to point; larger
/// ones are solved by shift-invert Arnoldi at every point. On the rig (72 DOF) a
/// continued point costs ≲ 1 ms against ~5 ms dense and ~5 ms Arnoldi. Above
/// [`crate::modal::continuation::SPARSE_JACOBIAN_MIN_DOF`] each simple root's Newton
/// runs on a sparse LU (no (n+1)² factorisation), so the continuation's cost is its
/// occasional dense reference: on the 42-node rig (252 DOF) a 201-step Campbell is
/// 199 continued points and 2 references, ≈ 9× faster than Arnoldi at every point.
/// Beyond ~400 DOF the dense reference (O(n³), ≈ 1 s at 600 DOF) outweighs it.
pub const CONTINUATION_MAX_DOF: usize = 400;

/// Above this size the continuation's references are Arnoldi answers, not dense
/// solves: a one-off `modal` of a 252-DOF model takes ≈ 20 ms by Arnoldi against
/// ≈ 100 ms dense; the continuation takes over from the second point on, from the
/// first point's Arnoldi answer (and from an Arnoldi answer wherever a check fails).
pub const FIRST_ANSWER_ARNOLDI_DOF: usize = 200;

/// Past [`FIRST_ANSWER_ARNOLDI_DOF`], failed continuation checks (or continued points
/// that refreshed the Jacobians of more than half the simple roots: as costly as an
/// Arnoldi answer) after which a session answers by Arnoldi alone.
pub const MAX_FAILED_CONTINUATIONS: u32 = 2;

/// What a caller needs from a solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Want {
    /// Every mode.
    All,
    /// The lowest `count` modes by |λ| (rigid-body and overdamped modes counted, as
    /// `modal` lists them).
    Lowest(usize),
    /// Every mode with |λ|/2π ≤ `up_to_hz` and at least one above it (so the answer
    /// shows that nothing below was left out), or all modes if the model has no more.
    Cover { up_to_hz: f64 },
}

/// Which method produced an answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    Dense,
    Continuation,
    Arnoldi,
}

impl Method {
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Dense => "dense",
            Method::Continuation => "continuation",
            Method::Arnoldi => "arnoldi",
        }
    }
}

/// The method of one solve and why.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct MethodChoice {
    pub method: Method,
    pub reason: &'static str,
}

/// Counters of a session.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SessionStats {
    /// Answers by the method that produced them.
    pub answers: BTreeMap<Method, u64>,
    /// Continuation points that fell back to the dense solve, by reason.
    pub continuation_fallbacks: BTreeMap<&'static str, u64>,
    /// Answers that failed the verification and were recomputed by a safer method.
    pub recomputed: u64,
    /// Answers returned unverified (the safest method available failed too).
    pub unverified: u64,
    /// Largest relative residual of a returned oscillating mode.
    pub worst_residual: f64,
    /// Chord/Newton steps of the continuation's simple roots.
    pub newton_steps: u64,
    /// Jacobians the continuation refactored at a continued point.
    pub refreshed_jacobians: u64,
    /// Cluster subspace iterations of the continuation.
    pub cluster_updates: u64,
}

/// The modal session (see the module docs). One per stream of operating points (a
/// sweep, a monitor) of one system: every call passes that system.
pub struct ModalSession {
    solver: Solver,
    continuation: Continuation,
    /// Modes the last Arnoldi solve returned (its next start).
    arnoldi_count: usize,
    /// Modes of the model (known after the first dense solve; a band can need no
    /// more than these).
    all_modes: usize,
    last: Option<MethodChoice>,
    stats: SessionStats,
    /// Continuation counters of solvers replaced since (steps, refreshes, clusters).
    newton_base: (u64, u64, u64),
    /// [`MAX_FAILED_CONTINUATIONS`] reached on a model past
    /// [`FIRST_ANSWER_ARNOLDI_DOF`]: from then on this session answers by Arnoldi.
    continuation_given_up: bool,
    /// Past [`FIRST_ANSWER_ARNOLDI_DOF`]: the last Arnoldi answer (with its guard band
    /// and the root above it), kept to become the continuation's reference if another
    /// point follows (a one-off solve does not pay for the reference's factorisations).
    pending_reference: Option<PendingReference>,
    /// Continuation checks failed past [`FIRST_ANSWER_ARNOLDI_DOF`].
    failed_continuations: u32,
    /// More points will follow ([`ModalSession::sweeping`]).
    sweep: bool,
}

/// An Arnoldi answer waiting to become a continuation reference.
struct PendingReference {
    op: OperatingPoint,
    modes: Vec<Mode>,
    count: usize,
    all_modes: bool,
}

impl ModalSession {
    pub fn new(solver: Solver) -> Self {
        Self {
            solver,
            continuation: Continuation::new(ContinuationOptions::default()),
            arnoldi_count: 12,
            all_modes: usize::MAX,
            last: None,
            stats: SessionStats::default(),
            newton_base: (0, 0, 0),
            continuation_given_up: false,
            pending_reference: None,
            failed_continuations: 0,
            sweep: false,
        }
    }

    /// A session told that more points follow (a sweep): past
    /// [`FIRST_ANSWER_ARNOLDI_DOF`] its first answer is already the Arnoldi answer with
    /// the continuation's guard band (≈ 2× a plain one's cost at 300 DOF), which the
    /// second point continues from. Without it the first answer is the plain Arnoldi
    /// answer a one-off solve needs, and the guarded one comes at the second point.
    pub fn sweeping(mut self) -> Self {
        self.sweep = true;
        self
    }

    /// The method of the last answer and why.
    pub fn last_choice(&self) -> Option<MethodChoice> {
        self.last
    }

    pub fn stats(&self) -> SessionStats {
        let c = self.continuation.stats();
        SessionStats {
            newton_steps: self.newton_base.0 + c.steps,
            refreshed_jacobians: self.newton_base.1 + c.refreshed_jacobians,
            cluster_updates: self.newton_base.2 + c.cluster_updates,
            ..self.stats.clone()
        }
    }

    /// Forgets the carried state (the next solve starts afresh).
    pub fn reset(&mut self) {
        self.continuation.reset();
        self.pending_reference = None;
    }

    /// The modes `want` asks for at `op` of `system` (the same system at every call
    /// of one session), verified (see the module docs).
    pub fn solve(
        &mut self,
        system: &System,
        op: &OperatingPoint,
        want: &Want,
    ) -> Result<ModalResult, ModalError> {
        let n = system.dof_count();
        let (method, reason) = match (want, self.solver) {
            (Want::All, _) => (Method::Dense, "all modes asked for"),
            (_, Solver::Dense) => (Method::Dense, "--solver dense"),
            _ if n <= CONTINUATION_MAX_DOF
                && !self.continuation_given_up
                && (n <= FIRST_ANSWER_ARNOLDI_DOF || self.last.is_some() || self.sweep) =>
            {
                (
                    Method::Continuation,
                    "lowest modes of a small model: continued from the last point",
                )
            }
            _ => (
                Method::Arnoldi,
                "lowest modes of a large model: shift-invert Arnoldi",
            ),
        };
        let mut result = match method {
            Method::Dense => self.dense(system, op, want)?,
            Method::Continuation => self.continued(system, op, want)?,
            Method::Arnoldi => self.arnoldi(system, op, want)?,
        };
        let mut used = self.last.map_or(method, |c| c.method);
        let mut why = self.last.map_or(reason, |c| c.reason);
        if !verify::check(&result.modes).passed() && used != Method::Dense {
            // The next safer method: dense where it fits, else Arnoldi from scratch in a
            // larger space.
            self.stats.recomputed += 1;
            tracing::debug!(
                method = used.as_str(),
                speed_rpm = op.speed_rpm,
                "modal answer failed verification; recomputing"
            );
            self.reset();
            result = if check_dense_fits(n).is_ok() {
                used = Method::Dense;
                why = "recomputed: the faster answer failed verification";
                self.dense(system, op, want)?
            } else {
                used = Method::Arnoldi;
                why = "recomputed in a larger Krylov space: the answer failed verification";
                self.arnoldi_count = 2 * self.arnoldi_count.max(12);
                self.arnoldi(system, op, want)?
            };
        }
        let findings = verify::check(&result.modes);
        result.verified = findings.passed();
        result.worst_residual = findings.worst_residual;
        if !result.verified {
            self.stats.unverified += 1;
            tracing::warn!(
                method = used.as_str(),
                speed_rpm = op.speed_rpm,
                load_nm = op.load_nm,
                worst_residual = findings.worst_residual,
                "modal answer fails verification with the safest method available"
            );
        }
        self.stats.worst_residual = self.stats.worst_residual.max(findings.worst_residual);
        *self.stats.answers.entry(used).or_insert(0) += 1;
        self.last = Some(MethodChoice {
            method: used,
            reason: why,
        });
        Ok(result)
    }

    fn dense(
        &mut self,
        system: &System,
        op: &OperatingPoint,
        want: &Want,
    ) -> Result<ModalResult, ModalError> {
        let sparse = system.sparse_matrices(op);
        let spin = spin_signs(system, op);
        let mut modes = dense::solve_sparse(system, &sparse, &spin, &ModalOptions::default())?;
        trim(&mut modes, want);
        self.last = Some(MethodChoice {
            method: Method::Dense,
            reason: match want {
                Want::All => "all modes asked for",
                _ if self.solver == Solver::Dense => "--solver dense",
                _ => "dense",
            },
        });
        Ok(result(system, op, modes))
    }

    fn continued(
        &mut self,
        system: &System,
        op: &OperatingPoint,
        want: &Want,
    ) -> Result<ModalResult, ModalError> {
        if system.dof_count() > FIRST_ANSWER_ARNOLDI_DOF {
            return self.continued_from_arnoldi(system, op, want);
        }
        let all_modes = std::cell::Cell::new(self.all_modes);
        let choose = |all: &[Mode]| {
            all_modes.set(all.len());
            count_for(all, want)
        };
        let (r, kind) = match *want {
            Want::Lowest(count) => {
                if self.continuation.options().mode_count != count {
                    self.replace_continuation(count);
                }
                self.continuation.solve(system, op)?
            }
            _ if !self.continuation.has_reference() => (
                self.continuation.solve_dense_choosing(system, op, choose)?,
                UpdateKind::Dense(Fallback::NoReference),
            ),
            _ => {
                let (r, kind) = self.continuation.solve(system, op)?;
                // A band whose modes moved past the tracked ones: dense, with more.
                if !covers(&r.modes, want) && r.modes.len() < all_modes.get() {
                    (
                        self.continuation.solve_dense_choosing(system, op, choose)?,
                        UpdateKind::Dense(Fallback::Guard),
                    )
                } else {
                    (r, kind)
                }
            }
        };
        self.all_modes = all_modes.get();
        self.last = Some(match kind {
            UpdateKind::Continued => MethodChoice {
                method: Method::Continuation,
                reason: "continued from the last point",
            },
            UpdateKind::Dense(f) => {
                self.count_fallback(f.as_str());
                MethodChoice {
                    method: Method::Dense,
                    reason: match f {
                        Fallback::NoReference => "dense: first point of a continuation",
                        Fallback::Guard => "dense: modes may have moved past the tracked ones",
                        _ => "dense: a continuation check failed",
                    },
                }
            }
        });
        let mut modes = r.modes;
        verify::annotate(&system.sparse_matrices(op), &mut modes);
        trim(&mut modes, want);
        Ok(result(system, op, modes))
    }

    /// The continuation past [`FIRST_ANSWER_ARNOLDI_DOF`]: its references are Arnoldi
    /// answers, never dense solves (≈ 60–100 ms at 300 DOF against ≈ 5 ms): the first
    /// point and every point where a check fails is answered by Arnoldi with the guard
    /// band and the root above it, and that answer is the reference of the next
    /// continued point. After [`MAX_FAILED_CONTINUATIONS`] failed checks the session
    /// answers by Arnoldi alone (a model whose clusters defeat the continuation does so
    /// at most points).
    fn continued_from_arnoldi(
        &mut self,
        system: &System,
        op: &OperatingPoint,
        want: &Want,
    ) -> Result<ModalResult, ModalError> {
        if let Want::Lowest(count) = *want {
            if self.continuation.options().mode_count != count {
                self.replace_continuation(count);
                self.pending_reference = None;
            }
        }
        if let Some(p) = self.pending_reference.take() {
            self.continuation
                .adopt_lowest(system, &p.op, p.modes, p.count, p.all_modes);
        }
        if self.continuation.has_reference() {
            let refreshed = self.continuation.stats().refreshed_jacobians;
            match self.continuation.try_continue(system, op) {
                Ok(r) if covers(&r.modes, want) || r.modes.len() >= self.all_modes => {
                    // Each refreshed Jacobian is a sparse LU of P; past about half the
                    // simple roots' a continued point costs what an Arnoldi answer does
                    // (the ROSS single rotor's gyroscopic pairs: ≈ 14 of 20 every
                    // point), so such points count against the continuation.
                    let refreshes = self.continuation.stats().refreshed_jacobians - refreshed;
                    if 2 * refreshes as usize > self.continuation.simple_root_count() {
                        self.failed_continuations += 1;
                        if self.failed_continuations >= MAX_FAILED_CONTINUATIONS {
                            self.continuation_given_up = true;
                            self.continuation.reset();
                        }
                    }
                    self.last = Some(MethodChoice {
                        method: Method::Continuation,
                        reason: "continued from the last point",
                    });
                    let mut modes = r.modes;
                    verify::annotate(&system.sparse_matrices(op), &mut modes);
                    trim(&mut modes, want);
                    return Ok(result(system, op, modes));
                }
                // A band whose modes moved past the tracked ones.
                Ok(_) => self.count_fallback(Fallback::Guard.as_str()),
                // The trust region reached: a new reference, not a failure.
                Err(f @ Fallback::Drift) => self.count_fallback(f.as_str()),
                Err(f) => {
                    self.count_fallback(f.as_str());
                    self.failed_continuations += 1;
                    if self.failed_continuations >= MAX_FAILED_CONTINUATIONS {
                        self.continuation_given_up = true;
                    }
                }
            }
            self.continuation.reset();
        }
        self.arnoldi_reference(system, op, want)
    }

    /// An Arnoldi answer to `want` at `op` that holds the continuation's guard band and
    /// the root above it (kept as the pending reference; the returned modes are trimmed
    /// to the want).
    fn arnoldi_reference(
        &mut self,
        system: &System,
        op: &OperatingPoint,
        want: &Want,
    ) -> Result<ModalResult, ModalError> {
        let guard = self.continuation.options().guard_modes;
        let start = match *want {
            Want::Lowest(count) => count + guard + 1,
            _ => self.arnoldi_count.max(1) + guard + 1,
        };
        let continuation = &self.continuation;
        let enough =
            |m: &[Mode]| covers(m, want) && continuation.can_adopt(m, count_for(m, want), false);
        let estimate = |m: &[Mode]| estimated_count(m, want, guard);
        let modes = arnoldi::solve_lowest_covering(system, op, start, enough, estimate)?;
        // The covering solve stops short of `enough` only when the model has no more
        // modes.
        let all_modes = !enough(&modes);
        if all_modes {
            self.all_modes = modes.len();
        }
        // The modes come annotated with their residuals (on the same matrices).
        let count = count_for(&modes, want);
        self.arnoldi_count = count.max(1);
        let mut reported = modes.clone();
        if self.continuation_given_up {
            self.pending_reference = None;
        } else {
            self.pending_reference = Some(PendingReference {
                op: op.clone(),
                modes,
                count,
                all_modes,
            });
        }
        trim(&mut reported, want);
        self.last = Some(MethodChoice {
            method: Method::Arnoldi,
            reason: "shift-invert Arnoldi: the continuation's next reference",
        });
        Ok(result(system, op, reported))
    }

    fn replace_continuation(&mut self, count: usize) {
        let c = self.continuation.stats();
        self.newton_base.0 += c.steps;
        self.newton_base.1 += c.refreshed_jacobians;
        self.newton_base.2 += c.cluster_updates;
        self.continuation = Continuation::new(ContinuationOptions {
            mode_count: count,
            ..ContinuationOptions::default()
        });
    }

    fn arnoldi(
        &mut self,
        system: &System,
        op: &OperatingPoint,
        want: &Want,
    ) -> Result<ModalResult, ModalError> {
        let start = match *want {
            Want::Lowest(count) => count,
            _ => self.arnoldi_count.max(1),
        };
        let mut modes = arnoldi::solve_lowest_covering(
            system,
            op,
            start,
            |m| covers(m, want),
            |m| estimated_count(m, want, 0),
        )?;
        self.arnoldi_count = modes.len().max(1);
        // The modes come annotated with their residuals (on the same matrices).
        trim(&mut modes, want);
        self.last = Some(MethodChoice {
            method: Method::Arnoldi,
            reason: "lowest modes of a large model: shift-invert Arnoldi",
        });
        Ok(result(system, op, modes))
    }

    fn count_fallback(&mut self, reason: &'static str) {
        *self.stats.continuation_fallbacks.entry(reason).or_insert(0) += 1;
    }
}

fn result(system: &System, op: &OperatingPoint, modes: Vec<Mode>) -> ModalResult {
    ModalResult {
        speed_rpm: op.speed_rpm,
        load_nm: op.load_nm,
        dof: system.dof_count(),
        verified: true,
        worst_residual: 0.0,
        modes,
    }
}

/// True when `modes` (a complete lowest set) hold what `want` asks for.
fn covers(modes: &[Mode], want: &Want) -> bool {
    match *want {
        Want::All => false,
        Want::Lowest(count) => modes.len() >= count,
        Want::Cover { up_to_hz } => modes.last().is_some_and(|m| m.frequency_hz > up_to_hz),
    }
}

/// How many modes would meet `want` (plus `guard` and one above them), judged from
/// `modes`, a complete lowest set that does not: for a band, the count scaled by the
/// square root of how far the band's top lies above its highest mode (the count of a
/// beam's bending modes grows so; the 42-node rig's spectrum thins out above its mesh
/// modes, and an even spacing overshot to twice the modes needed), 5 % more. None
/// without a basis for it.
fn estimated_count(modes: &[Mode], want: &Want, guard: usize) -> Option<usize> {
    let extra = guard + 2;
    match *want {
        Want::All => None,
        Want::Lowest(count) => Some(count + extra),
        Want::Cover { up_to_hz } => {
            let top = modes.last()?.frequency_hz;
            (top > 0.0 && up_to_hz.is_finite()).then(|| {
                let scaled = modes.len() as f64 * (up_to_hz / top).max(1.0).sqrt() * 1.05;
                scaled.ceil().min(1e6) as usize + extra
            })
        }
    }
}

/// Modes (lowest first) a dense reference must track to meet `want`.
fn count_for(all: &[Mode], want: &Want) -> usize {
    match *want {
        Want::All => all.len(),
        Want::Lowest(count) => count.min(all.len()),
        Want::Cover { up_to_hz } => all
            .iter()
            .position(|m| m.frequency_hz > up_to_hz)
            .map_or(all.len(), |k| k + 1),
    }
}

/// Trims a complete lowest set to what `want` asks for, re-indexed.
fn trim(modes: &mut Vec<Mode>, want: &Want) {
    let keep = count_for(modes, want);
    modes.truncate(keep);
    for (i, m) in modes.iter_mut().enumerate() {
        m.index = i;
    }
}

//! API 684 level I stability: the logarithmic decrement of the first forward mode
//! (and of the lowest lateral mode) against an added cross-coupled stiffness Q at one
//! node, at one speed.
//!
//! Q enters the stiffness matrix at the node as
//!
//! K_xy += s Q,   K_yx −= s Q,   s = sign of the node's shaft spin              (S1)
//!
//! so the force −K q = (−sQ y, sQ x) is tangential and pushes an orbit that whirls
//! with the spin forward: for a Jeffcott rotor m z̈ + c ż + (k − iQ) z = 0 in
//! z = x + i y, and the forward root crosses the imaginary axis at Q = c √(k/m)
//! (the analytic threshold the tests check). Each Q is a full dense modal solve of
//! M, D and K + Q-terms at the operating point; log dec = −2π Re λ / |Im λ|
//! (= 2πζ/√(1 − ζ²)). The Q where the first forward mode's log dec crosses 0.1 and
//! 0 is bracketed on the grid and refined by bisection on the solve.
//!
//! The first forward mode is the lowest oscillating, non-rigid mode whirling forward
//! at the first Q; the lowest lateral mode the lowest oscillating, non-rigid mode with
//! a lateral whirl (forward, backward or mixed) there. From then on each is followed
//! by its shape (the oscillating mode of largest MAC with its shape at the Q before,
//! at least 0.5), never re-picked by frequency: a root that leaves the overdamped set
//! as Q grows is another mode, not the tracked one (it used to be taken for it, and the
//! log dec jumped). A family that loses its mode is NaN from there on. Owns the
//! computation only.

use super::{operating_point_at, AnalysisError, MeshScale};
use crate::fem::{Dof, System};
use crate::modal::kernel::spin_signs;
use crate::modal::{mac, solve_sparse, ModalOptions, Mode, Whirl};
use crate::model::NodeId;
use serde::Serialize;

/// Bisection steps of a crossing: the grid interval shrinks by 2⁻⁴⁰.
const CROSSING_STEPS: usize = 40;

/// What to compute.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilityOptions {
    pub speed_rpm: f64,
    pub load_nm: f64,
    pub node: NodeId,
    /// Added cross-coupled stiffness values, N/m, increasing from 0 or above.
    pub q_n_per_m: Vec<f64>,
}

/// Log decrement and frequency of one mode family over Q.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModeOverQ {
    /// NaN where no such mode exists.
    pub log_dec: Vec<f64>,
    pub frequency_hz: Vec<f64>,
}

/// Level I stability result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stability {
    pub speed_rpm: f64,
    pub q_n_per_m: Vec<f64>,
    pub first_forward: ModeOverQ,
    pub lowest: ModeOverQ,
    /// Q where the first forward mode's log dec falls to 0.1 (API 684 level I limit);
    /// the first Q of the range when it is below 0.1 there already.
    pub q_at_log_dec_0_1: Option<f64>,
    /// Q where it falls to 0 (the onset of instability).
    pub q_at_log_dec_0: Option<f64>,
}

/// −2π Re λ / |Im λ| of a mode.
fn log_dec(m: &Mode) -> f64 {
    -std::f64::consts::TAU * m.eigenvalue.re / m.eigenvalue.im.abs()
}

fn oscillating(m: &Mode) -> bool {
    !m.overdamped && !m.rigid_body && m.eigenvalue.im.abs() > 0.0
}

/// A tracked mode below this MAC with its shape at the previous Q is lost (NaN from
/// there on): a root that left the overdamped set or another family does not take
/// its place.
const MIN_TRACK_MAC: f64 = 0.5;

/// The modes at the operating point with Q added at the node (S1).
fn modes_with_q(
    system: &System,
    options: &StabilityOptions,
    q_n_per_m: f64,
) -> Result<Vec<Mode>, AnalysisError> {
    let (speed_rpm, load_nm, node) = (options.speed_rpm, options.load_nm, options.node);
    let op = operating_point_at(system, load_nm, speed_rpm, &MeshScale::Nominal)?;
    let spin = spin_signs(system, &op);
    let model = system.model();
    let s = spin[model.shaft_of(node)];
    let mut mats = system.sparse_matrices(&op);
    let (ix, iy) = (node.dof(Dof::X), node.dof(Dof::Y));
    let pattern = std::sync::Arc::clone(&mats.pattern);
    let (Some(pxy), Some(pyx)) = (pattern.position(ix, iy), pattern.position(iy, ix)) else {
        return Err(AnalysisError::invalid(
            "stability",
            format!("node {} has no x–y block in the pattern", node.0),
        ));
    };
    mats.stiffness[pxy] += s * q_n_per_m;
    mats.stiffness[pyx] -= s * q_n_per_m;
    solve_sparse(system, &mats, &spin, &ModalOptions::default()).map_err(|source| {
        AnalysisError::Modal {
            speed_rpm,
            load_nm,
            source,
        }
    })
}

/// The lowest oscillating mode `keep` accepts.
fn lowest<'a>(modes: &'a [Mode], keep: &dyn Fn(&Mode) -> bool) -> Option<&'a Mode> {
    modes
        .iter()
        .filter(|m| oscillating(m) && keep(m))
        .min_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz))
}

/// The oscillating mode most like `shape` (MAC ≥ [`MIN_TRACK_MAC`]).
fn most_like<'a>(modes: &'a [Mode], shape: &[num_complex::Complex64]) -> Option<&'a Mode> {
    modes
        .iter()
        .filter(|m| oscillating(m))
        .map(|m| (mac(&m.shape, shape), m))
        .filter(|(v, _)| *v >= MIN_TRACK_MAC)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, m)| m)
}

/// One mode family followed over Q by shape: picked at the first Q by `first`, then
/// at every Q the oscillating mode of largest MAC with its shape at the Q before.
struct Tracked {
    series: ModeOverQ,
    /// Shape at each Q (None once lost).
    shapes: Vec<Option<Vec<num_complex::Complex64>>>,
}

impl Tracked {
    fn new() -> Tracked {
        Tracked {
            series: ModeOverQ {
                log_dec: Vec::new(),
                frequency_hz: Vec::new(),
            },
            shapes: Vec::new(),
        }
    }

    fn push(&mut self, m: Option<&Mode>) {
        self.series.log_dec.push(m.map_or(f64::NAN, log_dec));
        self.series
            .frequency_hz
            .push(m.map_or(f64::NAN, |m| m.frequency_hz));
        self.shapes.push(m.map(|m| m.shape.clone()));
    }

    fn follow(&mut self, modes: &[Mode], first: &dyn Fn(&Mode) -> bool) {
        let picked = match self.shapes.last() {
            None => lowest(modes, first),
            Some(Some(prev)) => most_like(modes, prev),
            Some(None) => None,
        };
        self.push(picked);
    }
}

/// Log dec of the first forward and lowest lateral modes over `options.q_n_per_m`,
/// each followed by shape from the first Q, and the Q of the 0.1 and 0 crossings of
/// the first forward mode.
pub fn stability(system: &System, options: &StabilityOptions) -> Result<Stability, AnalysisError> {
    let q = &options.q_n_per_m;
    if q.is_empty()
        || q.iter().any(|v| !v.is_finite() || *v < 0.0)
        || q.windows(2).any(|w| w[1] <= w[0])
    {
        return Err(AnalysisError::invalid(
            "stability",
            "Q values must be finite, ≥ 0 and strictly increasing",
        ));
    }
    if options.node.0 >= system.model().node_count {
        return Err(AnalysisError::invalid(
            "stability",
            format!("node {} is not in the model", options.node.0),
        ));
    }
    let forward = |m: &Mode| m.whirl == Whirl::Forward;
    let lateral = |m: &Mode| m.whirl != Whirl::None;
    let mut first = Tracked::new();
    let mut lowest_lateral = Tracked::new();
    for &qv in q {
        let modes = modes_with_q(system, options, qv)?;
        first.follow(&modes, &forward);
        lowest_lateral.follow(&modes, &lateral);
    }
    let crossing = |level: f64| -> Result<Option<f64>, AnalysisError> {
        let ld = &first.series.log_dec;
        if ld.first().is_some_and(|&l| l < level) {
            // Below the level with no added Q at all.
            return Ok(Some(q[0]));
        }
        let Some(i) = (1..q.len()).find(|&i| ld[i - 1] >= level && ld[i] < level) else {
            return Ok(None);
        };
        let Some(mut shape) = first.shapes[i - 1].clone() else {
            return Ok(None);
        };
        let (mut a, mut b) = (q[i - 1], q[i]);
        for _ in 0..CROSSING_STEPS {
            let m = 0.5 * (a + b);
            let modes = modes_with_q(system, options, m)?;
            let Some(mode) = most_like(&modes, &shape) else {
                return Ok(None);
            };
            if log_dec(mode) >= level {
                a = m;
                shape = mode.shape.clone();
            } else {
                b = m;
            }
        }
        Ok(Some(0.5 * (a + b)))
    };
    let q_at_log_dec_0_1 = crossing(0.1)?;
    let q_at_log_dec_0 = crossing(0.0)?;
    Ok(Stability {
        speed_rpm: options.speed_rpm,
        q_n_per_m: q.clone(),
        first_forward: first.series,
        lowest: lowest_lateral.series,
        q_at_log_dec_0_1,
        q_at_log_dec_0,
    })
}

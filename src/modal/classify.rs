//! What kind of motion a mode is: whirl direction from the lateral orbits,
//! and the split of its kinetic energy among lateral, axial and torsional DOFs.

use crate::fem::DofFamily;
use crate::model::Model;
use faer::Mat;
use num_complex::Complex64;
use serde::Serialize;

/// Whirl direction relative to each shaft's own spin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Whirl {
    Forward,
    Backward,
    /// Significant nodes disagree.
    Mixed,
    /// No lateral orbit to speak of (axial, torsional, overdamped or rigid-body).
    None,
}

impl Whirl {
    pub fn as_str(self) -> &'static str {
        match self {
            Whirl::Forward => "forward",
            Whirl::Backward => "backward",
            Whirl::Mixed => "mixed",
            Whirl::None => "none",
        }
    }
}

/// Dominant motion family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ModeKind {
    Lateral,
    Axial,
    Torsional,
    /// No family holds [`DOMINANT_SHARE`] of the energy.
    Coupled,
}

impl ModeKind {
    pub fn as_str(self) -> &'static str {
        match self {
            ModeKind::Lateral => "lateral",
            ModeKind::Axial => "axial",
            ModeKind::Torsional => "torsional",
            ModeKind::Coupled => "coupled",
        }
    }
}

/// Shares of a mode's kinetic energy φᴴMφ by DOF family; they sum to 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EnergyShares {
    pub lateral: f64,
    pub axial: f64,
    pub torsional: f64,
}

/// Share a family needs to name the mode's kind.
pub const DOMINANT_SHARE: f64 = 0.7;
/// Forward fraction above which a mode is forward (below 1 − this: backward).
pub const WHIRL_AGREEMENT: f64 = 0.95;
/// Orbits smaller than this fraction of the largest do not vote: near a shape
/// zero the orbit's direction is numerical noise.
const ORBIT_SIGNIFICANCE: f64 = 0.05;

/// Energy shares of a shape, the first `node_dof_count` DOFs the nodes' six each and
/// the rest pedestals' x, y (lateral). Shaft, rigid-body and pedestal mass keep x, y,
/// θx, θy apart from z and from θz, so the split is exact unless bearing added mass
/// couples families (then each family's own block of M counts).
pub fn energy_shares(mass: &Mat<f64>, node_dof_count: usize, shape: &[Complex64]) -> EnergyShares {
    let n = shape.len();
    let family = |i| family_index(crate::fem::dof_family(i, node_dof_count));
    let mut e = [0.0f64; 3];
    for i in 0..n {
        let fi = family(i);
        let mut acc = Complex64::new(0.0, 0.0);
        for j in 0..n {
            if family(j) == fi {
                let m = mass[(i, j)];
                if m != 0.0 {
                    acc += shape[j] * m;
                }
            }
        }
        e[fi] += (shape[i].conj() * acc).re;
    }
    shares_of(e)
}

/// Shares from the energies of the lateral, axial and torsional families
/// (all zero when the total is not positive and finite). Every solver path
/// sums its energies its own way and ends here.
pub(crate) fn shares_of(e: [f64; 3]) -> EnergyShares {
    let total: f64 = e.iter().sum();
    if total > 0.0 && total.is_finite() {
        EnergyShares {
            lateral: e[0] / total,
            axial: e[1] / total,
            torsional: e[2] / total,
        }
    } else {
        EnergyShares {
            lateral: 0.0,
            axial: 0.0,
            torsional: 0.0,
        }
    }
}

/// Index of a family in the `[lateral, axial, torsional]` energies.
pub(crate) fn family_index(f: DofFamily) -> usize {
    match f {
        DofFamily::Lateral => 0,
        DofFamily::Axial => 1,
        DofFamily::Torsional => 2,
    }
}

/// Kind from energy shares.
pub fn kind(shares: &EnergyShares) -> ModeKind {
    if shares.lateral >= DOMINANT_SHARE {
        ModeKind::Lateral
    } else if shares.axial >= DOMINANT_SHARE {
        ModeKind::Axial
    } else if shares.torsional >= DOMINANT_SHARE {
        ModeKind::Torsional
    } else {
        ModeKind::Coupled
    }
}

/// Whirl of an oscillating mode q = Re(φ e^{iωt}), ω > 0.
///
/// At each node x + iy = ½(X + iY)e^{iωt} + ½(X̄ + iȲ)e^{−iωt}: the counter-clockwise
/// radius is |X + iY|/2, the clockwise one |X − iY|/2. A node whirls forward when the
/// larger one turns the way its shaft spins. Votes are weighted by orbit size squared;
/// orbits below `ORBIT_SIGNIFICANCE` of the largest, and flat (planar) ones, abstain.
/// Translations decide; tilts (θy, −θx) are used only when no node translates.
pub fn whirl(
    model: &Model,
    spin_signs: &[f64],
    shape: &[Complex64],
    lateral_share: f64,
) -> (Whirl, f64) {
    if lateral_share < 0.01 {
        return (Whirl::None, 0.0);
    }
    let orbit = |node: usize, translational: bool| -> (f64, f64) {
        let at = crate::fem::first_dof(node);
        let (x, y) = if translational {
            (shape[at], shape[at + 1])
        } else {
            (shape[at + 4], -shape[at + 3])
        };
        let i = Complex64::new(0.0, 1.0);
        // |z| as √(re² + im²): hypot's overflow care is not needed on unit-scaled shapes
        // and costs ten times more in this inner loop.
        let abs = |z: Complex64| (z.re * z.re + z.im * z.im).sqrt();
        (abs(x + i * y) / 2.0, abs(x - i * y) / 2.0)
    };
    for translational in [true, false] {
        let mut largest = 0.0f64;
        for node in 0..model.node_count {
            let (f, b) = orbit(node, translational);
            largest = largest.max(f + b);
        }
        if largest <= 1e-9 {
            continue;
        }
        let (mut fwd, mut total) = (0.0, 0.0);
        for (si, shaft) in model.shafts.iter().enumerate() {
            let spin = spin_signs[si];
            for k in 0..shaft.node_count() {
                let node = shaft.node(k).0;
                let (f, b) = orbit(node, translational);
                let size = f + b;
                if size < ORBIT_SIGNIFICANCE * largest || (f - b).abs() < 1e-3 * size {
                    continue;
                }
                let w = size * size;
                total += w;
                if (f - b) * spin > 0.0 {
                    fwd += w;
                }
            }
        }
        if total == 0.0 {
            return (Whirl::Mixed, 0.5);
        }
        let fraction = fwd / total;
        let w = if fraction >= WHIRL_AGREEMENT {
            Whirl::Forward
        } else if fraction <= 1.0 - WHIRL_AGREEMENT {
            Whirl::Backward
        } else {
            Whirl::Mixed
        };
        return (w, fraction);
    }
    (Whirl::None, 0.0)
}

/// MAC(φa, φb) = |φaᴴφb|² / ((φaᴴφa)(φbᴴφb)) (Allemang & Brown 1982), in [0, 1];
/// 0 when either shape is zero or the lengths differ.
pub fn mac(a: &[Complex64], b: &[Complex64]) -> f64 {
    if a.len() != b.len() {
        return 0.0;
    }
    let mut ab = Complex64::new(0.0, 0.0);
    let (mut aa, mut bb) = (0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        ab += x.conj() * y;
        aa += x.norm_sqr();
        bb += y.norm_sqr();
    }
    if aa > 0.0 && bb > 0.0 {
        (ab.norm_sqr() / (aa * bb)).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

//! Mesh-stiffness maps (paper §3.3, Fig. 9): critical speeds as the mean mesh
//! stiffness of every helix (or of one gear set) is scaled, and the band a
//! time-varying mesh stiffness sweeps over one mesh cycle. Owns the factor sweep,
//! the linking of critical speeds across factors and the ripple band; the critical
//! speeds themselves come from `critical`.
//!
//! Linking: at each factor the critical speeds of one order are matched to those of
//! the previous factor by optimal MAC assignment of their mode shapes (MAC ≥ 0.5);
//! unmatched ones start new curves. Curves are numbered per order from the lowest
//! speed at the first factor up ("Ncs1", "Ncs2", …, as in the paper).
//!
//! Ripple band: helix i's stiffness runs over k_i(1 ± p_i/2) in a mesh cycle, p_i its
//! `variation_peak_to_peak`. The band of a critical speed is [N, N] over the two
//! extreme states "every helix at k_min" and "every helix at k_max" (the helices in
//! phase: the widest band; a stagger narrows it) and the nominal state; each extreme
//! critical is matched to the nominal one by order and MAC ≥ 0.5.

use super::critical::{critical_speeds_in_window, CriticalOptions, CriticalSpeed};
use super::{tracking, AnalysisError, ExcitationOrder, MeshScale};
use crate::fem::System;
use serde::Serialize;

/// Settings of a mesh-stiffness map.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshMapOptions {
    /// Stiffness factors applied to the mean mesh stiffness (e.g. 0.5 … 1.5).
    pub factors: Vec<f64>,
    /// Scale only this gear set's helices (index into `Model::gear_sets`); `None`: all.
    pub gear_set: Option<usize>,
    pub lo_rpm: f64,
    pub hi_rpm: f64,
    /// Critical-speed search at each factor (its `mesh_scale` is replaced).
    pub critical: CriticalOptions,
    /// Compute the ripple band of the nominal critical speeds.
    pub ripple: bool,
}

/// One critical speed followed over the factors; one entry per factor (NaN absent).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeshMapCurve {
    pub order: String,
    /// "Ncs`k`" within its order, numbered by speed at the first factor where present.
    pub label: String,
    pub speeds_rpm: Vec<f64>,
    pub frequencies_hz: Vec<f64>,
    #[serde(skip)]
    shapes: Vec<Option<Vec<num_complex::Complex64>>>,
}

/// The speed band of one nominal critical speed under the mesh-stiffness ripple.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RippleBand {
    pub order: String,
    pub track: usize,
    pub nominal_speed_rpm: f64,
    pub nominal_frequency_hz: f64,
    /// Critical speed with every helix at k_min = k(1 − p/2); NaN if not found.
    pub speed_at_k_min_rpm: f64,
    /// With every helix at k_max = k(1 + p/2).
    pub speed_at_k_max_rpm: f64,
    pub band_low_rpm: f64,
    pub band_high_rpm: f64,
}

/// A mesh-stiffness map.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeshMap {
    pub factors: Vec<f64>,
    pub load_nm: f64,
    pub gear_set: Option<String>,
    pub lo_rpm: f64,
    pub hi_rpm: f64,
    /// Critical speeds at each factor.
    pub critical_speeds: Vec<Vec<CriticalSpeed>>,
    pub curves: Vec<MeshMapCurve>,
    pub ripple_bands: Vec<RippleBand>,
}

/// MAC that links a critical speed across factors and to its ripple extremes.
const LINK_MAC: f64 = 0.5;

/// Critical speeds over a range of mesh-stiffness factors, and the ripple band.
pub fn mesh_map(
    system: &System,
    load_nm: f64,
    orders: &[ExcitationOrder],
    options: &MeshMapOptions,
) -> Result<MeshMap, AnalysisError> {
    mesh_map_with_progress(system, load_nm, orders, options, &|| {})
}

/// [`mesh_map`] calling `tick` after each stiffness state solved.
pub fn mesh_map_with_progress(
    system: &System,
    load_nm: f64,
    orders: &[ExcitationOrder],
    options: &MeshMapOptions,
    tick: &(dyn Fn() + Sync),
) -> Result<MeshMap, AnalysisError> {
    if options.factors.is_empty() {
        return Err(AnalysisError::invalid("mesh map", "no stiffness factors"));
    }
    if options.factors.iter().any(|f| !f.is_finite() || *f <= 0.0) {
        return Err(AnalysisError::invalid(
            "mesh map",
            "stiffness factors must be finite and > 0",
        ));
    }
    let model = system.model();
    let gear_set_name = match options.gear_set {
        Some(g) => Some(
            model
                .gear_sets
                .get(g)
                .ok_or_else(|| {
                    AnalysisError::invalid("mesh map", format!("gear set index {g} out of range"))
                })?
                .name
                .clone(),
        ),
        None => None,
    };
    let at = |scale: MeshScale| -> Result<Vec<CriticalSpeed>, AnalysisError> {
        let opts = CriticalOptions {
            mesh_scale: scale,
            ..options.critical.clone()
        };
        let r = critical_speeds_in_window(
            system,
            load_nm,
            options.lo_rpm,
            options.hi_rpm,
            orders,
            &opts,
        );
        tick();
        r
    };
    let mut per_factor = Vec::with_capacity(options.factors.len());
    for &factor in &options.factors {
        per_factor.push(at(MeshScale::Uniform {
            factor,
            gear_set: options.gear_set,
        })?);
    }
    let curves = link_curves(&per_factor, orders);

    let mut ripple_bands = Vec::new();
    if options.ripple {
        let in_set = |m: &crate::model::HelixMesh| options.gear_set.is_none_or(|g| g == m.gear_set);
        let extreme = |sign: f64| -> MeshScale {
            MeshScale::PerHelix(
                model
                    .meshes
                    .iter()
                    .map(|m| {
                        if in_set(m) {
                            1.0 + sign * 0.5 * m.variation_peak_to_peak
                        } else {
                            1.0
                        }
                    })
                    .collect(),
            )
        };
        let nominal = at(MeshScale::Nominal)?;
        let low = at(extreme(-1.0))?;
        let high = at(extreme(1.0))?;
        for c in &nominal {
            let matched = |set: &[CriticalSpeed]| -> f64 {
                set.iter()
                    .filter(|o| o.order == c.order)
                    .map(|o| (tracking::mac(&o.shape, &c.shape), o.speed_rpm))
                    .filter(|(m, _)| *m >= LINK_MAC)
                    .max_by(|a, b| a.0.total_cmp(&b.0))
                    .map_or(f64::NAN, |(_, s)| s)
            };
            let (kmin, kmax) = (matched(&low), matched(&high));
            let all = [c.speed_rpm, kmin, kmax];
            let finite = all.iter().copied().filter(|v| v.is_finite());
            let band_low = finite.clone().fold(f64::INFINITY, f64::min);
            let band_high = finite.fold(f64::NEG_INFINITY, f64::max);
            ripple_bands.push(RippleBand {
                order: c.order.clone(),
                track: c.track,
                nominal_speed_rpm: c.speed_rpm,
                nominal_frequency_hz: c.frequency_hz,
                speed_at_k_min_rpm: kmin,
                speed_at_k_max_rpm: kmax,
                band_low_rpm: band_low,
                band_high_rpm: band_high,
            });
        }
    }
    Ok(MeshMap {
        factors: options.factors.clone(),
        load_nm,
        gear_set: gear_set_name,
        lo_rpm: options.lo_rpm,
        hi_rpm: options.hi_rpm,
        critical_speeds: per_factor,
        curves,
        ripple_bands,
    })
}

fn link_curves(per_factor: &[Vec<CriticalSpeed>], orders: &[ExcitationOrder]) -> Vec<MeshMapCurve> {
    let n = per_factor.len();
    let mut out = Vec::new();
    for order in orders {
        let mut curves: Vec<MeshMapCurve> = Vec::new();
        let mut alive: Vec<usize> = Vec::new();
        for (k, set) in per_factor.iter().enumerate() {
            let here: Vec<&CriticalSpeed> = set.iter().filter(|c| c.order == order.name).collect();
            let score: Vec<Vec<f64>> = alive
                .iter()
                .map(|&c| {
                    let prev = curves[c].shapes[k - 1].as_deref().unwrap_or(&[]);
                    here.iter().map(|h| tracking::mac(prev, &h.shape)).collect()
                })
                .collect();
            let assignment = tracking::assign(&score, LINK_MAC);
            let mut owner = vec![None; here.len()];
            for (row, col) in assignment.iter().enumerate() {
                if let Some(c) = col {
                    owner[*c] = Some(alive[row]);
                }
            }
            let mut next = Vec::new();
            for (h, own) in here.iter().zip(owner) {
                let c = own.unwrap_or_else(|| {
                    curves.push(MeshMapCurve {
                        order: order.name.clone(),
                        label: String::new(),
                        speeds_rpm: vec![f64::NAN; n],
                        frequencies_hz: vec![f64::NAN; n],
                        shapes: vec![None; n],
                    });
                    curves.len() - 1
                });
                curves[c].speeds_rpm[k] = h.speed_rpm;
                curves[c].frequencies_hz[k] = h.frequency_hz;
                curves[c].shapes[k] = Some(h.shape.clone());
                next.push(c);
            }
            alive = next;
        }
        // Number by (first factor present, speed there).
        let key = |c: &MeshMapCurve| {
            let k = c.speeds_rpm.iter().position(|s| s.is_finite()).unwrap_or(n);
            (k, c.speeds_rpm.get(k).copied().unwrap_or(f64::INFINITY))
        };
        curves.sort_by(|a, b| {
            let (ka, sa) = key(a);
            let (kb, sb) = key(b);
            ka.cmp(&kb).then(sa.total_cmp(&sb))
        });
        for (i, c) in curves.iter_mut().enumerate() {
            c.label = format!("Ncs{}", i + 1);
        }
        out.extend(curves);
    }
    out
}

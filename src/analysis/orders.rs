//! Excitation orders of a model: gear-mesh harmonics and shaft orders, as multiples
//! of the reference shaft's speed. Owns naming and lookup; computes no modes.

use super::AnalysisError;
use crate::model::Model;
use serde::Serialize;

/// An excitation proportional to the reference shaft speed: `per_rev` events per
/// reference-shaft revolution, so f = per_rev · speed_rpm / 60 Hz.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExcitationOrder {
    /// `"mesh SET H×"` or `"SHAFT shaft K×"`.
    pub name: String,
    pub per_rev: f64,
    /// What excites at this order (the severity of its crossings depends on it).
    #[serde(skip)]
    pub source: OrderSource,
}

/// The physical source of an order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OrderSource {
    /// Harmonic `harmonic` of gear set `gear_set`'s tooth-mesh frequency.
    Mesh { gear_set: usize, harmonic: u32 },
    /// `multiple` × the speed of shaft `shaft` (1×: unbalance).
    Shaft { shaft: usize, multiple: u32 },
    /// Named by a user, with no source the model can state.
    #[default]
    Other,
}

impl ExcitationOrder {
    /// Excitation frequency at a reference shaft speed (either direction of rotation
    /// excites at |speed|).
    pub fn frequency_hz(&self, speed_rpm: f64) -> f64 {
        self.per_rev * speed_rpm.abs() / 60.0
    }
}

/// Every order the model's `excitation` section asks for: for each gear set and mesh
/// harmonic h, h·z_a·|ratio(shaft a)| (tooth-mesh frequency f = z·n/60); for each
/// shaft and order k, k·|ratio(shaft)|. Gear sets first, in model order.
pub fn excitation_orders(model: &Model) -> Vec<ExcitationOrder> {
    let mut out = Vec::new();
    for (gear_set, set) in model.gear_sets.iter().enumerate() {
        let ratio = model
            .shafts
            .get(set.shaft_a)
            .map_or(1.0, |s| s.speed_ratio.abs());
        for &h in &model.excitation.mesh_harmonics {
            out.push(ExcitationOrder {
                name: format!("mesh {} {}×", set.name, h),
                per_rev: f64::from(h) * f64::from(set.teeth_a) * ratio,
                source: OrderSource::Mesh {
                    gear_set,
                    harmonic: h,
                },
            });
        }
    }
    for (index, shaft) in model.shafts.iter().enumerate() {
        for &k in &model.excitation.shaft_orders {
            out.push(ExcitationOrder {
                name: format!("{} shaft {}×", shaft.name, k),
                per_rev: f64::from(k) * shaft.speed_ratio.abs(),
                source: OrderSource::Shaft {
                    shaft: index,
                    multiple: k,
                },
            });
        }
    }
    out
}

/// The order called `name` (exact match; an ASCII "x" is accepted for "×").
pub fn find_order<'a>(orders: &'a [ExcitationOrder], name: &str) -> Option<&'a ExcitationOrder> {
    let wanted = normalise(name);
    orders.iter().find(|o| normalise(&o.name) == wanted)
}

/// The orders named in `names`, in that order; every name must exist.
pub fn select_orders(
    orders: &[ExcitationOrder],
    names: &[String],
) -> Result<Vec<ExcitationOrder>, AnalysisError> {
    names
        .iter()
        .map(|n| {
            find_order(orders, n)
                .cloned()
                .ok_or_else(|| AnalysisError::UnknownOrder {
                    name: n.clone(),
                    known: orders
                        .iter()
                        .map(|o| o.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                })
        })
        .collect()
}

fn normalise(name: &str) -> String {
    name.trim().replace('×', "x").to_lowercase()
}

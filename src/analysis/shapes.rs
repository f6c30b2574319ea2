//! Mode shapes per node, in the normalisation the `modal --shapes` JSON and the
//! mode-shape figure state: the complex displacement vector scaled so that its
//! largest translational component (x, y or z over every node, or a pedestal's x,
//! y) is exactly 1 + 0i.
//! Rotations keep the same scale (rad per unit of that translation). A mode that
//! hardly translates (every translation below [`TRANSLATION_SIGNIFICANCE`] of the
//! largest rotation: torsional and rigid-body spin modes) is scaled by its largest
//! rotation instead, so that it does not read 10¹² rad. Pedestals' motions come in
//! the same scale ([`pedestal_shapes`]). Pure
//! bookkeeping on a solved shape; no solve here.

use crate::model::Model;
use num_complex::Complex64;

/// Translations below this fraction of the largest rotation (m against rad) do not
/// set the scale.
pub const TRANSLATION_SIGNIFICANCE: f64 = 1e-3;

/// One node's six complex displacements (x, y, z, θx, θy, θz).
#[derive(Debug, Clone, PartialEq)]
pub struct NodeShape {
    pub shaft: usize,
    /// Index of the node along its shaft (FE numbering).
    pub local_node: usize,
    /// The description file's node number, when this node is one.
    pub file_node: Option<usize>,
    /// Axial position from the shaft's left end, m.
    pub position_m: f64,
    pub dofs: [Complex64; 6],
}

/// One pedestal's two complex displacements (x, y).
#[derive(Debug, Clone, PartialEq)]
pub struct PedestalShape {
    /// Index of the bearing the pedestal carries, in [`Model::bearings`].
    pub bearing: usize,
    pub dofs: [Complex64; 2],
}

/// The shape `phi` (one entry per global DOF) per node and shaft, normalised as the
/// module docs state. A shape without translation is scaled by its largest entry.
pub fn mode_shape(model: &Model, phi: &[Complex64]) -> Vec<NodeShape> {
    let scale = normalisation(model, phi);
    let mut out = Vec::with_capacity(model.node_count);
    for (si, shaft) in model.shafts.iter().enumerate() {
        for k in 0..shaft.node_count() {
            let g = shaft.node(k).0;
            let mut dofs = [Complex64::new(0.0, 0.0); 6];
            for (d, v) in dofs.iter_mut().enumerate() {
                *v = phi
                    .get(6 * g + d)
                    .map_or(Complex64::new(0.0, 0.0), |z| z * scale);
            }
            out.push(NodeShape {
                shaft: si,
                local_node: k,
                file_node: shaft.file_nodes.iter().position(|n| n.0 == g),
                position_m: shaft.node_positions_m.get(k).copied().unwrap_or(0.0),
                dofs,
            });
        }
    }
    out
}

/// The pedestals' motions in shape `phi`, in the scale of [`mode_shape`], in bearing
/// order (empty when no bearing sits on a pedestal).
pub fn pedestal_shapes(model: &Model, phi: &[Complex64]) -> Vec<PedestalShape> {
    let scale = normalisation(model, phi);
    model
        .bearings
        .iter()
        .enumerate()
        .filter_map(|(bearing, b)| {
            let dofs = model
                .pedestal_dofs(b.pedestal.as_ref()?)
                .map(|i| phi.get(i).map_or(Complex64::new(0.0, 0.0), |z| z * scale));
            Some(PedestalShape { bearing, dofs })
        })
        .collect()
}

/// The factor that makes `phi`'s largest translation 1 + 0i (see the module docs).
fn normalisation(model: &Model, phi: &[Complex64]) -> Complex64 {
    let largest = |filter: &dyn Fn(usize) -> bool| {
        phi.iter()
            .enumerate()
            .filter(|(i, _)| filter(*i))
            .max_by(|a, b| a.1.norm().total_cmp(&b.1.norm()))
            .map(|(_, z)| *z)
    };
    let rotation = largest(&|i| !model.is_translation(i)).map_or(0.0, |z| z.norm());
    let pivot = largest(&|i| model.is_translation(i))
        .filter(|z| z.norm() > 0.0 && z.norm() >= TRANSLATION_SIGNIFICANCE * rotation)
        .or_else(|| largest(&|_| true))
        .filter(|z| z.norm() > 0.0)
        .unwrap_or(Complex64::new(1.0, 0.0));
    Complex64::new(1.0, 0.0) / pivot
}

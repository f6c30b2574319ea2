//! The DOF layout of a model: six DOFs per node in the paper's order (eq. 4,
//! z the shaft axis), node after node, then each bearing pedestal's x and y.
//!
//! Owns: [`Dof`] (the local order), [`DOF_PER_NODE`], [`first_dof`] (where a
//! node's DOFs start in the global vector; [`super::NodeId::dof`] for one DOF),
//! [`DofFamily`] (lateral, axial, torsional) and [`dof_family`] (the family of a
//! global index). Global indices are computed from these, nowhere by hand.
//!
//! Must not: know elements or matrices (that is `fem`, which uses this).

/// DOFs at every node: three translations, three rotations.
pub const DOF_PER_NODE: usize = 6;

/// Index of node `node`'s first DOF in the global vector (nodes come first,
/// in order, then the pedestals).
pub const fn first_dof(node: usize) -> usize {
    DOF_PER_NODE * node
}

/// Local DOF order at every node (paper eq. 4): z is the shaft axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Dof {
    X = 0,
    Y = 1,
    Z = 2,
    ThetaX = 3,
    ThetaY = 4,
    ThetaZ = 5,
}

impl Dof {
    /// All six in order.
    pub const ALL: [Dof; 6] = [
        Dof::X,
        Dof::Y,
        Dof::Z,
        Dof::ThetaX,
        Dof::ThetaY,
        Dof::ThetaZ,
    ];

    /// Which motion family a DOF belongs to (for modal energy shares).
    pub fn family(self) -> DofFamily {
        match self {
            Dof::X | Dof::Y | Dof::ThetaX | Dof::ThetaY => DofFamily::Lateral,
            Dof::Z => DofFamily::Axial,
            Dof::ThetaZ => DofFamily::Torsional,
        }
    }

    /// The DOF of a node DOF's global index.
    pub fn of_index(index: usize) -> Dof {
        Self::ALL[index % DOF_PER_NODE]
    }
}

/// The motion family of global DOF `index` when the first `node_dof_count` DOFs
/// are the nodes' six each and the rest are pedestals' x and y (lateral).
pub fn dof_family(index: usize, node_dof_count: usize) -> DofFamily {
    if index < node_dof_count {
        Dof::of_index(index).family()
    } else {
        DofFamily::Lateral
    }
}

/// Motion families of a mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DofFamily {
    Lateral,
    Axial,
    Torsional,
}

//! Finite elements of the geared rotor and their assembly (paper §2).
//!
//! Owns the element matrices — Timoshenko shaft ([`shaft`]), rigid body
//! ([`rigid_body`]), helical mesh ([`mesh`]) — and the global [`System`]
//! ([`assembly`]) with its per-operating-point matrices. Every element uses
//! the same DOF order per node, [`Dof`], and one signature: element matrices
//! in, nothing else. Bearings (with their added mass and pedestals) are 6×6
//! coefficient blocks the assembly places itself. No eigen-analysis here: that is
//! `modal`.

pub mod assembly;
pub mod mesh;
pub mod rigid_body;
pub mod shaft;

pub use assembly::{
    AssemblyError, Matrices, OperatingPoint, SparseMatrices, SparsePattern, System,
};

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

    /// The DOF of a global index (6 per node).
    pub fn of_index(index: usize) -> Dof {
        Self::ALL[index % 6]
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

/// A fixed-size element matrix: 12×12 for two-node elements.
pub type Matrix12 = nalgebra::SMatrix<f64, 12, 12>;
/// 6×6 single-node element matrix.
pub type Matrix6 = nalgebra::SMatrix<f64, 6, 6>;

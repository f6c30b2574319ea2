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

// The DOF vocabulary belongs to the model (nodes, then pedestals); the elements
// and everything above use it through here as well.
pub use crate::model::dof::{dof_family, first_dof, Dof, DofFamily, DOF_PER_NODE};

/// A fixed-size element matrix: 12×12 for two-node elements.
pub type Matrix12 = nalgebra::SMatrix<f64, 12, 12>;
/// 6×6 single-node element matrix.
pub type Matrix6 = nalgebra::SMatrix<f64, 6, 6>;

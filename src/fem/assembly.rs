//! Global assembly of a branched geared rotor (paper §2.5, eqs. 37–38).
//!
//! [`System::new`] assembles everything that does not depend on the operating
//! point once: mass, shaft stiffness, one unit-speed gyroscopic matrix per shaft,
//! and each helix's line-of-action vector. [`System::matrices`] then builds
//! M, C + Σ_s Ω_s G_s and K for an [`OperatingPoint`] (speed, load, mesh
//! stiffness) — the only work repeated when the rig's speed or load moves.

use super::{mesh, rigid_body, shaft::TimoshenkoShaft, Dof};
use crate::model::{MeshDamping, Model, NodeId};
use faer::Mat;
use thiserror::Error;

/// The model cannot be turned into a well-posed system.
#[derive(Debug, Error)]
pub enum AssemblyError {
    #[error("operating point: {0}")]
    OperatingPoint(String),
}

/// One helix's rank-1 coupling: δ = Σ g_i q[dofs_i].
#[derive(Debug, Clone, PartialEq)]
pub struct MeshCoupling {
    pub dofs: [usize; 12],
    pub direction: [f64; 12],
    /// m_e with 1/m_e = Σ g_i² / M_ii: the mass the mesh spring sees, for damping ratios.
    pub equivalent_mass_kg: f64,
}

/// The assembled, operating-point-independent part of the model.
#[derive(Debug, Clone)]
pub struct System {
    model: Model,
    mass: Mat<f64>,
    shaft_stiffness: Mat<f64>,
    /// Per shaft, per unit spin speed of that shaft (rad/s).
    gyroscopic: Vec<Mat<f64>>,
    couplings: Vec<MeshCoupling>,
}

/// Everything that sets the matrices at one instant of running.
#[derive(Debug, Clone, PartialEq)]
pub struct OperatingPoint {
    /// Reference (input) shaft speed.
    pub speed_rpm: f64,
    /// Input torque on the reference shaft.
    pub load_nm: f64,
    /// Signed spin speed of each shaft.
    pub shaft_speeds_rad_s: Vec<f64>,
    /// Mean mesh stiffness of each helix along its tooth normal.
    pub mesh_stiffness_n_per_m: Vec<f64>,
    /// Mesh damping of each helix.
    pub mesh_damping_n_s_per_m: Vec<f64>,
}

/// M q̈ + D q̇ + K q = 0 at one operating point, D = C + Σ_s Ω_s G_s.
#[derive(Debug, Clone)]
pub struct Matrices {
    pub mass: Mat<f64>,
    pub damping: Mat<f64>,
    pub stiffness: Mat<f64>,
}

impl System {
    /// Assembles the speed- and load-independent matrices.
    pub fn new(model: &Model) -> Result<Self, AssemblyError> {
        let n = model.dof_count();
        let mut mass = Mat::<f64>::zeros(n, n);
        let mut stiffness = Mat::<f64>::zeros(n, n);
        let mut gyroscopic = vec![Mat::<f64>::zeros(n, n); model.shafts.len()];
        for (si, shaft) in model.shafts.iter().enumerate() {
            for e in &shaft.elements {
                let em = TimoshenkoShaft {
                    length_m: e.length_m,
                    outer_diameter_m: e.outer_diameter_m,
                    inner_diameter_m: e.inner_diameter_m,
                    material: e.material,
                }
                .matrices();
                let base = 6 * e.left.0;
                for r in 0..12 {
                    for c in 0..12 {
                        mass[(base + r, base + c)] += em.mass[(r, c)];
                        stiffness[(base + r, base + c)] += em.stiffness[(r, c)];
                        gyroscopic[si][(base + r, base + c)] += em.gyroscopic[(r, c)];
                    }
                }
            }
        }
        for body in &model.rigid_bodies {
            let (m, g) = (rigid_body::mass(body), rigid_body::gyroscopic(body));
            let base = 6 * body.node.0;
            for r in 0..6 {
                for c in 0..6 {
                    mass[(base + r, base + c)] += m[(r, c)];
                    gyroscopic[body.shaft][(base + r, base + c)] += g[(r, c)];
                }
            }
        }
        let couplings = model
            .meshes
            .iter()
            .map(|m| {
                let mut dofs = [0usize; 12];
                for (k, d) in Dof::ALL.iter().enumerate() {
                    dofs[k] = m.node_a.dof(*d);
                    dofs[6 + k] = m.node_b.dof(*d);
                }
                let direction = mesh::line_of_action(m);
                let inv_me: f64 = dofs
                    .iter()
                    .zip(&direction)
                    .map(|(&i, g)| g * g / mass[(i, i)])
                    .sum();
                MeshCoupling {
                    dofs,
                    direction,
                    equivalent_mass_kg: 1.0 / inv_me,
                }
            })
            .collect();
        Ok(Self {
            model: model.clone(),
            mass,
            shaft_stiffness: stiffness,
            gyroscopic,
            couplings,
        })
    }

    /// The model this system was assembled from.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Number of DOF.
    pub fn dof_count(&self) -> usize {
        self.mass.nrows()
    }

    /// The global mass matrix.
    pub fn mass(&self) -> &Mat<f64> {
        &self.mass
    }

    /// Shaft-only stiffness (no bearings, no meshes).
    pub fn shaft_stiffness(&self) -> &Mat<f64> {
        &self.shaft_stiffness
    }

    /// Unit-speed gyroscopic matrix of each shaft.
    pub fn gyroscopic(&self) -> &[Mat<f64>] {
        &self.gyroscopic
    }

    /// Each helix's line-of-action coupling.
    pub fn couplings(&self) -> &[MeshCoupling] {
        &self.couplings
    }

    /// The operating point at reference speed `speed_rpm` and input torque `load_nm`,
    /// with each helix's mean stiffness from its load law. Callers may override
    /// `mesh_stiffness_n_per_m` (mesh-stiffness maps) and call [`Self::refresh_damping`].
    pub fn operating_point(
        &self,
        speed_rpm: f64,
        load_nm: f64,
    ) -> Result<OperatingPoint, AssemblyError> {
        if !speed_rpm.is_finite() {
            return Err(AssemblyError::OperatingPoint(format!(
                "speed {speed_rpm} rpm is not finite"
            )));
        }
        if !load_nm.is_finite() {
            return Err(AssemblyError::OperatingPoint(format!(
                "load {load_nm} N·m is not finite"
            )));
        }
        let omega = speed_rpm * std::f64::consts::PI / 30.0;
        let shaft_speeds_rad_s = self
            .model
            .shafts
            .iter()
            .map(|s| s.speed_ratio * omega)
            .collect();
        let mesh_stiffness_n_per_m = self
            .model
            .meshes
            .iter()
            .map(|m| {
                let set = &self.model.gear_sets[m.gear_set];
                mesh::mean_stiffness(
                    m,
                    load_nm,
                    self.model.shafts[set.shaft_a].speed_ratio,
                    set.helices.len(),
                )
            })
            .collect();
        let mut op = OperatingPoint {
            speed_rpm,
            load_nm,
            shaft_speeds_rad_s,
            mesh_stiffness_n_per_m,
            mesh_damping_n_s_per_m: Vec::new(),
        };
        self.refresh_damping(&mut op);
        Ok(op)
    }

    /// Recomputes mesh damping from the (possibly overridden) mesh stiffness.
    pub fn refresh_damping(&self, op: &mut OperatingPoint) {
        op.mesh_damping_n_s_per_m = self
            .model
            .meshes
            .iter()
            .zip(&self.couplings)
            .zip(&op.mesh_stiffness_n_per_m)
            .map(|((m, c), &k)| match m.damping {
                None => 0.0,
                Some(MeshDamping::Coefficient(c)) => c,
                Some(MeshDamping::Ratio(z)) => 2.0 * z * (k * c.equivalent_mass_kg).sqrt(),
            })
            .collect();
    }

    /// M, C + Σ Ω_s G_s and K at an operating point.
    pub fn matrices(&self, op: &OperatingPoint) -> Matrices {
        let mut k = self.shaft_stiffness.clone();
        let n = self.dof_count();
        let mut d = Mat::<f64>::zeros(n, n);
        for (g, &omega) in self.gyroscopic.iter().zip(&op.shaft_speeds_rad_s) {
            if omega != 0.0 {
                d += faer::Scale(omega) * g;
            }
        }
        for b in &self.model.bearings {
            let shaft_rpm = op.shaft_speeds_rad_s[b.shaft] * 30.0 / std::f64::consts::PI;
            let (kb, cb) = b.at(shaft_rpm);
            let base = 6 * b.node.0;
            for r in 0..6 {
                for c in 0..6 {
                    k[(base + r, base + c)] += kb[r][c];
                    d[(base + r, base + c)] += cb[r][c];
                }
            }
        }
        for ((cpl, &km), &cm) in self
            .couplings
            .iter()
            .zip(&op.mesh_stiffness_n_per_m)
            .zip(&op.mesh_damping_n_s_per_m)
        {
            for (i, &gi) in cpl.dofs.iter().zip(&cpl.direction) {
                for (j, &gj) in cpl.dofs.iter().zip(&cpl.direction) {
                    k[(*i, *j)] += km * gi * gj;
                    d[(*i, *j)] += cm * gi * gj;
                }
            }
        }
        Matrices {
            mass: self.mass.clone(),
            damping: d,
            stiffness: k,
        }
    }

    /// Global DOF index of a node's local DOF.
    pub fn dof(&self, node: NodeId, local: Dof) -> usize {
        node.dof(local)
    }
}

/// The shared sparsity pattern of M, D and K in compressed sparse columns: row indices
/// of each column sorted and unique. The fast modal path factors and multiplies on it
/// instead of on n×n dense storage.
#[derive(Debug, Clone, PartialEq)]
pub struct SparsePattern {
    /// Matrix dimension (square).
    pub n: usize,
    /// Column j's entries are `col_ptr[j]..col_ptr[j + 1]`.
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
}

impl SparsePattern {
    /// Position of entry (row, col) in the value arrays, if it is in the pattern.
    pub fn position(&self, row: usize, col: usize) -> Option<usize> {
        let (start, end) = (*self.col_ptr.get(col)?, *self.col_ptr.get(col + 1)?);
        self.row_idx[start..end]
            .binary_search(&row)
            .ok()
            .map(|k| start + k)
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }
}

/// M, D = C + Σ_s Ω_s G_s and K at one operating point, stored on one [`SparsePattern`]:
/// `mass[p]`, `damping[p]` and `stiffness[p]` are the entries at position `p`.
#[derive(Debug, Clone)]
pub struct SparseMatrices {
    pub pattern: SparsePattern,
    pub mass: Vec<f64>,
    pub damping: Vec<f64>,
    pub stiffness: Vec<f64>,
}

impl System {
    /// The pattern every operating point's matrices fit: the full 6×6 blocks of each
    /// node pair a shaft element, rigid body, bearing or mesh couples. Built from the
    /// topology in O(nodes), so it costs nothing to recompute.
    pub fn sparse_pattern(&self) -> SparsePattern {
        let nodes = self.model.node_count;
        let mut adjacent: Vec<Vec<usize>> = (0..nodes).map(|a| vec![a]).collect();
        let mut couple = |a: usize, b: usize| {
            adjacent[a].push(b);
            adjacent[b].push(a);
        };
        for shaft in &self.model.shafts {
            for e in &shaft.elements {
                couple(e.left.0, e.left.0 + 1);
            }
        }
        for m in &self.model.meshes {
            couple(m.node_a.0, m.node_b.0);
        }
        let n = self.dof_count();
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for list in &mut adjacent {
            list.sort_unstable();
            list.dedup();
        }
        for j in 0..n {
            for &a in &adjacent[j / 6] {
                row_idx.extend(6 * a..6 * a + 6);
            }
            col_ptr.push(row_idx.len());
        }
        SparsePattern {
            n,
            col_ptr,
            row_idx,
        }
    }

    /// The same M, D and K as [`Self::matrices`], assembled on [`Self::sparse_pattern`]
    /// without forming any n×n matrix: O(nnz) per shaft instead of O(n²).
    pub fn sparse_matrices(&self, op: &OperatingPoint) -> SparseMatrices {
        let pattern = self.sparse_pattern();
        let nnz = pattern.nnz();
        let mut mass = vec![0.0; nnz];
        let mut stiffness = vec![0.0; nnz];
        let mut damping = vec![0.0; nnz];
        let spinning: Vec<(&Mat<f64>, f64)> = self
            .gyroscopic
            .iter()
            .zip(&op.shaft_speeds_rad_s)
            .filter(|(_, &w)| w != 0.0)
            .map(|(g, &w)| (g, w))
            .collect();
        for j in 0..pattern.n {
            for p in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
                let i = pattern.row_idx[p];
                mass[p] = self.mass[(i, j)];
                stiffness[p] = self.shaft_stiffness[(i, j)];
                damping[p] = spinning.iter().map(|(g, w)| w * g[(i, j)]).sum();
            }
        }
        let add = |values: &mut [f64], i: usize, j: usize, v: f64| {
            // Every bearing and mesh block is in the pattern by construction.
            if let Some(p) = pattern.position(i, j) {
                values[p] += v;
            }
        };
        for b in &self.model.bearings {
            let shaft_rpm = op.shaft_speeds_rad_s[b.shaft] * 30.0 / std::f64::consts::PI;
            let (kb, cb) = b.at(shaft_rpm);
            let base = 6 * b.node.0;
            for r in 0..6 {
                for c in 0..6 {
                    add(&mut stiffness, base + r, base + c, kb[r][c]);
                    add(&mut damping, base + r, base + c, cb[r][c]);
                }
            }
        }
        for ((cpl, &km), &cm) in self
            .couplings
            .iter()
            .zip(&op.mesh_stiffness_n_per_m)
            .zip(&op.mesh_damping_n_s_per_m)
        {
            for (i, &gi) in cpl.dofs.iter().zip(&cpl.direction) {
                for (j, &gj) in cpl.dofs.iter().zip(&cpl.direction) {
                    add(&mut stiffness, *i, *j, km * gi * gj);
                    add(&mut damping, *i, *j, cm * gi * gj);
                }
            }
        }
        SparseMatrices {
            pattern,
            mass,
            damping,
            stiffness,
        }
    }
}

impl Matrices {
    /// These matrices on the pattern of their nonzero entries (the union over M, D
    /// and K). O(n²): for matrices that only exist densely.
    pub fn to_sparse(&self) -> SparseMatrices {
        let n = self.mass.nrows();
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        let (mut mass, mut damping, mut stiffness) = (Vec::new(), Vec::new(), Vec::new());
        col_ptr.push(0);
        for j in 0..n {
            for i in 0..n {
                let (m, d, k) = (
                    self.mass[(i, j)],
                    self.damping[(i, j)],
                    self.stiffness[(i, j)],
                );
                if m != 0.0 || d != 0.0 || k != 0.0 || i == j {
                    row_idx.push(i);
                    mass.push(m);
                    damping.push(d);
                    stiffness.push(k);
                }
            }
            col_ptr.push(row_idx.len());
        }
        SparseMatrices {
            pattern: SparsePattern {
                n,
                col_ptr,
                row_idx,
            },
            mass,
            damping,
            stiffness,
        }
    }
}

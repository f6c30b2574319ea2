//! Global assembly of a branched geared rotor (paper §2.5, eqs. 37–38).
//!
//! [`System::new`] assembles everything that does not depend on the operating
//! point once: mass, shaft stiffness, one unit-speed gyroscopic matrix per shaft,
//! and each helix's line-of-action vector. [`System::sparse_matrices`] then builds
//! M, C + Σ_s Ω_s G_s and K for an [`OperatingPoint`] (speed, load, mesh
//! stiffness) — the only work repeated when the rig's speed or load moves.
//!
//! Bearings act on their node's six DOFs; a bearing on a pedestal acts on the
//! motion of its node relative to the pedestal's two DOFs (x, y), numbered after
//! every node's six ([`Model::pedestal_dofs`]), and the pedestal's own spring,
//! damper and mass act on those two. Bearing added mass enters M at each operating
//! point (it may follow a speed table). A model with negative direct bearing
//! stiffness (seals) is assembled only when K at standstill and rated load keeps no
//! negative eigenvalue ([`AssemblyError::StaticallyUnstable`]).
//!
//! Storage is sparse throughout: every matrix lives on one [`SparsePattern`] (the
//! 6×6 blocks of the node pairs an element couples), so a 12,000-DOF shaft costs
//! megabytes, not gigabytes. [`System::matrices`] gives the dense n×n form for the
//! solvers that need it (the dense modal solve, the time integrator) and costs O(n²).

use super::{mesh, rigid_body, shaft::TimoshenkoShaft, Dof};
use crate::model::{Bearing, Coefficients, MeshDamping, Model, NodeId, PEDESTAL_DOFS};
use faer::Mat;
use std::sync::Arc;
use thiserror::Error;

/// The model cannot be turned into a well-posed system.
#[derive(Debug, Error)]
pub enum AssemblyError {
    #[error("operating point: {0}")]
    OperatingPoint(String),
    /// Negative direct bearing stiffness makes K indefinite: some static deflection
    /// lowers the strain energy, so the machine buckles at standstill.
    #[error("{bearings}: negative direct stiffness makes the assembled stiffness at standstill and rated load ({load_nm} N·m) indefinite (it has a negative eigenvalue): the machine is statically unstable; raise that stiffness or the supports' positive stiffness")]
    StaticallyUnstable {
        /// The bearings with negative direct stiffness, as `bearing 'name' (bearings[i])`.
        bearings: String,
        load_nm: f64,
    },
}

/// One helix's rank-1 coupling: δ = Σ g_i q\[dofs_i\].
#[derive(Debug, Clone, PartialEq)]
pub struct MeshCoupling {
    pub dofs: [usize; 12],
    pub direction: [f64; 12],
    /// m_e with 1/m_e = Σ g_i² / M_ii: the mass the mesh spring sees, for damping ratios.
    pub equivalent_mass_kg: f64,
}

impl MeshCoupling {
    /// The helix's deflection along its line of action, δ = Σ g_i q\[dofs_i\], for a real
    /// or complex displacement vector q.
    pub fn deflection<T>(&self, q: &[T]) -> T
    where
        T: Copy + std::ops::Mul<f64, Output = T> + std::iter::Sum<T>,
    {
        self.dofs
            .iter()
            .zip(&self.direction)
            .map(|(&i, &g)| q[i] * g)
            .sum()
    }
}

/// The assembled, operating-point-independent part of the model, on one sparse
/// pattern.
#[derive(Debug, Clone)]
pub struct System {
    model: Model,
    pattern: Arc<SparsePattern>,
    mass: Vec<f64>,
    shaft_stiffness: Vec<f64>,
    /// Per shaft, per unit spin speed of that shaft (rad/s), on the pattern.
    gyroscopic: Vec<Vec<f64>>,
    couplings: Vec<MeshCoupling>,
    /// Positions of each bearing's block (its node's 6 DOFs, then its pedestal's 2 if
    /// it has one) and each mesh's 12×12 block in the pattern (row-major within the
    /// block), found once.
    bearing_blocks: Vec<Vec<usize>>,
    mesh_blocks: Vec<[usize; 144]>,
}

/// The static-stability check's shift, relative to the largest natural frequency
/// scale: eigenvalues ω² of K above −(this · ω_max)² count as the rigid-body null
/// space's round-off (≈ 1e-16 ω_max²), below it as a negative stiffness direction.
pub const STABILITY_RELATIVE: f64 = 1e-5;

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

/// M q̈ + D q̇ + K q = 0 at one operating point, D = C + Σ_s Ω_s G_s, dense.
#[derive(Debug, Clone)]
pub struct Matrices {
    pub mass: Mat<f64>,
    pub damping: Mat<f64>,
    pub stiffness: Mat<f64>,
}

/// Positions, in the pattern's value arrays, of the dense block that couples the
/// DOFs of `nodes` with each other, row-major over (6·nodes.len())².
fn block_positions(pattern: &SparsePattern, nodes: &[usize]) -> Vec<usize> {
    let w = super::DOF_PER_NODE * nodes.len();
    let mut out = vec![0usize; w * w];
    for (cb, &col_node) in nodes.iter().enumerate() {
        for c in 0..6 {
            let col = super::first_dof(col_node) + c;
            for (rb, &row_node) in nodes.iter().enumerate() {
                // The pattern holds each coupled node pair as a full block whose six rows
                // are contiguous and sorted, so one search per block suffices.
                let start = pattern
                    .position(super::first_dof(row_node), col)
                    .unwrap_or_else(|| {
                        unreachable!(
                            "node pair ({row_node}, {col_node}) is in the pattern by construction"
                        )
                    });
                for r in 0..6 {
                    out[(6 * rb + r) * w + 6 * cb + c] = start + r;
                }
            }
        }
    }
    out
}

/// The DOFs a bearing's coefficients act on: its node's six, then its pedestal's x, y.
fn bearing_dofs(model: &Model, b: &Bearing) -> Vec<usize> {
    let mut dofs: Vec<usize> = (0..6).map(|d| b.node.first_dof() + d).collect();
    if let Some(p) = &b.pedestal {
        dofs.extend(model.pedestal_dofs(p));
    }
    dofs
}

/// Positions in the pattern's value arrays of the dense block over `dofs`, row-major.
fn dof_block_positions(pattern: &SparsePattern, dofs: &[usize]) -> Vec<usize> {
    let mut out = Vec::with_capacity(dofs.len() * dofs.len());
    for &r in dofs {
        for &c in dofs {
            out.push(pattern.position(r, c).unwrap_or_else(|| {
                unreachable!("bearing DOF pair ({r}, {c}) is in the pattern by construction")
            }));
        }
    }
    out
}

/// Adds `scale` times bearing coefficients `coeffs` (on the node's 6 DOFs) to
/// `values` at the bearing's `block`. On a pedestal the bearing acts on the relative
/// motion r = q_node − P q_pedestal (P puts the pedestal's x, y on the node's x, y),
/// so the block is Tᵀ C T with T = [I₆, −P]: C, −C P, −Pᵀ C and Pᵀ C P.
fn add_bearing_block(values: &mut [f64], block: &[usize], coeffs: &Coefficients, scale: f64) {
    let w = if block.len() == 36 { 6 } else { 8 };
    // Entry (row, k) of T: a node DOF k is itself, a pedestal DOF minus the node DOF
    // it carries.
    let t = |row: usize, k: usize| -> f64 {
        if k < 6 {
            f64::from(u8::from(row == k))
        } else if row == PEDESTAL_DOFS[k - 6] {
            -1.0
        } else {
            0.0
        }
    };
    for a in 0..w {
        for b in 0..w {
            let mut v = 0.0;
            for (r, row) in coeffs.iter().enumerate() {
                let ta = t(r, a);
                if ta == 0.0 {
                    continue;
                }
                for (c, &x) in row.iter().enumerate() {
                    v += ta * x * t(c, b);
                }
            }
            if v != 0.0 {
                values[block[a * w + b]] += scale * v;
            }
        }
    }
}

impl System {
    /// Assembles the speed- and load-independent matrices.
    pub fn new(model: &Model) -> Result<Self, AssemblyError> {
        let pattern = Arc::new(pattern_of(model));
        let nnz = pattern.nnz();
        let mut mass = vec![0.0; nnz];
        let mut stiffness = vec![0.0; nnz];
        let mut gyroscopic = vec![vec![0.0; nnz]; model.shafts.len()];
        for (si, shaft) in model.shafts.iter().enumerate() {
            for e in &shaft.elements {
                let em = TimoshenkoShaft::of(e).matrices();
                let at = block_positions(&pattern, &[e.left.0, e.left.0 + 1]);
                for r in 0..12 {
                    for c in 0..12 {
                        let p = at[r * 12 + c];
                        mass[p] += em.mass[(r, c)];
                        stiffness[p] += em.stiffness[(r, c)];
                        gyroscopic[si][p] += em.gyroscopic[(r, c)];
                    }
                }
            }
        }
        for body in &model.rigid_bodies {
            let (m, g) = (rigid_body::mass(body), rigid_body::gyroscopic(body));
            let at = block_positions(&pattern, &[body.node.0]);
            for r in 0..6 {
                for c in 0..6 {
                    let p = at[r * 6 + c];
                    mass[p] += m[(r, c)];
                    gyroscopic[body.shaft][p] += g[(r, c)];
                }
            }
        }
        let bearing_blocks: Vec<Vec<usize>> = model
            .bearings
            .iter()
            .map(|b| dof_block_positions(&pattern, &bearing_dofs(model, b)))
            .collect();
        // Added bearing mass at standstill and pedestal mass are part of M from here
        // on (the mesh's equivalent mass sees them); a speed table's change of the
        // bearing mass is added per operating point.
        for (b, block) in model.bearings.iter().zip(&bearing_blocks) {
            add_bearing_block(&mut mass, block, &b.mass_at(0.0), 1.0);
            if let Some(p) = &b.pedestal {
                for d in model.pedestal_dofs(p) {
                    let at = pattern.position(d, d).unwrap_or_else(|| {
                        unreachable!("pedestal DOF {d} is in the pattern by construction")
                    });
                    mass[at] += p.mass_kg;
                }
            }
        }
        let diagonal: Vec<f64> = (0..pattern.n)
            .map(|i| pattern.position(i, i).map_or(0.0, |p| mass[p]))
            .collect();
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
                    .map(|(&i, g)| g * g / diagonal[i])
                    .sum();
                MeshCoupling {
                    dofs,
                    direction,
                    equivalent_mass_kg: 1.0 / inv_me,
                }
            })
            .collect();
        let mesh_blocks = model
            .meshes
            .iter()
            .map(|m| {
                let at = block_positions(&pattern, &[m.node_a.0, m.node_b.0]);
                let mut block = [0usize; 144];
                block.copy_from_slice(&at);
                block
            })
            .collect();
        let system = Self {
            model: model.clone(),
            pattern,
            mass,
            shaft_stiffness: stiffness,
            gyroscopic,
            couplings,
            bearing_blocks,
            mesh_blocks,
        };
        system.check_static_stability()?;
        Ok(system)
    }

    /// With negative direct bearing stiffness somewhere, checks that K (its symmetric
    /// part) at standstill and rated load has no negative eigenvalue: that K + σM is
    /// positive definite (a sparse Cholesky), σ = ([`STABILITY_RELATIVE`] · ω_max)²
    /// with ω_max² = max K_ii/M_ii. The rigid-body null space (ω² = 0 up to round-off)
    /// passes; a direction with ω² < −σ fails.
    fn check_static_stability(&self) -> Result<(), AssemblyError> {
        let negative: Vec<String> = self
            .model
            .bearings
            .iter()
            .enumerate()
            .filter(|(_, b)| {
                let (k, _) = b.at(0.0);
                (0..6).any(|d| k[d][d] < 0.0)
            })
            .map(|(i, b)| format!("bearing '{}' (bearings[{i}])", b.name))
            .collect();
        if negative.is_empty() {
            return Ok(());
        }
        let load_nm = self.model.operating.rated_load_nm;
        let op = self.operating_point(0.0, load_nm)?;
        let mats = self.sparse_matrices(&op);
        let p = &*self.pattern;
        let scale = (0..p.n)
            .map(|i| (p.diagonal(&mats.stiffness, i) / p.diagonal(&mats.mass, i)).abs())
            .fold(0.0f64, f64::max);
        let sigma = STABILITY_RELATIVE * STABILITY_RELATIVE * scale;
        let mut shifted = vec![0.0; p.nnz()];
        for j in 0..p.n {
            let (start, end) = (p.col_ptr[j], p.col_ptr[j + 1]);
            for (q, &i) in (start..end).zip(&p.row_idx[start..end]) {
                // The pattern is structurally symmetric, so (j, i) is stored too.
                let kt = p.position(j, i).map_or(0.0, |t| mats.stiffness[t]);
                shifted[q] = 0.5 * (mats.stiffness[q] + kt) + sigma * mats.mass[q];
            }
        }
        let symbolic = faer::sparse::SymbolicSparseColMat::new_checked(
            p.n,
            p.n,
            p.col_ptr.clone(),
            None,
            p.row_idx.clone(),
        );
        let definite = faer::sparse::SparseColMatRef::new(symbolic.as_ref(), &shifted)
            .sp_cholesky(faer::Side::Lower)
            .is_ok();
        if definite {
            Ok(())
        } else {
            Err(AssemblyError::StaticallyUnstable {
                bearings: negative.join(", "),
                load_nm,
            })
        }
    }

    /// The model this system was assembled from.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Number of DOF.
    pub fn dof_count(&self) -> usize {
        self.pattern.n
    }

    /// The pattern every operating point's matrices live on.
    pub fn pattern(&self) -> &SparsePattern {
        &self.pattern
    }

    /// The global mass matrix, dense (O(n²); for small models and tests), with the
    /// bearings' added mass at standstill (speed tables move it: see
    /// [`Self::sparse_matrices`]).
    pub fn mass_matrix(&self) -> Mat<f64> {
        self.pattern.to_dense(&self.mass)
    }

    /// The global mass matrix's values on [`Self::pattern`], as [`Self::mass_matrix`].
    pub fn mass_values(&self) -> &[f64] {
        &self.mass
    }

    /// Shaft-only stiffness (no bearings, no meshes), dense (O(n²)).
    pub fn shaft_stiffness_matrix(&self) -> Mat<f64> {
        self.pattern.to_dense(&self.shaft_stiffness)
    }

    /// Unit-speed gyroscopic matrix of each shaft, values on [`Self::pattern`].
    pub fn gyroscopic_values(&self) -> &[Vec<f64>] {
        &self.gyroscopic
    }

    /// ∂D/∂Ω_ref of the gyroscopic part: Σ_s ratio_s G_s per rad/s of the reference
    /// shaft, on [`Self::pattern`] (the direction in which speed moves the damping
    /// matrix; speed-dependent bearings aside).
    pub fn gyroscopic_direction(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.mass.len()];
        for (g, shaft) in self.gyroscopic.iter().zip(&self.model.shafts) {
            out.iter_mut()
                .zip(g)
                .for_each(|(o, v)| *o += shaft.speed_ratio * v);
        }
        out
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

    /// M, C + Σ Ω_s G_s and K at an operating point, dense (O(n²) storage: the dense
    /// modal solve and the time integrator take these).
    pub fn matrices(&self, op: &OperatingPoint) -> Matrices {
        self.sparse_matrices(op).to_dense()
    }

    /// Global DOF index of a node's local DOF.
    pub fn dof(&self, node: NodeId, local: Dof) -> usize {
        node.dof(local)
    }

    /// The pattern every operating point's matrices fit (see `pattern_of`).
    pub fn sparse_pattern(&self) -> SparsePattern {
        (*self.pattern).clone()
    }

    /// M, D and K at `op` on [`Self::pattern`], without forming any n×n matrix:
    /// O(nnz).
    pub fn sparse_matrices(&self, op: &OperatingPoint) -> SparseMatrices {
        let mut stiffness = self.shaft_stiffness.clone();
        let mut damping = vec![0.0; self.mass.len()];
        for (g, &w) in self.gyroscopic.iter().zip(&op.shaft_speeds_rad_s) {
            if w != 0.0 {
                damping.iter_mut().zip(g).for_each(|(d, gv)| *d += w * gv);
            }
        }
        let mut mass = self.mass.clone();
        for (b, block) in self.model.bearings.iter().zip(&self.bearing_blocks) {
            let shaft_rpm = op.shaft_speeds_rad_s[b.shaft] * 30.0 / std::f64::consts::PI;
            let (kb, cb) = b.at(shaft_rpm);
            add_bearing_block(&mut stiffness, block, &kb, 1.0);
            add_bearing_block(&mut damping, block, &cb, 1.0);
            if b.is_mass_speed_dependent() {
                // M holds the standstill mass; add the change at this speed.
                add_bearing_block(&mut mass, block, &b.mass_at(shaft_rpm), 1.0);
                add_bearing_block(&mut mass, block, &b.mass_at(0.0), -1.0);
            }
            if let Some(p) = &b.pedestal {
                // The pedestal block is the last 2×2 of the 8×8 bearing block.
                for (r, row) in p.stiffness.iter().enumerate() {
                    for (c, &k) in row.iter().enumerate() {
                        let at = block[(6 + r) * 8 + 6 + c];
                        stiffness[at] += k;
                        damping[at] += p.damping[r][c];
                    }
                }
            }
        }
        for (((cpl, block), &km), &cm) in self
            .couplings
            .iter()
            .zip(&self.mesh_blocks)
            .zip(&op.mesh_stiffness_n_per_m)
            .zip(&op.mesh_damping_n_s_per_m)
        {
            // The coupling's DOFs are the block's: node a's six, then node b's six.
            for (r, &gr) in cpl.direction.iter().enumerate() {
                for (c, &gc) in cpl.direction.iter().enumerate() {
                    stiffness[block[r * 12 + c]] += km * gr * gc;
                    damping[block[r * 12 + c]] += cm * gr * gc;
                }
            }
        }
        SparseMatrices {
            pattern: Arc::clone(&self.pattern),
            mass,
            damping,
            stiffness,
        }
    }
}

/// The pattern every operating point's matrices fit: the full 6×6 blocks of each
/// node pair a shaft element or mesh couples, each node's own block (rigid
/// bodies, bearings), and for a bearing on a pedestal the full block over its
/// node's six DOFs and the pedestal's two. Built from the topology in O(nodes).
fn pattern_of(model: &Model) -> SparsePattern {
    let nodes = model.node_count;
    let mut adjacent: Vec<Vec<usize>> = (0..nodes).map(|a| vec![a]).collect();
    let mut couple = |a: usize, b: usize| {
        adjacent[a].push(b);
        adjacent[b].push(a);
    };
    for shaft in &model.shafts {
        for e in &shaft.elements {
            couple(e.left.0, e.left.0 + 1);
        }
    }
    for m in &model.meshes {
        couple(m.node_a.0, m.node_b.0);
    }
    let node_dofs = model.node_dof_count();
    let n = model.dof_count();
    // Pedestal DOFs at each node, and for each pedestal DOF its bearing's node.
    let mut node_pedestal_dofs: Vec<Vec<usize>> = vec![Vec::new(); nodes];
    let mut pedestal_node = vec![0usize; n - node_dofs];
    for b in &model.bearings {
        if let Some(p) = &b.pedestal {
            for d in model.pedestal_dofs(p) {
                node_pedestal_dofs[b.node.0].push(d);
                pedestal_node[d - node_dofs] = b.node.0;
            }
        }
    }
    let mut col_ptr = Vec::with_capacity(n + 1);
    let mut row_idx = Vec::new();
    col_ptr.push(0);
    for list in &mut adjacent {
        list.sort_unstable();
        list.dedup();
    }
    for j in 0..node_dofs {
        for &a in &adjacent[j / super::DOF_PER_NODE] {
            row_idx.extend(6 * a..6 * a + 6);
        }
        // Pedestal DOFs are numbered after every node DOF, so they sort last.
        row_idx.extend(&node_pedestal_dofs[j / super::DOF_PER_NODE]);
        col_ptr.push(row_idx.len());
    }
    for &node in &pedestal_node {
        row_idx.extend(super::first_dof(node)..super::first_dof(node + 1));
        row_idx.extend(&node_pedestal_dofs[node]);
        col_ptr.push(row_idx.len());
    }
    SparsePattern {
        n,
        node_dof_count: node_dofs,
        col_ptr,
        row_idx,
    }
}

/// The shared sparsity pattern of M, D and K in compressed sparse columns: row indices
/// of each column sorted and unique.
#[derive(Debug, Clone, PartialEq)]
pub struct SparsePattern {
    /// Matrix dimension (square).
    pub n: usize,
    /// DOFs `0..node_dof_count` are the nodes' six each; the rest are pedestals' x, y
    /// (see [`super::dof_family`]).
    pub node_dof_count: usize,
    /// Column j's entries are `col_ptr[j]..col_ptr[j + 1]`.
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
}

impl SparsePattern {
    /// The motion family of DOF `index` (see [`super::dof_family`]).
    pub fn family(&self, index: usize) -> super::DofFamily {
        super::dof_family(index, self.node_dof_count)
    }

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

    /// The dense n×n matrix with `values` on this pattern.
    pub fn to_dense(&self, values: &[f64]) -> Mat<f64> {
        let mut out = Mat::<f64>::zeros(self.n, self.n);
        for j in 0..self.n {
            for p in self.col_ptr[j]..self.col_ptr[j + 1] {
                out[(self.row_idx[p], j)] = values[p];
            }
        }
        out
    }

    /// Diagonal entry (i, i) of `values` (0 when not stored).
    pub fn diagonal(&self, values: &[f64], i: usize) -> f64 {
        self.position(i, i).map_or(0.0, |p| values[p])
    }

    /// y += A x for A with `values` on this pattern (x, y of any field over f64).
    pub fn mul_add<T>(&self, values: &[f64], x: &[T], y: &mut [T])
    where
        T: Copy + std::ops::AddAssign + std::ops::Mul<f64, Output = T>,
    {
        for (j, &xj) in x.iter().enumerate().take(self.n) {
            // Zipped slices: one bounds check (of y) an entry.
            let range = self.col_ptr[j]..self.col_ptr[j + 1];
            for (&i, &v) in self.row_idx[range.clone()].iter().zip(&values[range]) {
                y[i] += xj * v;
            }
        }
    }

    /// ‖A‖₁ (largest column sum of |a_ij|) of `values` on this pattern.
    pub fn norm_1(&self, values: &[f64]) -> f64 {
        (0..self.n)
            .map(|j| {
                values[self.col_ptr[j]..self.col_ptr[j + 1]]
                    .iter()
                    .map(|v| v.abs())
                    .sum::<f64>()
            })
            .fold(0.0, f64::max)
    }
}

/// M, D = C + Σ_s Ω_s G_s and K at one operating point, stored on one [`SparsePattern`]:
/// `mass[p]`, `damping[p]` and `stiffness[p]` are the entries at position `p`.
#[derive(Debug, Clone)]
pub struct SparseMatrices {
    pub pattern: Arc<SparsePattern>,
    pub mass: Vec<f64>,
    pub damping: Vec<f64>,
    pub stiffness: Vec<f64>,
}

impl SparseMatrices {
    /// Dimension.
    pub fn n(&self) -> usize {
        self.pattern.n
    }

    /// The dense form (O(n²)).
    pub fn to_dense(&self) -> Matrices {
        Matrices {
            mass: self.pattern.to_dense(&self.mass),
            damping: self.pattern.to_dense(&self.damping),
            stiffness: self.pattern.to_dense(&self.stiffness),
        }
    }
}

impl Matrices {
    /// These matrices on the pattern of their nonzero entries (the union over M, D
    /// and K), the first `node_dof_count` DOFs the nodes' (the rest pedestals', see
    /// [`SparsePattern::node_dof_count`]). O(n²): for matrices that only exist densely.
    pub fn to_sparse(&self, node_dof_count: usize) -> SparseMatrices {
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
            pattern: Arc::new(SparsePattern {
                n,
                node_dof_count,
                col_ptr,
                row_idx,
            }),
            mass,
            damping,
            stiffness,
        }
    }
}

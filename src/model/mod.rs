//! The machine model: typed, validated, SI units (m, kg, s, N, rad).
//!
//! Owns the description file schema ([`schema`]), its validation (`validate`)
//! and the typed [`Model`] the finite-element assembly reads. It does no
//! matrix work: that belongs to `fem`.
//!
//! Bounds: a model has at most [`MAX_NODES`] nodes after subdivision; a file asking
//! for more is refused before they are made (`subdivide` multiplies a few bytes of
//! text into up to 1000 nodes, and the assembly's memory follows the node count).
//! The text itself is read within the YAML budget of [`crate::yaml`].

pub mod dof;
pub mod error;
pub mod gear;
pub mod schema;
mod validate;

pub use error::ModelError;
pub use gear::GearGeometry;

use std::path::Path;

/// Most nodes a model may have, subdivisions included: 60 000 DOF, five times the
/// largest model the tests run (the 2001-node line shaft of the `large_model`
/// bench); the assembled system of so many takes ≈ 40 MB.
pub const MAX_NODES: usize = 10_000;

/// Global node number: shafts' nodes are numbered one shaft after another.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct NodeId(pub usize);

impl NodeId {
    /// Global index of this node's DOF `local`.
    pub fn dof(self, local: dof::Dof) -> usize {
        self.first_dof() + local as usize
    }

    /// Global index of this node's first DOF (x).
    pub fn first_dof(self) -> usize {
        dof::first_dof(self.0)
    }
}

/// Isotropic elastic material.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    pub youngs_modulus_pa: f64,
    pub shear_modulus_pa: f64,
    pub poisson_ratio: f64,
    pub density_kg_m3: f64,
}

impl Material {
    /// Steel as the paper gives it: E = 210 GPa, ν = 0.3, ρ = 7800 kg/m³.
    pub fn steel() -> Self {
        Self::from_e_nu(210e9, 0.3, 7800.0)
    }

    /// G = E / (2(1 + ν)) (paper eq. 21).
    pub fn from_e_nu(youngs_modulus_pa: f64, poisson_ratio: f64, density_kg_m3: f64) -> Self {
        Self {
            youngs_modulus_pa,
            shear_modulus_pa: youngs_modulus_pa / (2.0 * (1.0 + poisson_ratio)),
            poisson_ratio,
            density_kg_m3,
        }
    }
}

/// One concentric annulus of a shaft element: its outer and inner diameters at the
/// element's left (`[0]`) and right (`[1]`) ends, varying linearly in between (a
/// cone when the two ends differ), and its material.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Annulus {
    pub outer_diameter_m: [f64; 2],
    pub inner_diameter_m: [f64; 2],
    pub material: Material,
    /// `false`: the layer adds mass and inertia only, no stiffness (a shrink-fitted
    /// hub, an impeller bore); `true`: it also adds EA, EI, GJ and shear stiffness
    /// (a sleeve bonded or shrunk hard enough to act with the shaft).
    pub adds_stiffness: bool,
}

impl Annulus {
    /// A cylindrical annulus that adds stiffness.
    pub fn cylinder(outer_diameter_m: f64, inner_diameter_m: f64, material: Material) -> Self {
        Self {
            outer_diameter_m: [outer_diameter_m; 2],
            inner_diameter_m: [inner_diameter_m; 2],
            material,
            adds_stiffness: true,
        }
    }

    /// (outer, inner) diameter at ξ = s/l ∈ [0, 1] along the element.
    pub fn diameters_at(&self, xi: f64) -> (f64, f64) {
        (
            lerp(self.outer_diameter_m, xi),
            lerp(self.inner_diameter_m, xi),
        )
    }

    /// The part of this annulus between ξ0 and ξ1 (0 ≤ ξ0 < ξ1 ≤ 1), as an annulus
    /// of its own: what `subdivide` and refinement cut a cone into.
    pub fn between(&self, xi0: f64, xi1: f64) -> Self {
        let (o0, i0) = self.diameters_at(xi0);
        let (o1, i1) = self.diameters_at(xi1);
        Self {
            outer_diameter_m: [o0, o1],
            inner_diameter_m: [i0, i1],
            ..*self
        }
    }

    /// True when either diameter differs between the two ends.
    pub fn is_conical(&self) -> bool {
        self.outer_diameter_m[0] != self.outer_diameter_m[1]
            || self.inner_diameter_m[0] != self.inner_diameter_m[1]
    }
}

/// d0 + (d1 − d0)ξ, exact at both ends and for d0 = d1.
fn lerp(d: [f64; 2], xi: f64) -> f64 {
    if xi >= 1.0 {
        d[1]
    } else {
        d[0] + (d[1] - d[0]) * xi
    }
}

/// One Timoshenko shaft element between `left` and `left + 1`: a stack of
/// concentric, possibly conical annuli.
#[derive(Debug, Clone, PartialEq)]
pub struct ShaftElement {
    pub left: NodeId,
    pub length_m: f64,
    /// The shaft's own section first (it always adds stiffness), then the file's
    /// `layers` in their order. Validation guarantees they do not overlap radially.
    pub layers: Vec<Annulus>,
}

impl ShaftElement {
    /// A cylindrical element of one material.
    pub fn cylinder(
        left: NodeId,
        length_m: f64,
        outer_diameter_m: f64,
        inner_diameter_m: f64,
        material: Material,
    ) -> Self {
        Self {
            left,
            length_m,
            layers: vec![Annulus::cylinder(
                outer_diameter_m,
                inner_diameter_m,
                material,
            )],
        }
    }

    /// This element cut into `n` equal elements, the first with left node `first`,
    /// every layer's diameters interpolated linearly at the cuts (a cone becomes `n`
    /// cones).
    pub fn split(&self, n: usize, first: NodeId) -> Vec<ShaftElement> {
        let n = n.max(1);
        (0..n)
            .map(|k| {
                let (xi0, xi1) = (k as f64 / n as f64, (k + 1) as f64 / n as f64);
                ShaftElement {
                    left: NodeId(first.0 + k),
                    length_m: self.length_m / n as f64,
                    layers: if n == 1 {
                        self.layers.clone()
                    } else {
                        self.layers.iter().map(|a| a.between(xi0, xi1)).collect()
                    },
                }
            })
            .collect()
    }

    /// Largest outer diameter of any layer at ξ (what the element looks like from outside).
    pub fn envelope_diameter_m(&self, xi: f64) -> f64 {
        self.layers
            .iter()
            .map(|a| a.diameters_at(xi).0)
            .fold(0.0, f64::max)
    }
}

/// One shaft: consecutive global nodes `first_node ..= first_node + elements.len()`.
#[derive(Debug, Clone, PartialEq)]
pub struct Shaft {
    pub name: String,
    /// Signed speed relative to the reference shaft (negative: turns the other way).
    pub speed_ratio: f64,
    pub first_node: NodeId,
    pub elements: Vec<ShaftElement>,
    /// Axial position of each node from the shaft's left end, m.
    pub node_positions_m: Vec<f64>,
    /// Global node of each node of the description file (the element ends before
    /// `subdivide`): what `at: { shaft, node }` and the command line's `SHAFT:NODE` name.
    pub file_nodes: Vec<NodeId>,
}

impl Shaft {
    /// Number of nodes of this shaft.
    pub fn node_count(&self) -> usize {
        self.elements.len() + 1
    }

    /// Global id of local node `k`.
    pub fn node(&self, k: usize) -> NodeId {
        NodeId(self.first_node.0 + k)
    }

    /// Global id of file node `k`, if the shaft has it.
    pub fn file_node(&self, k: usize) -> Option<NodeId> {
        self.file_nodes.get(k).copied()
    }
}

/// A rigid body: diag(m, m, m, J_d, J_d, J_p) and gyroscopic J_p (paper eqs. 5–7).
#[derive(Debug, Clone, PartialEq)]
pub struct RigidBody {
    pub name: String,
    pub node: NodeId,
    pub shaft: usize,
    pub mass_kg: f64,
    pub diametral_inertia_kg_m2: f64,
    pub polar_inertia_kg_m2: f64,
}

/// 6×6 bearing coefficients in DOF order x, y, z, θx, θy, θz.
pub type Coefficients = [[f64; 6]; 6];

/// Bearing coefficients at one speed of its shaft.
#[derive(Debug, Clone, PartialEq)]
pub struct BearingPoint {
    pub speed_rpm: f64,
    pub stiffness: Coefficients,
    pub damping: Coefficients,
    /// Added mass (fluid-film or seal inertia), kg and kg·m² per DOF pair.
    pub mass: Coefficients,
}

/// A 2×2 coefficient block on the lateral DOFs x, y of a pedestal.
pub type LateralCoefficients = [[f64; 2]; 2];

/// The pedestal a bearing sits on: a point mass moving in x and y, held to ground by
/// its own spring and damper. It adds two DOFs to the system (after every node's
/// six, see [`Model::pedestal_dofs`]); in z and the tilts it is rigid, so the
/// bearing's axial and tilt coefficients act to ground as without a pedestal.
#[derive(Debug, Clone, PartialEq)]
pub struct Pedestal {
    pub mass_kg: f64,
    /// Pedestal to ground, N/m, rows and columns x, y.
    pub stiffness: LateralCoefficients,
    /// Pedestal to ground, N·s/m.
    pub damping: LateralCoefficients,
    /// Position of this pedestal among the model's pedestals (its DOFs' order).
    pub index: usize,
}

/// The DOFs of a bearing's own node that a pedestal carries: x and y.
pub const PEDESTAL_DOFS: [usize; 2] = [0, 1];

/// A bearing at a node, to ground or to a pedestal (paper eq. 26).
#[derive(Debug, Clone, PartialEq)]
pub struct Bearing {
    pub name: String,
    pub node: NodeId,
    pub shaft: usize,
    /// One row for constant coefficients, or a table sorted by speed.
    pub table: Vec<BearingPoint>,
    /// When set, the bearing's x and y coefficients act on the motion of the shaft
    /// node relative to this pedestal.
    pub pedestal: Option<Pedestal>,
}

impl Bearing {
    /// Stiffness and damping at `speed_rpm` of the bearing's shaft: linear
    /// interpolation in the table, clamped at its ends.
    pub fn at(&self, speed_rpm: f64) -> (Coefficients, Coefficients) {
        let (a, b, t) = self.bracket(speed_rpm);
        (
            mix(&a.stiffness, &b.stiffness, t),
            mix(&a.damping, &b.damping, t),
        )
    }

    /// Added mass at `speed_rpm` of the bearing's shaft, interpolated as [`Self::at`].
    pub fn mass_at(&self, speed_rpm: f64) -> Coefficients {
        let (a, b, t) = self.bracket(speed_rpm);
        mix(&a.mass, &b.mass, t)
    }

    /// The two table rows around `speed_rpm` and the fraction of the way from the
    /// first to the second (the same row twice at and beyond the table's ends).
    fn bracket(&self, speed_rpm: f64) -> (&BearingPoint, &BearingPoint, f64) {
        let n = self.table.len();
        let s = speed_rpm.abs();
        if n == 1 || s <= self.table[0].speed_rpm {
            return (&self.table[0], &self.table[0], 0.0);
        }
        if s >= self.table[n - 1].speed_rpm {
            return (&self.table[n - 1], &self.table[n - 1], 0.0);
        }
        let i = self
            .table
            .windows(2)
            .position(|w| s <= w[1].speed_rpm)
            .unwrap_or(n - 2);
        let (a, b) = (&self.table[i], &self.table[i + 1]);
        (a, b, (s - a.speed_rpm) / (b.speed_rpm - a.speed_rpm))
    }

    /// True when the coefficients change with speed.
    pub fn is_speed_dependent(&self) -> bool {
        self.table.len() > 1
    }

    /// True when the added mass changes with speed.
    pub fn is_mass_speed_dependent(&self) -> bool {
        self.table.windows(2).any(|w| w[0].mass != w[1].mass)
    }
}

/// p + t (q − p), entry by entry.
fn mix(p: &Coefficients, q: &Coefficients, t: f64) -> Coefficients {
    let mut out = [[0.0; 6]; 6];
    for r in 0..6 {
        for c in 0..6 {
            out[r][c] = p[r][c] + t * (q[r][c] - p[r][c]);
        }
    }
    out
}

/// How a helix's mean mesh stiffness follows the load.
#[derive(Debug, Clone, PartialEq)]
pub enum MeshStiffness {
    /// Constant along the tooth normal, N/m.
    Constant(f64),
    /// ISO 6336-1 method B.
    Iso6336(gear::Iso6336Stiffness),
    /// Table of (input torque N·m, N/m), interpolated linearly and clamped.
    Table(Vec<(f64, f64)>),
}

/// Mesh damping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MeshDamping {
    /// c = 2ζ√(k m_e), m_e the mesh's equivalent mass on the line of action.
    Ratio(f64),
    /// N·s/m.
    Coefficient(f64),
}

/// One helix of a gear set: a rank-1 mesh spring along its line of action (paper eq. 27).
#[derive(Debug, Clone, PartialEq)]
pub struct HelixMesh {
    /// `<gear set>` for spur/helical, `<gear set>.1` / `.2` for the helices of a double-helical set.
    pub name: String,
    pub gear_set: usize,
    pub node_a: NodeId,
    pub node_b: NodeId,
    pub geometry: GearGeometry,
    /// +1: gear a right-handed at this helix, −1 left, 0 spur.
    pub hand_sign: f64,
    /// +1: gear a drives turning positive about +z; −1 the other flank.
    pub drive_sign: f64,
    /// Centre line direction from gear a to gear b, rad from +x about +z.
    pub center_line_angle_rad: f64,
    pub stiffness: MeshStiffness,
    pub damping: Option<MeshDamping>,
    /// (k_max − k_min)/k_mean over a mesh cycle.
    pub variation_peak_to_peak: f64,
    /// Phase of this helix's stiffness cycle, in mesh periods.
    pub variation_phase: f64,
    pub backlash_m: f64,
}

/// A gear set as declared (for naming excitation orders and reporting).
#[derive(Debug, Clone, PartialEq)]
pub struct GearSet {
    pub name: String,
    pub shaft_a: usize,
    pub shaft_b: usize,
    pub teeth_a: u32,
    pub teeth_b: u32,
    /// Ω_b / Ω_a, from the base radii (−z_a/z_b unless a base diameter is overridden).
    pub speed_ratio_b_over_a: f64,
    /// Indices into [`Model::meshes`].
    pub helices: Vec<usize>,
    /// Static transmission error given per mesh harmonic (entry h − 1), 0-peak along
    /// the tooth normal, m; see [`GearSet::transmission_error_m`].
    pub transmission_error_given_m: Vec<f64>,
}

/// Static transmission error of a mesh harmonic h without one given in the machine
/// file: 1/h µm 0-peak along the tooth normal (a ground, well-aligned helical gear;
/// docs/decisions/analysis-0003-crossing-severity.md).
pub fn default_transmission_error_m(harmonic: u32) -> f64 {
    1e-6 / f64::from(harmonic.max(1))
}

impl GearSet {
    /// Static transmission error at mesh harmonic `harmonic` (≥ 1), 0-peak along the
    /// tooth normal, m: the machine file's value, else [`default_transmission_error_m`].
    pub fn transmission_error_m(&self, harmonic: u32) -> f64 {
        (harmonic as usize)
            .checked_sub(1)
            .and_then(|i| self.transmission_error_given_m.get(i).copied())
            .unwrap_or_else(|| default_transmission_error_m(harmonic))
    }
}

/// Which speed the upper API 684 margin is measured from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum UpperMarginFrom {
    MaxContinuous,
    Trip,
}

/// Operating envelope of the reference shaft.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperatingEnvelope {
    pub min_speed_rpm: f64,
    pub max_continuous_speed_rpm: f64,
    pub trip_speed_rpm: f64,
    pub upper_margin_from: UpperMarginFrom,
    pub rated_load_nm: f64,
}

impl OperatingEnvelope {
    /// The speed the upper separation margin is measured from.
    pub fn upper_speed_rpm(&self) -> f64 {
        match self.upper_margin_from {
            UpperMarginFrom::MaxContinuous => self.max_continuous_speed_rpm,
            UpperMarginFrom::Trip => self.trip_speed_rpm,
        }
    }
}

/// Excitation orders of interest.
#[derive(Debug, Clone, PartialEq)]
pub struct Excitation {
    pub mesh_harmonics: Vec<u32>,
    pub shaft_orders: Vec<u32>,
    /// Residual unbalance per shaft (model order) given in the machine file, kg·m;
    /// `None`: API 684's analysis unbalance.
    pub unbalance_kg_m: Vec<Option<f64>>,
}

/// A validated machine model.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub name: String,
    pub shafts: Vec<Shaft>,
    pub node_count: usize,
    pub rigid_bodies: Vec<RigidBody>,
    pub bearings: Vec<Bearing>,
    pub meshes: Vec<HelixMesh>,
    pub gear_sets: Vec<GearSet>,
    pub reference_shaft: usize,
    pub operating: OperatingEnvelope,
    pub excitation: Excitation,
    /// Accepted but unusual values (negative direct bearing stiffness, a speed ratio
    /// that follows overridden base radii rather than the teeth), each as
    /// `<field path>: <what>`; the commands print them.
    pub warnings: Vec<String>,
}

impl Model {
    /// Reads and validates a machine description file.
    pub fn from_file(path: &Path) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::from_yaml_str(&text, path)
    }

    /// Parses and validates YAML text; `file` names the source in errors.
    pub fn from_yaml_str(text: &str, file: &Path) -> Result<Self, ModelError> {
        let parsed: schema::MachineFile =
            crate::yaml::from_str(text).map_err(|e| ModelError::Syntax {
                file: file.to_path_buf(),
                message: e.to_string(),
            })?;
        validate::validate(parsed, file)
    }

    /// Total number of DOF: 6 per node, then 2 (x, y) per pedestal.
    pub fn dof_count(&self) -> usize {
        self.node_dof_count() + 2 * self.pedestal_count()
    }

    /// Number of DOF of the shaft nodes (6 per node); pedestal DOFs follow them.
    pub fn node_dof_count(&self) -> usize {
        dof::DOF_PER_NODE * self.node_count
    }

    /// Number of bearings on pedestals.
    pub fn pedestal_count(&self) -> usize {
        self.bearings
            .iter()
            .filter(|b| b.pedestal.is_some())
            .count()
    }

    /// Global DOFs (x, y) of a pedestal.
    pub fn pedestal_dofs(&self, pedestal: &Pedestal) -> [usize; 2] {
        let first = self.node_dof_count() + 2 * pedestal.index;
        [first, first + 1]
    }

    /// The motion family of global DOF `index`: by its local DOF at a node, lateral
    /// for a pedestal's x and y.
    pub fn dof_family(&self, index: usize) -> dof::DofFamily {
        dof::dof_family(index, self.node_dof_count())
    }

    /// True when global DOF `index` is a translation (node x, y, z, or a pedestal's).
    pub fn is_translation(&self, index: usize) -> bool {
        index >= self.node_dof_count() || index % dof::DOF_PER_NODE < 3
    }

    /// A global node as the machine file and the command line name it, `shaft:node`
    /// (e.g. `output:5`); a node `subdivide` added between two file nodes is named by
    /// its shaft and its place after the file node before it (`output:2+1/3`).
    pub fn node_name(&self, node: NodeId) -> String {
        let s = &self.shafts[self.shaft_of(node)];
        if let Some(k) = s.file_nodes.iter().position(|&n| n == node) {
            return format!("{}:{k}", s.name);
        }
        // Between file nodes k and k + 1.
        match s.file_nodes.iter().rposition(|&n| n.0 < node.0) {
            Some(k) if k + 1 < s.file_nodes.len() => {
                let (a, b) = (s.file_nodes[k].0, s.file_nodes[k + 1].0);
                format!("{}:{k}+{}/{}", s.name, node.0 - a, b - a)
            }
            _ => format!("{}:#{}", s.name, node.0 - s.first_node.0),
        }
    }

    /// Shaft that owns a global node.
    pub fn shaft_of(&self, node: NodeId) -> usize {
        self.shafts
            .iter()
            .position(|s| node.0 >= s.first_node.0 && node.0 < s.first_node.0 + s.node_count())
            .unwrap_or(0)
    }

    /// A copy with every shaft element split into `factor` equal elements (cones
    /// into cones, layers kept). Nodes are renumbered; bodies, bearings and meshes keep their stations.
    pub fn refined(&self, factor: usize) -> Model {
        let factor = factor.max(1);
        let mut out = self.clone();
        let mut next = 0usize;
        let mut maps: Vec<Vec<usize>> = Vec::new();
        for shaft in &mut out.shafts {
            let mut map = vec![0usize; shaft.node_count()];
            let mut elements = Vec::new();
            let mut positions = vec![0.0];
            shaft.first_node = NodeId(next);
            let mut node = next;
            map[0] = node;
            for (k, e) in shaft.elements.iter().enumerate() {
                for piece in e.split(factor, NodeId(node)) {
                    positions.push(positions.last().copied().unwrap_or(0.0) + piece.length_m);
                    elements.push(piece);
                    node += 1;
                }
                map[k + 1] = node;
            }
            shaft.elements = elements;
            shaft.node_positions_m = positions;
            next = node + 1;
            maps.push(map);
        }
        let remap = |n: NodeId| -> NodeId {
            let s = self.shaft_of(n);
            NodeId(maps[s][n.0 - self.shafts[s].first_node.0])
        };
        for shaft in &mut out.shafts {
            for n in &mut shaft.file_nodes {
                *n = remap(*n);
            }
        }
        for b in &mut out.rigid_bodies {
            b.node = remap(b.node);
        }
        for b in &mut out.bearings {
            b.node = remap(b.node);
        }
        for m in &mut out.meshes {
            m.node_a = remap(m.node_a);
            m.node_b = remap(m.node_b);
        }
        out.node_count = next;
        out
    }
}

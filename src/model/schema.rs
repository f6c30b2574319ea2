//! The machine description file as written by a person: YAML field names with
//! the unit in the name (`length_mm`, `stiffness_n_per_m`). Only serde shapes
//! live here; `model::validate` turns them into the typed SI [`super::Model`].

use serde::Deserialize;
use std::collections::BTreeMap;

/// Top level of a machine description file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MachineFile {
    /// Name shown in reports.
    pub name: String,
    /// Free text: sources, assumptions.
    #[serde(default)]
    pub description: Option<String>,
    /// The shaft whose speed the user gives (`--speed-rpm`, the node's `shaft_speed`).
    pub reference_shaft: String,
    /// Materials by name.
    pub materials: BTreeMap<String, MaterialFile>,
    /// Shafts, each a sequence of elements; node k sits at the left end of element k.
    pub shafts: Vec<ShaftFile>,
    /// Rigid bodies (disks, couplings, gears not derived from a gear set).
    #[serde(default)]
    pub disks: Vec<DiskFile>,
    /// Bearings to ground.
    #[serde(default)]
    pub bearings: Vec<BearingFile>,
    /// Gear meshes between shafts.
    #[serde(default)]
    pub gear_sets: Vec<GearSetFile>,
    /// Operating envelope of the reference shaft.
    pub operating: OperatingFile,
    /// Excitation orders of interest.
    #[serde(default)]
    pub excitation: ExcitationFile,
}

/// Isotropic linear elastic material.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialFile {
    pub youngs_modulus_pa: f64,
    /// Give `poisson_ratio` or `shear_modulus_pa` (or both, then they must agree to 1 %).
    #[serde(default)]
    pub poisson_ratio: Option<f64>,
    #[serde(default)]
    pub shear_modulus_pa: Option<f64>,
    pub density_kg_m3: f64,
}

/// One shaft.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShaftFile {
    pub name: String,
    pub material: String,
    /// Signed speed relative to the reference shaft; derived from the gear train when absent.
    #[serde(default)]
    pub speed_ratio: Option<f64>,
    pub elements: Vec<ElementFile>,
}

/// One shaft section; `subdivide: n` splits it into n equal elements (n − 1 extra nodes),
/// a cone into n cones with the diameters interpolated at the cuts.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElementFile {
    pub length_mm: f64,
    /// Diameters at the left end (all of the element when no `_end_` value is given).
    pub outer_diameter_mm: f64,
    #[serde(default)]
    pub inner_diameter_mm: f64,
    /// Diameters at the right end of a conical element (default: the left-end value);
    /// they vary linearly along the element.
    #[serde(default)]
    pub outer_diameter_end_mm: Option<f64>,
    #[serde(default)]
    pub inner_diameter_end_mm: Option<f64>,
    /// Overrides the shaft's material.
    #[serde(default)]
    pub material: Option<String>,
    #[serde(default = "one")]
    pub subdivide: usize,
    /// Concentric annuli carried over the element's whole length (sleeves, shrink-fitted
    /// hubs, liners in the bore), each with its own material.
    #[serde(default)]
    pub layers: Vec<LayerFile>,
}

/// One concentric layer of a shaft element; it must not overlap the element's own
/// section or another layer radially.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayerFile {
    /// Diameters at the element's left end.
    pub outer_diameter_mm: f64,
    pub inner_diameter_mm: f64,
    /// At the right end, for a conical layer (default: the left-end value).
    #[serde(default)]
    pub outer_diameter_end_mm: Option<f64>,
    #[serde(default)]
    pub inner_diameter_end_mm: Option<f64>,
    /// Default: the element's material.
    #[serde(default)]
    pub material: Option<String>,
    /// `true`: a sleeve acting with the shaft (adds EA, EI, GJ, shear stiffness, mass and
    /// inertia); `false`: mass and inertia only (a shrink-fitted hub, which adds little
    /// bending stiffness). Required: neither is a safe default.
    pub adds_stiffness: bool,
}

fn one() -> usize {
    1
}

/// A node of a shaft: the shaft's name and the node's index along it (0 = left end).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeRef {
    pub shaft: String,
    pub node: usize,
}

/// A rigid body at a node: inertias given, or derived from a ring's geometry.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiskFile {
    pub name: String,
    pub at: NodeRef,
    #[serde(default)]
    pub mass_kg: Option<f64>,
    #[serde(default)]
    pub diametral_inertia_kg_m2: Option<f64>,
    #[serde(default)]
    pub polar_inertia_kg_m2: Option<f64>,
    /// Ring geometry, used when the inertias are not given.
    #[serde(default)]
    pub width_mm: Option<f64>,
    #[serde(default)]
    pub outer_diameter_mm: Option<f64>,
    #[serde(default)]
    pub inner_diameter_mm: Option<f64>,
    #[serde(default)]
    pub material: Option<String>,
}

/// 6×6 coefficients at a bearing, by DOF pair (`x_x`, `x_y`, `rx_rx`, `z_z`, ...;
/// DOF names x, y, z, rx, ry; unnamed pairs are zero) or as a full matrix.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum CoefficientsFile {
    /// Full 6×6 matrix, rows in DOF order x, y, z, θx, θy, θz.
    Matrix { matrix: Vec<Vec<f64>> },
    /// Damping as a factor times the stiffness (the paper: "identical", factor 1 s).
    FactorOfStiffness { factor_of_stiffness_s: f64 },
    /// Named entries.
    Named(BTreeMap<String, f64>),
}

/// One row of a speed-dependent bearing table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BearingTableRow {
    /// Speed of the bearing's own shaft.
    pub speed_rpm: f64,
    pub stiffness: CoefficientsFile,
    #[serde(default)]
    pub damping: Option<CoefficientsFile>,
    /// Added mass at this speed (kg, kg·m²); zero when absent.
    #[serde(default)]
    pub mass: Option<CoefficientsFile>,
}

/// The pedestal under a bearing: a mass moving in x and y on its own spring and
/// damper to ground; rigid in z and the tilts.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PedestalFile {
    pub mass_kg: f64,
    /// Pedestal to ground, N/m: entries x_x, x_y, y_x, y_y only.
    pub stiffness: CoefficientsFile,
    /// Pedestal to ground, N·s/m: entries x_x, x_y, y_x, y_y, or a factor of the stiffness.
    #[serde(default)]
    pub damping: Option<CoefficientsFile>,
}

/// A bearing between a shaft node and ground, or a pedestal.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BearingFile {
    pub name: String,
    pub at: NodeRef,
    /// Constant coefficients (N/m, N/rad, N·m/rad ...); or give `speed_table`.
    #[serde(default)]
    pub stiffness: Option<CoefficientsFile>,
    #[serde(default)]
    pub damping: Option<CoefficientsFile>,
    /// Added mass (kg, kg·m², same forms as stiffness); with `speed_table`, give it per row.
    #[serde(default)]
    pub mass: Option<CoefficientsFile>,
    /// Speed-dependent coefficients, linearly interpolated, clamped at the ends.
    #[serde(default)]
    pub speed_table: Option<Vec<BearingTableRow>>,
    /// The bearing sits on this pedestal instead of on ground.
    #[serde(default)]
    pub pedestal: Option<PedestalFile>,
}

/// Kind of gear set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GearSetKind {
    Spur,
    Helical,
    DoubleHelical,
}

/// Hand of a helix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Hand {
    Right,
    Left,
}

/// Which flank carries the load: gear a drives turning positive (counter-clockwise
/// seen from +z) or negative.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DriveFile {
    #[default]
    APositive,
    ANegative,
}

/// One gear of a set.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GearFile {
    pub shaft: String,
    pub teeth: u32,
    /// Node per helix: one for spur/helical, two for double helical.
    pub nodes: Vec<usize>,
    #[serde(default)]
    pub profile_shift: f64,
    /// When given, a rigid body per helix is added: a ring from this bore to the
    /// pitch diameter, one helix face width wide.
    #[serde(default)]
    pub body_bore_diameter_mm: Option<f64>,
    /// Base circle diameter, overriding z m_n cos α_t / cos β (equivalent models: a
    /// reduced gear, a stage lumped into one mesh). The set's speed ratio then follows
    /// the base radii, and the pitch radius is this over cos α_t.
    #[serde(default)]
    pub base_diameter_mm: Option<f64>,
}

/// Mean mesh stiffness per helix, chosen by `model:`.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "snake_case", tag = "model", deny_unknown_fields)]
pub enum MeshStiffnessFile {
    /// Constant stiffness along the tooth normal, per helix.
    Constant { stiffness_n_per_m: f64 },
    /// ISO 6336-1 method B from the geometry, with its load dependence.
    Iso6336 {
        /// Basic rack dedendum over normal module (h_fP/m_n), default 1.25.
        #[serde(default)]
        dedendum_factor: Option<f64>,
        /// Transverse contact ratio ε_α; computed from standard addenda when absent.
        #[serde(default)]
        transverse_contact_ratio: Option<f64>,
        /// Application factor K_A, default 1.
        #[serde(default)]
        application_factor: Option<f64>,
        /// C_R, gear blank factor, default 1 (solid blanks).
        #[serde(default)]
        blank_factor: Option<f64>,
        /// Floor of the line load used in the load law, N/mm (default 10): the
        /// unloaded mesh keeps some stiffness instead of decoupling the shafts.
        #[serde(default)]
        min_line_load_n_per_mm: Option<f64>,
    },
    /// User table against the input torque of the reference shaft.
    Table { points: Vec<MeshTablePoint> },
}

/// One point of a mesh stiffness table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshTablePoint {
    pub load_nm: f64,
    pub stiffness_n_per_m: f64,
}

/// Mesh damping: `{ ratio: ζ }` or `{ coefficient_n_s_per_m: c }`.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged, deny_unknown_fields)]
pub enum MeshDampingFile {
    /// Viscous ratio on the mesh's equivalent torsional mass: c = 2ζ√(k m_e).
    Ratio {
        ratio: f64,
    },
    Coefficient {
        coefficient_n_s_per_m: f64,
    },
}

/// Time variation of the mesh stiffness over one mesh cycle.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshVariationFile {
    /// (k_max − k_min) / k_mean.
    pub peak_to_peak_fraction: f64,
    /// Stagger of the second helix of a double-helical set, in mesh periods (0..1).
    #[serde(default)]
    pub helix_stagger_fraction: f64,
}

/// A gear set (one mesh, or two helices of opposite hand for double helical).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GearSetFile {
    pub name: String,
    #[serde(rename = "type")]
    pub kind: GearSetKind,
    pub gear_a: GearFile,
    pub gear_b: GearFile,
    pub normal_module_mm: f64,
    #[serde(default = "twenty")]
    pub normal_pressure_angle_deg: f64,
    #[serde(default)]
    pub helix_angle_deg: f64,
    /// Hand of gear a's first helix (gear b has the opposite hand).
    #[serde(default)]
    pub hand_a: Option<Hand>,
    /// Face width of one helix.
    pub face_width_mm: f64,
    /// Direction of the centre line from gear a to gear b, from +x about +z.
    #[serde(default)]
    pub center_line_angle_deg: f64,
    #[serde(default)]
    pub drive: DriveFile,
    pub stiffness: MeshStiffnessFile,
    #[serde(default)]
    pub damping: Option<MeshDampingFile>,
    #[serde(default)]
    pub variation: Option<MeshVariationFile>,
    /// Backlash per helix along the tooth normal (time-domain use only).
    #[serde(default)]
    pub backlash_um: f64,
    /// Static transmission error per mesh harmonic (entry h − 1 for harmonic h), 0-peak
    /// along the tooth normal, µm: the excitation the severity of a mesh-order crossing
    /// is judged with. Harmonics beyond the list take the default 1/h µm.
    #[serde(default)]
    pub transmission_error_um: Option<Vec<f64>>,
}

fn twenty() -> f64 {
    20.0
}

/// Operating envelope of the reference shaft.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatingFile {
    pub min_speed_rpm: f64,
    pub max_continuous_speed_rpm: f64,
    pub trip_speed_rpm: f64,
    /// Speed the upper API 684 margin is measured from: `max_continuous` (default) or `trip`.
    #[serde(default)]
    pub upper_margin_from: Option<String>,
    /// Rated input torque, N·m (default load of analyses).
    #[serde(default)]
    pub rated_load_nm: f64,
}

/// Excitation orders of interest.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExcitationFile {
    /// Harmonics of every gear set's mesh frequency.
    #[serde(default = "first")]
    pub mesh_harmonics: Vec<u32>,
    /// Orders of every shaft's speed.
    #[serde(default = "first_two")]
    pub shaft_orders: Vec<u32>,
    /// Residual unbalance per shaft name, g·mm: the 1× excitation the severity of a
    /// shaft-order crossing is judged with (default: API 684's analysis unbalance
    /// 6350·W/N).
    #[serde(default)]
    pub unbalance_g_mm: std::collections::BTreeMap<String, f64>,
}

impl Default for ExcitationFile {
    fn default() -> Self {
        Self {
            mesh_harmonics: first(),
            shaft_orders: first_two(),
            unbalance_g_mm: std::collections::BTreeMap::new(),
        }
    }
}

fn first() -> Vec<u32> {
    vec![1]
}

fn first_two() -> Vec<u32> {
    vec![1, 2]
}

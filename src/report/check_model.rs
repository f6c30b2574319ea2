//! `check-model`: validate a machine description and summarise it (shafts, nodes,
//! bearings, meshes, the rigid-body modes at standstill and the support warning),
//! and the summary's JSON: the summary struct in its field order for a valid model,
//! `{"file", "valid": false, "error"}` for an invalid one.

use super::{ModelFile, ReportError};
use crate::fem::shaft::TimoshenkoShaft;
use crate::fem::System;
use crate::modal::rigid_body_count;
use crate::model::Model;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// What `check-model` computes.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckModelRequest {
    /// Models up to this many DOF get their rigid-body modes counted (a dense
    /// symmetric eigenvalue problem: ≈ 0.1 s at 1000 DOF).
    pub count_rigid_max_dof: usize,
}

impl Default for CheckModelRequest {
    /// The CLI's 1500 DOF.
    fn default() -> Self {
        Self {
            count_rigid_max_dof: 1500,
        }
    }
}

/// A valid model's summary, or why the file is not one.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    Valid(Box<ModelSummary>),
    /// The file does not read, parse, validate or assemble: the reason as the CLI's
    /// `invalid: …` line gives it.
    Invalid {
        error: String,
    },
}

/// What `check-model` found.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckModelReport {
    /// The file as given.
    pub file: PathBuf,
    pub verdict: Verdict,
}

impl CheckModelReport {
    /// The report on a file that did not read or validate (`error`: the model error's
    /// text, without its sources).
    pub fn invalid(file: &Path, error: impl Into<String>) -> Self {
        Self {
            file: file.to_path_buf(),
            verdict: Verdict::Invalid {
                error: error.into(),
            },
        }
    }

    /// The summary of a valid model.
    pub fn summary(&self) -> Option<&ModelSummary> {
        match &self.verdict {
            Verdict::Valid(s) => Some(s),
            Verdict::Invalid { .. } => None,
        }
    }

    /// The JSON of `check-model --format json` as a value (keys in a `Value`'s order;
    /// the printed text keeps a valid summary's field order:
    /// [`Self::to_json_pretty`]).
    pub fn to_json(&self) -> serde_json::Value {
        match &self.verdict {
            Verdict::Valid(s) => super::value_of(s),
            Verdict::Invalid { error } => self.invalid_json(error),
        }
    }

    /// The text `check-model --format json` prints (without the final newline).
    pub fn to_json_pretty(&self) -> Result<String, ReportError> {
        match &self.verdict {
            Verdict::Valid(s) => super::pretty(s),
            Verdict::Invalid { error } => super::pretty(&self.invalid_json(error)),
        }
    }

    fn invalid_json(&self, error: &str) -> serde_json::Value {
        serde_json::json!({ "file": self.file.display().to_string(), "valid": false, "error": error })
    }
}

/// Checks the model `file` read: an assembly failure is an invalid verdict; an error
/// is a failure of the checks themselves (the rigid-body count). `progress` is not
/// called.
pub fn check_model(
    file: &ModelFile,
    req: &CheckModelRequest,
    _progress: &(dyn Fn() + Sync),
) -> Result<CheckModelReport, ReportError> {
    let path = &file.path;
    let system = match System::new(&file.model) {
        Ok(s) => s,
        Err(e) => {
            return Ok(CheckModelReport::invalid(
                path,
                format!("{}: {e}", path.display()),
            ))
        }
    };
    let summary = summarise(&file.model, &system, path, req.count_rigid_max_dof)?;
    Ok(CheckModelReport {
        file: path.clone(),
        verdict: Verdict::Valid(Box::new(summary)),
    })
}

/// Reads `path` and checks it: a file that does not read or validate is an invalid
/// verdict, as [`check_model`]'s assembly failure is.
pub fn check_model_file(
    path: &Path,
    req: &CheckModelRequest,
    progress: &(dyn Fn() + Sync),
) -> Result<CheckModelReport, ReportError> {
    match Model::from_file(path) {
        Ok(model) => check_model(&ModelFile::new(path, model), req, progress),
        Err(e) => Ok(CheckModelReport::invalid(path, e.to_string())),
    }
}

/// What `check-model` reports about a valid model (printed in this field order).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelSummary {
    pub model: String,
    pub file: String,
    pub valid: bool,
    pub node_count: usize,
    pub dof: usize,
    pub shafts: Vec<ShaftSummary>,
    pub rigid_bodies: Vec<BodySummary>,
    pub bearings: Vec<BearingSummary>,
    pub gear_sets: Vec<GearSetSummary>,
    pub operating: OperatingSummary,
    /// Rigid-body modes at standstill (the null space of K); `None` above
    /// [`CheckModelRequest::count_rigid_max_dof`].
    pub rigid_body_modes: Option<usize>,
    /// One free rotation per drive train.
    pub expected_rigid_body_modes: usize,
    /// Directions no bearing holds (x, y, z (axial)).
    pub unheld_directions: Vec<String>,
    /// The model's own warnings and the support warning, as printed on stderr.
    pub warnings: Vec<String>,
    /// The figure of the geometry, when the caller drew one (`--plot`).
    pub geometry_plot: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShaftSummary {
    pub name: String,
    pub elements: usize,
    pub conical_elements: usize,
    pub layered_elements: usize,
    /// File nodes `name:0..=last_file_node`.
    pub last_file_node: usize,
    pub assembly_nodes: usize,
    pub length_mm: f64,
    pub mass_kg: f64,
    pub speed_ratio: f64,
    pub reference: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BodySummary {
    pub name: String,
    pub node: String,
    pub mass_kg: f64,
    pub diametral_inertia_kg_m2: f64,
    pub polar_inertia_kg_m2: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BearingSummary {
    pub name: String,
    pub node: String,
    pub k_xx_n_per_m: f64,
    pub k_zz_n_per_m: f64,
    pub added_mass_xx_kg: f64,
    pub added_mass_yy_kg: f64,
    pub speed_dependent: bool,
    pub pedestal: Option<PedestalSummary>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PedestalSummary {
    pub mass_kg: f64,
    pub k_xx_n_per_m: f64,
    pub k_yy_n_per_m: f64,
    /// Global DOF indices of the pedestal's x and y.
    pub dofs: [usize; 2],
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GearSetSummary {
    pub name: String,
    pub teeth_a: u32,
    pub teeth_b: u32,
    pub shaft_a: String,
    pub shaft_b: String,
    /// Reduction ratio |Ω_a/Ω_b|.
    pub ratio: f64,
    pub helices: Vec<HelixSummary>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HelixSummary {
    pub name: String,
    pub node_a: String,
    pub node_b: String,
    pub base_radius_a_mm: f64,
    pub base_radius_b_mm: f64,
    pub transverse_pressure_angle_deg: f64,
    pub base_helix_angle_deg: f64,
    pub transverse_contact_ratio: f64,
    pub overlap_ratio: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OperatingSummary {
    pub min_speed_rpm: f64,
    pub max_continuous_speed_rpm: f64,
    pub trip_speed_rpm: f64,
    pub rated_load_nm: f64,
}

impl ModelSummary {
    /// The warning for a model with more rigid-body modes than its drive trains' free
    /// rotations: a shaft or the whole machine is not held in some direction, and every
    /// analysis will show those zero-frequency modes.
    pub fn support_warning(&self) -> Option<String> {
        let s = self;
        let expected = s.expected_rigid_body_modes;
        let extra = s.rigid_body_modes.is_some_and(|n| n > expected);
        if !extra && s.unheld_directions.is_empty() {
            return None;
        }
        let n = s
            .rigid_body_modes
            .map_or_else(|| "extra".to_string(), |n| n.to_string());
        let why = if s.unheld_directions.is_empty() {
            "a shaft is held at too few points or directions (one bearing leaves it free to tilt)"
                .to_string()
        } else {
            format!(
                "no bearing has stiffness in {}",
                s.unheld_directions.join(", ")
            )
        };
        Some(format!(
            "{n} rigid-body modes where the drive train(s) need {expected}: {why}; every analysis will show the extra zero-frequency modes"
        ))
    }
}

fn summarise(
    model: &Model,
    system: &System,
    file: &Path,
    count_rigid_max_dof: usize,
) -> Result<ModelSummary, ReportError> {
    let shafts = model
        .shafts
        .iter()
        .enumerate()
        .map(|(i, s)| ShaftSummary {
            name: s.name.clone(),
            elements: s.elements.len(),
            conical_elements: s
                .elements
                .iter()
                .filter(|e| e.layers.iter().any(|a| a.is_conical()))
                .count(),
            layered_elements: s.elements.iter().filter(|e| e.layers.len() > 1).count(),
            last_file_node: s.file_nodes.len().saturating_sub(1),
            assembly_nodes: s.node_count(),
            length_mm: s.elements.iter().map(|e| e.length_m).sum::<f64>() * 1e3,
            mass_kg: s
                .elements
                .iter()
                .map(|e| {
                    let em = TimoshenkoShaft::of(e).matrices();
                    // A rigid axial translation: uᵀMu = ∫ρA ds, every layer included.
                    em.mass[(2, 2)] + em.mass[(8, 8)] + 2.0 * em.mass[(2, 8)]
                })
                .sum(),
            speed_ratio: s.speed_ratio,
            reference: i == model.reference_shaft,
        })
        .collect();
    let rigid_bodies = model
        .rigid_bodies
        .iter()
        .map(|b| BodySummary {
            name: b.name.clone(),
            node: model.node_name(b.node),
            mass_kg: b.mass_kg,
            diametral_inertia_kg_m2: b.diametral_inertia_kg_m2,
            polar_inertia_kg_m2: b.polar_inertia_kg_m2,
        })
        .collect();
    let bearings = model
        .bearings
        .iter()
        .map(|b| {
            let (k, _) = b.at(0.0);
            BearingSummary {
                name: b.name.clone(),
                node: model.node_name(b.node),
                k_xx_n_per_m: k[0][0],
                k_zz_n_per_m: k[2][2],
                added_mass_xx_kg: b.mass_at(0.0)[0][0],
                added_mass_yy_kg: b.mass_at(0.0)[1][1],
                speed_dependent: b.is_speed_dependent(),
                pedestal: b.pedestal.as_ref().map(|p| PedestalSummary {
                    mass_kg: p.mass_kg,
                    k_xx_n_per_m: p.stiffness[0][0],
                    k_yy_n_per_m: p.stiffness[1][1],
                    dofs: model.pedestal_dofs(p),
                }),
            }
        })
        .collect();
    let gear_sets = model
        .gear_sets
        .iter()
        .map(|gs| GearSetSummary {
            name: gs.name.clone(),
            teeth_a: gs.teeth_a,
            teeth_b: gs.teeth_b,
            shaft_a: model.shafts[gs.shaft_a].name.clone(),
            shaft_b: model.shafts[gs.shaft_b].name.clone(),
            // The base radii's ratio (the teeth's with one module).
            ratio: 1.0 / gs.speed_ratio_b_over_a.abs(),
            helices: gs
                .helices
                .iter()
                .map(|&h| {
                    let m = &model.meshes[h];
                    let g = &m.geometry;
                    HelixSummary {
                        name: m.name.clone(),
                        node_a: model.node_name(m.node_a),
                        node_b: model.node_name(m.node_b),
                        base_radius_a_mm: g.base_radius_a_m() * 1e3,
                        base_radius_b_mm: g.base_radius_b_m() * 1e3,
                        transverse_pressure_angle_deg: g
                            .transverse_pressure_angle_rad()
                            .to_degrees(),
                        base_helix_angle_deg: g.base_helix_angle_rad().to_degrees(),
                        transverse_contact_ratio: g.transverse_contact_ratio(),
                        overlap_ratio: g.overlap_ratio(),
                    }
                })
                .collect(),
        })
        .collect();
    let o = &model.operating;
    let dof = model.dof_count();
    let rigid_body_modes = if dof <= count_rigid_max_dof {
        let op = system
            .operating_point(0.0, o.rated_load_nm)
            .map_err(ReportError::OperatingPoint)?;
        Some(rigid_body_count(system, &op).map_err(ReportError::RigidBodyCount)?)
    } else {
        None
    };
    let mut summary = ModelSummary {
        model: model.name.clone(),
        file: file.display().to_string(),
        valid: true,
        node_count: model.node_count,
        dof,
        shafts,
        rigid_bodies,
        bearings,
        gear_sets,
        operating: OperatingSummary {
            min_speed_rpm: o.min_speed_rpm,
            max_continuous_speed_rpm: o.max_continuous_speed_rpm,
            trip_speed_rpm: o.trip_speed_rpm,
            rated_load_nm: o.rated_load_nm,
        },
        rigid_body_modes,
        expected_rigid_body_modes: drive_trains(model),
        unheld_directions: [(0, "x"), (1, "y"), (2, "z (axial)")]
            .into_iter()
            .filter(|&(d, _)| model.bearings.iter().all(|b| b.at(0.0).0[d][d] == 0.0))
            .map(|(_, name)| name.to_string())
            .collect(),
        warnings: model.warnings.clone(),
        geometry_plot: None,
    };
    if let Some(w) = summary.support_warning() {
        summary.warnings.push(w);
    }
    Ok(summary)
}

/// Drive trains: shafts connected through gear sets (union–find); each turns freely
/// as a whole, which is one rigid-body mode a supported model must have.
fn drive_trains(model: &Model) -> usize {
    let mut parent: Vec<usize> = (0..model.shafts.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for gs in &model.gear_sets {
        let (a, b) = (root(&mut parent, gs.shaft_a), root(&mut parent, gs.shaft_b));
        parent[a] = b;
    }
    (0..parent.len())
        .filter(|&i| root(&mut parent, i) == i)
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_valid_summary_prints_in_field_order_and_an_unreadable_file_is_invalid() {
        let file = super::super::tests::rig();
        let report = check_model(&file, &CheckModelRequest::default(), &|| {}).expect("checks");
        let summary = report.summary().expect("the rig is valid");
        assert_eq!(summary.rigid_body_modes, Some(1));
        assert_eq!(summary.support_warning(), None);
        let json = report.to_json();
        assert_eq!(
            json["shafts"].as_array().map(Vec::len),
            Some(file.model.shafts.len())
        );
        assert_eq!(json["dof"], 72);
        let text = report.to_json_pretty().expect("text");
        assert!(text.starts_with("{\n  \"model\": "), "{text}");
        // Past the DOF limit the rigid-body modes are not counted.
        let few = CheckModelRequest {
            count_rigid_max_dof: 10,
        };
        let report = check_model(&file, &few, &|| {}).expect("checks");
        assert_eq!(report.summary().and_then(|s| s.rigid_body_modes), None);

        let missing = Path::new("no/such/file.yaml");
        let report =
            check_model_file(missing, &CheckModelRequest::default(), &|| {}).expect("a verdict");
        assert_eq!(
            report.to_json(),
            serde_json::json!({
                "file": "no/such/file.yaml",
                "valid": false,
                "error": "no/such/file.yaml: cannot read",
            })
        );
    }
}

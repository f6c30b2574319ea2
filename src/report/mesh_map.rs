//! `mesh-map`: the critical speeds as the mean mesh stiffness is scaled (the paper's
//! Fig. 9) and the band each sweeps under the mesh-stiffness ripple, and their JSON
//! (the map's own serialisation).

use super::{assemble_at_load, select, speed_range, ModelFile, ReportError};
use crate::analysis::{
    linspace, mesh_map::mesh_map_with_progress, AnalysisError, CriticalOptions, MeshMap,
    MeshMapOptions,
};
use crate::modal::Solver;

/// What `mesh-map` computes.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshMapRequest {
    /// Input torque on the reference shaft, N·m; `None`: the model's rated load.
    pub load_nm: Option<f64>,
    /// Speed window: first speed; `None`: half the minimum operating speed.
    pub from_rpm: Option<f64>,
    /// Last speed; `None`: 1.3 × the trip speed.
    pub to_rpm: Option<f64>,
    /// Speeds of the coarse sweep at each stiffness factor (≥ 2; at most 1000 used).
    pub steps: usize,
    /// Excitation order names (`"mesh A 1x"`); empty: every order of the model.
    pub orders: Vec<String>,
    pub solver: Solver,
    /// First stiffness factor on the mean mesh stiffness.
    pub from_factor: f64,
    /// Last stiffness factor.
    pub to_factor: f64,
    /// Number of factors (≥ 1).
    pub factor_steps: usize,
    /// Scale only this gear set's helices; `None`: all.
    pub gear_set: Option<String>,
    /// Upper edge of the natural-frequency band; `None`: 5 % above the highest order
    /// frequency at the last speed.
    pub max_frequency_hz: Option<f64>,
    /// Also the ripple band of the time-varying mesh stiffness.
    pub ripple: bool,
}

impl Default for MeshMapRequest {
    /// The CLI's defaults.
    fn default() -> Self {
        Self {
            load_nm: None,
            from_rpm: None,
            to_rpm: None,
            steps: 101,
            orders: Vec::new(),
            solver: Solver::Fast,
            from_factor: 0.5,
            to_factor: 1.5,
            factor_steps: 11,
            gear_set: None,
            max_frequency_hz: None,
            ripple: true,
        }
    }
}

impl MeshMapRequest {
    /// How often [`mesh_map`] calls `progress`: once per factor, and three times more
    /// for the ripple band.
    pub fn progress_ticks(&self) -> u64 {
        let factors = linspace(self.from_factor, self.to_factor, self.factor_steps).len();
        factors as u64 + if self.ripple { 3 } else { 0 }
    }
}

/// What `mesh-map` found.
#[derive(Debug, Clone)]
pub struct MeshMapReport {
    pub map: MeshMap,
    /// The speed window, rpm (the defaults filled in).
    pub from_rpm: f64,
    pub to_rpm: f64,
    /// The load, N·m.
    pub load_nm: f64,
}

/// The mesh-stiffness map of `file`'s model. `progress` is called
/// [`MeshMapRequest::progress_ticks`] times.
pub fn mesh_map(
    file: &ModelFile,
    req: &MeshMapRequest,
    progress: &(dyn Fn() + Sync),
) -> Result<MeshMapReport, ReportError> {
    let model = &file.model;
    let (system, load_nm) = assemble_at_load(file, req.load_nm)?;
    let (from, to) = speed_range(model, req.from_rpm, req.to_rpm, req.steps)?;
    let orders = select(model, &req.orders)?;
    if req.factor_steps < 1 {
        return Err(ReportError::Request(
            "--factor-steps must be at least 1".into(),
        ));
    }
    let gear_set = match &req.gear_set {
        None => None,
        Some(name) => Some(
            model
                .gear_sets
                .iter()
                .position(|g| &g.name == name)
                .ok_or_else(|| {
                    ReportError::UnknownName(AnalysisError::UnknownGearSet {
                        name: name.clone(),
                        known: model
                            .gear_sets
                            .iter()
                            .map(|g| g.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", "),
                    })
                })?,
        ),
    };
    let map = mesh_map_with_progress(
        &system,
        load_nm,
        &orders,
        &MeshMapOptions {
            factors: linspace(req.from_factor, req.to_factor, req.factor_steps),
            gear_set,
            lo_rpm: from,
            hi_rpm: to,
            critical: CriticalOptions {
                coarse_steps: req.steps.min(1000),
                max_frequency_hz: req.max_frequency_hz,
                solver: req.solver,
                ..CriticalOptions::default()
            },
            ripple: req.ripple,
        },
        progress,
    )
    .map_err(ReportError::analysis("mesh-stiffness map"))?;
    Ok(MeshMapReport {
        map,
        from_rpm: from,
        to_rpm: to,
        load_nm,
    })
}

impl MeshMapReport {
    /// The JSON of `mesh-map --format json` as a value (keys in a `Value`'s order; the
    /// printed text keeps the map's field order: [`Self::to_json_pretty`]).
    pub fn to_json(&self) -> serde_json::Value {
        super::value_of(&self.map)
    }

    /// The text `mesh-map --format json` prints (without the final newline).
    pub fn to_json_pretty(&self) -> Result<String, ReportError> {
        super::pretty(&self.map)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_json_has_a_speed_per_factor_on_every_curve_in_the_maps_field_order() {
        let file = super::super::tests::rig();
        let req = MeshMapRequest {
            from_rpm: Some(2000.0),
            to_rpm: Some(2500.0),
            orders: vec!["mesh A 1x".into()],
            factor_steps: 2,
            ripple: false,
            ..MeshMapRequest::default()
        };
        assert_eq!(req.progress_ticks(), 2);
        let report = mesh_map(&file, &req, &|| {}).expect("map");
        let json = report.to_json();
        let curves = json["curves"].as_array().expect("curves");
        assert_eq!(curves.len(), report.map.curves.len());
        assert!(!curves.is_empty());
        for c in curves {
            assert_eq!(c["speeds_rpm"].as_array().map(Vec::len), Some(2));
        }
        // The text keeps the struct's order: `factors` first, not sorted.
        let text = report.to_json_pretty().expect("text");
        assert!(text.starts_with("{\n  \"factors\": ["), "{text}");
        // The same keys as the value (whose order is sorted).
        let again: serde_json::Value = serde_json::from_str(&text).expect("parses");
        let keys = |v: &serde_json::Value| {
            v.as_object()
                .map(|o| o.keys().cloned().collect::<Vec<_>>())
                .unwrap_or_default()
        };
        assert_eq!(keys(&again), keys(&json));
        assert_eq!(again["curves"][0]["label"], json["curves"][0]["label"]);
    }
}

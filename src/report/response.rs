//! `response`: the unbalance response at probes over a speed sweep with its peaks
//! (API 684 half-power AF and separation margins), and with `Excitation::Mesh` or
//! `Both` the gear-mesh response (STE and stiffness ripple): dynamic mesh and bearing
//! forces per gear set and harmonic, and their peaks; and their JSON.

use super::{assemble_at_load, json_number, node_of, speed_range, ModelFile, ReportError};
use crate::analysis::linspace;
use crate::analysis::mesh_response::{
    mesh_response, MeshExcitation, MeshResponse, MeshResponseOptions, RippleShape, SteAmplitude,
};
use crate::analysis::response::{
    unbalance_response, Probe, ProbeDirection, Response, ResponseOptions, Unbalance,
};
use crate::model::Model;
use serde_json::json;

/// What drives the response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Excitation {
    /// Unbalance masses (`unbalances`) seen at `probes`.
    #[default]
    Unbalance,
    /// The gear meshes' transmission error and stiffness ripple.
    Mesh,
    /// Both, in one report.
    Both,
}

/// What `response` computes.
#[derive(Debug, Clone, PartialEq)]
pub struct ResponseRequest {
    /// Input torque on the reference shaft, N·m; `None`: the model's rated load.
    pub load_nm: Option<f64>,
    /// First speed of the sweep; `None`: half the minimum operating speed.
    pub from_rpm: Option<f64>,
    /// Last speed; `None`: 1.3 × the trip speed.
    pub to_rpm: Option<f64>,
    /// Speeds of the sweep (one complex solve each), ≥ 2.
    pub steps: usize,
    /// Unbalances `SHAFT:NODE:G_MM[:PHASE_DEG]` (NODE as in the file's `at:`; m·e in
    /// g·mm; phase from +x towards +y at t = 0, default 0); needed for the unbalance
    /// response.
    pub unbalances: Vec<String>,
    /// Probes `SHAFT:NODE[:x|y|major]` (default x); needed for the unbalance
    /// response, optional for the mesh response.
    pub probes: Vec<String>,
    pub excitation: Excitation,
    /// Static transmission error `A[:H]`: amplitude in µm along the tooth normal at
    /// mesh harmonic H (default 1), on every helix of the chosen gear sets.
    pub ste_um: Vec<String>,
    /// Gear sets to excite, by name; empty: every gear set.
    pub gear_sets: Vec<String>,
    /// Shape of the mesh-stiffness ripple (the model's `variation`); `None`: no ripple.
    pub ripple: Option<RippleShape>,
    /// Local maxima below this fraction of a probe's largest amplitude are not peaks;
    /// in [0, 1).
    pub min_peak_fraction: f64,
}

impl Default for ResponseRequest {
    /// The CLI's defaults (no unbalance and no probe yet).
    fn default() -> Self {
        Self {
            load_nm: None,
            from_rpm: None,
            to_rpm: None,
            steps: 101,
            unbalances: Vec::new(),
            probes: Vec::new(),
            excitation: Excitation::Unbalance,
            ste_um: Vec::new(),
            gear_sets: Vec::new(),
            ripple: Some(RippleShape::Cosine),
            min_peak_fraction: 0.01,
        }
    }
}

/// What `response` found.
#[derive(Debug, Clone)]
pub struct ResponseReport {
    /// The speeds of the sweep, rpm.
    pub speeds_rpm: Vec<f64>,
    /// The unbalance response, unless the excitation is the mesh alone.
    pub unbalance: Option<Response>,
    /// The mesh response, unless the excitation is unbalance alone.
    pub mesh: Option<MeshResponse>,
    /// The load, N·m.
    pub load_nm: f64,
}

/// Parses `A[:H]` (µm, harmonic) into one STE amplitude per gear set in `sets`.
pub fn parse_ste(text: &str, sets: &[usize]) -> Result<Vec<SteAmplitude>, ReportError> {
    let what = format!("--ste-um {text}");
    let parts: Vec<&str> = text.split(':').collect();
    if !(1..=2).contains(&parts.len()) {
        return Err(ReportError::Request(format!(
            "{what}: expected AMPLITUDE_UM[:HARMONIC]"
        )));
    }
    let um: f64 = parts[0].parse().map_err(ReportError::parse(format!(
        "{what}: amplitude {:?} is not a number (µm)",
        parts[0]
    )))?;
    if !(um.is_finite() && um >= 0.0) {
        return Err(ReportError::Request(format!(
            "{what}: amplitude {um} µm must be finite and ≥ 0"
        )));
    }
    let harmonic: u32 = match parts.get(1) {
        Some(h) => h.parse().map_err(ReportError::parse(format!(
            "{what}: harmonic {h:?} is not a whole number ≥ 1"
        )))?,
        None => 1,
    };
    if harmonic == 0 {
        return Err(ReportError::Request(format!(
            "{what}: harmonic 0 is the static load, not an excitation; harmonics start at 1"
        )));
    }
    Ok(sets
        .iter()
        .map(|&gear_set| SteAmplitude {
            gear_set,
            harmonic,
            amplitude_m: um * 1e-6,
            phase_rad: 0.0,
        })
        .collect())
}

/// The gear sets named (every set when none is named).
fn gear_sets_of(model: &Model, names: &[String]) -> Result<Vec<usize>, ReportError> {
    if model.gear_sets.is_empty() {
        return Err(ReportError::Request(
            "--excitation mesh: the model has no gear set".into(),
        ));
    }
    if names.is_empty() {
        return Ok((0..model.gear_sets.len()).collect());
    }
    names
        .iter()
        .map(|n| {
            model
                .gear_sets
                .iter()
                .position(|g| &g.name == n)
                .ok_or_else(|| {
                    let known: Vec<&str> =
                        model.gear_sets.iter().map(|g| g.name.as_str()).collect();
                    ReportError::Request(format!(
                        "--gear-set {n}: no gear set {n:?} (known: {})",
                        known.join(", ")
                    ))
                })
        })
        .collect()
}

/// Parses `SHAFT:NODE:G_MM[:PHASE_DEG]`.
pub fn parse_unbalance(model: &Model, text: &str) -> Result<Unbalance, ReportError> {
    let what = format!("--unbalance {text}");
    let parts: Vec<&str> = text.split(':').collect();
    if !(3..=4).contains(&parts.len()) {
        return Err(ReportError::Request(format!(
            "{what}: expected SHAFT:NODE:G_MM[:PHASE_DEG]"
        )));
    }
    let (shaft, node) = node_of(model, parts[0], parts[1], &what)?;
    let g_mm: f64 = parts[2].parse().map_err(ReportError::parse(format!(
        "{what}: m·e {:?} is not a number (g·mm)",
        parts[2]
    )))?;
    let phase_deg: f64 = match parts.get(3) {
        Some(p) => p.parse().map_err(ReportError::parse(format!(
            "{what}: phase {p:?} is not a number (degrees)"
        )))?,
        None => 0.0,
    };
    if !g_mm.is_finite() || g_mm < 0.0 || !phase_deg.is_finite() {
        return Err(ReportError::Request(format!(
            "{what}: need a finite m·e ≥ 0 g·mm and a finite phase"
        )));
    }
    Ok(Unbalance {
        shaft,
        node,
        mass_eccentricity_kg_m: g_mm * 1e-6,
        phase_deg,
    })
}

/// Parses `SHAFT:NODE[:x|y|major]`.
pub fn parse_probe(model: &Model, text: &str) -> Result<Probe, ReportError> {
    let what = format!("--probe {text}");
    let parts: Vec<&str> = text.split(':').collect();
    if !(2..=3).contains(&parts.len()) {
        return Err(ReportError::Request(format!(
            "{what}: expected SHAFT:NODE[:x|y|major]"
        )));
    }
    let (_, node) = node_of(model, parts[0], parts[1], &what)?;
    let direction = match parts.get(2).copied().unwrap_or("x") {
        "x" => ProbeDirection::X,
        "y" => ProbeDirection::Y,
        "major" => ProbeDirection::Major,
        other => {
            return Err(ReportError::Request(format!(
                "{what}: direction {other:?} is not x, y or major"
            )))
        }
    };
    Ok(Probe {
        name: format!("{}:{}:{}", parts[0], parts[1], direction.as_str()),
        node,
        direction,
    })
}

/// The forced response of `file`'s model. `progress` is not called.
pub fn response(
    file: &ModelFile,
    req: &ResponseRequest,
    _progress: &(dyn Fn() + Sync),
) -> Result<ResponseReport, ReportError> {
    let model = &file.model;
    let (system, load_nm) = assemble_at_load(file, req.load_nm)?;
    let (from, to) = speed_range(model, req.from_rpm, req.to_rpm, req.steps)?;
    let with_unbalance = req.excitation != Excitation::Mesh;
    let with_mesh = req.excitation != Excitation::Unbalance;
    let unbalances = req
        .unbalances
        .iter()
        .map(|u| parse_unbalance(model, u))
        .collect::<Result<Vec<_>, _>>()?;
    let probes = req
        .probes
        .iter()
        .map(|p| parse_probe(model, p))
        .collect::<Result<Vec<_>, _>>()?;
    if with_unbalance && (unbalances.is_empty() || probes.is_empty()) {
        return Err(ReportError::Request(
            "the unbalance response needs at least one --unbalance and one --probe \
             (or --excitation mesh)"
                .into(),
        ));
    }
    if !with_mesh && (!req.ste_um.is_empty() || !req.gear_sets.is_empty()) {
        return Err(ReportError::Request(
            "--ste-um and --gear-set need --excitation mesh or both".into(),
        ));
    }
    if !(0.0..1.0).contains(&req.min_peak_fraction) {
        return Err(ReportError::Request(format!(
            "--min-peak-fraction {}: need a value in [0, 1)",
            req.min_peak_fraction
        )));
    }
    let speeds_rpm = linspace(from, to, req.steps);
    let mesh_inputs = if with_mesh {
        let sets = gear_sets_of(model, &req.gear_sets)?;
        let mut ste = Vec::new();
        for text in &req.ste_um {
            ste.extend(parse_ste(text, &sets)?);
        }
        let mut harmonics = model.excitation.mesh_harmonics.clone();
        for s in &ste {
            if !harmonics.contains(&s.harmonic) {
                harmonics.push(s.harmonic);
            }
        }
        harmonics.sort_unstable();
        Some((
            MeshExcitation {
                ste,
                ripple: req.ripple,
            },
            sets,
            harmonics,
        ))
    } else {
        None
    };
    let unbalance = if with_unbalance {
        Some(
            unbalance_response(
                &system,
                &unbalances,
                &probes,
                &ResponseOptions {
                    load_nm,
                    speeds_rpm: speeds_rpm.clone(),
                    min_peak_fraction: req.min_peak_fraction,
                },
            )
            .map_err(ReportError::analysis(format!(
                "unbalance response {from}..{to} rpm of {}",
                file.path.display()
            )))?,
        )
    } else {
        None
    };
    let mesh = match mesh_inputs {
        Some((excitation, gear_sets, harmonics)) => Some(
            mesh_response(
                &system,
                &excitation,
                &probes,
                &MeshResponseOptions {
                    load_nm,
                    speeds_rpm: speeds_rpm.clone(),
                    gear_sets,
                    harmonics,
                    min_peak_fraction: req.min_peak_fraction,
                },
            )
            .map_err(ReportError::analysis(format!(
                "mesh response {from}..{to} rpm of {}",
                file.path.display()
            )))?,
        ),
        None => None,
    };
    Ok(ResponseReport {
        speeds_rpm,
        unbalance,
        mesh,
        load_nm,
    })
}

impl ResponseReport {
    /// The JSON of `response --format json`: the unbalance part (or only
    /// `speeds_rpm`) and the mesh part's keys beside it.
    pub fn to_json(&self) -> serde_json::Value {
        let mut v = match &self.unbalance {
            Some(r) => unbalance_json(r),
            None => json!({ "speeds_rpm": self.speeds_rpm }),
        };
        if let (Some(m), Some(obj)) = (&self.mesh, v.as_object_mut()) {
            if let Some(extra) = mesh_json(m).as_object() {
                obj.extend(extra.clone());
            }
        }
        v
    }

    /// The text `response --format json` prints (without the final newline).
    pub fn to_json_pretty(&self) -> Result<String, ReportError> {
        super::pretty(&self.to_json())
    }
}

/// The mesh part of the JSON of `response`: `mesh_forces`, `bearing_forces`,
/// `mesh_peaks` and, with probes, `mesh_probes`.
pub fn mesh_json(m: &MeshResponse) -> serde_json::Value {
    let nums = |v: &[f64], scale: f64| {
        v.iter()
            .map(|&x| json_number(x * scale))
            .collect::<Vec<_>>()
    };
    json!({
        "mesh_forces": m.lines.iter().map(|l| json!({
            "gear_set": l.gear_set,
            "harmonic": l.harmonic,
            "frequency_hz": nums(&l.frequency_hz, 1.0),
            "set_force_n": nums(&l.set_force_n, 1.0),
            "helices": l.helices.iter().map(|h| json!({
                "name": h.name,
                "static_force_n": nums(&h.static_force_n, 1.0),
                "force_n": nums(&h.force_n, 1.0),
                "dte_um": nums(&h.dte_m, 1e6),
            })).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "bearing_forces": m.lines.iter().flat_map(|l| l.bearings.iter().map(move |b| json!({
            "gear_set": l.gear_set,
            "harmonic": l.harmonic,
            "bearing": b.name,
            "force_n": b.force_n.iter().map(|&x| json_number(x)).collect::<Vec<_>>(),
        }))).collect::<Vec<_>>(),
        "mesh_probes": m.lines.iter().flat_map(|l| l.probes.iter().map(move |p| json!({
            "gear_set": l.gear_set,
            "harmonic": l.harmonic,
            "name": p.name,
            "direction": p.direction.as_str(),
            "amplitude_um": p.amplitude_m.iter().map(|&x| json_number(x * 1e6)).collect::<Vec<_>>(),
            "phase_deg": p.phase_deg.iter().map(|&x| json_number(x)).collect::<Vec<_>>(),
        }))).collect::<Vec<_>>(),
        "mesh_peaks": m.peaks.iter().map(|k| json!({
            "gear_set": k.gear_set,
            "harmonic": k.harmonic,
            "speed_rpm": json_number(k.speed_rpm),
            "frequency_hz": json_number(k.frequency_hz),
            "force_n": json_number(k.force_n),
            "half_power_rpm": k.half_power_rpm.map(|(a, b)| [json_number(a), json_number(b)]),
            "amplification_factor": k.amplification_factor.map(json_number),
            "modal_frequency_hz": k.nearest_mode.map(|m| json_number(m.frequency_hz)),
            "modal_damping_ratio": k.nearest_mode.map(|m| json_number(m.damping_ratio)),
            "modal_kind": k.nearest_mode.map(|m| m.kind),
        })).collect::<Vec<_>>(),
    })
}

/// The unbalance part of the JSON of `response`: `speeds_rpm`, `probes` and `peaks`.
pub fn unbalance_json(r: &Response) -> serde_json::Value {
    let um = |v: f64| json_number(v * 1e6);
    json!({
        "speeds_rpm": r.speeds_rpm,
        "probes": r.probes.iter().map(|p| json!({
            "name": p.name,
            "direction": p.direction.as_str(),
            "amplitude_um": p.amplitude_m.iter().map(|&a| um(a)).collect::<Vec<_>>(),
            "phase_deg": p.phase_deg.iter().map(|&v| json_number(v)).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "peaks": r.peaks.iter().map(|k| json!({
            "probe": k.probe,
            "speed_rpm": json_number(k.speed_rpm),
            "amplitude_um": um(k.amplitude_m),
            "amplification_factor": k.amplification_factor.map(json_number),
            "half_power_rpm": k.half_power_rpm.map(|(a, b)| [json_number(a), json_number(b)]),
            "separation_margin_percent": json_number(k.margin.margin_percent),
            "required_margin_percent": json_number(k.margin.required_margin_percent),
            "pass": k.margin.pass,
            "modal_frequency_hz": k.nearest_mode.map(|m| json_number(m.frequency_hz)),
            "modal_damping_ratio": k.nearest_mode.map(|m| json_number(m.damping_ratio)),
            "modal_amplification_factor": k.nearest_mode.map(|m| json_number(m.amplification_factor)),
        })).collect::<Vec<_>>(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_excitations_share_one_object_with_a_value_per_speed() {
        let file = super::super::tests::rig();
        let req = ResponseRequest {
            from_rpm: Some(1000.0),
            to_rpm: Some(3000.0),
            steps: 5,
            unbalances: vec!["input:2:100".into()],
            probes: vec!["input:2:major".into()],
            excitation: Excitation::Both,
            ste_um: vec!["1".into()],
            ..ResponseRequest::default()
        };
        let report = response(&file, &req, &|| {}).expect("response");
        let json = report.to_json();
        let probe = &json["probes"][0];
        assert_eq!(probe["name"], "input:2:major");
        let amplitude = probe["amplitude_um"].as_array().expect("amplitudes");
        assert_eq!(amplitude.len(), 5);
        let r = report.unbalance.as_ref().expect("unbalance part");
        assert_eq!(amplitude[2], json_number(r.probes[0].amplitude_m[2] * 1e6));
        let m = report.mesh.as_ref().expect("mesh part");
        assert_eq!(
            json["mesh_forces"].as_array().map(Vec::len),
            Some(m.lines.len())
        );
        assert_eq!(
            json["mesh_probes"].as_array().map(Vec::len),
            Some(m.lines.len())
        );
    }

    #[test]
    fn a_spec_that_does_not_parse_names_the_flag_and_the_reason() {
        let model = &super::super::tests::rig().model;
        let e = parse_unbalance(model, "input:2:abc").expect_err("not a number");
        assert!(matches!(e, ReportError::RequestParse { .. }));
        assert_eq!(
            e.to_string(),
            "--unbalance input:2:abc: m·e \"abc\" is not a number (g·mm)"
        );
        let e = parse_probe(model, "shaft:1").expect_err("no such shaft");
        assert_eq!(
            e.to_string(),
            "--probe shaft:1: no shaft \"shaft\" (known: input, output)"
        );
    }
}

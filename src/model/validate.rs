//! Turns a parsed [`MachineFile`] into a typed [`Model`]: checks every value,
//! converts to SI, numbers nodes, expands double-helical sets into two helices,
//! and derives shaft speed ratios from the gear train.

use super::error::Ctx;
use super::gear::{GearGeometry, Iso6336Options, Iso6336Stiffness};
use super::schema::*;
use super::*;
use std::collections::BTreeMap;

/// Relative tolerance of two speed ratios' agreement (declared against derived, two
/// paths through the gears, base radii against teeth): round-off of the ratio
/// products, not a physical slack.
const SPEED_RATIO_AGREEMENT: f64 = 1e-9;

/// DOF names accepted in named bearing coefficients, in DOF order.
const DOF_NAMES: [&str; 5] = ["x", "y", "z", "rx", "ry"];

pub(super) fn validate(file: MachineFile, path: &Path) -> Result<Model, ModelError> {
    let ctx = Ctx {
        file: path.to_path_buf(),
    };
    if file.name.trim().is_empty() {
        return Err(ctx.invalid("name", "must not be empty"));
    }
    let materials = materials(&ctx, &file)?;
    let (shafts, file_nodes, node_count) = shafts(&ctx, &file, &materials)?;
    let scope = Scope {
        ctx,
        materials,
        shafts,
        file_nodes,
    };
    let mut rigid_bodies = disks(&scope, &file)?;
    let mut warnings = Vec::new();
    let bearings = bearings(&scope, &file, &mut warnings)?;
    let (meshes, gear_sets) = gear_sets(&scope, &file, &mut rigid_bodies, &mut warnings)?;
    let (reference, ratios) = speed_ratios(&scope, &file, &gear_sets)?;
    let operating = operating(&scope.ctx, &file)?;
    let unbalance_kg_m = unbalances(&scope, &file)?;
    let mut shafts = scope.shafts;
    for (shaft, ratio) in shafts.iter_mut().zip(ratios) {
        shaft.speed_ratio = ratio;
    }
    Ok(Model {
        name: file.name,
        node_count,
        shafts,
        rigid_bodies,
        bearings,
        meshes,
        gear_sets,
        reference_shaft: reference,
        operating,
        excitation: Excitation {
            mesh_harmonics: file.excitation.mesh_harmonics,
            shaft_orders: file.excitation.shaft_orders,
            unbalance_kg_m,
        },
        warnings,
    })
}

/// What later sections look names up in: materials, shafts and the file-node map.
struct Scope {
    ctx: Ctx,
    materials: BTreeMap<String, Material>,
    shafts: Vec<Shaft>,
    file_nodes: Vec<Vec<usize>>,
}

impl Scope {
    fn material(&self, path: &str, name: &str) -> Result<Material, ModelError> {
        lookup_material(&self.ctx, &self.materials, path, name)
    }

    fn shaft_index(&self, path: &str, name: &str) -> Result<usize, ModelError> {
        self.shafts
            .iter()
            .position(|s| s.name == name)
            .ok_or_else(|| {
                let known: Vec<&str> = self.shafts.iter().map(|s| s.name.as_str()).collect();
                self.ctx.invalid(
                    path,
                    format!("unknown shaft '{name}' (known: {})", known.join(", ")),
                )
            })
    }

    /// (shaft index, global node) of a file node reference.
    fn node(&self, path: &str, r: &NodeRef) -> Result<(usize, NodeId), ModelError> {
        let s = self.shaft_index(&format!("{path}.shaft"), &r.shaft)?;
        let map = &self.file_nodes[s];
        map.get(r.node).map(|&n| (s, NodeId(n))).ok_or_else(|| {
            self.ctx.invalid(
                format!("{path}.node"),
                format!(
                    "shaft '{}' has nodes 0..={}, not {}",
                    r.shaft,
                    map.len() - 1,
                    r.node
                ),
            )
        })
    }
}

fn lookup_material(
    ctx: &Ctx,
    materials: &BTreeMap<String, Material>,
    path: &str,
    name: &str,
) -> Result<Material, ModelError> {
    materials.get(name).copied().ok_or_else(|| {
        let known: Vec<&str> = materials.keys().map(String::as_str).collect();
        ctx.invalid(
            path,
            format!("unknown material '{name}' (known: {})", known.join(", ")),
        )
    })
}

/// Materials by name, each checked and completed (G from E and ν, or ν from E and G).
fn materials(ctx: &Ctx, file: &MachineFile) -> Result<BTreeMap<String, Material>, ModelError> {
    let mut materials = BTreeMap::new();
    for (name, m) in &file.materials {
        let p = format!("materials.{name}");
        let e = ctx.positive(format!("{p}.youngs_modulus_pa"), m.youngs_modulus_pa)?;
        let rho = ctx.positive(format!("{p}.density_kg_m3"), m.density_kg_m3)?;
        let mat = match (m.poisson_ratio, m.shear_modulus_pa) {
            (Some(nu), None) => {
                if !(nu > -1.0 && nu < 0.5) {
                    return Err(ctx.invalid(
                        format!("{p}.poisson_ratio"),
                        format!("must lie in (-1, 0.5), got {nu}"),
                    ));
                }
                Material::from_e_nu(e, nu, rho)
            }
            (None, Some(g)) => {
                let g = ctx.positive(format!("{p}.shear_modulus_pa"), g)?;
                Material {
                    youngs_modulus_pa: e,
                    shear_modulus_pa: g,
                    poisson_ratio: e / (2.0 * g) - 1.0,
                    density_kg_m3: rho,
                }
            }
            (Some(nu), Some(g)) => {
                let derived = Material::from_e_nu(e, nu, rho);
                if ((derived.shear_modulus_pa - g) / g).abs() > 0.01 {
                    return Err(ctx.invalid(
                        format!("{p}.shear_modulus_pa"),
                        format!(
                            "disagrees with E/(2(1+ν)) = {:.4e} by more than 1 %",
                            derived.shear_modulus_pa
                        ),
                    ));
                }
                Material {
                    shear_modulus_pa: g,
                    ..derived
                }
            }
            (None, None) => {
                return Err(ctx.invalid(&p, "give poisson_ratio or shear_modulus_pa"));
            }
        };
        materials.insert(name.clone(), mat);
    }
    Ok(materials)
}

/// Shafts, for each the global node of every file node, and the node count.
type NumberedShafts = (Vec<Shaft>, Vec<Vec<usize>>, usize);

/// Shafts with globally numbered nodes (one shaft after another), and for each shaft
/// the global node of every file node (element ends before subdivision).
fn shafts(
    ctx: &Ctx,
    file: &MachineFile,
    materials: &BTreeMap<String, Material>,
) -> Result<NumberedShafts, ModelError> {
    // Shafts and nodes.
    if file.shafts.is_empty() {
        return Err(ctx.invalid("shafts", "at least one shaft is needed"));
    }
    let mut shafts: Vec<Shaft> = Vec::new();
    let mut next_node = 0usize;
    for (si, s) in file.shafts.iter().enumerate() {
        let p = format!("shafts[{si}]");
        if s.name.trim().is_empty() {
            return Err(ctx.invalid(format!("{p}.name"), "must not be empty"));
        }
        if shafts.iter().any(|o| o.name == s.name) {
            return Err(ctx.invalid(
                format!("{p}.name"),
                format!("shaft '{}' is declared twice", s.name),
            ));
        }
        if s.elements.is_empty() {
            return Err(ctx.invalid(
                format!("{p}.elements"),
                "a shaft needs at least one element",
            ));
        }
        let shaft_material =
            lookup_material(ctx, materials, &format!("{p}.material"), &s.material)?;
        let first = next_node;
        let mut elements = Vec::new();
        let mut positions = vec![0.0];
        for (ei, e) in s.elements.iter().enumerate() {
            let ep = format!("{p}.elements[{ei}]");
            let length = ctx.positive(format!("{ep}.length_mm"), e.length_mm)? * 1e-3;
            if e.subdivide == 0 || e.subdivide > 1000 {
                return Err(ctx.invalid(format!("{ep}.subdivide"), "must be between 1 and 1000"));
            }
            // This element's nodes and the shaft's last one.
            if next_node + e.subdivide + 1 > MAX_NODES {
                return Err(ctx.invalid(
                    format!("{ep}.subdivide"),
                    format!("the model would have more than {MAX_NODES} nodes"),
                ));
            }
            let mat = match &e.material {
                Some(m) => lookup_material(ctx, materials, &format!("{ep}.material"), m)?,
                None => shaft_material,
            };
            let element = ShaftElement {
                left: NodeId(next_node),
                length_m: length,
                layers: element_layers(ctx, materials, &ep, &s.name, ei, e, mat)?,
            };
            for piece in element.split(e.subdivide, NodeId(next_node)) {
                positions.push(positions.last().copied().unwrap_or(0.0) + piece.length_m);
                elements.push(piece);
                next_node += 1;
            }
        }
        next_node += 1;
        shafts.push(Shaft {
            name: s.name.clone(),
            speed_ratio: f64::NAN,
            first_node: NodeId(first),
            elements,
            node_positions_m: positions,
            file_nodes: Vec::new(),
        });
    }
    // Nodes of the file are the element boundaries before subdivision; map them.
    let file_nodes: Vec<Vec<usize>> = file
        .shafts
        .iter()
        .zip(&shafts)
        .map(|(s, shaft)| {
            let mut map = vec![shaft.first_node.0];
            let mut n = shaft.first_node.0;
            for e in &s.elements {
                n += e.subdivide;
                map.push(n);
            }
            map
        })
        .collect();
    for (shaft, map) in shafts.iter_mut().zip(&file_nodes) {
        shaft.file_nodes = map.iter().map(|&n| NodeId(n)).collect();
    }
    Ok((shafts, file_nodes, next_node))
}

/// Diameters of one annulus as the file gives them (mm), for [`annulus`].
struct AnnulusFile {
    outer: f64,
    inner: f64,
    outer_end: Option<f64>,
    inner_end: Option<f64>,
}

/// One annulus checked and converted to SI: positive outer and non-negative inner
/// diameters at both ends, inner below outer at each end.
fn annulus(
    ctx: &Ctx,
    path: &str,
    d: &AnnulusFile,
    material: Material,
    adds_stiffness: bool,
) -> Result<Annulus, ModelError> {
    let od = ctx.positive(format!("{path}.outer_diameter_mm"), d.outer)?;
    let id = ctx.non_negative(format!("{path}.inner_diameter_mm"), d.inner)?;
    let od_end = match d.outer_end {
        Some(v) => ctx.positive(format!("{path}.outer_diameter_end_mm"), v)?,
        None => od,
    };
    let id_end = match d.inner_end {
        Some(v) => ctx.non_negative(format!("{path}.inner_diameter_end_mm"), v)?,
        None => id,
    };
    if id >= od {
        return Err(ctx.invalid(
            format!("{path}.inner_diameter_mm"),
            format!("must be smaller than outer_diameter_mm ({id} ≥ {od})"),
        ));
    }
    if id_end >= od_end {
        // Blame the end value the file gave (the other one defaults to the left end).
        let (field, why) = if d.inner_end.is_some() {
            (
                "inner_diameter_end_mm",
                format!("must be smaller than the outer diameter at the right end ({id_end} ≥ {od_end})"),
            )
        } else {
            (
                "outer_diameter_end_mm",
                format!(
                    "must be larger than the inner diameter at the right end ({od_end} ≤ {id_end})"
                ),
            )
        };
        return Err(ctx.invalid(format!("{path}.{field}"), why));
    }
    Ok(Annulus {
        outer_diameter_m: [od * 1e-3, od_end * 1e-3],
        inner_diameter_m: [id * 1e-3, id_end * 1e-3],
        material,
        adds_stiffness,
    })
}

/// The annuli of one file element: its own section (material `mat`, always adding
/// stiffness), then its `layers`; checked not to overlap radially at either end
/// (diameters are linear along the element, so no overlap at the ends means none
/// in between).
fn element_layers(
    ctx: &Ctx,
    materials: &BTreeMap<String, Material>,
    ep: &str,
    shaft: &str,
    ei: usize,
    e: &ElementFile,
    mat: Material,
) -> Result<Vec<Annulus>, ModelError> {
    let own = AnnulusFile {
        outer: e.outer_diameter_mm,
        inner: e.inner_diameter_mm,
        outer_end: e.outer_diameter_end_mm,
        inner_end: e.inner_diameter_end_mm,
    };
    let mut out = vec![annulus(ctx, ep, &own, mat, true)?];
    for (li, l) in e.layers.iter().enumerate() {
        let lp = format!("{ep}.layers[{li}]");
        let lmat = match &l.material {
            Some(m) => lookup_material(ctx, materials, &format!("{lp}.material"), m)?,
            None => mat,
        };
        let d = AnnulusFile {
            outer: l.outer_diameter_mm,
            inner: l.inner_diameter_mm,
            outer_end: l.outer_diameter_end_mm,
            inner_end: l.inner_diameter_end_mm,
        };
        out.push(annulus(ctx, &lp, &d, lmat, l.adds_stiffness)?);
    }
    // Radially ordered at the left end; each must end (outer) where or before the next
    // begins (inner), at both ends.
    let mut order: Vec<usize> = (0..out.len()).collect();
    order.sort_by(|&a, &b| out[a].inner_diameter_m[0].total_cmp(&out[b].inner_diameter_m[0]));
    let name = |k: usize| {
        if k == 0 {
            "the element's own section".to_string()
        } else {
            format!("layer {}", k - 1)
        }
    };
    for w in order.windows(2) {
        let (a, b) = (w[0], w[1]);
        for (end, suffix, at) in [(0, "", "left"), (1, "_end", "right")] {
            let (outer_a, inner_b) = (out[a].outer_diameter_m[end], out[b].inner_diameter_m[end]);
            if outer_a > inner_b {
                // Blame a layer, never the element's own section: the later one in the file.
                let (path, field) = if b > a {
                    (
                        format!("{ep}.layers[{}]", b - 1),
                        format!("inner_diameter{suffix}_mm"),
                    )
                } else {
                    (
                        format!("{ep}.layers[{}]", a - 1),
                        format!("outer_diameter{suffix}_mm"),
                    )
                };
                return Err(ctx.invalid(
                    format!("{path}.{field}"),
                    format!(
                        "{} and {} of shaft '{shaft}' element {ei} overlap radially at the {at} end \
                         (outer diameter {} mm > inner diameter {} mm)",
                        name(a),
                        name(b),
                        mm(outer_a),
                        mm(inner_b)
                    ),
                ));
            }
        }
    }
    Ok(out)
}

/// Metres as millimetres for a message, without float noise (0.04 → "40").
fn mm(v: f64) -> String {
    let s = format!("{:.6}", v * 1e3);
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Rigid bodies declared as disks.
fn disks(sc: &Scope, file: &MachineFile) -> Result<Vec<RigidBody>, ModelError> {
    let ctx = &sc.ctx;
    // Rigid bodies.
    let mut rigid_bodies = Vec::new();
    for (i, d) in file.disks.iter().enumerate() {
        let p = format!("disks[{i}]");
        let (shaft, at) = sc.node(&format!("{p}.at"), &d.at)?;
        let body = match (d.mass_kg, d.diametral_inertia_kg_m2, d.polar_inertia_kg_m2) {
            (Some(m), Some(jd), Some(jp)) => RigidBody {
                name: d.name.clone(),
                node: at,
                shaft,
                mass_kg: ctx.positive(format!("{p}.mass_kg"), m)?,
                diametral_inertia_kg_m2: ctx
                    .non_negative(format!("{p}.diametral_inertia_kg_m2"), jd)?,
                polar_inertia_kg_m2: ctx.non_negative(format!("{p}.polar_inertia_kg_m2"), jp)?,
            },
            (None, None, None) => {
                let need = |v: Option<f64>, f: &str| {
                    v.ok_or_else(|| {
                        ctx.invalid(
                            format!("{p}.{f}"),
                            "give mass_kg and both inertias, or the ring geometry",
                        )
                    })
                };
                let w =
                    ctx.positive(format!("{p}.width_mm"), need(d.width_mm, "width_mm")?)? * 1e-3;
                let od = ctx.positive(
                    format!("{p}.outer_diameter_mm"),
                    need(d.outer_diameter_mm, "outer_diameter_mm")?,
                )? * 1e-3;
                let id = ctx.non_negative(
                    format!("{p}.inner_diameter_mm"),
                    d.inner_diameter_mm.unwrap_or(0.0),
                )? * 1e-3;
                if id >= od {
                    return Err(ctx.invalid(
                        format!("{p}.inner_diameter_mm"),
                        "must be smaller than outer_diameter_mm",
                    ));
                }
                let mat_name = d
                    .material
                    .clone()
                    .unwrap_or_else(|| file.shafts[shaft].material.clone());
                let mat = sc.material(&format!("{p}.material"), &mat_name)?;
                ring_body(&d.name, at, shaft, w, od, id, mat.density_kg_m3)
            }
            _ => {
                return Err(ctx.invalid(&p, "give all of mass_kg, diametral_inertia_kg_m2, polar_inertia_kg_m2, or none of them (then the ring geometry)"));
            }
        };
        rigid_bodies.push(body);
    }

    Ok(rigid_bodies)
}

/// Bearings: constant coefficients or a speed table, each optionally with added mass
/// and on a pedestal. Negative direct stiffness is accepted with a warning in
/// `warnings` (the assembly checks that K stays positive semi-definite).
fn bearings(
    sc: &Scope,
    file: &MachineFile,
    warnings: &mut Vec<String>,
) -> Result<Vec<Bearing>, ModelError> {
    let ctx = &sc.ctx;
    let mut bearings = Vec::new();
    let mut pedestals = 0usize;
    for (i, b) in file.bearings.iter().enumerate() {
        let p = format!("bearings[{i}]");
        let (shaft, at) = sc.node(&format!("{p}.at"), &b.at)?;
        let mut table = Vec::new();
        match (&b.stiffness, &b.speed_table) {
            (Some(k), None) => {
                table.push(bearing_point(
                    ctx,
                    &p,
                    0.0,
                    k,
                    b.damping.as_ref(),
                    b.mass.as_ref(),
                    warnings,
                )?);
            }
            (None, Some(rows)) => {
                if rows.is_empty() {
                    return Err(
                        ctx.invalid(format!("{p}.speed_table"), "must have at least one row")
                    );
                }
                for (field, given) in [("damping", b.damping.is_some()), ("mass", b.mass.is_some())]
                {
                    if given {
                        return Err(ctx.invalid(
                            format!("{p}.{field}"),
                            format!("with speed_table, give {field} in each row"),
                        ));
                    }
                }
                for (ri, row) in rows.iter().enumerate() {
                    let rp = format!("{p}.speed_table[{ri}]");
                    let speed = ctx.non_negative(format!("{rp}.speed_rpm"), row.speed_rpm)?;
                    if let Some(last) = table.last() {
                        let last: &BearingPoint = last;
                        if speed <= last.speed_rpm {
                            return Err(ctx.invalid(
                                format!("{rp}.speed_rpm"),
                                "speeds must increase down the table",
                            ));
                        }
                    }
                    table.push(bearing_point(
                        ctx,
                        &rp,
                        speed,
                        &row.stiffness,
                        row.damping.as_ref(),
                        row.mass.as_ref(),
                        warnings,
                    )?);
                }
            }
            (Some(_), Some(_)) => {
                return Err(ctx.invalid(&p, "give stiffness or speed_table, not both"))
            }
            (None, None) => return Err(ctx.invalid(&p, "give stiffness (constant) or speed_table")),
        }
        let pedestal = match &b.pedestal {
            Some(f) => {
                let ped = pedestal(ctx, &format!("{p}.pedestal"), f, pedestals)?;
                pedestals += 1;
                Some(ped)
            }
            None => None,
        };
        bearings.push(Bearing {
            name: b.name.clone(),
            node: at,
            shaft,
            table,
            pedestal,
        });
    }

    Ok(bearings)
}

/// One row of bearing coefficients at path `p` (the bearing, or its speed-table row).
fn bearing_point(
    ctx: &Ctx,
    p: &str,
    speed_rpm: f64,
    stiffness: &CoefficientsFile,
    damping: Option<&CoefficientsFile>,
    mass: Option<&CoefficientsFile>,
    warnings: &mut Vec<String>,
) -> Result<BearingPoint, ModelError> {
    let kp = format!("{p}.stiffness");
    let stiffness = coefficients(ctx, &kp, stiffness, None)?;
    for d in (0..5).filter(|&d| stiffness[d][d] < 0.0) {
        warnings.push(format!(
            "{kp}.{name}_{name}: negative direct stiffness {:.4e} (a seal?); accepted while the assembled stiffness at standstill and rated load stays positive semi-definite",
            stiffness[d][d],
            name = DOF_NAMES[d]
        ));
    }
    let damping = match damping {
        Some(c) => {
            let cp = format!("{p}.damping");
            non_negative_diagonal(ctx, &cp, coefficients(ctx, &cp, c, Some(&stiffness))?)?
        }
        None => [[0.0; 6]; 6],
    };
    let mass = match mass {
        Some(m) => {
            let mp = format!("{p}.mass");
            non_negative_diagonal(ctx, &mp, coefficients(ctx, &mp, m, None)?)?
        }
        None => [[0.0; 6]; 6],
    };
    Ok(BearingPoint {
        speed_rpm,
        stiffness,
        damping,
        mass,
    })
}

/// A bearing's pedestal at path `p`: positive mass, stiffness and damping on x and y
/// only; `index` is its place among the model's pedestals.
fn pedestal(ctx: &Ctx, p: &str, f: &PedestalFile, index: usize) -> Result<Pedestal, ModelError> {
    let mass_kg = ctx.positive(format!("{p}.mass_kg"), f.mass_kg)?;
    let lateral = |path: &str, c: &Coefficients| -> Result<LateralCoefficients, ModelError> {
        let c = non_negative_diagonal(ctx, path, *c)?;
        let outside = (0..6).any(|r| (0..6).any(|col| (r >= 2 || col >= 2) && c[r][col] != 0.0));
        if outside {
            return Err(ctx.invalid(
                path,
                "a pedestal moves in x and y only: give x_x, x_y, y_x, y_y",
            ));
        }
        Ok([[c[0][0], c[0][1]], [c[1][0], c[1][1]]])
    };
    let kp = format!("{p}.stiffness");
    let k6 = coefficients(ctx, &kp, &f.stiffness, None)?;
    let stiffness = lateral(&kp, &k6)?;
    if stiffness[0][0] <= 0.0 || stiffness[1][1] <= 0.0 {
        return Err(ctx.invalid(
            &kp,
            "x_x and y_y must be positive: a pedestal free to move would take the rotor with it",
        ));
    }
    let damping = match &f.damping {
        Some(c) => {
            let cp = format!("{p}.damping");
            lateral(&cp, &coefficients(ctx, &cp, c, Some(&k6))?)?
        }
        None => [[0.0; 2]; 2],
    };
    Ok(Pedestal {
        mass_kg,
        stiffness,
        damping,
        index,
    })
}

/// `c` when its diagonal has no negative entry, else an error at `path`.
fn non_negative_diagonal(
    ctx: &Ctx,
    path: &str,
    c: Coefficients,
) -> Result<Coefficients, ModelError> {
    match (0..5).find(|&i| c[i][i] < 0.0) {
        Some(i) => Err(ctx.invalid(
            path,
            format!("diagonal entry {0}_{0} is negative", DOF_NAMES[i]),
        )),
        None => Ok(c),
    }
}

/// Gear sets expanded into helices (two of opposite hand for double helical), and the
/// gear bodies derived from their geometry, appended to `rigid_bodies`.
fn gear_sets(
    sc: &Scope,
    file: &MachineFile,
    rigid_bodies: &mut Vec<RigidBody>,
    warnings: &mut Vec<String>,
) -> Result<(Vec<HelixMesh>, Vec<GearSet>), ModelError> {
    let mut meshes = Vec::new();
    let mut gear_sets = Vec::new();
    for (gi, g) in file.gear_sets.iter().enumerate() {
        let p = format!("gear_sets[{gi}]");
        let set = GearSetValues::check(sc, &p, g, &gear_sets)?;
        let mut helix_ids = Vec::new();
        for h in 0..set.helices {
            let mesh = helix_mesh(sc, &p, g, gi, &set, h)?;
            let nodes = [mesh.node_a, mesh.node_b];
            helix_ids.push(meshes.len());
            meshes.push(mesh);
            rigid_bodies.extend(gear_bodies(sc, file, &p, g, &set, h, nodes)?);
        }
        let ratio = set.geometry.speed_ratio_b_over_a();
        let by_teeth = -f64::from(g.gear_a.teeth) / f64::from(g.gear_b.teeth);
        if ((ratio - by_teeth) / by_teeth).abs() > SPEED_RATIO_AGREEMENT {
            warnings.push(format!(
                "{p}: the base radii give shaft '{}' {ratio:.6} × the speed of shaft '{}', the teeth {by_teeth:.6}; the speed ratio follows the base radii, the mesh frequency gear_a's teeth",
                g.gear_b.shaft, g.gear_a.shaft
            ));
        }
        let transmission_error_given_m = match &g.transmission_error_um {
            None => Vec::new(),
            Some(list) => list
                .iter()
                .enumerate()
                .map(|(i, &a)| {
                    sc.ctx
                        .non_negative(format!("{p}.transmission_error_um[{i}]"), a)
                        .map(|a| a * 1e-6)
                })
                .collect::<Result<_, _>>()?,
        };
        gear_sets.push(GearSet {
            transmission_error_given_m,
            name: g.name.clone(),
            shaft_a: set.shaft_a,
            shaft_b: set.shaft_b,
            teeth_a: g.gear_a.teeth,
            teeth_b: g.gear_b.teeth,
            speed_ratio_b_over_a: ratio,
            helices: helix_ids,
        });
    }

    Ok((meshes, gear_sets))
}

/// The checked values of one gear set that each of its helices shares, SI units.
struct GearSetValues {
    shaft_a: usize,
    shaft_b: usize,
    helices: usize,
    geometry: GearGeometry,
    /// Hand of gear a's first helix: +1 right, −1 left, 0 spur.
    hand_sign: f64,
    drive_sign: f64,
    stiffness: MeshStiffness,
    damping: Option<MeshDamping>,
    variation_peak_to_peak: f64,
    helix_stagger_fraction: f64,
    backlash_m: f64,
}

impl GearSetValues {
    /// Checks gear set `g` (at path `p`) against the sets declared before it. The
    /// checks run in file order so the first error reported is the first a reader
    /// meets.
    fn check(
        sc: &Scope,
        p: &str,
        g: &GearSetFile,
        declared: &[GearSet],
    ) -> Result<GearSetValues, ModelError> {
        let ctx = &sc.ctx;
        let (shaft_a, shaft_b) = gear_set_shafts(sc, p, g, declared)?;
        let helices = match g.kind {
            GearSetKind::Spur | GearSetKind::Helical => 1,
            GearSetKind::DoubleHelical => 2,
        };
        check_gears(ctx, p, g, helices)?;
        let (geometry, hand_sign) = gear_geometry(ctx, p, g)?;
        let stiffness = mesh_stiffness(ctx, p, &g.stiffness, &geometry)?;
        let damping = mesh_damping(ctx, p, g.damping.as_ref())?;
        let (variation_peak_to_peak, helix_stagger_fraction) =
            mesh_variation(ctx, p, g.variation.as_ref())?;
        let backlash_m = ctx.non_negative(format!("{p}.backlash_um"), g.backlash_um)? * 1e-6;
        let drive_sign = match g.drive {
            DriveFile::APositive => 1.0,
            DriveFile::ANegative => -1.0,
        };
        Ok(GearSetValues {
            shaft_a,
            shaft_b,
            helices,
            geometry,
            hand_sign,
            drive_sign,
            stiffness,
            damping,
            variation_peak_to_peak,
            helix_stagger_fraction,
            backlash_m,
        })
    }
}

/// The shafts of gear a and gear b, once the set's name is new and they differ.
fn gear_set_shafts(
    sc: &Scope,
    p: &str,
    g: &GearSetFile,
    declared: &[GearSet],
) -> Result<(usize, usize), ModelError> {
    let ctx = &sc.ctx;
    if declared.iter().any(|o| o.name == g.name) {
        return Err(ctx.invalid(
            format!("{p}.name"),
            format!("gear set '{}' is declared twice", g.name),
        ));
    }
    let shaft_a = sc.shaft_index(&format!("{p}.gear_a.shaft"), &g.gear_a.shaft)?;
    let shaft_b = sc.shaft_index(&format!("{p}.gear_b.shaft"), &g.gear_b.shaft)?;
    if shaft_a == shaft_b {
        return Err(ctx.invalid(
            p,
            format!(
                "gear_a and gear_b are both on shaft '{}': a mesh joins two shafts",
                g.gear_a.shaft
            ),
        ));
    }
    Ok((shaft_a, shaft_b))
}

/// Checks each gear's node count, teeth and profile shift, and that a double-helical
/// gear's helices sit apart.
fn check_gears(ctx: &Ctx, p: &str, g: &GearSetFile, helices: usize) -> Result<(), ModelError> {
    for (gear, name) in [(&g.gear_a, "gear_a"), (&g.gear_b, "gear_b")] {
        if gear.nodes.len() != helices {
            return Err(ctx.invalid(
                format!("{p}.{name}.nodes"),
                format!(
                    "a {:?} set needs {helices} node(s) per gear, got {}",
                    g.kind,
                    gear.nodes.len()
                ),
            ));
        }
        if gear.teeth < 5 {
            return Err(ctx.invalid(
                format!("{p}.{name}.teeth"),
                format!("must be at least 5, got {}", gear.teeth),
            ));
        }
        if !gear.profile_shift.is_finite() || gear.profile_shift.abs() > 1.5 {
            return Err(ctx.invalid(
                format!("{p}.{name}.profile_shift"),
                "must be a finite number in [-1.5, 1.5]",
            ));
        }
    }
    if helices == 2
        && (g.gear_a.nodes[0] == g.gear_a.nodes[1] || g.gear_b.nodes[0] == g.gear_b.nodes[1])
    {
        return Err(ctx.invalid(
            p,
            "the two helices of a double-helical gear must sit at two different nodes",
        ));
    }
    Ok(())
}

/// The tooth geometry of one helix and the hand sign of gear a's first helix.
fn gear_geometry(ctx: &Ctx, p: &str, g: &GearSetFile) -> Result<(GearGeometry, f64), ModelError> {
    let module_m = ctx.positive(format!("{p}.normal_module_mm"), g.normal_module_mm)? * 1e-3;
    let alpha = g.normal_pressure_angle_deg;
    if !(alpha > 5.0 && alpha < 45.0) {
        return Err(ctx.invalid(
            format!("{p}.normal_pressure_angle_deg"),
            format!("must lie in (5, 45), got {alpha}"),
        ));
    }
    let beta = g.helix_angle_deg;
    check_helix_angle(ctx, p, g.kind, beta)?;
    let hand_sign = helix_hand_sign(ctx, p, g)?;
    let face_m = ctx.positive(format!("{p}.face_width_mm"), g.face_width_mm)? * 1e-3;
    let geometry = GearGeometry {
        teeth_a: g.gear_a.teeth,
        teeth_b: g.gear_b.teeth,
        normal_module_m: module_m,
        normal_pressure_angle_rad: alpha.to_radians(),
        helix_angle_rad: beta.to_radians(),
        face_width_m: face_m,
        profile_shift_a: g.gear_a.profile_shift,
        profile_shift_b: g.gear_b.profile_shift,
        base_radius_override_a_m: base_radius(ctx, &format!("{p}.gear_a"), &g.gear_a)?,
        base_radius_override_b_m: base_radius(ctx, &format!("{p}.gear_b"), &g.gear_b)?,
    };
    Ok((geometry, hand_sign))
}

/// A gear's given base radius (from `base_diameter_mm`), m.
fn base_radius(ctx: &Ctx, p: &str, gear: &GearFile) -> Result<Option<f64>, ModelError> {
    gear.base_diameter_mm
        .map(|d| Ok(ctx.positive(format!("{p}.base_diameter_mm"), d)? * 0.5e-3))
        .transpose()
}

/// A spur set has no helix angle; a helical one needs one in (0°, 60°).
fn check_helix_angle(
    ctx: &Ctx,
    p: &str,
    kind: GearSetKind,
    beta_deg: f64,
) -> Result<(), ModelError> {
    match kind {
        GearSetKind::Spur if beta_deg != 0.0 => Err(ctx.invalid(
            format!("{p}.helix_angle_deg"),
            "a spur set has helix angle 0",
        )),
        GearSetKind::Helical | GearSetKind::DoubleHelical
            if !(beta_deg > 0.0 && beta_deg < 60.0) =>
        {
            Err(ctx.invalid(
                format!("{p}.helix_angle_deg"),
                format!("must lie in (0, 60) for a helical set, got {beta_deg}"),
            ))
        }
        _ => Ok(()),
    }
}

/// +1 for a right-hand, −1 for a left-hand first helix of gear a, 0 for spur.
fn helix_hand_sign(ctx: &Ctx, p: &str, g: &GearSetFile) -> Result<f64, ModelError> {
    match (g.kind, g.hand_a) {
        (GearSetKind::Spur, _) => Ok(0.0),
        (_, Some(Hand::Right)) => Ok(1.0),
        (_, Some(Hand::Left)) => Ok(-1.0),
        (_, None) => Err(ctx.invalid(
            format!("{p}.hand_a"),
            "a helical set needs hand_a: right or left",
        )),
    }
}

/// The mesh damping given, as a ratio below 1 or a coefficient.
fn mesh_damping(
    ctx: &Ctx,
    p: &str,
    damping: Option<&MeshDampingFile>,
) -> Result<Option<MeshDamping>, ModelError> {
    Ok(match damping {
        None => None,
        Some(MeshDampingFile::Ratio { ratio }) => {
            let r = ctx.non_negative(format!("{p}.damping.ratio"), *ratio)?;
            if r >= 1.0 {
                return Err(ctx.invalid(format!("{p}.damping.ratio"), "must be below 1"));
            }
            Some(MeshDamping::Ratio(r))
        }
        Some(MeshDampingFile::Coefficient {
            coefficient_n_s_per_m,
        }) => Some(MeshDamping::Coefficient(ctx.non_negative(
            format!("{p}.damping.coefficient_n_s_per_m"),
            *coefficient_n_s_per_m,
        )?)),
    })
}

/// The mesh stiffness variation: (peak-to-peak fraction, helix stagger fraction),
/// zero when none is given.
fn mesh_variation(
    ctx: &Ctx,
    p: &str,
    variation: Option<&MeshVariationFile>,
) -> Result<(f64, f64), ModelError> {
    let Some(v) = variation else {
        return Ok((0.0, 0.0));
    };
    let f = ctx.non_negative(
        format!("{p}.variation.peak_to_peak_fraction"),
        v.peak_to_peak_fraction,
    )?;
    if f >= 2.0 {
        return Err(ctx.invalid(
            format!("{p}.variation.peak_to_peak_fraction"),
            "must be below 2 (k_min must stay positive)",
        ));
    }
    let s = v.helix_stagger_fraction;
    if !(0.0..1.0).contains(&s) {
        return Err(ctx.invalid(
            format!("{p}.variation.helix_stagger_fraction"),
            "must lie in [0, 1)",
        ));
    }
    Ok((f, s))
}

/// Helix `h` of gear set `gi` (`g`, at path `p`) between its two gear nodes.
fn helix_mesh(
    sc: &Scope,
    p: &str,
    g: &GearSetFile,
    gi: usize,
    set: &GearSetValues,
    h: usize,
) -> Result<HelixMesh, ModelError> {
    let (_, na) = sc.node(
        &format!("{p}.gear_a.nodes[{h}]"),
        &NodeRef {
            shaft: g.gear_a.shaft.clone(),
            node: g.gear_a.nodes[h],
        },
    )?;
    let (_, nb) = sc.node(
        &format!("{p}.gear_b.nodes[{h}]"),
        &NodeRef {
            shaft: g.gear_b.shaft.clone(),
            node: g.gear_b.nodes[h],
        },
    )?;
    let name = if set.helices == 1 {
        g.name.clone()
    } else {
        format!("{}.{}", g.name, h + 1)
    };
    let hand = set.hand_sign;
    Ok(HelixMesh {
        name,
        gear_set: gi,
        node_a: na,
        node_b: nb,
        geometry: set.geometry,
        // The second helix of a double-helical set has the opposite hand.
        hand_sign: if h == 0 { hand } else { -hand },
        drive_sign: set.drive_sign,
        center_line_angle_rad: sc
            .ctx
            .finite(
                format!("{p}.center_line_angle_deg"),
                g.center_line_angle_deg,
            )?
            .to_radians(),
        stiffness: set.stiffness.clone(),
        damping: set.damping,
        variation_peak_to_peak: set.variation_peak_to_peak,
        variation_phase: if h == 0 {
            0.0
        } else {
            set.helix_stagger_fraction
        },
        backlash_m: set.backlash_m,
    })
}

/// The gear bodies of helix `h` (a ring of the face width at each gear that gives a
/// bore), gear a's first; `nodes` are the helix's nodes on gear a and gear b.
fn gear_bodies(
    sc: &Scope,
    file: &MachineFile,
    p: &str,
    g: &GearSetFile,
    set: &GearSetValues,
    h: usize,
    nodes: [NodeId; 2],
) -> Result<Vec<RigidBody>, ModelError> {
    let ctx = &sc.ctx;
    let geometry = &set.geometry;
    let face = geometry.face_width_m;
    let mut bodies = Vec::new();
    for (gear, shaft, nd, rp) in [
        (
            &g.gear_a,
            set.shaft_a,
            nodes[0],
            geometry.pitch_radius_a_m(),
        ),
        (
            &g.gear_b,
            set.shaft_b,
            nodes[1],
            geometry.pitch_radius_b_m(),
        ),
    ] {
        if let Some(bore) = gear.body_bore_diameter_mm {
            let bore = ctx.non_negative(format!("{p}.body_bore_diameter_mm"), bore)? * 1e-3;
            if bore >= 2.0 * rp {
                return Err(ctx.invalid(
                    format!("{p}.body_bore_diameter_mm"),
                    "must be smaller than the pitch diameter",
                ));
            }
            let rho = sc.material("", &file.shafts[shaft].material)?.density_kg_m3;
            let label = format!("{} helix {} on {}", g.name, h + 1, file.shafts[shaft].name);
            bodies.push(ring_body(&label, nd, shaft, face, 2.0 * rp, bore, rho));
        }
    }
    Ok(bodies)
}

/// The load law of one gear set's mean mesh stiffness.
fn mesh_stiffness(
    ctx: &Ctx,
    p: &str,
    stiffness: &MeshStiffnessFile,
    geometry: &GearGeometry,
) -> Result<MeshStiffness, ModelError> {
    Ok(match stiffness {
        MeshStiffnessFile::Constant { stiffness_n_per_m } => {
            MeshStiffness::Constant(ctx.positive(
                format!("{p}.stiffness.stiffness_n_per_m"),
                *stiffness_n_per_m,
            )?)
        }
        MeshStiffnessFile::Iso6336 {
            dedendum_factor,
            transverse_contact_ratio,
            application_factor,
            blank_factor,
            min_line_load_n_per_mm,
        } => {
            let sp = format!("{p}.stiffness");
            let d = Iso6336Options::default();
            let opts = Iso6336Options {
                dedendum_factor: ctx.positive(
                    format!("{sp}.dedendum_factor"),
                    dedendum_factor.unwrap_or(d.dedendum_factor),
                )?,
                transverse_contact_ratio: match transverse_contact_ratio {
                    Some(e) => Some(ctx.positive(format!("{sp}.transverse_contact_ratio"), *e)?),
                    None => None,
                },
                application_factor: ctx.positive(
                    format!("{sp}.application_factor"),
                    application_factor.unwrap_or(d.application_factor),
                )?,
                blank_factor: ctx.positive(
                    format!("{sp}.blank_factor"),
                    blank_factor.unwrap_or(d.blank_factor),
                )?,
                min_line_load_n_per_mm: ctx.positive(
                    format!("{sp}.min_line_load_n_per_mm"),
                    min_line_load_n_per_mm.unwrap_or(d.min_line_load_n_per_mm),
                )?,
            };
            let eps = opts
                .transverse_contact_ratio
                .unwrap_or_else(|| geometry.transverse_contact_ratio());
            if !(eps.is_finite() && eps > 1.0) {
                return Err(ctx.invalid(
                    &sp,
                    format!("the transverse contact ratio of this geometry is {eps:.3}; it must exceed 1 (check module, teeth, profile shifts)"),
                ));
            }
            MeshStiffness::Iso6336(Iso6336Stiffness::new(geometry, &opts))
        }
        MeshStiffnessFile::Table { points } => {
            let sp = format!("{p}.stiffness.points");
            if points.is_empty() {
                return Err(ctx.invalid(&sp, "must have at least one point"));
            }
            let mut out: Vec<(f64, f64)> = Vec::new();
            for (i, pt) in points.iter().enumerate() {
                let load = ctx.finite(format!("{sp}[{i}].load_nm"), pt.load_nm)?;
                let k =
                    ctx.positive(format!("{sp}[{i}].stiffness_n_per_m"), pt.stiffness_n_per_m)?;
                if let Some(&(last, _)) = out.last() {
                    if load <= last {
                        return Err(ctx.invalid(
                            format!("{sp}[{i}].load_nm"),
                            "loads must increase down the table",
                        ));
                    }
                }
                out.push((load, k));
            }
            MeshStiffness::Table(out)
        }
    })
}

/// The reference shaft and every shaft's signed speed ratio, breadth-first through the
/// meshes; given ratios must agree with the gear train.
fn speed_ratios(
    sc: &Scope,
    file: &MachineFile,
    gear_sets: &[GearSet],
) -> Result<(usize, Vec<f64>), ModelError> {
    let ctx = &sc.ctx;
    let shafts = &sc.shafts;
    // Speed ratios: breadth-first from the reference shaft through the meshes.
    let reference = sc.shaft_index("reference_shaft", &file.reference_shaft)?;
    let mut ratio: Vec<Option<f64>> = file.shafts.iter().map(|s| s.speed_ratio).collect();
    for (si, r) in ratio.iter().enumerate() {
        if let Some(r) = r {
            if !r.is_finite() || *r == 0.0 {
                return Err(ctx.invalid(
                    format!("shafts[{si}].speed_ratio"),
                    "must be a finite non-zero number",
                ));
            }
        }
    }
    match ratio[reference] {
        None => ratio[reference] = Some(1.0),
        Some(r) if (r - 1.0).abs() > 1e-12 => {
            return Err(ctx.invalid(
                format!("shafts[{reference}].speed_ratio"),
                "the reference shaft's speed ratio is 1 by definition",
            ));
        }
        _ => {}
    }
    let mut derived = vec![false; shafts.len()];
    derived[reference] = true;
    let mut changed = true;
    while changed {
        changed = false;
        for (gi, gs) in gear_sets.iter().enumerate() {
            // External mesh: the driven shaft turns the other way, r_b,a Ω_a = −r_b,b Ω_b
            // (z_a Ω_a = −z_b Ω_b with one module).
            let pairs = [
                (gs.shaft_a, gs.shaft_b, gs.speed_ratio_b_over_a),
                (gs.shaft_b, gs.shaft_a, 1.0 / gs.speed_ratio_b_over_a),
            ];
            for (from, to, factor) in pairs {
                if !derived[from] {
                    continue;
                }
                let Some(rf) = ratio[from] else { continue };
                let implied = rf * factor;
                if derived[to] {
                    if let Some(rt) = ratio[to] {
                        if ((rt - implied) / implied).abs() > SPEED_RATIO_AGREEMENT {
                            return Err(ctx.invalid(
                                format!("gear_sets[{gi}]"),
                                format!(
                                    "the gear train (base radii of this set) gives shaft '{}' a speed ratio of {implied:.6}, but another path through the gears already gives {rt:.6}",
                                    shafts[to].name
                                ),
                            ));
                        }
                    }
                } else {
                    if let Some(given) = ratio[to] {
                        if ((given - implied) / implied).abs() > SPEED_RATIO_AGREEMENT {
                            return Err(ctx.invalid(
                                format!("shafts[{to}].speed_ratio"),
                                format!("the gear train gives {implied:.6} (gear_sets[{gi}]: the base radii's ratio, the teeth's unless base_diameter_mm is given), the file says {given}"),
                            ));
                        }
                    }
                    ratio[to] = Some(implied);
                    derived[to] = true;
                    changed = true;
                }
            }
        }
    }
    let mut out = Vec::with_capacity(shafts.len());
    for (si, shaft) in shafts.iter().enumerate() {
        out.push(ratio[si].ok_or_else(|| {
            ctx.invalid(
                format!("shafts[{si}].speed_ratio"),
                format!("shaft '{}' is not connected to the reference shaft by gears; give its speed_ratio", shaft.name),
            )
        })?);
    }

    Ok((reference, out))
}

/// The residual unbalance per shaft the machine file gives, kg·m (1 g·mm = 1e-6 kg·m).
fn unbalances(sc: &Scope, file: &MachineFile) -> Result<Vec<Option<f64>>, ModelError> {
    let mut out = vec![None; sc.shafts.len()];
    for (name, &g_mm) in &file.excitation.unbalance_g_mm {
        let path = format!("excitation.unbalance_g_mm.{name}");
        let shaft = sc.shaft_index(&path, name)?;
        out[shaft] = Some(sc.ctx.non_negative(path, g_mm)? * 1e-6);
    }
    Ok(out)
}

/// Operating envelope and excitation orders.
fn operating(ctx: &Ctx, file: &MachineFile) -> Result<OperatingEnvelope, ModelError> {
    // Operating envelope.
    let o = &file.operating;
    let min = ctx.non_negative("operating.min_speed_rpm", o.min_speed_rpm)?;
    let mcs = ctx.positive(
        "operating.max_continuous_speed_rpm",
        o.max_continuous_speed_rpm,
    )?;
    let trip = ctx.positive("operating.trip_speed_rpm", o.trip_speed_rpm)?;
    if min > mcs {
        return Err(ctx.invalid(
            "operating.min_speed_rpm",
            "must not exceed max_continuous_speed_rpm",
        ));
    }
    if trip < mcs {
        return Err(ctx.invalid(
            "operating.trip_speed_rpm",
            "must not be below max_continuous_speed_rpm",
        ));
    }
    let upper = match o.upper_margin_from.as_deref() {
        None | Some("max_continuous") => UpperMarginFrom::MaxContinuous,
        Some("trip") => UpperMarginFrom::Trip,
        Some(other) => {
            return Err(ctx.invalid(
                "operating.upper_margin_from",
                format!("must be 'max_continuous' or 'trip', got '{other}'"),
            ));
        }
    };
    let rated = ctx.non_negative("operating.rated_load_nm", o.rated_load_nm)?;

    for (i, h) in file.excitation.mesh_harmonics.iter().enumerate() {
        if *h == 0 {
            return Err(ctx.invalid(
                format!("excitation.mesh_harmonics[{i}]"),
                "harmonics start at 1",
            ));
        }
    }
    for (i, h) in file.excitation.shaft_orders.iter().enumerate() {
        if *h == 0 {
            return Err(ctx.invalid(format!("excitation.shaft_orders[{i}]"), "orders start at 1"));
        }
    }

    Ok(OperatingEnvelope {
        min_speed_rpm: min,
        max_continuous_speed_rpm: mcs,
        trip_speed_rpm: trip,
        upper_margin_from: upper,
        rated_load_nm: rated,
    })
}

/// A ring of width w between diameters od and id: m = ρ π (R² − r²) w,
/// J_p = m (R² + r²)/2, J_d = J_p/2 + m w²/12.
fn ring_body(
    name: &str,
    node: NodeId,
    shaft: usize,
    width_m: f64,
    od: f64,
    id: f64,
    rho: f64,
) -> RigidBody {
    let (ro, ri) = (od / 2.0, id / 2.0);
    let mass = rho * std::f64::consts::PI * (ro * ro - ri * ri) * width_m;
    let jp = mass * (ro * ro + ri * ri) / 2.0;
    RigidBody {
        name: name.to_string(),
        node,
        shaft,
        mass_kg: mass,
        diametral_inertia_kg_m2: jp / 2.0 + mass * width_m * width_m / 12.0,
        polar_inertia_kg_m2: jp,
    }
}

/// Reads 6×6 bearing coefficients; θz must stay free (paper eq. 26). Signs are the
/// caller's to check (stiffness may be negative, damping and mass may not).
fn coefficients(
    ctx: &Ctx,
    path: &str,
    c: &CoefficientsFile,
    stiffness: Option<&Coefficients>,
) -> Result<Coefficients, ModelError> {
    let mut out = [[0.0; 6]; 6];
    match c {
        CoefficientsFile::Matrix { matrix } => {
            if matrix.len() != 6 || matrix.iter().any(|r| r.len() != 6) {
                return Err(ctx.invalid(
                    format!("{path}.matrix"),
                    format!(
                        "must be 6×6, got {} row(s) of lengths {:?}",
                        matrix.len(),
                        matrix.iter().map(Vec::len).collect::<Vec<_>>()
                    ),
                ));
            }
            for (r, row) in matrix.iter().enumerate() {
                for (col, v) in row.iter().enumerate() {
                    out[r][col] = ctx.finite(format!("{path}.matrix[{r}][{col}]"), *v)?;
                }
            }
        }
        CoefficientsFile::FactorOfStiffness {
            factor_of_stiffness_s,
        } => {
            let k = stiffness
                .ok_or_else(|| ctx.invalid(path, "factor_of_stiffness_s is for damping only"))?;
            let f = ctx.non_negative(
                format!("{path}.factor_of_stiffness_s"),
                *factor_of_stiffness_s,
            )?;
            for r in 0..6 {
                for col in 0..6 {
                    out[r][col] = f * k[r][col];
                }
            }
        }
        CoefficientsFile::Named(map) => {
            if map.is_empty() {
                return Err(ctx.invalid(path, "no coefficients given"));
            }
            for (key, v) in map {
                let parts: Vec<&str> = key.split('_').collect();
                let idx = |s: &str| DOF_NAMES.iter().position(|d| *d == s);
                let (Some(r), Some(col)) = (
                    parts.first().and_then(|s| idx(s)),
                    parts.get(1).and_then(|s| idx(s)),
                ) else {
                    return Err(ctx.invalid(
                        format!("{path}.{key}"),
                        "unknown coefficient: write <row>_<col> with DOF names x, y, z, rx, ry (θz is free in a bearing)",
                    ));
                };
                if parts.len() != 2 {
                    return Err(ctx.invalid(
                        format!("{path}.{key}"),
                        "write <row>_<col>, e.g. x_x or rx_ry",
                    ));
                }
                out[r][col] = ctx.finite(format!("{path}.{key}"), *v)?;
            }
        }
    }
    if (0..6).any(|i| out[5][i] != 0.0 || out[i][5] != 0.0) {
        return Err(ctx.invalid(
            path,
            "the θz row and column must be zero: a bearing leaves the shaft free to turn",
        ));
    }
    Ok(out)
}

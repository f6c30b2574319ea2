//! Helical gear mesh: the line-of-action projection of both gears' motions
//! (paper eq. 27), a rank-1 spring and damper per helix, and the mesh
//! stiffness at a load.
//!
//! Geometry. e_c is the centre-line direction from gear a to gear b, e_n = ẑ × e_c.
//! The transverse line of action is d = cos α_t e_n + s_d sin α_t e_c, s_d = +1 when
//! gear a drives turning positive about +z (its base-circle tangent point
//! ρ_a = d × ẑ then faces gear b, and a positive rotation of a pushes the contact
//! along +d). The tooth normal is n = cos β_b d + s_h sin β_b ẑ, |n| = 1, with
//! s_h the hand of gear a at this helix. Contact points sit at the base-circle
//! tangent points, r_a ρ_a and −r_b ρ_a, as in the paper's eq. 27. Then
//!
//! ```text
//! δ = (u_a − u_b)·n + cos β_b (r_a θ_az + r_b θ_bz)
//!     + s_h sin β_b [r_a (θ_ax ρ_y − θ_ay ρ_x) + r_b (θ_bx ρ_y − θ_by ρ_x)],
//! ```
//!
//! which vanishes for a common translation and for the kinematic pair
//! θ_bz = −(r_a/r_b) θ_az.

use crate::model::{HelixMesh, MeshStiffness};

/// Mesh deflection per unit DOF: δ = g · [q_a (6); q_b (6)].
pub fn line_of_action(mesh: &HelixMesh) -> [f64; 12] {
    let geo = &mesh.geometry;
    let alpha = geo.transverse_pressure_angle_rad();
    let beta_b = geo.base_helix_angle_rad();
    let (ra, rb) = (geo.base_radius_a_m(), geo.base_radius_b_m());
    let psi = mesh.center_line_angle_rad;
    let ec = [psi.cos(), psi.sin()];
    let en = [-psi.sin(), psi.cos()];
    let sd = mesh.drive_sign;
    let d = [
        alpha.cos() * en[0] + sd * alpha.sin() * ec[0],
        alpha.cos() * en[1] + sd * alpha.sin() * ec[1],
    ];
    let rho = [d[1], -d[0]];
    let (cb, sb) = (beta_b.cos(), mesh.hand_sign * beta_b.sin());
    [
        cb * d[0],
        cb * d[1],
        sb,
        sb * ra * rho[1],
        -sb * ra * rho[0],
        cb * ra,
        -cb * d[0],
        -cb * d[1],
        -sb,
        sb * rb * rho[1],
        -sb * rb * rho[0],
        cb * rb,
    ]
}

/// Unit tooth-normal direction n (the translational part of gear a's row).
pub fn normal_direction(mesh: &HelixMesh) -> [f64; 3] {
    let g = line_of_action(mesh);
    [g[0], g[1], g[2]]
}

/// Mean mesh stiffness along the tooth normal, N/m, at input torque `load_nm` on
/// the reference shaft. The torque on gear a's shaft is `load_nm / |ratio_a|`
/// (power through this mesh, no losses), shared equally by the helices of the set.
pub fn mean_stiffness(
    mesh: &HelixMesh,
    load_nm: f64,
    shaft_a_ratio: f64,
    helices_in_set: usize,
) -> f64 {
    match &mesh.stiffness {
        MeshStiffness::Constant(k) => *k,
        MeshStiffness::Iso6336(iso) => {
            let torque_a = load_nm / shaft_a_ratio.abs();
            let tangential = torque_a / mesh.geometry.pitch_radius_a_m() / helices_in_set as f64;
            iso.normal_stiffness_n_per_m(tangential)
        }
        MeshStiffness::Table(points) => interpolate_clamped(points, load_nm),
    }
}

/// Linear interpolation in a table sorted by x, clamped at its ends.
pub fn interpolate_clamped(points: &[(f64, f64)], x: f64) -> f64 {
    let Some(&(x0, y0)) = points.first() else {
        return 0.0;
    };
    if points.len() == 1 || x <= x0 {
        return y0;
    }
    let (xn, yn) = points[points.len() - 1];
    if x >= xn {
        return yn;
    }
    for w in points.windows(2) {
        let ((a, fa), (b, fb)) = (w[0], w[1]);
        if x <= b {
            return fa + (x - a) / (b - a) * (fb - fa);
        }
    }
    yn
}

//! Two-node, 12-DOF Timoshenko shaft element with rotary inertia, gyroscopics,
//! axial and torsional motion (paper §2.2, eqs. 9–25; Nelson 1980), for conical
//! elements and stacked concentric sections.
//!
//! The matrices are integrated from the paper's shape functions (eqs. 13–21)
//! by Gauss quadrature rather than typed in: the paper's appendix was damaged, and
//! derivation keeps one source of truth. Per-node DOF order x, y, z, θx, θy, θz;
//! θy = ∂x/∂s − γ_xz, θx = −∂y/∂s + γ_yz.
//!
//! **Section.** An element is a stack of concentric annuli ([`Annulus`]): the shaft's
//! own section and any `layers` (sleeves, shrink-fitted hubs), each with its own
//! material, outer and inner diameters varying linearly from the left end to the
//! right (a cone when they differ), and a flag whether it adds stiffness or only mass.
//! At a station s, with A_k = π(D_k² − d_k²)/4, I_k = π(D_k⁴ − d_k⁴)/64, J_k = 2I_k:
//!
//! ```text
//! EA = Σ′ E_k A_k   EI = Σ′ E_k I_k   GJ = Σ′ G_k J_k       (Σ′: layers adding stiffness)
//! ρA = Σ ρ_k A_k    ρI = Σ ρ_k I_k    ρJ = Σ ρ_k J_k        (Σ: every layer)
//! κGA = κ Σ′ G_k A_k,   κ = κ_Cowper(m, ν̄) at mid-length, held along the element,
//!       m = min′ d_k / max′ D_k,   ν̄ = Σ′ G_k A_k ν_k / Σ′ G_k A_k
//! ```
//!
//! The sums are exact for concentric, perfectly bonded layers in extension,
//! Euler–Bernoulli bending (the neutral axis is the centre line by symmetry) and
//! Saint-Venant torsion. The shear coefficient κ is Cowper's hollow-circle value
//! (paper eq. 22) of the envelope of the stiffening layers, with the GA-weighted mean
//! Poisson ratio: for one layer it is eq. 22 itself, and layers of one material that
//! fill an annulus without gaps give exactly that annulus. For different materials or
//! gapped stacks it is an approximation (Cowper's derivation assumes a homogeneous
//! section); it only enters the shear flexibility, which matters in short, thick
//! elements. κ is taken at mid-length — for linear diameters the element's mean
//! diameters, as ROSS's conical element takes it — so that κGA(s) stays a polynomial;
//! under refinement it tends to the local κ(s). A layer that adds only mass
//! (`adds_stiffness: false`) enters ρA, ρI, ρJ and nothing else, so it changes M and G
//! but not K.
//!
//! **Shear parameter of a varying section.** The shape functions are those of a
//! uniform element with φ = 12 ⟨EI⟩ / (⟨κGA⟩ l²), ⟨·⟩ the mean over the element's
//! length (its exact integral over l, by the same quadrature); for a cylinder this is
//! eq. 21. ROSS's conical element (Genta & Gugliotta 1988) takes φ from the
//! mid-length section instead; the two differ by O((ΔD/D)²) per element. φ only
//! selects the Ritz basis (rigid-body motions and constant shear strain are still
//! reproduced exactly): the energies themselves are integrated with the local EI(s),
//! κGA(s), EA(s), GJ(s), ρA(s), ρI(s), so cones converge under refinement to the
//! Timoshenko beam with the continuously varying section. The limitation of this choice:
//! the shape functions couple shear strain to curvature as a uniform element does, so on
//! a taper a constant-curvature field carries spurious shear once elements are short
//! against their diameter (φ ≳ 1); bending then converges about as h² rather than the h⁴
//! of slender elements (tests: a 2:1 taper, L/D ≈ 22, first bending frequency 6.7e-4 off
//! with 16 cones, 8e-5 with 64; a stubby cantilever 1.6e-3 with 16 cones). A
//! taper-consistent coupling, γ = −(EI θ′)′/κGA, is the known remedy, not done here.
//!
//! **Quadrature.** 5-point Gauss–Legendre, exact to polynomial degree 9. With linear
//! diameters A(s) and κGA(s) are quadratic and I(s) quartic in s; the shape functions
//! are cubic (translation), quadratic (rotation), linear (rotation′, axial, torsion)
//! and the shear strain is constant. The highest degrees are ρA N_t N_t (2 + 6),
//! ρI N_θ N_θ and the gyroscopic ρJ N_θ N_θ (4 + 4): 8. Every term, and the means in
//! φ, is therefore integrated exactly (a unit test checks against a 16-point rule).
//! The previous 4-point rule (degree 7) was exact for cylinders only.

use super::Matrix12;
use crate::model::{Annulus, Material, ShaftElement};

/// One element: its length and the concentric annuli of its section.
#[derive(Debug, Clone, PartialEq)]
pub struct TimoshenkoShaft {
    pub length_m: f64,
    /// At least one must add stiffness (the shaft's own section does).
    pub layers: Vec<Annulus>,
}

/// Section properties at one station (sums over the layers, see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Section {
    /// EA, N.
    pub ea: f64,
    /// EI about a diameter, N·m².
    pub ei: f64,
    /// GJ, N·m².
    pub gj: f64,
    /// κGA, N.
    pub kga: f64,
    /// Mass per length ρA, kg/m.
    pub rho_a: f64,
    /// Diametral inertia per length ρI, kg·m.
    pub rho_i: f64,
    /// Polar inertia per length ρJ = 2ρI, kg·m.
    pub rho_j: f64,
}

/// Element matrices: mass, stiffness, and gyroscopic per unit spin speed (rad/s).
#[derive(Debug, Clone, PartialEq)]
pub struct ElementMatrices {
    pub mass: Matrix12,
    pub stiffness: Matrix12,
    pub gyroscopic: Matrix12,
}

/// Shape-function rows at one station: value and ∂/∂s for each field.
struct Shape {
    x: [f64; 12],
    y: [f64; 12],
    z: [f64; 12],
    tx: [f64; 12],
    ty: [f64; 12],
    tz: [f64; 12],
    dtx: [f64; 12],
    dty: [f64; 12],
    dz: [f64; 12],
    dtz: [f64; 12],
    /// Shear strains γ_xz = ∂x/∂s − θy and γ_yz = ∂y/∂s + θx.
    gxz: [f64; 12],
    gyz: [f64; 12],
}

/// 5-point Gauss–Legendre on [−1, 1]: exact to degree 9 (products here are degree ≤ 8).
const GAUSS: [(f64, f64); 5] = [
    (-0.906_179_845_938_664, 0.236_926_885_056_189_08),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_47),
    (0.0, 0.568_888_888_888_888_9),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_47),
    (0.906_179_845_938_664, 0.236_926_885_056_189_08),
];

/// Shear coefficient of a hollow circular section of bore ratio m = d/D (paper eq. 22;
/// Cowper 1966).
pub fn cowper_shear_coefficient(m: f64, nu: f64) -> f64 {
    let m2 = m * m;
    6.0 * (1.0 + nu) * (1.0 + m2).powi(2)
        / ((7.0 + 6.0 * nu) * (1.0 + m2).powi(2) + (20.0 + 12.0 * nu) * m2)
}

impl TimoshenkoShaft {
    /// A cylindrical element of one material.
    pub fn uniform(
        length_m: f64,
        outer_diameter_m: f64,
        inner_diameter_m: f64,
        material: Material,
    ) -> Self {
        Self {
            length_m,
            layers: vec![Annulus::cylinder(
                outer_diameter_m,
                inner_diameter_m,
                material,
            )],
        }
    }

    /// The element of a model.
    pub fn of(element: &ShaftElement) -> Self {
        Self {
            length_m: element.length_m,
            layers: element.layers.clone(),
        }
    }

    /// Section properties at ξ = s/l ∈ [0, 1].
    pub fn section(&self, xi: f64) -> Section {
        let mut s = Section::default();
        let mut ga = 0.0;
        for layer in &self.layers {
            let (od, id) = layer.diameters_at(xi);
            let (ro, ri) = (od / 2.0, id / 2.0);
            let area = std::f64::consts::PI * (ro * ro - ri * ri);
            let moment = std::f64::consts::PI * (ro.powi(4) - ri.powi(4)) / 4.0;
            let m = &layer.material;
            s.rho_a += m.density_kg_m3 * area;
            s.rho_i += m.density_kg_m3 * moment;
            s.rho_j += m.density_kg_m3 * 2.0 * moment;
            if layer.adds_stiffness {
                s.ea += m.youngs_modulus_pa * area;
                s.ei += m.youngs_modulus_pa * moment;
                s.gj += m.shear_modulus_pa * 2.0 * moment;
                ga += m.shear_modulus_pa * area;
            }
        }
        s.kga = self.shear_coefficient() * ga;
        s
    }

    /// The element's shear coefficient κ: Cowper's hollow-circle value (paper eq. 22) for
    /// the envelope of the stiffening layers at mid-length (bore ratio min d / max D there,
    /// the GA-weighted mean Poisson ratio), held constant along the element.
    pub fn shear_coefficient(&self) -> f64 {
        let (mut ga, mut ga_nu) = (0.0, 0.0);
        let (mut bore, mut outside) = (f64::INFINITY, 0.0f64);
        for layer in self.layers.iter().filter(|a| a.adds_stiffness) {
            let (od, id) = layer.diameters_at(0.5);
            let (ro, ri) = (od / 2.0, id / 2.0);
            let area = std::f64::consts::PI * (ro * ro - ri * ri);
            let m = &layer.material;
            ga += m.shear_modulus_pa * area;
            ga_nu += m.shear_modulus_pa * area * m.poisson_ratio;
            bore = bore.min(id);
            outside = outside.max(od);
        }
        if ga > 0.0 {
            cowper_shear_coefficient(bore / outside, ga_nu / ga)
        } else {
            0.0
        }
    }

    /// φ = 12⟨EI⟩ / (⟨κGA⟩ l²) (paper eq. 21 with the element's mean properties).
    pub fn shear_parameter(&self) -> f64 {
        let stations = self.stations(&GAUSS);
        Self::phi(&stations, self.length_m)
    }

    /// (ξ, weight on [0, 1], section) at each point of `rule`.
    fn stations(&self, rule: &[(f64, f64)]) -> Vec<(f64, f64, Section)> {
        rule.iter()
            .map(|&(t, w)| {
                let xi = 0.5 * (t + 1.0);
                (xi, 0.5 * w, self.section(xi))
            })
            .collect()
    }

    fn phi(stations: &[(f64, f64, Section)], l: f64) -> f64 {
        let ei: f64 = stations.iter().map(|(_, w, s)| w * s.ei).sum();
        let kga: f64 = stations.iter().map(|(_, w, s)| w * s.kga).sum();
        12.0 * ei / (kga * l * l)
    }

    /// Shape functions (paper eqs. 13–20) and their derivatives at ξ = s/l.
    fn shape(&self, xi: f64, phi: f64) -> Shape {
        let l = self.length_m;
        let d = 1.0 + phi;
        let (x2, x3) = (xi * xi, xi * xi * xi);
        // Translation in one bending plane (eq. 17) and its s-derivative.
        let nt1 = (2.0 * x3 - 3.0 * x2 - phi * xi + 1.0 + phi) / d;
        let nt2 = l * (x3 - (2.0 + phi / 2.0) * x2 + (1.0 + phi / 2.0) * xi) / d;
        let nt3 = (-2.0 * x3 + 3.0 * x2 + phi * xi) / d;
        let nt4 = l * (x3 + (phi / 2.0 - 1.0) * x2 - (phi / 2.0) * xi) / d;
        let dnt1 = (6.0 * x2 - 6.0 * xi - phi) / (d * l);
        let dnt2 = (3.0 * x2 - (4.0 + phi) * xi + 1.0 + phi / 2.0) / d;
        let dnt3 = (-6.0 * x2 + 6.0 * xi + phi) / (d * l);
        let dnt4 = (3.0 * x2 + (phi - 2.0) * xi - phi / 2.0) / d;
        // Rotation in that plane (eq. 18) and its s-derivative.
        let nb1 = 6.0 * (x2 - xi) / (l * d);
        let nb2 = (3.0 * x2 - (4.0 + phi) * xi + 1.0 + phi) / d;
        let nb3 = -nb1;
        let nb4 = (3.0 * x2 + (phi - 2.0) * xi) / d;
        let dnb1 = 6.0 * (2.0 * xi - 1.0) / (l * l * d);
        let dnb2 = (6.0 * xi - 4.0 - phi) / (l * d);
        let dnb3 = -dnb1;
        let dnb4 = (6.0 * xi + phi - 2.0) / (l * d);

        let mut s = Shape {
            x: [0.0; 12],
            y: [0.0; 12],
            z: [0.0; 12],
            tx: [0.0; 12],
            ty: [0.0; 12],
            tz: [0.0; 12],
            dtx: [0.0; 12],
            dty: [0.0; 12],
            dz: [0.0; 12],
            dtz: [0.0; 12],
            gxz: [0.0; 12],
            gyz: [0.0; 12],
        };
        // x–z plane: x and θy; DOF 0 (x1), 4 (θy1), 6 (x2), 10 (θy2).
        let xz = [(0usize, 0usize), (4, 1), (6, 2), (10, 3)];
        let nt = [nt1, nt2, nt3, nt4];
        let dnt = [dnt1, dnt2, dnt3, dnt4];
        let nb = [nb1, nb2, nb3, nb4];
        let dnb = [dnb1, dnb2, dnb3, dnb4];
        for &(dof, k) in &xz {
            s.x[dof] = nt[k];
            s.ty[dof] = nb[k];
            s.dty[dof] = dnb[k];
            s.gxz[dof] = dnt[k] - nb[k];
        }
        // y–z plane: y and θx with θx ≈ −∂y/∂s; DOF 1 (y1), 3 (θx1), 7 (y2), 9 (θx2).
        // Rotational DOFs enter y with a minus sign, translational ones enter θx with one (eqs. 13, 14).
        let yz = [
            (1usize, 0usize, 1.0, -1.0),
            (3, 1, -1.0, 1.0),
            (7, 2, 1.0, -1.0),
            (9, 3, -1.0, 1.0),
        ];
        for &(dof, k, sy, stx) in &yz {
            s.y[dof] = sy * nt[k];
            s.tx[dof] = stx * nb[k];
            s.dtx[dof] = stx * dnb[k];
            s.gyz[dof] = sy * dnt[k] + stx * nb[k];
        }
        // Axial and torsional: linear (eqs. 15, 16, 19, 20).
        s.z[2] = 1.0 - xi;
        s.z[8] = xi;
        s.dz[2] = -1.0 / l;
        s.dz[8] = 1.0 / l;
        s.tz[5] = 1.0 - xi;
        s.tz[11] = xi;
        s.dtz[5] = -1.0 / l;
        s.dtz[11] = 1.0 / l;
        s
    }

    /// Mass, stiffness and unit-speed gyroscopic matrices (paper eqs. 23–25).
    ///
    /// T = ½∫ρA(ẋ² + ẏ² + ż²) + ½∫ρI(θ̇x² + θ̇y²) + ½∫ρJ θ̇z², gyroscopic ∫ρJ Ω(θx θ̇y ...) giving
    /// G = ∫ ρJ (N_θxᵀN_θy − N_θyᵀN_θx) ds, the distributed form of the rigid body's G (eq. 7);
    /// U = ½∫EI(θx′² + θy′²) + ½∫κGA(γxz² + γyz²) + ½∫EA z′² + ½∫GJ θz′², each with the
    /// section properties at s (module doc).
    pub fn matrices(&self) -> ElementMatrices {
        self.matrices_with(&GAUSS)
    }

    /// [`Self::matrices`] with another quadrature rule on [−1, 1] (tests: exactness).
    fn matrices_with(&self, rule: &[(f64, f64)]) -> ElementMatrices {
        let l = self.length_m;
        let stations = self.stations(rule);
        let phi = Self::phi(&stations, l);
        let mut m = Matrix12::zeros();
        let mut k = Matrix12::zeros();
        let mut gy = Matrix12::zeros();
        for &(xi, w, ref p) in &stations {
            let ds = w * l;
            let s = self.shape(xi, phi);
            for r in 0..12 {
                for c in 0..12 {
                    m[(r, c)] += ds
                        * (p.rho_a * (s.x[r] * s.x[c] + s.y[r] * s.y[c] + s.z[r] * s.z[c])
                            + p.rho_i * (s.tx[r] * s.tx[c] + s.ty[r] * s.ty[c])
                            + p.rho_j * s.tz[r] * s.tz[c]);
                    k[(r, c)] += ds
                        * (p.ei * (s.dtx[r] * s.dtx[c] + s.dty[r] * s.dty[c])
                            + p.kga * (s.gxz[r] * s.gxz[c] + s.gyz[r] * s.gyz[c])
                            + p.ea * s.dz[r] * s.dz[c]
                            + p.gj * s.dtz[r] * s.dtz[c]);
                    gy[(r, c)] += ds * p.rho_j * (s.tx[r] * s.ty[c] - s.ty[r] * s.tx[c]);
                }
            }
        }
        ElementMatrices {
            mass: m,
            stiffness: k,
            gyroscopic: gy,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::NodeId;
    use nalgebra::{DMatrix, DVector, SVector};
    use std::f64::consts::PI;

    fn element(od: f64, id: f64, l: f64) -> TimoshenkoShaft {
        TimoshenkoShaft::uniform(l, od, id, Material::steel())
    }

    /// A one-layer cone of steel: outer D0 → D1, inner d0 → d1.
    fn cone(l: f64, od: [f64; 2], id: [f64; 2]) -> TimoshenkoShaft {
        TimoshenkoShaft {
            length_m: l,
            layers: vec![layer(od, id, Material::steel(), true)],
        }
    }

    fn layer(od: [f64; 2], id: [f64; 2], material: Material, adds_stiffness: bool) -> Annulus {
        Annulus {
            outer_diameter_m: od,
            inner_diameter_m: id,
            material,
            adds_stiffness,
        }
    }

    fn aluminium() -> Material {
        Material::from_e_nu(70e9, 0.33, 2700.0)
    }

    fn sym_eigenvalues(a: &Matrix12) -> Vec<f64> {
        let mut v: Vec<f64> = a.symmetric_eigen().eigenvalues.iter().copied().collect();
        v.sort_by(|p, q| p.total_cmp(q));
        v
    }

    /// max |a − b| / max |b|.
    fn rel_diff(a: &Matrix12, b: &Matrix12) -> f64 {
        (a - b).abs().max() / b.abs().max()
    }

    /// Elements to check the generic properties on: cylinders, cones, a stack.
    fn samples() -> Vec<TimoshenkoShaft> {
        vec![
            element(0.05, 0.0, 0.1),
            element(0.08, 0.05, 0.02),
            element(0.02, 0.0, 0.5),
            cone(0.1, [0.08, 0.04], [0.0, 0.0]),
            cone(0.05, [0.1, 0.06], [0.02, 0.05]),
            TimoshenkoShaft {
                length_m: 0.08,
                layers: vec![
                    layer([0.05, 0.04], [0.0, 0.0], Material::steel(), true),
                    layer([0.07, 0.07], [0.05, 0.04], aluminium(), true),
                    layer([0.2, 0.2], [0.07, 0.07], aluminium(), false),
                ],
            },
        ]
    }

    #[test]
    fn mass_and_stiffness_symmetric_gyroscopic_skew() {
        for e in samples() {
            let em = e.matrices();
            let scale_m = em.mass.abs().max();
            let scale_k = em.stiffness.abs().max();
            let scale_g = em.gyroscopic.abs().max();
            assert!((em.mass - em.mass.transpose()).abs().max() < 1e-12 * scale_m);
            assert!((em.stiffness - em.stiffness.transpose()).abs().max() < 1e-12 * scale_k);
            assert!((em.gyroscopic + em.gyroscopic.transpose()).abs().max() < 1e-12 * scale_g);
            assert!(scale_g > 0.0);
        }
    }

    #[test]
    fn mass_positive_definite_and_free_stiffness_has_six_rigid_modes() {
        for e in samples() {
            let em = e.matrices();
            let mv = sym_eigenvalues(&em.mass);
            assert!(mv[0] > 0.0, "mass eigenvalue {}", mv[0]);
            let kv = sym_eigenvalues(&em.stiffness);
            let top = kv[11];
            let zeros = kv.iter().filter(|v| v.abs() < 1e-9 * top).count();
            assert_eq!(zeros, 6, "stiffness eigenvalues {kv:?}");
            assert!(kv[6] > 1e-9 * top);
        }
    }

    #[test]
    fn euler_bernoulli_limit_matches_the_closed_form_matrices() {
        // A slender element: φ → 0 recovers the cubic Hermite beam: K = EI/l³ [12, 6l, 4l², 2l²],
        // consistent translational mass ρAl/420 [156, 22l, 4l², 54, −13l, −3l²].
        let e = element(0.001, 0.0, 1.0);
        assert!(e.shear_parameter() < 1e-5);
        let em = e.matrices();
        let area = PI * 0.001f64.powi(2) / 4.0;
        let moment = PI * 0.001f64.powi(4) / 64.0;
        let (l, ei): (f64, f64) = (1.0, 210e9 * moment);
        let tol = 2e-4;
        let k = |r, c| em.stiffness[(r, c)] / (ei / l.powi(3));
        assert!((k(0, 0) - 12.0).abs() < 12.0 * tol);
        assert!((k(0, 4) - 6.0 * l).abs() < 6.0 * tol);
        assert!((k(4, 4) - 4.0 * l * l).abs() < 4.0 * tol);
        assert!((k(4, 10) - 2.0 * l * l).abs() < 2.0 * tol);
        // The y–z plane carries the opposite sign on the coupling terms.
        assert!((k(1, 3) + 6.0 * l).abs() < 6.0 * tol);
        let mt = 7800.0 * area * l / 420.0;
        let m = |r, c| em.mass[(r, c)] / mt;
        // Rotary inertia is negligible for this slender element.
        assert!((m(0, 0) - 156.0).abs() < 156.0 * tol);
        assert!((m(0, 6) - 54.0).abs() < 54.0 * tol);
        assert!((m(0, 10) + 13.0 * l).abs() < 13.0 * tol);
        // Axial and torsional rods: EA/l, GJ/l, ρAl/6 [2 1; 1 2].
        let ea = 210e9 * area;
        assert!((em.stiffness[(2, 2)] - ea / l).abs() < 1e-9 * ea);
        assert!((em.stiffness[(2, 8)] + ea / l).abs() < 1e-9 * ea);
        assert!((em.mass[(2, 8)] - 7800.0 * area * l / 6.0).abs() < 1e-12);
        let gj = Material::steel().shear_modulus_pa * 2.0 * moment;
        assert!((em.stiffness[(5, 11)] + gj / l).abs() < 1e-9 * gj);
    }

    #[test]
    fn shear_coefficient_of_solid_and_thin_sections() {
        // Solid: 6(1+ν)/(7+6ν); thin tube (m → 1): 2(1+ν)/(4+3ν).
        let nu: f64 = 0.3;
        let solid = cowper_shear_coefficient(0.0, nu);
        assert!((solid - 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu)).abs() < 1e-12);
        let thin = cowper_shear_coefficient(0.049999 / 0.05, nu);
        assert!((thin - 2.0 * (1.0 + nu) / (4.0 + 3.0 * nu)).abs() < 1e-4);
        // The element's κGA is that coefficient times GA.
        let e = element(0.05, 0.02, 0.1);
        let s = e.section(0.3);
        let g = Material::steel().shear_modulus_pa;
        let expect =
            cowper_shear_coefficient(0.4, nu) * g * PI * (0.05f64.powi(2) - 0.02f64.powi(2)) / 4.0;
        assert!((s.kga - expect).abs() < 1e-12 * expect);
    }

    #[test]
    fn gyroscopic_matches_rigid_disk_sign() {
        // G[θx, θy] > 0, as the rigid body's J_p (paper eq. 7): forward whirl stiffens.
        let em = element(0.05, 0.0, 0.1).matrices();
        assert!(em.gyroscopic[(3, 4)] > 0.0);
        assert!(em.gyroscopic[(4, 3)] < 0.0);
        // Rigid tilts (θx = 1 with y = −s; θy = 1 with x = s) are reproduced exactly by the
        // shape functions, so uᵀGv = ∫ρ·2I ds = ρ·2I·l.
        let (u, v) = rigid_tilts(0.1);
        let expect = 7800.0 * 2.0 * PI * 0.05f64.powi(4) / 64.0 * 0.1;
        let got = (u.transpose() * em.gyroscopic * v)[0];
        assert!(
            (got - expect).abs() < 1e-12 * expect.max(1.0),
            "{got} vs {expect}"
        );
    }

    /// Rigid tilts of an element of length l: θx = 1 (y = −s) and θy = 1 (x = s).
    fn rigid_tilts(l: f64) -> (SVector<f64, 12>, SVector<f64, 12>) {
        let mut u = SVector::<f64, 12>::zeros();
        let mut v = SVector::<f64, 12>::zeros();
        u[3] = 1.0;
        u[9] = 1.0;
        u[7] = -l;
        v[4] = 1.0;
        v[10] = 1.0;
        v[6] = l;
        (u, v)
    }

    /// A unit rigid motion along local DOF `d` (x, y, z translation or θz spin) at both nodes.
    fn rigid(d: usize) -> SVector<f64, 12> {
        let mut u = SVector::<f64, 12>::zeros();
        u[d] = 1.0;
        u[6 + d] = 1.0;
        u
    }

    fn quad(a: &Matrix12, u: &SVector<f64, 12>, v: &SVector<f64, 12>) -> f64 {
        (u.transpose() * a * v)[0]
    }

    /// The closed-form uniform Timoshenko element (Nelson 1980; Friswell et al., *Dynamics of
    /// Rotating Machines*, §5.4), written in one bending plane for (v1, θ1, v2, θ2) and mapped
    /// to our 12 DOFs: the x–z plane is (x, θy) as is, the y–z plane (y, θx) carries
    /// T = diag(1, −1, 1, −1) (θx = −∂y/∂s). G[yz_i, xz_j] = σ_i (ρJ/ρI) M_R[i][j] with
    /// σ = (−1, 1, −1, 1), from G = ∫ρJ (N_θxᵀN_θy − N_θyᵀN_θx).
    fn closed_form(l: f64, s: &Section) -> ElementMatrices {
        let phi = 12.0 * s.ei / (s.kga * l * l);
        let d = 1.0 + phi;
        let kb = {
            let c = s.ei / (d * l.powi(3));
            let (a, b, e, f) = (12.0, 6.0 * l, (4.0 + phi) * l * l, (2.0 - phi) * l * l);
            [[a, b, -a, b], [b, e, -b, f], [-a, -b, a, -b], [b, f, -b, e]].map(|r| r.map(|v| c * v))
        };
        let mt = {
            let c = s.rho_a * l / (840.0 * d * d);
            let m1 = 312.0 + 588.0 * phi + 280.0 * phi * phi;
            let m2 = (44.0 + 77.0 * phi + 35.0 * phi * phi) * l;
            let m3 = 108.0 + 252.0 * phi + 140.0 * phi * phi;
            let m4 = -(26.0 + 63.0 * phi + 35.0 * phi * phi) * l;
            let m5 = (8.0 + 14.0 * phi + 7.0 * phi * phi) * l * l;
            let m6 = -(6.0 + 14.0 * phi + 7.0 * phi * phi) * l * l;
            [
                [m1, m2, m3, m4],
                [m2, m5, -m4, m6],
                [m3, -m4, m1, -m2],
                [m4, m6, -m2, m5],
            ]
            .map(|r| r.map(|v| c * v))
        };
        let mr = {
            let c = s.rho_i / (30.0 * d * d * l);
            let m7 = (3.0 - 15.0 * phi) * l;
            let m8 = (4.0 + 5.0 * phi + 10.0 * phi * phi) * l * l;
            let m9 = (-1.0 - 5.0 * phi + 5.0 * phi * phi) * l * l;
            [
                [36.0, m7, -36.0, m7],
                [m7, m8, -m7, m9],
                [-36.0, -m7, 36.0, -m7],
                [m7, m9, -m7, m8],
            ]
            .map(|r| r.map(|v| c * v))
        };
        let (xz, yz) = ([0usize, 4, 6, 10], [1usize, 3, 7, 9]);
        let t = [1.0, -1.0, 1.0, -1.0];
        let sigma = [-1.0, 1.0, -1.0, 1.0];
        let mut m = Matrix12::zeros();
        let mut k = Matrix12::zeros();
        let mut g = Matrix12::zeros();
        for i in 0..4 {
            for j in 0..4 {
                k[(xz[i], xz[j])] = kb[i][j];
                k[(yz[i], yz[j])] = t[i] * t[j] * kb[i][j];
                m[(xz[i], xz[j])] = mt[i][j] + mr[i][j];
                m[(yz[i], yz[j])] = t[i] * t[j] * (mt[i][j] + mr[i][j]);
                let gij = sigma[i] * s.rho_j / s.rho_i * mr[i][j];
                g[(yz[i], xz[j])] = gij;
                g[(xz[j], yz[i])] = -gij;
            }
        }
        for (dof, stiff, inertia) in [(2, s.ea, s.rho_a), (5, s.gj, s.rho_j)] {
            k[(dof, dof)] = stiff / l;
            k[(dof + 6, dof + 6)] = stiff / l;
            k[(dof, dof + 6)] = -stiff / l;
            k[(dof + 6, dof)] = -stiff / l;
            m[(dof, dof)] = inertia * l / 3.0;
            m[(dof + 6, dof + 6)] = inertia * l / 3.0;
            m[(dof, dof + 6)] = inertia * l / 6.0;
            m[(dof + 6, dof)] = inertia * l / 6.0;
        }
        ElementMatrices {
            mass: m,
            stiffness: k,
            gyroscopic: g,
        }
    }

    #[test]
    fn a_cone_with_equal_ends_is_the_closed_form_cylinder() {
        // Slender to very thick (φ from 1e-4 to ~8), solid and hollow: the integrated element
        // with equal end diameters equals the closed-form Timoshenko element to 1e-12 relative
        // (round-off of 5-point sums), in M, K and G.
        for (l, od, id) in [
            (0.5, 0.02, 0.0),
            (0.1, 0.05, 0.0),
            (0.02, 0.08, 0.05),
            (0.01, 0.15, 0.1),
        ] {
            let c = cone(l, [od, od], [id, id]);
            assert_eq!(c, element(od, id, l), "equal ends are the cylinder");
            let got = c.matrices();
            let want = closed_form(l, &c.section(0.5));
            for (name, a, b) in [
                ("M", &got.mass, &want.mass),
                ("K", &got.stiffness, &want.stiffness),
                ("G", &got.gyroscopic, &want.gyroscopic),
            ] {
                let r = rel_diff(a, b);
                assert!(r < 1e-12, "{name} of l={l} od={od} id={id}: {r:e}");
            }
        }
    }

    /// n-point Gauss–Legendre on [−1, 1] (Newton on Pₙ from Chebyshev-like guesses).
    fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
        (0..n)
            .map(|i| {
                let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
                let mut dp = 0.0;
                for _ in 0..100 {
                    let (mut p0, mut p1) = (1.0, x);
                    for k in 2..=n {
                        let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                        p0 = p1;
                        p1 = p2;
                    }
                    dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                    let dx = p1 / dp;
                    x -= dx;
                    if dx.abs() < 1e-16 {
                        break;
                    }
                }
                (x, 2.0 / ((1.0 - x * x) * dp * dp))
            })
            .collect()
    }

    #[test]
    fn quadrature_is_exact_for_polynomial_sections_and_accurate_otherwise() {
        let fine = gauss_legendre(16);
        assert!((fine.iter().map(|p| p.1).sum::<f64>() - 2.0).abs() < 1e-14);
        // Polynomial integrands (solid cone; hollow cone of constant bore ratio; a stack):
        // the 5-point rule is exact, so it equals the 16-point one to round-off.
        let steel = Material::steel();
        let polynomial = [
            cone(0.2, [0.1, 0.03], [0.0, 0.0]),
            cone(0.05, [0.12, 0.06], [0.06, 0.03]),
            TimoshenkoShaft {
                length_m: 0.05,
                layers: vec![
                    layer([0.06, 0.04], [0.0, 0.0], steel, true),
                    layer([0.2, 0.16], [0.06, 0.04], aluminium(), false),
                ],
            },
        ];
        for e in &polynomial {
            let (a, b) = (e.matrices(), e.matrices_with(&fine));
            assert!(rel_diff(&a.mass, &b.mass) < 1e-13);
            assert!(rel_diff(&a.stiffness, &b.stiffness) < 1e-13);
            assert!(rel_diff(&a.gyroscopic, &b.gyroscopic) < 1e-13);
        }
        // The bore ratio changing along a thick element (0.2 → 0.75): κ is the mid-length
        // section's, so this is polynomial too; the 4-point rule (degree 7) would not be exact.
        let e = cone(0.05, [0.1, 0.06], [0.02, 0.045]);
        assert!(
            e.shear_parameter() > 0.5,
            "shear must matter: φ = {}",
            e.shear_parameter()
        );
        let (a, b) = (e.matrices(), e.matrices_with(&fine));
        for (x, y) in [
            (&a.mass, &b.mass),
            (&a.stiffness, &b.stiffness),
            (&a.gyroscopic, &b.gyroscopic),
        ] {
            assert!(rel_diff(x, y) < 1e-13, "{:e}", rel_diff(x, y));
        }
        let four = e.matrices_with(&gauss_legendre(4));
        assert!(
            rel_diff(&four.mass, &b.mass) > 1e-9,
            "degree-8 terms need 5 points"
        );
    }

    /// Assembles a chain of elements on the local DOFs `local` (per node, e.g. [0, 4] for
    /// x–z bending) and returns (K, M) of the chain.
    fn chain(pieces: &[TimoshenkoShaft], local: &[usize]) -> (DMatrix<f64>, DMatrix<f64>) {
        let w = local.len();
        let n = w * (pieces.len() + 1);
        let (mut k, mut m) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
        for (e, piece) in pieces.iter().enumerate() {
            let em = piece.matrices();
            for a in 0..2 {
                for (i, &di) in local.iter().enumerate() {
                    for b in 0..2 {
                        for (j, &dj) in local.iter().enumerate() {
                            let (r, c) = ((e + a) * w + i, (e + b) * w + j);
                            k[(r, c)] += em.stiffness[(6 * a + di, 6 * b + dj)];
                            m[(r, c)] += em.mass[(6 * a + di, 6 * b + dj)];
                        }
                    }
                }
            }
        }
        (k, m)
    }

    /// The element `cone` cut into `n` cones by the model's own subdivision.
    fn split(c: &TimoshenkoShaft, n: usize) -> Vec<TimoshenkoShaft> {
        ShaftElement {
            left: NodeId(0),
            length_m: c.length_m,
            layers: c.layers.clone(),
        }
        .split(n, NodeId(0))
        .iter()
        .map(TimoshenkoShaft::of)
        .collect()
    }

    /// Clamps the first node of the chain, applies `load` on the last node's DOFs and
    /// returns the last node's displacements.
    fn clamped_tip(pieces: &[TimoshenkoShaft], local: &[usize], load: &[f64]) -> Vec<f64> {
        let w = local.len();
        let (k, _) = chain(pieces, local);
        let n = k.nrows();
        let kr = k.view((w, w), (n - w, n - w)).into_owned();
        let mut f = DVector::zeros(n - w);
        for (i, v) in load.iter().enumerate() {
            f[n - 2 * w + i] = *v;
        }
        let u = kr.lu().solve(&f).expect("clamped chain is nonsingular");
        (0..w).map(|i| u[n - 2 * w + i]).collect()
    }

    #[test]
    fn tapered_cantilever_tip_deflection_matches_the_closed_form() {
        // Cantilever clamped at s = 0, solid diameter D(s) = D0 + (D1 − D0)s/L, tip load P.
        // Euler–Bernoulli, unit-load method with M(s) = P(L − s), I = πD⁴/64, u = D(s),
        // c = (D1 − D0)/L, L − s = (D1 − u)/c:
        //   δ = (P/E)∫₀ᴸ (L − s)²/I ds = 64P/(πE c³) ∫_{D0}^{D1} (D1 − u)²/u⁴ du
        //     = 64P/(πE c³) [−D1²/(3u³) + D1/u² − 1/u]_{D0}^{D1} = 64P/(πE c³) (D1 − D0)³/(3D0³D1)
        //     = 64 P L³ / (3π E D0³ D1),
        //   θ = (P/E)∫₀ᴸ (L − s)/I ds = 32 P L² (2D1 + D0) / (3π E D0³ D1²),
        // which for D0 = D1 are PL³/3EI and PL²/2EI. Timoshenko adds the shear deflection
        // P∫ds/(κGA) = 4PL/(πκG D0 D1) (κ constant for a solid section).
        let mat = Material::steel();
        let (e, g) = (mat.youngs_modulus_pa, mat.shear_modulus_pa);
        let kappa = cowper_shear_coefficient(0.0, mat.poisson_ratio);
        let p = 100.0;
        let bending =
            |l: f64, d0: f64, d1: f64| 64.0 * p * l.powi(3) / (3.0 * PI * e * d0.powi(3) * d1);
        let rotation = |l: f64, d0: f64, d1: f64| {
            32.0 * p * l * l * (2.0 * d1 + d0) / (3.0 * PI * e * d0.powi(3) * d1 * d1)
        };
        let shear = |l: f64, d0: f64, d1: f64| 4.0 * p * l / (PI * kappa * g * d0 * d1);
        // Slender (L/D = 500 to 1000): the shear part is 2e-6 of the deflection.
        let (l, d0, d1) = (1.0, 0.002, 0.001);
        assert!(shear(l, d0, d1) / bending(l, d0, d1) < 3e-6);
        let mut errors = Vec::new();
        for n in [1, 2, 4, 8, 16] {
            let tip = clamped_tip(
                &split(&cone(l, [d0, d1], [0.0, 0.0]), n),
                &[0, 4],
                &[p, 0.0],
            );
            let (ed, er) = (
                (tip[0] - bending(l, d0, d1)).abs() / bending(l, d0, d1),
                (tip[1] - rotation(l, d0, d1)).abs() / rotation(l, d0, d1),
            );
            errors.push((n, ed, er));
        }
        // Converges (observed: by 3.6, 9, 13, 12 per halving, towards the h⁴ of cubic
        // elements), to 1e-5 with 16 cones (the 2e-6 of shear included).
        for w in errors.windows(2) {
            assert!(
                w[1].1 < w[0].1 / 3.0 && w[1].2 < w[0].2 / 3.0,
                "errors {errors:?}"
            );
        }
        let (_, ed, er) = errors[errors.len() - 1];
        assert!(ed < 1e-5 && er < 1e-5, "16 cones: {errors:?}");
        // Stubby (L/D ≈ 1 to 2): against Timoshenko's bending + shear. The elements are then
        // very thick (φ ≫ 1): their shape functions tend to linear ones, exact for a uniform
        // element but only O(h²) on a taper, so the error falls about 4× per halving —
        // 1.6e-3 with 16 cones — and 128 cones are within 5e-5.
        let (l, d0, d1) = (0.1, 0.1, 0.05);
        let want = bending(l, d0, d1) + shear(l, d0, d1);
        assert!(shear(l, d0, d1) > 0.05 * want);
        let mut errors = Vec::new();
        for n in [16, 32, 64, 128] {
            let tip = clamped_tip(
                &split(&cone(l, [d0, d1], [0.0, 0.0]), n),
                &[0, 4],
                &[p, 0.0],
            );
            errors.push((n, (tip[0] - want) / want));
        }
        for w in errors.windows(2) {
            assert!(
                w[1].1.abs() < w[0].1.abs() / 3.5,
                "stubby errors {errors:?}"
            );
        }
        assert!(errors[3].1.abs() < 5e-5, "stubby errors {errors:?}");
    }

    #[test]
    fn cone_mass_and_axial_and_torsional_stiffness_match_closed_forms() {
        // Hollow cone of constant bore ratio q: D = D0 → D1, d = qD. With c = (D1 − D0)/L:
        //   m = ∫ρA ds = ρπ(1 − q²)L (D0² + D0D1 + D1²)/12,
        //   1/k_axial = ∫ds/(EA) = 4L / (πE(1 − q²) D0 D1),
        //   1/k_torsion = ∫ds/(GJ), J = π(1 − q⁴)D⁴/32: 32L(D0² + D0D1 + D1²)/(3πG(1 − q⁴)D0³D1³).
        let mat = Material::steel();
        let (l, d0, d1, q) = (0.5f64, 0.08f64, 0.04f64, 0.5f64);
        let c = cone(l, [d0, d1], [q * d0, q * d1]);
        let sum2 = d0 * d0 + d0 * d1 + d1 * d1;
        let mass = mat.density_kg_m3 * PI * (1.0 - q * q) * l * sum2 / 12.0;
        let k_axial = PI * mat.youngs_modulus_pa * (1.0 - q * q) * d0 * d1 / (4.0 * l);
        let k_torsion =
            3.0 * PI * mat.shear_modulus_pa * (1.0 - q.powi(4)) * d0.powi(3) * d1.powi(3)
                / (32.0 * l * sum2);
        // Mass: a rigid translation (x, or z) is reproduced exactly, uᵀMu = ∫ρA ds to 1e-12.
        let em = c.matrices();
        for d in [0, 1, 2] {
            let got = quad(&em.mass, &rigid(d), &rigid(d));
            assert!(
                (got - mass).abs() < 1e-12 * mass,
                "rigid {d}: {got} vs {mass}"
            );
        }
        // One element's rod stiffnesses are the Ritz values ⟨EA⟩/l and ⟨GJ⟩/l (linear shape
        // functions), exactly; ⟨EA⟩ = Eπ(1 − q²)(D0² + D0D1 + D1²)/12.
        let mean_ea = mat.youngs_modulus_pa * PI * (1.0 - q * q) * sum2 / 12.0;
        assert!((em.stiffness[(2, 2)] - mean_ea / l).abs() < 1e-12 * mean_ea / l);
        // Chains of n cones converge to the closed forms from above at O(n⁻²) (each 4× finer
        // chain at least 10× closer); 256 cones are within 2e-5.
        let mut prev = (f64::INFINITY, f64::INFINITY);
        for n in [1, 4, 16, 64, 256] {
            let pieces = split(&c, n);
            let ka = 1.0 / clamped_tip(&pieces, &[2], &[1.0])[0];
            let kt = 1.0 / clamped_tip(&pieces, &[5], &[1.0])[0];
            let (ea, et) = ((ka - k_axial) / k_axial, (kt - k_torsion) / k_torsion);
            assert!(ea > 0.0 && et > 0.0, "Ritz values are stiffer: {ea} {et}");
            assert!(
                ea < prev.0 / 10.0 && et < prev.1 / 10.0,
                "n = {n}: {ea:e} {et:e} after {prev:?}"
            );
            prev = (ea, et);
        }
        assert!(prev.0 < 2e-5 && prev.1 < 2e-5, "256 cones: {prev:?}");
        // And the chain's mass is the cone's.
        let (_, m) = chain(&split(&c, 8), &[2]);
        assert!((m.sum() - mass).abs() < 1e-12 * mass);
    }

    #[test]
    fn two_layers_of_one_material_are_the_annulus_they_fill() {
        // A conical core 20→15 / 40→30 mm with a conical sleeve 40→30 / 60→45 mm, both steel and
        // both stiffening, is the one annulus 20→15 / 60→45 mm: M, K, G to 1e-12 relative.
        let steel = Material::steel();
        let whole = cone(0.04, [0.06, 0.045], [0.02, 0.015]);
        let stack = TimoshenkoShaft {
            length_m: 0.04,
            layers: vec![
                layer([0.04, 0.03], [0.02, 0.015], steel, true),
                layer([0.06, 0.045], [0.04, 0.03], steel, true),
            ],
        };
        let (a, b) = (stack.matrices(), whole.matrices());
        for (name, x, y) in [
            ("M", &a.mass, &b.mass),
            ("K", &a.stiffness, &b.stiffness),
            ("G", &a.gyroscopic, &b.gyroscopic),
        ] {
            let r = rel_diff(x, y);
            assert!(r < 1e-12, "{name}: {r:e}");
        }
    }

    #[test]
    fn a_mass_only_layer_changes_mass_not_stiffness() {
        // A shrink-fitted aluminium hub 50/160 mm on a 50 mm shaft, 80 mm long.
        let steel = Material::steel();
        let l = 0.08;
        let bare = element(0.05, 0.0, l);
        let hub = layer([0.16, 0.16], [0.05, 0.05], aluminium(), false);
        let with_hub = TimoshenkoShaft {
            length_m: l,
            layers: vec![layer([0.05, 0.05], [0.0, 0.0], steel, true), hub],
        };
        let (a, b) = (with_hub.matrices(), bare.matrices());
        assert_eq!(a.stiffness, b.stiffness, "K must not change");
        assert_eq!(with_hub.shear_parameter(), bare.shear_parameter());
        // M gains the hub's ∫ρA ds in every translation, G and the spin inertia its ∫ρJ ds.
        let area = PI * (0.16f64.powi(2) - 0.05f64.powi(2)) / 4.0;
        let polar = PI * (0.16f64.powi(4) - 0.05f64.powi(4)) / 32.0;
        let rho = aluminium().density_kg_m3;
        for d in [0, 1, 2] {
            let dm = quad(&(a.mass - b.mass), &rigid(d), &rigid(d));
            assert!(
                (dm - rho * area * l).abs() < 1e-12 * rho * area * l,
                "{d}: {dm}"
            );
        }
        let dj = quad(&(a.mass - b.mass), &rigid(5), &rigid(5));
        assert!((dj - rho * polar * l).abs() < 1e-12 * rho * polar * l);
        let (u, v) = rigid_tilts(l);
        let dg = quad(&(a.gyroscopic - b.gyroscopic), &u, &v);
        assert!((dg - rho * polar * l).abs() < 1e-12 * rho * polar * l);
    }

    #[test]
    fn two_material_stack_matches_hand_computed_properties() {
        // Solid steel core D = 50 mm with a bonded aluminium sleeve 50/70 mm, 60 mm long.
        let (steel, al) = (Material::steel(), aluminium());
        let l = 0.06;
        let e = TimoshenkoShaft {
            length_m: l,
            layers: vec![
                layer([0.05, 0.05], [0.0, 0.0], steel, true),
                layer([0.07, 0.07], [0.05, 0.05], al, true),
            ],
        };
        // By hand: A = π(D² − d²)/4, I = π(D⁴ − d⁴)/64, J = 2I.
        let (a_s, i_s) = (PI * 0.05f64.powi(2) / 4.0, PI * 0.05f64.powi(4) / 64.0);
        let (a_a, i_a) = (
            PI * (0.07f64.powi(2) - 0.05f64.powi(2)) / 4.0,
            PI * (0.07f64.powi(4) - 0.05f64.powi(4)) / 64.0,
        );
        let ea = 210e9 * a_s + 70e9 * a_a;
        let ei = 210e9 * i_s + 70e9 * i_a;
        let (g_s, g_a) = (210e9 / 2.6, 70e9 / 2.66);
        let gj = g_s * 2.0 * i_s + g_a * 2.0 * i_a;
        let rho_a = 7800.0 * a_s + 2700.0 * a_a;
        let rho_j = 7800.0 * 2.0 * i_s + 2700.0 * 2.0 * i_a;
        // Shear: Cowper for the envelope 0/70 mm (solid) with ν̄ = ΣGAν/ΣGA.
        let ga = g_s * a_s + g_a * a_a;
        let nu = (g_s * a_s * 0.3 + g_a * a_a * 0.33) / ga;
        let kga = 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu) * ga;
        let close = |got: f64, want: f64| (got - want).abs() < 1e-12 * want.abs();
        let s = e.section(0.5);
        for (name, got, want) in [
            ("EA", s.ea, ea),
            ("EI", s.ei, ei),
            ("GJ", s.gj, gj),
            ("κGA", s.kga, kga),
            ("ρA", s.rho_a, rho_a),
            ("ρJ", s.rho_j, rho_j),
            ("ρI", s.rho_i, rho_j / 2.0),
        ] {
            assert!(close(got, want), "{name}: {got} vs {want}");
        }
        // And the matrices carry them: EA = K_zz l, GJ = K_θzθz l, EI = K_θyθy l − K_xx l³/4
        // (from 12EI/((1+φ)l³) and (4+φ)EI/((1+φ)l)), κGA = 12EI/(φl²) with
        // φ = 12EI/(K_xx l³) − 1; mass and spin inertia from rigid motions.
        let em = e.matrices();
        let k = |r, c| em.stiffness[(r, c)];
        let ei_k = k(4, 4) * l - k(0, 0) * l.powi(3) / 4.0;
        let phi = 12.0 * ei_k / (k(0, 0) * l.powi(3)) - 1.0;
        let tol = |got: f64, want: f64| (got - want).abs() < 1e-10 * want.abs();
        assert!(tol(k(2, 2) * l, ea), "EA from K");
        assert!(tol(k(5, 5) * l, gj), "GJ from K");
        assert!(tol(ei_k, ei), "EI from K: {ei_k} vs {ei}");
        assert!(tol(12.0 * ei_k / (phi * l * l), kga), "κGA from K");
        assert!(tol(quad(&em.mass, &rigid(0), &rigid(0)), rho_a * l), "mass");
        assert!(
            tol(quad(&em.mass, &rigid(5), &rigid(5)), rho_j * l),
            "spin inertia"
        );
    }
}

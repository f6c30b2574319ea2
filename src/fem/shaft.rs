//! Two-node, 12-DOF Timoshenko shaft element with rotary inertia, gyroscopics,
//! axial and torsional motion (paper §2.2, eqs. 9–25; Nelson 1980).
//!
//! The matrices are integrated from the paper's shape functions (eqs. 13–21)
//! by Gauss quadrature, exact for these polynomials, rather than typed in:
//! the paper's appendix was damaged, and derivation keeps one source of truth.
//! Per-node DOF order x, y, z, θx, θy, θz; θy = ∂x/∂s − γ_xz, θx = −∂y/∂s + γ_yz.

use super::Matrix12;
use crate::model::Material;

/// Cross-section and material of one element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimoshenkoShaft {
    pub length_m: f64,
    pub outer_diameter_m: f64,
    pub inner_diameter_m: f64,
    pub material: Material,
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

/// 4-point Gauss–Legendre on [−1, 1]: exact to degree 7 (products here are degree ≤ 6).
const GAUSS: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_8),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_2),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_2),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_8),
];

impl TimoshenkoShaft {
    /// A = π(R² − r²).
    pub fn area_m2(&self) -> f64 {
        let (ro, ri) = (self.outer_diameter_m / 2.0, self.inner_diameter_m / 2.0);
        std::f64::consts::PI * (ro * ro - ri * ri)
    }

    /// Diametral area moment I = π(R⁴ − r⁴)/4; the polar one is 2I.
    pub fn area_moment_m4(&self) -> f64 {
        let (ro, ri) = (self.outer_diameter_m / 2.0, self.inner_diameter_m / 2.0);
        std::f64::consts::PI * (ro.powi(4) - ri.powi(4)) / 4.0
    }

    /// Shear coefficient of a hollow circular section (paper eq. 22; Cowper).
    pub fn shear_coefficient(&self) -> f64 {
        let nu = self.material.poisson_ratio;
        let m = self.inner_diameter_m / self.outer_diameter_m;
        let m2 = m * m;
        6.0 * (1.0 + nu) * (1.0 + m2).powi(2)
            / ((7.0 + 6.0 * nu) * (1.0 + m2).powi(2) + (20.0 + 12.0 * nu) * m2)
    }

    /// φ = 12EI / (κ G A l²) (paper eq. 21).
    pub fn shear_parameter(&self) -> f64 {
        let e = self.material.youngs_modulus_pa;
        let g = self.material.shear_modulus_pa;
        12.0 * e * self.area_moment_m4()
            / (self.shear_coefficient() * g * self.area_m2() * self.length_m.powi(2))
    }

    /// Shape functions (paper eqs. 13–20) and their derivatives at ξ = s/l.
    fn shape(&self, xi: f64) -> Shape {
        let l = self.length_m;
        let phi = self.shear_parameter();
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
    /// T = ½∫ρA(ẋ² + ẏ² + ż²) + ½∫ρI(θ̇x² + θ̇y²) + ½∫2ρI θ̇z², gyroscopic ∫2ρIΩ(θx θ̇y ...) giving
    /// G = ∫ 2ρI (N_θxᵀN_θy − N_θyᵀN_θx) ds, the distributed form of the rigid body's G (eq. 7);
    /// U = ½∫EI(θx′² + θy′²) + ½∫κGA(γxz² + γyz²) + ½∫EA z′² + ½∫G·2I θz′².
    pub fn matrices(&self) -> ElementMatrices {
        let l = self.length_m;
        let e = self.material.youngs_modulus_pa;
        let g = self.material.shear_modulus_pa;
        let rho = self.material.density_kg_m3;
        let a = self.area_m2();
        let i = self.area_moment_m4();
        let ip = 2.0 * i;
        let kga = self.shear_coefficient() * g * a;
        let mut m = Matrix12::zeros();
        let mut k = Matrix12::zeros();
        let mut gy = Matrix12::zeros();
        for &(t, w) in &GAUSS {
            let xi = 0.5 * (t + 1.0);
            let ds = 0.5 * w * l;
            let s = self.shape(xi);
            for r in 0..12 {
                for c in 0..12 {
                    m[(r, c)] += ds
                        * (rho * a * (s.x[r] * s.x[c] + s.y[r] * s.y[c] + s.z[r] * s.z[c])
                            + rho * i * (s.tx[r] * s.tx[c] + s.ty[r] * s.ty[c])
                            + rho * ip * s.tz[r] * s.tz[c]);
                    k[(r, c)] += ds
                        * (e * i * (s.dtx[r] * s.dtx[c] + s.dty[r] * s.dty[c])
                            + kga * (s.gxz[r] * s.gxz[c] + s.gyz[r] * s.gyz[c])
                            + e * a * s.dz[r] * s.dz[c]
                            + g * ip * s.dtz[r] * s.dtz[c]);
                    gy[(r, c)] += ds * rho * ip * (s.tx[r] * s.ty[c] - s.ty[r] * s.tx[c]);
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

    fn element(od: f64, id: f64, l: f64) -> TimoshenkoShaft {
        TimoshenkoShaft {
            length_m: l,
            outer_diameter_m: od,
            inner_diameter_m: id,
            material: Material::steel(),
        }
    }

    fn sym_eigenvalues(a: &Matrix12) -> Vec<f64> {
        let mut v: Vec<f64> = a.symmetric_eigen().eigenvalues.iter().copied().collect();
        v.sort_by(|p, q| p.total_cmp(q));
        v
    }

    #[test]
    fn mass_and_stiffness_symmetric_gyroscopic_skew() {
        for e in [
            element(0.05, 0.0, 0.1),
            element(0.08, 0.05, 0.02),
            element(0.02, 0.0, 0.5),
        ] {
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
        for e in [
            element(0.05, 0.0, 0.1),
            element(0.08, 0.05, 0.02),
            element(0.02, 0.0, 0.5),
        ] {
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
        let (l, ei): (f64, f64) = (1.0, 210e9 * e.area_moment_m4());
        let tol = 2e-4;
        let k = |r, c| em.stiffness[(r, c)] / (ei / l.powi(3));
        assert!((k(0, 0) - 12.0).abs() < 12.0 * tol);
        assert!((k(0, 4) - 6.0 * l).abs() < 6.0 * tol);
        assert!((k(4, 4) - 4.0 * l * l).abs() < 4.0 * tol);
        assert!((k(4, 10) - 2.0 * l * l).abs() < 2.0 * tol);
        // The y–z plane carries the opposite sign on the coupling terms.
        assert!((k(1, 3) + 6.0 * l).abs() < 6.0 * tol);
        let mt = 7800.0 * e.area_m2() * l / 420.0;
        let m = |r, c| em.mass[(r, c)] / mt;
        // Rotary inertia is negligible for this slender element.
        assert!((m(0, 0) - 156.0).abs() < 156.0 * tol);
        assert!((m(0, 6) - 54.0).abs() < 54.0 * tol);
        assert!((m(0, 10) + 13.0 * l).abs() < 13.0 * tol);
        // Axial and torsional rods: EA/l, GJ/l, ρAl/6 [2 1; 1 2].
        let ea = 210e9 * e.area_m2();
        assert!((em.stiffness[(2, 2)] - ea / l).abs() < 1e-9 * ea);
        assert!((em.stiffness[(2, 8)] + ea / l).abs() < 1e-9 * ea);
        assert!((em.mass[(2, 8)] - 7800.0 * e.area_m2() * l / 6.0).abs() < 1e-12);
        let gj = Material::steel().shear_modulus_pa * 2.0 * e.area_moment_m4();
        assert!((em.stiffness[(5, 11)] + gj / l).abs() < 1e-9 * gj);
    }

    #[test]
    fn shear_coefficient_of_solid_and_thin_sections() {
        // Solid: 6(1+ν)/(7+6ν); thin tube (m → 1): 2(1+ν)/(4+3ν).
        let nu: f64 = 0.3;
        let solid = element(0.05, 0.0, 0.1).shear_coefficient();
        assert!((solid - 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu)).abs() < 1e-12);
        let thin = element(0.05, 0.049999, 0.1).shear_coefficient();
        assert!((thin - 2.0 * (1.0 + nu) / (4.0 + 3.0 * nu)).abs() < 1e-4);
    }

    #[test]
    fn gyroscopic_matches_rigid_disk_sign() {
        // G[θx, θy] > 0, as the rigid body's J_p (paper eq. 7): forward whirl stiffens.
        let em = element(0.05, 0.0, 0.1).matrices();
        assert!(em.gyroscopic[(3, 4)] > 0.0);
        assert!(em.gyroscopic[(4, 3)] < 0.0);
        // Rigid tilts (θx = 1 with y = −s; θy = 1 with x = s) are reproduced exactly by the
        // shape functions, so uᵀGv = ∫ρ·2I ds = ρ·2I·l.
        let mut u = nalgebra::SVector::<f64, 12>::zeros();
        let mut v = nalgebra::SVector::<f64, 12>::zeros();
        u[3] = 1.0;
        u[9] = 1.0;
        u[7] = -0.1;
        v[4] = 1.0;
        v[10] = 1.0;
        v[6] = 0.1;
        let e = element(0.05, 0.0, 0.1);
        let expect = 7800.0 * 2.0 * e.area_moment_m4() * 0.1;
        let got = (u.transpose() * em.gyroscopic * v)[0];
        assert!(
            (got - expect).abs() < 1e-12 * expect.max(1.0),
            "{got} vs {expect}"
        );
    }
}

//! Involute gear geometry of one mesh and the ISO 6336-1 (method B) mesh stiffness.
//!
//! Owns the derived quantities a gear set needs (pitch and base radii, transverse
//! pressure angle, base helix angle, contact ratios) and the stiffness law; the
//! line-of-action vector and the matrices live in `fem::mesh`.

/// Geometry of one helix of a gear pair, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GearGeometry {
    pub teeth_a: u32,
    pub teeth_b: u32,
    pub normal_module_m: f64,
    pub normal_pressure_angle_rad: f64,
    /// Reference helix angle β (0 for spur).
    pub helix_angle_rad: f64,
    pub face_width_m: f64,
    pub profile_shift_a: f64,
    pub profile_shift_b: f64,
    /// Base radius of gear a given outright (an equivalent model's gear), instead of
    /// z m_n cos α_t / (2 cos β); the pitch radius then follows as r_b / cos α_t.
    pub base_radius_override_a_m: Option<f64>,
    /// As [`Self::base_radius_override_a_m`], for gear b.
    pub base_radius_override_b_m: Option<f64>,
}

impl GearGeometry {
    /// tan α_t = tan α_n / cos β.
    pub fn transverse_pressure_angle_rad(&self) -> f64 {
        (self.normal_pressure_angle_rad.tan() / self.helix_angle_rad.cos()).atan()
    }

    /// tan β_b = tan β · cos α_t.
    pub fn base_helix_angle_rad(&self) -> f64 {
        (self.helix_angle_rad.tan() * self.transverse_pressure_angle_rad().cos()).atan()
    }

    /// r = z m_n / (2 cos β), or r_b / cos α_t when the base radius is given.
    pub fn pitch_radius_a_m(&self) -> f64 {
        self.pitch_radius(self.teeth_a, self.base_radius_override_a_m)
    }

    /// r = z m_n / (2 cos β), or r_b / cos α_t when the base radius is given.
    pub fn pitch_radius_b_m(&self) -> f64 {
        self.pitch_radius(self.teeth_b, self.base_radius_override_b_m)
    }

    fn pitch_radius(&self, teeth: u32, base_override_m: Option<f64>) -> f64 {
        match base_override_m {
            Some(rb) => rb / self.transverse_pressure_angle_rad().cos(),
            None => teeth as f64 * self.normal_module_m / (2.0 * self.helix_angle_rad.cos()),
        }
    }

    /// r_b = r cos α_t, or the given base radius.
    pub fn base_radius_a_m(&self) -> f64 {
        self.base_radius_override_a_m
            .unwrap_or_else(|| self.pitch_radius_a_m() * self.transverse_pressure_angle_rad().cos())
    }

    /// r_b = r cos α_t, or the given base radius.
    pub fn base_radius_b_m(&self) -> f64 {
        self.base_radius_override_b_m
            .unwrap_or_else(|| self.pitch_radius_b_m() * self.transverse_pressure_angle_rad().cos())
    }

    /// Ω_b / Ω_a of the pair: rolling without slip on the base circles,
    /// r_b,a Ω_a = −r_b,b Ω_b (external mesh: opposite directions). With one module
    /// it is −z_a/z_b.
    pub fn speed_ratio_b_over_a(&self) -> f64 {
        -self.base_radius_a_m() / self.base_radius_b_m()
    }

    /// Working transverse pressure angle from inv α_wt = inv α_t + 2 tan α_n (x_a + x_b)/(z_a + z_b),
    /// solved by Newton iteration.
    pub fn working_pressure_angle_rad(&self) -> f64 {
        let inv = |a: f64| a.tan() - a;
        let at = self.transverse_pressure_angle_rad();
        let target = inv(at)
            + 2.0
                * self.normal_pressure_angle_rad.tan()
                * (self.profile_shift_a + self.profile_shift_b)
                / (self.teeth_a + self.teeth_b) as f64;
        let mut a = at;
        for _ in 0..50 {
            // d/da inv(a) = tan²a
            let step = (inv(a) - target) / a.tan().powi(2).max(1e-12);
            a -= step;
            if step.abs() < 1e-15 {
                break;
            }
        }
        a
    }

    /// Transverse contact ratio ε_α with standard addenda h_a = m_n (1 + x).
    pub fn transverse_contact_ratio(&self) -> f64 {
        let awt = self.working_pressure_angle_rad();
        let (rb_a, rb_b) = (self.base_radius_a_m(), self.base_radius_b_m());
        let centre = (rb_a + rb_b) / awt.cos();
        let ra_a = self.pitch_radius_a_m() + self.normal_module_m * (1.0 + self.profile_shift_a);
        let ra_b = self.pitch_radius_b_m() + self.normal_module_m * (1.0 + self.profile_shift_b);
        let pbt = std::f64::consts::PI
            * self.normal_module_m
            * self.transverse_pressure_angle_rad().cos()
            / self.helix_angle_rad.cos();
        ((ra_a * ra_a - rb_a * rb_a).sqrt() + (ra_b * ra_b - rb_b * rb_b).sqrt()
            - centre * awt.sin())
            / pbt
    }

    /// Overlap ratio ε_β = b sin β / (π m_n).
    pub fn overlap_ratio(&self) -> f64 {
        self.face_width_m * self.helix_angle_rad.sin().abs()
            / (std::f64::consts::PI * self.normal_module_m)
    }

    /// Virtual tooth numbers z_n = z / (cos² β_b cos β) (ISO 6336-1).
    pub fn virtual_teeth(&self) -> (f64, f64) {
        let f = self.base_helix_angle_rad().cos().powi(2) * self.helix_angle_rad.cos();
        (self.teeth_a as f64 / f, self.teeth_b as f64 / f)
    }
}

/// ISO 6336-1 method B mesh stiffness of one helix, evaluated once from the geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iso6336Stiffness {
    /// Theoretical single stiffness c′_th, N/(mm·µm).
    pub single_theoretical: f64,
    /// Single stiffness c′ at full load, N/(mm·µm).
    pub single: f64,
    /// Mean mesh stiffness per face width c_γα at full load, N/(mm·µm).
    pub mesh_per_width: f64,
    pub face_width_m: f64,
    pub base_helix_angle_rad: f64,
    pub application_factor: f64,
    /// Floor of the line load in the load law, N/mm.
    pub min_line_load_n_per_mm: f64,
}

/// Inputs of [`Iso6336Stiffness::new`] beyond the geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iso6336Options {
    /// h_fP / m_n.
    pub dedendum_factor: f64,
    /// ε_α, or `None` to compute it from the geometry.
    pub transverse_contact_ratio: Option<f64>,
    pub application_factor: f64,
    /// C_R.
    pub blank_factor: f64,
    pub min_line_load_n_per_mm: f64,
}

impl Default for Iso6336Options {
    fn default() -> Self {
        Self {
            dedendum_factor: 1.25,
            transverse_contact_ratio: None,
            application_factor: 1.0,
            blank_factor: 1.0,
            min_line_load_n_per_mm: 10.0,
        }
    }
}

/// C1…C9 of ISO 6336-1 eq. for q′ (mm·µm/N).
const ISO_Q_COEFFS: [f64; 9] = [
    0.04723, 0.15551, 0.25791, -0.00635, -0.11654, -0.00193, -0.24188, 0.00529, 0.00182,
];

impl Iso6336Stiffness {
    /// c′_th = 1/q′, c′ = c′_th C_M C_R C_B cos β, c_γα = c′ (0.75 ε_α + 0.25) (ISO 6336-1 method B).
    pub fn new(g: &GearGeometry, opts: &Iso6336Options) -> Self {
        let (zn1, zn2) = g.virtual_teeth();
        let (x1, x2) = (g.profile_shift_a, g.profile_shift_b);
        let c = ISO_Q_COEFFS;
        let q = c[0]
            + c[1] / zn1
            + c[2] / zn2
            + c[3] * x1
            + c[4] * x1 / zn1
            + c[5] * x2
            + c[6] * x2 / zn2
            + c[7] * x1 * x1
            + c[8] * x2 * x2;
        let single_theoretical = 1.0 / q;
        // C_M = 0.8 (theory vs measured), C_B from the basic rack.
        let alpha_pn_deg = g.normal_pressure_angle_rad.to_degrees();
        let c_b = (1.0 + 0.5 * (1.2 - opts.dedendum_factor)) * (1.0 - 0.02 * (20.0 - alpha_pn_deg));
        let single = single_theoretical * 0.8 * opts.blank_factor * c_b * g.helix_angle_rad.cos();
        let eps_alpha = opts
            .transverse_contact_ratio
            .unwrap_or_else(|| g.transverse_contact_ratio());
        Self {
            single_theoretical,
            single,
            mesh_per_width: single * (0.75 * eps_alpha + 0.25),
            face_width_m: g.face_width_m,
            base_helix_angle_rad: g.base_helix_angle_rad(),
            application_factor: opts.application_factor,
            min_line_load_n_per_mm: opts.min_line_load_n_per_mm,
        }
    }

    /// Load factor of ISO 6336-1: (F_t K_A / b / 100 N/mm)^0.25 below 100 N/mm, else 1.
    pub fn load_factor(&self, tangential_force_n: f64) -> f64 {
        let line_load =
            tangential_force_n.abs() * self.application_factor / (self.face_width_m * 1e3);
        let w = line_load.max(self.min_line_load_n_per_mm);
        if w < 100.0 {
            (w / 100.0).powf(0.25)
        } else {
            1.0
        }
    }

    /// Mean mesh stiffness along the tooth normal, N/m, at a transverse tangential force.
    ///
    /// ISO's c_γα is a transverse stiffness (force and deflection along the transverse
    /// line of action); the mesh coordinate here is along the tooth normal, where
    /// F_n = F_t / cos β_b and δ_n = δ_t cos β_b, so k_n = k_t / cos² β_b.
    pub fn normal_stiffness_n_per_m(&self, tangential_force_n: f64) -> f64 {
        // N/(mm·µm) = 1e9 N/m per m of face width.
        let k_t =
            self.mesh_per_width * 1e9 * self.face_width_m * self.load_factor(tangential_force_n);
        k_t / self.base_helix_angle_rad.cos().powi(2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ISO/TR 6336-30 example 1 (as quoted in the rotordynamics notes).
    fn iso_example() -> GearGeometry {
        GearGeometry {
            teeth_a: 17,
            teeth_b: 103,
            normal_module_m: 8e-3,
            normal_pressure_angle_rad: 20f64.to_radians(),
            helix_angle_rad: 15.8f64.to_radians(),
            face_width_m: 0.1,
            profile_shift_a: 0.145,
            profile_shift_b: 0.0,
            base_radius_override_a_m: None,
            base_radius_override_b_m: None,
        }
    }

    #[test]
    fn iso_6336_example_single_and_mesh_stiffness() {
        let g = iso_example();
        // The example's basic rack has h_fP/m_n = 1.4 (C_B = 0.9) and ε_α = 1.549.
        let opts = Iso6336Options {
            dedendum_factor: 1.4,
            transverse_contact_ratio: Some(1.5492),
            ..Default::default()
        };
        let s = Iso6336Stiffness::new(&g, &opts);
        assert!(
            (s.single_theoretical - 17.856).abs() < 0.005,
            "c'_th = {}",
            s.single_theoretical
        );
        assert!((s.single - 12.370).abs() < 0.005, "c' = {}", s.single);
        assert!(
            (s.mesh_per_width - 17.465).abs() < 0.01,
            "c_ga = {}",
            s.mesh_per_width
        );
    }

    #[test]
    fn load_factor_follows_the_quarter_power_law_below_100_n_per_mm() {
        let s = Iso6336Stiffness::new(&iso_example(), &Iso6336Options::default());
        // 100 mm face: 10 kN is 100 N/mm (factor 1), 2.5 kN is 25 N/mm (factor 0.5^0.5).
        assert!((s.load_factor(10_000.0) - 1.0).abs() < 1e-12);
        assert!((s.load_factor(2_500.0) - 0.25f64.powf(0.25)).abs() < 1e-12);
        assert!(
            (s.load_factor(0.0) - 0.1f64.powf(0.25)).abs() < 1e-12,
            "floor at 10 N/mm"
        );
    }

    #[test]
    fn spur_geometry_reduces_to_textbook_values() {
        let g = GearGeometry {
            teeth_a: 20,
            teeth_b: 40,
            normal_module_m: 2e-3,
            normal_pressure_angle_rad: 20f64.to_radians(),
            helix_angle_rad: 0.0,
            face_width_m: 0.02,
            profile_shift_a: 0.0,
            profile_shift_b: 0.0,
            base_radius_override_a_m: None,
            base_radius_override_b_m: None,
        };
        assert!((g.pitch_radius_a_m() - 0.02).abs() < 1e-15);
        assert!((g.base_radius_b_m() - 0.04 * 20f64.to_radians().cos()).abs() < 1e-15);
        assert_eq!(g.base_helix_angle_rad(), 0.0);
        // ε_α of a 20/40 pair, m 2, α 20°, standard addenda: 1.635 by hand from the tip, base and centre distance.
        let eps = g.transverse_contact_ratio();
        assert!((eps - 1.6352).abs() < 1e-3, "eps_alpha = {eps}");
    }
}

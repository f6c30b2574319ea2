//! Rigid body at a node: disk, coupling or gear (paper §2.1, eqs. 5–7).

use super::Matrix6;
use crate::model::RigidBody;

/// M = diag(m, m, m, J_d, J_d, J_p) (eq. 6).
pub fn mass(body: &RigidBody) -> Matrix6 {
    let m = body.mass_kg;
    Matrix6::from_diagonal(&nalgebra::SVector::<f64, 6>::from([
        m,
        m,
        m,
        body.diametral_inertia_kg_m2,
        body.diametral_inertia_kg_m2,
        body.polar_inertia_kg_m2,
    ]))
}

/// Gyroscopic matrix per unit spin speed: G[θx, θy] = J_p, G[θy, θx] = −J_p (eq. 7).
///
/// Sign checked by physics: with M q̈ + Ω G q̇ + K q = 0 the forward whirl of a
/// spinning disk stiffens with Ω (Euler's equations, H = J_p Ω n + J_d ω⊥).
pub fn gyroscopic(body: &RigidBody) -> Matrix6 {
    let mut g = Matrix6::zeros();
    g[(3, 4)] = body.polar_inertia_kg_m2;
    g[(4, 3)] = -body.polar_inertia_kg_m2;
    g
}

//! The whole linear-response measurement of one frozen state (docs/model.md, "Linear response"): backbone,
//! matrices, G*(ω) on a grid, τ_r and the reference moduli.

use super::backbone::{Backbone, BackboneError};
use super::matrices::{Damping, damping, stiffness};
use super::modulus::{
    ModulusError, affine_modulus, complex_modulus, contact_high_frequency, is_stable_minimum, relaxation_time,
    static_modulus,
};
use crate::engine::foam::Foam;
use faer::c64;

/// What to measure.
#[derive(Clone, Debug, PartialEq)]
pub struct ResponseSpec {
    pub omegas: Vec<f64>,
    pub damping: Damping,
    /// FIRE target max|F| / mean contact force before the backbone is taken.
    pub ftol: f64,
    pub contact_tol: f64,
    /// Verlet skin (a length) for the force balance.
    pub skin: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Response {
    pub omegas: Vec<f64>,
    pub g: Vec<c64>,
    pub tau_r: Option<f64>,
    pub g_static: f64,
    pub g_aff: f64,
    /// Contact damping's G'(∞) and η_∞ (NaN under mean-field drag).
    pub g_inf: f64,
    pub eta_inf: f64,
    pub n_backbone: usize,
    pub z: f64,
    pub pressure: f64,
    /// max|F| / mean contact force reached by the force balance.
    pub residual: f64,
    /// A stable minimum (positive definite stiffness with translations pinned); a saddle's
    /// moduli are not those of a solid.
    pub stable: bool,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ResponseError {
    #[error(transparent)]
    Backbone(#[from] BackboneError),
    #[error(transparent)]
    Modulus(#[from] ModulusError),
}

pub fn respond(foam: &Foam, f0: f64, spec: &ResponseSpec) -> Result<Response, ResponseError> {
    let (bb, _) = Backbone::of(foam, f0, spec.skin, spec.contact_tol, spec.ftol)?;
    let k = stiffness(&bb);
    let b = damping(&bb, spec.damping);
    let g = complex_modulus(&k, &b, spec.damping, bb.volume, &spec.omegas)?;
    let (g_inf, eta_inf) = match spec.damping {
        Damping::Contact { .. } => contact_high_frequency(&k, &b, bb.volume)?,
        Damping::MeanField { .. } => (f64::NAN, f64::NAN),
    };
    Ok(Response {
        tau_r: relaxation_time(&spec.omegas, &g),
        omegas: spec.omegas.clone(),
        g,
        g_static: static_modulus(&k, bb.volume)?,
        g_aff: affine_modulus(&k, bb.volume),
        g_inf,
        eta_inf,
        n_backbone: bb.len(),
        z: bb.z(),
        pressure: bb.pressure(),
        residual: bb.relax.residual,
        stable: is_stable_minimum(&k)?,
    })
}

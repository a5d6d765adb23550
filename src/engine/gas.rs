//! Gas exchange between bubbles (docs/model.md, "Gas exchange"): the thin-film term and the
//! continuous-phase (mean-field) term with its reference radius R_c.

use super::foam::Foam;
use super::simd::Exec;
use super::space::PeriodicBox;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Reference radius R_c of the continuous-phase term (docs/model.md, "Gas exchange").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MeanField {
    /// R_c = 1/⟨1/R⟩ (GDJ). Conserves gas exactly. *Ours, default.*
    #[default]
    Harmonic,
    /// R_c = ⟨R⟩ as printed in Khakalo et al. 2018. Loses gas; the drift is reported.
    Arithmetic,
    /// Free-perimeter weighted form of the group's later GPU code. Conserves exactly.
    FreePerimeter,
}

impl MeanField {
    pub fn name(self) -> &'static str {
        match self {
            MeanField::Harmonic => "harmonic",
            MeanField::Arithmetic => "arithmetic",
            MeanField::FreePerimeter => "free_perimeter",
        }
    }
}

/// Thin-film flux into bubble i from its contact j through a film of "area" (chord) A,
/// K A (1/R_j − 1/R_i), from the inverse radii. Antisymmetric: bubble j receives the negative.
#[inline]
pub fn film_flux(k: f64, a: f64, inv_ri: f64, inv_rj: f64) -> f64 {
    k * a * (inv_rj - inv_ri)
}

/// Constants of the continuous-phase term.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContinuousPhase {
    pub form: MeanField,
    /// K (gas exchange constant, mechanical time units).
    pub k: f64,
    pub kappa: f64,
    /// R̄, the mean initial radius.
    pub mean_radius: f64,
}

/// The mean-field reference 1/R_c (or 1/ρ for `free_perimeter`), computed from the same
/// weights the term uses so that the conserving forms conserve to round-off.
/// `inv_r` holds 1/R_i.
pub fn reference_inverse_radius(form: MeanField, radius: &[f64], inv_r: &[f64], free_perimeter: &[f64]) -> f64 {
    let n = radius.len() as f64;
    match form {
        MeanField::Harmonic => inv_r.iter().sum::<f64>() / n,
        MeanField::Arithmetic => n / radius.iter().sum::<f64>(),
        MeanField::FreePerimeter => {
            let (mut num, mut den) = (0.0, 0.0);
            for (&ir, &f) in inv_r.iter().zip(free_perimeter) {
                num += f * ir;
                den += f;
            }
            if den > 0.0 { num / den } else { 0.0 }
        }
    }
}

/// Free perimeter F_i = max(0, 2π R_i − Σ_j A_ij) of a bubble whose films cover `covered`.
#[inline]
pub fn free_perimeter(radius: f64, covered: f64) -> f64 {
    (2.0 * PI * radius - covered).max(0.0)
}

impl ContinuousPhase {
    /// Add the continuous-phase term to `dvol` for bubbles of these radii in `bx` (whose gas
    /// fraction it needs); `inv_r` holds 1/R_i; `free_perimeter` is only read by the
    /// `free_perimeter` form. `exec` says how the per-bubble pass runs, not what it gives.
    pub fn add(
        &self,
        exec: Exec,
        radius: &[f64],
        bx: &PeriodicBox,
        inv_r: &[f64],
        free_perimeter: &[f64],
        dvol: &mut [f64],
    ) {
        if self.kappa == 0.0 || radius.is_empty() {
            return;
        }
        // the sums stay serial: their order is their bits
        let inv_rc = reference_inverse_radius(self.form, radius, inv_r, free_perimeter);
        match self.form {
            MeanField::Harmonic | MeanField::Arithmetic => {
                // 2π R̄ κ (1 − φ) K (1/R_c − 1/R_i)
                let phi = Foam::phi_of(radius, bx);
                let c = 2.0 * PI * self.mean_radius * self.kappa * (1.0 - phi) * self.k;
                exec.each(&mut dvol[..inv_r.len()], |k, dv| {
                    *dv += c * (inv_rc - inv_r[k]);
                    true
                });
            }
            MeanField::FreePerimeter => {
                // K κ (⟨P⟩₀/⟨P⟩) F_i (1/ρ − 1/R_i), ⟨P⟩₀ = 2π R̄
                let mean_p = 2.0 * PI * radius.iter().sum::<f64>() / radius.len() as f64;
                let c = self.k * self.kappa * (2.0 * PI * self.mean_radius) / mean_p;
                exec.each(&mut dvol[..inv_r.len()], |k, dv| {
                    *dv += c * free_perimeter[k] * (inv_rc - inv_r[k]);
                    true
                });
            }
        }
    }
}

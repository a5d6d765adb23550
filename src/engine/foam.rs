//! The state of a foam (docs/model.md, "State"): bubbles in a periodic box.
//! Volumes are the integrated variables; radii are derived from them and kept in sync.

use super::space::PeriodicBox;
use std::f64::consts::PI;

#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Foam {
    pub bx: PeriodicBox,
    pub pos: Vec<[f64; 2]>,
    /// Bubble "volumes" (areas in 2D), V = π R².
    pub vol: Vec<f64>,
    /// Radii, always `radius_of(vol)`.
    pub radius: Vec<f64>,
    /// Stable bubble identities (indices shift when bubbles vanish).
    pub id: Vec<u32>,
}

#[inline]
pub fn radius_of(v: f64) -> f64 {
    (v / PI).sqrt()
}

#[inline]
pub fn volume_of(r: f64) -> f64 {
    PI * r * r
}

impl Foam {
    pub fn new(bx: PeriodicBox, pos: Vec<[f64; 2]>, radius: Vec<f64>) -> Self {
        assert_eq!(pos.len(), radius.len());
        let vol: Vec<f64> = radius.iter().map(|&r| volume_of(r)).collect();
        let radius = vol.iter().map(|&v| radius_of(v)).collect();
        let id = (0..pos.len() as u32).collect();
        Foam {
            bx,
            pos,
            vol,
            radius,
            id,
        }
    }

    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Total gas volume Σ V_i (the conserved quantity of docs/model.md, "Gas exchange").
    pub fn total_volume(&self) -> f64 {
        self.vol.iter().sum()
    }

    /// Gas fraction φ = Σ V_i / (Lx Ly) of this foam.
    pub fn phi(&self) -> f64 {
        Foam::phi_of(&self.radius, &self.bx)
    }

    /// Gas fraction φ = Σ π R_i² / (Lx Ly): the one definition, also used on the radii of an
    /// integrator stage, which are not a `Foam`.
    pub fn phi_of(radius: &[f64], bx: &PeriodicBox) -> f64 {
        radius.iter().map(|&r| volume_of(r)).sum::<f64>() / bx.area()
    }

    pub fn sync_radii(&mut self) {
        for (r, &v) in self.radius.iter_mut().zip(&self.vol) {
            *r = radius_of(v);
        }
    }
}

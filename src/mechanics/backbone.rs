//! The backbone of a frozen packing (docs/model.md, "Linear response"): brought to force balance, rattlers
//! removed (docs/model.md, "Structure"), contacts listed with the separations r_ij = r_j − r_i.

use crate::engine::energy::Overlap;
use crate::engine::foam::Foam;
use crate::engine::minimize::{Fire, RelaxReport, Relaxation};
use crate::engine::partition::{BoxTooSmall, NeighbourList};
use crate::engine::structure::{RattlerRule, contacts, edges};

/// One backbone contact in backbone numbering.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    pub i: usize,
    pub j: usize,
    /// r_ij⁰ = r_j − r_i (minimum image).
    pub rij: [f64; 2],
    /// R_i + R_j.
    pub sum_r: f64,
}

impl Contact {
    /// The pair kernel at this contact's separation.
    pub fn overlap(&self) -> Overlap {
        Overlap::at(self.rij[0], self.rij[1], self.sum_r)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Backbone {
    /// Backbone bubbles' indices in the foam.
    pub members: Vec<usize>,
    pub contacts: Vec<Contact>,
    /// Box area V.
    pub volume: f64,
    /// Force scale F0 (pair stiffness k = F0 / (R_i + R_j)).
    pub f0: f64,
    /// Relaxation that preceded it.
    pub relax: RelaxReport,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BackboneError {
    #[error(transparent)]
    Box(#[from] BoxTooSmall),
    #[error("the packing has no backbone: every bubble is a rattler (unjammed)")]
    Empty,
}

impl Backbone {
    /// Freeze the radii, minimise with FIRE to `ftol` (max|F| relative to the mean contact
    /// force), and keep the rattler-free contact network.
    pub fn of(foam: &Foam, f0: f64, skin: f64, contact_tol: f64, ftol: f64) -> Result<(Backbone, Foam), BackboneError> {
        let mut foam = foam.clone();
        let mut list = NeighbourList::new(skin);
        let relax = Fire {
            ftol,
            max_iter: 500_000,
            ..Fire::default()
        }
        .minimize(f0, &mut foam, &mut list)?;
        list.build(&foam.pos, &foam.radius, &foam.bx)?;
        let c = contacts(&foam.pos, &foam.radius, &foam.bx, &list.pairs, contact_tol);
        let rule = RattlerRule::find(foam.len(), &edges(&c));
        let mut index = vec![usize::MAX; foam.len()];
        let mut members = vec![];
        for (k, &r) in rule.rattler.iter().enumerate() {
            if !r {
                index[k] = members.len();
                members.push(k);
            }
        }
        if members.is_empty() {
            return Err(BackboneError::Empty);
        }
        // contacts among non-rattlers; a pair's separation is r_a − r_b, docs/model.md, "Linear response"'s
        // r_ab is r_b − r_a
        let out = c
            .iter()
            .filter(|p| index[p.i as usize] != usize::MAX && index[p.j as usize] != usize::MAX)
            .map(|p| {
                let [dx, dy] = p.separation(&foam.pos, &foam.bx);
                Contact {
                    i: index[p.i as usize],
                    j: index[p.j as usize],
                    rij: [-dx, -dy],
                    sum_r: foam.radius[p.i as usize] + foam.radius[p.j as usize],
                }
            })
            .collect();
        Ok((
            Backbone {
                members,
                contacts: out,
                volume: foam.bx.area(),
                f0,
                relax,
            },
            foam,
        ))
    }

    pub fn len(&self) -> usize {
        self.members.len()
    }

    pub fn is_empty(&self) -> bool {
        self.members.is_empty()
    }

    /// Mean coordination of the backbone.
    pub fn z(&self) -> f64 {
        2.0 * self.contacts.len() as f64 / self.len() as f64
    }

    /// Pressure p = Σ f r / (2V) over backbone contacts (docs/model.md, "Linear response").
    pub fn pressure(&self) -> f64 {
        self.contacts
            .iter()
            .map(|c| {
                let o = c.overlap();
                o.force(self.f0) * o.d
            })
            .sum::<f64>()
            / (2.0 * self.volume)
    }
}

//! Vanishing bubbles (docs/model.md, "Vanishing bubbles"): removal below a threshold, with the removed gas
//! redistributed to the survivors in proportion to their radii so that Σ V is unchanged.

use super::foam::{Foam, radius_of};
use super::params::RemovalBy;

/// Marks a removed bubble in the index map of `remove_vanishing`.
pub const REMOVED: u32 = u32::MAX;

/// Remove every bubble under the threshold; returns how many were removed. `new_index`
/// receives, for every old index, the new one or `REMOVED` (left empty when none goes).
#[allow(clippy::needless_range_loop)] // parallel arrays compacted in place
pub fn remove_vanishing(foam: &mut Foam, by: RemovalBy, threshold: f64, new_index: &mut Vec<u32>) -> usize {
    new_index.clear();
    let below = |v: f64| match by {
        RemovalBy::Volume => v < threshold,
        RemovalBy::Radius => radius_of(v) < threshold,
    };
    if !foam.vol.iter().any(|&v| below(v)) {
        return 0;
    }
    let n0 = foam.len();
    let mut removed_volume = 0.0;
    let mut keep = 0;
    new_index.resize(n0, REMOVED);
    for k in 0..n0 {
        if below(foam.vol[k]) {
            removed_volume += foam.vol[k];
        } else {
            new_index[k] = keep as u32;
            foam.pos[keep] = foam.pos[k];
            foam.vol[keep] = foam.vol[k];
            foam.radius[keep] = foam.radius[k];
            foam.id[keep] = foam.id[k];
            keep += 1;
        }
    }
    foam.pos.truncate(keep);
    foam.vol.truncate(keep);
    foam.radius.truncate(keep);
    foam.id.truncate(keep);
    if keep > 0 {
        // ΔV_j = V_removed R_j / Σ_k R_k
        let sum_r: f64 = foam.radius.iter().sum();
        for (v, &r) in foam.vol.iter_mut().zip(&foam.radius) {
            *v += removed_volume * r / sum_r;
        }
        foam.sync_radii();
    }
    n0 - keep
}

//! `fit_directory`: every fit of a results directory, in four steps — load the tables,
//! fit each replica, summarise each grid point, then fit across grid points.

use super::arrest::{ARREST, Rule, STOPPED, Tally, boundary_row, fraction_row, heun_stop_vouched, stopped};
use super::jamming_summary::{EventTimes, beta_collapse, brackets, divergence_rows};
use super::load::{GridKey, GroupKey, load};
use super::point::{Group, scaling_rows, summarise_point};
use super::replica::fit_replica;
use crate::store::fits::{FitRow, LocalSlope};
use std::collections::BTreeMap;
use std::path::Path;

use super::censoring::Censoring;
use crate::store::fits::quantity;

/// Fit everything in a results directory; also returns the local slopes.
/// `phi_c` fixes φ_c for the β collapse; otherwise the divergence fit's φ_c is used.
pub fn fit_directory(
    dir: &Path,
    bootstrap: usize,
    seed: u64,
    phi_c: Option<f64>,
    censoring: Censoring,
) -> Result<(Vec<FitRow>, Vec<LocalSlope>), String> {
    let series = load(dir)?;
    let mut rows = vec![];
    let mut slopes = vec![];
    // one group per grid point: replicas of two points are never pooled
    let mut groups: BTreeMap<GroupKey, Group> = BTreeMap::new();
    for s in &series {
        fit_replica(s, groups.entry(s.key.group()).or_default(), &mut rows, &mut slopes);
    }
    // fits across φ run per family: the points that differ in φ alone, at one κ
    let mut classes: BTreeMap<(String, u64), Vec<(f64, &'static str)>> = BTreeMap::new();
    let mut kappa0: BTreeMap<String, EventTimes> = BTreeMap::new();
    for (gi, (gk, g)) in groups.iter().enumerate() {
        let key = GridKey::from_group(gk);
        let (point_rows, class) = summarise_point(&key, g, censoring, seed.wrapping_add(gi as u64));
        rows.extend(point_rows);
        let family = key.phi_family();
        classes
            .entry((family.clone(), key.kappa.to_bits()))
            .or_default()
            .push((key.phi, class));
        if key.kappa == 0.0 {
            let d = kappa0.entry(family).or_default();
            let e = d.entry(key.phi.to_bits()).or_insert((key.phi, vec![], vec![]));
            e.1.extend(g.events_of(quantity::TAU_C));
            e.2.extend(g.events_of(quantity::TAU_C_NR));
        }
    }
    // the engine's arrest (quasistatic replicas), and the record's rule (every replica)
    rows.extend(stop_rows(
        &series,
        &ARREST,
        |s| s.quasistatic.then(|| s.end_reason == "arrested"),
        |_| false,
    ));
    rows.extend(stop_rows(
        &series,
        &STOPPED,
        |s| {
            let last = s.ts.t.len().checked_sub(1)?;
            let exchange = s.ts.film[last] + s.ts.continuous[last];
            Some(stopped(&s.end_reason, exchange, s.ts.n[last], s.mean_radius))
        },
        |s| !heun_stop_vouched(s.heun_tol),
    ));
    rows.extend(scaling_rows(dir, &series)?);
    for ((family, kb), classes) in &classes {
        rows.extend(brackets(&GridKey::family(family, f64::from_bits(*kb)), classes));
    }
    for (family, d) in kappa0.iter().filter(|(_, d)| d.len() >= 4) {
        for (suffix, pick) in [("", 1usize), ("_nr", 2usize)] {
            let samples: Vec<(f64, Vec<_>)> = d
                .values()
                .map(|(p, a, b)| (*p, if pick == 1 { a.clone() } else { b.clone() }))
                .collect();
            let key = GridKey::family(family, 0.0);
            rows.extend(divergence_rows(&key, &samples, suffix, bootstrap, seed, censoring));
        }
    }
    let mech = dir.join("mechanics");
    if mech.is_dir() {
        let fitted = rows
            .iter()
            .find(|r| r.quantity == quantity::PHI_C && r.value.is_finite())
            .map(|r| r.value);
        rows.push(beta_collapse(dir, &mech, phi_c.or(fitted), &series)?);
    }
    Ok((rows, slopes))
}

/// Where coarsening stops by `rule`: the fraction per grid point, and the boundary per
/// family of points across φ. `stopped` says whether a replica stopped, or None when the
/// rule does not apply to it (it is then not counted); `doubtful` whether a stop of it is
/// one the rule cannot vouch for (named in the rows' notes).
fn stop_rows(
    series: &[super::load::ReplicaData],
    rule: &Rule,
    stopped: impl Fn(&super::load::ReplicaData) -> Option<bool>,
    doubtful: impl Fn(&super::load::ReplicaData) -> bool,
) -> Vec<FitRow> {
    let mut points: BTreeMap<GroupKey, Tally> = BTreeMap::new();
    for s in series {
        let Some(yes) = stopped(s) else { continue };
        let t = points.entry(s.key.group()).or_default();
        t.total += 1;
        t.stopped += usize::from(yes);
        t.doubtful += usize::from(yes && doubtful(s));
    }
    let mut rows = vec![];
    let mut families: BTreeMap<(String, u64), Vec<(f64, Tally)>> = BTreeMap::new();
    for (gk, t) in &points {
        let key = GridKey::from_group(gk);
        rows.push(fraction_row(rule, &key, *t));
        families
            .entry((key.phi_family(), key.kappa.to_bits()))
            .or_default()
            .push((key.phi, *t));
    }
    for ((family, kb), mut pts) in families {
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        rows.push(boundary_row(rule, &GridKey::family(&family, f64::from_bits(kb)), &pts));
    }
    rows
}

//! Expansion of a manifest into replicas, with identities and seeds (id scheme v2):
//!
//! - seed = the first 8 bytes (little endian) of BLAKE3("wetfoam-seed-v2\n" + pairing +
//!   "\n" + sweep seed + "\n" + key + "\nreplica=" + index), where the key is the TOML of
//!   the parameters the preparation reads (pairing "preparation", the default) or of every
//!   parameter (pairing "none"), seed excluded. Paired replicas of points that differ only
//!   after the preparation (κ, ε_K, dynamics, …) thus start from the same packing.
//! - run_id = first 16 hex digits of BLAKE3("wetfoam-replica-v2\n" + TOML of the parameters
//!   with seed = 0 + the output schedule + the mechanics settings + "\nseed=" + seed +
//!   "\nreplica=" + index): it covers everything that shapes the replica's tables, so an
//!   edited manifest makes new replicas, and adding grid points or replicas never changes
//!   an existing id.
use super::manifest::{AxisValue, Manifest, ManifestError, MechanicsSpec, Pairing, canonical_f64};
use crate::engine::observe::Schedule;
use crate::engine::params::{DEFAULT_EPS_K, DynamicsMode, Integrator, ModelParams};

/// Cost of a unit of t* in the quasistatic mode over the overdamped mode at the default
/// ε_K, growing with the bubble count: `wetfoam bench --per-t-star` measured 2.1, 4.2 and
/// 12.4 at N = 500, 2000 and 10 000 (docs/quasistatic.md), which 2.1 (N/500)^0.6 follows.
fn quasistatic_cost_ratio(n: usize) -> f64 {
    2.1 * (n as f64 / 500.0).powf(0.6)
}

/// How RKC2's cost per unit t* grows as ε_K falls, (ε_K,default / ε_K)^this: its stages grow
/// as √(step · λ_max) where Heun's steps shrink as ε_K. Measured (docs/jamming.md, "The
/// approach integrated by RKC2"): the least-squares slope of ln(wall s per t*) against
/// ln(1/ε_K) over the N = 1000, κ = 0 runs at φ = 0.88–0.94 and ε_K = 1.25e-4 … 1e-6, with
/// one offset per φ; single gas fractions give 0.54 (φ = 0.90) to 0.75 (0.88). At the default
/// ε_K an RKC2 replica is estimated as a Heun one, which overestimates it (RKC2 took 1.49×
/// less engine time on the smoke grid).
const RKC_EPS_K_EXPONENT: f64 = 0.59;

/// Engine seconds per unit of `Replica::cost` measured on the reference machine (2 cores of
/// the CI machine kind: the smoke sweep, 178 s of engine time for 7.68e9 cost units).
pub const REFERENCE_SECONDS_PER_COST: f64 = 2.3e-8;

/// Cost of one linear-response solve (one age, one ω), in the units of `Replica::cost`:
/// `wetfoam bench --mechanics` measured 14, 64 and 460 ms per ω at N = 1000, 3000 and
/// 10 000 (contact damping, docs/performance.md), which 14 ms (N/1000)^1.6 follows.
fn probe_cost(n: usize) -> f64 {
    14e-3 * (n as f64 / 1000.0).powf(1.6) / REFERENCE_SECONDS_PER_COST
}
use crate::store::tables::SINGLE_POINT;
use serde::Deserialize;
use toml::Value;

/// One replica to run.
#[derive(Clone, Debug, PartialEq)]
pub struct Replica {
    pub run_id: String,
    pub seed: u64,
    pub replica: usize,
    /// The grid point, as (axis, value) in axis order.
    pub point: Vec<(String, AxisValue)>,
    pub params: ModelParams,
    /// Linear-response solves of the [mechanics] section: ages × frequencies (0 without).
    pub probes: usize,
}

impl Replica {
    /// A label of the grid point, e.g. `kappa=0.1 phi=0.9`.
    pub fn point_label(&self) -> String {
        let parts: Vec<String> = self.point.iter().map(|(k, v)| format!("{k}={v}")).collect();
        if parts.is_empty() {
            SINGLE_POINT.into()
        } else {
            parts.join(" ")
        }
    }

    /// Relative cost: bubble-steps ∝ n · t_end / ε_K in the overdamped mode with Heun (with
    /// RKC2 the 1/ε_K grows only as `RKC_EPS_K_EXPONENT`); in the
    /// quasistatic mode, where ε_K plays no role, the overdamped cost at the default ε_K
    /// times the ratio `wetfoam bench --per-t-star` measures (docs/quasistatic.md); plus the
    /// linear-response solves of a [mechanics] section. The preparation is not counted.
    pub fn cost(&self) -> f64 {
        let p = &self.params;
        let coarsening = match p.dynamics {
            DynamicsMode::Overdamped => match p.integrator {
                Integrator::Heun => p.n as f64 * p.t_end / p.eps_k,
                Integrator::Rkc => {
                    p.n as f64 * p.t_end / DEFAULT_EPS_K * (DEFAULT_EPS_K / p.eps_k).powf(RKC_EPS_K_EXPONENT)
                }
            },
            DynamicsMode::Quasistatic => quasistatic_cost_ratio(p.n) * p.n as f64 * p.t_end / DEFAULT_EPS_K,
        };
        coarsening + self.probes as f64 * probe_cost(p.n)
    }
}

/// Whether the manifest names the overdamped integrator anywhere ([model], [grid], `--set`
/// or an override), rather than leaving it to the default.
pub fn names_integrator(m: &Manifest) -> bool {
    const KEY: &str = "integrator";
    // `model` and `axes` hold every default, so only the keys the user wrote count
    m.lines.contains_key(KEY) || m.overrides.iter().any(|o| o.set.contains_key(KEY))
}

/// The id this replica had under builds whose default integrator was Heun (before
/// 2026-12-24), when that default is all that makes it RKC2 now; None otherwise. A
/// directory that holds work under such an id is an earlier build's sweep of this manifest.
pub fn id_under_the_heun_default(m: &Manifest, r: &Replica) -> Option<String> {
    if names_integrator(m) || r.params.dynamics != DynamicsMode::Overdamped || r.params.integrator != Integrator::Rkc {
        return None;
    }
    let heun = ModelParams {
        integrator: Integrator::Heun,
        ..r.params.clone()
    };
    Some(seeded(m, &heun, r.replica).1)
}

/// A grid point's parameters with the replica's seed, and the replica's id.
fn seeded(m: &Manifest, base: &ModelParams, replica: usize) -> (ModelParams, String) {
    let seed = replica_seed(m.pairing, m.seed, base, replica);
    let params = ModelParams { seed, ..base.clone() };
    let id = run_id(&params, &m.schedule, m.mechanics.as_ref(), replica);
    (params, id)
}

/// The replica's seed (id scheme v2, see the module's head).
pub fn replica_seed(pairing: Pairing, sweep_seed: u64, params: &ModelParams, replica: usize) -> u64 {
    let key = match pairing {
        Pairing::Preparation => params.preparation_toml(),
        Pairing::None => params.identity_toml(),
    };
    let text = format!(
        "wetfoam-seed-v2\n{}\n{sweep_seed}\n{key}\nreplica={replica}",
        pairing.name()
    );
    let h = blake3::hash(text.as_bytes());
    u64::from_le_bytes(h.as_bytes()[..8].try_into().expect("8 bytes"))
}

/// The replica's identity (id scheme v2): `params` with its seed, and what it records.
pub fn run_id(params: &ModelParams, schedule: &Schedule, mechanics: Option<&MechanicsSpec>, replica: usize) -> String {
    let canon = params.identity_toml();
    let outputs = toml::to_string(schedule).expect("a schedule serialises");
    let mech = mechanics.map_or("none".to_string(), |m| {
        format!(
            "ages = {:?}\nomegas = {:?}\ndamping = {:?}",
            m.ages, m.omegas, m.damping
        )
    });
    let text = format!(
        "wetfoam-replica-v2\n{canon}\n[output]\n{outputs}\n[mechanics]\n{mech}\nseed={}\nreplica={replica}",
        params.seed
    );
    blake3::hash(text.as_bytes()).to_hex()[..16].to_string()
}

fn matches(v: Option<&Value>, want: &AxisValue) -> bool {
    match (v, want) {
        (Some(Value::Float(x)), AxisValue::Float(w)) => canonical_f64(*x) == *w,
        (Some(Value::Integer(x)), AxisValue::Float(w)) => canonical_f64(*x as f64) == *w,
        (Some(Value::Integer(x)), AxisValue::Int(w)) => x == w,
        (Some(Value::String(x)), AxisValue::Str(w)) => x == w,
        (Some(Value::Boolean(x)), AxisValue::Bool(w)) => x == w,
        _ => false,
    }
}

/// Number of grid points (product of the axis lengths).
pub fn points(m: &Manifest) -> usize {
    m.axes.iter().map(|(_, v)| v.len()).product()
}

/// Every replica of the manifest, grid points in axis order, replicas within a point.
/// The most replicas a manifest may expand into.
pub const MAX_REPLICAS: usize = 1_000_000;

pub fn expand(m: &Manifest) -> Result<Vec<Replica>, ManifestError> {
    let at = |key: &str, message: String| m.error_at(key, None, message);
    // counted without overflow before anything is allocated
    let total = m
        .axes
        .iter()
        .try_fold(m.replicas, |acc, (_, v)| acc.checked_mul(v.len()))
        .filter(|&t| t <= MAX_REPLICAS);
    let Some(total) = total else {
        let count: f64 = m.axes.iter().map(|(_, v)| v.len() as f64).product::<f64>() * m.replicas as f64;
        return Err(at(
            "[grid]",
            format!("the grid expands into {count:.3e} replicas; at most {MAX_REPLICAS} are accepted"),
        ));
    };
    let n_points = points(m);
    let mut out = Vec::with_capacity(total);
    let mut override_hits = vec![0usize; m.overrides.len()];
    let mut idx = vec![0usize; m.axes.len()];
    for _ in 0..n_points {
        let point: Vec<(String, AxisValue)> = m
            .axes
            .iter()
            .zip(&idx)
            .map(|((k, vals), &i)| (k.clone(), vals[i].clone()))
            .collect();
        let mut t = m.model.clone();
        for (k, v) in &point {
            t.insert(k.clone(), v.to_toml());
        }
        let mut hits = vec![];
        for (oi, o) in m.overrides.iter().enumerate() {
            if o.when.iter().all(|(k, w)| matches(t.get(k), w)) {
                for (k, v) in &o.set {
                    t.insert(k.clone(), v.clone());
                }
                hits.push(o);
                override_hits[oi] += 1;
            }
        }
        // a key an override set is at that override's line (the last one wins)
        let set_here = |key: &str| hits.iter().rev().find(|o| o.set.contains_key(key)).map(|o| o.line);
        let err = |key: &str, message: String| m.error_at(key, set_here(key).or(hits.last().map(|o| o.line)), message);
        let base =
            ModelParams::deserialize(t).map_err(|e| err("", format!("at {}: {}", label(&point), e.message())))?;
        base.validate()
            .map_err(|e| m.error_at(e.name, set_here(e.name), format!("at {}: {e}", label(&point))))?;
        check_schedule(&base, m).map_err(|(key, e)| at(key, format!("at {}: {e}", label(&point))))?;
        for r in 0..m.replicas {
            let (params, run_id) = seeded(m, &base, r);
            out.push(Replica {
                run_id,
                seed: params.seed,
                replica: r,
                point: point.clone(),
                params,
                probes: m.mechanics.as_ref().map_or(0, |s| s.ages.len() * s.omegas.len()),
            });
        }
        // odometer over the axes, last axis fastest
        for a in (0..idx.len()).rev() {
            idx[a] += 1;
            if idx[a] < m.axes[a].1.len() {
                break;
            }
            idx[a] = 0;
        }
    }
    if let Some((o, _)) = m.overrides.iter().zip(&override_hits).find(|(_, h)| **h == 0) {
        return Err(ManifestError {
            file: m.file.clone(),
            line: o.line,
            message: "[[override]] matches no grid point: its `where` names values the grid does not have".into(),
        });
    }
    Ok(out)
}

/// The output schedule and the mechanics ages against one replica's t_end; the error comes
/// with the manifest key whose line it names.
fn check_schedule(p: &ModelParams, m: &Manifest) -> Result<(), (&'static str, String)> {
    if let Some(mech) = &m.mechanics
        && let Some(a) = mech.ages.iter().find(|&&a| a > p.t_end)
    {
        return Err((
            "ages",
            format!(
                "mechanics age {a} is beyond t_end = {} (it would never be reached)",
                p.t_end
            ),
        ));
    }
    m.schedule
        .check(p.t_end)
        .and_then(|()| m.schedule.check_size(p.n))
        .map_err(|e| {
            let key = if m.lines.contains_key(e.key) { e.key } else { "[output]" };
            (key, format!("`{}`: {}", e.key, e.message))
        })
}

fn label(point: &[(String, AxisValue)]) -> String {
    if point.is_empty() {
        return "the single grid point".into();
    }
    point
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join(" ")
}

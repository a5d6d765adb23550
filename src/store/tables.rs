//! The tables of one replica (schema version in `SCHEMA_VERSION`): how engine output maps
//! to columns. Units (docs/model.md): lengths in the units of R̄ (0.006 by default), time as
//! the coarsening clock t* = K t / R̄².

use super::table::Table;
use crate::engine::observe::Sample;
use crate::engine::params::{ModelParams, PARAMETERS, Parameter};
use crate::engine::run::RunOutput;
use crate::mechanics::response::Response;

pub const SCHEMA_VERSION: &str = "4";

/// What identifies a replica and how it went, beside its output.
pub struct RunInfo<'a> {
    pub run_id: &'a str,
    pub params: &'a ModelParams,
    pub wall_seconds: f64,
    /// Sweep name ("" for a single `wetfoam run`).
    pub sweep: &'a str,
    /// Replica index within its grid point.
    pub replica: usize,
    /// The grid point's label (`sweep::Replica::point_label`): fits group replicas by it.
    pub point: &'a str,
    /// BLAKE3 of the manifest text ("" for a single run).
    pub manifest_hash: &'a str,
    /// Where and when it ran.
    pub provenance: &'a Provenance,
}

/// Where and when a replica's last turn ran: not part of the deterministic data.
#[derive(Clone, Debug, Default)]
pub struct Provenance {
    /// Seconds since the Unix epoch when this turn started and when the record was written.
    pub started_unix: u64,
    pub ended_unix: u64,
    pub host: String,
    /// SLURM_JOB_ID (the array's job id for an array task) and SLURM_ARRAY_TASK_ID, if any.
    pub slurm_job: Option<String>,
    pub slurm_task: Option<String>,
}

impl Provenance {
    /// This process's facts, for a turn that started at `started_unix`.
    pub fn here(started_unix: u64) -> Self {
        let var = |k: &str| std::env::var(k).ok().filter(|v| !v.is_empty());
        Provenance {
            started_unix,
            ended_unix: super::checkpoint::unix_now(),
            host: super::lock::hostname(),
            slurm_job: var("SLURM_ARRAY_JOB_ID").or_else(|| var("SLURM_JOB_ID")),
            slurm_task: var("SLURM_ARRAY_TASK_ID"),
        }
    }
}

/// Whether the build's code had uncommitted changes (None when unknown; build.rs).
pub fn git_dirty() -> Option<bool> {
    match env!("WETFOAM_GIT_DIRTY") {
        "true" => Some(true),
        "false" => Some(false),
        _ => None,
    }
}

/// The git commit wetfoam was built from ("" when unknown).
pub const GIT_COMMIT: &str = env!("WETFOAM_GIT_COMMIT");

fn rep(id: &str, n: usize) -> impl Iterator<Item = &str> {
    std::iter::repeat_n(id, n)
}

pub fn timeseries(id: &str, o: &RunOutput) -> Table {
    let s = &o.samples;
    let n = s.len();
    let t = Table::new("timeseries", "One row per replica and output time.")
        .str("run_id", "", "replica identity (joins `runs`)", rep(id, n))
        .f64("t_star", "t*", "coarsening time K t / R̄²", s.iter().map(|x| x.t_star))
        .count("n", "", "number of bubbles", s.iter().map(|x| x.n as u64))
        .f64("mean_r", "length", "⟨R⟩ over all bubbles", s.iter().map(|x| x.mean_r))
        .f64_or_null(
            "mean_r_nr",
            "length",
            "⟨R⟩ over non-rattlers (null when all are rattlers)",
            s.iter().map(|x| x.mean_r_nr),
        )
        .f64("mean_r2", "length²", "⟨R²⟩", s.iter().map(|x| x.mean_r2))
        .f64("min_r", "length", "smallest radius", s.iter().map(|x| x.min_r))
        .f64("max_r", "length", "largest radius", s.iter().map(|x| x.max_r))
        .f64(
            "gas_fraction",
            "",
            "current gas fraction Σ V / (Lx Ly) (`runs.phi` is the target φ0)",
            s.iter().map(|x| x.phi),
        )
        .f64(
            "total_volume",
            "length²",
            "total gas volume Σ V",
            s.iter().map(|x| x.total_volume),
        )
        .f64(
            "volume_drift",
            "",
            "(Σ V − Σ V(0)) / Σ V(0): 0 to round-off for conserving R_c forms",
            s.iter().map(|x| x.volume_drift),
        );
    let t = backbone_columns(t, s);
    let t = stress_columns(t, s);
    let t = step_columns(t, s);
    exchange_columns(t, s)
}

/// The timeseries' columns of the contact network: coordination and rattlers.
fn backbone_columns(t: Table, s: &[Sample]) -> Table {
    t
        .f64_or_null(
            "z",
            "",
            "mean coordination of non-rattlers: 2 × contacts among non-rattlers / their number (a rattler has fewer than 3 such contacts, removed iteratively); null when no backbone is left (every bubble a rattler)",
            s.iter().map(|x| x.z),
        )
        .f64_or_null(
            "z_minus_zc",
            "",
            "z − 4 (null without a backbone)",
            s.iter().map(|x| x.z_minus_zc),
        )
        .f64_or_null(
            "z_iso",
            "",
            "finite-size isostatic value 4 − 2/N' (null without non-rattlers)",
            s.iter().map(|x| x.z_iso),
        )
        .f64(
            "rattler_fraction",
            "",
            "fraction of bubbles that are rattlers",
            s.iter().map(|x| x.rattler_fraction),
        )
        .count(
            "backbone_contacts",
            "",
            "contacts among non-rattlers",
            s.iter().map(|x| x.backbone_contacts as u64),
        )
}

/// The timeseries' columns of stress and force balance.
fn stress_columns(t: Table, s: &[Sample]) -> Table {
    t.f64("energy", "F0 · length", "elastic energy U", s.iter().map(|x| x.energy))
        .f64(
            "pressure",
            "F0 / length",
            "p = Σ f r / (2 V)",
            s.iter().map(|x| x.pressure),
        )
        .f64(
            "shear_stress",
            "F0 / length",
            "σ_xy = −Σ f r n_x n_y / V",
            s.iter().map(|x| x.shear_stress),
        )
        .f64(
            "max_residual_force",
            "F0",
            "max_i |Σ_j F_ij| (quasistatic diagnostic)",
            s.iter().map(|x| x.max_residual_force),
        )
        .f64_or_null(
            "residual_rel",
            "",
            "max residual force / mean contact force (null without contacts)",
            s.iter().map(|x| x.residual_rel),
        )
        .f64_or_null(
            "mean_residual_rel",
            "",
            "mean residual force / mean contact force (null without contacts)",
            s.iter().map(|x| x.mean_residual_rel),
        )
}

/// The timeseries' columns of removals, the integrator's work since the previous row and
/// the neighbour list's rebuilds.
fn step_columns(t: Table, s: &[Sample]) -> Table {
    t
        .count(
            "removed",
            "",
            "bubbles removed since t* = 0",
            s.iter().map(|x| x.removed as u64),
        )
        .count(
            "steps_accepted",
            "",
            "accepted steps since the previous row",
            s.iter().map(|x| x.steps.accepted),
        )
        .count(
            "steps_rejected",
            "",
            "rejected steps (error, volume, rearrangement or relaxation) since the previous row",
            s.iter().map(|x| x.steps.rejected()),
        )
        .f64_or_null(
            "dt_mean",
            "mechanical time or t*",
            "mean accepted step since the previous row (null if none); mechanical time when overdamped, t* when quasistatic",
            s.iter().map(|x| x.steps.mean_dt()),
        )
        .f64(
            "dt_min",
            "mechanical time or t*",
            "smallest accepted step since the previous row (inf if none)",
            s.iter().map(|x| x.steps.dt_min),
        )
        .f64(
            "dt_max",
            "mechanical time or t*",
            "largest accepted step since the previous row",
            s.iter().map(|x| x.steps.dt_max),
        )
        .count(
            "relax_iterations",
            "",
            "quasistatic: force-balance (FIRE) iterations since the previous row (0 when overdamped)",
            s.iter().map(|x| x.steps.relax_iterations),
        )
        .count(
            "rearrangements",
            "",
            "quasistatic: accepted steps across which the balanced packing jumped (a rearrangement), since the previous row",
            s.iter().map(|x| x.steps.rearrangements),
        )
        .f64(
            "residual_step_max",
            "",
            "quasistatic: largest max|F|/mean contact force after any relaxation since the previous row (0 when overdamped)",
            s.iter().map(|x| x.steps.residual_max),
        )
        .count(
            "neighbour_builds",
            "",
            "neighbour-list builds so far",
            s.iter().map(|x| x.neighbour_builds),
        )
}

/// The timeseries' columns of the gas exchange through its two channels.
fn exchange_columns(t: Table, s: &[Sample]) -> Table {
    t
        .f64(
            "film_exchange",
            "length² / t*",
            "Σ over films of |dV/dt*| through the film (0 with films off)",
            s.iter().map(|x| x.exchange.film),
        )
        .f64(
            "continuous_exchange",
            "length² / t*",
            "Σ over bubbles of |dV/dt*| of the continuous-phase term (0 at κ = 0); its ratio to film_exchange weighs the two channels",
            s.iter().map(|x| x.exchange.continuous),
        )
        .f64_or_null(
            "mean_overlap",
            "length",
            "mean overlap R_i + R_j − d of overlapping pairs (null without any)",
            s.iter().map(|x| x.exchange.mean_overlap),
        )
        .f64_or_null(
            "mean_chord",
            "length",
            "mean film chord A_ij of overlapping pairs (null without any)",
            s.iter().map(|x| x.exchange.mean_chord),
        )
        .count(
            "capped_chords",
            "",
            "films whose chord is held at its cap 2 min(R_i, R_j) (one disk's centre near or inside the other)",
            s.iter().map(|x| x.exchange.capped_chords as u64),
        )
}

pub fn distributions(id: &str, o: &RunOutput) -> Table {
    let n: usize = o.distributions.iter().map(|d| d.r_over_mean.len()).sum();
    let t = o
        .distributions
        .iter()
        .flat_map(|d| std::iter::repeat_n(d.t_star, d.r_over_mean.len()));
    let v = o.distributions.iter().flat_map(|d| d.r_over_mean.iter().copied());
    Table::new(
        "distributions",
        "One row per bubble at each distribution time: the size distribution of R/⟨R⟩.",
    )
    .str("run_id", "", "replica identity", rep(id, n))
    .f64("t_star", "t*", "coarsening time", t)
    .f64("r_over_mean", "", "R / ⟨R⟩", v)
}

/// The fixed bins of `histograms`: width 0.1 on [0, 3) and one overflow bin [3, ∞).
pub const HISTOGRAM_WIDTH: f64 = 0.1;
pub const HISTOGRAM_BINS: usize = 30;

/// Counts of R/⟨R⟩ on the fixed bins, one row per replica, distribution time and bin.
pub fn histograms(id: &str, o: &RunOutput) -> Table {
    let top = HISTOGRAM_WIDTH * HISTOGRAM_BINS as f64;
    let mut rows: Vec<(f64, f64, f64, u64, u64)> = vec![];
    for d in &o.distributions {
        let mut c = [0u64; HISTOGRAM_BINS + 1];
        for &v in &d.r_over_mean {
            let b = if v >= top {
                HISTOGRAM_BINS
            } else {
                (v / HISTOGRAM_WIDTH).floor().max(0.0) as usize
            };
            c[b.min(HISTOGRAM_BINS)] += 1;
        }
        let total = d.r_over_mean.len() as u64;
        for (b, &count) in c.iter().enumerate() {
            let lo = b as f64 * HISTOGRAM_WIDTH;
            let hi = if b == HISTOGRAM_BINS {
                f64::INFINITY
            } else {
                (b + 1) as f64 * HISTOGRAM_WIDTH
            };
            rows.push((d.t_star, lo, hi, count, total));
        }
    }
    Table::new(
        "histograms",
        "The size distribution of R/⟨R⟩ as counts on fixed bins (width 0.1 on [0, 3), overflow [3, ∞)), one row per replica, distribution time and bin.",
    )
    .str("run_id", "", "replica identity", rep(id, rows.len()))
    .f64("t_star", "t*", "coarsening time", rows.iter().map(|r| r.0))
    .f64("bin_lo", "", "lower edge of the bin of R/⟨R⟩", rows.iter().map(|r| r.1))
    .f64("bin_hi", "", "upper edge (inf for the overflow bin)", rows.iter().map(|r| r.2))
    .count("count", "", "bubbles in the bin", rows.iter().map(|r| r.3))
    .count("bubbles", "", "bubbles at this time (the sum of the counts)", rows.iter().map(|r| r.4))
}

pub fn snapshots(id: &str, o: &RunOutput) -> Table {
    let sn = &o.snapshots;
    let n: usize = sn.iter().map(|s| s.id.len()).sum();
    let each = |f: fn(&crate::engine::observe::Snapshot) -> f64| {
        sn.iter().flat_map(move |s| std::iter::repeat_n(f(s), s.id.len()))
    };
    Table::new(
        "snapshots",
        "One row per bubble at each snapshot time: the configuration.",
    )
    .str("run_id", "", "replica identity", rep(id, n))
    .f64("t_star", "t*", "coarsening time", each(|s| s.t_star))
    .f64("lx", "length", "box width", each(|s| s.lx))
    .f64("ly", "length", "box height", each(|s| s.ly))
    .u32(
        "bubble",
        "",
        "stable bubble identity (index at preparation)",
        sn.iter().flat_map(|s| s.id.iter().copied()),
    )
    .f64(
        "x",
        "length",
        "position, wrapped into [0, lx)",
        sn.iter().flat_map(|s| s.pos.iter().map(|p| p[0])),
    )
    .f64(
        "y",
        "length",
        "position, wrapped into [0, ly)",
        sn.iter().flat_map(|s| s.pos.iter().map(|p| p[1])),
    )
    .f64(
        "radius",
        "length",
        "radius",
        sn.iter().flat_map(|s| s.radius.iter().copied()),
    )
    .bool(
        "rattler",
        "",
        "a rattler at this time (fewer than 3 contacts among non-rattlers, the z rule)",
        sn.iter().flat_map(|s| s.rattler.iter().copied()),
    )
}

/// G*(ω) of the states sampled at mechanics ages (docs/model.md, "Linear response").
pub fn moduli(id: &str, states: &[(f64, Result<Response, String>)]) -> Table {
    let ok: Vec<(f64, &Response)> = states
        .iter()
        .filter_map(|(t, r)| r.as_ref().ok().map(|r| (*t, r)))
        .collect();
    let n: usize = ok.iter().map(|(_, r)| r.omegas.len()).sum();
    Table::new(
        "moduli",
        "One row per replica, age and frequency: the complex shear modulus G*(ω) = G' + i G''.",
    )
    .str("run_id", "", "replica identity", rep(id, n))
    .f64(
        "t_star",
        "t*",
        "age of the frozen state",
        ok.iter().flat_map(|(t, r)| std::iter::repeat_n(*t, r.omegas.len())),
    )
    .f64(
        "omega",
        "1 / mechanical time",
        "angular frequency ω",
        ok.iter().flat_map(|(_, r)| r.omegas.iter().copied()),
    )
    .f64(
        "g1",
        "F0 / length",
        "storage modulus G'",
        ok.iter().flat_map(|(_, r)| r.g.iter().map(|g| g.re)),
    )
    .f64(
        "g2",
        "F0 / length",
        "loss modulus G''",
        ok.iter().flat_map(|(_, r)| r.g.iter().map(|g| g.im)),
    )
}

/// One row per replica and age: τ_r and the reference moduli (docs/model.md, "Linear response").
pub fn mechanics(id: &str, damping: &str, states: &[(f64, Result<Response, String>)]) -> Table {
    let n = states.len();
    let get = |f: fn(&Response) -> f64| states.iter().map(move |(_, r)| r.as_ref().map_or(f64::NAN, f));
    Table::new(
        "mechanics",
        "One row per replica and mechanics age: relaxation time and reference moduli of the frozen state.",
    )
    .str("run_id", "", "replica identity", rep(id, n))
    .f64(
        "t_star",
        "t*",
        "age of the frozen state",
        states.iter().map(|(t, _)| *t),
    )
    .str("damping", "", "contact | mean_field", std::iter::repeat_n(damping, n))
    .f64_or_null(
        "tau_r",
        "mechanical time",
        "1/ω at the G' = G'' crossing (null when none on the grid)",
        get(|r| r.tau_r.unwrap_or(f64::NAN)),
    )
    .f64_or_null(
        "g_static",
        "F0 / length",
        "Maloney–Lemaître static modulus (null without a response, as for every modulus here)",
        get(|r| r.g_static),
    )
    .f64_or_null("g_aff", "F0 / length", "affine (Born) modulus K_γγ/V", get(|r| r.g_aff))
    .f64_or_null(
        "g_inf",
        "F0 / length",
        "contact damping: G'(∞) = ψ_BᵀKψ_B/V (null for mean-field)",
        get(|r| r.g_inf),
    )
    .f64_or_null(
        "eta_inf",
        "F0 · time / length",
        "contact damping: lim G''/ω (null for mean-field)",
        get(|r| r.eta_inf),
    )
    .count(
        "n_backbone",
        "",
        "non-rattler bubbles",
        states
            .iter()
            .map(|(_, r)| r.as_ref().map_or(0, |r| r.n_backbone as u64)),
    )
    .f64_or_null(
        "z",
        "",
        "backbone mean coordination (null without a backbone)",
        get(|r| r.z),
    )
    .f64_or_null("pressure", "F0 / length", "backbone pressure", get(|r| r.pressure))
    .f64_or_null(
        "residual",
        "",
        "max|F| / mean contact force after the force balance",
        get(|r| r.residual),
    )
    .bool(
        "stable",
        "",
        "a stable minimum: the stiffness with translations pinned is positive definite (false: a saddle, or no response)",
        states.iter().map(|(_, r)| r.as_ref().is_ok_and(|r| r.stable)),
    )
    .opt_str(
        "error",
        "",
        "why no response was measured (e.g. unjammed), null otherwise",
        states.iter().map(|(_, r)| r.as_ref().err().cloned()),
    )
}

/// The parameters as (key, value) maps, seed left out (TOML integers are signed, seeds are
/// not: it is zeroed before serialising and removed after).
fn parameter_values(params: &ModelParams) -> toml::Table {
    let canon = ModelParams {
        seed: 0,
        ..params.clone()
    };
    let mut t = toml::Table::try_from(canon).unwrap_or_else(|e| panic!("parameters serialise: {e}"));
    t.remove("seed");
    t
}

impl Table {
    /// One column per `ModelParams` field, typed after its serialised value: numbers as
    /// Float64, integers as Int64 counts, flags as Boolean, choices as their manifest spelling.
    fn parameters(mut self, rows: &[(RunInfo<'_>, &RunOutput)]) -> Table {
        let values: Vec<toml::Table> = rows.iter().map(|(i, _)| parameter_values(i.params)).collect();
        let shape = parameter_values(&ModelParams::default());
        // one column per row of the engine's parameter declarations, in their order (a field
        // without a row fails `params::tests` before it gets here)
        for &Parameter { name, unit, doc, .. } in PARAMETERS {
            let value = |t: &toml::Table| {
                t.get(name)
                    .cloned()
                    .unwrap_or_else(|| panic!("params::PARAMETERS names `{name}`, which ModelParams has not"))
            };
            let column = values.iter().map(value);
            self = match value(&shape) {
                toml::Value::Float(_) => self.f64(name, unit, doc, column.map(|v| v.as_float().unwrap_or(f64::NAN))),
                toml::Value::Integer(_) => {
                    self.count(name, unit, doc, column.map(|v| v.as_integer().map_or(0, |x| x as u64)))
                }
                toml::Value::Boolean(_) => self.bool(name, unit, doc, column.map(|v| v.as_bool().unwrap_or(false))),
                toml::Value::String(_) => self.str(
                    name,
                    unit,
                    doc,
                    column.map(|v| v.as_str().unwrap_or_default().to_string()),
                ),
                other => panic!(
                    "parameter `{name}` serialises as {}, which has no column type",
                    other.type_str()
                ),
            };
        }
        self
    }
}

/// The `point_id` of the one grid point of a sweep without axes, or of a single run.
pub const SINGLE_POINT: &str = "(single point)";

/// The family of a grid point across φ: its `point_id` without the φ axis, e.g.
/// `dynamics=quasistatic kappa=0 phi=0.9` → `dynamics=quasistatic kappa=0`. Fits across φ
/// (φ_c, the jamming bracket) run per family, so two families are never pooled.
pub fn phi_family(point_id: &str) -> String {
    let rest: Vec<&str> = point_id.split(' ').filter(|a| !a.starts_with("phi=")).collect();
    rest.join(" ")
}

/// The grid point of a runs table written before it recorded `point_id` (schema 3): the
/// numbers replicas were grouped by then.
pub fn legacy_point_id(kappa: f64, n: f64, eps_k: f64, phi: f64) -> String {
    format!("kappa={kappa} n={n} eps_k={eps_k} phi={phi}")
}

/// One row per replica: parameters, provenance and outcome.
pub fn runs(rows: &[(RunInfo<'_>, &RunOutput)]) -> Table {
    let t = Table::new(        "runs",
        "One row per replica: every parameter, provenance and how the run ended.",
    )
    .str("run_id", "", "replica identity", rows.iter().map(|(i, _)| i.run_id))
    .str_or_null(
        "sweep",
        "",
        "sweep name (null for a single run)",
        rows.iter().map(|(i, _)| i.sweep),
    )
    .str(
        "point_id",
        "",
        "the grid point: its axes as axis=value in axis order, space-separated ('(single point)' for a single run or a sweep without axes); replicas of one point share it, and fits never pool two points",
        rows.iter().map(|(i, _)| i.point),
    )
    .count(
        "replica",
        "",
        "replica index within its grid point",
        rows.iter().map(|(i, _)| i.replica as u64),
    )
    .u64(
        "seed",
        "",
        "seed of the replica's ChaCha8 stream",
        rows.iter().map(|(i, _)| i.params.seed),
    )
    .parameters(rows);
    let t = outcome_columns(t, rows);
    let t = work_columns(t, rows);
    provenance_columns(t, rows)
}

/// The runs table's columns of how a replica ended.
fn outcome_columns(t: Table, rows: &[(RunInfo<'_>, &RunOutput)]) -> Table {
    let first = |o: &RunOutput, f: fn(&Sample) -> f64| o.samples.first().map_or(f64::NAN, f);
    let last = |o: &RunOutput, f: fn(&Sample) -> f64| o.samples.last().map_or(f64::NAN, f);
    t
    .str(
        "status",
        "",
        "done | failed",
        rows.iter()
            .map(|(_, o)| if o.end.error().is_some() { "failed" } else { "done" }),
    )
    .str(
        "end_reason",
        "",
        "t_end | n_min | arrested | box_limit (the largest bubble's neighbour cutoff passed half the box: the system's size ends the run, as n_min does) | error",
        rows.iter().map(|(_, o)| o.end.reason()),
    )
    .opt_f64(
        "t_star_arrest",
        "t*",
        "quasistatic: when the gas exchange fell for good below its arrest threshold (end_reason arrested); null otherwise",
        rows.iter().map(|(_, o)| o.t_star_arrest),
    )
    .opt_str(
        "error",
        "",
        "why the run failed (null when it did not)",
        rows.iter().map(|(_, o)| o.end.error()),
    )
    .f64(
        "t_star_final",
        "t*",
        "coarsening time reached",
        rows.iter().map(|(_, o)| o.t_star_final),
    )
    .count(
        "n_final",
        "",
        "bubbles left",
        rows.iter().map(|(_, o)| o.samples.last().map_or(0, |s| s.n as u64)),
    )
    .count(
        "removed",
        "",
        "bubbles removed",
        rows.iter().map(|(_, o)| o.removed as u64),
    )
    .f64_or_null(
        "volume_drift_final",
        "",
        "relative change of Σ V over the run (null without samples, as for mean_r_initial and mean_r_final)",
        rows.iter().map(|(_, o)| last(o, |s| s.volume_drift)),
    )
    .f64_or_null(
        "mean_r_initial",
        "length",
        "⟨R⟩ at t* = 0",
        rows.iter().map(|(_, o)| first(o, |s| s.mean_r)),
    )
    .f64_or_null(
        "mean_r_final",
        "length",
        "⟨R⟩ at the end",
        rows.iter().map(|(_, o)| last(o, |s| s.mean_r)),
    )
}

/// The runs table's columns of the preparation's and the coarsening's work.
fn work_columns(t: Table, rows: &[(RunInfo<'_>, &RunOutput)]) -> Table {
    let prep =
        |o: &RunOutput, f: fn(&crate::engine::prepare::Preparation) -> f64| o.preparation.as_ref().map_or(f64::NAN, f);
    t.count(
        "relax_iterations",
        "",
        "iterations of the relaxation",
        rows.iter()
            .map(|(_, o)| o.preparation.as_ref().map_or(0, |p| p.relax.iterations as u64)),
    )
    .bool(
        "relax_converged",
        "",
        "whether the relaxation criterion was met",
        rows.iter()
            .map(|(_, o)| o.preparation.as_ref().is_some_and(|p| p.relax.converged)),
    )
    .f64_or_null(
        "relax_residual",
        "",
        "max residual / mean contact force after relaxation (null when the run failed before)",
        rows.iter().map(|(_, o)| prep(o, |p| p.relax.residual)),
    )
    .count(
        "steps_accepted",
        "",
        "accepted coarsening steps",
        rows.iter().map(|(_, o)| o.steps.accepted),
    )
    .count(
        "steps_rejected",
        "",
        "rejected coarsening steps",
        rows.iter().map(|(_, o)| o.steps.rejected()),
    )
    .count(
        "relax_iterations_coarsening",
        "",
        "quasistatic: force-balance iterations of the whole coarsening (0 when overdamped)",
        rows.iter().map(|(_, o)| o.steps.relax_iterations),
    )
    .count(
        "rearrangements",
        "",
        "quasistatic: accepted steps across which the packing rearranged",
        rows.iter().map(|(_, o)| o.steps.rearrangements),
    )
}

/// The runs table's columns of provenance: not part of the deterministic data, except the versions.
fn provenance_columns(t: Table, rows: &[(RunInfo<'_>, &RunOutput)]) -> Table {
    t
    .f64(
        "wall_seconds",
        "s",
        "wall time of the replica's preparation and coarsening, summed over every process that worked on it (a resumed replica adds up); not part of the deterministic data",
        rows.iter().map(|(i, _)| i.wall_seconds),
    )
    .str(
        "engine_version",
        "",
        "wetfoam version",
        rows.iter().map(|_| env!("CARGO_PKG_VERSION")),
    )
    .str_or_null(
        "git_commit",
        "",
        "git commit of the build (null when unknown)",
        rows.iter().map(|_| GIT_COMMIT),
    )
    .opt_str(
        "git_dirty",
        "",
        "\"true\" when the build's code (src, build.rs, Cargo.toml, Cargo.lock) had uncommitted changes, \"false\" when clean, null when unknown",
        rows.iter().map(|_| git_dirty().map(|d| d.to_string())),
    )
    .count(
        "started_unix",
        "s",
        "when the turn that finished the replica started (seconds since 1970; a resumed replica began earlier); not deterministic",
        rows.iter().map(|(i, _)| i.provenance.started_unix),
    )
    .count(
        "ended_unix",
        "s",
        "when the replica's record was written (seconds since 1970); not deterministic",
        rows.iter().map(|(i, _)| i.provenance.ended_unix),
    )
    .str(
        "host",
        "",
        "host that finished the replica; not deterministic",
        rows.iter().map(|(i, _)| i.provenance.host.as_str()),
    )
    .opt_str(
        "slurm_job",
        "",
        "Slurm job id (of the array) that finished the replica, null outside Slurm",
        rows.iter().map(|(i, _)| i.provenance.slurm_job.clone()),
    )
    .opt_str(
        "slurm_task",
        "",
        "Slurm array task id, null outside an array",
        rows.iter().map(|(i, _)| i.provenance.slurm_task.clone()),
    )
    .str_or_null(
        "manifest_hash",
        "",
        "BLAKE3 of the manifest text (null for a single run)",
        rows.iter().map(|(i, _)| i.manifest_hash),
    )
    .str(
        "schema_version",
        "",
        "results-schema version",
        rows.iter().map(|_| SCHEMA_VERSION),
    )
}

/// The published description of every table (results-schema/<table>.md), generated from
/// the same code that writes the files.
pub fn schema_pages() -> Vec<(&'static str, String)> {
    let empty = RunOutput {
        preparation: None,
        samples: vec![],
        distributions: vec![],
        snapshots: vec![],
        end: crate::engine::run::End::TEnd,
        t_star_final: 0.0,
        steps: Default::default(),
        removed: 0,
        t_star_arrest: None,
    };
    let tables = [
        timeseries("", &empty),
        distributions("", &empty),
        histograms("", &empty),
        snapshots("", &empty),
        runs(&[]),
        super::fits::fits(&[]),
        super::fits::fits_wide(&[]),
        super::fits::local_slopes(&[]),
        moduli("", &[]),
        mechanics("", "", &[]),
    ];
    let mut out: Vec<(&'static str, String)> = tables.iter().map(|t| (t.name, t.describe())).collect();
    out.push(("README", readme_page()));
    out
}

/// results-schema/README.md: units, identities and seeds, the directory layout and the
/// conventions every table shares.
fn readme_page() -> String {
    format!(
        "# wetfoam results schema, version {SCHEMA_VERSION}\n\n\
     Generated by `wetfoam schema --write results-schema`; a test fails when this directory\n\
     and the writer disagree.\n\n\
     - Lengths are in the units of the preparation (mean initial radius R̄ = 0.006 by default);\n\
       F0 = R̄ and μ0 = 1; time is the coarsening clock t* = K t / R̄² (ε_K = K/R̄² per unit of\n\
       mechanical time, column `eps_k` of `runs`). The model, its symbols and units, and every\n\
       default: docs/model.md.\n\
     - Identities and seeds (id scheme v2). A replica's `seed` is the first 8 bytes (little\n\
       endian) of BLAKE3(\"wetfoam-seed-v2\\n\" + pairing + \"\\n\" + sweep seed + \"\\n\" + key +\n\
       \"\\nreplica=\" + its index). With `[sweep] pairing = \"preparation\"` (the default) the key\n\
       is the TOML of the parameters the preparation reads ({prep}), so grid points\n\
       that differ only in what acts after it (κ, ε_K, mean-field form, tolerances, dynamics,\n\
       t_end, outputs) start from the same packing, bit for bit, prepared once per directory\n\
       (preparations/<key>.prep); with `pairing = \"none\"` the key is every parameter, and each\n\
       grid point prepares its own packings.\n\
     - `run_id` (16 hex digits) joins every table to `runs`: the first 64 bits of\n\
       BLAKE3(\"wetfoam-replica-v2\\n\" + the parameters as TOML with seed = 0 + the output\n\
       schedule + the mechanics settings + \"\\nseed=\" + seed + \"\\nreplica=\" + index). It covers\n\
       everything that shapes the replica's tables, so editing a manifest (t_end, output times,\n\
       [mechanics], the sweep seed) makes new replicas instead of reusing old ones, while adding\n\
       grid points or replicas never changes an existing id. A single `wetfoam run` is replica 0\n\
       of its own one-point sweep, with its seed as given. \"The parameters as TOML\" are the\n\
       identity form: the `dynamics` and `force_tol` lines are left out for the overdamped mode,\n\
       and in the quasistatic mode, where ε_K plays no role, `eps_k` is written at its default\n\
       (replicas that differ only in ε_K share their id).\n\
     - A sweep directory holds manifest.toml (the current manifest), manifests/<hash>.toml\n\
       (every manifest that has run there), runs.parquet (assembled: one row per replica of the\n\
       current manifest), and one part file per replica in runs/, timeseries/, distributions/, histograms/,\n\
       snapshots/ (<run_id>.parquet; moduli/ and mechanics/ with a [mechanics] section); a\n\
       replica is complete when its runs/ part exists (written last). `wetfoam run` writes the\n\
       same layout for its one replica (params.toml instead of the manifests), so one glob\n\
       reads both. Replicas of an earlier\n\
       manifest stay in the part folders as *orphans* until `wetfoam clean DIR --orphans`:\n\
       load by joining the parts with runs.parquet, which only holds current replicas, e.g.\n\
       `polars.scan_parquet(\"results/smoke/timeseries/*.parquet\").join(polars.scan_parquet(\"results/smoke/runs.parquet\"), on=\"run_id\")`.\n\
     - `seed` seeds the replica's ChaCha8 stream (rand_chacha), which draws the radii and\n\
       then the positions of the preparation protocol.\n\
     - Counts (bubbles, steps, contacts, …) are Int64, so that differences of counts stay\n\
       right in pandas and polars (schema 2; schema 1 wrote UInt64).\n\
     - A missing value is null, in every table (schema 3; schema 2 wrote NaN or \"\"): a\n\
       grid-point row of `fits` has a null run_id, a failed replica null moduli. A column\n\
       that can hold nulls says so (nullable: yes) and says when.\n\
     - The parameter columns of `runs` are derived from the engine's parameter set, one per\n\
       parameter, so every parameter a run id covers is a column.\n\
     - Parquet key-value metadata: wetfoam.version, wetfoam.schema_version, wetfoam.run_id,\n\
       wetfoam.seed. The same facts are columns of `runs`, since metadata does not survive a\n\
       multi-file scan.\n\
     - Determinism: every table but the provenance columns of `runs` (`wall_seconds`,\n\
       `started_unix`, `ended_unix`, `host`, `slurm_job`, `slurm_task`) is bit-identical for\n\
       the same parameters and seed, whether a replica ran at once or was stopped and resumed\n\
       from checkpoints (checkpoints/<run_id>.ckpt while it runs; they are not results).\n\nTables: timeseries, distributions, histograms, snapshots, runs (per replica, by `wetfoam run` and\n\
     `wetfoam sweep`); fits, local_slopes (by `wetfoam fit`); moduli, mechanics (by sweeps with a\n\
     [mechanics] section, in moduli/ and mechanics/ part files).\n",
        prep = crate::engine::params::preparation_parameters().join(", ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every serialised parameter (what run ids hash) has a runs column, and no column names
    /// a parameter that does not exist.
    #[test]
    fn every_parameter_has_a_column() {
        let keys: Vec<String> = parameter_values(&ModelParams::default()).keys().cloned().collect();
        let mut cols: Vec<String> = PARAMETERS.iter().map(|c| c.name.to_string()).collect();
        cols.sort();
        let mut sorted = keys.clone();
        sorted.sort();
        assert_eq!(sorted, cols);
        assert!(keys.iter().any(|k| k == "relax_max_iter") && keys.iter().any(|k| k == "wall_time_limit"));
        // seeds use the whole u64 range, which TOML integers do not
        let p = ModelParams {
            seed: u64::MAX,
            ..ModelParams::default()
        };
        assert_eq!(parameter_values(&p).len(), keys.len());
    }
}

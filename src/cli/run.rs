//! `wetfoam run`: one replica, prepared and coarsened, written as Parquet.

use crate::Exit;
use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;
use wetfoam::engine::observe::Schedule;
use wetfoam::engine::params::{
    Balance, DynamicsMode, ErrorNorm, Integrator, MeanField, ModelParams, PARAMETERS, Relax, RemovalBy, parameter,
};
use wetfoam::engine::run::End;
use wetfoam::store::{self, tables};
use wetfoam::sweep::checkpointed::{Checkpointing, Ended, run_checkpointed};

#[derive(Args, Debug)]
#[command(
    allow_negative_numbers = true,
    after_help = "EXAMPLES:\n  wetfoam run --phi 0.90 --kappa 0.1 --n 2000 --t-end 50 --seed 7 --out results/one\n  wetfoam run --phi 0.875 --kappa 0 --mean-field harmonic --out results/jam"
)]
pub struct RunArgs {
    /// Target gas fraction φ0.
    #[arg(long, default_value_t = d().phi)]
    pub phi: f64,
    /// Weight κ of the continuous phase (0 = films only).
    #[arg(long, default_value_t = d().kappa)]
    pub kappa: f64,
    /// Number of bubbles [default: 3000 for κ = 0, else 10000, the literature's protocol sizes].
    #[arg(long)]
    pub n: Option<usize>,
    /// End of the run in t*.
    #[arg(long, default_value_t = d().t_end)]
    pub t_end: f64,
    /// Seed of the replica's random stream (radii, then positions); a run is reproducible from it.
    #[arg(long, default_value_t = d().seed)]
    pub seed: u64,
    /// Output directory (created).
    #[arg(short, long)]
    pub out: PathBuf,
    /// Stop below this many bubbles.
    #[arg(long, default_value_t = d().n_min)]
    pub n_min: usize,
    /// Absolute tolerance of the overdamped integrator's step, max norm (length units).
    #[arg(long, default_value_t = d().tol)]
    pub tol: f64,
    /// ε_K = K/R̄² (docs/eps_k-convergence.md).
    #[arg(long, default_value_t = d().eps_k)]
    pub eps_k: f64,
    /// Reference radius R_c of the continuous-phase exchange: the harmonic mean (conserves gas), the arithmetic mean, or the free-perimeter weighting.
    #[arg(long, value_parser = engine_value::<MeanField>, default_value_t = d().mean_field)]
    pub mean_field: MeanField,
    /// Turn the thin-film exchange off.
    #[arg(long)]
    pub no_films: bool,
    /// Whether --removal-threshold is a volume or a radius.
    #[arg(long, value_parser = engine_value::<RemovalBy>, default_value_t = d().removal)]
    pub removal: RemovalBy,
    /// A bubble below this volume (or radius) vanishes and its gas goes to its neighbours.
    #[arg(long, default_value_t = d().removal_threshold)]
    pub removal_threshold: f64,
    /// Relaxation of the prepared packing: the paper's overdamped steps, or FIRE.
    #[arg(long, value_parser = engine_value::<Relax>, default_value_t = d().relax)]
    pub relax: Relax,
    /// Mean initial radius R̄, the unit of length; also the force scale F0.
    #[arg(long, default_value_t = d().mean_radius)]
    pub mean_radius: f64,
    /// Standard deviation of the initial radii relative to R̄.
    #[arg(long, default_value_t = d().polydispersity)]
    pub polydispersity: f64,
    /// Number of log-spaced output times.
    #[arg(long, default_value_t = s().n_log)]
    pub n_log: usize,
    /// First log-spaced output time.
    #[arg(long, default_value_t = s().t_first)]
    pub t_first: f64,
    /// Linear output interval in t* (0 = none).
    #[arg(long, default_value_t = s().dt_linear)]
    pub dt_linear: f64,
    /// Times of the size distribution (the final state is always added).
    #[arg(long, value_delimiter = ',', default_value = "0")]
    pub distribution_times: Vec<f64>,
    /// Times of configuration snapshots (the final state is always added).
    #[arg(long, value_delimiter = ',', default_value = "0")]
    pub snapshot_times: Vec<f64>,
    /// Wall-time budget in seconds (0 = none).
    #[arg(long, default_value_t = d().wall_time_limit)]
    pub wall_time_limit: f64,
    /// overdamped: positions and volumes integrated together at the rate ratio ε_K;
    /// quasistatic: the ε_K → 0 limit, positions kept at force balance (ε_K is ignored).
    #[arg(long, value_parser = engine_value::<DynamicsMode>, default_value_t = d().dynamics)]
    pub dynamics: DynamicsMode,
    /// Overdamped mode: rkc (stabilised Runge–Kutta–Chebyshev, default: steps beyond
    /// Heun's stability limit, same tolerance) or heun (the adaptive Heun of earlier builds).
    #[arg(long, value_parser = engine_value::<Integrator>, default_value_t = d().integrator)]
    pub integrator: Integrator,
    /// Threads of this replica's pair sums (results are bit-identical for any count; pays
    /// from about 10⁵ bubbles, see docs/performance.md).
    #[arg(long, default_value_t = d().threads)]
    pub threads: usize,
    /// Quasistatic mode: force balance means max |F_i| ≤ this × the mean contact force.
    #[arg(long, default_value_t = d().force_tol)]
    pub force_tol: f64,
    /// Quasistatic mode: the relaxation to force balance, FIRE (default) or L-BFGS (the
    /// same criterion with fewer force evaluations; docs/quasistatic.md).
    #[arg(long, value_parser = engine_value::<Balance>, default_value_t = d().balance)]
    pub balance: Balance,
    /// Quasistatic mode: what the step's error control measures, the largest radius error
    /// (default) or the largest volume error as a radius error at R̄ (the vanishing bubbles
    /// no longer set the step; docs/quasistatic.md).
    #[arg(long, value_parser = engine_value::<ErrorNorm>, default_value_t = d().error_norm)]
    pub error_norm: ErrorNorm,
    /// Any engine parameter by its manifest key, applied after the flags above (repeatable):
    /// `--set skin=0.4`, `--set balance=lbfgs`, `--set relax_max_iter=500000`. The dedicated
    /// flags are aliases of the keys they name; `wetfoam schema` lists every key (the
    /// parameter columns of `runs`).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Seconds between checkpoints (OUT/checkpoints/<run_id>.ckpt; 0: only on SIGTERM/SIGINT/SIGHUP, which
    /// stop the run with exit code 75). Running the same command again resumes, bit-identically.
    #[arg(long, default_value_t = 300.0, value_name = "SECONDS")]
    pub checkpoint_every: f64,
    /// Replace the results of an earlier run in OUT (refused otherwise).
    #[arg(long)]
    pub force: bool,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
}

/// What `wetfoam run` writes into its directory: the layout of a sweep's (a single run is a
/// one-point dataset), with params.toml in place of the manifest.
const RUN_FILES: [&str; 9] = [
    "runs",
    "timeseries",
    "distributions",
    "histograms",
    "snapshots",
    "checkpoints",
    "runs.parquet",
    "params.toml",
    "report",
];

/// The engine's defaults: the flags' defaults are these, never retyped.
fn d() -> ModelParams {
    ModelParams::default()
}

/// The default output schedule.
fn s() -> Schedule {
    Schedule::default()
}

/// A value of one of the engine's parameter enums, spelled as in manifests
/// (`free_perimeter`; `free-perimeter` is accepted too); a wrong one lists the right ones.
fn engine_value<T: serde::de::DeserializeOwned>(v: &str) -> Result<T, String> {
    T::deserialize(toml::Value::String(v.replace('-', "_"))).map_err(|e| e.to_string())
}

/// Why OUT must not take this run's results: it holds a finished run (unless `force`), a
/// sweep, or files wetfoam does not write.
fn refuse_out(out: &std::path::Path, force: bool) -> Option<String> {
    let rd = std::fs::read_dir(out).ok()?;
    let names: Vec<String> = rd
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    if names.iter().any(|n| n == "manifest.toml" || n == "manifests") {
        return Some(format!("{} holds a sweep's results", out.display()));
    }
    let foreign: Vec<&String> = names
        .iter()
        .filter(|n| {
            !RUN_FILES.contains(&n.as_str())
                && !store::dataset::DERIVED_TABLES.contains(&n.as_str())
                && !n.ends_with(store::atomic::TEMPORARY_SUFFIX)
        })
        .collect();
    if let Some(f) = foreign.first() {
        return Some(format!("{} holds files wetfoam does not write ({f}…)", out.display()));
    }
    let records = std::fs::read_dir(out.join("runs")).is_ok_and(|mut rd| rd.next().is_some());
    if !force && (names.iter().any(|n| n == "runs.parquet") || records) {
        return Some(format!(
            "{} holds the results of an earlier run; pass --force to replace them",
            out.display()
        ));
    }
    None
}

/// The parameters of a run's identity whose values differ between the params.toml kept in
/// its directory and `p`, as `key: kept -> now`.
fn differing_keys(kept: &str, p: &ModelParams) -> Vec<String> {
    let Ok(kept) = kept.parse::<toml::Table>() else {
        return vec![];
    };
    let Ok(now) = toml::Table::try_from(p) else {
        return vec![];
    };
    now.iter()
        .filter(|(k, _)| k.as_str() != "threads")
        .filter(|(k, v)| kept.get(k.as_str()) != Some(v))
        .map(|(k, v)| {
            let was = kept.get(k.as_str()).map_or("absent".to_string(), |w| w.to_string());
            format!("{k}: {was} there, {v} now")
        })
        .collect()
}

/// `p` with one `KEY=VALUE` of `--set` applied: the key is a parameter's manifest key, the
/// value TOML (a bare word is read as a string, so `balance=lbfgs` needs no quotes; an
/// integer is accepted where a number is expected).
fn apply_set(p: ModelParams, kv: &str) -> Result<ModelParams> {
    let Some((key, value)) = kv.split_once('=') else {
        bail!("`--set {kv}`: expected KEY=VALUE, e.g. `--set skin=0.4`");
    };
    let (key, value) = (key.trim(), value.trim());
    if key == "seed" {
        let seed = value
            .parse::<u64>()
            .map_err(|e| anyhow::anyhow!("`--set seed={value}`: expected an unsigned integer ({e})"))?;
        return Ok(ModelParams { seed, ..p });
    }
    if parameter(key).is_none() {
        let known: Vec<&str> = PARAMETERS.iter().map(|q| q.name).collect();
        bail!("`--set {kv}`: no parameter `{key}` (known: seed, {})", known.join(", "));
    }
    // the seed spans u64, TOML integers do not: it is carried aside
    let seed = p.seed;
    let mut t = toml::Table::try_from(ModelParams { seed: 0, ..p }).expect("parameters serialise");
    let parsed = match (&t[key], wetfoam::sweep::sets::set_value(value)) {
        (toml::Value::Float(_), toml::Value::Integer(i)) => toml::Value::Float(i as f64),
        (_, v) => v,
    };
    t.insert(key.to_string(), parsed);
    let q: ModelParams = t
        .try_into()
        .map_err(|e: toml::de::Error| anyhow::anyhow!("`--set {kv}`: {}", e.message()))?;
    Ok(ModelParams { seed, ..q })
}

/// How the user names a parameter on this command line: its flag if it has one, else
/// `--set KEY`.
fn spelled(name: &str) -> String {
    let long = name.replace('_', "-");
    let cmd = RunArgs::augment_args(clap::Command::new("run"));
    if cmd.get_arguments().any(|a| a.get_long() == Some(long.as_str())) {
        format!("--{long}")
    } else {
        format!("--set {name}")
    }
}

impl RunArgs {
    /// The parameters of the flags, then of every `--set` in order.
    pub fn params(&self) -> Result<ModelParams> {
        let flags = ModelParams {
            phi: self.phi,
            kappa: self.kappa,
            n: self
                .n
                .unwrap_or_else(|| wetfoam::engine::params::protocol_n(self.kappa)),
            mean_radius: self.mean_radius,
            polydispersity: self.polydispersity,
            seed: self.seed,
            t_end: self.t_end,
            n_min: self.n_min,
            tol: self.tol,
            mean_field: self.mean_field,
            removal: self.removal,
            removal_threshold: self.removal_threshold,
            eps_k: self.eps_k,
            films: !self.no_films,
            relax: self.relax,
            wall_time_limit: self.wall_time_limit,
            dynamics: self.dynamics,
            force_tol: self.force_tol,
            balance: self.balance,
            error_norm: self.error_norm,
            integrator: self.integrator,
            threads: self.threads,
            ..ModelParams::default()
        };
        self.set.iter().try_fold(flags, |p, kv| apply_set(p, kv))
    }

    pub fn schedule(&self) -> Schedule {
        Schedule {
            n_log: self.n_log,
            t_first: self.t_first,
            dt_linear: self.dt_linear,
            distribution_times: self.distribution_times.clone(),
            snapshot_times: self.snapshot_times.clone(),
            final_state: true,
        }
    }
}

pub fn main(a: RunArgs) -> Result<Exit> {
    // first, so that a signal arriving at once is already a checkpointed stop
    let stop = super::stop_flag()?;
    let every = super::checkpoint_period(a.checkpoint_every)?;
    let p = a.params()?;
    // the validator every path shares, told in the flag the user typed
    if let Err(e) = p.validate() {
        bail!("`{}` = {}: expected {}", spelled(e.name), e.value, e.expected);
    }
    let sched = a.schedule();
    if let Err(e) = sched.check(p.t_end).and_then(|()| sched.check_size(p.n)) {
        bail!("`--{}`: {}", e.key.replace('_', "-"), e.message);
    }
    if let Some(why) = refuse_out(&a.out, a.force) {
        bail!("{why}; choose another --out");
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("cannot create output directory {}", a.out.display()))?;
    // a single run is replica 0 of its own one-point sweep: the sweep's id scheme and layout
    let id = wetfoam::sweep::expand::run_id(&p, &sched, None, 0);
    let ds = store::dataset::Dataset::create(&a.out)?;
    claim_out(&a, &ds, &id, &p)?;
    // written first, so that an interrupted run's directory says which parameters it holds
    store::atomic::write_bytes(&a.out.join("params.toml"), toml::to_string(&p)?.as_bytes())?;
    wetfoam::errln!(
        "wetfoam run {id}: N = {}, φ = {}, κ = {}, ε_K = {}, t_end = {}",
        p.n,
        p.phi,
        p.kappa,
        p.eps_k,
        p.t_end
    );
    let started = Instant::now();
    let turn_started = store::checkpoint::unix_now();
    let quiet = a.quiet;
    let mut r0 = f64::NAN;
    let mut progress = |s: &wetfoam::engine::observe::Sample| {
        if r0.is_nan() {
            r0 = s.mean_r;
        }
        if !quiet {
            wetfoam::errln!("{}", progress_line(s, r0, started.elapsed().as_secs_f64()));
        }
    };
    let ckpt = ds.checkpoint(&id);
    let c = Checkpointing {
        path: &ckpt,
        run_id: &id,
        every,
        stop: Some(&stop),
    };
    let log = |line: String| wetfoam::errln!("{line}");
    let ended = run_checkpointed(&p, &sched, &c, &mut || Ok(None), &mut progress, &log, &mut |why| {
        wetfoam::errln!("  checkpoint {} discarded, the run starts again: {why}", ckpt.display())
    })?;
    let (out, wall) = match ended {
        Ended::Finished { out, seconds } => (out, seconds),
        Ended::Suspended { t_star } => {
            wetfoam::outln!(
                "run {id} stopped by a signal at t* = {t_star:.6}; checkpoint {} (run the same command to resume)",
                ckpt.display()
            );
            return Ok(Exit::Checkpointed);
        }
        Ended::Interrupted => {
            wetfoam::outln!(
                "run {id} stopped by a signal while preparing its packing; nothing to keep (run the same command to start again)"
            );
            return Ok(Exit::Checkpointed);
        }
    };
    write_results(&ds, &id, &p, &out, wall, turn_started)?;
    summarise(&id, &p, &out, wall);
    wetfoam::outln!("  output         {}", a.out.display());
    if let End::Failed(e) = &out.end {
        wetfoam::errln!("error: the run failed: {e}");
        return Ok(Exit::Incomplete);
    }
    Ok(Exit::Success)
}

/// One run per directory: with --force an earlier one is replaced, with what was derived
/// from it; without it another run's files (finished, or a checkpoint of an interrupted
/// one) are refused, naming the parameters that differ, so that a resume with one flag
/// changed never destroys work.
fn claim_out(a: &RunArgs, ds: &store::dataset::Dataset, id: &str, p: &ModelParams) -> Result<()> {
    let others: Vec<String> = ds.stored_ids().into_iter().filter(|o| *o != *id).collect();
    if !a.force && !others.is_empty() {
        let kept = store::owned::read_capped(&a.out.join("params.toml")).ok();
        let differ = kept.as_deref().map(|k| differing_keys(k, p)).unwrap_or_default();
        bail!(
            "{} holds run {} of other parameters{}: nothing was changed; rerun with those values to resume it, pass --force to replace it, or choose another --out",
            a.out.display(),
            others[0],
            if differ.is_empty() {
                String::new()
            } else {
                format!(" ({})", differ.join(", "))
            }
        );
    }
    for other in ds.stored_ids().into_iter().filter(|o| a.force || *o != *id) {
        if ds.remove_replica(&other)? > 0 && other != *id {
            wetfoam::errln!("  removed the files of run {other} (--force): this directory now holds run {id}");
        }
    }
    if a.force {
        // and what was derived from it
        let derived = store::dataset::DERIVED_TABLES.iter().copied();
        for f in ["runs.parquet", "report/index.html", "report/summary.md"]
            .into_iter()
            .chain(derived)
        {
            store::atomic::remove_if_present(&a.out.join(f))?;
        }
    }
    Ok(())
}

/// A progress line of the run: t*, N, ⟨R⟩ growth, z, the force residual, the mean step.
fn progress_line(s: &wetfoam::engine::observe::Sample, r0: f64, seconds: f64) -> String {
    format!(
        "  t* = {:>10.4}  N = {:>6}  <R>/<R>0 = {:.4}  z = {}  residual = {:.2e}  dt = {}  [{:.1} s]",
        s.t_star,
        s.n,
        s.mean_r / r0,
        // no backbone, no step yet: nothing to show
        if s.z.is_nan() {
            "– (no backbone)".to_string()
        } else {
            format!("{:.3}", s.z)
        },
        s.residual_rel,
        if s.steps.mean_dt().is_nan() {
            "–".to_string()
        } else {
            format!("{:.3e}", s.steps.mean_dt())
        },
        seconds
    )
}

/// The replica's tables, the runs table of the one-point dataset, then the checkpoint gone.
fn write_results(
    ds: &store::dataset::Dataset,
    id: &str,
    p: &ModelParams,
    out: &wetfoam::engine::run::RunOutput,
    wall: f64,
    turn_started: u64,
) -> Result<()> {
    let md = vec![
        ("wetfoam.version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        ("wetfoam.schema_version".to_string(), tables::SCHEMA_VERSION.to_string()),
        ("wetfoam.run_id".to_string(), id.to_string()),
        ("wetfoam.seed".to_string(), p.seed.to_string()),
    ];
    let provenance = tables::Provenance::here(turn_started);
    let info = tables::RunInfo {
        run_id: id,
        point: tables::SINGLE_POINT,
        params: p,
        wall_seconds: wall,
        sweep: "",
        replica: 0,
        manifest_hash: "",
        provenance: &provenance,
    };
    let parts = [
        tables::timeseries(id, out),
        tables::distributions(id, out),
        tables::histograms(id, out),
        tables::snapshots(id, out),
    ];
    ds.write_replica(id, &parts, &tables::runs(&[(info, out)]), &md)?;
    ds.assemble_runs(&[id.to_string()], &md)?;
    // the results are written: the checkpoint has served
    ds.remove_checkpoint(id)?;
    Ok(())
}

/// The run's summary on stdout: end, bubbles, ⟨R⟩, gas drift, z, preparation and steps.
fn summarise(id: &str, p: &ModelParams, out: &wetfoam::engine::run::RunOutput, wall: f64) {
    let (first, last) = (out.samples.first(), out.samples.last());
    wetfoam::outln!(
        "run {id} ended by {} at t* = {:.4} after {:.1} s",
        out.end.reason(),
        out.t_star_final,
        wall
    );
    if let (Some(f), Some(l)) = (first, last) {
        wetfoam::outln!("  bubbles        {} -> {} ({} removed)", f.n, l.n, out.removed);
        wetfoam::outln!(
            "  <R>            {:.6e} -> {:.6e} (x{:.4})",
            f.mean_r,
            l.mean_r,
            l.mean_r / f.mean_r
        );
        wetfoam::outln!("  gas drift      {:.3e} (relative)", l.volume_drift);
        let z = |z: f64| {
            if z.is_nan() {
                "– (no backbone)".to_string()
            } else {
                format!("{z:.4}")
            }
        };
        wetfoam::outln!("  z              {} -> {}", z(f.z), z(l.z));
    }
    if let Some(prep) = &out.preparation {
        wetfoam::outln!(
            "  preparation    {} compression steps, relaxation {} iterations ({}), residual {:.2e}",
            prep.compress_steps,
            prep.relax.iterations,
            if prep.relax.converged {
                "converged"
            } else {
                "NOT converged"
            },
            prep.relax.residual
        );
    }
    wetfoam::outln!(
        "  steps          {} accepted, {} rejected, mean dt {:.4}",
        out.steps.accepted,
        out.steps.rejected(),
        out.steps.mean_dt()
    );
    let st = &out.steps;
    if p.dynamics == DynamicsMode::Quasistatic {
        wetfoam::outln!(
            "  quasistatic    rejected: {} error, {} volume, {} rearrangement, {} relaxation; {} rearrangements crossed; {} relaxation iterations ({:.0} per accepted step); largest residual {:.2e}",
            st.rejected_error,
            st.rejected_volume,
            st.rejected_rearrangement,
            st.rejected_relax,
            st.rearrangements,
            st.relax_iterations,
            st.relax_iterations as f64 / st.accepted.max(1) as f64,
            st.residual_max
        );
        if let Some(t) = out.t_star_arrest {
            wetfoam::outln!("  arrest         at t* = {t:.4}");
        }
    }
}

//! `wetfoam plan`: the replicas a manifest expands into, without running anything.

use crate::Exit;
use anyhow::Result;
use clap::Args;
use std::io::Write;
use std::path::PathBuf;
use wetfoam::sweep::{expand, sets};

#[derive(Args, Debug)]
#[command(
    after_help = "EXAMPLES:\n  wetfoam plan sweeps/smoke.toml\n  wetfoam plan sweeps/jamming-fine-scan.toml --summary\n  wetfoam plan sweeps/smoke.toml --set model.n=400 --effective   # the manifest a sweep would record"
)]
pub struct PlanArgs {
    /// The sweep manifest (TOML).
    pub manifest: PathBuf,
    /// Print one line per grid point (replicas, N, t_end, estimated engine time) instead
    /// of one per replica.
    #[arg(long)]
    pub summary: bool,
    /// Results directory whose completed replicas calibrate the time estimate
    /// [default: results/<sweep name>].
    #[arg(short, long)]
    pub out: Option<PathBuf>,
    /// Override a manifest value, as for `sweep` (repeatable).
    #[arg(long, value_name = "KEY.PATH=VALUE")]
    pub set: Vec<String>,
    /// Print the effective manifest (the file with every --set applied: what a sweep
    /// records and hashes) once it has been checked, and nothing else.
    #[arg(long)]
    pub effective: bool,
}

pub fn main(a: PlanArgs) -> Result<Exit> {
    let (m, src) = sets::load_with_sets(&a.manifest, &a.set)?;
    let plan = expand::expand(&m)?;
    if a.effective {
        wetfoam::out!("{src}");
        return Ok(Exit::Success);
    }
    let points = expand::points(&m);
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let total: f64 = plan.iter().map(|r| r.cost()).sum();
    writeln!(
        out,
        "sweep {}: {points} grid points x {} replicas = {} replicas (seed {})",
        m.name,
        m.replicas,
        plan.len(),
        m.seed
    )?;
    for (k, v) in &m.axes {
        let vals: Vec<String> = v.iter().map(|x| x.to_string()).collect();
        writeln!(out, "  axis {k} ({}): {}", v.len(), vals.join(", "))?;
    }
    writeln!(
        out,
        "  relative cost (Σ n·t_end/ε_K and the mechanics solves): {total:.3e}"
    )?;
    use wetfoam::sweep::select::{REFERENCE_SECONDS_PER_COST, calibrate, duration, wall_seconds};
    let rate = {
        let dir = a.out.clone().unwrap_or_else(|| PathBuf::from("results").join(&m.name));
        let (rate, basis) = match calibrate(&wetfoam::store::dataset::Dataset::open(&dir), &plan) {
            Some((rate, n)) => (
                rate,
                format!("calibrated on {n} completed replicas in {}", dir.display()),
            ),
            None => (
                REFERENCE_SECONDS_PER_COST,
                "rate of the reference machine, 2-core CI kind".into(),
            ),
        };
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let all: Vec<&expand::Replica> = plan.iter().collect();
        writeln!(
            out,
            "  estimated time: {} of engine time, {} on {cores} cores ({basis})",
            duration(total * rate),
            duration(wall_seconds(&all, rate, cores))
        )?;
        let ds = wetfoam::store::dataset::Dataset::open(&dir);
        let earlier = wetfoam::sweep::exec::earlier_default_work(&m, &plan, &ds).len();
        if earlier > 0 {
            let why = wetfoam::sweep::exec::earlier_default_refusal(earlier, &dir);
            writeln!(out, "  note: `wetfoam sweep` would refuse this directory: {why}")?;
        }
        rate
    };
    if a.summary {
        // grid points in plan order, each with its replicas
        let mut points: Vec<(String, Vec<&expand::Replica>)> = vec![];
        for r in &plan {
            let label = r.point_label();
            match points.iter_mut().find(|(l, _)| *l == label) {
                Some((_, v)) => v.push(r),
                None => points.push((label, vec![r])),
            }
        }
        writeln!(
            out,
            "{:>8} {:>7} {:>8} {:>12}  point",
            "replicas", "n", "t_end", "engine time"
        )?;
        for (label, reps) in &points {
            let cost: f64 = reps.iter().map(|r| r.cost()).sum();
            writeln!(
                out,
                "{:>8} {:>7} {:>8} {:>12}  {label}",
                reps.len(),
                reps[0].params.n,
                reps[0].params.t_end,
                duration(cost * rate)
            )?;
        }
    } else {
        writeln!(out, "{:<18} {:>20} {:>4} {:>7}  point", "run_id", "seed", "rep", "n")?;
        for r in &plan {
            writeln!(
                out,
                "{:<18} {:>20} {:>4} {:>7}  {}",
                r.run_id,
                r.seed,
                r.replica,
                r.params.n,
                r.point_label()
            )?;
        }
    }
    out.flush()?;
    Ok(Exit::Success)
}

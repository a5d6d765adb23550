//! Fits against synthetic data with known answers, degenerate input, and the regression
//! check against a stored reference.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::collections::BTreeMap;
use std::process::Command;
use wetfoam::store::dataset::{column_f64, column_str, read_all};

mod common;
use wetfoam::fit::coarsening::{coarsening_time, exponents};
use wetfoam::fit::jamming::divergence;
use wetfoam::fit::lsq::t95;

#[test]
fn growth_exponent_intervals_cover_the_truth() {
    let alpha = 0.43;
    let noise = Normal::new(0.0f64, 0.02).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let t: Vec<f64> = (0..25).map(|k| 10f64.powf(k as f64 / 8.0)).collect();
    let mut covered = 0;
    for _ in 0..200 {
        let r: Vec<f64> = t
            .iter()
            .map(|x| 0.006 * x.powf(alpha) * noise.sample(&mut rng).exp())
            .collect();
        let n: Vec<f64> = t.iter().map(|x| 1e4 * x.powf(-2.0 * alpha)).collect();
        let e = exponents(&t, &r, &n, 1.0, 1.0).unwrap();
        let h = t95(e.alpha.points - 2) * e.alpha.se_slope;
        if (e.alpha.slope - alpha).abs() <= h {
            covered += 1;
        }
        // N exact: ν = −2α to round-off
        assert!((e.nu.slope + 2.0 * alpha).abs() < 1e-10);
    }
    eprintln!("coverage: alpha {covered}/200");
    assert!(covered >= 180, "95% intervals covered α in {covered}/200 trials");
}

fn synthetic_taus(rng: &mut ChaCha8Rng, phi_c: f64, beta: f64, reps: usize) -> Vec<(f64, Vec<f64>)> {
    let noise = Normal::new(0.0f64, 0.1).unwrap();
    [0.877, 0.88, 0.885, 0.89, 0.90, 0.92]
        .iter()
        .map(|&p| {
            (
                p,
                (0..reps)
                    .map(|_| 2.0 * (p - phi_c).powf(-beta) * noise.sample(rng).exp())
                    .collect(),
            )
        })
        .collect()
}

#[test]
fn jamming_divergence_recovers_phi_c_and_beta_with_covering_intervals() {
    let (phi_c, beta) = (0.873, 0.7);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let (mut cov_b, mut cov_p) = (0, 0);
    let trials = 200;
    for trial in 0..trials {
        let s = synthetic_taus(&mut rng, phi_c, beta, 10);
        let d = divergence(&s, 100, trial as u64).unwrap();
        if d.ci_beta.0 <= beta && beta <= d.ci_beta.1 {
            cov_b += 1;
        }
        if d.ci_phi_c.0 <= phi_c && phi_c <= d.ci_phi_c.1 {
            cov_p += 1;
        }
    }
    eprintln!("coverage: beta {cov_b}/{trials}, phi_c {cov_p}/{trials}");
    assert!(
        cov_b >= trials * 9 / 10 && cov_p >= trials * 9 / 10,
        "coverage β {cov_b}/{trials}, φ_c {cov_p}/{trials}"
    );
    // and without noise the fit is exact
    let exact: Vec<(f64, Vec<f64>)> = [0.877, 0.88, 0.885, 0.89, 0.90, 0.92]
        .iter()
        .map(|&p| (p, vec![2.0 * (p - phi_c).powf(-beta)]))
        .collect();
    let d = divergence(&exact, 0, 0).unwrap();
    assert!((d.phi_c - phi_c).abs() < 1e-6 && (d.beta - beta).abs() < 1e-4, "{d:?}");
}

#[test]
fn degenerate_input_gives_messages_not_numbers() {
    // one point
    assert!(
        exponents(&[1.0], &[1.0], &[10.0], 1.0, 0.0)
            .unwrap_err()
            .contains("no late-time window")
    );
    // no late-time window
    let t = [0.0, 1.0, 2.0, 3.0];
    assert!(
        exponents(&t, &[1.0, 1.1, 1.2, 1.3], &[9.0; 4], 1.0, 10.0)
            .unwrap_err()
            .contains("no late-time window")
    );
    // NaN rows are skipped, not propagated
    // (0, 1) and (2, 2) remain; 1.5 is reached halfway, linearly in t* from t* = 0
    assert_eq!(coarsening_time(&[0.0, 1.0, 2.0], &[1.0, f64::NAN, 2.0]), Some(1.0));
    // all τ_c missing: the divergence refuses
    let none: Vec<(f64, Vec<f64>)> = (0..5).map(|k| (0.88 + 0.01 * k as f64, vec![])).collect();
    assert!(divergence(&none, 10, 0).unwrap_err().contains("at least 4"));
}

#[test]
fn check_passes_unchanged_and_fails_edited_reference() {
    let bin = env!("CARGO_BIN_EXE_wetfoam");
    let (_dir, out) = tiny_sweep("f", 8.0, 2);
    let d = out.parent().unwrap();
    let reference = d.join("ref.toml");
    let o = Command::new(bin)
        .args(["fit", "--quiet"])
        .arg(&out)
        .arg("--save-reference")
        .arg(&reference)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // no replica reached τ_c (t_end = 8): α is null for each, with the reason, not a slope
    let fits = read_all(&out.join("fits.parquet")).unwrap();
    let q = column_str(&fits, "quantity").unwrap();
    let run = column_str(&fits, "run_id").unwrap();
    let v = column_f64(&fits, "value").unwrap();
    let note = column_str(&fits, "note").unwrap();
    let alpha: Vec<usize> = (0..q.len())
        .filter(|&k| q[k] == "alpha" && !run[k].is_empty())
        .collect();
    assert!(!alpha.is_empty());
    for k in alpha {
        assert!(v[k].is_nan(), "alpha {} of a replica that never reached tau_c", v[k]);
        assert!(note[k].contains("tau_c not reached"), "{}", note[k]);
    }
    let o = check(&out, &reference);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stdout));
    // edit one stored value beyond its tolerance
    let text = std::fs::read_to_string(&reference).unwrap();
    let mut r: wetfoam::fit::reference::Reference = toml::from_str(&text).unwrap();
    assert!(!r.quantity.is_empty());
    // a replica-level τ_c (the tiny sweep's replicas stop before τ_c, so it is a bound; α
    // is then null and not in the reference)
    let q = r
        .quantity
        .iter_mut()
        .find(|q| q.quantity == "tau_c" && q.value.is_finite())
        .expect("tau_c in the reference");
    q.value += 10.0 * q.tol + 1e-6;
    let edited = d.join("edited.toml");
    std::fs::write(&edited, toml::to_string(&r).unwrap()).unwrap();
    let o = check(&out, &edited);
    assert_eq!(o.status.code(), Some(4));
    assert!(String::from_utf8_lossy(&o.stdout).contains("MOVED"));
}

#[test]
fn replicas_that_end_before_tau_c_are_bounds_and_empty_references_are_refused() {
    // t_end far below τ_c: every replica ends (by t_end) before <R> reaches 1.5 <R>(0)
    let (_dir, out) = tiny_sweep("c", 1.5, 3);
    let d = out.parent().unwrap();
    fit_ok(&out);
    let fits = read_all(&out.join("fits.parquet")).unwrap();
    let col = |c: &str| column_str(&fits, c).unwrap();
    let (q, id, est, by) = (col("quantity"), col("run_id"), col("estimate"), col("censored_by"));
    let value = column_f64(&fits, "value").unwrap();
    let tau: Vec<usize> = (0..q.len()).filter(|&k| q[k] == "tau_c").collect();
    assert_eq!(tau.len(), 4, "three replicas and the grid point");
    for &k in &tau {
        assert_eq!(est[k], "lower_bound", "row {k}");
        // bounded by the replicas' last t*, the t_end they ended at
        assert!((value[k] - 1.5).abs() < 1e-9, "bound {}", value[k]);
        if id[k].is_empty() {
            assert_eq!(by[k], "3 of 3 replicas bounded");
        } else {
            assert_eq!(by[k], "t_end");
        }
    }
    // the bound is flagged beside the value, so a pivot or a mean can leave it out
    let bound = fits.column_by_name("is_bound").unwrap();
    let bound = bound.as_any().downcast_ref::<arrow_array::BooleanArray>().unwrap();
    for k in 0..q.len() {
        assert_eq!(bound.value(k), est[k] == "lower_bound", "row {k} ({})", q[k]);
    }
    // fractions keep their intervals inside [0, 1]
    let [lo, hi] = ["ci_low", "ci_high"].map(|c| column_f64(&fits, c).unwrap());
    let fractions: Vec<usize> = (0..q.len())
        .filter(|&k| (q[k] == "jamming" || q[k].ends_with("fraction")) && !(lo[k].is_nan() && hi[k].is_nan()))
        .collect();
    assert!(
        fractions.iter().any(|&k| q[k] == "jamming"),
        "the jamming fraction has an interval"
    );
    for k in fractions {
        assert!(
            lo[k] >= 0.0 && hi[k] <= 1.0 && lo[k] <= value[k] && value[k] <= hi[k],
            "{}: [{}, {}]",
            q[k],
            lo[k],
            hi[k]
        );
    }
    // the wide table: one row for the one grid point, each quantity as the long table has it
    let wide = read_all(&out.join("fits_wide.parquet")).unwrap();
    assert_eq!(wide.num_rows(), 1);
    let note = col("note");
    let point = (0..q.len()).filter(|&k| id[k].is_empty() && !col("point_id")[k].is_empty());
    let mut compared = 0;
    for k in point {
        if let Ok(w) = column_f64(&wide, &q[k]) {
            assert!(
                w[0] == value[k] || (w[0].is_nan() && value[k].is_nan()),
                "{}: {} against {}",
                q[k],
                w[0],
                value[k]
            );
            let b = wide.column_by_name(&format!("{}_is_bound", q[k])).unwrap();
            let b = b.as_any().downcast_ref::<arrow_array::BooleanArray>().unwrap();
            assert_eq!(b.value(0), est[k] == "lower_bound", "{}", q[k]);
            compared += 1;
        }
        if q[k] == "jamming" {
            assert_eq!(column_str(&wide, "jamming_class").unwrap()[0], note[k]);
        }
    }
    assert!(compared >= 8, "{compared} quantities compared");
    // a reference without quantities checks nothing: refused
    let empty = d.join("empty.toml");
    std::fs::write(&empty, "description = \"nothing\"\nquantity = []\n").unwrap();
    let o = check(&out, &empty);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("holds no quantity"));
    // a tolerance that is not a number accepts anything: refused
    let nan_tol = d.join("nan.toml");
    std::fs::write(
        &nan_tol,
        "description = \"x\"\n[[quantity]]\nquantity = \"alpha\"\nvalue = 0.3\ntol = nan\n",
    )
    .unwrap();
    let o = check(&out, &nan_tol);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("expected finite numbers"));
}

#[test]
fn fit_skips_a_replica_whose_completion_record_was_removed() {
    let (_dir, out) = tiny_sweep("s", 1.5, 2);
    let replicas = |out: &std::path::Path| {
        fit_ok(out);
        let fits = read_all(&out.join("fits.parquet")).unwrap();
        let q = column_str(&fits, "quantity").unwrap();
        let id = column_str(&fits, "run_id").unwrap();
        (0..q.len()).filter(|&k| q[k] == "tau_c" && !id[k].is_empty()).count()
    };
    assert_eq!(replicas(&out), 2);
    // a record removed to rerun its replica: runs.parquet is stale until the next sweep
    let record = std::fs::read_dir(out.join("runs"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    std::fs::remove_file(record).unwrap();
    assert_eq!(replicas(&out), 1, "the stale row was fitted");
}

/// A one-point sweep of `replicas` small replicas at φ = 0.9, κ = 0.3 to `t_end`, run in a
/// fresh directory named after the test; returns that directory (removed on drop) and the
/// results directory inside it.
fn tiny_sweep(name: &str, t_end: f64, replicas: usize) -> (common::Scratch, std::path::PathBuf) {
    let d = common::scratch(name);
    let m = d.join("m.toml");
    std::fs::write(
        &m,
        format!(
            "schema_version = 1\n[sweep]\nname = \"{name}\"\nseed = 3\n[model]\nn = 150\nt_end = {t_end:?}\nn_min = 30\neps_k = 4e-3\ncompress_time = 20.0\nkappa = 0.3\n[grid]\nphi = [0.9]\nreplicas = {replicas}\n"
        ),
    )
    .unwrap();
    let out = d.join("out");
    common::sweep_ok(&m, &out, &[]);
    (d, out)
}

/// `wetfoam fit --quiet DIR`, which must succeed.
fn fit_ok(out: &std::path::Path) {
    let o = Command::new(env!("CARGO_BIN_EXE_wetfoam"))
        .args(["fit", "--quiet"])
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// `wetfoam check DIR --against REFERENCE`.
fn check(out: &std::path::Path, reference: &std::path::Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_wetfoam"))
        .arg("check")
        .arg(out)
        .arg("--against")
        .arg(reference)
        .output()
        .unwrap()
}

/// The record's rule for "coarsening stopped" (`stopped_fraction`, `stopped_boundary`)
/// against what is known of each point: at κ = 0 an unjammed packing (φ = 0.80) stops in
/// both modes, and in the quasistatic mode the rule agrees with the engine's arrest at every
/// point; a jammed packing (φ = 0.90) and every packing with a continuous phase (κ = 0.1,
/// through which rattlers exchange) go on. Each mode's κ = 0 family then has its boundary
/// between the two gas fractions.
#[test]
fn coarsening_stopped_is_read_off_the_record_in_both_modes() {
    let d = common::scratch("stopped-rule");
    let m = d.join("m.toml");
    std::fs::write(
        &m,
        "schema_version = 1\n[sweep]\nname = \"stopped\"\nseed = 5\n[model]\nn = 150\nt_end = 8.0\nn_min = 30\neps_k = 1e-4\ncompress_time = 20.0\nintegrator = \"heun\"\n[grid]\ndynamics = [\"overdamped\", \"quasistatic\"]\nkappa = [0.0, 0.1]\nphi = [0.80, 0.90]\nreplicas = 1\n",
    )
    .unwrap();
    let out = d.join("out");
    common::sweep_ok(&m, &out, &[]);
    fit_ok(&out);
    let b = read_all(&out.join("fits.parquet")).unwrap();
    let (q, point) = (column_str(&b, "quantity").unwrap(), column_str(&b, "point_id").unwrap());
    let value = column_f64(&b, "value").unwrap();
    let rows = |quantity: &str| -> BTreeMap<String, f64> {
        (0..q.len())
            .filter(|&i| q[i] == quantity)
            .map(|i| (point[i].clone(), value[i]))
            .collect()
    };
    let stopped = rows("stopped_fraction");
    assert_eq!(stopped.len(), 8, "{stopped:?}");
    for (p, v) in &stopped {
        let want = if p.contains("kappa=0 ") && p.ends_with("phi=0.8") {
            1.0
        } else {
            0.0
        };
        assert_eq!(*v, want, "stopped_fraction at {p}");
    }
    // a stop of a Heun replica (named in [model]) at the default tolerance is named as one
    // the rule cannot vouch for; the quasistatic mode's stops are not
    let note = column_str(&b, "note").unwrap();
    for i in (0..q.len()).filter(|&i| q[i] == "stopped_fraction" && value[i] > 0.0) {
        let heun = point[i].contains("overdamped");
        assert_eq!(
            note[i].contains("by Heun at tol above 1e-8"),
            heun,
            "{}: {}",
            point[i],
            note[i]
        );
    }
    let arrest = rows("arrest_fraction");
    assert_eq!(arrest.len(), 4, "{arrest:?}");
    for (p, v) in &arrest {
        assert_eq!(stopped[p], *v, "the two rules disagree at {p}");
    }
    let boundary = rows("stopped_boundary");
    for mode in ["overdamped", "quasistatic"] {
        let phi_a = boundary[&format!("dynamics={mode} kappa=0")];
        assert!((phi_a - 0.85).abs() < 1e-3, "{mode}: {phi_a}");
        assert!(boundary[&format!("dynamics={mode} kappa=0.1")].is_nan());
    }
    // the report sets the overdamped boundary beside the quasistatic limit
    let o = Command::new(env!("CARGO_BIN_EXE_wetfoam"))
        .arg("report")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(out.join("report/index.html")).unwrap();
    let fig = &html[html.find("<figure id=\"stopped-eps-k\"").expect("the figure is drawn")..];
    let fig = &fig[..fig.find("</figure>").unwrap()];
    for want in [
        "quasistatic limit",
        "κ = 0, N = 150, ε_K = 0.0001: φ = 0.8500",
        "κ = 0.1, N = 150, quasistatic: no replica stopped",
        "1 of these by Heun at tol above 1e-8",
    ] {
        assert!(fig.contains(want), "{want:?} not in the figure");
    }
}

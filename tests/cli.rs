//! The binary on temporary directories: determinism across thread counts, schema
//! conformance of what it writes, and clear errors for bad input.

use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::path::Path;
use std::process::Command;

mod common;

const BIN: &str = env!("CARGO_BIN_EXE_wetfoam");

fn tmpdir(name: &str) -> common::Scratch {
    common::scratch(&format!("test-{name}"))
}

fn small_run(out: &Path, threads: &str) {
    let st = Command::new(BIN)
        .env("RAYON_NUM_THREADS", threads)
        .args([
            "run", "--phi", "0.9", "--kappa", "0.2", "--n", "200", "--t-end", "5", "--seed", "11", "--n-min", "40",
            "--eps-k", "4e-3",
        ])
        .args([
            "--distribution-times",
            "0,1",
            "--snapshot-times",
            "0,2",
            "--quiet",
            "--out",
        ])
        .arg(out)
        .output()
        .unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
}

#[test]
fn same_seed_gives_bit_identical_tables_with_1_and_2_threads() {
    let (a, b) = (tmpdir("det1"), tmpdir("det2"));
    small_run(&a, "1");
    small_run(&b, "2");
    let (x, y) = (common::part_files(&a), common::part_files(&b));
    assert_eq!(
        x.len(),
        4,
        "one part per table: {:?}",
        x.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    assert!(x.iter().all(|f| f.1.len() > 100));
    assert!(x == y, "the tables differ between thread counts");
}

/// A single run is a one-point dataset: a sweep's folders, one part per table named by the
/// run id, runs.parquet assembled, and the readers of sweeps (fit) read it as they are.
/// Replacing it with --force and other parameters leaves only the new run.
#[test]
fn a_run_writes_the_layout_of_a_sweep_and_force_replaces_it_whole() {
    let d = tmpdir("layout");
    small_run(&d, "1");
    let ids: Vec<String> = std::fs::read_dir(d.join("runs"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().trim_end_matches(".parquet").to_string())
        .collect();
    assert_eq!(ids.len(), 1);
    for t in ["timeseries", "distributions", "histograms", "snapshots"] {
        assert!(d.join(t).join(format!("{}.parquet", ids[0])).exists(), "{t}");
    }
    assert!(d.join("runs.parquet").exists() && d.join("params.toml").exists());
    assert!(!d.join("timeseries.parquet").exists(), "no flat layout any more");
    let o = Command::new(BIN).args(["fit", "--quiet"]).arg(&*d).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = Command::new(BIN)
        .args([
            "run", "--phi", "0.9", "--kappa", "0", "--n", "150", "--t-end", "1", "--n-min", "30",
        ])
        .args(["--eps-k", "4e-3", "--quiet", "--force", "--out"])
        .arg(&*d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let after: Vec<String> = common::part_files(&d).into_iter().map(|f| f.0).collect();
    assert_eq!(after.len(), 4, "{after:?}");
    assert!(
        after.iter().all(|f| !f.contains(&ids[0])),
        "the earlier run's parts are gone: {after:?}"
    );
}

fn mechanics_sweep(name: &str) -> (common::Scratch, std::path::PathBuf) {
    let d = tmpdir(name);
    let m = d.join("m.toml");
    std::fs::write(
        &m,
        "schema_version = 1\n[sweep]\nname = \"m\"\nseed = 5\n[model]\nn = 120\nt_end = 2.0\nkappa = 0.0\neps_k = 4e-3\nn_min = 20\ncompress_time = 20.0\n[grid]\nphi = 0.9\nreplicas = 1\n[mechanics]\nages = [0.0, 2.0]\nomega = { from = 1e-3, to = 10.0, n = 8 }\n",
    )
    .unwrap();
    let out = d.join("out");
    common::sweep_ok(&m, &out, &[]);
    (d, out)
}

#[test]
fn written_tables_conform_to_the_published_schema() {
    let d = tmpdir("schema");
    small_run(&d, "2");
    let o = Command::new(BIN).args(["fit", "--quiet"]).arg(&d).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let pages = wetfoam::store::tables::schema_pages();
    for (name, page) in &pages {
        if *name == "README" {
            continue;
        }
        let first_part = |dir: &Path| {
            std::fs::read_dir(dir)
                .unwrap()
                .next()
                .expect("a part file")
                .unwrap()
                .path()
        };
        // moduli and mechanics are written by sweeps with a [mechanics] section
        let mech = ["moduli", "mechanics"]
            .contains(name)
            .then(|| mechanics_sweep("mech-schema"));
        let file = if let Some((_scratch, out)) = &mech {
            first_part(&out.join(name))
        } else if d.join(name).is_dir() && *name != "runs" {
            first_part(&d.join(name))
        } else {
            d.join(format!("{name}.parquet"))
        };
        let f = std::fs::File::open(file).unwrap();
        let r = ParquetRecordBatchReaderBuilder::try_new(f).unwrap();
        let schema = r.schema().clone();
        let rows: usize = r.build().unwrap().map(|b| b.unwrap().num_rows()).sum();
        assert!(rows > 0, "{name} is empty");
        // every column in the file is documented with its type, and nothing documented is missing
        let documented: Vec<&str> = page.lines().filter(|l| l.starts_with("| `")).collect();
        assert_eq!(
            documented.len(),
            schema.fields().len(),
            "{name}: columns in file vs schema page"
        );
        for (field, line) in schema.fields().iter().zip(&documented) {
            let expect = format!("| `{}` | {} |", field.name(), field.data_type());
            assert!(line.starts_with(&expect), "{name}: `{line}` does not describe {expect}");
        }
    }
    // the committed results-schema/ is what the code generates
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("results-schema");
    for (name, page) in &pages {
        let committed = std::fs::read_to_string(dir.join(format!("{name}.md"))).unwrap_or_default();
        assert_eq!(
            &committed, page,
            "results-schema/{name}.md is stale: run `wetfoam schema --write results-schema`"
        );
    }
}

#[test]
fn bad_parameters_are_clear_errors_and_write_nothing() {
    for (args, expect) in [
        (vec!["--phi", "-0.1"], "`--phi`"),
        (vec!["--kappa", "-1"], "`--kappa`"),
        (vec!["--n", "1"], "`--n`"),
        (vec!["--t-end", "0"], "`--t-end`"),
        (vec!["--tol", "0"], "`--tol`"),
        (vec!["--eps-k", "nan"], "`--eps-k`"),
        (
            vec!["--snapshot-times", "-1"],
            "`--snapshot-times`: times must be finite and >= 0",
        ),
        (vec!["--phi", "1.2"], "`--phi` = 1.2: expected a number in (0, 1)"),
        (vec!["--n", "200", "--n-min", "300"], "expected at least n_min"),
        (
            vec!["--t-end", "50", "--distribution-times", "0,80"],
            "`--distribution-times`: 80 is beyond t_end = 50",
        ),
        (vec!["--force-tol", "2"], "`--force-tol`"),
        (
            vec!["--n-log", "100000000"],
            "`--n-log`: 100000000 output times, expected at most",
        ),
    ] {
        let d = tmpdir("bad").join("out");
        let o = Command::new(BIN)
            .arg("run")
            .args(&args)
            .arg("--out")
            .arg(&d)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(expect), "{args:?}: `{err}` should name {expect}");
        assert!(!d.exists(), "{args:?}: nothing may be written");
    }
}

#[test]
fn damaged_or_missing_mechanics_parts_make_a_replica_incomplete_and_are_rerun() {
    let (_scratch, out) = mechanics_sweep("mech-damaged");
    let m = out.parent().unwrap().join("m.toml");
    let part = std::fs::read_dir(out.join("mechanics"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let good = std::fs::read(&part).unwrap();
    let status = || Command::new(BIN).arg("status").arg(&out).output().unwrap();
    assert_eq!(status().status.code(), Some(0));
    // truncated: corrupt, and the next sweep computes it again
    std::fs::write(&part, &good[..good.len() / 2]).unwrap();
    let o = status();
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(3), "{text}");
    assert!(text.contains("corrupt") && text.contains("mechanics"), "{text}");
    common::sweep_ok(&m, &out, &[]);
    assert_eq!(std::fs::read(&part).unwrap(), good, "the rerun restores the same part");
    // missing: not complete either
    let moduli = out.join("moduli").join(part.file_name().unwrap());
    std::fs::remove_file(&moduli).unwrap();
    assert_eq!(status().status.code(), Some(3));
    common::sweep_ok(&m, &out, &[]);
    assert!(moduli.exists());
    assert_eq!(status().status.code(), Some(0));
}

/// A packing so small that its largest bubble outgrows the box ends by `box_limit`, a limit
/// of the system's size like n_min (status done, exit 0), not as a failure.
#[test]
fn a_bubble_outgrowing_the_box_ends_the_run_cleanly() {
    let d = common::scratch("box-limit");
    let o = Command::new(BIN)
        .args([
            "run", "--n", "40", "--n-min", "2", "--phi", "0.9", "--kappa", "0.2", "--eps-k", "4e-3", "--t-end", "2000",
            "--quiet", "--out",
        ])
        .arg(&*d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("ended by box_limit"));
    let runs = wetfoam::store::dataset::read_all(&d.join("runs.parquet")).unwrap();
    assert_eq!(
        wetfoam::store::dataset::column_str(&runs, "end_reason").unwrap(),
        ["box_limit"]
    );
    assert_eq!(wetfoam::store::dataset::column_str(&runs, "status").unwrap(), ["done"]);
}

/// `plan --summary` prints one line per grid point with its replica count, and no run ids.
#[test]
fn plan_summary_counts_replicas_per_grid_point() {
    let d = common::scratch("plan-summary");
    let m = d.join("m.toml");
    std::fs::write(&m, common::TINY_SWEEP).unwrap();
    let o = Command::new(BIN).args(["plan", "--summary"]).arg(&m).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    let rows: Vec<&str> = text.lines().filter(|l| l.contains("phi=")).collect();
    assert_eq!(rows.len(), 4, "{text}");
    for r in rows {
        assert_eq!(r.split_whitespace().next(), Some("2"), "{r}");
    }
    for id in common::plan_ids(&m) {
        assert!(!text.contains(&id), "{text}");
    }
}

/// `plan --effective` prints the manifest with every --set applied, as a sweep records it.
#[test]
fn plan_effective_prints_the_manifest_a_sweep_records() {
    let d = common::scratch("plan-effective");
    let m = d.join("m.toml");
    std::fs::write(&m, common::TINY_SWEEP).unwrap();
    let o = Command::new(BIN)
        .args(["plan", "--effective", "--set", "model.n=300"])
        .arg(&m)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    let effective = wetfoam::sweep::sets::apply_sets("m.toml", common::TINY_SWEEP, &["model.n=300".into()]).unwrap();
    assert_eq!(text, effective);
    assert!(text.contains("n = 300"), "{text}");
}

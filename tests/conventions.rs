//! Command-line conventions: `--set` overrides (recorded in the effective manifest),
//! `--where` and `--run-id` subsets, `--dry-run` with a time estimate, `--skip-failed`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;

const BIN: &str = env!("CARGO_BIN_EXE_wetfoam");

fn setup(name: &str, manifest: &str) -> (common::Scratch, PathBuf, PathBuf) {
    let d = common::scratch(&format!("conv-{name}"));
    let m = d.join("tiny.toml");
    std::fs::write(&m, manifest).unwrap();
    let out = d.join("out");
    (d, m, out)
}

fn sweep(m: &Path, out: &Path, extra: &[&str]) -> (Output, String) {
    let o = Command::new(BIN)
        .args(["sweep", "--quiet"])
        .args(extra)
        .arg(m)
        .arg("-o")
        .arg(out)
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    (o, text)
}

fn records(out: &Path) -> usize {
    std::fs::read_dir(out.join("runs")).map_or(0, |r| r.count())
}

#[test]
fn set_where_run_id_and_dry_run() {
    let (_dir_out, m, out) = setup("subset", common::TINY_SWEEP);
    // a dry run writes nothing and lists all 8 replicas with a time
    let (o, text) = sweep(&m, &out, &["--dry-run"]);
    assert!(o.status.success(), "{text}");
    assert!(
        text.contains("8 of 8 replicas would run") && text.contains("estimated wall time"),
        "{text}"
    );
    assert!(!out.exists(), "a dry run creates nothing");

    // one grid point only
    let (o, text) = sweep(&m, &out, &["--where", "phi=0.9,kappa=0"]);
    assert!(o.status.success(), "{text}");
    assert!(text.contains("2 planned, 0 already complete, 2 run"), "{text}");
    assert_eq!(records(&out), 2);
    // the dry run now knows the machine's rate from them
    let (_, text) = sweep(&m, &out, &["--dry-run"]);
    assert!(
        text.contains("6 of 8 replicas would run") && text.contains("calibrated on the 2 completed replicas"),
        "{text}"
    );

    // one replica by id
    let (man, _) = wetfoam::sweep::manifest::load(&m).unwrap();
    let plan = wetfoam::sweep::expand::expand(&man).unwrap();
    let other = plan.iter().find(|r| r.params.phi == 0.88).unwrap();
    let (o, text) = sweep(&m, &out, &["--run-id", &other.run_id]);
    assert!(
        o.status.success() && text.contains("1 planned, 0 already complete, 1 run"),
        "{text}"
    );
    assert_eq!(records(&out), 3);
    let (_, text) = sweep(&m, &out, &[]);
    assert!(text.contains("8 planned, 3 already complete, 5 run"), "{text}");

    // errors name the flag
    for (args, says) in [
        (vec!["--where", "psi=0.9"], "`psi` is not an axis"),
        (vec!["--where", "phi=0.95"], "has no value 0.95"),
        (vec!["--run-id", "0123456789abcdef"], "--run-id 0123456789abcdef"),
        (vec!["--set", "model.nn=3"], "unknown parameter `nn`"),
        (vec!["--set", "model.n"], "expected KEY.PATH=VALUE"),
    ] {
        let (o, text) = sweep(&m, &out, &args);
        assert!(!o.status.success() && text.contains(says), "{args:?}: {text}");
    }
}

#[test]
fn set_is_recorded_in_the_effective_manifest() {
    let (_dir_out, m, out) = setup("set", common::TINY_SWEEP);
    let (o, text) = sweep(&m, &out, &["--set", "model.n=150", "--set", "grid.kappa=[0.2]"]);
    assert!(o.status.success(), "{text}");
    assert!(text.contains("4 planned"), "{text}");
    let recorded = std::fs::read_to_string(out.join("manifest.toml")).unwrap();
    let (eff, _) = wetfoam::sweep::manifest::load(&out.join("manifest.toml")).unwrap();
    assert_eq!(eff.model["n"].as_integer(), Some(150), "{recorded}");
    assert_eq!(eff.axes.iter().find(|(k, _)| k == "kappa").unwrap().1.len(), 1);
    let kept = std::fs::read_dir(out.join("manifests")).unwrap().count();
    assert_eq!(kept, 1);
    let b = wetfoam::store::dataset::read_all(&out.join("runs.parquet")).unwrap();
    let n = wetfoam::store::dataset::column_f64(&b, "n").unwrap();
    assert!(n.iter().all(|&x| x == 150.0));
    // the assembled table's metadata is the sweep's, not its first replica's
    let f = std::fs::File::open(out.join("runs.parquet")).unwrap();
    let r = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f).unwrap();
    let kv: Vec<String> = r
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .unwrap()
        .iter()
        .map(|k| k.key.clone())
        .collect();
    assert!(kv.contains(&"wetfoam.sweep".to_string()), "{kv:?}");
    assert!(
        !kv.contains(&"wetfoam.run_id".to_string()) && !r.schema().metadata().contains_key("wetfoam.run_id"),
        "{kv:?}"
    );
    assert_eq!(
        r.schema().field_with_name("n_final").unwrap().data_type(),
        &arrow_schema::DataType::Int64
    );
    // `status` reads the effective manifest: all done
    let st = Command::new(BIN).arg("status").arg(&out).output().unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stdout));
}

#[test]
fn skip_failed_leaves_failed_replicas_alone() {
    let src = format!(
        "{}[[override]]\nwhere = {{ kappa = 0.2 }}\nset = {{ wall_time_limit = 1e-9 }}\n",
        common::TINY_SWEEP
    );
    let (_dir_out, m, out) = setup("skip", &src);
    let (o, _) = sweep(&m, &out, &[]);
    assert_eq!(o.status.code(), Some(3));
    let (o, text) = sweep(&m, &out, &["--skip-failed"]);
    assert!(
        text.contains("8 planned, 4 already complete, 0 run, 0 failed")
            && text.contains("4 failed replicas left as they are"),
        "{text}"
    );
    assert_eq!(o.status.code(), Some(3), "the failures are still there: {text}");
    let (o, text) = sweep(&m, &out, &[]);
    assert_eq!(
        o.status.code(),
        Some(3),
        "without it they rerun (and fail again): {text}"
    );
    assert!(text.contains("4 run, 4 failed"), "{text}");
}

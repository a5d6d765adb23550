//! A results directory across manifest edits: every manifest kept, an edit makes new
//! replicas instead of "already complete", the old ones become orphans that runs.parquet,
//! the documented loading pattern and `fit` leave out, `status` lists and `clean` removes
//! (after a listing). And `status` on a Slurm sweep before `merge`.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use wetfoam::store::dataset::{column_str, read_all};

mod common;

const BIN: &str = env!("CARGO_BIN_EXE_wetfoam");

fn setup(name: &str) -> (common::Scratch, PathBuf, PathBuf) {
    let d = common::scratch(&format!("history-{name}"));
    let m = d.join("tiny.toml");
    std::fs::write(&m, common::TINY_SWEEP).unwrap();
    let out = d.join("out");
    (d, m, out)
}

fn wetfoam(args: &[&str], dir: &Path) -> Output {
    Command::new(BIN).args(args).arg(dir).output().unwrap()
}

use common::text;

fn plan(m: &Path) -> BTreeSet<String> {
    common::plan_ids(m).into_iter().collect()
}

/// The README's loading pattern: every `timeseries/*.parquet` inner-joined with runs.parquet
/// on run_id; the replica ids it yields.
fn loaded_ids(out: &Path) -> BTreeSet<String> {
    let runs: BTreeSet<String> = column_str(&read_all(&out.join("runs.parquet")).unwrap(), "run_id")
        .unwrap()
        .into_iter()
        .collect();
    let mut ids = BTreeSet::new();
    for e in std::fs::read_dir(out.join("timeseries")).unwrap() {
        for id in column_str(&read_all(&e.unwrap().path()).unwrap(), "run_id").unwrap() {
            if runs.contains(&id) {
                ids.insert(id);
            }
        }
    }
    ids
}

fn timeseries_ids(out: &Path) -> BTreeSet<String> {
    std::fs::read_dir(out.join("timeseries"))
        .unwrap()
        .map(|e| e.unwrap().path().file_stem().unwrap().to_string_lossy().into_owned())
        .collect()
}

#[test]
fn an_edited_manifest_makes_new_replicas_and_its_orphans_are_left_out_then_cleaned() {
    let (_dir_out, m, out) = setup("edit");
    common::sweep_ok(&m, &out, &[]);
    let first = plan(&m);
    assert_eq!(loaded_ids(&out), first);

    // one more snapshot time: the old replicas lack it, so they are not "already complete"
    std::fs::write(
        &m,
        common::TINY_SWEEP.replace("snapshot_times = [1.0]", "snapshot_times = [1.0, 3.0]"),
    )
    .unwrap();
    let second = plan(&m);
    assert!(
        first.is_disjoint(&second),
        "an edited output schedule must make new replicas"
    );
    let o = common::sweep_output(&m, &out, &[]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("8 planned, 0 already complete, 8 run"),
        "{}",
        text(&o)
    );
    assert_eq!(
        std::fs::read_dir(out.join("manifests")).unwrap().count(),
        2,
        "both manifests kept"
    );

    // runs.parquet and the documented loading pattern give the current replicas only
    assert_eq!(timeseries_ids(&out).len(), 16, "the old parts are still there");
    assert_eq!(loaded_ids(&out), second);
    let fit = wetfoam(&["fit", "--quiet"], &out);
    assert!(fit.status.success(), "{}", text(&fit));
    let fits = read_all(&out.join("fits.parquet")).unwrap();
    let fitted: BTreeSet<String> = column_str(&fits, "run_id")
        .unwrap()
        .into_iter()
        .filter(|s| !s.is_empty())
        .collect();
    assert!(!fitted.is_empty() && fitted.is_subset(&second), "fit used an orphan");

    // status lists the orphans, in text and JSON
    let st = wetfoam(&["status"], &out);
    assert!(st.status.success(), "{}", text(&st));
    assert!(text(&st).contains("8 orphans"), "{}", text(&st));
    let js = wetfoam(&["status", "--json"], &out);
    let v: serde_json::Value = serde_json::from_slice(&js.stdout).unwrap();
    let orphans: BTreeSet<String> = v["orphans"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().to_string())
        .collect();
    assert_eq!(orphans, first);
    assert_eq!(v["totals"]["done"], 8);

    // clean lists first and removes nothing without --yes
    let dry = wetfoam(&["clean", "--orphans"], &out);
    assert!(dry.status.success(), "{}", text(&dry));
    assert!(text(&dry).contains("8 replicas would be removed"), "{}", text(&dry));
    assert_eq!(timeseries_ids(&out).len(), 16);
    let yes = wetfoam(&["clean", "--orphans", "--yes"], &out);
    assert!(yes.status.success(), "{}", text(&yes));
    assert_eq!(timeseries_ids(&out), second);
    let st = wetfoam(&["status"], &out);
    assert!(st.status.success() && !text(&st).contains("orphan"), "{}", text(&st));

    // going back to the first manifest reruns its replicas (they were removed), nothing mixed
    std::fs::write(&m, common::TINY_SWEEP).unwrap();
    common::sweep_ok(&m, &out, &[]);
    assert_eq!(loaded_ids(&out), first);
    assert_eq!(std::fs::read_dir(out.join("manifests")).unwrap().count(), 2);
}

#[test]
fn clean_failed_removes_failed_replicas_so_that_the_next_sweep_reruns_them() {
    let (_dir_out, m, out) = setup("failed");
    // a wall-time budget nobody meets: the κ = 0.2 replicas fail, deterministically
    let src = format!(
        "{}[[override]]\nwhere = {{ kappa = 0.2 }}\nset = {{ wall_time_limit = 1e-9 }}\n",
        common::TINY_SWEEP
    );
    std::fs::write(&m, &src).unwrap();
    let o = common::sweep_output(&m, &out, &[]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    let st = wetfoam(&["status", "--json"], &out);
    assert_eq!(st.status.code(), Some(3));
    let v: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
    assert_eq!(v["totals"]["failed"], 4, "{v}");
    // points are a list in grid order, each with its axis values as numbers
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 4, "{v}");
    for p in points {
        let (phi, kappa) = (p["axes"]["phi"].as_f64().unwrap(), p["axes"]["kappa"].as_f64().unwrap());
        assert_eq!(p["point_id"], format!("kappa={kappa} phi={phi}"), "{p}");
        assert_eq!(p["failed"], if kappa == 0.2 { 2 } else { 0 }, "{p}");
    }
    let problems = v["problems"].as_array().unwrap();
    assert!(
        problems
            .iter()
            .all(|p| p["state"] == "failed" && p["detail"].as_str().unwrap().contains("wall-time"))
    );

    let yes = wetfoam(&["clean", "--failed", "--yes"], &out);
    assert!(yes.status.success(), "{}", text(&yes));
    assert!(text(&yes).contains("removed 4 replicas"), "{}", text(&yes));
    let v: serde_json::Value = serde_json::from_slice(&wetfoam(&["status", "--json"], &out).stdout).unwrap();
    assert_eq!(
        (v["totals"]["failed"].as_u64(), v["totals"]["missing"].as_u64()),
        (Some(0), Some(4))
    );
    assert_eq!(
        read_all(&out.join("runs.parquet")).unwrap().num_rows(),
        4,
        "runs.parquet follows"
    );
    // nothing to say is an error
    assert!(!wetfoam(&["clean"], &out).status.success());

    // the lock's holder: named while it runs (this test process stands in for a sweep),
    // not once it is gone (the file outlives it)
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap();
    let lock = out.join(".wetfoam.lock");
    std::fs::write(&lock, format!("{} {}\n", std::process::id(), host.trim())).unwrap();
    let st = text(&wetfoam(&["status"], &out));
    assert!(
        st.contains(&format!("pid {} on {}, running", std::process::id(), host.trim())),
        "{st}"
    );
    let v: serde_json::Value = serde_json::from_slice(&wetfoam(&["status", "--json"], &out).stdout).unwrap();
    assert_eq!(v["lock_holder"]["alive"], true, "{v}");
    // --json answers in JSON when it cannot read the directory too, with the error's exit
    let bad = wetfoam(&["status", "--json"], &out.join("no-such-dir"));
    assert_eq!(bad.status.code(), Some(1));
    let e: serde_json::Value = serde_json::from_slice(&bad.stdout).unwrap();
    assert!(
        e["error"].as_str().unwrap().contains("not a sweep results directory"),
        "{e}"
    );
    // a pid above the kernel's largest (pid_max is at most 2^22) has ended
    std::fs::write(&lock, format!("4194305 {}\n", host.trim())).unwrap();
    let st = text(&wetfoam(&["status"], &out));
    assert!(!st.contains("holds this directory"), "{st}");
}

#[test]
fn status_works_on_a_slurm_sweep_before_merge_and_percent_in_paths_is_refused() {
    let (_dir_out, m, out) = setup("slurm");
    let o = Command::new(BIN)
        .args(["slurm", m.to_str().unwrap(), "--tasks", "2", "--time", "10", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let array = std::fs::read_to_string(out.join("slurm/array.sbatch")).unwrap();
    let (man, _) = wetfoam::sweep::manifest::load(&m).unwrap();
    assert!(
        array.contains(&format!("manifests/{}.toml", man.hash)),
        "the shards run the kept copy:\n{array}"
    );
    let v: serde_json::Value = serde_json::from_slice(&wetfoam(&["status", "--json"], &out).stdout).unwrap();
    assert_eq!(
        (v["planned"].as_u64(), v["totals"]["missing"].as_u64()),
        (Some(8), Some(8)),
        "{v}"
    );

    // one shard done, no merge yet: status sees its replicas
    let kept = out.join(format!("manifests/{}.toml", man.hash));
    let o = common::sweep_output(&kept, &out, &["--shard", "0/2"]);
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&wetfoam(&["status", "--json"], &out).stdout).unwrap();
    let done = v["totals"]["done"].as_u64().unwrap();
    assert!(done > 0 && done < 8, "{v}");
    // editing the manifest after submission changes nothing the shards run
    std::fs::write(&m, common::TINY_SWEEP.replace("t_end = 5.0", "t_end = 7.0")).unwrap();
    assert!(std::fs::read_to_string(&kept).unwrap().contains("t_end = 5.0"));

    let bad = out.parent().unwrap().join("logs%j");
    let o = Command::new(BIN)
        .args(["slurm", m.to_str().unwrap(), "--out"])
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(text(&o).contains("'%'"), "{}", text(&o));
    assert!(!bad.exists(), "a refused submission writes nothing");
}

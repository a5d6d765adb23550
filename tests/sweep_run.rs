//! `wetfoam sweep` end to end: identical tables for any number of jobs, and a sweep killed
//! mid-run that resumes to the same tables, nothing lost or duplicated.

use arrow_array::{Array, StringArray};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};
use wetfoam::store::dataset::read_all;

mod common;

const BIN: &str = env!("CARGO_BIN_EXE_wetfoam");

const MANIFEST: &str = common::TINY_SWEEP;

fn setup(name: &str) -> (common::Scratch, PathBuf, PathBuf) {
    let d = common::scratch(&format!("sweep-{name}"));
    let m = d.join("tiny.toml");
    std::fs::write(&m, MANIFEST).unwrap();
    let out = d.join("out");
    (d, m, out)
}

fn sweep(m: &Path, out: &Path, jobs: &str) {
    common::sweep_ok(m, out, &["--jobs", jobs]);
}

fn merge(m: &Path, out: &Path) -> std::process::Output {
    Command::new(BIN)
        .arg("merge")
        .arg(m)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    common::part_files(dir)
}

#[test]
fn jobs_1_and_2_give_identical_tables() {
    let (_dir_a, m, a) = setup("j1");
    let (_dir_b, _, b) = setup("j2");
    sweep(&m, &a, "1");
    sweep(&m, &b, "2");
    let (fa, fb) = (files(&a), files(&b));
    assert_eq!(fa.len(), 32);
    assert!(fa == fb, "part files differ between --jobs 1 and --jobs 2");
    assert_eq!(common::runs_rows(&a), common::runs_rows(&b));
    assert_eq!(common::runs_rows(&a).len(), 8);
}

#[test]
fn a_killed_sweep_resumes_to_the_same_tables() {
    let (_dir_reference, m, reference) = setup("ref");
    sweep(&m, &reference, "1");
    let (_dir_out, _, out) = setup("kill");
    let mut child = Command::new(BIN)
        .args(["sweep", "--quiet", "--jobs", "1"])
        .arg(&m)
        .arg("--out")
        .arg(&out)
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let done_records = || {
        std::fs::read_dir(out.join("runs")).map_or(0, |d| {
            d.filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "parquet"))
                .count()
        })
    };
    while done_records() < 2 && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let at_kill = done_records();
    assert!(
        (2..8).contains(&at_kill),
        "the kill must land mid-sweep ({at_kill} of 8 complete)"
    );
    // no partial file is visible as a result
    for (name, bytes) in files(&out) {
        assert!(!name.ends_with(".tmp") && bytes.len() > 8, "{name}");
    }
    let o = Command::new(BIN).arg("status").arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(3), "status reports the sweep incomplete");
    sweep(&m, &out, "1");
    assert!(
        files(&out) == files(&reference),
        "resumed tables differ from an uninterrupted run"
    );
    let rows = common::runs_rows(&out);
    assert_eq!(rows, common::runs_rows(&reference));
    let b = read_all(&out.join("runs.parquet")).unwrap();
    let ids = b
        .column_by_name("run_id")
        .unwrap()
        .as_any()
        .downcast_ref::<StringArray>()
        .unwrap()
        .clone();
    let mut v: Vec<&str> = (0..ids.len()).map(|i| ids.value(i)).collect();
    v.sort();
    v.dedup();
    assert_eq!(v.len(), 8, "every replica exactly once");
    let o = Command::new(BIN).arg("status").arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stdout));
}

#[test]
fn shards_cover_every_replica_once_and_merge_to_the_same_tables() {
    let (_dir_reference, m, reference) = setup("unsharded");
    sweep(&m, &reference, "2");
    let (_dir_out, _, out) = setup("sharded");
    for i in 0..3 {
        let o = Command::new(BIN)
            .args(["sweep", "--quiet", "--jobs", "1", "--shard", &format!("{i}/3")])
            .arg(&m)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        // shards write no shared file
        assert!(!out.join("runs.parquet").exists() && !out.join("manifest.toml").exists());
    }
    let o = merge(&m, &out);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stdout));
    assert!(files(&out) == files(&reference));
    assert_eq!(common::runs_rows(&out), common::runs_rows(&reference));
}

#[test]
fn shard_partitions_are_exact_for_any_count() {
    let src = MANIFEST.replace("replicas = 2", "replicas = 7");
    let m = wetfoam::sweep::manifest::parse("tiny.toml", &src).unwrap();
    let plan = wetfoam::sweep::expand::expand(&m).unwrap();
    for n in 1..=9 {
        let mut seen: Vec<String> = (0..n)
            .flat_map(|i| wetfoam::sweep::shard::shard(&plan, i, n))
            .map(|r| r.run_id)
            .collect();
        seen.sort();
        let mut all: Vec<String> = plan.iter().map(|r| r.run_id.clone()).collect();
        all.sort();
        assert_eq!(seen, all, "N = {n}");
    }
    let env = |k: &str| match k {
        "SLURM_ARRAY_TASK_ID" => Some("5".to_string()),
        "SLURM_ARRAY_TASK_COUNT" => Some("4".to_string()),
        "SLURM_ARRAY_TASK_MIN" => Some("3".to_string()),
        _ => None,
    };
    assert_eq!(wetfoam::sweep::shard::parse("auto", env), Ok((2, 4)));
    assert!(wetfoam::sweep::shard::parse("auto", |_| None).is_err());
    for bad in ["3/3", "1", "a/b", "-1/2", "0/0"] {
        assert!(wetfoam::sweep::shard::parse(bad, |_| None).is_err(), "{bad}");
    }
}

#[test]
fn a_held_lock_stops_a_second_orchestrator_and_merge_and_a_dead_holders_file_is_no_lock() {
    let (_dir_out, m, out) = setup("lock");
    std::fs::create_dir_all(&out).unwrap();
    let host = wetfoam::store::lock::hostname();
    // held by a live process (this test)
    let held = wetfoam::store::lock::DirLock::acquire(&out).unwrap();
    // a second taker in the same process fails too: the lock is per open file, atomic
    let again = wetfoam::store::lock::DirLock::acquire(&out);
    assert!(
        matches!(again, Err(wetfoam::store::lock::LockError::Held { .. })),
        "two holders"
    );
    let o = common::sweep_output(&m, &out, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&format!("locked by pid {} on host {host}", std::process::id())),
        "{err}"
    );
    assert!(!out.join("runs.parquet").exists());
    // merge takes it too
    let o = merge(&m, &out);
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("locked by pid"),
        "merge ignored the lock"
    );
    drop(held);
    // a lock file left by a process that is gone (its lock went with it)
    std::fs::write(out.join(".wetfoam.lock"), format!("4194303999 {host}\n")).unwrap();
    sweep(&m, &out, "2");
    assert!(!out.join(".wetfoam.lock").exists(), "the lock is released at the end");
}

#[test]
fn a_truncated_part_file_is_detected_and_rerun() {
    let (_dir_out, m, out) = setup("corrupt");
    sweep(&m, &out, "2");
    let before = files(&out);
    let victim = std::fs::read_dir(out.join("timeseries"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let bytes = std::fs::read(&victim).unwrap();
    std::fs::write(&victim, &bytes[..bytes.len() / 2]).unwrap();
    let o = Command::new(BIN).arg("status").arg(&out).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(3));
    assert!(text.contains("corrupt"), "{text}");
    sweep(&m, &out, "2");
    assert!(files(&out) == before, "the rerun restores the same tables");
}

#[test]
fn a_directory_of_another_sweep_or_with_foreign_files_is_refused_and_never_cleaned() {
    let (_dir_out, m, out) = setup("owner");
    // another sweep's results
    std::fs::create_dir_all(&out).unwrap();
    let theirs = "schema_version = 1\n[sweep]\nname = \"someone-else\"\nseed = 1\n[grid]\nreplicas = 1\n";
    std::fs::write(out.join("manifest.toml"), theirs).unwrap();
    let o = common::sweep_output(&m, &out, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("holds the results of sweep `someone-else`"), "{err}");
    assert_eq!(std::fs::read_to_string(out.join("manifest.toml")).unwrap(), theirs);
    assert!(!out.join("runs").exists(), "nothing may be written");
    // files wetfoam does not write, a foreign temporary among them
    std::fs::remove_file(out.join("manifest.toml")).unwrap();
    std::fs::write(out.join("notes.tmp"), "mine").unwrap();
    let o = common::sweep_output(&m, &out, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("holds files wetfoam does not write (notes.tmp)"), "{err}");
    // told explicitly: it works there, and leaves the foreign files alone
    std::fs::create_dir_all(out.join("timeseries")).unwrap();
    std::fs::write(out.join("timeseries").join("draft.tmp"), "mine too").unwrap();
    common::sweep_ok(&m, &out, &["--claim"]);
    assert_eq!(std::fs::read_to_string(out.join("notes.tmp")).unwrap(), "mine");
    assert_eq!(
        std::fs::read_to_string(out.join("timeseries").join("draft.tmp")).unwrap(),
        "mine too"
    );
    // its own directory is its own: a rerun needs no flag, and leaves them alone too
    std::fs::remove_file(out.join("notes.tmp")).unwrap();
    sweep(&m, &out, "2");
    assert!(out.join("timeseries").join("draft.tmp").exists());
}

#[test]
fn run_refuses_a_finished_run_without_force_and_a_sweep_always() {
    let (_dir_out, m, out) = setup("runout");
    let run = |dir: &Path, extra: &[&str]| {
        Command::new(BIN)
            .args(["run", "--phi", "0.9", "--n", "120", "--n-min", "30", "--t-end", "0.5"])
            .args(["--eps-k", "4e-3", "--quiet", "--out"])
            .arg(dir)
            .args(extra)
            .output()
            .unwrap()
    };
    let one = out.with_file_name("one");
    assert!(run(&one, &[]).status.success());
    let before = std::fs::read(one.join("runs.parquet")).unwrap();
    let o = run(&one, &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("pass --force to replace them"));
    assert_eq!(std::fs::read(one.join("runs.parquet")).unwrap(), before);
    assert!(run(&one, &["--force"]).status.success());
    // a sweep's directory, even with --force
    sweep(&m, &out, "2");
    let o = run(&out, &["--force"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("holds a sweep's results"));
}

/// While a sweep runs, runs.parquet follows the replicas that have ended (here after each
/// one: `--runs-every 0`), so that `fit` and `report` can read a sweep in progress; the
/// table at the end is the same as ever.
#[test]
fn runs_table_follows_a_sweep_in_progress() {
    let (_d, m, out) = setup("progress");
    let mut child = Command::new(BIN)
        .arg("sweep")
        .arg(&m)
        .args(["-j", "1", "--quiet", "--runs-every", "0", "-o"])
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let mut seen = std::collections::BTreeSet::new();
    while child.try_wait().unwrap().is_none() {
        assert!(t0.elapsed() < Duration::from_secs(300), "the sweep did not end");
        if let Ok(b) = read_all(&out.join("runs.parquet")) {
            seen.insert(b.num_rows());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(child.wait().unwrap().success());
    let partial: Vec<usize> = seen.iter().copied().filter(|&k| k > 0 && k < 8).collect();
    assert!(
        !partial.is_empty(),
        "runs.parquet never held a part of the sweep: {seen:?}"
    );
    assert_eq!(read_all(&out.join("runs.parquet")).unwrap().num_rows(), 8);
    // a fit mid-sweep reads what runs.parquet holds; at the end all 8
    let o = Command::new(BIN).args(["fit", "--quiet"]).arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A sweep's log, when it is not a terminal, has a timestamped line per replica with the
/// running counts (the binary's watcher, fed by the library's events), a FAILED line naming
/// a failed replica, and nothing with --quiet.
#[test]
fn the_log_of_a_sweep_tells_each_replica() {
    let logged = |m: &Path, out: &Path, extra: &[&str]| {
        Command::new(BIN)
            .arg("sweep")
            .args(extra)
            .arg(m)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap()
    };
    let (_dir, m, out) = setup("log");
    let o = logged(&m, &out, &["--jobs", "2", "--where", "kappa=0"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    let done: Vec<&str> = err.lines().filter(|l| l.contains(" · done ")).collect();
    assert_eq!(done.len(), 4, "{err}");
    assert!(
        done.iter()
            .all(|l| l.starts_with("[+00:") && l.contains(" ok · 0 failed")),
        "{err}"
    );
    assert!(err.contains("4/4 ended · 4 ok · 0 failed · 0 running"), "{err}");
    // each line says how much is done; the last, all of it
    assert!(done.iter().all(|l| l.contains(" % done · ETA ")), "{err}");
    assert!(done.last().is_some_and(|l| l.contains("100.0 % done")), "{err}");
    // a wall-time budget no replica can keep: each fails, and the log says which
    let (_dir2, m2, out2) = setup("log-failed");
    let o = logged(
        &m2,
        &out2,
        &[
            "--jobs",
            "1",
            "--where",
            "kappa=0.2,phi=0.88",
            "--set",
            "model.wall_time_limit=1e-9",
        ],
    );
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    let failed: Vec<&str> = err.lines().filter(|l| l.trim_start().starts_with("FAILED ")).collect();
    assert_eq!(failed.len(), 2, "{err}");
    assert!(
        failed
            .iter()
            .all(|l| l.contains("kappa=0.2 phi=0.88") && l.contains("wall-time")),
        "{err}"
    );
    let (_dir3, m3, out3) = setup("log-quiet");
    let o = common::sweep_output(&m3, &out3, &["--jobs", "1", "--where", "phi=0.9,kappa=0"]);
    // (`common::sweep_output` passes --quiet)
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!String::from_utf8_lossy(&o.stderr).contains(" · done "));
}

/// A directory an earlier build filled while Heun was the default: its replicas have the
/// ids a manifest naming `integrator = "heun"` gives (the identity pin holds that), and the
/// same manifest without the key now means RKC2, whose ids are new. Running it there would
/// orphan every finished replica and checkpoint, so the sweep (and its dry run) refuses
/// and says how to choose; naming heun resumes with nothing recomputed, naming rkc runs anew.
#[test]
fn a_directory_of_the_earlier_default_integrator_is_not_started_over() {
    let (_d, m, out) = setup("earlier-default");
    let heun = ["--set", "model.integrator=\"heun\"", "--where", "phi=0.9,kappa=0"];
    common::sweep_ok(&m, &out, &heun);
    let before = files(&out);
    assert_eq!(common::runs_rows(&out).len(), 2);

    for extra in [
        &["--where", "phi=0.9,kappa=0"][..],
        &["--where", "phi=0.9,kappa=0", "--dry-run"],
    ] {
        let o = common::sweep_output(&m, &out, extra);
        assert_eq!(o.status.code(), Some(1), "{}", common::text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("2 replicas")
                && err.contains("default integrator was heun")
                && err.contains("integrator = \"heun\""),
            "{err}"
        );
    }
    assert!(files(&out) == before, "a refused sweep changed the directory");

    // the whole grid: the two heun replicas are found among the eight
    let o = common::sweep_output(&m, &out, &[]);
    assert_eq!(o.status.code(), Some(1), "{}", common::text(&o));

    // `status` and `clean` read the directory's manifest, which an earlier build wrote
    // without the key: its heun replicas are named as such, not as orphans to remove
    std::fs::copy(&m, out.join("manifest.toml")).unwrap();
    let tool = |args: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_wetfoam"))
            .args(args)
            .arg(&out)
            .output()
            .unwrap();
        (o.status.code(), common::text(&o))
    };
    let (code, status) = tool(&["status"]);
    assert_eq!(code, Some(3), "{status}");
    assert!(
        status.contains("2 replicas in")
            && status.contains("default integrator was heun")
            && !status.contains("orphans"),
        "{status}"
    );
    let plan = Command::new(env!("CARGO_BIN_EXE_wetfoam"))
        .arg("plan")
        .arg(&m)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let plan = common::text(&plan);
    assert!(
        plan.contains("note: `wetfoam sweep` would refuse") && plan.contains("2 replicas in"),
        "{plan}"
    );
    // a Slurm job would have every shard refuse: it is refused before anything is written
    let slurm = Command::new(env!("CARGO_BIN_EXE_wetfoam"))
        .arg("slurm")
        .arg(&m)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(slurm.status.code(), Some(1), "{}", common::text(&slurm));
    assert!(common::text(&slurm).contains("default integrator was heun"));
    assert!(!out.join("slurm").exists());
    let (code, clean) = tool(&["clean", "--orphans", "--yes"]);
    assert_eq!(code, Some(0), "{clean}");
    assert!(
        clean.contains("kept: 2 replicas") && clean.contains("0 replicas"),
        "{clean}"
    );
    assert!(
        files(&out) == before,
        "clean --orphans removed the earlier default's work"
    );

    let records = |dir: &Path| -> Vec<(PathBuf, std::time::SystemTime)> {
        let mut v: Vec<_> = std::fs::read_dir(dir.join("runs"))
            .unwrap()
            .map(|e| {
                let p = e.unwrap().path();
                let t = std::fs::metadata(&p).unwrap().modified().unwrap();
                (p, t)
            })
            .collect();
        v.sort();
        v
    };
    let written = records(&out);
    assert_eq!(written.len(), 2);
    common::sweep_ok(&m, &out, &heun);
    assert!(
        files(&out) == before,
        "resuming complete heun replicas changed their tables"
    );
    assert_eq!(
        records(&out),
        written,
        "resuming complete heun replicas rewrote their records"
    );

    let rkc = ["--set", "model.integrator=\"rkc\"", "--where", "phi=0.9,kappa=0"];
    common::sweep_ok(&m, &out, &rkc);
    let rows = common::runs_rows(&out);
    assert_eq!(rows.len(), 2);
    assert!(rows.iter().all(|r| r.contains("rkc")), "{rows:?}");
    // the heun records are still there, as files of an earlier manifest
    assert!(before.iter().all(|(name, _)| out.join(name).exists()));
    // with the rkc replicas done here, the manifest without the key (rkc by default) runs
    // and recomputes nothing: the heun twins are files of an earlier manifest now
    let done = files(&out);
    common::sweep_ok(&m, &out, &["--where", "phi=0.9,kappa=0"]);
    assert!(
        files(&out) == done,
        "the default rerun changed the rkc replicas' tables"
    );
}

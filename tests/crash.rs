//! Crash safety of `wetfoam sweep`, end to end: kill −9 at seeded random moments during a
//! sweep and during one long replica, SIGTERM (Slurm's time limit) with checkpoint and exit
//! code 75, damaged checkpoints, a read-only output directory and a full disk. After each,
//! no partial file is visible as a result, and the resumed sweep's tables are byte-identical
//! to an uninterrupted run's, every replica exactly once.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};
use wetfoam::store::checkpoint;
use wetfoam::store::dataset::{Dataset, PartState, read_all};

mod common;

const BIN: &str = env!("CARGO_BIN_EXE_wetfoam");

const SWEEP: &str = common::TINY_SWEEP;

/// One replica of a few seconds, most of it coarsening.
const LONG: &str = r#"
schema_version = 1
[sweep]
name = "long"
seed = 5
[model]
n = 400
t_end = 40.0
n_min = 10
eps_k = 1.5e-5
compress_time = 20.0
# Heun, whose replica here is long against its preparation (what the kill windows need:
# at eps_k = 2e-5 it was 29.6 times its preparation on a loaded machine, under the 30
# the test asks for); RKC2's checkpoints resume bit-identically in tests/checkpoint.rs
integrator = "heun"
[grid]
phi = [0.9]
kappa = [0.1]
replicas = 1
[output]
n_log = 20
distribution_times = [0.0, 2.0]
snapshot_times = [1.0, 10.0]
"#;

fn setup(name: &str, manifest: &str) -> (common::Scratch, PathBuf, PathBuf) {
    let d = common::scratch(&format!("crash-{name}"));
    let m = d.join("m.toml");
    std::fs::write(&m, manifest).unwrap();
    let out = d.join("out");
    (d, m, out)
}

fn spawn(m: &Path, out: &Path, extra: &[&str]) -> Child {
    Command::new(BIN)
        .args(["sweep", "--quiet"])
        .args(extra)
        .arg(m)
        .arg("--out")
        .arg(out)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

/// Start a child with `start`, SIGTERM it after `wait`, and collect its output (exit 75
/// asserted); a stop that came while the replica still prepared its packing leaves nothing
/// (`written` false), so the child is started again with twice the wait, until the stop
/// meets the coarsening and checkpoints it (a loaded machine prepares slowly).
fn term_once_coarsening(start: impl Fn() -> Child, wait: Duration, written: impl Fn() -> bool) -> Output {
    let mut wait = wait;
    for _ in 0..6 {
        let child = start();
        std::thread::sleep(wait);
        common::term(&child);
        let o = common::wait_output(child, Duration::from_secs(60));
        assert_eq!(o.status.code(), Some(75), "{}", common::text(&o));
        if written() {
            return o;
        }
        wait *= 2;
    }
    panic!("six stops all came while the replica prepared its packing");
}

/// Every result file is complete: each completion record reads as done with readable long
/// tables, and no part file outside the temporaries is unreadable.
fn assert_nothing_partial(out: &Path, run_ids: &[String]) {
    let ds = Dataset::open(out);
    for id in run_ids {
        let s = ds.state(id);
        assert!(
            matches!(s, PartState::Done | PartState::Missing),
            "{id}: {s:?} after a kill"
        );
    }
    for (name, _) in common::part_files(out) {
        if !name.ends_with(".tmp") {
            read_all(&out.join(&name)).unwrap_or_else(|e| panic!("{name} is visible but unreadable: {e}"));
        }
    }
}

fn assert_same_as(out: &Path, reference: &Path, n_replicas: usize) {
    assert!(
        common::part_files(out) == common::part_files(reference),
        "resumed tables differ from an uninterrupted run"
    );
    let rows = common::runs_rows(out);
    assert_eq!(rows, common::runs_rows(reference));
    assert_eq!(rows.len(), n_replicas, "every replica exactly once");
}

/// Kill −9 `trials` times at seeded random moments in `window` after each start, resuming each
/// time; returns how many kills found a checkpoint to resume from on the next start.
fn kill_chain(m: &Path, out: &Path, extra: &[&str], seed: u64, trials: usize, window: (u64, u64)) -> usize {
    let ids = common::plan_ids(m);
    let ds = Dataset::open(out);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut with_checkpoint = 0;
    let mut kills = 0;
    while kills < trials {
        let wait = Duration::from_millis(rng.random_range(window.0..window.1));
        let mut child = spawn(m, out, extra);
        std::thread::sleep(wait);
        if child.try_wait().unwrap().is_some() {
            panic!("the sweep finished within {wait:?}: the kill window is too late for this machine");
        }
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        kills += 1;
        assert_nothing_partial(out, &ids);
        with_checkpoint += ids.iter().filter(|id| ds.checkpoint(id).exists()).count().min(1);
    }
    with_checkpoint
}

/// Run `wetfoam sweep` to completion and return its wall time.
fn timed_sweep(m: &Path, out: &Path, extra: &[&str]) -> Duration {
    let t0 = Instant::now();
    common::sweep_ok(m, out, extra);
    t0.elapsed()
}

#[test]
fn kill_9_at_random_moments_during_a_sweep_loses_nothing() {
    // the tiny sweep with replicas of about a second each
    let manifest = SWEEP.replace("eps_k = 4e-3", "eps_k = 1e-3");
    let (_dir_reference, m, reference) = setup("sweep-ref", &manifest);
    let extra = ["--jobs", "2", "--checkpoint-every", "0.05"];
    let t_ref = timed_sweep(&m, &reference, &extra).as_millis() as u64;
    let (_dir_out, _, out) = setup("sweep-kill", &manifest);
    // ten runs of at most t_ref/15 each cannot finish the sweep
    kill_chain(&m, &out, &extra, 7, 10, (t_ref / 50, t_ref / 15));
    let o = Command::new(BIN).arg("status").arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(3), "status reports the sweep incomplete");
    common::sweep_ok(&m, &out, &extra);
    assert_same_as(&out, &reference, 8);
    let ds = Dataset::open(&out);
    assert!(
        common::plan_ids(&m).iter().all(|id| !ds.checkpoint(id).exists()),
        "checkpoints outlive their replicas"
    );
}

#[test]
fn kill_9_at_random_moments_during_one_long_replica_resumes_from_checkpoints() {
    // the reference run also times the preparation (until the first checkpoint appears):
    // the kills are placed on that scale, whatever the machine's speed
    let (_dir_reference, m, reference) = setup("long-ref", LONG);
    let extra = ["--checkpoint-every", "0.1"];
    let ckpt = Dataset::open(&reference).checkpoint(&common::plan_ids(&m)[0]);
    let t0 = Instant::now();
    let mut child = spawn(&m, &reference, &extra);
    while !ckpt.exists() && child.try_wait().unwrap().is_none() {
        std::thread::sleep(Duration::from_millis(5));
    }
    let t_first = t0.elapsed().as_millis() as u64;
    assert!(child.wait().unwrap().success());
    let t_ref = t0.elapsed().as_millis() as u64;
    // ten runs of at most 2.5 t_first each cannot finish the replica; most kills come after
    // a first checkpoint (P(wait > t_first) = 3/4 each)
    assert!(
        t_ref > 30 * t_first,
        "the replica ({t_ref} ms) is too short against its preparation ({t_first} ms)"
    );
    let (_dir_out, _, out) = setup("long-kill", LONG);
    let resumed = kill_chain(&m, &out, &extra, 11, 10, (t_first / 2, 5 * t_first / 2));
    assert!(
        resumed >= 5,
        "only {resumed} of 10 kills left a checkpoint: the test does not exercise resuming"
    );
    common::sweep_ok(&m, &out, &extra);
    // periodic checkpoints do not change the results either: the reference wrote them too
    let (_dir_plain, _, plain) = setup("long-plain", LONG);
    common::sweep_ok(&m, &plain, &["--checkpoint-every", "0"]);
    assert_same_as(&out, &reference, 1);
    assert_same_as(&plain, &reference, 1);
}

#[test]
fn sigterm_checkpoints_exits_75_and_resumes_bit_identically() {
    let (_dir_reference, m, reference) = setup("term-ref", LONG);
    common::sweep_ok(&m, &reference, &[]);
    let (_dir_out, _, out) = setup("term", LONG);
    let ids = common::plan_ids(&m);
    let ds = Dataset::open(&out);
    let ckpt = ds.checkpoint(&ids[0]);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut last_t = -1.0;
    for trial in 0..3 {
        // no periodic checkpoints: whatever is on disk was written on SIGTERM
        let o = term_once_coarsening(
            || spawn(&m, &out, &["--checkpoint-every", "0"]),
            Duration::from_millis(rng.random_range(300..900)),
            || ckpt.exists(),
        );
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert_eq!(
            o.status.code(),
            Some(75),
            "trial {trial}: {stdout}{}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(stdout.contains("1 replicas checkpointed"), "{stdout}");
        let h = checkpoint::read_header(&ckpt).unwrap();
        assert_eq!(h.run_id, ids[0]);
        assert!(
            h.t_star > last_t,
            "trial {trial}: t* {} did not advance past {last_t}",
            h.t_star
        );
        last_t = h.t_star;
        let st = Command::new(BIN).arg("status").arg(&out).output().unwrap();
        let st_out = String::from_utf8_lossy(&st.stdout);
        assert_eq!(st.status.code(), Some(3));
        assert!(st_out.contains("checkpoint"), "status names the checkpoint: {st_out}");
    }
    common::sweep_ok(&m, &out, &["--checkpoint-every", "0"]);
    assert_same_as(&out, &reference, 1);
    assert!(!ckpt.exists(), "the checkpoint is removed once the replica is complete");
}

#[test]
fn a_damaged_checkpoint_is_kept_aside_and_the_replica_rerun() {
    let (_dir_reference, m, reference) = setup("bad-ref", SWEEP);
    common::sweep_ok(&m, &reference, &[]);
    let (_dir_out, _, out) = setup("bad", SWEEP);
    let ids = common::plan_ids(&m);
    let ds = Dataset::create(&out).unwrap();
    let ckpt = ds.checkpoint(&ids[0]);
    std::fs::write(&ckpt, b"WETFOAM-CKPT but torn").unwrap();
    // an earlier discard's copy is there already: it must survive this one
    let earlier = ckpt.with_file_name(format!("{}.ckpt.stale", ids[0]));
    std::fs::write(&earlier, b"kept from before").unwrap();
    let o = common::sweep_output(&m, &out, &[]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}");
    assert!(
        stdout.contains(&format!("checkpoint of {} discarded", ids[0])) && stdout.contains("truncated"),
        "{stdout}"
    );
    // nothing is deleted: the unusable checkpoint is kept beside, under a free name
    let kept = ckpt.with_file_name(format!("{}.ckpt.stale.1", ids[0]));
    assert!(
        stdout.contains(&kept.display().to_string()),
        "the log names where it went: {stdout}"
    );
    assert_eq!(std::fs::read(&kept).unwrap(), b"WETFOAM-CKPT but torn");
    assert_eq!(std::fs::read(&earlier).unwrap(), b"kept from before");
    assert!(!ckpt.exists(), "the replica completed, so its own checkpoint is gone");
    assert_same_as(&out, &reference, 8);

    // status names both kept-aside files, and the sweep stays complete (exit 0)
    let st = Command::new(BIN).args(["status", "--json"]).arg(&out).output().unwrap();
    assert_eq!(st.status.code(), Some(0), "{}", String::from_utf8_lossy(&st.stderr));
    let v: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
    let kept_rows: Vec<&serde_json::Value> = v["problems"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["state"] == "kept_checkpoint")
        .collect();
    assert_eq!(kept_rows.len(), 1, "{v}");
    assert_eq!(kept_rows[0]["run_id"], ids[0].as_str());
    let detail = kept_rows[0]["detail"].as_str().unwrap();
    // both files are damaged: status must not promise that some build resumes them
    assert!(
        detail.contains(&format!("{}.ckpt.stale (unreadable", ids[0]))
            && detail.contains(&format!("{}.ckpt.stale.1 (unreadable", ids[0]))
            && !detail.contains("resumes under")
            && detail.contains("--stale"),
        "{detail}"
    );
    assert!(v["orphans"].as_array().unwrap().is_empty(), "{v}");

    // a kept-aside checkpoint of a replica the manifest does not plan is an orphan's file
    let lone = ckpt.with_file_name("0123456789abcdef.ckpt.stale");
    std::fs::write(&lone, b"from an earlier manifest").unwrap();
    let st = Command::new(BIN).args(["status", "--json"]).arg(&out).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
    assert_eq!(v["orphans"], serde_json::json!(["0123456789abcdef"]), "{v}");
    std::fs::remove_file(&lone).unwrap();

    // clean --stale lists them and removes nothing without --yes, then removes only them
    let clean = |yes: bool| {
        let mut c = Command::new(BIN);
        c.args(["clean", "--stale"]).arg(&out);
        if yes {
            c.arg("--yes");
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let dry = clean(false);
    assert!(
        dry.contains("2 kept-aside checkpoints would be removed")
            && dry.contains(&format!("{}.ckpt.stale.1 (unreadable", ids[0])),
        "{dry}"
    );
    assert!(kept.exists() && earlier.exists(), "a dry run removed a file");
    let done = clean(true);
    assert!(
        done.contains("removed 0 replicas and 2 kept-aside checkpoints"),
        "{done}"
    );
    assert!(!kept.exists() && !earlier.exists());
    assert_same_as(&out, &reference, 8);
    let st = Command::new(BIN).args(["status", "--json"]).arg(&out).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
    assert!(v["problems"].as_array().unwrap().is_empty(), "{v}");
}

#[test]
fn status_says_what_the_sweep_does_with_a_checkpoint_of_another_engine() {
    let (_dir, m, out) = setup("other-engine", LONG);
    let ids = common::plan_ids(&m);
    let ckpt = Dataset::open(&out).checkpoint(&ids[0]);
    // a real checkpoint, written on SIGTERM
    term_once_coarsening(
        || spawn(&m, &out, &["--checkpoint-every", "0"]),
        Duration::from_millis(700),
        || ckpt.exists(),
    );
    // the same state, as another build of the engine would have written it
    let (mut h, state) = checkpoint::read::<wetfoam::engine::run::Coarsening>(&ckpt).unwrap();
    let other = "wetfoam engine 0000000000000000";
    h.program = other.to_string();
    checkpoint::write(&ckpt, &h, &state).unwrap();
    let status = || {
        let st = Command::new(BIN).args(["status", "--json"]).arg(&out).output().unwrap();
        let v: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
        v["problems"].as_array().unwrap().clone()
    };
    let before = status();
    assert_eq!(before.len(), 1, "{before:?}");
    assert_eq!(before[0]["state"], "unusable_checkpoint", "{before:?}");
    let said = before[0]["detail"].as_str().unwrap();
    assert!(said.contains(other) && said.contains("keeps it aside"), "{said}");
    // and the sweep does what status said: keeps it aside, restarts, completes
    let o = common::sweep_output(&m, &out, &["--checkpoint-every", "0"]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}");
    let kept = ckpt.with_file_name(format!("{}.ckpt.stale", ids[0]));
    assert!(
        stdout.contains(other) && stdout.contains(&kept.display().to_string()),
        "{stdout}"
    );
    assert_eq!(checkpoint::read_header(&kept).unwrap().program, other);
    let after = status();
    assert_eq!(after.len(), 1, "{after:?}");
    assert_eq!(after[0]["state"], "kept_checkpoint");
    let said = after[0]["detail"].as_str().unwrap();
    assert!(
        said.contains(&format!(
            "by {other}: renamed back to .ckpt, it resumes under that build"
        )),
        "{said}"
    );
}

/// A tmpfs mounted for one test (needs root, as in CI); unmounted when dropped.
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(dir: &Path, size: &str) -> Option<Tmpfs> {
        std::fs::create_dir_all(dir).unwrap();
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(dir)
            .status()
            .is_ok_and(|s| s.success());
        if !ok {
            // CI sets this after checking that it can mount one: then a skip is a failure
            assert!(
                std::env::var_os("WETFOAM_TMPFS_REQUIRED").is_none(),
                "WETFOAM_TMPFS_REQUIRED is set but no tmpfs can be mounted at {}",
                dir.display()
            );
            eprintln!(
                "SKIPPED: cannot mount a tmpfs at {} (needs root, as CI has)",
                dir.display()
            );
            return None;
        }
        Some(Tmpfs(dir.to_path_buf()))
    }
    fn remount(&self, opts: &str) {
        let ok = Command::new("mount")
            .args(["-o", &format!("remount,{opts}")])
            .arg(&self.0)
            .status()
            .unwrap()
            .success();
        assert!(ok, "remount {opts}");
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg("-l").arg(&self.0).status();
    }
}

/// Every file under `dir` with its bytes.
fn snapshot_tree(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = vec![];
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn a_read_only_output_directory_is_a_clear_error_and_earlier_results_stay() {
    let (_dir__, m, _) = setup("ro", SWEEP);
    let mnt = m.parent().unwrap().join("mnt");
    let Some(fs) = Tmpfs::mount(&mnt, "16m") else { return };
    let out = mnt.join("out");
    // a first sweep over half the grid, then the whole grid on a read-only directory
    let half = SWEEP.replace("phi = [0.88, 0.9]", "phi = [0.88]");
    let mhalf = m.with_file_name("half.toml");
    std::fs::write(&mhalf, half).unwrap();
    common::sweep_ok(&mhalf, &out, &[]);
    let before = snapshot_tree(&out);
    fs.remount("ro");
    for args in [vec!["sweep", "--quiet"], vec!["sweep", "--quiet", "--shard", "0/2"]] {
        let o = Command::new(BIN)
            .args(&args)
            .arg(&m)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains("Read-only file system") && err.contains(out.to_str().unwrap()),
            "{args:?}: {err}"
        );
    }
    let o = Command::new(BIN).args(["fit", "--quiet"]).arg(&out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("Read-only file system"), "{err}");
    assert!(snapshot_tree(&out) == before, "earlier results changed");
    fs.remount("rw");
    assert!(snapshot_tree(&out) == before);
}

#[test]
fn a_full_disk_is_a_clear_error_and_the_sweep_resumes_once_there_is_room() {
    let (_dir_reference, m, reference) = setup("full-ref", SWEEP);
    common::sweep_ok(&m, &reference, &["--jobs", "1"]);
    let mnt = m.parent().unwrap().join("mnt");
    let Some(fs) = Tmpfs::mount(&mnt, "160k") else { return };
    let out = mnt.join("out");
    let ids = common::plan_ids(&m);
    let o = common::sweep_output(&m, &out, &["--jobs", "1", "--checkpoint-every", "0.01"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("No space left on device"), "{err}");
    let ds = Dataset::open(&out);
    let done = ids.iter().filter(|id| ds.state(id) == PartState::Done).count();
    assert!(done < 8, "the disk must fill before the end ({done} of 8 done)");
    assert_nothing_partial(&out, &ids);
    // a failed write leaves no temporary behind
    let tmp: Vec<_> = snapshot_tree(&out)
        .into_iter()
        .filter(|(p, _)| p.to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(
        tmp.is_empty(),
        "temporaries left: {:?}",
        tmp.iter().map(|t| &t.0).collect::<Vec<_>>()
    );
    let before: Vec<_> = snapshot_tree(&out)
        .into_iter()
        .filter(|(p, _)| p.starts_with(out.join("timeseries")))
        .collect();
    fs.remount("size=16m");
    common::sweep_ok(&m, &out, &["--jobs", "1"]);
    // what was complete before stays byte for byte, and the rest matches an uninterrupted run
    let after = snapshot_tree(&out);
    for b in &before {
        assert!(after.contains(b), "{} changed", b.0.display());
    }
    assert_same_as(&out, &reference, 8);
}

#[test]
fn wetfoam_run_checkpoints_on_sigterm_and_resumes_bit_identically() {
    let d = common::scratch("crash-run");
    let args = |out: &Path| {
        let mut v: Vec<String> =
            "run --phi 0.9 --kappa 0.1 --n 400 --t-end 40 --n-min 10 --eps-k 5e-5 --seed 3 --quiet --out"
                .split(' ')
                .map(String::from)
                .collect();
        v.push(out.display().to_string());
        v
    };
    let (reference, out) = (d.join("ref"), d.join("out"));
    assert!(Command::new(BIN).args(args(&reference)).status().unwrap().success());
    let start = || {
        Command::new(BIN)
            .args(args(&out))
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let written = || std::fs::read_dir(out.join("checkpoints")).is_ok_and(|mut rd| rd.next().is_some());
    term_once_coarsening(start, Duration::from_millis(1500), written);
    // one file per table folder, named by the run id (a run has a sweep's layout)
    let only = |dir: &Path, sub: &str| -> Vec<PathBuf> {
        std::fs::read_dir(dir.join(sub))
            .map(|rd| rd.flatten().map(|e| e.path()).collect())
            .unwrap_or_default()
    };
    assert_eq!(only(&out, "checkpoints").len(), 1, "a checkpoint is written");
    assert!(only(&out, "timeseries").is_empty(), "no result before the end");
    let o = Command::new(BIN).args(args(&out)).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("resume"), "it resumed");
    for t in ["timeseries", "distributions", "histograms", "snapshots"] {
        let (a, b) = (only(&out, t), only(&reference, t));
        assert!(
            a.len() == 1 && b.len() == 1 && a[0].file_name() == b[0].file_name(),
            "{t}: {a:?} {b:?}"
        );
        assert!(
            std::fs::read(&a[0]).unwrap() == std::fs::read(&b[0]).unwrap(),
            "{t} differs from the uninterrupted run"
        );
    }
    assert!(
        only(&out, "checkpoints").is_empty(),
        "the checkpoint is removed at the end"
    );
}

#[test]
fn a_full_disk_stops_a_long_running_replica_too() {
    // one replica of minutes (Heun at a small eps_k; most expensive, so it starts first)
    // beside three of a fraction of a second; the short ones fill the disk
    let manifest = SWEEP.replace("replicas = 2", "replicas = 1")
        + "[[override]]\nwhere = { phi = 0.9, kappa = 0.2 }\nset = { eps_k = 2e-6, integrator = \"heun\" }\n";
    let (_dir__, m, _) = setup("full-long", &manifest);
    let mnt = m.parent().unwrap().join("mnt");
    let Some(_fs) = Tmpfs::mount(&mnt, "100k") else { return };
    let out = mnt.join("out");
    let t0 = Instant::now();
    let o = common::sweep_output(&m, &out, &["--jobs", "2", "--checkpoint-every", "0"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("No space left on device"), "{err}");
    // the long replica alone takes minutes (2000 times the short ones' steps)
    assert!(
        t0.elapsed() < Duration::from_secs(60),
        "the sweep went on computing for {:?} after the disk filled",
        t0.elapsed()
    );
    assert_nothing_partial(&out, &common::plan_ids(&m));
}

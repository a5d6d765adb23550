//! Paired replicas: a κ axis prepares each packing once (the preparation cache) and its
//! replicas start from it bit for bit; a cached packing gives the same run as one prepared
//! on the spot; the cache survives kill −9 and SIGTERM at any moment and a damaged file.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;
use wetfoam::engine::observe::Schedule;
use wetfoam::engine::params::ModelParams;
use wetfoam::engine::run::{Coarsening, Control, Outcome, run, run_resumable};
use wetfoam::store::checkpoint;
use wetfoam::store::dataset::{column_f64, column_str, read_all};
use wetfoam::sweep::preparations::PreparationCache;

mod common;

const BIN: &str = env!("CARGO_BIN_EXE_wetfoam");

/// Three κ on the same packings: 2 preparations for 6 replicas.
const KAPPA_AXIS: &str = r#"
schema_version = 1
[sweep]
name = "paired"
seed = 11
[model]
n = 300
t_end = 2.0
n_min = 20
eps_k = 4e-3
compress_time = 20.0
[grid]
phi = [0.9]
kappa = [0, 0.2, 0.5]
replicas = 2
[output]
n_log = 6
snapshot_times = [0.0, 2.0]
"#;

/// Preparation-heavy: most of each replica's second or so is the preparation.
const PREPARING: &str = r#"
schema_version = 1
[sweep]
name = "preparing"
seed = 3
[model]
n = 1000
t_end = 0.5
n_min = 10
[grid]
phi = [0.9]
kappa = [0, 0.2]
replicas = 2
[output]
n_log = 4
snapshot_times = [0.0]
"#;

fn setup(name: &str, manifest: &str) -> (common::Scratch, PathBuf, PathBuf) {
    let d = common::scratch(&format!("pairing-{name}"));
    let m = d.join("m.toml");
    std::fs::write(&m, manifest).unwrap();
    let out = d.join("out");
    (d, m, out)
}

/// The t* = 0 snapshot of every replica as bits, keyed by (replica index, κ).
fn initial_snapshots(out: &Path) -> BTreeMap<(u64, u64), Vec<u64>> {
    let runs = read_all(&out.join("runs.parquet")).unwrap();
    let ids = column_str(&runs, "run_id").unwrap();
    let kappa = column_f64(&runs, "kappa").unwrap();
    let replica = column_f64(&runs, "replica").unwrap();
    let mut m = BTreeMap::new();
    for (k, id) in ids.iter().enumerate() {
        let s = read_all(&out.join("snapshots").join(format!("{id}.parquet"))).unwrap();
        let t = column_f64(&s, "t_star").unwrap();
        let cols = ["x", "y", "radius"].map(|c| column_f64(&s, c).unwrap());
        let bits: Vec<u64> = (0..t.len())
            .filter(|&i| t[i] == 0.0)
            .flat_map(|i| cols.iter().map(move |c| c[i].to_bits()))
            .collect();
        assert!(!bits.is_empty());
        m.insert((replica[k] as u64, kappa[k].to_bits()), bits);
    }
    m
}

fn prep_files(out: &Path) -> Vec<PathBuf> {
    let Ok(rd) = std::fs::read_dir(out.join("preparations")) else {
        return vec![];
    };
    let mut v: Vec<PathBuf> = rd
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "prep"))
        .collect();
    v.sort();
    v
}

#[test]
fn a_kappa_axis_prepares_each_packing_once_and_shares_its_initial_snapshot() {
    let (_dir_out, m, out) = setup("axis", KAPPA_AXIS);
    let o = Command::new(BIN)
        .args(["sweep", "--jobs", "2"])
        .arg(&m)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(prep_files(&out).len(), 2, "one preparation per replica index");
    assert!(
        stdout.contains("4 replicas started from a packing a paired replica prepared"),
        "{stdout}"
    );
    let snaps = initial_snapshots(&out);
    assert_eq!(snaps.len(), 6);
    for ((rep, _), bits) in &snaps {
        let same: Vec<_> = snaps.iter().filter(|((r, _), _)| r == rep).collect();
        assert_eq!(same.len(), 3);
        assert!(
            same.iter().all(|(_, b)| *b == bits),
            "replica {rep}: κ values start apart"
        );
    }
    assert_ne!(snaps.values().next(), snaps.values().last(), "replica indices differ");

    // unpaired: every replica prepares its own packing, and there is no cache
    let (_dir_out2, m2, out2) = setup(
        "unpaired",
        &KAPPA_AXIS.replace("seed = 11\n", "seed = 11\npairing = \"none\"\n"),
    );
    common::sweep_ok(&m2, &out2, &[]);
    assert!(prep_files(&out2).is_empty());
    let snaps = initial_snapshots(&out2);
    let mut distinct: Vec<&Vec<u64>> = snaps.values().collect();
    distinct.sort();
    distinct.dedup();
    assert_eq!(distinct.len(), 6, "unpaired replicas start from their own packings");
}

#[test]
fn a_cached_packing_runs_exactly_as_one_prepared_on_the_spot_and_a_damaged_file_is_rebuilt() {
    let dir = common::scratch("pairing-cache");
    let cache = PreparationCache::new(&dir).unwrap();
    let p = ModelParams {
        n: 150,
        n_min: 10,
        t_end: 1.0,
        eps_k: 4e-3,
        compress_time: 20.0,
        seed: 42,
        ..ModelParams::default()
    };
    let sched = Schedule {
        n_log: 5,
        ..Schedule::default()
    };
    let mut heard = vec![];
    let fresh = cache.get(&p, &|| false, &mut |w| heard.push(w)).unwrap().unwrap();
    let again = cache.get(&p, &|| false, &mut |w| heard.push(w)).unwrap().unwrap();
    assert!(!fresh.reused && again.reused && heard.is_empty(), "{heard:?}");
    let direct = run(&p, &sched, &mut |_| {});
    let Outcome::Finished(cached) = run_resumable(
        &p,
        &sched,
        Some(Coarsening::new(&p, again.foam, Some(again.preparation))),
        &mut |_| {},
        &mut |_| Control::Continue,
        &|| false,
    ) else {
        panic!("suspended without being asked")
    };
    assert!(direct.samples.len() > 3);
    assert_eq!(
        *cached, direct,
        "a run from the cache differs from one that prepared itself"
    );

    // a damaged cache file is reported and prepared again, to the same bits
    let path = cache.path(&p);
    let mut bytes = std::fs::read(&path).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x40;
    std::fs::write(&path, &bytes).unwrap();
    let rebuilt = cache.get(&p, &|| false, &mut |w| heard.push(w)).unwrap().unwrap();
    assert!(!rebuilt.reused);
    assert!(heard.len() == 1 && heard[0].contains("checksum"), "{heard:?}");
    assert_eq!(rebuilt.foam.pos, fresh.foam.pos);
    checkpoint::read_header(&path).expect("the rebuilt file verifies");
}

fn spawn(m: &Path, out: &Path) -> std::process::Child {
    Command::new(BIN)
        .args(["sweep", "--quiet", "--jobs", "2", "--checkpoint-every", "0"])
        .arg(m)
        .arg("--out")
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Every cache file present verifies (a kill leaves whole files or temporaries only).
fn assert_cache_whole(out: &Path) {
    for p in prep_files(out) {
        checkpoint::read_header(&p).unwrap_or_else(|e| panic!("{} after a kill: {e}", p.display()));
    }
}

fn assert_same_tables(out: &Path, reference: &Path) {
    assert!(
        common::part_files(out) == common::part_files(reference),
        "tables differ"
    );
    assert_eq!(common::runs_rows(out), common::runs_rows(reference));
    assert_eq!(common::runs_rows(out).len(), 4);
}

#[test]
fn kill_9_and_sigterm_during_preparations_lose_nothing_and_resume_bit_identically() {
    let (_dir_reference, m, reference) = setup("kill-ref", PREPARING);
    common::sweep_ok(&m, &reference, &["--jobs", "2"]);

    let (_dir_out, _, out) = setup("kill", PREPARING);
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for _ in 0..4 {
        let mut child = spawn(&m, &out);
        std::thread::sleep(Duration::from_millis(rng.random_range(50..900)));
        if child.try_wait().unwrap().is_some() {
            break; // finished before the kill: the comparison below still applies
        }
        child.kill().unwrap();
        child.wait().unwrap();
        assert_cache_whole(&out);
    }
    common::sweep_ok(&m, &out, &["--jobs", "2"]);
    assert_same_tables(&out, &reference);

    // SIGTERM while packings are being prepared, once one is: the preparations under way
    // stop (nothing of them is kept), the replicas checkpoint at once, exit 75; the
    // packings prepared before stay and the rerun finishes to the same tables
    let (_dir_out, _, out) = setup("term", PREPARING);
    let child = spawn(&m, &out);
    let t0 = std::time::Instant::now();
    while prep_files(&out).is_empty() {
        assert!(t0.elapsed() < Duration::from_secs(120), "no packing was ever prepared");
        std::thread::sleep(Duration::from_millis(10));
    }
    common::term(&child);
    let o = common::wait_output(child, Duration::from_secs(60));
    assert_eq!(
        o.status.code(),
        Some(75),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert_cache_whole(&out);
    assert!(
        !prep_files(&out).is_empty(),
        "the packings prepared before the stop are kept"
    );
    common::sweep_ok(&m, &out, &["--jobs", "2"]);
    assert_same_tables(&out, &reference);
}

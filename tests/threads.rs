//! A replica on several threads, and on each instruction set the machine offers
//! (`WETFOAM_SIMD`), writes the same data as on one thread, bit for bit.

use std::path::Path;
use std::process::Command;
use wetfoam::store::dataset::read_all;

mod common;

/// One replica large enough (4800 bubbles) that the pair sums are split into tasks.
const MANIFEST: &str = r#"
schema_version = 1
[sweep]
name = "threads"
seed = 5
[model]
n = 4800
t_end = 0.3
n_min = 40
eps_k = 4e-3
compress_time = 20.0
relax = "fire"
[grid]
phi = [0.9]
kappa = [0.1]
replicas = 1
[output]
n_log = 6
distribution_times = [0.0, 0.3]
snapshot_times = [0.3]
"#;

/// Every value of every part file (timeseries, distributions, histograms, snapshots), as
/// printable rows: the data, without the file's metadata (which records the manifest as
/// given, `threads` included).
fn data(dir: &Path) -> Vec<(String, Vec<String>)> {
    common::part_files(dir)
        .into_iter()
        .map(|(name, _)| {
            let rows = common::batch_rows(&read_all(&dir.join(&name)).unwrap());
            (name, rows)
        })
        .collect()
}

fn run(dir: &Path, name: &str, integrator: &str, threads: usize, simd: Option<&str>) -> Vec<(String, Vec<String>)> {
    let m = dir.join("m.toml");
    std::fs::write(&m, MANIFEST).unwrap();
    let out = dir.join(name);
    let mut c = Command::new(env!("CARGO_BIN_EXE_wetfoam"));
    c.args([
        "sweep",
        "--quiet",
        "--jobs",
        "1",
        "--set",
        &format!("model.threads={threads}"),
        "--set",
        &format!("model.integrator=\"{integrator}\""),
    ])
    .arg(&m)
    .arg("--out")
    .arg(&out);
    if let Some(s) = simd {
        c.env("WETFOAM_SIMD", s);
    }
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // the replica ran with the thread count asked for, not silently on one
    let runs = read_all(&out.join("runs.parquet")).unwrap();
    let col = runs.column_by_name("threads").expect("a threads column");
    assert_eq!(
        format!("{:?}", col.slice(0, 1)),
        format!("{:?}", arrow_array::Int64Array::from(vec![threads as i64]))
    );
    data(&out)
}

#[test]
fn threads_and_instruction_sets_change_no_bit_of_the_data() {
    let d = common::scratch("threads");
    let reference = run(d.path(), "one", "rkc", 1, None);
    assert_eq!(reference.len(), 4, "one part per long table");
    assert!(reference.iter().all(|(_, rows)| !rows.is_empty()));
    let mut variants = vec![("three", 3, None), ("two-scalar", 2, Some("scalar"))];
    let paths = wetfoam::engine::simd::SimdPath::available();
    if paths.contains(&wetfoam::engine::simd::SimdPath::Avx2) {
        variants.push(("two-avx2", 2, Some("avx2")));
    }
    if paths.contains(&wetfoam::engine::simd::SimdPath::Avx512) {
        variants.push(("two-avx512", 2, Some("avx512")));
    }
    for (name, threads, simd) in variants {
        let got = run(d.path(), name, "rkc", threads, simd);
        assert!(got == reference, "{name}: data differ from one thread's");
    }
}

/// Heun's per-bubble passes (predictor, corrector and error norm, update) share the threads
/// too, and change no bit either.
#[test]
fn heun_on_threads_changes_no_bit_of_the_data() {
    let d = common::scratch("threads-heun");
    let reference = run(d.path(), "one", "heun", 1, None);
    assert!(reference.iter().all(|(_, rows)| !rows.is_empty()));
    for threads in [2, 3] {
        let got = run(d.path(), &format!("heun-{threads}"), "heun", threads, None);
        assert!(
            got == reference,
            "Heun on {threads} threads: data differ from one thread's"
        );
    }
}

/// The binary, not the engine, reads `WETFOAM_SIMD`: a path this machine does not run is
/// named in a warning, and the run goes on on the widest path.
#[test]
fn an_unknown_instruction_set_is_a_warning_from_the_binary() {
    let o = Command::new(env!("CARGO_BIN_EXE_wetfoam"))
        .args(["plan", concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/smoke.toml")])
        .env("WETFOAM_SIMD", "sse9")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("WETFOAM_SIMD") && err.contains("`sse9`") && err.contains("available: scalar"),
        "{err}"
    );
}

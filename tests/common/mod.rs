//! Helpers shared by the integration tests.
#![allow(dead_code)] // each test crate uses a subset

use std::path::Path;

/// A fresh scratch directory for one test, removed when the value is dropped, also when the
/// test panics (set WETFOAM_KEEP_TEST_DIRS=1 to keep them for a post-mortem). Derefs to its
/// path.
pub struct Scratch(Option<tempfile::TempDir>, std::path::PathBuf);

impl Scratch {
    pub fn path(&self) -> &Path {
        &self.1
    }
}

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.1
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.1
    }
}

impl AsRef<std::ffi::OsStr> for Scratch {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.1.as_os_str()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::env::var_os("WETFOAM_KEEP_TEST_DIRS").is_some()
            && let Some(t) = self.0.take()
        {
            eprintln!("kept {}", t.keep().display());
        }
    }
}

/// A scratch directory named after its test (the name shows in a kept directory's path).
pub fn scratch(name: &str) -> Scratch {
    let t = tempfile::Builder::new()
        .prefix(&format!("wetfoam-{name}-"))
        .tempdir()
        .expect("a scratch directory");
    let p = t.path().to_path_buf();
    Scratch(Some(t), p)
}

/// Eight short replicas (2 φ × 2 κ × 2), a second or two in all.
pub const TINY_SWEEP: &str = r#"
schema_version = 1
[sweep]
name = "tiny"
seed = 99
[model]
n = 200
t_end = 5.0
n_min = 40
eps_k = 4e-3
compress_time = 20.0
[grid]
phi = [0.88, 0.9]
kappa = [0, 0.2]
replicas = 2
[output]
n_log = 12
distribution_times = [0.0, 2.0]
snapshot_times = [1.0]
"#;

/// The machine- and time-dependent columns of `runs` (not part of the deterministic data).
pub const PROVENANCE: [&str; 6] = [
    "wall_seconds",
    "started_unix",
    "ended_unix",
    "host",
    "slurm_job",
    "slurm_task",
];

/// The runs table without its provenance columns, as printable rows.
pub fn runs_rows(dir: &Path) -> Vec<String> {
    let b = wetfoam::store::dataset::read_all(&dir.join("runs.parquet")).unwrap();
    let keep: Vec<usize> = (0..b.num_columns())
        .filter(|&i| !PROVENANCE.contains(&b.schema().field(i).name().as_str()))
        .collect();
    batch_rows(&b.project(&keep).unwrap())
}

/// Every row of a table as printable text (exact: floats print their shortest round trip).
pub fn batch_rows(b: &arrow_array::RecordBatch) -> Vec<String> {
    (0..b.num_rows())
        .map(|r| {
            b.columns()
                .iter()
                .map(|c| format!("{:?}", c.slice(r, 1)))
                .collect::<Vec<_>>()
                .join("|")
        })
        .collect()
}

/// Every per-replica part file of the long tables, by name, with its bytes (sorted).
pub fn part_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = vec![];
    for sub in ["timeseries", "distributions", "histograms", "snapshots"] {
        // a table folder appears with its first part
        let Ok(rd) = std::fs::read_dir(dir.join(sub)) else {
            continue;
        };
        for e in rd {
            let p = e.unwrap().path();
            out.push((
                format!("{sub}/{}", p.file_name().unwrap().to_string_lossy()),
                std::fs::read(&p).unwrap(),
            ));
        }
    }
    out.sort();
    out
}

/// A command's stdout and stderr as one text, for messages in assertions.
pub fn text(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// `wetfoam sweep --quiet EXTRA… MANIFEST --out OUT`.
pub fn sweep_output(manifest: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_wetfoam"))
        .args(["sweep", "--quiet"])
        .args(extra)
        .arg(manifest)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

/// The same, asserting success.
pub fn sweep_ok(manifest: &Path, out: &Path, extra: &[&str]) {
    let o = sweep_output(manifest, out, extra);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Send SIGTERM to a child process.
pub fn term(child: &std::process::Child) {
    let ok = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill -TERM failed");
}

/// Wait for a child's exit (at most `limit`) and collect its output.
pub fn wait_output(child: std::process::Child, limit: std::time::Duration) -> std::process::Output {
    let t0 = std::time::Instant::now();
    let mut child = child;
    while child.try_wait().unwrap().is_none() {
        assert!(t0.elapsed() < limit, "no exit within {limit:?} of SIGTERM");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    child.wait_with_output().unwrap()
}

/// The run ids of a manifest's plan, in plan order.
pub fn plan_ids(m: &Path) -> Vec<String> {
    let (man, _) = wetfoam::sweep::manifest::load(m).unwrap();
    wetfoam::sweep::expand::expand(&man)
        .unwrap()
        .into_iter()
        .map(|r| r.run_id)
        .collect()
}

//! Slurm: generated scripts are inert whatever the paths and refuse unsafe values; and,
//! where a Slurm is running (CI brings one up with .ci/slurm-up.sh), a 4-task array plus
//! the dependent merge job gives the tables of a local run.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};
use wetfoam::sweep::slurm::{SlurmSpec, scripts};

mod common;

const BIN: &str = env!("CARGO_BIN_EXE_wetfoam");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("wetfoam-slurm-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn spec(bin: &Path, manifest: &Path, out: &Path) -> SlurmSpec {
    SlurmSpec {
        sweep: "s".into(),
        wetfoam: bin.into(),
        manifest: manifest.into(),
        out: out.into(),
        tasks: 4,
        cpus_per_task: 1,
        time: "10".into(),
        partition: None,
        account: None,
        checkpoint_every: 300,
        signal_lead: 60,
        max_requeues: 20,
    }
}

#[test]
fn unsafe_values_are_refused_with_their_name() {
    let d = tmp("unsafe");
    let base = spec(Path::new("/bin/wetfoam"), &d.join("m.toml"), &d.join("out"));
    for evil in ["$(reboot)", "`id`", "a;b", "a\nb", "a'b", "a\"b", "a b", ""] {
        let e = scripts(&SlurmSpec {
            partition: Some(evil.into()),
            ..base.clone()
        })
        .unwrap_err();
        assert_eq!(e.what, "partition", "{evil:?}");
        let e = scripts(&SlurmSpec {
            account: Some(evil.into()),
            ..base.clone()
        })
        .unwrap_err();
        assert_eq!(e.what, "account", "{evil:?}");
        let e = scripts(&SlurmSpec {
            time: evil.into(),
            ..base.clone()
        })
        .unwrap_err();
        assert_eq!(e.what, "time", "{evil:?}");
    }
    for good in ["90", "12:00:00", "1-00:00:00", "30:00"] {
        assert!(
            scripts(&SlurmSpec {
                time: good.into(),
                ..base.clone()
            })
            .is_ok(),
            "{good}"
        );
    }
    assert_eq!(
        scripts(&SlurmSpec {
            manifest: PathBuf::from("/tmp/a\nb"),
            ..base.clone()
        })
        .unwrap_err()
        .what,
        "manifest path"
    );
    assert_eq!(
        scripts(&SlurmSpec {
            out: d.join("o$(x)"),
            ..base.clone()
        })
        .unwrap_err()
        .what,
        "output path"
    );
    assert_eq!(
        scripts(&SlurmSpec { tasks: 1001, ..base }).unwrap_err().what,
        "task count"
    );
}

#[test]
fn scripts_with_metacharacters_in_paths_are_inert() {
    let d = tmp("inert");
    let weird = d.join("x'$(touch PWNED)`touch PWNED2`;touch PWNED3 \"q\"");
    std::fs::create_dir_all(&weird).unwrap();
    // a stand-in wetfoam that records its arguments, one per line
    let stub = weird.join("wetfoam");
    let record = d.join("args.txt");
    std::fs::write(
        &stub,
        format!(
            "#!/bin/sh\nfor a in \"$@\"; do printf '%s\\n' \"$a\" >> '{}'; done\n",
            record.display()
        ),
    )
    .unwrap();
    Command::new("chmod").arg("+x").arg(&stub).status().unwrap();
    let manifest = weird.join("m;$(touch PWNED4).toml");
    let out = d.join("out");
    let (array, merge) = scripts(&spec(&stub, &manifest, &out)).unwrap();
    for (name, text) in [("array.sbatch", array), ("merge.sbatch", merge)] {
        let f = d.join(name);
        std::fs::write(&f, text).unwrap();
        let st = Command::new("bash")
            .arg(&f)
            .current_dir(&d)
            .env("SLURM_CPUS_PER_TASK", "1")
            .status()
            .unwrap();
        assert!(st.success(), "{name}");
    }
    for p in ["PWNED", "PWNED2", "PWNED3", "PWNED4"] {
        assert!(
            !d.join(p).exists() && !weird.join(p).exists(),
            "{p} was created: the script is not inert"
        );
    }
    let args = std::fs::read_to_string(&record).unwrap();
    let lines: Vec<&str> = args.lines().collect();
    // array: sweep MANIFEST --out OUT --shard auto --jobs 1 --quiet
    assert_eq!(lines[0], "sweep");
    assert_eq!(
        lines[1],
        manifest.to_str().unwrap(),
        "the manifest path arrives verbatim"
    );
    assert_eq!(lines[3], out.to_str().unwrap());
    assert!(args.contains("merge\n") && args.contains("fit\n"));
}

fn slurm_running() -> bool {
    Command::new("timeout")
        .args(["5", "sinfo", "-h", "-o", "%t"])
        .output()
        .is_ok_and(|o| o.status.success() && String::from_utf8_lossy(&o.stdout).contains("idle"))
}

fn job_state(id: &str) -> String {
    let o = Command::new("timeout")
        .args(["10", "scontrol", "show", "job", id])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    text.split_whitespace()
        .find_map(|w| w.strip_prefix("JobState="))
        .unwrap_or("UNKNOWN")
        .to_string()
}

fn parts(dir: &Path) -> Vec<(String, Vec<u8>)> {
    common::part_files(dir)
}

#[test]
fn real_slurm_array_and_merge_match_a_local_run() {
    if Command::new("sbatch").arg("--version").output().is_err() || !slurm_running() {
        eprintln!(
            "SKIPPED real_slurm_array_and_merge_match_a_local_run: no running Slurm (sbatch/sinfo); CI starts one with .ci/slurm-up.sh"
        );
        return;
    }
    let d = tmp("real");
    let m = d.join("s.toml");
    std::fs::write(
        &m,
        "schema_version = 1\n[sweep]\nname = \"s\"\nseed = 8\n[model]\nn = 150\nt_end = 4.0\nn_min = 30\neps_k = 4e-3\ncompress_time = 20.0\n[grid]\nphi = [0.88, 0.9]\nkappa = [0, 0.2]\nreplicas = 2\n",
    )
    .unwrap();
    let local = d.join("local");
    let o = Command::new(BIN)
        .args(["sweep", "--quiet", "--jobs", "2"])
        .arg(&m)
        .arg("--out")
        .arg(&local)
        .output()
        .unwrap();
    assert!(o.status.success());
    let remote = d.join("remote");
    let o = Command::new(BIN)
        .args(["slurm", "--tasks", "4", "--time", "10", "--submit"])
        .arg(&m)
        .arg("--out")
        .arg(&remote)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success(), "{text}{}", String::from_utf8_lossy(&o.stderr));
    let ids: Vec<&str> = text
        .split_whitespace()
        .filter(|w| w.chars().all(|c| c.is_ascii_digit()))
        .collect();
    let merge_id = ids.last().expect("job ids printed").to_string();
    let t0 = Instant::now();
    let state = loop {
        let s = job_state(&merge_id);
        if [
            "COMPLETED",
            "FAILED",
            "CANCELLED",
            "TIMEOUT",
            "NODE_FAIL",
            "OUT_OF_MEMORY",
        ]
        .contains(&s.as_str())
        {
            break s;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "merge job still {s} after 300 s"
        );
        std::thread::sleep(Duration::from_millis(500));
    };
    assert_eq!(state, "COMPLETED", "logs in {}", remote.join("slurm").display());
    assert!(
        parts(&remote) == parts(&local),
        "tables from the Slurm array differ from the local run"
    );
    assert!(remote.join("runs.parquet").exists() && remote.join("fits.parquet").exists());
}

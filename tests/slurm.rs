//! Slurm: generated scripts are inert whatever the paths and refuse unsafe values; and,
//! where a Slurm is running (CI brings one up with .ci/slurm-up.sh), a 4-task array plus
//! the dependent merge job gives the tables of a local run.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};
use wetfoam::sweep::slurm::{SlurmSpec, scripts};

mod common;

const BIN: &str = env!("CARGO_BIN_EXE_wetfoam");

fn tmp(name: &str) -> common::Scratch {
    common::scratch(&format!("slurm-{name}"))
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
        sbatch_args: vec![],
        preamble: String::new(),
    }
}

/// `--sbatch-arg` lines land in both scripts' #SBATCH block, `--preamble` after the
/// signal traps and before wetfoam; a line break in an argument is refused.
#[test]
fn sbatch_args_and_preamble_reach_both_scripts() {
    let base = spec(Path::new("/bin/wetfoam"), Path::new("/m.toml"), Path::new("/out"));
    let s = SlurmSpec {
        sbatch_args: vec!["--mem=8G".into(), "--qos=long".into()],
        preamble: "module load gcc\nexport OMP_NUM_THREADS=1\n".into(),
        ..base.clone()
    };
    let (array, merge) = scripts(&s).unwrap();
    for script in [&array, &merge] {
        assert!(script.contains("#SBATCH --mem=8G\n#SBATCH --qos=long\n"), "{script}");
        let (pre, run) = (
            script.find("module load gcc").unwrap(),
            script.find("/bin/wetfoam").unwrap(),
        );
        assert!(pre < run, "{script}");
        let last_sbatch = script.rfind("#SBATCH").unwrap();
        assert!(last_sbatch < pre, "{script}");
    }
    assert!(array.find("trap 'stop' TERM").unwrap() < array.find("module load gcc").unwrap());
    for evil in ["--mem=8G\nrm -rf /", "mem=8G"] {
        let e = scripts(&SlurmSpec {
            sbatch_args: vec![evil.into()],
            ..base.clone()
        })
        .unwrap_err();
        assert_eq!(e.what, "sbatch argument", "{evil:?}");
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
        scripts(&SlurmSpec {
            tasks: 1001,
            ..base.clone()
        })
        .unwrap_err()
        .what,
        "task count"
    );
    // the time-limit warning must come before the limit: the limit parsed in seconds
    for (time, secs) in [
        ("10", 600),
        ("30:00", 1800),
        ("12:00:00", 43200),
        ("1-00:00:00", 86400),
        ("2-3", 183600),
    ] {
        let with = |lead| {
            scripts(&SlurmSpec {
                time: time.into(),
                signal_lead: lead,
                ..base.clone()
            })
        };
        assert!(with(secs - 1).is_ok(), "{time}");
        assert_eq!(with(secs).unwrap_err().what, "signal lead", "{time}");
    }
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
    // array: sweep MANIFEST --out OUT --shard auto --jobs 1 --checkpoint-every 300
    assert_eq!(lines[0], "sweep");
    assert_eq!(
        lines[1],
        manifest.to_str().unwrap(),
        "the manifest path arrives verbatim"
    );
    assert_eq!(lines[3], out.to_str().unwrap());
    assert!(args.contains("merge\n") && args.contains("fit\n"));
}

/// A controller answers and the node takes jobs (idle, or busy with another test's jobs).
fn slurm_running() -> bool {
    Command::new("timeout")
        .args(["5", "sinfo", "-h", "-o", "%t"])
        .output()
        .is_ok_and(|o| {
            o.status.success()
                && String::from_utf8_lossy(&o.stdout).split_whitespace().any(|t| {
                    ["idle", "mix", "alloc", "comp"]
                        .contains(&t.trim_end_matches(['*', '~', '#', '!', '%', '$', '@', '^', '-']))
                })
        })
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

/// Whether a Slurm is running to test against; prints why a test skips when not. Where one
/// must be (CI sets WETFOAM_SLURM_REQUIRED after bringing it up), its absence is a failure.
fn slurm_or_skip(test: &str) -> bool {
    let up = Command::new("sbatch").arg("--version").output().is_ok() && slurm_running();
    if !up {
        assert!(
            std::env::var_os("WETFOAM_SLURM_REQUIRED").is_none(),
            "{test}: WETFOAM_SLURM_REQUIRED is set but no Slurm answers (sinfo)"
        );
        eprintln!("SKIPPED {test}: no running Slurm (sbatch/sinfo); CI starts one with .ci/slurm-up.sh");
    }
    up
}

/// `wetfoam slurm MANIFEST --out OUT ARGS… --submit`: the array and merge job ids.
fn submit(m: &Path, out: &Path, args: &[&str]) -> (String, String) {
    let o = Command::new(BIN)
        .arg("slurm")
        .args(args)
        .arg("--submit")
        .arg(m)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success(), "{text}{}", String::from_utf8_lossy(&o.stderr));
    let ids: Vec<&str> = text
        .split_whitespace()
        .filter(|w| w.chars().all(|c| c.is_ascii_digit()))
        .collect();
    assert!(ids.len() >= 2, "job ids printed: {text}");
    (ids[ids.len() - 2].to_string(), ids[ids.len() - 1].to_string())
}

fn parts(dir: &Path) -> Vec<(String, Vec<u8>)> {
    common::part_files(dir)
}

#[test]
fn real_slurm_array_and_merge_match_a_local_run() {
    if !slurm_or_skip("real_slurm_array_and_merge_match_a_local_run") {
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
    let (_, merge_id) = submit(&m, &remote, &["--tasks", "4", "--time", "10"]);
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

/// Run the array script with stand-ins for wetfoam (which exits 75 on SIGTERM, as the real
/// one does after checkpointing) and scontrol (which records its arguments); signal the
/// script as Slurm would and return what scontrol was asked.
fn script_under_signal(name: &str, signal: &str, restarts: &str) -> (Option<i32>, String) {
    let d = tmp(name);
    let stub = d.join("wetfoam");
    std::fs::write(
        &stub,
        format!(
            "#!/bin/bash\ntouch '{}'\ntrap 'exit 75' TERM\nwhile :; do sleep 0.05; done\n",
            d.join("started").display()
        ),
    )
    .unwrap();
    let bin = d.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let record = d.join("scontrol.txt");
    std::fs::write(
        bin.join("scontrol"),
        format!("#!/bin/sh\necho \"$@\" >> '{}'\n", record.display()),
    )
    .unwrap();
    Command::new("chmod")
        .arg("+x")
        .arg(&stub)
        .arg(bin.join("scontrol"))
        .status()
        .unwrap();
    let (array, _) = scripts(&spec(&stub, &d.join("m.toml"), &d.join("out"))).unwrap();
    let script = d.join("array.sbatch");
    std::fs::write(&script, array).unwrap();
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default());
    let mut child = Command::new("bash")
        .arg(&script)
        .env("PATH", path)
        .env("SLURM_JOB_ID", "4242")
        .env("SLURM_RESTART_COUNT", restarts)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !d.join("started").exists() {
        assert!(t0.elapsed() < Duration::from_secs(20), "the stand-in never started");
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(100)); // the script reaches `wait`
    Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "the script did not end after {signal}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let code = child.wait().unwrap().code();
    (code, std::fs::read_to_string(&record).unwrap_or_default())
}

#[test]
fn the_time_limit_warning_requeues_a_checkpointed_task_and_a_cancel_does_not() {
    // Slurm's warning (USR1 to the batch shell) reaches wetfoam as TERM; exit 75 requeues
    let (code, asked) = script_under_signal("usr1", "USR1", "0");
    assert_eq!(code, Some(75));
    assert_eq!(asked.trim(), "requeue 4242");
    // a user's scancel (TERM) checkpoints too, but is not undone by a requeue
    let (code, asked) = script_under_signal("term", "TERM", "0");
    assert_eq!(code, Some(75));
    assert_eq!(asked, "", "scancel must not requeue");
    // requeueing is bounded
    let (code, asked) = script_under_signal("bounded", "USR1", "20");
    assert_eq!(code, Some(75));
    assert_eq!(asked, "", "no requeue after max_requeues restarts");
}

fn wait_for(what: &str, limit: Duration, mut ready: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !ready() {
        assert!(t0.elapsed() < limit, "{what}: not within {limit:?}");
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// Make a requeued job eligible now. Slurm holds it about two minutes (the credential
/// lifetime): a relaunch within the second of its requeue is refused ("Job credential
/// revoked", seen in slurmctld.log) and the job fails, so wait until it is pending and the
/// revocation a few seconds old.
fn release_requeued(task: &str) {
    wait_for("the requeued job to be pending", Duration::from_secs(60), || {
        job_state(task) == "PENDING"
    });
    std::thread::sleep(Duration::from_secs(3));
    let ok = Command::new("scontrol")
        .args(["update", &format!("JobId={task}"), "StartTime=now"])
        .status()
        .is_ok_and(|s| s.success());
    assert!(ok, "scontrol update StartTime=now");
}

fn job_field(id: &str, key: &str) -> String {
    let o = Command::new("timeout")
        .args(["10", "scontrol", "show", "job", id])
        .output()
        .unwrap();
    String::from_utf8_lossy(&o.stdout)
        .split_whitespace()
        .find_map(|w| w.strip_prefix(&format!("{key}=")).map(str::to_string))
        .unwrap_or_default()
}

#[test]
fn real_slurm_task_warned_of_its_time_limit_checkpoints_requeues_and_resumes() {
    if !slurm_or_skip("real_slurm_task_warned_of_its_time_limit_checkpoints_requeues_and_resumes") {
        return;
    }
    // Heun: its replica takes seconds here, long enough to be caught running (RKC2's
    // would be over almost at once)
    let d = tmp("requeue");
    let m = d.join("long.toml");
    std::fs::write(
        &m,
        "schema_version = 1\n[sweep]\nname = \"long\"\nseed = 5\n[model]\nn = 400\nt_end = 40.0\nn_min = 10\neps_k = 5e-5\ncompress_time = 20.0\nintegrator = \"heun\"\n[grid]\nphi = [0.9]\nkappa = [0.1]\nreplicas = 1\n",
    )
    .unwrap();
    let local = d.join("local");
    common::sweep_ok(&m, &local, &[]);
    let remote = d.join("remote");
    let (array_id, merge_id) = submit(
        &m,
        &remote,
        &["--tasks", "1", "--time", "10", "--checkpoint-every", "1"],
    );
    let task = format!("{array_id}_0");
    let ckpt_dir = remote.join("checkpoints");
    let has_checkpoint = || {
        std::fs::read_dir(&ckpt_dir)
            .is_ok_and(|mut d| d.any(|e| e.is_ok_and(|e| e.path().extension().is_some_and(|x| x == "ckpt"))))
    };
    wait_for("a running task with a checkpoint", Duration::from_secs(120), || {
        job_state(&task) == "RUNNING" && has_checkpoint()
    });
    // what --signal=B:USR1@lead does before the time limit
    let ok = Command::new("scancel")
        .args(["--batch", "--signal=USR1", &task])
        .status()
        .unwrap()
        .success();
    assert!(ok, "scancel --signal");
    wait_for("the requeue", Duration::from_secs(60), || {
        job_field(&task, "Restarts") == "1"
    });
    release_requeued(&task);
    wait_for("the merge job", Duration::from_secs(300), || {
        !["PENDING", "RUNNING", "CONFIGURING", "COMPLETING"].contains(&job_state(&merge_id).as_str())
    });
    let log = std::fs::read_to_string(remote.join("slurm").join(format!("{task}.out"))).unwrap_or_default();
    assert_eq!(job_state(&merge_id), "COMPLETED", "log:\n{log}");
    assert!(
        log.contains("checkpointed") && log.contains("requeueing"),
        "log:\n{log}"
    );
    assert!(
        parts(&remote) == parts(&local),
        "tables after a checkpoint, requeue and resume differ from the local run"
    );
    assert!(!has_checkpoint(), "the checkpoint outlived its replica");
}

#[test]
fn real_slurm_time_limit_warns_checkpoints_requeues_and_resumes_further() {
    if !slurm_or_skip("real_slurm_time_limit_warns_checkpoints_requeues_and_resumes_further") {
        return;
    }
    // a replica far longer than the one-minute limit (Heun's takes minutes; RKC2's would
    // end within the first run): each run gets warned (USR1, 45 s
    // before the limit; Slurm may be up to a minute early or some seconds late) and requeues
    let d = tmp("timelimit");
    let m = d.join("longer.toml");
    std::fs::write(
        &m,
        "schema_version = 1\n[sweep]\nname = \"longer\"\nseed = 5\n[model]\nn = 400\nt_end = 40.0\nn_min = 10\neps_k = 4e-6\ncompress_time = 20.0\nintegrator = \"heun\"\n[grid]\nphi = [0.9]\nkappa = [0.1]\nreplicas = 1\n",
    )
    .unwrap();
    let out = d.join("remote");
    // no periodic checkpoints: what is on disk was written on the warning
    let args = [
        "--tasks",
        "1",
        "--time",
        "1",
        "--signal-lead",
        "45",
        "--checkpoint-every",
        "3600",
    ];
    let (array_id, merge_id) = submit(&m, &out, &args);
    let task = format!("{array_id}_0");
    let checkpoint_t = || {
        std::fs::read_dir(out.join("checkpoints"))
            .ok()
            .and_then(|mut it| it.find_map(|e| e.ok().filter(|e| e.path().extension().is_some_and(|x| x == "ckpt"))))
            .map(|e| wetfoam::store::checkpoint::read_header(&e.path()).unwrap().t_star)
    };
    let mut t_stars = vec![];
    for restart in 1..=2 {
        wait_for(
            "a warned, checkpointed, requeued task",
            Duration::from_secs(150),
            || job_field(&task, "Restarts") == restart.to_string(),
        );
        let t = checkpoint_t().expect("a checkpoint written on the warning");
        t_stars.push(t);
        release_requeued(&task);
    }
    let _ = Command::new("scancel").args([&array_id, &merge_id]).status();
    let log = std::fs::read_to_string(out.join("slurm").join(format!("{task}.out"))).unwrap_or_default();
    assert_eq!(
        log.matches("time limit near, checkpointed; requeueing").count(),
        2,
        "log:\n{log}"
    );
    // the second run went on from the first one's checkpoint instead of starting again
    assert!(
        t_stars[0] > 0.0 && t_stars[1] > 1.5 * t_stars[0],
        "t* at the warnings: {t_stars:?}\n{log}"
    );
    wait_for("the cancelled jobs to leave", Duration::from_secs(60), || {
        !["PENDING", "RUNNING", "COMPLETING"].contains(&job_state(&task).as_str())
    });
}

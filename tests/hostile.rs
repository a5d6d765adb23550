//! The hostile-input catalogue: what a careless or hostile user does to a results
//! directory, a command line or a pipe, and the behaviour each case is pinned to
//! (docs/results-safety.md lists every rule with its test here). The manifest cases live
//! beside it in tests/manifests/bad/.

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_wetfoam");

fn wetfoam(args: &[&str], dir: &Path) -> Output {
    Command::new(BIN).args(args).current_dir(dir).output().unwrap()
}

use common::text;

/// A finished tiny sweep in `dir/r`, its manifest at `dir/m.toml`.
fn tiny(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let m = dir.join("m.toml");
    std::fs::write(&m, common::TINY_SWEEP).unwrap();
    let out = dir.join("r");
    common::sweep_ok(&m, &out, &[]);
    (m, out)
}

#[test]
fn a_lock_that_is_a_link_is_refused_and_its_target_untouched() {
    let s = common::scratch("lock-link");
    let (m, out) = tiny(&s);
    let victim = s.join("victim");
    std::fs::write(&victim, "precious").unwrap();
    let lock = out.join(".wetfoam.lock");
    for link in [true, false] {
        if link {
            std::os::unix::fs::symlink(&victim, &lock).unwrap();
        } else {
            std::fs::hard_link(&victim, &lock).unwrap();
        }
        let o = common::sweep_output(&m, &out, &["--force"]);
        assert_eq!(o.status.code(), Some(1), "{}", text(&o));
        let t = text(&o);
        assert!(t.contains("not a lock file wetfoam wrote"), "{t}");
        assert!(
            t.contains("nothing was run") && !t.contains("rerun the same command"),
            "{t}"
        );
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
        std::fs::remove_file(&lock).unwrap();
    }
}

#[test]
fn a_held_lock_says_how_to_check_its_holder() {
    let s = common::scratch("lock-held");
    let (m, out) = tiny(&s);
    let lock = wetfoam::store::lock::DirLock::acquire(&out).unwrap();
    let o = common::sweep_output(&m, &out, &[]);
    assert_eq!(o.status.code(), Some(1));
    let t = text(&o);
    assert!(t.contains(&format!("ps -p {}", std::process::id())), "{t}");
    // and the dry run refuses what the sweep refuses
    let o = common::sweep_output(&m, &out, &["--dry-run"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("would be refused"), "{}", text(&o));
    // a lock file removed under its holder is noticed, and not removed from a new holder
    std::fs::remove_file(out.join(".wetfoam.lock")).unwrap();
    assert!(lock.still_held().is_err());
    let other = wetfoam::store::lock::DirLock::acquire(&out).unwrap();
    drop(lock);
    assert!(out.join(".wetfoam.lock").exists(), "the new holder's lock file stays");
    drop(other);
}

#[test]
fn report_and_schema_replace_only_their_own_files() {
    let s = common::scratch("own-files");
    let (_, out) = tiny(&s);
    // a user's page
    let mine = s.join("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("index.html"), "<p>my page").unwrap();
    let o = wetfoam(&["report", "r", "--out", "mine"], &s);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).contains("wetfoam did not write"), "{}", text(&o));
    assert_eq!(std::fs::read_to_string(mine.join("index.html")).unwrap(), "<p>my page");
    // a table folder
    let o = wetfoam(&["report", "r", "--out", "r/timeseries"], &s);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(!out.join("timeseries/index.html").exists());
    // its own folder, twice; then an edited summary is kept
    for _ in 0..2 {
        let o = wetfoam(&["report", "r"], &s);
        assert!(o.status.success(), "{}", text(&o));
    }
    std::fs::write(out.join("report/summary.md"), "my notes").unwrap();
    let o = wetfoam(&["report", "r"], &s);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).contains("edited since wetfoam wrote it"), "{}", text(&o));
    assert_eq!(
        std::fs::read_to_string(out.join("report/summary.md")).unwrap(),
        "my notes"
    );
    // a report folder is not a schema folder
    let o = wetfoam(&["schema", "--write", "r/report"], &s);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    // a user's README
    let sch = s.join("sch");
    std::fs::create_dir(&sch).unwrap();
    std::fs::write(sch.join("README.md"), "# my readme").unwrap();
    let o = wetfoam(&["schema", "--write", "sch"], &s);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(std::fs::read_to_string(sch.join("README.md")).unwrap(), "# my readme");
    let o = wetfoam(&["schema", "--write", "sch2"], &s);
    assert!(o.status.success() && wetfoam(&["schema", "--write", "sch2"], &s).status.success());
    // a reference path holding someone else's file
    std::fs::write(s.join("ref.toml"), "x").unwrap();
    let o = wetfoam(&["fit", "r", "--quiet", "--save-reference", "ref.toml"], &s);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(std::fs::read_to_string(s.join("ref.toml")).unwrap(), "x");
    assert!(!out.join("fits.parquet").exists(), "refused before the fit's work");
    // a stored reference is replaced
    let o = wetfoam(&["fit", "r", "--quiet", "--save-reference", "ref2.toml"], &s);
    assert!(o.status.success(), "{}", text(&o));
    let o = wetfoam(&["fit", "r", "--quiet", "--save-reference", "ref2.toml"], &s);
    assert!(o.status.success(), "{}", text(&o));
    // an unparsable reference is named
    let o = wetfoam(&["check", "r", "--against", "ref.toml"], &s);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).contains("ref.toml is not a wetfoam reference"), "{}", text(&o));
}

#[test]
fn a_damaged_or_misnamed_record_is_rerun_and_never_blocks() {
    let s = common::scratch("damaged");
    let (m, out) = tiny(&s);
    let ids = common::plan_ids(&m);
    let before = common::runs_rows(&out);
    // truncated, garbage, empty
    std::fs::write(out.join(format!("runs/{}.parquet", ids[0])), b"PAR1 garbage").unwrap();
    std::fs::write(out.join(format!("runs/{}.parquet", ids[1])), b"").unwrap();
    let t = std::fs::read(out.join(format!("timeseries/{}.parquet", ids[2]))).unwrap();
    std::fs::write(out.join(format!("timeseries/{}.parquet", ids[2])), &t[..t.len() / 2]).unwrap();
    // the other tables' parts: garbage distributions, and snapshots of another replica
    std::fs::write(out.join(format!("distributions/{}.parquet", ids[6])), b"not parquet").unwrap();
    std::fs::copy(
        out.join(format!("snapshots/{}.parquet", ids[6])),
        out.join(format!("snapshots/{}.parquet", ids[7])),
    )
    .unwrap();
    // a record copied over another replica's name counts as that replica's damage
    std::fs::copy(
        out.join(format!("runs/{}.parquet", ids[4])),
        out.join(format!("runs/{}.parquet", ids[3])),
    )
    .unwrap();
    let st = wetfoam(&["status", out.to_str().unwrap()], &s);
    assert_eq!(st.status.code(), Some(3), "{}", text(&st));
    assert!(
        text(&st).contains("not ") && text(&st).contains("corrupt"),
        "{}",
        text(&st)
    );
    // fit leaves out what status calls corrupt
    let o = wetfoam(&["fit", "r"], &s);
    assert!(o.status.success(), "{}", text(&o));
    let fits = wetfoam::store::dataset::read_all(&out.join("fits.parquet")).unwrap();
    let n_rep = wetfoam::store::dataset::column_f64(&fits, "n_replicas").unwrap();
    assert!(n_rep.iter().all(|&n| n <= 2.0));
    let listed = text(&st);
    for id in [&ids[0], &ids[1], &ids[2], &ids[3], &ids[6], &ids[7]] {
        assert!(listed.contains(id.as_str()), "status does not name {id}: {listed}");
    }
    // one rerun (with --force --run-id as well) repairs everything, bit for bit
    let o = common::sweep_output(&m, &out, &["--force", "--run-id", &ids[5]]);
    assert!(o.status.success(), "{}", text(&o));
    common::sweep_ok(&m, &out, &[]);
    assert_eq!(common::runs_rows(&out), before);
    let st = wetfoam(&["status", out.to_str().unwrap()], &s);
    assert!(st.status.success(), "{}", text(&st));
}

#[test]
fn a_runs_table_from_elsewhere_is_stale() {
    let s = common::scratch("foreign-runs");
    let (_, out) = tiny(&s);
    let other = s.join("other");
    std::fs::create_dir_all(other.join("runs")).unwrap();
    std::fs::copy(out.join("runs.parquet"), other.join("runs.parquet")).unwrap();
    let o = wetfoam(&["fit", "other"], &s);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let o = wetfoam(&["report", "other"], &s);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("nothing to report"), "{}", text(&o));
    assert!(!other.join("report/index.html").exists());
}

#[test]
fn a_resume_with_other_parameters_destroys_nothing() {
    let s = common::scratch("run-resume");
    let run = |extra: &[&str]| {
        let mut a = vec![
            "run", "--phi", "0.9", "--kappa", "0", "--n", "150", "--t-end", "1", "--n-min", "30", "--out", "d",
        ];
        a.extend_from_slice(extra);
        wetfoam(&a, &s)
    };
    // an interrupted run: its checkpoint and params.toml are there, no record
    let o = run(&["--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let d = s.join("d");
    let ids: Vec<String> = std::fs::read_dir(d.join("runs"))
        .unwrap()
        .map(|e| {
            e.unwrap()
                .file_name()
                .to_string_lossy()
                .trim_end_matches(".parquet")
                .to_string()
        })
        .collect();
    std::fs::remove_file(d.join(format!("runs/{}.parquet", ids[0]))).unwrap();
    std::fs::remove_file(d.join("runs.parquet")).unwrap();
    std::fs::write(d.join(format!("checkpoints/{}.ckpt", ids[0])), b"stand-in").unwrap();
    let o = run(&["--quiet", "--eps-k", "2e-4"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("eps_k: 0.000125 there, 0.0002 now"), "{t}");
    assert!(
        d.join(format!("checkpoints/{}.ckpt", ids[0])).exists(),
        "the checkpoint is kept"
    );
    assert!(d.join(format!("timeseries/{}.parquet", ids[0])).exists());
    // the same parameters with another thread count are the same run
    let o = run(&["--quiet", "--threads", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    // --force replaces
    let o = run(&["--quiet", "--eps-k", "2e-4", "--force"]);
    assert!(o.status.success(), "{}", text(&o));
}

/// Every subcommand with stdout closed before it starts: no panic, the work asked for is
/// done and written, and the exit status is the one it would have had.
#[test]
fn a_closed_stdout_never_panics_nor_stops_work() {
    let s = common::scratch("pipes");
    let m = s.join("m.toml");
    std::fs::write(&m, common::TINY_SWEEP).unwrap();
    let closed = |args: &[&str]| {
        let (r, w) = std::io::pipe().unwrap();
        drop(r);
        let o = Command::new(BIN)
            .args(args)
            .current_dir(&*s)
            .stdout(w)
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(!e.contains("panicked"), "{args:?}: {e}");
        o.status.code()
    };
    // the sweep runs every replica although nothing can be printed
    assert_eq!(closed(&["sweep", "m.toml", "--out", "r"]), Some(0));
    let st = wetfoam(&["status", "r"], &s);
    assert!(st.status.success(), "{}", text(&st));
    assert_eq!(closed(&["status", "r"]), Some(0));
    assert_eq!(closed(&["plan", "m.toml"]), Some(0));
    assert_eq!(closed(&["sweep", "m.toml", "--out", "r", "--dry-run"]), Some(0));
    assert_eq!(closed(&["fit", "r", "--save-reference", "ref.toml"]), Some(0));
    assert!(s.join("ref.toml").exists(), "the reference is written");
    assert_eq!(closed(&["check", "r", "--against", "ref.toml"]), Some(0));
    assert_eq!(closed(&["report", "r"]), Some(0));
    assert_eq!(closed(&["clean", "r", "--orphans"]), Some(0));
    assert_eq!(closed(&["schema"]), Some(0));
    assert_eq!(closed(&["slurm", "m.toml", "--out", "r"]), Some(0));
    assert_eq!(closed(&["merge", "m.toml", "--out", "r"]), Some(0));
    let snap = std::fs::read_dir(s.join("r/snapshots"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let snap = snap.to_string_lossy().to_string();
    let id = snap
        .rsplit('/')
        .next()
        .unwrap()
        .trim_end_matches(".parquet")
        .to_string();
    assert_eq!(
        closed(&["moduli", "r", "--run-id", &id, "--t-star", "1", "--n-omega", "3"]),
        Some(0)
    );
    assert_eq!(
        closed(&[
            "run", "--phi", "0.9", "--kappa", "0", "--n", "150", "--t-end", "0.5", "--n-min", "30", "--out", "one"
        ]),
        Some(0)
    );
    assert!(s.join("one/runs.parquet").exists());
}

#[test]
fn selections_say_what_they_select() {
    let s = common::scratch("select");
    let m = s.join("m.toml");
    std::fs::write(&m, common::TINY_SWEEP).unwrap();
    let ids = common::plan_ids(&m);
    let plan = |extra: &[&str]| {
        let mut a = vec!["sweep", "m.toml", "--out", "r", "--dry-run"];
        a.extend_from_slice(extra);
        wetfoam(&a, &s)
    };
    // values of one axis are alternatives
    let o = plan(&["--where", "phi=0.88,phi=0.9"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("8 of 8 replicas would run"), "{}", text(&o));
    let o = plan(&["--where", "phi=0.88", "--where", "kappa=0"]);
    assert!(text(&o).contains("2 of 8 replicas would run"), "{}", text(&o));
    // alternatives with |, inclusive ranges, and repeated --where as AND
    for (args, n) in [
        (vec!["--where", "phi=0.88|0.9"], 8),
        (vec!["--where", "phi=0.85..0.89"], 4),
        (vec!["--where", "phi=0.88..0.9"], 8),
        (vec!["--where", "phi=0.85..0.89,kappa=0.1..0.3"], 2),
        (vec!["--where", "phi=0.88|0.9", "--where", "phi=0.9"], 4),
        (vec!["--where", "phi=0.85..0.89", "--where", "kappa=0|0.2"], 4),
    ] {
        let o = plan(&args);
        assert!(o.status.success(), "{args:?}: {}", text(&o));
        assert!(
            text(&o).contains(&format!("{n} of 8 replicas would run")),
            "{args:?}: {}",
            text(&o)
        );
    }
    for (bad, says) in [
        ("phi=0.91..0.95", "has no value in 0.91..0.95"),
        ("phi=0.9..0.8", "is not a range"),
        ("phi=0.88|0.95", "has no value 0.95"),
        ("phi=0.88|", "an empty value"),
    ] {
        let o = plan(&["--where", bad]);
        assert_eq!(o.status.code(), Some(1), "{bad}: {}", text(&o));
        assert!(text(&o).contains(says), "{bad}: {}", text(&o));
    }
    // AND across --where options that leave nothing is an error
    let o = plan(&["--where", "phi=0.88", "--where", "phi=0.9"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    // an empty selection is an error
    let o = plan(&["--where", ""]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    // --run-id and --where intersect; when nothing is left, the axes' values are listed
    let (man, _) = wetfoam::sweep::manifest::load(&m).unwrap();
    let plan_r = wetfoam::sweep::expand::expand(&man).unwrap();
    let at_088 = plan_r.iter().find(|r| r.point_label().contains("phi=0.88")).unwrap();
    let o = plan(&["--run-id", &at_088.run_id, "--where", "phi=0.9"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("matches no replica") && text(&o).contains("phi: 0.88, 0.9"),
        "{}",
        text(&o)
    );
    let o = plan(&["--run-id", &at_088.run_id, "--where", "phi=0.88"]);
    assert!(text(&o).contains("1 of 8 replicas would run"), "{}", text(&o));
    assert_eq!(ids.len(), 8);
}

/// Values a flag accepts only in range: each refused with the flag's name and what it
/// expects, before any work (exit 1, no panic, no allocation of what it would size).
#[test]
fn flags_out_of_range_are_refused_with_their_name() {
    let s = common::scratch("flags");
    let run = ["run", "--n", "100", "--n-min", "20", "--t-end", "1", "--out", "v"];
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["--t-first", "nan"],
            "`--t-first`: NaN: expected a finite time t* > 0",
        ),
        (vec!["--t-first", "-1"], "`--t-first`: -1: expected a finite time"),
        (vec!["--t-first", "5"], "`--t-first`: 5 is not below t_end = 1"),
        (
            vec!["--dt-linear", "nan"],
            "`--dt-linear`: NaN: expected a finite interval",
        ),
        (
            vec!["--removal-threshold", "1.5"],
            "`--removal-threshold` = 1.5: expected below the mean initial bubble",
        ),
        (
            vec!["--phi", "0.4"],
            "`--phi` = 0.4: expected a gas fraction above phi_initial",
        ),
        (
            vec!["--checkpoint-every", "1e300"],
            "--checkpoint-every 1e300: expected a number of seconds in [0, 1e9]",
        ),
    ];
    for (extra, want) in cases {
        let mut a = run.to_vec();
        a.extend_from_slice(&extra);
        let o = wetfoam(&a, &s);
        assert_eq!(o.status.code(), Some(1), "{extra:?}: {}", text(&o));
        assert!(text(&o).contains(want), "{extra:?}: {}", text(&o));
        assert!(!s.join("v/runs.parquet").exists());
    }
    let others: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["fit", ".", "--phi-c", "2"],
            "--phi-c 2: expected a gas fraction in (0, 1)",
        ),
        (vec!["fit", ".", "--phi-c", "nan"], "--phi-c NaN"),
        (
            vec!["moduli", ".", "--run-id", "x", "--t-star", "-1"],
            "--t-star -1: expected a snapshot age",
        ),
        (
            vec!["moduli", ".", "--run-id", "x", "--t-star", "1", "--omega-to", "inf"],
            "expected finite 0 < --omega-from",
        ),
        (
            vec![
                "moduli",
                ".",
                "--run-id",
                "x",
                "--t-star",
                "1",
                "--n-omega",
                "100000000000",
            ],
            "--n-omega 100000000000: expected 1 to 100000",
        ),
        (
            vec!["bench", "--sizes", "100000000000"],
            "bench size 100000000000: expected 2 to 10000000",
        ),
        (
            vec!["bench", "--per-t-star", "300", "--warm-up=0"],
            "--warm-up 0: expected a finite t* > 0",
        ),
    ];
    for (a, want) in others {
        let o = wetfoam(&a, &s);
        assert_eq!(o.status.code(), Some(1), "{a:?}: {}", text(&o));
        assert!(text(&o).contains(want), "{a:?}: {}", text(&o));
    }
    // a slurm time of zero is named as such, not as the signal lead
    let m = s.join("m.toml");
    std::fs::write(&m, common::TINY_SWEEP).unwrap();
    let o = wetfoam(&["slurm", "m.toml", "--time", "0", "--out", "sl"], &s);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o).contains("invalid time \"0\": expected a time limit above zero"),
        "{}",
        text(&o)
    );
    // --set on a grid axis is refused, NaN or not
    let o = wetfoam(&["sweep", "m.toml", "--set", "model.kappa=nan", "--dry-run"], &s);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o).contains("`kappa` is a grid axis of this manifest"),
        "{}",
        text(&o)
    );
}

/// Input that would exhaust memory is refused before it is read whole, echoed input is
/// cut, and many overrides are parsed (line numbers by binary search: the parse is linear).
#[test]
fn huge_input_is_bounded() {
    let s = common::scratch("huge");
    // /dev/zero as a manifest, a reference, a preamble
    let o = wetfoam(&["plan", "/dev/zero"], &s);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).contains("larger than 16 MiB"), "{}", text(&o));
    let o = wetfoam(&["check", ".", "--against", "/dev/zero"], &s);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).contains("larger than 16 MiB"), "{}", text(&o));
    // a 10 MB sweep name is not echoed whole
    let big = format!(
        "schema_version = 1\n[sweep]\nname = \"{}\"\nseed = 1\n",
        "a".repeat(10_000_000)
    );
    std::fs::write(s.join("big.toml"), big).unwrap();
    let o = wetfoam(&["plan", "big.toml"], &s);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).len() < 2000, "{} bytes of message", text(&o).len());
    // 10⁵ overrides parse in near-linear time (a quadratic parse took minutes)
    let mut m = String::from(common::TINY_SWEEP);
    for _ in 0..100_000 {
        m.push_str("[[override]]\nwhere = { phi = 0.88 }\nset = { n_min = 41 }\n");
    }
    std::fs::write(s.join("many.toml"), m).unwrap();
    let o = wetfoam(&["plan", "many.toml"], &s);
    assert!(o.status.success(), "{}", text(&o));
}

/// One validator, four ways in: a flag of `run`, `--set`, a [model] key and an
/// `[[override]]` reach the same check, and each message names what the user wrote there
/// (the flag; the `--set` argument; the line of the key or of the override) and the range.
#[test]
fn every_way_of_setting_a_parameter_meets_the_same_check_and_names_it() {
    let s = common::scratch("one-validator");
    let cases = [
        ("eps_k", "-1", "expected a finite number > 0"),
        ("polydispersity", "2", "expected a number in [0, 1)"),
        ("tol", "0", "expected a finite number > 0"),
        ("t_end", "-3", "expected a finite number > 0"),
        ("removal_threshold", "5", "expected below the mean initial bubble"),
        ("phi", "0.3", "expected a gas fraction above phi_initial"),
    ];
    let base = "schema_version = 1\n[sweep]\nname = \"v\"\nseed = 1\n[model]\nn = 100\nn_min = 20\nt_end = 1.0\n[grid]\nkappa = [0, 0.1]\nreplicas = 1\n";
    for (key, bad, expected) in cases {
        let flag = format!("--{}", key.replace('_', "-"));
        let mut args = vec!["run", "--n", "100", "--n-min", "20"];
        if key != "t_end" {
            args.extend(["--t-end", "1"]);
        }
        args.extend([flag.as_str(), bad, "--out", "v"]);
        let r = wetfoam(&args, &s);
        assert_eq!(r.status.code(), Some(1), "{key}: {}", text(&r));
        let e = text(&r);
        assert!(e.contains(&format!("`{flag}` = {bad}: {expected}")), "run {flag}: {e}");

        let m = s.join(format!("{key}.toml"));
        std::fs::write(&m, base).unwrap();
        let set = format!("model.{key}={bad}");
        let r = wetfoam(
            &["sweep", m.to_str().unwrap(), "--set", &set, "--dry-run", "-o", "w"],
            &s,
        );
        let e = text(&r);
        assert_eq!(r.status.code(), Some(1), "{e}");
        assert!(
            e.contains(&format!(
                "{key}.toml: at kappa=0: parameter `{key}` = {bad}: {expected}"
            )) && e.contains(&format!("(from --set {set})")),
            "--set {set}: {e}"
        );

        // the key in [model], at line 9 of the file
        let text_model = base.replace("t_end = 1.0\n", &format!("t_end = 1.0\n{key} = {bad}\n"));
        let text_model = if key == "t_end" {
            base.replace("t_end = 1.0", &format!("t_end = {bad}"))
        } else {
            text_model
        };
        std::fs::write(&m, &text_model).unwrap();
        let line = text_model
            .lines()
            .position(|l| l.starts_with(&format!("{key} =")))
            .unwrap()
            + 1;
        let r = wetfoam(&["sweep", m.to_str().unwrap(), "--dry-run", "-o", "w"], &s);
        let e = text(&r);
        assert_eq!(r.status.code(), Some(1), "{e}");
        assert!(
            e.contains(&format!(
                "{key}.toml:{line}: at kappa=0: parameter `{key}` = {bad}: {expected}"
            )),
            "[model] {key}: {e}"
        );

        // the key from an override, at the override's line; the other point is untouched
        let text_override = format!("{base}\n[[override]]\nwhere = {{ kappa = 0.1 }}\nset = {{ {key} = {bad} }}\n");
        std::fs::write(&m, &text_override).unwrap();
        let line = text_override.lines().position(|l| l == "[[override]]").unwrap() + 1;
        let r = wetfoam(&["sweep", m.to_str().unwrap(), "--dry-run", "-o", "w"], &s);
        let e = text(&r);
        assert_eq!(r.status.code(), Some(1), "{e}");
        assert!(
            e.contains(&format!(
                "{key}.toml:{line}: at kappa=0.1: parameter `{key}` = {bad}: {expected}"
            )),
            "override {key}: {e}"
        );
        assert!(
            !s.join("v").join("runs").exists() && !s.join("w").exists(),
            "nothing is written"
        );
    }
}

/// `merge` after shards, onto a damaged record: the damaged replica is not merged (exit 3,
/// "not done"), the shard that owns it reruns it, and a second merge gives the tables of
/// the undamaged run.
#[test]
fn merge_onto_a_damaged_record_leaves_it_out_until_its_shard_reruns_it() {
    let s = common::scratch("merge-damaged");
    let m = s.join("m.toml");
    std::fs::write(&m, common::TINY_SWEEP).unwrap();
    let out = s.join("r");
    let whole = s.join("whole");
    common::sweep_ok(&m, &whole, &[]);
    for shard in ["0/2", "1/2"] {
        common::sweep_ok(&m, &out, &["--shard", shard]);
    }
    let ids = common::plan_ids(&m);
    let record = out.join(format!("runs/{}.parquet", ids[1]));
    std::fs::write(&record, b"PAR1 truncated").unwrap();
    let o = wetfoam(&["merge", m.to_str().unwrap(), "--out", out.to_str().unwrap()], &s);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert!(text(&o).contains(&format!("({} done)", ids.len() - 1)), "{}", text(&o));
    let rows = wetfoam::store::dataset::read_all(&out.join("runs.parquet")).unwrap();
    let merged = wetfoam::store::dataset::column_str(&rows, "run_id").unwrap();
    assert!(!merged.contains(&ids[1]), "the damaged record was merged");
    // both shards rerun: only the damaged replica's owner has work, and the tables come
    // out as those of the sweep that was never damaged
    for shard in ["0/2", "1/2"] {
        common::sweep_ok(&m, &out, &["--shard", shard]);
    }
    let o = wetfoam(&["merge", m.to_str().unwrap(), "--out", out.to_str().unwrap()], &s);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(common::runs_rows(&out), common::runs_rows(&whole));
}

/// Send `signal` (a `kill` name: TERM, HUP, …) to a child.
fn signal(child: &std::process::Child, signal: &str) {
    let ok = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill -{signal} failed");
}

/// Start wetfoam in `dir` with its output captured.
fn spawn(args: &[&str], dir: &Path) -> std::process::Child {
    Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// A sweep of `replicas` replicas long enough (minutes) to be stopped while it coarsens.
fn long_manifest(dir: &Path, replicas: usize) -> std::path::PathBuf {
    let m = dir.join("long.toml");
    let text = format!(
        "schema_version = 1\n[sweep]\nname = \"long\"\nseed = 5\n[model]\nn = 300\nt_end = 40.0\nn_min = 10\n\
         eps_k = 2e-6\ncompress_time = 20.0\n[grid]\nphi = [0.9]\nkappa = [0.1]\nreplicas = {replicas}\n\
         [output]\nn_log = 20\n"
    );
    std::fs::write(&m, text).unwrap();
    m
}

/// Wait (at most 60 s) for the first checkpoint in `out`/checkpoints; its path.
fn first_checkpoint(out: &Path) -> std::path::PathBuf {
    let t0 = std::time::Instant::now();
    loop {
        let found = std::fs::read_dir(out.join("checkpoints"))
            .into_iter()
            .flatten()
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .find(|p| p.extension().is_some_and(|x| x == "ckpt"));
        if let Some(p) = found {
            return p;
        }
        assert!(
            t0.elapsed().as_secs() < 60,
            "no checkpoint in {} after 60 s",
            out.display()
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// Wait (at most 30 s) until `path` exists.
fn wait_for(path: &Path) {
    let t0 = std::time::Instant::now();
    while !path.exists() {
        assert!(t0.elapsed().as_secs() < 30, "{} never appeared", path.display());
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// A preparation parameter that cannot be meant is refused before anything runs, naming
/// the key and its range, by `run` and by a sweep's `--set` alike (NV01, NV02, NV04: a
/// tiny `phi_initial` panicked in the cell list and killed the sweep; a compression of
/// 1e308 / 0.1 steps prepared for ever).
#[test]
fn preparation_parameters_that_cannot_be_meant_are_refused() {
    let s = common::scratch("prep-domains");
    let m = s.join("m.toml");
    std::fs::write(&m, common::TINY_SWEEP).unwrap();
    let cases = [
        ("phi_initial", "1e-308", "expected a gas fraction in [0.001, phi]"),
        ("phi_initial", "1e-10", "expected a gas fraction in [0.001, phi]"),
        ("compress_time", "1e308", "expected at most 1e8 steps of relax_dt"),
        ("relax_dt", "1e-12", "expected at most 1e8 steps of relax_dt"),
    ];
    for (key, bad, expected) in cases {
        let set = format!("{key}={bad}");
        let r = wetfoam(
            &[
                "run", "--n", "120", "--n-min", "10", "--t-end", "1", "--set", &set, "--out", "v",
            ],
            &s,
        );
        let e = text(&r);
        assert_eq!(r.status.code(), Some(1), "run --set {set}: {e}");
        assert!(e.contains(expected) && !e.contains("panicked"), "run --set {set}: {e}");
        let set = format!("model.{key}={bad}");
        let r = wetfoam(&["sweep", m.to_str().unwrap(), "--set", &set, "-o", "w"], &s);
        let e = text(&r);
        assert_eq!(r.status.code(), Some(1), "sweep --set {set}: {e}");
        assert!(
            e.contains(expected) && !e.contains("panicked"),
            "sweep --set {set}: {e}"
        );
        assert!(!s.join("v").join("runs").exists() && !s.join("w").join("runs").exists());
    }
    // the smallest accepted placement prepares (the cell grid stays bounded however dilute
    // the box) and runs
    let r = wetfoam(
        &[
            "run",
            "--n",
            "120",
            "--n-min",
            "10",
            "--kappa",
            "0",
            "--phi",
            "0.88",
            "--t-end",
            "0.5",
            "--set",
            "phi_initial=0.001",
            "--out",
            "dilute",
            "--quiet",
        ],
        &s,
    );
    assert_eq!(r.status.code(), Some(0), "{}", text(&r));
}

/// A preparation keeps the replica's promises: `wall_time_limit` covers it (the failure is
/// recorded, the sweep goes on), and a signal stops it at once with exit 75 (NV01, NV02:
/// a preparation of hours ran past the budget and ignored SIGTERM).
#[test]
fn a_long_preparation_honours_the_wall_time_limit_and_signals() {
    let s = common::scratch("prep-budget");
    // 1e7 compression steps of N = 300: minutes, far beyond the budget of 1 s
    let long = [
        "--n",
        "300",
        "--n-min",
        "10",
        "--t-end",
        "1",
        "--set",
        "compress_time=1e6",
    ];
    let t0 = std::time::Instant::now();
    let mut args = vec!["run"];
    args.extend(long);
    args.extend(["--wall-time-limit", "1", "--out", "budget", "--quiet"]);
    let r = wetfoam(&args, &s);
    let e = text(&r);
    assert!(
        t0.elapsed().as_secs_f64() < 30.0,
        "the budget of 1 s took {:?}: {e}",
        t0.elapsed()
    );
    assert_eq!(r.status.code(), Some(3), "{e}");
    assert!(
        e.contains("wall-time budget of 1 s exhausted while preparing the packing"),
        "{e}"
    );

    for sig in ["TERM", "HUP"] {
        let mut args = vec!["run"];
        args.extend(long);
        let out = format!("signal-{sig}");
        args.extend(["--out", out.as_str(), "--quiet"]);
        let child = spawn(&args, &s);
        std::thread::sleep(std::time::Duration::from_millis(700));
        let t0 = std::time::Instant::now();
        signal(&child, sig);
        let o = common::wait_output(child, std::time::Duration::from_secs(60));
        assert!(t0.elapsed().as_secs_f64() < 20.0, "SIG{sig} took {:?}", t0.elapsed());
        let said = text(&o);
        assert_eq!(o.status.code(), Some(75), "SIG{sig}: {said}");
        assert!(
            said.contains("stopped by a signal while preparing its packing"),
            "{said}"
        );
    }
}

/// SIGHUP (a closed terminal, a dropped ssh) is a stop like SIGTERM: the running replica
/// checkpoints, exit 75, and the same command resumes it (SG03: exit 129, work lost).
#[test]
fn sighup_checkpoints_like_sigterm() {
    let s = common::scratch("hup");
    let args = [
        "run",
        "--n",
        "200",
        "--n-min",
        "10",
        "--phi",
        "0.9",
        "--kappa",
        "0.1",
        "--eps-k",
        "2e-6",
        "--t-end",
        "40",
        "--set",
        "compress_time=20",
        "--checkpoint-every",
        "1",
        "--out",
        "h",
        "--quiet",
    ];
    let child = spawn(&args, &s);
    // the first periodic checkpoint: the replica is past its preparation
    let ckpt = first_checkpoint(&s.join("h"));
    let before = wetfoam::store::checkpoint::read_header(&ckpt).unwrap().t_star;
    std::thread::sleep(std::time::Duration::from_millis(300));
    signal(&child, "HUP");
    let o = common::wait_output(child, std::time::Duration::from_secs(60));
    let said = text(&o);
    assert_eq!(o.status.code(), Some(75), "{said}");
    assert!(said.contains("stopped by a signal at t*"), "{said}");
    let after = wetfoam::store::checkpoint::read_header(&ckpt).unwrap().t_star;
    assert!(
        after > before,
        "the checkpoint holds the state at the stop: t* {after} after {before}"
    );
}

/// Rewrite a Parquet file with another codec, rows and schema unchanged (as pyarrow's
/// `write_table`, snappy by default, or pandas do).
fn recompress(path: &Path, codec: parquet::basic::Compression) {
    use parquet::arrow::ArrowWriter;
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let file = std::fs::File::open(path).unwrap();
    let reader = ParquetRecordBatchReaderBuilder::try_new(file).unwrap().build().unwrap();
    let batches: Vec<_> = reader.map(|b| b.unwrap()).collect();
    let props = parquet::file::properties::WriterProperties::builder()
        .set_compression(codec)
        .build();
    let out = std::fs::File::create(path).unwrap();
    let mut w = ArrowWriter::try_new(out, batches[0].schema(), Some(props)).unwrap();
    for b in &batches {
        w.write(b).unwrap();
    }
    w.close().unwrap();
}

/// A results directory whose files another tool rewrote with a standard Parquet codec
/// (snappy, gzip, LZ4, brotli) reads as before: every replica complete, the same fits
/// (UC01, UC04: "Disabled feature at compile time: snap", the record called corrupt and
/// rerun, fit and report broken by a pyarrow round trip of runs.parquet).
#[test]
fn files_rewritten_with_any_standard_codec_are_read() {
    use parquet::basic::{BrotliLevel, Compression, GzipLevel};
    let s = common::scratch("codecs");
    let (m, out) = tiny(&s);
    let ids = common::plan_ids(&m);
    let fit = |s: &Path| {
        let o = wetfoam(&["fit", "r", "--quiet"], s);
        assert!(o.status.success(), "{}", text(&o));
        common::batch_rows(&wetfoam::store::dataset::read_all(&out.join("fits.parquet")).unwrap())
    };
    let before = fit(&s);
    recompress(&out.join("runs.parquet"), Compression::SNAPPY);
    recompress(&out.join(format!("runs/{}.parquet", ids[0])), Compression::SNAPPY);
    recompress(
        &out.join(format!("timeseries/{}.parquet", ids[1])),
        Compression::GZIP(GzipLevel::default()),
    );
    recompress(
        &out.join(format!("timeseries/{}.parquet", ids[2])),
        Compression::LZ4_RAW,
    );
    recompress(
        &out.join(format!("distributions/{}.parquet", ids[3])),
        Compression::BROTLI(BrotliLevel::default()),
    );
    let st = wetfoam(&["status", out.to_str().unwrap()], &s);
    assert!(st.status.success(), "{}", text(&st));
    // done, failed, missing, corrupt
    let total: Vec<String> = text(&st)
        .lines()
        .find(|l| l.trim_end().ends_with("total"))
        .unwrap_or_default()
        .split_whitespace()
        .map(str::to_string)
        .collect();
    assert_eq!(total, ["8", "0", "0", "0", "total"], "{}", text(&st));
    assert_eq!(fit(&s), before, "the fits of the rewritten directory differ");
    let o = wetfoam(&["report", "r"], &s);
    assert!(o.status.success(), "{}", text(&o));
    // and a sweep finds nothing to rerun
    let o = common::sweep_output(&m, &out, &[]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("8 already complete, 0 run"), "{}", text(&o));
}

/// A lock file removed while a replica runs stops the sweep within moments, not only when
/// the next replica would start: the running replica checkpoints and the sweep ends saying
/// why, so that a second sweep that took a new lock never writes beside it (P64: both ran
/// the same replicas for 90 s and the first ended with exit 0).
#[test]
fn a_removed_lock_stops_the_running_replicas() {
    let s = common::scratch("lock-watch");
    let m = long_manifest(&s, 1);
    let out = s.join("w");
    let child = spawn(
        &[
            "sweep",
            m.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--checkpoint-every",
            "1",
        ],
        &s,
    );
    let lock = out.join(".wetfoam.lock");
    // the first periodic checkpoint: the replica is past its preparation
    first_checkpoint(&out);
    std::fs::remove_file(&lock).unwrap();
    let removed = std::time::Instant::now();
    let o = common::wait_output(child, std::time::Duration::from_secs(60));
    let said = text(&o);
    assert!(
        removed.elapsed().as_secs_f64() < 15.0,
        "the sweep went on {:?} after its lock was removed: {said}",
        removed.elapsed()
    );
    assert!(!o.status.success(), "{said}");
    assert!(said.contains("was removed or replaced"), "{said}");
    let ckpts = std::fs::read_dir(out.join("checkpoints"))
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().extension().is_some_and(|x| x == "ckpt"))
        .count();
    assert_eq!(ckpts, 1, "the running replica checkpointed: {said}");
}

/// The same shard twice at once (a requeue race, a task started by hand): the second is
/// refused, naming the holder, and the first runs on untouched (CC10: no lock, one died
/// with "No such file or directory" while both wrote the same temporaries).
#[test]
fn the_same_shard_twice_is_refused() {
    let s = common::scratch("shard-twice");
    let m = long_manifest(&s, 2);
    let out = s.join("w");
    let args = [
        "sweep",
        m.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--shard",
        "0/2",
        "--quiet",
    ];
    let first = spawn(&args, &s);
    let lock = out.join(".wetfoam.shard-0-of-2.lock");
    wait_for(&lock);
    std::thread::sleep(std::time::Duration::from_millis(500));
    let second = wetfoam(&args, &s);
    let said = text(&second);
    assert_eq!(second.status.code(), Some(1), "{said}");
    assert!(
        said.contains("is locked by pid") && said.contains(".wetfoam.shard-0-of-2.lock"),
        "{said}"
    );
    // the first was not disturbed: it stops on SIGTERM with its checkpoint
    signal(&first, "TERM");
    let o = common::wait_output(first, std::time::Duration::from_secs(60));
    let said = text(&o);
    assert_eq!(o.status.code(), Some(75), "{said}");
    assert!(!lock.exists(), "the shard's lock is removed when it ends");
    // a stray shard lock (a shard killed with -9) is not a foreign file
    std::fs::write(&lock, "1 nowhere\n").unwrap();
    let st = wetfoam(&["status", out.to_str().unwrap()], &s);
    assert!(!text(&st).contains("does not write"), "{}", text(&st));
}

/// `fit`'s readable table prints "–" for a null number, never NaN, and names each grid
/// point with every axis (#42: NaN in the table; two rows of a scan looked alike).
#[test]
fn the_fit_table_prints_no_nan_and_names_every_axis() {
    let s = common::scratch("fit-table");
    let (_m, _out) = tiny(&s);
    let o = wetfoam(&["fit", "r"], &s);
    let said = text(&o);
    assert!(o.status.success(), "{said}");
    assert!(!said.contains("NaN") && !said.contains("inf"), "{said}");
    for point in ["kappa=0 phi=0.88", "kappa=0.2 phi=0.9"] {
        assert!(said.contains(point), "{point}: {said}");
    }
}

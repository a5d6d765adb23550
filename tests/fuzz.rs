//! Fuzzing with a fixed budget: mutated manifests, `--set` values, Parquet parts and
//! checkpoints go through the readers, which must answer Ok or Err and never panic; the
//! binary on mutated manifests must exit 0, 1 or 3. The mutations come from a seeded
//! ChaCha stream, so a failure is reproducible (its iteration is in the message); set
//! WETFOAM_FUZZ_ITERATIONS for a longer run.

mod common;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use wetfoam::sweep::{expand, manifest, sets};

fn iterations(default: usize) -> usize {
    std::env::var("WETFOAM_FUZZ_ITERATIONS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Values that have broken parsers before: non-finite, huge, tiny, negative, mistyped.
const NASTY: [&str; 16] = [
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "1e308",
    "1e-300",
    "18446744073709551616",
    "-9223372036854775809",
    "\"x\"",
    "[]",
    "{}",
    "[1e400]",
    "true",
    "0.4",
    "{ from = 0, to = 1, step = 1e-9 }",
];

const NASTY_BYTES: &[u8] = b"0-[]{}=\".\ne9,#'\\ ";

fn mutate_text(rng: &mut ChaCha8Rng, src: &str) -> String {
    let mut lines: Vec<String> = src.lines().map(String::from).collect();
    for _ in 0..rng.random_range(1..=4) {
        if lines.is_empty() {
            break;
        }
        let k = rng.random_range(0..lines.len());
        match rng.random_range(0..5) {
            0 => {
                lines.remove(k);
            }
            1 => {
                let l = lines[k].clone();
                lines.insert(k, l);
            }
            2 => {
                // a value replaced
                if let Some((key, _)) = lines[k].split_once('=') {
                    lines[k] = format!("{key}= {}", NASTY[rng.random_range(0..NASTY.len())]);
                }
            }
            _ => {
                let mut b = lines[k].clone().into_bytes();
                if !b.is_empty() {
                    let i = rng.random_range(0..b.len());
                    b[i] = NASTY_BYTES[rng.random_range(0..NASTY_BYTES.len())];
                }
                lines[k] = String::from_utf8_lossy(&b).into_owned();
            }
        }
    }
    lines.join("\n")
}

fn corpus() -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = vec![];
    for dir in ["sweeps", "tests/manifests/bad"] {
        let mut files: Vec<_> = std::fs::read_dir(root.join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        files.sort();
        out.extend(files.iter().map(|p| std::fs::read_to_string(p).unwrap()));
    }
    out
}

/// Parse (and, for plans of modest size, expand) without panicking.
fn parse_and_expand(text: &str) -> Result<(), String> {
    let m = manifest::parse("fuzz.toml", text).map_err(|e| e.to_string())?;
    let size: f64 = m.axes.iter().map(|(_, v)| v.len() as f64).product::<f64>() * m.replicas as f64;
    if size <= 10_000.0 {
        expand::expand(&m).map_err(|e| e.to_string())?;
    }
    Ok(())
}

#[test]
fn mutated_manifests_and_sets_never_panic() {
    let corpus = corpus();
    let mut rng = ChaCha8Rng::seed_from_u64(2026);
    let keys = [
        "model.n",
        "model.phi",
        "model.kappa",
        "model.t_end",
        "model.eps_k",
        "grid.phi",
        "grid.replicas",
        "output.t_first",
        "output.snapshot_times",
        "sweep.seed",
        "sweep.name",
        "mechanics.ages",
        "model",
        "x.y.z",
    ];
    let (mut accepted, mut refused) = (0, 0);
    for i in 0..iterations(4000) {
        let src = &corpus[rng.random_range(0..corpus.len())];
        let text = mutate_text(&mut rng, src);
        let r = catch_unwind(AssertUnwindSafe(|| parse_and_expand(&text)));
        match r {
            Ok(Ok(())) => accepted += 1,
            Ok(Err(_)) => refused += 1,
            Err(_) => panic!("iteration {i}: the parser panicked on\n{text}"),
        }
        let set = format!(
            "{}={}",
            keys[rng.random_range(0..keys.len())],
            NASTY[rng.random_range(0..NASTY.len())]
        );
        let r = catch_unwind(AssertUnwindSafe(|| {
            sets::apply_sets("fuzz.toml", src, std::slice::from_ref(&set))
                .map_err(|e| e.to_string())
                .and_then(|t| parse_and_expand(&t))
        }));
        assert!(r.is_ok(), "iteration {i}: --set {set} panicked");
    }
    // the mutations reach both sides of the validation, not only the TOML syntax check
    assert!(
        accepted > 100 && refused > 100,
        "{accepted} accepted, {refused} refused"
    );
}

#[test]
fn the_binary_on_mutated_manifests_exits_0_1_or_3() {
    let corpus = corpus();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let s = common::scratch("fuzz-bin");
    for i in 0..iterations(60) {
        let pick = rng.random_range(0..corpus.len());
        let text = mutate_text(&mut rng, &corpus[pick]);
        let m = s.join("m.toml");
        std::fs::write(&m, &text).unwrap();
        let out = s.join("out");
        let plan = vec!["plan".as_ref(), m.as_os_str()];
        let dry = vec![
            "sweep".as_ref(),
            "--dry-run".as_ref(),
            m.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
        ];
        for args in [plan, dry] {
            let o = std::process::Command::new(env!("CARGO_BIN_EXE_wetfoam"))
                .args(&args)
                .output()
                .unwrap();
            let code = o.status.code();
            assert!(
                matches!(code, Some(0 | 1 | 3)),
                "iteration {i}: {args:?} exited {code:?}\n{text}\n{}",
                String::from_utf8_lossy(&o.stderr)
            );
        }
    }
}

#[test]
fn damaged_parts_and_checkpoints_never_panic_their_readers() {
    use wetfoam::store::{checkpoint, dataset};
    let s = common::scratch("fuzz-parts");
    let m = s.join("m.toml");
    std::fs::write(&m, common::TINY_SWEEP).unwrap();
    let out = s.join("r");
    common::sweep_ok(&m, &out, &[]);
    let ids = common::plan_ids(&m);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let ds = dataset::Dataset::open(&out);
    let tables = ["runs", "timeseries", "distributions", "histograms", "snapshots"];
    let originals: Vec<(std::path::PathBuf, Vec<u8>)> = tables
        .iter()
        .map(|t| {
            let p = ds.part(t, &ids[0]);
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect();
    for i in 0..iterations(600) {
        let (p, orig) = &originals[rng.random_range(0..originals.len())];
        let mut b = orig.clone();
        match rng.random_range(0..3) {
            0 => b.truncate(rng.random_range(0..b.len())),
            _ => {
                for _ in 0..rng.random_range(1..=8) {
                    let k = rng.random_range(0..b.len());
                    b[k] = rng.random();
                }
            }
        }
        std::fs::write(p, &b).unwrap();
        let r = catch_unwind(AssertUnwindSafe(|| {
            let _ = dataset::read_all(p);
            ds.state(&ids[0])
        }));
        assert!(r.is_ok(), "iteration {i}: reading a damaged {} panicked", p.display());
        std::fs::write(p, orig).unwrap();
    }
    // a packing checkpoint, damaged inside its content with the checksum made to match, so
    // that the deserializer itself sees the damage
    let prep = std::fs::read_dir(out.join("preparations"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "prep"))
        .expect("a prepared packing");
    let orig = std::fs::read(&prep).unwrap();
    type Prepared = (wetfoam::engine::foam::Foam, wetfoam::engine::prepare::Preparation);
    assert!(checkpoint::read::<Prepared>(&prep).is_ok());
    let damaged = s.join("damaged.prep");
    let mut decoded = 0;
    for i in 0..iterations(600) {
        let mut b = orig.clone();
        let body = 24..b.len() - 32;
        for _ in 0..rng.random_range(1..=4) {
            let k = rng.random_range(body.clone());
            b[k] = rng.random();
        }
        if rng.random_range(0..4) == 0 {
            // or a length that announces anything
            let k = rng.random_range(16..24);
            b[k] = rng.random();
        }
        let n = b.len() - 32;
        let h = *blake3::hash(&b[..n]).as_bytes();
        b[n..].copy_from_slice(&h);
        std::fs::write(&damaged, &b).unwrap();
        let r = catch_unwind(AssertUnwindSafe(|| {
            let _ = checkpoint::read_header(&damaged);
            checkpoint::read::<Prepared>(&damaged).map(|_| ())
        }));
        match r {
            Ok(Ok(())) => decoded += 1,
            Ok(Err(_)) => {}
            Err(_) => panic!("iteration {i}: reading a damaged checkpoint panicked"),
        }
    }
    // the checksum was made to match, so some damaged states decode: the deserializer ran
    assert!(decoded > 0);
}

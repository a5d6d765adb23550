//! One grid point, one group: a sweep whose points differ in an axis other than φ and κ (the
//! dynamics mode, ε_K, N) is fitted point by point, never pooled, and the report tells the
//! points' curves apart by that axis.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;
use wetfoam::store::dataset::{column_f64, column_str, read_all};

mod common;

/// Run a two-point sweep along `axis` (2 replicas each), fit it and draw its report.
fn sweep_fit_report(name: &str, axis: &str) -> (common::Scratch, std::path::PathBuf) {
    let d = common::scratch(name);
    let m = d.join("m.toml");
    std::fs::write(
        &m,
        format!(
            "schema_version = 1\n[sweep]\nname = \"{name}\"\nseed = 5\n[model]\nn = 150\nt_end = 1.0\nn_min = 30\neps_k = 4e-3\ncompress_time = 20.0\nkappa = 0.3\n[grid]\nphi = [0.9]\n{axis}\nreplicas = 2\n"
        ),
    )
    .unwrap();
    let out = d.join("out");
    common::sweep_ok(&m, &out, &[]);
    for cmd in [&["fit", "--quiet"][..], &["report"]] {
        let o = Command::new(env!("CARGO_BIN_EXE_wetfoam"))
            .args(cmd)
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{cmd:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
    (d, out)
}

/// point_id → replicas in the runs table.
fn runs_points(out: &Path) -> BTreeMap<String, usize> {
    let b = read_all(&out.join("runs.parquet")).unwrap();
    let mut m = BTreeMap::new();
    for p in column_str(&b, "point_id").unwrap() {
        *m.entry(p).or_insert(0) += 1;
    }
    m
}

/// point_id → (n_replicas, phi, n, eps_k) of the grid-point rows of `quantity`.
fn point_rows(out: &Path, quantity: &str) -> BTreeMap<String, (f64, f64, f64, f64)> {
    let b = read_all(&out.join("fits.parquet")).unwrap();
    let (q, id, point) = (
        column_str(&b, "quantity").unwrap(),
        column_str(&b, "run_id").unwrap(),
        column_str(&b, "point_id").unwrap(),
    );
    let [reps, phi, n, eps] = ["n_replicas", "phi", "n", "eps_k"].map(|c| column_f64(&b, c).unwrap());
    let mut m = BTreeMap::new();
    for i in (0..q.len()).filter(|&i| q[i] == quantity && id[i].is_empty()) {
        let old = m.insert(point[i].clone(), (reps[i], phi[i], n[i], eps[i]));
        assert!(old.is_none(), "two {quantity} rows for point {}", point[i]);
    }
    m
}

fn assert_two_points(out: &Path, labels: [&str; 2], shown: [&str; 2]) {
    let runs = runs_points(out);
    let want: BTreeMap<String, usize> = labels.iter().map(|l| (l.to_string(), 2)).collect();
    assert_eq!(runs, want, "runs.point_id");
    for q in ["tau_c", "z_cross", "jamming"] {
        let rows = point_rows(out, q);
        assert_eq!(
            rows.keys().cloned().collect::<Vec<_>>(),
            want.keys().cloned().collect::<Vec<_>>(),
            "{q}: one row per grid point"
        );
        for (p, (reps, phi, _, _)) in &rows {
            assert_eq!(*reps, 2.0, "{q} at {p}: the point's own two replicas, not four");
            assert_eq!(*phi, 0.9);
        }
    }
    let md = std::fs::read_to_string(out.join("report/summary.md")).unwrap();
    let html = std::fs::read_to_string(out.join("report/index.html")).unwrap();
    for (l, s) in labels.iter().zip(shown) {
        assert!(md.contains(&format!("- {l} (")), "summary.md lists point {l}:\n{md}");
        assert!(html.contains(s), "a curve of the report is labelled {s}");
    }
}

#[test]
fn a_dynamics_axis_gives_two_points() {
    let (_d, out) = sweep_fit_report("points-dynamics", "dynamics = [\"overdamped\", \"quasistatic\"]");
    assert_two_points(
        &out,
        ["dynamics=overdamped phi=0.9", "dynamics=quasistatic phi=0.9"],
        ["dynamics = overdamped φ = 0.9", "dynamics = quasistatic φ = 0.9"],
    );
}

#[test]
fn an_eps_k_axis_gives_two_points() {
    let (_d, out) = sweep_fit_report("points-epsk", "eps_k = [4e-3, 2e-3]");
    assert_two_points(
        &out,
        ["eps_k=0.002 phi=0.9", "eps_k=0.004 phi=0.9"],
        ["ε_K = 0.002 φ = 0.9", "ε_K = 0.004 φ = 0.9"],
    );
    let eps: Vec<f64> = point_rows(&out, "tau_c").values().map(|r| r.3).collect();
    assert_eq!(eps, [0.002, 0.004], "each point's row carries its own ε_K");
}

#[test]
fn an_n_axis_gives_two_points() {
    let (_d, out) = sweep_fit_report("points-n", "n = [120, 150]");
    assert_two_points(
        &out,
        ["n=120 phi=0.9", "n=150 phi=0.9"],
        ["N = 120 φ = 0.9", "N = 150 φ = 0.9"],
    );
}

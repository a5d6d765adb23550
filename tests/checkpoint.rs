//! Checkpoint/restart inside a replica: a run suspended at seeded random steps, written to a
//! checkpoint file, read back and resumed (possibly many times) ends bit-identical to the
//! uninterrupted run; damaged checkpoint files are refused.

mod common;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;
use wetfoam::engine::observe::Schedule;
use wetfoam::engine::params::{DynamicsMode, Integrator, MeanField, ModelParams};
use wetfoam::engine::run::{Coarsening, Control, Outcome, RunOutput, run, run_resumable};
use wetfoam::store::checkpoint::{self, CheckpointError, Header};

fn params(kappa: f64, form: MeanField, films: bool) -> ModelParams {
    ModelParams {
        n: 150,
        phi: 0.9,
        kappa,
        mean_field: form,
        films,
        t_end: 6.0,
        n_min: 30,
        eps_k: 4e-3,
        compress_time: 20.0,
        seed: 11,
        ..ModelParams::default()
    }
}

fn schedule() -> Schedule {
    Schedule {
        n_log: 15,
        distribution_times: vec![0.0, 1.5],
        snapshot_times: vec![0.5, 3.0],
        ..Schedule::default()
    }
}

/// A checkpoint path in a fresh scratch directory (kept alive by the first value).
fn tmp(name: &str) -> (common::Scratch, PathBuf) {
    let d = common::scratch(&format!("ckpt-{name}"));
    let p = d.join("state.ckpt");
    (d, p)
}

fn header() -> Header {
    Header {
        run_id: "test".into(),
        program: "test".into(),
        spec_hash: "h".into(),
        t_star: 0.0,
        bubbles: 0,
        written_unix: 0,
    }
}

/// The bits of an output: Debug prints every f64 in its shortest round-trip form.
fn bits(o: &RunOutput) -> String {
    format!("{o:?}")
}

/// Run to the end, suspending after a random number of steps (uniform in 1..=max_gap) each
/// time and resuming from the checkpoint file. Returns the output and the suspension count.
fn interrupted(p: &ModelParams, seed: u64, max_gap: u32, path: &std::path::Path) -> (RunOutput, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut resume: Option<Coarsening> = None;
    let mut suspensions = 0;
    loop {
        let gap = rng.random_range(1..=max_gap);
        let mut calls = 0;
        let mut hook = |_: &Coarsening| {
            calls += 1;
            if calls >= gap {
                Control::Suspend
            } else {
                Control::Continue
            }
        };
        match run_resumable(p, &schedule(), resume.take(), &mut |_| {}, &mut hook, &|| false) {
            Outcome::Finished(out) => return (*out, suspensions),
            Outcome::Suspended(state) => {
                suspensions += 1;
                checkpoint::write(path, &header(), &*state).unwrap();
                drop(state);
                let (h, back) = checkpoint::read::<Coarsening>(path).unwrap();
                assert_eq!(h, header());
                resume = Some(back);
            }
            Outcome::Interrupted => unreachable!("nothing asks the preparation to stop"),
        }
    }
}

#[test]
fn resumed_runs_are_bit_identical_to_uninterrupted_ones() {
    let cases = [
        ("films only", params(0.0, MeanField::Harmonic, true)),
        ("harmonic", params(0.1, MeanField::Harmonic, true)),
        ("free perimeter", params(0.1, MeanField::FreePerimeter, true)),
        ("continuous only", params(0.3, MeanField::Harmonic, false)),
        (
            "chebyshev",
            ModelParams {
                integrator: Integrator::Rkc,
                ..params(0.1, MeanField::Harmonic, true)
            },
        ),
        (
            "quasistatic",
            ModelParams {
                dynamics: DynamicsMode::Quasistatic,
                t_end: 3.0,
                ..params(0.1, MeanField::Harmonic, true)
            },
        ),
    ];
    for (name, p) in cases {
        let reference = run(&p, &schedule(), &mut |_| {});
        assert!(reference.end.error().is_none(), "{name}: {:?}", reference.end);
        assert!(reference.removed > 0, "{name}: the run must exercise removals");
        let steps = reference.steps.accepted;
        assert!(steps > 200, "{name}: too short a run to test ({steps} steps)");
        let (_dir, path) = tmp(&name.replace(' ', "-"));
        // many short gaps (some at every step), then a few long ones
        for (seed, max_gap) in [(1, 5), (2, (steps / 10) as u32), (3, (steps / 2) as u32)] {
            let (out, suspensions) = interrupted(&p, seed, max_gap, &path);
            assert!(suspensions >= 1, "{name}: never suspended");
            assert!(
                bits(&out) == bits(&reference),
                "{name}: resumed run (seed {seed}, {suspensions} suspensions) differs from the uninterrupted one"
            );
        }
    }
}

#[test]
fn damaged_checkpoints_are_refused() {
    let p = params(0.1, MeanField::Harmonic, true);
    let (_dir, path) = tmp("damaged");
    let Outcome::Suspended(state) =
        run_resumable(&p, &schedule(), None, &mut |_| {}, &mut |_| Control::Suspend, &|| false)
    else {
        panic!("the hook suspends at the first step")
    };
    checkpoint::write(&path, &header(), &*state).unwrap();
    let good = std::fs::read(&path).unwrap();
    assert!(checkpoint::read::<Coarsening>(&path).is_ok());
    assert_eq!(checkpoint::read_header(&path).unwrap(), header());
    let damaged = |bytes: &[u8]| {
        std::fs::write(&path, bytes).unwrap();
        checkpoint::read::<Coarsening>(&path).map(|_| ()).unwrap_err()
    };
    // truncated at several places, the last byte included
    for cut in [0, 5, 30, good.len() / 2, good.len() - 1] {
        let e = damaged(&good[..cut]);
        assert!(matches!(e, CheckpointError::Corrupt { .. }), "cut {cut}: {e}");
    }
    // one flipped bit anywhere in the content
    for at in [30, good.len() / 3, good.len() - 40] {
        let mut b = good.clone();
        b[at] ^= 0x10;
        let e = damaged(&b);
        assert!(e.to_string().contains("checksum mismatch"), "{e}");
    }
    // another format
    let mut b = good.clone();
    b[12] = 99;
    assert!(matches!(damaged(&b), CheckpointError::Format { found: 99, .. }));
    // no temporary file is left behind by a successful write
    assert!(!path.with_extension("ckpt.wetfoam.tmp").exists());
}

//! Gas exchange (docs/model.md, "Gas exchange", "Vanishing bubbles", "Limits the tests hold") against conservation laws and closed forms.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use wetfoam::engine::chord::chord;
use wetfoam::engine::dynamics::Dynamics;
use wetfoam::engine::foam::Foam;
use wetfoam::engine::observe::Schedule;
use wetfoam::engine::params::{MeanField, ModelParams};
use wetfoam::engine::partition::NeighbourList;
use wetfoam::engine::prepare::{draw_radii, random_foam};
use wetfoam::engine::run::{End, coarsen};
use wetfoam::engine::space::PeriodicBox;

fn rates(p: &ModelParams, foam: &Foam) -> Vec<f64> {
    let dy = Dynamics::from_params(p);
    let mut list = NeighbourList::new(p.skin_length());
    list.build(&foam.pos, &foam.radius, &foam.bx).unwrap();
    let n = foam.len();
    let (mut v, mut dv, mut sc) = (vec![[0.0; 2]; n], vec![0.0; n], Default::default());
    dy.rates(&foam.pos, &foam.radius, &foam.bx, &list, &mut v, &mut dv, &mut sc);
    dv
}

#[test]
fn conserving_forms_conserve_to_round_off_on_random_configurations() {
    for form in [MeanField::Harmonic, MeanField::FreePerimeter] {
        for seed in 0..5 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let r = draw_radii(&mut rng, 800, 0.006, 0.3);
            let phi = rng.random_range(0.8..0.95);
            let foam = random_foam(&mut rng, r, phi);
            let p = ModelParams {
                kappa: rng.random_range(0.05..1.0),
                mean_field: form,
                ..ModelParams::default()
            };
            let dv = rates(&p, &foam);
            let sum: f64 = dv.iter().sum();
            let abs: f64 = dv.iter().map(|x| x.abs()).sum();
            assert!(abs > 0.0);
            assert!(
                sum.abs() <= 1e-13 * abs,
                "{form:?} seed {seed}: |Σ dV/dt| / Σ|dV/dt| = {:e}",
                sum.abs() / abs
            );
        }
    }
}

#[test]
fn arithmetic_reference_loses_gas() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let r = draw_radii(&mut rng, 800, 0.006, 0.21);
    let foam = random_foam(&mut rng, r, 0.9);
    let p = ModelParams {
        kappa: 0.5,
        mean_field: MeanField::Arithmetic,
        films: false,
        ..ModelParams::default()
    };
    let dv = rates(&p, &foam);
    let sum: f64 = dv.iter().sum();
    // Σ (1/⟨R⟩ − 1/R_i) = N (1/⟨R⟩ − ⟨1/R⟩) < 0 (Jensen), times c = 2π R̄ κ (1−φ) K
    let n = foam.len() as f64;
    let mean_r = foam.radius.iter().sum::<f64>() / n;
    let mean_inv = foam.radius.iter().map(|r| 1.0 / r).sum::<f64>() / n;
    let c = 2.0 * PI * p.mean_radius * p.kappa * (1.0 - foam.phi()) * p.k_gas();
    let expect = c * n * (1.0 / mean_r - mean_inv);
    assert!(sum < 0.0);
    assert!(((sum - expect) / expect).abs() < 1e-10, "{sum:e} vs {expect:e}");
}

fn small_params(form: MeanField) -> ModelParams {
    ModelParams {
        n: 300,
        phi: 0.9,
        kappa: 0.3,
        t_end: 40.0,
        n_min: 60,
        eps_k: 4e-3,
        mean_field: form,
        compress_time: 20.0,
        relax: wetfoam::engine::params::Relax::Fire,
        ..ModelParams::default()
    }
}

#[test]
fn total_volume_is_conserved_over_a_run_with_removals() {
    for form in [MeanField::Harmonic, MeanField::FreePerimeter] {
        let p = small_params(form);
        let (foam, _) = wetfoam::engine::prepare::prepare(&p).unwrap();
        let v0 = foam.total_volume();
        let out = coarsen(&p, foam, &Schedule::default(), &mut |_| {});
        assert!(out.end.error().is_none(), "{:?}", out.end);
        assert!(
            out.removed > 50,
            "the run must exercise removals, removed {}",
            out.removed
        );
        for s in &out.samples {
            assert!(
                s.volume_drift.abs() < 1e-12,
                "{form:?} t*={} drift {:e}",
                s.t_star,
                s.volume_drift
            );
            // the reported drift is the independently recomputed one
            assert_eq!(s.volume_drift, (s.total_volume - v0) / v0);
        }
    }
}

#[test]
fn arithmetic_drift_is_reported() {
    let p = small_params(MeanField::Arithmetic);
    let (foam, _) = wetfoam::engine::prepare::prepare(&p).unwrap();
    let out = coarsen(&p, foam, &Schedule::default(), &mut |_| {});
    let last = out.samples.last().unwrap();
    assert!(
        last.volume_drift < -1e-4,
        "arithmetic R_c should lose gas, drift {:e}",
        last.volume_drift
    );
}

#[test]
fn two_bubbles_small_shrinks_into_large_at_the_film_rate() {
    let (r1, r2) = (0.004, 0.008);
    // centre of the small bubble inside the large one, so that the contact survives as the
    // small one shrinks with positions frozen
    let d = 0.9 * r2;
    let bx = PeriodicBox::square(0.1);
    let foam = Foam::new(bx, vec![[0.05, 0.05], [0.05 + d, 0.05]], vec![r1, r2]);
    let p = ModelParams {
        n: 2,
        kappa: 0.0,
        frozen_positions: true,
        n_min: 2,
        t_end: 1e4,
        eps_k: 1.0,
        ..ModelParams::default()
    };
    let dv = rates(&p, &foam);
    let k = p.k_gas();
    let a = chord(d, r1, r2);
    let expect = k * a * (1.0 / r2 - 1.0 / r1);
    assert!(expect < 0.0);
    assert!(((dv[0] - expect) / expect).abs() < 1e-14, "{} vs {expect}", dv[0]);
    assert_eq!(dv[1], -dv[0]);
    let v0 = foam.total_volume();
    let sched = Schedule {
        n_log: 10,
        t_first: 1.0,
        ..Schedule::default()
    };
    let out = coarsen(&p, foam, &sched, &mut |_| {});
    assert_eq!(out.end, End::NMin, "{:?}", out.end);
    assert_eq!(out.removed, 1);
    let last = out.samples.last().unwrap();
    assert_eq!(last.n, 1);
    // the survivor is the large bubble and holds all the gas
    assert_eq!(out.snapshots.last().unwrap().id, vec![1]);
    assert!(((last.total_volume - v0) / v0).abs() < 1e-14);
    assert!((PI * last.max_r * last.max_r - v0).abs() < 1e-14 * v0);
}

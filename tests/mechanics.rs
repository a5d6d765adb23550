//! Mechanics of docs/model.md, "Repulsion", against independent references: finite differences of the
//! energy, Newton's third law, monotone relaxation, FIRE convergence.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use wetfoam::engine::energy::forces;
use wetfoam::engine::foam::Foam;
use wetfoam::engine::minimize::{Fire, Relaxation, overdamped_step};
use wetfoam::engine::partition::NeighbourList;
use wetfoam::engine::prepare::{compress, draw_radii, random_foam};
use wetfoam::engine::simd::Exec;

fn packing(n: usize, phi: f64, seed: u64) -> Foam {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let r = draw_radii(&mut rng, n, 0.006, 0.21);
    random_foam(&mut rng, r, phi)
}

fn energy(foam: &Foam, list: &NeighbourList, f0: f64) -> f64 {
    let mut f = vec![[0.0; 2]; foam.len()];
    forces::<true>(&foam.pos, &foam.radius, &foam.bx, &list.pairs, f0, &mut f).energy
}

#[test]
fn forces_are_minus_the_energy_gradient() {
    let f0 = 0.006;
    let foam = packing(300, 0.9, 1);
    let mut list = NeighbourList::new(0.3 * 0.006);
    list.build(&foam.pos, &foam.radius, &foam.bx).unwrap();
    let mut f = vec![[0.0; 2]; foam.len()];
    forces::<false>(&foam.pos, &foam.radius, &foam.bx, &list.pairs, f0, &mut f);
    let h = 1e-9;
    let mut worst = 0.0f64;
    let scale = f.iter().map(|x| x[0].abs().max(x[1].abs())).fold(0.0, f64::max);
    for i in (0..foam.len()).step_by(7) {
        for (c, fc) in f[i].iter().enumerate() {
            let mut a = foam.clone();
            a.pos[i][c] += h;
            let mut b = foam.clone();
            b.pos[i][c] -= h;
            let g = (energy(&a, &list, f0) - energy(&b, &list, f0)) / (2.0 * h);
            worst = worst.max((fc + g).abs());
        }
    }
    assert!(
        worst < 1e-5 * scale,
        "max |F + ∂U/∂r| = {worst:e}, force scale {scale:e}"
    );
}

#[test]
fn forces_sum_to_zero() {
    let foam = packing(1000, 0.9, 2);
    let mut list = NeighbourList::new(0.3 * 0.006);
    list.build(&foam.pos, &foam.radius, &foam.bx).unwrap();
    let mut f = vec![[0.0; 2]; foam.len()];
    let s = forces::<true>(&foam.pos, &foam.radius, &foam.bx, &list.pairs, 0.006, &mut f);
    let sum = f.iter().fold([0.0, 0.0], |a, x| [a[0] + x[0], a[1] + x[1]]);
    let mean = s.force_sum / s.contacts as f64;
    assert!(
        sum[0].abs() < 1e-12 * mean * 1000.0 && sum[1].abs() < 1e-12 * mean * 1000.0,
        "{sum:?}"
    );
}

#[test]
fn overdamped_relaxation_lowers_the_energy_monotonically() {
    let f0 = 0.006;
    let mut foam = packing(500, 0.45, 3);
    let mut list = NeighbourList::new(0.3 * 0.006);
    compress(f0, &mut foam, &mut list, 0.88, 50.0, 0.1, Exec::with_threads(1)).unwrap();
    let mut force = Vec::new();
    let mut prev = f64::INFINITY;
    for k in 0..3000 {
        let e = overdamped_step::<true>(f0, &mut foam, &mut list, &mut force, 0.1, Exec::with_threads(1))
            .unwrap()
            .energy;
        assert!(e <= prev, "energy rose at step {k}: {prev:e} -> {e:e}");
        prev = e;
    }
    // and the paper criterion's relaxation sees a non-increasing energy at every check
    let mut seen = vec![];
    let rep = wetfoam::engine::minimize::relax_paper(
        f0,
        &mut foam,
        &mut list,
        0.1,
        1e-6,
        1000,
        2_000_000,
        Exec::with_threads(1),
        |e| {
            seen.push(e);
            true
        },
    )
    .unwrap();
    assert!(rep.converged);
    assert!(seen.windows(2).all(|w| w[1] <= w[0]), "{seen:?}");
}

#[test]
fn fire_reaches_a_tight_force_balance() {
    let f0 = 0.006;
    let mut foam = packing(400, 0.45, 4);
    let mut list = NeighbourList::new(0.3 * 0.006);
    compress(f0, &mut foam, &mut list, 0.90, 20.0, 0.1, Exec::with_threads(1)).unwrap();
    let rep = Fire::default().minimize(f0, &mut foam, &mut list).unwrap();
    assert!(rep.converged, "{rep:?}");
    // independent evaluation of the residual
    let mut f = vec![[0.0; 2]; foam.len()];
    list.build(&foam.pos, &foam.radius, &foam.bx).unwrap();
    let s = forces::<true>(&foam.pos, &foam.radius, &foam.bx, &list.pairs, f0, &mut f);
    let fmax = f.iter().map(|x| x[0].hypot(x[1])).fold(0.0, f64::max);
    let mean = s.force_sum / s.contacts as f64;
    assert!(fmax < 1e-12 * mean, "max|F|/mean = {:e}", fmax / mean);
}

//! The quasistatic mode (docs/model.md, "Integration") against its contracts and independent limits:
//! ε_K plays no role, gas is conserved, every state is at force balance, the gas step is
//! second order on a smooth path, an unjammed κ = 0 packing arrests (bit-identical resumption
//! is tested with the overdamped mode's in tests/checkpoint.rs), and at φ = 0.90, κ = 0.1 the overdamped mode at small ε_K agrees with it.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use wetfoam::engine::foam::Foam;
use wetfoam::engine::minimize::{Fire, Lbfgs, Relaxation};
use wetfoam::engine::observe::Schedule;
use wetfoam::engine::params::{Balance, DynamicsMode, ModelParams};
use wetfoam::engine::partition::NeighbourList;
use wetfoam::engine::prepare::{prepare, triangular_lattice};
use wetfoam::engine::quasistatic::{Quasistatic, gas_rates};
use wetfoam::engine::run::{End, RunOutput, coarsen, run};

fn params(phi: f64, kappa: f64) -> ModelParams {
    ModelParams {
        n: 200,
        phi,
        kappa,
        t_end: 3.0,
        n_min: 30,
        compress_time: 20.0,
        seed: 5,
        dynamics: DynamicsMode::Quasistatic,
        ..ModelParams::default()
    }
}

fn schedule() -> Schedule {
    Schedule {
        n_log: 12,
        distribution_times: vec![0.0, 1.0],
        snapshot_times: vec![0.5],
        ..Schedule::default()
    }
}

fn bits(o: &RunOutput) -> String {
    format!("{o:?}")
}

#[test]
fn eps_k_plays_no_role() {
    let a = run(&params(0.9, 0.1), &schedule(), &mut |_| {});
    let b = run(
        &ModelParams {
            eps_k: 3e-2,
            ..params(0.9, 0.1)
        },
        &schedule(),
        &mut |_| {},
    );
    assert!(a.end.error().is_none(), "{:?}", a.end);
    assert!(a.steps.accepted > 20, "too short to test: {} steps", a.steps.accepted);
    assert!(bits(&a) == bits(&b), "two ε_K gave different quasistatic outputs");
    // and the identity ignores it too, so sweeps give both the same seeds
    assert_eq!(
        params(0.9, 0.1).identity_toml(),
        ModelParams {
            eps_k: 3e-2,
            ..params(0.9, 0.1)
        }
        .identity_toml()
    );
}

#[test]
fn gas_is_conserved_and_every_state_is_balanced() {
    for balance in [Balance::Fire, Balance::Lbfgs] {
        conserved_and_balanced(balance);
    }
}

fn conserved_and_balanced(balance: Balance) {
    let p = ModelParams {
        t_end: 4.0,
        balance,
        ..params(0.9, 0.1)
    };
    let out = run(&p, &schedule(), &mut |_| {});
    assert_eq!(out.end, End::TEnd);
    assert!(out.removed > 0, "the run must exercise removals");
    for s in &out.samples {
        assert!(
            s.volume_drift.abs() < 1e-12,
            "gas drift {} at t* = {}",
            s.volume_drift,
            s.t_star
        );
        // at every output time, and after every relaxation since the previous one
        assert!(
            s.residual_rel <= p.force_tol,
            "residual {} at t* = {}",
            s.residual_rel,
            s.t_star
        );
        assert!(
            s.steps.residual_max <= p.force_tol,
            "step residual {}",
            s.steps.residual_max
        );
    }
    assert!(out.steps.relax_iterations > 0);
}

/// The largest distance between the same bubble in `a` and in `b`.
fn largest_distance(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x[0] - y[0]).hypot(x[1] - y[1]))
        .fold(0.0, f64::max)
}

/// Two relaxations, FIRE and L-BFGS, from the same disordered, overlapping start reach the
/// same balanced packing (both keep the centre of mass: the forces sum to zero).
#[test]
fn lbfgs_and_fire_reach_the_same_balanced_packing() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let r0 = 0.006;
    let lattice = triangular_lattice(10, 10, 1.8 * r0, r0);
    let pos: Vec<[f64; 2]> = lattice
        .pos
        .iter()
        .map(|x| {
            [
                x[0] + rng.random_range(-0.1..0.1) * r0,
                x[1] + rng.random_range(-0.1..0.1) * r0,
            ]
        })
        .collect();
    let radius: Vec<f64> = lattice.radius.iter().map(|&r| r * rng.random_range(0.9..1.1)).collect();
    let start = Foam::new(lattice.bx, pos, radius);
    let skin = ModelParams::default().skin_length();
    let ftol = 1e-10;
    let (mut a, mut b) = (start.clone(), start.clone());
    let ra = Fire {
        ftol,
        ..Fire::default()
    }
    .minimize(r0, &mut a, &mut NeighbourList::new(skin))
    .unwrap();
    let rb = Lbfgs {
        ftol,
        ..Lbfgs::default()
    }
    .minimize(r0, &mut b, &mut NeighbourList::new(skin))
    .unwrap();
    assert!(ra.converged && rb.converged, "{ra:?} {rb:?}");
    assert!(ra.residual <= ftol && rb.residual <= ftol);
    let moved = largest_distance(&a.pos, &start.pos);
    assert!(moved > 0.01 * r0, "the relaxation must move bubbles ({moved:.2e})");
    let apart = largest_distance(&a.pos, &b.pos);
    eprintln!(
        "FIRE {} and L-BFGS {} iterations; largest move {moved:.2e}, largest difference {apart:.2e}",
        ra.iterations, rb.iterations
    );
    assert!(apart < 1e-6 * r0, "the two minima differ by {apart:.2e}");
    assert!(
        (ra.energy - rb.energy).abs() <= 1e-8 * ra.energy,
        "{} {}",
        ra.energy,
        rb.energy
    );
}

/// A smooth path: a compressed triangular crystal with slightly polydisperse radii has no
/// rearrangement over a short interval, so one step of size h has a local error O(h³).
#[test]
fn the_gas_step_is_second_order_on_a_smooth_path() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let r0 = 0.006;
    let mut foam = triangular_lattice(6, 6, 1.8 * r0, r0);
    let radius: Vec<f64> = foam.radius.iter().map(|&r| r * rng.random_range(0.93..1.07)).collect();
    foam = Foam::new(foam.bx, foam.pos.clone(), radius);
    let p = ModelParams {
        kappa: 0.1,
        tol: 1.0, // every step accepted: h is set by the test
        force_tol: 1e-11,
        dynamics: DynamicsMode::Quasistatic,
        ..ModelParams::default()
    };
    let gas = gas_rates(&p);
    let mut list = NeighbourList::new(p.skin_length());
    let fire = Fire {
        ftol: p.force_tol,
        ..Fire::default()
    };
    fire.minimize(r0, &mut foam, &mut list).unwrap();
    // the state after one step of h, or after 64 steps of h/64 (the reference)
    let advance = |h: f64, steps: usize| {
        let (mut f, mut l) = (foam.clone(), NeighbourList::new(p.skin_length()));
        let mut q = Quasistatic::new(&p);
        for _ in 0..steps {
            q.h = h;
            let taken = q.step(&gas, r0, &mut f, &mut l, 0.0, h).unwrap();
            assert_eq!(taken, h);
        }
        assert_eq!(q.stats.rearrangements, 0);
        f.radius
    };
    let err = |h: f64| {
        let (one, fine) = (advance(h, 1), advance(h / 64.0, 64));
        one.iter().zip(&fine).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
    };
    let (e1, e2) = (err(0.4), err(0.2));
    let order = (e1 / e2).log2();
    eprintln!("one-step errors {e1:.3e} (h = 0.4), {e2:.3e} (h = 0.2): order 2^{order:.3}");
    assert!(e1 > 1e-12, "the test must see an error ({e1})");
    assert!(
        (2.6..3.4).contains(&order),
        "local error ratio 2^{order:.2} (errors {e1:.3e}, {e2:.3e}): expected h³"
    );
}

#[test]
fn an_unjammed_packing_without_continuous_phase_arrests() {
    let p = ModelParams {
        t_end: 200.0,
        ..params(0.80, 0.0)
    };
    let out = run(&p, &schedule(), &mut |_| {});
    assert_eq!(out.end, End::Arrested, "{:?}", out.end);
    let t = out.t_star_arrest.expect("arrest time recorded");
    assert!(
        t >= 0.0 && t < out.t_star_final,
        "arrest at {t}, end at {}",
        out.t_star_final
    );
    // one that is unjammed from the start arrests too (the threshold is absolute: a
    // threshold relative to the exchange at t* = 0 never fired for it)
    let born_unjammed = run(
        &ModelParams {
            n: 300,
            n_min: 50,
            phi: 0.80,
            kappa: 0.0,
            seed: 3,
            t_end: 60.0,
            dynamics: DynamicsMode::Quasistatic,
            ..ModelParams::default()
        },
        &schedule(),
        &mut |_| {},
    );
    assert_eq!(born_unjammed.end, End::Arrested, "{:?}", born_unjammed.end);
    // an arrested packing has lost its backbone: z is then undefined (NaN, null in the
    // tables), never 0, and exactly where every bubble is a rattler
    for o in [&out, &born_unjammed] {
        assert!(o.samples.iter().all(|s| s.z.is_nan() == (s.rattler_fraction == 1.0)));
        assert!(o.samples.last().is_some_and(|s| s.z.is_nan() && s.z_minus_zc.is_nan()));
    }
    assert!(born_unjammed.t_star_arrest.is_some_and(|t| t < 1.0));
    // the overdamped mode records no arrest
    let od = run(
        &ModelParams {
            dynamics: DynamicsMode::Overdamped,
            t_end: 2.0,
            ..p.clone()
        },
        &schedule(),
        &mut |_| {},
    );
    assert!(od.t_star_arrest.is_none() && od.end != End::Arrested);
}

/// At φ = 0.90, κ = 0.1 the overdamped mode converges in ε_K (docs/eps_k-convergence.md):
/// from the same prepared packings its ⟨R⟩ growth must agree with the quasistatic one within
/// replica noise, by the criterion of the convergence studies (means closer than twice the
/// spread of a difference of two single replicas).
#[test]
fn overdamped_at_small_eps_k_follows_the_quasistatic_limit() {
    let base = ModelParams {
        n: 300,
        t_end: 4.0,
        ..params(0.9, 0.1)
    };
    let sched = Schedule {
        n_log: 8,
        ..Schedule::default()
    };
    let growth = |o: &RunOutput| o.samples.last().unwrap().mean_r / o.samples[0].mean_r;
    let (mut qs_g, mut od_g) = (vec![], vec![]);
    for seed in [1, 2, 3, 4] {
        let p = ModelParams { seed, ..base.clone() };
        let (foam, _) = prepare(&p).unwrap();
        let qs = coarsen(&p, foam.clone(), &sched, &mut |_| {});
        let od = coarsen(
            &ModelParams {
                dynamics: DynamicsMode::Overdamped,
                eps_k: 6.25e-5,
                ..p.clone()
            },
            foam,
            &sched,
            &mut |_| {},
        );
        assert_eq!(qs.end, End::TEnd);
        assert_eq!(od.end, End::TEnd);
        qs_g.push(growth(&qs));
        od_g.push(growth(&od));
    }
    let stats = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let sd = (v.iter().map(|g| (g - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt();
        (m, sd)
    };
    let ((mq, sq), (mo, so)) = (stats(&qs_g), stats(&od_g));
    eprintln!("⟨R⟩ growth to t* = 4: quasistatic {qs_g:?}, overdamped (ε_K = 6.25e-5) {od_g:?}");
    assert!(sq > 0.0 && so > 0.0);
    let noise = (sq * sq + so * so).sqrt();
    assert!(
        (mq - mo).abs() < 2.0 * noise,
        "mean ⟨R⟩ growth {mq:.4} (quasistatic) against {mo:.4} (overdamped): more than twice the replica noise {noise:.4}"
    );
}

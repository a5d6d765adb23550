//! The quasistatic mode (docs/model.md, "Integration") against its contracts and independent limits:
//! ε_K plays no role, gas is conserved, every state is at force balance, the gas step is
//! second order on a smooth path, an unjammed κ = 0 packing arrests (bit-identical resumption
//! is tested with the overdamped mode's in tests/checkpoint.rs), and at φ = 0.90, κ = 0.1 the overdamped mode at small ε_K agrees with it.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use wetfoam::engine::foam::Foam;
use wetfoam::engine::minimize::{Fire, Lbfgs, Relaxation};
use wetfoam::engine::observe::Schedule;
use wetfoam::engine::params::{Balance, DynamicsMode, ErrorNorm, ModelParams};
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
        conserved_and_balanced(balance, ErrorNorm::Radius);
    }
    conserved_and_balanced(Balance::Lbfgs, ErrorNorm::Volume);
}

fn conserved_and_balanced(balance: Balance, error_norm: ErrorNorm) {
    let p = ModelParams {
        t_end: 4.0,
        balance,
        error_norm,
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

/// A crystal with one small bubble that the continuous phase (κ > 0) drains towards
/// vanishing (its rate grows as 1/R). Integrated to 6 % of its volume in both error norms
/// at the default tol, against a reference at tol/1000: the volume norm keeps every
/// bubble's volume within 2π R̄ tol of the reference (the accuracy the radius norm asks of
/// a bubble of mean size), and takes fewer steps, because the shrinking bubble's radius
/// error (its volume error × R̄/R) no longer sets the step.
#[test]
fn the_volume_norm_keeps_the_gas_accurate_with_fewer_steps_near_a_vanishing_bubble() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let r0 = 0.006;
    // spacing 1.95 R̄: φ ≈ 0.95, so that the continuous phase has room (1 − φ > 0)
    let mut foam = triangular_lattice(6, 6, 1.95 * r0, r0);
    let mut radius: Vec<f64> = foam.radius.iter().map(|&r| r * rng.random_range(0.93..1.07)).collect();
    radius[0] = 0.3 * r0;
    foam = Foam::new(foam.bx, foam.pos.clone(), radius);
    let base = ModelParams {
        kappa: 0.5,
        force_tol: 1e-9,
        dynamics: DynamicsMode::Quasistatic,
        ..ModelParams::default()
    };
    let t_end = T_NEAR_VANISHING;
    let advance = |error_norm: ErrorNorm, tol: f64| {
        let p = ModelParams {
            error_norm,
            tol,
            ..base.clone()
        };
        let gas = gas_rates(&p);
        let (mut f, mut l) = (foam.clone(), NeighbourList::new(p.skin_length()));
        let mut q = Quasistatic::new(&p);
        let mut t = 0.0;
        while t < t_end {
            t += q.step(&gas, r0, &mut f, &mut l, t, t_end - t).unwrap();
        }
        (f.vol, q.stats.accepted + q.stats.rejected_error)
    };
    let (reference, _) = advance(ErrorNorm::Radius, 1e-9);
    let unit = 2.0 * std::f64::consts::PI * r0 * base.tol;
    let gap = |v: &[f64]| v.iter().zip(&reference).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / unit;
    let (radius_vol, radius_steps) = advance(ErrorNorm::Radius, base.tol);
    let (volume_vol, volume_steps) = advance(ErrorNorm::Volume, base.tol);
    let left = reference[0] / foam.vol[0];
    eprintln!(
        "small bubble at {left:.3} of its volume; radius norm {radius_steps} steps, volume error {:.3} (2πR̄ tol); \
         volume norm {volume_steps} steps, {:.3}",
        gap(&radius_vol),
        gap(&volume_vol)
    );
    assert!(left < 0.1, "the small bubble must come near vanishing ({left})");
    assert!(gap(&radius_vol) > 1e-3, "the test must see an error");
    assert!(
        gap(&volume_vol) < 1.0,
        "volume norm: error {} × 2πR̄ tol",
        gap(&volume_vol)
    );
    assert!(
        (volume_steps as f64) < 0.8 * radius_steps as f64,
        "volume norm {volume_steps} steps against the radius norm's {radius_steps}"
    );
}

/// Where the test above's small bubble is at 6 % of its volume (it vanishes at t* ≈ 0.377).
const T_NEAR_VANISHING: f64 = 0.372;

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

//! The mean-field ripening limit of docs/model.md ("Limits the tests hold"): films off, `harmonic` R_c, positions
//! irrelevant. Its LSW-type scaling state is known in closed form for u = R/R_c; starting
//! from samples of it, the shape must stay put and R_c³ must grow at 2c/(9π).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use wetfoam::engine::dynamics::Dynamics;
use wetfoam::engine::foam::Foam;
use wetfoam::engine::integrate::Heun;
use wetfoam::engine::params::{MeanField, ModelParams};
use wetfoam::engine::partition::NeighbourList;
use wetfoam::engine::removal::remove_vanishing;
use wetfoam::engine::space::PeriodicBox;
use wetfoam::engine::stepper::OverdampedIntegrator;

const Z: f64 = 0.00713079332;

fn p_unnormalised(u: f64) -> f64 {
    if u <= 0.0 || u >= 1.5 {
        return 0.0;
    }
    u * u * (u + 3.0).powf(-17.0 / 9.0) * (3.0 - 2.0 * u).powf(-28.0 / 9.0) * (-2.0 / (3.0 - 2.0 * u)).exp()
}

/// ∫ f(u) P(u) du by composite Simpson on (0, 3/2).
fn moment(f: impl Fn(f64) -> f64) -> f64 {
    let m = 200_000;
    let h = 1.5 / m as f64;
    let mut s = 0.0;
    for k in 0..=m {
        let u = k as f64 * h;
        let w = if k == 0 || k == m {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let p = p_unnormalised(u);
        if p > 0.0 {
            s += w * f(u) * p;
        }
    }
    s * h / 3.0
}

#[test]
fn closed_form_scaling_state_has_the_stated_moments() {
    let z = moment(|_| 1.0);
    assert!(((z - Z) / Z).abs() < 1e-8, "Z = {z}");
    assert!((moment(|u| u) / z - 1.06650).abs() < 1e-5);
    assert!((moment(|u| u * u) / z - 1.18243).abs() < 1e-5);
    assert!((moment(|u| 1.0 / u) / z - 1.0).abs() < 1e-5);
}

#[test]
fn scaling_state_keeps_its_shape_and_rc_cubed_grows_at_2c_over_9pi() {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let pmax = (1..15000).map(|k| p_unnormalised(k as f64 * 1e-4)).fold(0.0, f64::max) * 1.01;
    let n = 10_000;
    let rbar = 0.006;
    let radius: Vec<f64> = (0..n)
        .map(|_| {
            loop {
                let u = rng.random_range(0.0..1.5);
                if rng.random_range(0.0..pmax) < p_unnormalised(u) {
                    break u * rbar;
                }
            }
        })
        .collect();
    let total: f64 = radius.iter().map(|r| PI * r * r).sum();
    let phi = 0.9;
    let l = (total / phi).sqrt();
    let pos = (0..n)
        .map(|_| [rng.random_range(0.0..l), rng.random_range(0.0..l)])
        .collect();
    let mut foam = Foam::new(PeriodicBox::square(l), pos, radius);
    let p = ModelParams {
        n,
        kappa: 1.0,
        films: false,
        frozen_positions: true,
        mean_field: MeanField::Harmonic,
        eps_k: 1.0,
        mean_radius: rbar,
        ..ModelParams::default()
    };
    let c = 2.0 * PI * rbar * p.kappa * (1.0 - phi) * p.k_gas();
    let rate = 2.0 * c / (9.0 * PI);
    let dy = Dynamics::from_params(&p);
    let mut list = NeighbourList::new(p.skin * rbar);
    let mut heun = Heun::new(1e-3, p.tol);
    let stats = |f: &Foam| {
        let nf = f.len() as f64;
        let rc = nf / f.radius.iter().map(|r| 1.0 / r).sum::<f64>();
        let mean_u = f.radius.iter().sum::<f64>() / nf / rc;
        (rc, mean_u)
    };
    let (rc0, _) = stats(&foam);
    let t_total = rc0.powi(3) / rate; // R_c³ doubles
    let mut t = 0.0;
    let mut series = vec![];
    let mut map = vec![];
    for k in 1..=20 {
        let target = t_total * k as f64 / 20.0;
        while t < target {
            t += heun.advance(&dy, &mut foam, &mut list, target - t).unwrap();
            if target - t < 1e-12 * t_total {
                t = target;
            }
            if remove_vanishing(&mut foam, p.removal, p.removal_threshold, &mut map) > 0 {
                list.follow_removal(&map);
            }
        }
        let (rc, mean_u) = stats(&foam);
        series.push((t, rc.powi(3), mean_u, foam.len()));
    }
    // shape: ⟨u⟩ = 1.0665 within sampling error (sd of u is 0.212) at every time
    for &(t, _, mean_u, nb) in &series {
        let se = 0.212 / (nb as f64).sqrt();
        assert!((mean_u - 1.06650).abs() < 4.0 * se, "t = {t}: ⟨u⟩ = {mean_u}, N = {nb}");
    }
    // rate: least-squares slope of R_c³(t)
    let m = series.len() as f64;
    let (st, sy) = series.iter().fold((0.0, 0.0), |a, s| (a.0 + s.0, a.1 + s.1));
    let (tm, ym) = (st / m, sy / m);
    let num: f64 = series.iter().map(|s| (s.0 - tm) * (s.1 - ym)).sum();
    let den: f64 = series.iter().map(|s| (s.0 - tm).powi(2)).sum();
    let slope = num / den;
    assert!(
        ((slope - rate) / rate).abs() < 0.03,
        "dR_c³/dt = {slope:e}, LSW {rate:e}"
    );
    assert!(
        series.last().unwrap().3 < n * 4 / 5,
        "bubbles must vanish along the way"
    );
}

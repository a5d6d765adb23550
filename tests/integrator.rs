//! The Heun integrator (docs/model.md, "Integration") on a problem with a closed-form solution, and the
//! neighbour list against a brute-force search along runs whose radii grow.

use std::time::Instant;
use wetfoam::engine::dynamics::Dynamics;
use wetfoam::engine::foam::Foam;
use wetfoam::engine::integrate::Heun;
use wetfoam::engine::params::{ModelParams, Relax};
use wetfoam::engine::partition::{NeighbourList, brute_force_contacts};
use wetfoam::engine::prepare::prepare;
use wetfoam::engine::removal::remove_vanishing;
use wetfoam::engine::rkc::Rkc;
use wetfoam::engine::space::PeriodicBox;
use wetfoam::engine::stepper::OverdampedIntegrator;

/// Two overlapping bubbles relaxing apart: the gap u = S − d obeys du/dt = −2 F0 u / S,
/// so d(T) = S − u0 exp(−2 F0 T / S). Returns |d(T) − exact| at tolerance `tol`.
fn two_bubble_error(tol: f64) -> f64 {
    two_bubble_error_with(tol, false)
}

fn two_bubble_error_with(tol: f64, chebyshev: bool) -> f64 {
    let (r, f0) = (0.006, 0.006);
    let s = 2.0 * r;
    let d0 = 0.8 * s;
    let bx = PeriodicBox::square(0.2);
    let mut foam = Foam::new(bx, vec![[0.1, 0.1], [0.1 + d0, 0.1]], vec![r, r]);
    let p = ModelParams {
        kappa: 0.0,
        films: false,
        mean_radius: f0,
        tol,
        n: 2,
        ..ModelParams::default()
    };
    let dy = Dynamics::from_params(&p);
    let mut list = NeighbourList::new(0.3 * r);
    let mut heun = Heun::new(1e-3, tol);
    let mut rkc = Rkc::new(1e-3, tol);
    let t_end = 3.0;
    let mut t = 0.0;
    while t < t_end {
        let h = if chebyshev {
            rkc.advance(&dy, &mut foam, &mut list, t_end - t)
        } else {
            heun.advance(&dy, &mut foam, &mut list, t_end - t)
        }
        .unwrap();
        t = if h >= t_end - t { t_end } else { t + h };
    }
    let d = foam.pos[1][0] - foam.pos[0][0];
    let exact = s - (s - d0) * (-2.0 * f0 * t_end / s).exp();
    (d - exact).abs()
}

#[test]
fn global_error_scales_like_a_second_order_scheme() {
    // With the step set by h² · |f'| ~ tol, a second-order method has global error ∝ h² ∝ tol
    // (a first-order one would give ∝ sqrt(tol)). Fit the log-log slope.
    let tols: Vec<f64> = (0..6).map(|k| 1e-7 / 2f64.powi(k)).collect();
    let errs: Vec<f64> = tols.iter().map(|&t| two_bubble_error(t)).collect();
    for w in errs.windows(2) {
        assert!(w[1] < w[0], "halving tol must reduce the error: {errs:?}");
    }
    let xs: Vec<f64> = tols.iter().map(|t| t.ln()).collect();
    let ys: Vec<f64> = errs.iter().map(|e| e.ln()).collect();
    let (xm, ym) = (xs.iter().sum::<f64>() / 6.0, ys.iter().sum::<f64>() / 6.0);
    let slope = xs.iter().zip(&ys).map(|(x, y)| (x - xm) * (y - ym)).sum::<f64>()
        / xs.iter().map(|x| (x - xm).powi(2)).sum::<f64>();
    assert!((0.8..1.25).contains(&slope), "error ∝ tol^{slope}: {errs:?}");
}

/// RKC2 controls its own (third-order) local error against tol, so its step grows like
/// tol^(1/3) and a second-order global error like tol^(2/3).
#[test]
fn chebyshev_global_error_scales_like_a_second_order_scheme() {
    let tols: Vec<f64> = (0..6).map(|k| 1e-7 / 4f64.powi(k)).collect();
    let errs: Vec<f64> = tols.iter().map(|&t| two_bubble_error_with(t, true)).collect();
    let xs: Vec<f64> = tols.iter().map(|t| t.ln()).collect();
    let ys: Vec<f64> = errs.iter().map(|e| e.ln()).collect();
    let (xm, ym) = (xs.iter().sum::<f64>() / 6.0, ys.iter().sum::<f64>() / 6.0);
    let slope = xs.iter().zip(&ys).map(|(x, y)| (x - xm) * (y - ym)).sum::<f64>()
        / xs.iter().map(|x| (x - xm).powi(2)).sum::<f64>();
    assert!((0.5..0.9).contains(&slope), "error ∝ tol^{slope}: {errs:?}");
    assert!(
        errs.windows(2).all(|w| w[1] < w[0]),
        "tightening tol must reduce the error: {errs:?}"
    );
}

/// RKC2 steps far beyond Heun's stability limit 2/λ_max on a prepared packing, keeps the
/// total gas to round-off (every stage is an affine combination of conserving rates), and
/// stays stable: the packing's energy does not blow up.
#[test]
fn chebyshev_steps_beyond_heuns_stability_limit_and_conserves_gas() {
    let p = ModelParams {
        n: 400,
        phi: 0.9,
        kappa: 0.1,
        seed: 3,
        relax: Relax::Fire,
        ..ModelParams::default()
    };
    let (mut foam, _) = prepare(&p).unwrap();
    let dy = Dynamics::from_params(&p);
    let mut list = NeighbourList::new(p.skin_length());
    list.build(&foam.pos, &foam.radius, &foam.bx).unwrap();
    let (lambda, _) =
        wetfoam::engine::energy::largest_curvature(&foam.pos, &foam.radius, &foam.bx, &list.pairs, dy.f0, 5000, 1e-9);
    let heun_limit = wetfoam::engine::integrate::HEUN_REAL_STABILITY / lambda;
    let v0 = foam.total_volume();
    let mut rkc = Rkc::new(p.relax_dt, p.tol);
    let mut map = vec![];
    let mut longest = 0.0f64;
    for _ in 0..300 {
        let h = rkc.advance(&dy, &mut foam, &mut list, f64::INFINITY).unwrap();
        longest = longest.max(h);
        if remove_vanishing(&mut foam, p.removal, p.removal_threshold, &mut map) > 0 {
            list.follow_removal(&map);
        }
    }
    assert!(
        longest > 3.0 * heun_limit,
        "longest step {longest} vs Heun's limit {heun_limit}"
    );
    let drift = (foam.total_volume() - v0).abs() / v0;
    assert!(drift < 1e-12, "gas drift {drift:e}");
    assert!(rkc.evaluations as f64 / (rkc.stats.accepted as f64) < 20.0);
}

fn check_list_along_run(p: &ModelParams, steps: usize) -> (usize, u64) {
    let (mut foam, _) = prepare(p).unwrap();
    let dy = Dynamics::from_params(p);
    let mut list = NeighbourList::new(p.skin_length());
    let mut heun = Heun::new(p.relax_dt, p.tol);
    let mut map = vec![];
    let mut new_contacts = 0;
    let mut prev = brute_force_contacts(&foam.pos, &foam.radius, &foam.bx);
    for k in 0..steps {
        heun.advance(&dy, &mut foam, &mut list, f64::INFINITY).unwrap();
        if remove_vanishing(&mut foam, p.removal, p.removal_threshold, &mut map) > 0 {
            list.follow_removal(&map);
            prev.clear();
        }
        let brute = brute_force_contacts(&foam.pos, &foam.radius, &foam.bx);
        let listed = list.contacts(&foam.pos, &foam.radius, &foam.bx);
        assert_eq!(listed, brute, "step {k}: the list misses or invents contacts");
        new_contacts += brute.iter().filter(|c| prev.binary_search(c).is_err()).count();
        prev = brute;
    }
    let _ = Instant::now();
    (new_contacts, list.builds)
}

#[test]
fn neighbour_list_equals_brute_force_while_radii_grow() {
    let base = ModelParams {
        n: 250,
        phi: 0.88,
        kappa: 0.5,
        compress_time: 20.0,
        relax: Relax::Fire,
        n_min: 10,
        ..ModelParams::default()
    };
    // mobile bubbles, fast coarsening
    let (new, builds) = check_list_along_run(
        &ModelParams {
            eps_k: 0.05,
            ..base.clone()
        },
        400,
    );
    assert!(
        new > 0 && builds > 1,
        "the run must create contacts ({new}) and rebuild ({builds})"
    );
    // frozen positions: contacts appear from growth alone
    let (new, builds) = check_list_along_run(
        &ModelParams {
            eps_k: 1.0,
            frozen_positions: true,
            ..base
        },
        400,
    );
    assert!(
        new > 0 && builds > 1,
        "growth alone must create contacts ({new}) and rebuild ({builds})"
    );
}

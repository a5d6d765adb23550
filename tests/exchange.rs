//! The exchange observables of a time-series row against hand-computed values for two
//! overlapping bubbles: the film chord and overlap from the lens geometry, the film flux
//! A (1/R_j − 1/R_i), and the harmonic continuous-phase term, in units of t*.

use std::f64::consts::PI;
use wetfoam::engine::foam::Foam;
use wetfoam::engine::gas::ContinuousPhase;
use wetfoam::engine::observe::exchange;
use wetfoam::engine::params::MeanField;
use wetfoam::engine::partition::NeighbourList;
use wetfoam::engine::space::PeriodicBox;

#[test]
fn two_overlapping_bubbles_match_the_lens_and_the_rate_laws() {
    let (r1, r2, d, l) = (1.0, 0.7, 1.5, 20.0);
    let bx = PeriodicBox::square(l);
    let foam = Foam::new(bx, vec![[5.0, 5.0], [5.0 + d, 5.0]], vec![r1, r2]);
    let mut list = NeighbourList::new(0.3);
    list.ensure(&foam.pos, &foam.radius, &foam.bx).unwrap();
    let (mean_radius, kappa) = (0.9, 0.4);
    let cp = ContinuousPhase {
        form: MeanField::Harmonic,
        k: 123.0, // K must not matter: the columns are per unit t*
        kappa,
        mean_radius,
    };
    let e = exchange(&foam, &list.pairs, &cp, true);
    // lens: the chord is 2h, h the height of the intersection points above the axis
    let x = (d * d + r1 * r1 - r2 * r2) / (2.0 * d);
    let chord = 2.0 * (r1 * r1 - x * x).sqrt();
    assert!((e.mean_chord - chord).abs() < 1e-12, "{} vs {chord}", e.mean_chord);
    assert!((e.mean_overlap - (r1 + r2 - d)).abs() < 1e-12);
    assert_eq!(e.capped_chords, 0);
    let r2bar = mean_radius * mean_radius;
    let film = chord * (1.0 / r2 - 1.0 / r1) * r2bar;
    assert!((e.film - film).abs() < 1e-12 * film, "{} vs {film}", e.film);
    // harmonic R_c of two bubbles: each term is c (1/R_c − 1/R_i), c = 2π R̄ κ (1 − φ)
    let phi = PI * (r1 * r1 + r2 * r2) / (l * l);
    let c = 2.0 * PI * mean_radius * kappa * (1.0 - phi);
    let continuous = c * (1.0 / r2 - 1.0 / r1) * r2bar;
    assert!((e.continuous - continuous).abs() < 1e-12 * continuous);

    // films off, κ = 0: nothing flows, the geometry stays
    let off = exchange(&foam, &list.pairs, &ContinuousPhase { kappa: 0.0, ..cp }, false);
    assert_eq!((off.film, off.continuous), (0.0, 0.0));
    assert_eq!(off.mean_chord, e.mean_chord);

    // a small bubble whose centre lies inside the big one: its chord is capped
    let deep = Foam::new(bx, vec![[5.0, 5.0], [5.3, 5.0]], vec![1.0, 0.4]);
    let mut list = NeighbourList::new(0.3);
    list.ensure(&deep.pos, &deep.radius, &deep.bx).unwrap();
    let e = exchange(&deep, &list.pairs, &cp, true);
    assert_eq!(e.capped_chords, 1);
    assert!((e.mean_chord - 0.8).abs() < 1e-12);
}

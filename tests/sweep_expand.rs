//! Manifest expansion: products, unions of ranges, exact de-duplication, overrides, and
//! identities and seeds that stay put when the grid grows.

use wetfoam::sweep::expand::{expand, points};
use wetfoam::sweep::manifest::{AxisValue, parse};

fn manifest(grid: &str, extra: &str) -> String {
    format!(
        "schema_version = 1\n[sweep]\nname = \"t\"\nseed = 7\n[model]\nn = 100\nn_min = 50\n[grid]\n{grid}\n{extra}"
    )
}

#[test]
fn union_of_ranges_merges_duplicates_exactly() {
    let src = manifest(
        "phi = [{ from = 0.82, to = 0.95, step = 0.01 }, { from = 0.870, to = 0.880, step = 0.001 }, 0.873]\nreplicas = 1",
        "",
    );
    let m = parse("t.toml", &src).unwrap();
    let phi = &m.axes[0].1;
    // 14 coarse + 11 fine − 2 shared (0.87, 0.88); 0.873 already in the fine range
    assert_eq!(phi.len(), 23, "{phi:?}");
    assert!(phi.contains(&AxisValue::Float(0.87)) && phi.contains(&AxisValue::Float(0.873)));
    assert!(phi.windows(2).all(|w| w[0] < w[1]));
    assert_eq!(phi.first(), Some(&AxisValue::Float(0.82)));
    assert_eq!(phi.last(), Some(&AxisValue::Float(0.95)));
}

#[test]
fn product_of_axes_with_replicas() {
    let m = parse(
        "t.toml",
        &manifest("phi = [0.86, 0.9]\nkappa = [0, 0.1, 0.5]\nreplicas = 3", ""),
    )
    .unwrap();
    assert_eq!(points(&m), 6);
    let plan = expand(&m).unwrap();
    assert_eq!(plan.len(), 18);
    let mut ids: Vec<&str> = plan.iter().map(|r| r.run_id.as_str()).collect();
    ids.sort();
    ids.dedup();
    assert_eq!(ids.len(), 18, "ids are unique");
    // paired by default: κ acts after the preparation, so the 3 κ of a (φ, replica) share it
    let mut seeds: Vec<u64> = plan.iter().map(|r| r.seed).collect();
    seeds.sort();
    seeds.dedup();
    assert_eq!(seeds.len(), 6, "one seed per φ and replica index");
    for r in &plan {
        for q in plan
            .iter()
            .filter(|q| q.params.phi == r.params.phi && q.replica == r.replica)
        {
            assert_eq!(q.seed, r.seed, "{} and {}", q.point_label(), r.point_label());
        }
    }
    assert!(plan.iter().all(|r| r.params.seed == r.seed && r.params.n == 100));
    // unpaired: every replica its own packing
    let src = manifest("phi = [0.86, 0.9]\nkappa = [0, 0.1, 0.5]\nreplicas = 3", "")
        .replace("seed = 7\n", "seed = 7\npairing = \"none\"\n");
    let unpaired = expand(&parse("t.toml", &src).unwrap()).unwrap();
    let mut seeds: Vec<u64> = unpaired.iter().map(|r| r.seed).collect();
    seeds.sort();
    seeds.dedup();
    assert_eq!(seeds.len(), 18, "seeds are distinct");
}

/// Pairing keys the seed on what the preparation reads: axes that act later share packings,
/// axes the preparation reads do not.
#[test]
fn paired_seeds_follow_the_preparation_parameters() {
    let seeds = |axis: &str| -> Vec<u64> {
        let m = parse("t.toml", &manifest(&format!("{axis}\nreplicas = 1"), "")).unwrap();
        expand(&m).unwrap().iter().map(|r| r.seed).collect()
    };
    for later in [
        "kappa = [0, 0.3]",
        "eps_k = [1e-3, 1e-4]",
        "mean_field = [\"harmonic\", \"free_perimeter\"]",
        "dynamics = [\"overdamped\", \"quasistatic\"]",
        "tol = [1e-4, 1e-5]",
        "t_end = [10.0, 20.0]",
    ] {
        let s = seeds(later);
        assert_eq!(s[0], s[1], "{later}: shared packing");
    }
    for prep in [
        "phi = [0.86, 0.9]",
        "n = [100, 200]",
        "polydispersity = [0.1, 0.2]",
        "relax = [\"paper\", \"fire\"]",
    ] {
        let s = seeds(prep);
        assert_ne!(s[0], s[1], "{prep}: its own packing");
    }
}

/// Replica identity covers everything that shapes its tables (id scheme v2): an edited
/// output schedule or mechanics section, or a new sweep seed, makes new replicas.
#[test]
fn identity_covers_outputs_mechanics_and_seed() {
    let base = manifest("phi = [0.9]\nreplicas = 1", "[output]\nsnapshot_times = [0.0, 5.0]\n")
        .replace("n_min = 50", "n_min = 50\nt_end = 10.0");
    let id = |src: &str| expand(&parse("t.toml", src).unwrap()).unwrap()[0].run_id.clone();
    let a = id(&base);
    assert_eq!(a, id(&base), "deterministic");
    let edits = [
        base.replace("snapshot_times = [0.0, 5.0]", "snapshot_times = [0.0, 6.0]"),
        base.replace("[output]\n", "[output]\nn_log = 12\n"),
        base.replace("t_end = 10.0", "t_end = 11.0"),
        base.replace("seed = 7", "seed = 8"),
        format!("{base}[mechanics]\nages = [5.0]\nomega = {{ from = 0.01, to = 1.0, n = 4 }}\n"),
    ];
    for e in &edits {
        assert_ne!(a, id(e), "an edit that changes the tables changes the id:\n{e}");
    }
    let mech = |n: i64| format!("{base}[mechanics]\nages = [5.0]\nomega = {{ from = 0.01, to = 1.0, n = {n} }}\n");
    assert_ne!(id(&mech(4)), id(&mech(5)), "the ω grid is part of the identity");
}

#[test]
fn overrides_apply_where_they_match() {
    let extra = "[[override]]\nwhere = { kappa = 0 }\nset = { n = 3000 }\n";
    let m = parse("t.toml", &manifest("kappa = [0, 0.1]\nreplicas = 1", extra)).unwrap();
    let plan = expand(&m).unwrap();
    let n_of = |k: f64| plan.iter().find(|r| r.params.kappa == k).unwrap().params.n;
    assert_eq!(n_of(0.0), 3000);
    assert_eq!(n_of(0.1), 100);
}

#[test]
fn ids_and_seeds_survive_a_growing_grid() {
    let small = expand(&parse("t.toml", &manifest("phi = [0.86, 0.9]\nreplicas = 2", "")).unwrap()).unwrap();
    let big = expand(
        &parse(
            "t.toml",
            &manifest("phi = [0.84, 0.86, 0.88, 0.9]\nkappa = 0.1\nreplicas = 4", ""),
        )
        .unwrap(),
    )
    .unwrap();
    for r in &small {
        let same = big
            .iter()
            .find(|b| b.run_id == r.run_id)
            .expect("existing replica keeps its id");
        assert_eq!(same.seed, r.seed);
        assert_eq!(same.params, r.params);
    }
    // a different sweep seed changes seeds, and so identities (the tables differ)
    let other = expand(
        &parse(
            "t.toml",
            &manifest("phi = [0.86, 0.9]\nreplicas = 2", "").replace("seed = 7", "seed = 8"),
        )
        .unwrap(),
    )
    .unwrap();
    for (a, b) in small.iter().zip(&other) {
        assert_ne!(a.run_id, b.run_id);
        assert_ne!(a.seed, b.seed);
    }
}

#[test]
fn integer_and_float_spellings_are_one_value() {
    let m = parse("t.toml", &manifest("kappa = [0, 0.0, 1, 1.0]\nreplicas = 1", "")).unwrap();
    assert_eq!(m.axes[0].1, vec![AxisValue::Float(0.0), AxisValue::Float(1.0)]);
}

#[test]
fn ten_thousand_replicas_expand() {
    let m = parse(
        "t.toml",
        &manifest(
            "phi = { from = 0.82, to = 0.95, step = 0.001 }\nkappa = [0, 0.1, 0.5]\nreplicas = 25",
            "",
        ),
    )
    .unwrap();
    let plan = expand(&m).unwrap();
    assert_eq!(plan.len(), 131 * 3 * 25);
}

/// Replica identities are part of the data contract: a results directory is resumed by
/// them. The smoke sweep's ids and seeds under id scheme v2, pinned: a change here means
/// every existing results directory reruns, and it must be a deliberate, versioned one.
/// The default integrator moved from Heun to RKC2 (2026-12-24), which makes the smoke
/// sweep's replicas new ones with the same seeds (so the same packings); naming Heun gives
/// the earlier ids back, and they are what an earlier build's directory is recognised by.
#[test]
fn overdamped_ids_and_seeds_are_pinned() {
    use wetfoam::sweep::expand::id_under_the_heun_default;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/smoke.toml");
    let (m, src) = wetfoam::sweep::manifest::load(&path).unwrap();
    let plan = expand(&m).unwrap();
    assert_eq!(plan[0].run_id, PINNED_ID);
    assert_eq!(plan[0].seed, PINNED_SEED);
    assert_eq!(id_under_the_heun_default(&m, &plan[0]).as_deref(), Some(PINNED_HEUN_ID));
    let named = src.replacen("[model]\n", "[model]\nintegrator = \"heun\"\n", 1);
    let heun = parse("smoke.toml", &named).unwrap();
    let heun_plan = expand(&heun).unwrap();
    assert_eq!(heun_plan[0].run_id, PINNED_HEUN_ID);
    assert_eq!(heun_plan[0].seed, PINNED_SEED);
    // a manifest that names its integrator has no earlier default to be confused with
    assert_eq!(id_under_the_heun_default(&heun, &heun_plan[0]), None);
    let rkc = parse("smoke.toml", &named.replace("\"heun\"", "\"rkc\"")).unwrap();
    let rkc_plan = expand(&rkc).unwrap();
    assert_eq!(rkc_plan[0].run_id, PINNED_ID);
    assert_eq!(id_under_the_heun_default(&rkc, &rkc_plan[0]), None);
}

const PINNED_ID: &str = "0e691b927d265d40";
const PINNED_HEUN_ID: &str = "fd7a3eed5f7f2c04";
const PINNED_SEED: u64 = 10195416500054957005;

/// The cost that orders replicas and estimates times counts the [mechanics] solves: one
/// per age and frequency, each growing with N as the linear-response bench measured.
#[test]
fn cost_counts_the_mechanics_solves() {
    let base = manifest("phi = [0.9]\nreplicas = 1", "").replace("n_min = 50", "n_min = 50\nt_end = 10.0");
    let cost = |src: &str| {
        let r = &expand(&parse("t.toml", src).unwrap()).unwrap()[0];
        (r.cost(), r.probes)
    };
    let mech = |ages: &str, n: usize| {
        format!("{base}[mechanics]\nages = {ages}\nomega = {{ from = 0.01, to = 1.0, n = {n} }}\n")
    };
    let (plain, none) = cost(&base);
    assert_eq!(none, 0);
    let (one, p1) = cost(&mech("[5.0]", 8));
    let (three, p3) = cost(&mech("[0.0, 5.0, 10.0]", 8));
    assert_eq!((p1, p3), (8, 24));
    // each solve adds the same amount, on top of the coarsening
    let per = (one - plain) / 8.0;
    assert!(per > 0.0);
    assert!(
        ((three - plain) / 24.0 - per).abs() <= 1e-9 * per,
        "{one} {three} {plain}"
    );
    // and it grows as N^1.6 (the sparse solve's measured growth)
    let (big, _) = cost(&mech("[5.0]", 8).replace("n = 100\n", "n = 1000\n"));
    let (big_plain, _) = cost(&base.replace("n = 100\n", "n = 1000\n"));
    let ratio = ((big - big_plain) / 8.0) / per;
    assert!((ratio - 10f64.powf(1.6)).abs() < 1e-6 * ratio, "{ratio}");
}

/// The cost estimate follows the integrator: Heun's work per unit t* grows as 1/ε_K (its
/// step is its stability limit, which ε_K scales), RKC2's within the range its runs measured
/// (ε_K^-0.54 to ε_K^-0.75 per gas fraction, docs/jamming.md); at the default ε_K the two
/// are estimated alike.
#[test]
fn cost_follows_the_integrator() {
    let cost = |eps: f64, integrator: &str| {
        let src = manifest("phi = [0.9]\nreplicas = 1", "").replace(
            "n_min = 50",
            &format!("n_min = 50\neps_k = {eps:e}\nintegrator = \"{integrator}\""),
        );
        expand(&parse("t.toml", &src).unwrap()).unwrap()[0].cost()
    };
    let (heun, rkc) = (cost(1.25e-4, "heun"), cost(1.25e-4, "rkc"));
    assert!((rkc - heun).abs() <= 1e-12 * heun, "{heun} {rkc}");
    let heun_ratio = cost(1.25e-6, "heun") / heun;
    let rkc_ratio = cost(1.25e-6, "rkc") / rkc;
    assert!((heun_ratio - 100.0).abs() < 1e-9, "{heun_ratio}");
    assert!(
        (100f64.powf(0.54)..=100f64.powf(0.75)).contains(&rkc_ratio),
        "{rkc_ratio}"
    );
}

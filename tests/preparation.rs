//! The preparation reads exactly `preparation_parameters()` (and the seed): paired sweeps key
//! their seeds and the preparation cache on that list, so a parameter missing from it would
//! silently pair replicas whose packings differ. Every other parameter is changed here in
//! turn, and the prepared packing must stay the same to the bit.

use wetfoam::engine::params::ModelParams;
use wetfoam::engine::params::preparation_parameters;
use wetfoam::engine::prepare::prepare;

fn base() -> ModelParams {
    ModelParams {
        n: 60,
        n_min: 10,
        phi: 0.9,
        compress_time: 20.0,
        ..ModelParams::default()
    }
}

fn packing(p: &ModelParams) -> Vec<u64> {
    let (foam, prep) = prepare(p).expect("prepares");
    let mut bits = vec![foam.bx.lx.to_bits(), foam.bx.ly.to_bits(), prep.compress_steps as u64];
    for (q, r) in foam.pos.iter().zip(&foam.radius) {
        bits.extend([q[0].to_bits(), q[1].to_bits(), r.to_bits()]);
    }
    bits
}

/// Another valid value of a parameter, of the same type.
fn changed(key: &str, v: &toml::Value) -> toml::Value {
    use toml::Value::*;
    match v {
        Float(x) if *x == 0.0 => Float(100.0),
        Float(x) => Float(x * 1.5),
        Integer(i) => Integer(i + 1),
        Boolean(b) => Boolean(!b),
        String(s) => String(
            match (key, s.as_str()) {
                ("mean_field", _) => "arithmetic",
                ("removal", _) => "radius",
                ("dynamics", _) => "quasistatic",
                ("integrator", _) => "rkc",
                ("balance", _) => "lbfgs",
                ("error_norm", _) => "volume",
                ("relax", "paper") => "fire",
                ("relax", _) => "paper",
                _ => panic!("no alternative value known for `{key}` = {s:?}: add one here"),
            }
            .into(),
        ),
        other => panic!("`{key}`: unexpected value {other:?}"),
    }
}

#[test]
fn only_the_listed_parameters_shape_the_packing() {
    let p = base();
    let reference = packing(&p);
    let table = toml::Table::try_from(&p).unwrap();
    let listed = preparation_parameters();
    for &k in &listed {
        assert!(table.contains_key(k), "`{k}` is listed but is no parameter");
    }
    let mut tried = vec![];
    for (k, v) in &table {
        if k == "seed" || listed.contains(&k.as_str()) {
            continue;
        }
        let mut t = table.clone();
        t.insert(k.clone(), changed(k, v));
        let q: ModelParams = t.try_into().unwrap();
        q.validate()
            .unwrap_or_else(|e| panic!("`{k}` changed to an invalid value: {e}"));
        assert_eq!(packing(&q), reference, "changing `{k}` changed the prepared packing");
        tried.push(k.clone());
    }
    assert!(tried.len() >= 14, "only {tried:?} were tried");
    // and the listed ones that act on every packing do change it
    for k in [
        "n",
        "phi",
        "polydispersity",
        "phi_initial",
        "compress_time",
        "relax_dt",
        "relax",
    ] {
        let mut t = table.clone();
        t.insert(k.into(), changed(k, &table[k]));
        let q: ModelParams = t.try_into().unwrap();
        assert_ne!(packing(&q), reference, "`{k}` is listed but did not change the packing");
    }
    let other_seed = ModelParams { seed: 2, ..p };
    assert_ne!(packing(&other_seed), reference);
}

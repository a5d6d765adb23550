//! Per-replica fits: event times (τ_c from ⟨R⟩, ⟨R⟩_nr and N; the z = 4 crossing), the
//! late-time exponents α and ν, and the local slopes.

use super::coarsening::{
    TAU_C_FACTOR, coarsening_time, coarsening_time_from_count, exponents, late_window, local_slope, z_crossing,
};
use super::load::ReplicaData;
use super::lsq::t95;
use super::point::Group;
use super::rows::{event_row, obs_of, row};
use crate::store::fits::quantity;
use crate::store::fits::{FitRow, LocalSlope};

/// Why a replica has no α or ν: it never reached τ_c.
pub const NO_LATE_STATE: &str =
    "tau_c not reached: no late coarsening state, so no exponent (a slope here would read as one)";

/// Fit one replica: its rows go to `rows`, its local slopes to `slopes`, and the values its
/// grid point summarises to `g`.
pub(super) fn fit_replica(s: &ReplicaData, g: &mut Group, rows: &mut Vec<FitRow>, slopes: &mut Vec<LocalSlope>) {
    g.total += 1;
    let tc = coarsening_time(&s.ts.t, &s.ts.r);
    let tc_nr = coarsening_time(&s.ts.t, &s.ts.r_nr);
    let tc_n = coarsening_time_from_count(&s.ts.t, &s.ts.n);
    let m_tc = format!("first t* with <R> >= {TAU_C_FACTOR} <R>(0), interpolated in ln t*");
    let m_tc_n = format!("first t* with N <= N(0)/{TAU_C_FACTOR}^2, interpolated in ln t* (tau_c from the count)");
    for (q, v) in [
        (quantity::TAU_C, tc),
        (quantity::TAU_C_NR, tc_nr),
        (quantity::TAU_C_N, tc_n),
    ] {
        let r = event_row(q, s, v, if q == quantity::TAU_C_N { &m_tc_n } else { &m_tc });
        if let Some(v) = v {
            g.value(q, v);
        }
        g.event(q, obs_of(v, s));
        rows.push(r);
    }
    late_exponents(s, tc, g, rows);
    let (zc, below) = z_crossing(&s.ts.t, &s.ts.z);
    rows.push(event_row(quantity::Z_CROSS, s, zc, "first t* with z < 4, linear in t*"));
    g.event(quantity::Z_CROSS, obs_of(zc, s));
    rows.push(row(
        quantity::Z_BELOW_FRACTION,
        &s.key,
        &s.run_id,
        below,
        "fraction of the t* span with z < 4",
    ));
    g.value(quantity::Z_BELOW_FRACTION, below);
    g.value("crossed", if zc.is_some() { 1.0 } else { 0.0 });
    // an arrested replica (quasistatic, κ = 0) has unjammed for good, however little of
    // its run was left after the crossing
    g.value(quantity::ARRESTED, if s.end_reason == "arrested" { 1.0 } else { 0.0 });
    if let Some(v) = zc {
        g.value(quantity::Z_CROSS, v);
    }
    for (t, sr, sn) in local_slope(&s.ts.t, &s.ts.r, &s.ts.n) {
        slopes.push(LocalSlope {
            run_id: s.run_id.clone(),
            t_star: t,
            slope_r: sr,
            slope_n: sn,
        });
    }
}

/// α, ν and α + ν/D of one replica's late, coarsening state, from τ_c on.
fn late_exponents(s: &ReplicaData, tc: Option<f64>, g: &mut Group, rows: &mut Vec<FitRow>) {
    // α and ν are exponents of the late, coarsening state: a replica that never reached
    // τ_c (an arrested packing, or one cut off by t_end) has no such state, and a slope
    // fitted to it would read as an exponent (docs/model.md, "Derived quantities")
    let late = match tc {
        Some(tc) => exponents(&s.ts.t, &s.ts.r, &s.ts.n, s.n_min, late_window(tc, s.t_end)),
        None => Err(NO_LATE_STATE.to_string()),
    };
    match late {
        Ok(e) => {
            let method = "OLS of ln y on ln t* over t* >= max(3 tau_c, t_end/10), N >= n_min";
            for (q, f) in [(quantity::ALPHA, e.alpha), (quantity::NU, e.nu)] {
                let mut r = row(q, &s.key, &s.run_id, f.slope, method);
                r.stderr = f.se_slope;
                let h = t95(f.points - 2) * f.se_slope;
                (r.ci_low, r.ci_high) = (f.slope - h, f.slope + h);
                (r.window_lo, r.window_hi, r.gof) = (e.t_lo, e.t_hi, f.r2);
                g.value(q, f.slope);
                rows.push(r);
            }
            let c = e.alpha.slope + e.nu.slope / 2.0;
            let mut r = row(
                quantity::ALPHA_PLUS_NU_OVER_D,
                &s.key,
                &s.run_id,
                c,
                "alpha + nu/D (0 in a scaling state)",
            );
            r.stderr = (e.alpha.se_slope.powi(2) + (e.nu.se_slope / 2.0).powi(2)).sqrt();
            (r.window_lo, r.window_hi) = (e.t_lo, e.t_hi);
            g.value(quantity::ALPHA_PLUS_NU_OVER_D, c);
            rows.push(r);
        }
        Err(e) => {
            for q in [quantity::ALPHA, quantity::NU] {
                let mut r = row(q, &s.key, &s.run_id, f64::NAN, "OLS of ln y on ln t*");
                r.note = e.clone();
                rows.push(r);
            }
        }
    }
}

//! The fits and local-slopes tables. The fit layer fills these records; they are declared
//! here, with every other table, so that the schema has one home and data flows one way.

use super::table::Table;

/// The names of the fitted quantities (`FitRow::quantity`), declared once beside the table
/// that holds them; the fit layer writes them, report and compare read them.
pub mod quantity {
    /// τ_c: the first t* with ⟨R⟩ ≥ 1.5 ⟨R⟩(0) (`fit::coarsening`).
    pub const TAU_C: &str = "tau_c";
    /// τ_c from ⟨R⟩ over the non-rattlers.
    pub const TAU_C_NR: &str = "tau_c_nr";
    /// τ_c from N.
    pub const TAU_C_N: &str = "tau_c_n";
    /// The growth exponent α of ⟨R⟩ ∝ t*^α.
    pub const ALPHA: &str = "alpha";
    /// The decay exponent ν of N ∝ t*^−ν.
    pub const NU: &str = "nu";
    /// The first t* with z < 4.
    pub const Z_CROSS: &str = "z_cross";
    /// The fraction of t* with z < 4.
    pub const Z_BELOW_FRACTION: &str = "z_below_fraction";
    /// φ_c of the power-law divergence of τ_c.
    pub const PHI_C: &str = "phi_c";
    /// The highest φ whose replicas all reached τ_c.
    pub const PHI_C_BRACKET_LOW: &str = "phi_c_bracket_low";
    /// The lowest φ none of whose replicas reached τ_c.
    pub const PHI_C_BRACKET_HIGH: &str = "phi_c_bracket_high";
    /// The exponent β of the divergence of τ_c at φ_c.
    pub const BETA: &str = "beta";
    /// The exponent β that collapses the τ_r curves.
    pub const BETA_COLLAPSE: &str = "beta_collapse";
    /// The fraction of replicas with z < 4 at some t*.
    pub const JAMMING: &str = "jamming";
    /// The fraction of replicas that arrested (quasistatic).
    pub const ARREST_FRACTION: &str = "arrest_fraction";
    /// The gas fraction φ_a where arrest stops, from the arrest fractions.
    pub const ARREST_BOUNDARY: &str = "arrest_boundary";
    /// The fraction of replicas whose coarsening stopped, read off the record (every mode).
    pub const STOPPED_FRACTION: &str = "stopped_fraction";
    /// The gas fraction where that fraction falls through one half.
    pub const STOPPED_BOUNDARY: &str = "stopped_boundary";
    /// α + ν/d, which vanishes when gas is conserved in a scaling state.
    pub const ALPHA_PLUS_NU_OVER_D: &str = "alpha_plus_nu_over_d";
    /// Per replica: 1 when it arrested, else 0 (its point's mean is `ARREST_FRACTION`).
    pub const ARRESTED: &str = "arrested";
    /// The Kolmogorov–Smirnov distance between the pooled size distributions of two
    /// successive distribution times.
    pub const KS_SUCCESSIVE: &str = "ks_successive";
}

/// One fitted number. Grid-point rows have an empty `run_id` (null in the table); NaN is
/// written as null.
#[derive(Clone, Debug, PartialEq)]
pub struct FitRow {
    pub quantity: String,
    pub run_id: String,
    /// The grid point (runs.point_id); for a fit across φ the family's label without φ.
    pub point_id: String,
    pub phi: f64,
    pub kappa: f64,
    pub n: f64,
    pub eps_k: f64,
    pub value: f64,
    pub stderr: f64,
    pub ci_low: f64,
    pub ci_high: f64,
    pub n_replicas: u64,
    pub method: String,
    pub window_lo: f64,
    pub window_hi: f64,
    /// R² of a line fit, or the bootstrap size, as the method says (NaN when none).
    pub gof: f64,
    pub note: String,
    /// `value`, or `lower_bound` when the event (τ_c, a z crossing) was not seen: for a
    /// replica the t* it ended at, for a grid point the bound on the median.
    pub estimate: &'static str,
    /// Why a replica's event time is only a bound (its end_reason), or for a grid point the
    /// number of its replicas that are bounds ("" when none).
    pub censored_by: String,
    /// Largest change of the value when one gas fraction is left out of the fit (NaN when
    /// not computed).
    pub loo_shift: f64,
    /// The interval widened to hold every leave-one-φ-out estimate (NaN where not
    /// computed, and on a side the interval leaves open).
    pub ci_low_loo: f64,
    pub ci_high_loo: f64,
}

/// A row's 95% interval as text: `[lo, hi]`, with an open side (null, NaN here) shown
/// as open, or `–` when there is none.
pub fn interval_text(lo: f64, hi: f64, fmt: impl Fn(f64) -> String) -> String {
    match (lo.is_finite(), hi.is_finite()) {
        (true, true) => format!("[{}, {}]", fmt(lo), fmt(hi)),
        (true, false) => format!("[{}, open)", fmt(lo)),
        (false, true) => format!("(open, {}]", fmt(hi)),
        (false, false) => "–".into(),
    }
}

/// One centred local slope of one replica at one output time.
#[derive(Clone, Debug, PartialEq)]
pub struct LocalSlope {
    pub run_id: String,
    pub t_star: f64,
    pub slope_r: f64,
    pub slope_n: f64,
}

/// Local slopes per replica and time (results-schema/local_slopes.md).
pub fn local_slopes(slopes: &[LocalSlope]) -> Table {
    Table::new(
        "local_slopes",
        "Local slopes d ln<R>/d ln t* and d ln N/d ln t* per replica and time: has a scaling state been reached?",
    )
    .str(
        "run_id",
        "",
        "replica identity",
        slopes.iter().map(|s| s.run_id.as_str()),
    )
    .f64("t_star", "t*", "coarsening time", slopes.iter().map(|s| s.t_star))
    .f64(
        "slope_r",
        "",
        "d ln<R> / d ln t* (centred)",
        slopes.iter().map(|s| s.slope_r),
    )
    .f64(
        "slope_n",
        "",
        "d ln N / d ln t* (centred)",
        slopes.iter().map(|s| s.slope_n),
    )
}

/// The fits as a table (results-schema/fits.md).
pub fn fits(rows: &[FitRow]) -> Table {
    Table::new(
        "fits",
        "Fitted quantities in long form: per replica (run_id set) and per grid point (run_id null). Missing numbers are null.",
    )
    .str(
        "quantity",
        "",
        "what was fitted (see src/fit/mod.rs)",
        rows.iter().map(|r| r.quantity.as_str()),
    )
    .str_or_null("run_id", "", "replica, or null for a grid-point summary", rows.iter().map(|r| r.run_id.as_str()))
    .str_or_null(
        "point_id",
        "",
        "the grid point (runs.point_id); for a fit across phi (phi_c, beta, the bracket) the family of points it spans, the label without phi; null for a fit over the whole sweep",
        rows.iter().map(|r| r.point_id.as_str()),
    )
    .f64_or_null("phi", "", "target gas fraction (null when not a grouping key)", rows.iter().map(|r| r.phi))
    .f64_or_null("kappa", "", "κ (null when not a grouping key)", rows.iter().map(|r| r.kappa))
    .f64_or_null("n", "", "initial bubble count (null when not a grouping key)", rows.iter().map(|r| r.n))
    .f64_or_null("eps_k", "", "ε_K (null when not a grouping key)", rows.iter().map(|r| r.eps_k))
    .f64_or_null("value", "quantity's", "the estimate (null when the fit failed; note says why)", rows.iter().map(|r| r.value))
    .bool(
        "is_bound",
        "",
        "value is a lower bound, not an estimate (estimate = lower_bound): keep it out of means and pivots",
        rows.iter().map(|r| r.estimate == "lower_bound"),
    )
    .f64_or_null("stderr", "quantity's", "standard error (null when none)", rows.iter().map(|r| r.stderr))
    .f64_or_null("ci_low", "quantity's", "95% interval, low end (null when none, or open: the data set no bound on that side; note says why)", rows.iter().map(|r| r.ci_low))
    .f64_or_null("ci_high", "quantity's", "95% interval, high end (null when none, or open: the data set no bound on that side; note says why)", rows.iter().map(|r| r.ci_high))
    .count(
        "n_replicas",
        "",
        "replicas behind the value",
        rows.iter().map(|r| r.n_replicas),
    )
    .str(
        "method",
        "",
        "how it was computed",
        rows.iter().map(|r| r.method.as_str()),
    )
    .f64_or_null("window_lo", "t*", "fit window start (null when none)", rows.iter().map(|r| r.window_lo))
    .f64_or_null("window_hi", "t*", "fit window end (null when none)", rows.iter().map(|r| r.window_hi))
    .f64_or_null("gof", "", "R² of a line fit or bootstrap size, per method (null when none)", rows.iter().map(|r| r.gof))
    .str_or_null("note", "", "caveats: never reached, no window, classification (null when none)", rows.iter().map(|r| r.note.as_str()))
    .str(
        "estimate",
        "",
        "value, or lower_bound: the event (tau_c, tau_c_nr, tau_c_n, z_cross) was not seen; a replica's value is then the t* it ended at, a grid point's the bound on its median",
        rows.iter().map(|r| r.estimate),
    )
    .str_or_null("censored_by", "", "a replica's bound: why it ended first (t_end | n_min | arrested); a grid point or fit: how many of its replicas are bounds; null when none", rows.iter().map(|r| r.censored_by.as_str()))
    .f64_or_null("loo_shift", "quantity's", "phi_c and beta: the largest change when one gas fraction is left out (null otherwise)", rows.iter().map(|r| r.loo_shift))
    .f64_or_null(
        "ci_low_loo",
        "quantity's",
        "phi_c and beta: the 95% interval's low end, lowered to the smallest leave-one-phi-out estimate (null otherwise, and where the interval is open)",
        rows.iter().map(|r| r.ci_low_loo),
    )
    .f64_or_null(
        "ci_high_loo",
        "quantity's",
        "phi_c and beta: the 95% interval's high end, raised to the largest leave-one-phi-out estimate (null otherwise, and where the interval is open)",
        rows.iter().map(|r| r.ci_high_loo),
    )
}

/// The row of quantity `q` among a point's rows.
fn find<'a>(rs: &[&'a FitRow], q: &str) -> Option<&'a FitRow> {
    rs.iter().find(|r| r.quantity == q).copied()
}

/// A per-point quantity of the wide table and its four columns.
struct WideQuantity {
    quantity: &'static str,
    value: &'static str,
    ci_low: &'static str,
    ci_high: &'static str,
    is_bound: &'static str,
    unit: &'static str,
    doc: &'static str,
}

macro_rules! wide_quantities {
    ($($q:literal, $unit:literal, $doc:literal;)*) => {
        &[$(WideQuantity {
            quantity: $q,
            value: $q,
            ci_low: concat!($q, "_ci_low"),
            ci_high: concat!($q, "_ci_high"),
            is_bound: concat!($q, "_is_bound"),
            unit: $unit,
            doc: $doc,
        }),*]
    };
}

/// The per-point quantities of fits_wide, in column order.
const WIDE: &[WideQuantity] = wide_quantities![
    "tau_c", "t*", "coarsening time: first t* with <R> >= 1.5 <R>(0) (replica median, or a lower bound)";
    "tau_c_nr", "t*", "tau_c from <R> over non-rattlers";
    "tau_c_n", "t*", "tau_c from N";
    "alpha", "", "growth exponent of <R> (null where tau_c was not reached or no scaling window)";
    "nu", "", "decay exponent of N";
    "z_cross", "t*", "first t* with z < 4 (median, or a lower bound)";
    "z_below_fraction", "", "fraction of t* with z < 4";
    "jamming", "", "fraction of replicas with z < 4 at some t*";
    "arrest_fraction", "", "fraction of replicas that arrested (quasistatic)";
    "stopped_fraction", "", "fraction of replicas whose coarsening stopped by the end of the run (any mode: exchange per bubble below 1e-3 Rbar^2 per t* at the last record)";
];

/// fits.parquet's per-point rows turned wide: one row per grid point, a value, interval
/// and bound flag per quantity (null where the point has no such row), and the jamming
/// class as text. Rows are in the order of their first appearance in `rows`.
pub fn fits_wide(rows: &[FitRow]) -> Table {
    let mut points: Vec<(&str, Vec<&FitRow>)> = vec![];
    for r in rows
        .iter()
        .filter(|r| r.run_id.is_empty() && !r.point_id.is_empty() && r.phi.is_finite())
    {
        match points.iter_mut().find(|(p, _)| *p == r.point_id) {
            Some((_, v)) => v.push(r),
            None => points.push((r.point_id.as_str(), vec![r])),
        }
    }
    let key = |f: fn(&FitRow) -> f64| points.iter().map(move |(_, rs)| f(rs[0])).collect::<Vec<_>>();
    let mut t = Table::new(
        "fits_wide",
        "The per-point rows of fits.parquet, one row per grid point: value, 95% interval and bound flag of each quantity (null where not fitted).",
    )
    .str("point_id", "", "the grid point (runs.point_id)", points.iter().map(|(p, _)| *p))
    .f64_or_null("phi", "", "target gas fraction", key(|r| r.phi))
    .f64_or_null("kappa", "", "κ", key(|r| r.kappa))
    .f64_or_null("n", "", "initial bubble count (null when not a grouping key)", key(|r| r.n))
    .f64_or_null("eps_k", "", "ε_K (null when not a grouping key)", key(|r| r.eps_k))
    .count(
        "n_replicas",
        "",
        "replicas of the point (the largest count behind any of its quantities)",
        points.iter().map(|(_, rs)| rs.iter().map(|r| r.n_replicas).max().unwrap_or(0)),
    )
    .str_or_null(
        "jamming_class",
        "",
        "stays_jammed | unjams | fluctuates (null when not classified)",
        points
            .iter()
            .map(|(_, rs)| find(rs, quantity::JAMMING).map_or("", |r| r.note.as_str())),
    );
    for w in WIDE {
        let get = |f: fn(&FitRow) -> f64| {
            points
                .iter()
                .map(|(_, rs)| find(rs, w.quantity).map_or(f64::NAN, f))
                .collect::<Vec<_>>()
        };
        t = t
            .f64_or_null(w.value, w.unit, w.doc, get(|r| r.value))
            .f64_or_null(
                w.ci_low,
                w.unit,
                "95% interval, low end (null when none or open)",
                get(|r| r.ci_low),
            )
            .f64_or_null(
                w.ci_high,
                w.unit,
                "95% interval, high end (null when none or open)",
                get(|r| r.ci_high),
            )
            .opt_bool(
                w.is_bound,
                "",
                "the value is a lower bound (null where the point has no such row)",
                points
                    .iter()
                    .map(|(_, rs)| find(rs, w.quantity).map(|r| r.estimate == "lower_bound")),
            );
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The wide table's quantities (literals, for its column names) are the declared
    /// quantity names, in this order: renaming one in `quantity` fails here.
    #[test]
    fn wide_quantities_are_the_declared_ones() {
        use quantity::*;
        let declared = [
            TAU_C,
            TAU_C_NR,
            TAU_C_N,
            ALPHA,
            NU,
            Z_CROSS,
            Z_BELOW_FRACTION,
            JAMMING,
            ARREST_FRACTION,
            STOPPED_FRACTION,
        ];
        let wide: Vec<&str> = WIDE.iter().map(|w| w.quantity).collect();
        assert_eq!(wide, declared);
    }
}

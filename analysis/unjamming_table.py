"""Where coarsening stops (docs/jamming.md): per grid point, how its replicas ended, when
they arrested, how many stopped coarsening by the record's rule (either mode), and the
state they ended in; then the fitted boundaries from fits.parquet (`arrest_boundary`,
quasistatic replicas; `stopped_boundary`, every replica).

Usage: python3 analysis/unjamming_table.py results/unjamming-size
Needs `wetfoam fit DIR` first. Prints Markdown tables.
"""
import sys
from pathlib import Path

import polars as pl

d = Path(sys.argv[1] if len(sys.argv) > 1 else "results/unjamming-size")
runs = pl.read_parquet(d / "runs.parquet")
# a row whose completion record is gone is stale (rerun); failed replicas are shown apart
records = {p.stem for p in (d / "runs").glob("*.parquet")}
runs = runs.filter(pl.col("run_id").is_in(list(records)))
ts = pl.read_parquet(str(d / "timeseries" / "*.parquet"))
first = ts.sort("t_star").group_by("run_id").first().select("run_id", pl.col("mean_r").alias("r0"))
last = ts.sort("t_star").group_by("run_id").last().select(
    "run_id", "mean_r", pl.col("n").alias("n_end"), "z", "rattler_fraction"
)
per = runs.join(first, on="run_id").join(last, on="run_id", how="left")
per = per.with_columns((pl.col("mean_r") / pl.col("r0")).alias("r_ratio"))
table = (
    per.group_by("point_id")
    .agg(
        # the point without its φ: the family of points a boundary is fitted across
        pl.col("point_id").first().str.replace(r"\s*phi=[^ ]*", "").alias("family"),
        pl.col("n").first().alias("N"),
        pl.col("phi").first(),
        pl.len().alias("replicas"),
        (pl.col("status") == "failed").sum().alias("failed"),
        (pl.col("end_reason") == "arrested").sum().alias("arrested"),
        (pl.col("end_reason") == "n_min").sum().alias("n_min"),
        (pl.col("end_reason") == "t_end").sum().alias("t_end"),
        (pl.col("end_reason") == "box_limit").sum().alias("box_limit"),
        pl.col("t_star_arrest").median().alias("t_arrest_median"),
        pl.col("t_star_final").median().alias("t_final_median"),
        pl.col("r_ratio").filter(pl.col("status") == "done").mean().alias("r_end_over_r0"),
        pl.col("n_end").filter(pl.col("status") == "done").mean().alias("n_end"),
        pl.col("z").filter(pl.col("status") == "done").mean().alias("z_end"),
        pl.col("rattler_fraction").filter(pl.col("status") == "done").mean().alias("rattlers_end"),
        pl.col("wall_seconds").mean().alias("wall_s"),
    )
    .sort("family", "N", "phi")
)
fits = pl.read_parquet(d / "fits.parquet").filter(pl.col("run_id").is_null())
tau = fits.filter(pl.col("quantity") == "tau_c").select(
    "point_id", pl.col("value").alias("tau_c"), pl.col("estimate").alias("tau_c_is")
)
table = table.join(tau, on="point_id", how="left")
stopped = fits.filter(pl.col("quantity") == "stopped_fraction").select(
    "point_id", (pl.col("value") * pl.col("n_replicas")).round().cast(pl.Int64).alias("stopped")
)
table = table.join(stopped, on="point_id", how="left")


def fmt(x, spec):
    return "–" if x is None else format(x, spec)


cols = ["family", "N", "φ", "replicas", "arrested", "stopped", "n_min", "t_end", "box limit", "failed", "t_arrest (median of those arrested)",
        "⟨R⟩/⟨R⟩0 at end", "N at end", "z at end", "rattler fraction at end", "τ_c", "wall s per replica"]
print("| " + " | ".join(cols) + " |")
print("|" + "---|" * len(cols))
for r in table.iter_rows(named=True):
    tau_c = "–" if r["tau_c"] is None else ("≥ " if r["tau_c_is"] == "lower_bound" else "") + f"{r['tau_c']:.1f}"
    print("| " + " | ".join([
        r["family"] or "–", str(r["N"]), f"{r['phi']:.3g}", str(r["replicas"]), str(r["arrested"]), fmt(r["stopped"], "d"), str(r["n_min"]),
        str(r["t_end"]), str(r["box_limit"]), str(r["failed"]), fmt(r["t_arrest_median"], ".1f"), fmt(r["r_end_over_r0"], ".3f"),
        fmt(r["n_end"], ".0f"), fmt(r["z_end"], ".2f"), fmt(r["rattlers_end"], ".3f"), tau_c,
        fmt(r["wall_s"], ".0f"),
    ]) + " |")
print()
print("| family | quantity | value | 95% interval | note |")
print("|---|---|---|---|---|")
for r in fits.filter(pl.col("quantity").is_in(["arrest_boundary", "stopped_boundary"])).iter_rows(named=True):
    v = "–" if r["value"] is None else f"{r['value']:.4f}"
    # a side the data do not bound is null (open), as `wetfoam fit` writes it
    side = lambda x: "open" if x is None else f"{x:.4f}"
    ci = "–" if r["ci_low"] is None and r["ci_high"] is None else f"[{side(r['ci_low'])}, {side(r['ci_high'])}]"
    print(f"| {r['point_id'] or '–'} | {r['quantity']} | {v} | {ci} | {r['note']} |")

"""Load a mechanics sweep (moduli and mechanics part files) with polars and print, per
(phi, age), the mean relaxation time and static modulus; checks that every state with a
response has its full G*(omega) curve.

Usage: python3 analysis/load_mechanics.py results/smoke-mechanics
"""
import sys
from pathlib import Path

import polars as pl

d = Path(sys.argv[1] if len(sys.argv) > 1 else "results/smoke-mechanics")
runs = pl.read_parquet(d / "runs.parquet").select("run_id", "phi", "kappa")
mech = pl.scan_parquet(str(d / "mechanics" / "*.parquet")).collect()
mod = pl.scan_parquet(str(d / "moduli" / "*.parquet")).collect()
assert mech.height > 0 and mod.height > 0
ok = mech.filter(pl.col("error").is_null())
per_state = mod.group_by("run_id", "t_star").len()
assert per_state.height == ok.height, (per_state.height, ok.height)
assert per_state["len"].n_unique() == 1, "every state has the same frequency grid"
summary = (
    ok.join(runs, on="run_id")
    .group_by("phi", "t_star")
    .agg(pl.col("tau_r").mean(), pl.col("g_static").mean(), pl.col("z").mean(), pl.len().alias("replicas"))
    .sort("phi", "t_star")
)
print(summary)

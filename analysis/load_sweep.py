"""Load a sweep's results directory with polars and with pandas/pyarrow, join the time
series to the runs table on run_id, and print mean <R> at the last time per (phi, kappa).

Usage: python3 analysis/load_sweep.py results/smoke
Exits non-zero when a table is missing or empty, or when polars and pandas disagree.
"""
import sys
from pathlib import Path

import pandas as pd
import polars as pl
import pyarrow.dataset as ds
import pyarrow.parquet as pq

d = Path(sys.argv[1] if len(sys.argv) > 1 else "results/smoke")
runs_file = d / "runs.parquet"
meta = pq.read_metadata(runs_file).metadata
assert meta[b"wetfoam.schema_version"] == b"4", meta

# polars: lazy scan over the per-replica part files
ts = pl.scan_parquet(str(d / "timeseries" / "*.parquet"))
runs = pl.scan_parquet(runs_file).select("run_id", "phi", "kappa", "status", "seed", "git_commit")
last_pl = (
    ts.join(runs, on="run_id")
    .sort("t_star")
    .group_by("run_id")
    .last()
    .group_by("phi", "kappa")
    .agg(pl.col("mean_r").mean().alias("mean_r_last"), pl.len().alias("replicas"), pl.col("t_star").max())
    .sort("phi", "kappa")
    .collect()
)

# pandas through a pyarrow dataset
ts_pd = ds.dataset(str(d / "timeseries"), format="parquet").to_table().to_pandas()
runs_pd = pd.read_parquet(runs_file)
assert runs_pd["run_id"].is_unique, "a replica appears twice in runs"
assert (runs_pd["status"] == "done").all(), runs_pd[runs_pd["status"] != "done"][["run_id", "error"]]
j = ts_pd.merge(runs_pd[["run_id", "phi", "kappa"]], on="run_id", validate="many_to_one")
last_pd = (
    j.sort_values("t_star").groupby("run_id").tail(1).groupby(["phi", "kappa"])["mean_r"].mean().reset_index().sort_values(["phi", "kappa"])
)
assert len(last_pd) == last_pl.height > 0
assert (abs(last_pd["mean_r"].to_numpy() - last_pl["mean_r_last"].to_numpy()) < 1e-15).all(), "polars and pandas disagree"

for name in ["distributions", "histograms", "snapshots"]:
    n = pl.scan_parquet(str(d / name / "*.parquet")).select(pl.len()).collect().item()
    assert n > 0, f"{name} is empty"
if (d / "fits.parquet").exists():
    fits = pl.read_parquet(d / "fits.parquet")
    assert fits.height > 0
    print(fits.filter(pl.col("run_id").is_null() & (pl.col("quantity") == "alpha")).select("phi", "kappa", "value", "stderr", "note"))
print(last_pl)

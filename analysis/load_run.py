"""Load one `wetfoam run` output directory with pandas/pyarrow and with polars, join the
time series to the runs table on run_id, and print a short summary. A run writes the layout
of a sweep (a one-point dataset): the same globs read both.

Usage: python3 analysis/load_run.py DIR
Fails (non-zero exit) when a table is missing, empty, or the two libraries disagree.
"""
import sys
from pathlib import Path

import pandas as pd
import polars as pl
import pyarrow.parquet as pq

d = Path(sys.argv[1])
parts = sorted((d / "timeseries").glob("*.parquet"))
assert len(parts) == 1, f"{d}: expected one run's time series, found {len(parts)}"
md = pq.read_metadata(parts[0]).metadata
assert md[b"wetfoam.schema_version"] == b"4", md

ts = pd.read_parquet(d / "timeseries")
runs = pd.read_parquet(d / "runs.parquet")
dist = pd.read_parquet(d / "distributions")
snap = pd.read_parquet(d / "snapshots")
for name, t in [("timeseries", ts), ("runs", runs), ("distributions", dist), ("snapshots", snap)]:
    assert len(t) > 0, f"{name} is empty"
j = ts.merge(runs[["run_id", "phi", "kappa", "end_reason"]], on="run_id")
assert len(j) == len(ts)
last = j.sort_values("t_star").groupby(["phi", "kappa"]).tail(1)

pts = (
    pl.scan_parquet(d / "timeseries" / "*.parquet")
    .join(pl.scan_parquet(d / "runs.parquet").select("run_id", "phi", "kappa"), on="run_id")
    .sort("t_star")
    .group_by("phi", "kappa")
    .agg(pl.col("mean_r").last(), pl.col("t_star").last())
    .collect()
)
assert pts.height == len(last)
assert abs(pts["mean_r"][0] - last["mean_r"].iloc[0]) == 0.0, "pandas and polars disagree"
# distributions are R/<R>: their mean is 1 at each time
m = dist.groupby("t_star")["r_over_mean"].mean()
assert ((m - 1).abs() < 1e-12).all(), m
print(last[["phi", "kappa", "t_star", "n", "mean_r", "z", "volume_drift", "end_reason"]].to_string(index=False))

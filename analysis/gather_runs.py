"""Gather single-run directories (`wetfoam run --out DIR`) into one results directory that
`wetfoam fit` and `wetfoam report` read: a run already has a sweep's layout, so its part
files are copied as they are and runs.parquet holds every run.

Usage: python3 analysis/gather_runs.py RUNS_ROOT OUT_DIR
"""
import shutil
import sys
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

PARTS = ["runs", "timeseries", "distributions", "histograms", "snapshots"]

root, out = Path(sys.argv[1]), Path(sys.argv[2])
runs = []
for params in sorted(root.rglob("params.toml")):
    d = params.parent
    if not (d / "runs.parquet").exists():
        continue  # unfinished
    for sub in PARTS:
        for f in sorted((d / sub).glob("*.parquet")):
            (out / sub).mkdir(parents=True, exist_ok=True)
            shutil.copyfile(f, out / sub / f.name)
    runs.append(pq.read_table(d / "runs.parquet"))
if not runs:
    sys.exit(f"{root}: no finished run below it")
pq.write_table(pa.concat_tables(runs), out / "runs.parquet", compression="zstd")
print(f"{len(runs)} runs gathered into {out}")

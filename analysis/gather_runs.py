"""Gather single-run directories (`wetfoam run --out DIR`) into one sweep-layout directory
that `wetfoam fit` reads: runs.parquet with every run, timeseries/<run_id>.parquet.

Usage: python3 analysis/gather_runs.py RUNS_ROOT OUT_DIR
"""
import shutil
import sys
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

root, out = Path(sys.argv[1]), Path(sys.argv[2])
(out / "timeseries").mkdir(parents=True, exist_ok=True)
runs = []
for r in sorted(root.rglob("runs.parquet")):
    t = pq.read_table(r)
    run_id = t.column("run_id")[0].as_py()
    shutil.copyfile(r.parent / "timeseries.parquet", out / "timeseries" / f"{run_id}.parquet")
    runs.append(t)
if not runs:
    sys.exit(f"{root}: no runs.parquet below it")
pq.write_table(pa.concat_tables(runs), out / "runs.parquet", compression="zstd")
print(f"{len(runs)} runs gathered into {out}")

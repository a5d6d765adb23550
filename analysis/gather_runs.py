"""Gather single-run directories (`wetfoam run --out DIR`) into one results directory that
`wetfoam fit` and `wetfoam report` read: a run already has a sweep's layout, so its part
files are copied as they are and runs.parquet holds every run. Each single run records
its grid point as "(single point)"; here the point becomes the parameters that vary
between the gathered runs (as `phi=0.9`, in a sweep's spelling), so that `fit` groups the
runs of one point and never pools two.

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
table = pa.concat_tables(runs)
AXES = ["dynamics", "eps_k", "n", "kappa", "phi"]


def spelled(v):
    # as the runs table's point_id spells values: integers and floats in their shortest form
    return f"{v:g}" if isinstance(v, float) and v == int(v) and abs(v) >= 1 else str(v)


varying = [a for a in AXES if len(set(table.column(a).to_pylist())) > 1]
cols = {a: table.column(a).to_pylist() for a in varying}
points = [" ".join(f"{a}={spelled(cols[a][i])}" for a in varying) or "(single point)" for i in range(table.num_rows)]
table = table.set_column(table.schema.get_field_index("point_id"), table.schema.field("point_id"), pa.array(points, pa.string()))
pq.write_table(table, out / "runs.parquet", compression="zstd")
print(f"{len(runs)} runs gathered into {out}")

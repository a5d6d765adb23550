"""Load every table of a results directory by a plain glob, with no reader options, in
polars, pandas, pyarrow.dataset and duckdb, and check that the four agree; then check the
conventions a reader relies on: missing values are nulls (not NaN or ""), and differences
of counts are signed.

    python3 analysis/check_tables.py results/smoke

Exits non-zero (an AssertionError naming the table) when a check fails.
"""

import glob
import sys
from pathlib import Path

import duckdb
import pandas as pd
import polars as pl
import pyarrow.dataset as ds

d = Path(sys.argv[1] if len(sys.argv) > 1 else "results/smoke")

# one glob per table: a sweep's part folders (runs/ holds the completion records, whose
# assembled table is runs.parquet), and the files written next to them
skip = {"runs", "preparations", "checkpoints", "manifests", "report"}
patterns = {
    p.name: str(p / "*.parquet")
    for p in sorted(d.iterdir())
    if p.is_dir() and p.name not in skip and glob.glob(str(p / "*.parquet"))
}
for f in ["runs.parquet", "fits.parquet", "local_slopes.parquet"]:
    if (d / f).exists():
        patterns[f.removesuffix(".parquet")] = str(d / f)
assert "timeseries" in patterns and "runs" in patterns, f"{d}: not a results directory ({sorted(patterns)})"

for name, pattern in sorted(patterns.items()):
    a = pl.read_parquet(pattern)
    b = pd.concat([pd.read_parquet(f) for f in sorted(glob.glob(pattern))], ignore_index=True)
    c = ds.dataset(glob.glob(pattern), format="parquet").to_table()
    e = duckdb.sql(f"SELECT * FROM read_parquet('{pattern}')").arrow()
    if hasattr(e, "read_all"):  # duckdb 1.4+ returns a record-batch reader
        e = e.read_all()
    rows = {"polars": a.height, "pandas": len(b), "pyarrow.dataset": c.num_rows, "duckdb": e.num_rows}
    assert len(set(rows.values())) == 1, f"{name}: readers disagree on the row count {rows}"
    assert a.columns == list(b.columns) == c.column_names == e.column_names, f"{name}: readers disagree on the columns"
    # missing values are nulls: no NaN in any float column, no "" in any text column
    for col in a.columns:
        s = a[col]
        if s.dtype in (pl.Float64, pl.Float32):
            nan = s.is_nan().sum()
            assert nan == 0, f"{name}.{col}: {nan} NaN values (a missing value must be null)"
        if s.dtype == pl.Utf8:
            empty = (s == "").sum()
            assert empty == 0, f"{name}.{col}: {empty} empty strings (a missing value must be null)"
        # counts are signed; only identities (a seed, a bubble's index) are unsigned
        unsigned = s.dtype in (pl.UInt8, pl.UInt16, pl.UInt32, pl.UInt64)
        assert not unsigned or col in ("seed", "bubble"), f"{name}.{col} is {s.dtype}: counts must be Int64"
    # null counts agree between readers
    nulls_pl = {col: a[col].null_count() for col in a.columns}
    nulls_pa = {col: c.column(col).null_count for col in c.column_names}
    assert nulls_pl == nulls_pa, f"{name}: polars and pyarrow disagree on nulls"
    print(f"{name:<14} {a.height:>7} rows  {len(a.columns):>3} columns  {sum(nulls_pl.values()):>6} nulls  (4 readers agree)")

# differences of counts go negative in pandas (no unsigned wrap-around)
runs = pd.read_parquet(patterns["runs"])
lost = runs["n_final"] - runs["n"]
assert (lost <= 0).all() and (lost < 0).any() and lost.min() > -(2**40), f"n_final - n: {lost.tolist()}"
print(f"runs: n_final - n in pandas ranges over [{lost.min()}, {lost.max()}]")

if "fits" in patterns:
    fits = pl.read_parquet(patterns["fits"])
    point = fits.filter(pl.col("run_id").is_null())
    assert point.height > 0, "fits: grid-point rows must have a null run_id"
    assert fits.filter(pl.col("quantity") == "alpha", pl.col("run_id").is_not_null()).height > 0
    print(f"fits: {point.height} grid-point rows (run_id null), {fits.height - point.height} replica rows")

"""Checks of the `wetfoam` Python package against real results directories, each compared
with a second way of reading the same files (pyarrow on the part files directly).

Usage: python3 python/tests/check_package.py RESULTS_DIR [MECHANICS_DIR]
(CI runs it on results/smoke and results/smoke-mechanics after `pip install ./python`.)
"""

import shutil
import sys
import tempfile
from pathlib import Path

import pyarrow.compute as pc
import pyarrow.parquet as pq

import wetfoam


def check_sweep(d: Path):
    r = wetfoam.open(d)
    records = {p.stem for p in (d / "runs").glob("*.parquet")}
    runs = r.runs()
    assert set(runs["run_id"].to_pylist()) <= records, "a row without its completion record"
    assert runs.num_rows == len(records), (runs.num_rows, len(records))

    ts = r.timeseries()
    direct = [pq.read_table(p) for p in sorted((d / "timeseries").glob("*.parquet")) if p.stem in records]
    assert ts.num_rows == sum(t.num_rows for t in direct), "rows lost or duplicated by the join"
    names = ts.column_names
    assert not any(n.endswith(("_x", "_y")) for n in names), names
    assert "n" in names and "n_initial" in names and "point_id" in names, names
    # the table's n is the current count, n_initial that of runs
    by_run = dict(zip(runs["run_id"].to_pylist(), runs["n"].to_pylist()))
    for rid, n0 in zip(ts["run_id"].to_pylist(), ts["n_initial"].to_pylist()):
        assert by_run[rid] == n0
    # row order: the part files' (t* non-decreasing within each replica)
    last = {}
    for rid, t in zip(ts["run_id"].to_pylist(), ts["t_star"].to_pylist()):
        assert t >= last.get(rid, -1.0), (rid, t)
        last[rid] = t

    # scaled lengths are lengths over R̄, checked against the raw columns
    s = r.timeseries(scaled=True)
    raw = pc.divide(ts["mean_r"], ts["mean_radius"]).to_pylist()
    assert all(abs(a - b) <= 1e-12 * max(1.0, abs(b)) for a, b in zip(s["mean_r"].to_pylist(), raw))
    assert r.units("timeseries")["mean_r"][0] == "length"

    # units: the same as the field metadata
    schema = pq.read_schema(sorted((d / "timeseries").glob("*.parquet"))[0])
    u = r.units("timeseries")
    for f in schema:
        assert u[f.name][0] == (f.metadata or {}).get(b"unit", b"").decode()

    if (d / "fits.parquet").is_file():
        f = r.fits()
        assert f["is_bound"].to_pylist() == [e == "lower_bound" for e in f["estimate"].to_pylist()]
        w = r.fits(wide=True)
        # no lower bound reads as a value in the wide table
        bounds = f.filter(pc.and_(pc.is_null(f["run_id"]), f["is_bound"]))
        for q, p in zip(bounds["quantity"].to_pylist(), bounds["point_id"].to_pylist()):
            if q in w.column_names:
                vals = [v for v, pp in zip(w[q].to_pylist(), w["point_id"].to_pylist()) if pp == p]
                estimates = f.filter(
                    pc.and_(pc.equal(f["quantity"], q), pc.and_(pc.equal(f["point_id"], p), pc.invert(f["is_bound"])))
                )
                if estimates.num_rows == 0:
                    assert all(v is None for v in vals), (q, p, vals)

    # backends agree
    pd_ts = wetfoam.open(d, backend="pandas").timeseries()
    pl_ts = wetfoam.open(d, backend="polars").timeseries()
    assert pd_ts.shape == (ts.num_rows, ts.num_columns) == pl_ts.shape
    # pandas keeps the units in attrs (it drops the field metadata)
    assert pd_ts.attrs["units"]["mean_r"] == "length" and pd_ts.attrs["units"]["t_star"] == "t*"
    assert wetfoam.open(d, backend="pandas").timeseries(scaled=True).attrs["units"]["mean_r"] == "R̄"

    # a replica whose completion record was removed (to rerun it) is left out
    with tempfile.TemporaryDirectory() as tmp:
        c = Path(tmp) / "copy"
        shutil.copytree(d, c)
        gone = runs["run_id"][0].as_py()
        (c / "runs" / f"{gone}.parquet").unlink()
        rc = wetfoam.open(c)
        assert gone not in rc.runs()["run_id"].to_pylist()
        assert gone not in rc.timeseries()["run_id"].to_pylist()
    try:
        wetfoam.open(d / "timeseries")
    except FileNotFoundError:
        pass
    else:
        raise AssertionError("a table folder opened as a results directory")
    print(f"wetfoam package on {d}: {runs.num_rows} replicas, {ts.num_rows} time-series rows: ok")


def check_mechanics(d: Path):
    r = wetfoam.open(d)
    m = r.moduli()
    direct = sum(pq.read_table(p).num_rows for p in (d / "moduli").glob("*.parquet"))
    assert m.num_rows == direct, (m.num_rows, direct)
    assert "point_id" in m.column_names
    r.mechanics()
    print(f"wetfoam package on {d}: {m.num_rows} moduli rows: ok")


if __name__ == "__main__":
    check_sweep(Path(sys.argv[1]))
    if len(sys.argv) > 2:
        check_mechanics(Path(sys.argv[2]))

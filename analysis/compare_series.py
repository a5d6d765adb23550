"""Compare the time series of two or more results directories of the same manifest, point by
point (point_id), against the first directory as the reference.

Usage: python3 analysis/compare_series.py REF DIR [DIR ...] [--from T] [--quantities n,z,rr]

For each grid point and each output time at or after --from (default 0) that every
directory reached with at least 3 replicas, it prints each directory's replica mean of N, z
and <R>/<R>(0) ("rr"), and the difference from the reference in combined standard errors,
sqrt(se_ref² + se_dir²). The directories' replicas start from the same packings where the
manifest pairs them, so early differences are smaller than independent noise; the combined
standard error treats them as independent, which overstates the noise there. Ends with the
relaxation iterations (quasistatic) and accepted steps each directory spent per point.
"""
import argparse
from pathlib import Path

import numpy as np
import pandas as pd


def load(d: Path) -> pd.DataFrame:
    runs = pd.read_parquet(d / "runs.parquet", columns=["run_id", "point_id", "status"])
    runs = runs[runs["status"] == "done"]
    ts = pd.read_parquet(d / "timeseries")
    ts = ts.merge(runs[["run_id", "point_id"]], on="run_id", validate="many_to_one")
    first = ts.sort_values("t_star").groupby("run_id")["mean_r"].first()
    ts["rr"] = ts["mean_r"] / ts["run_id"].map(first)
    # output times are the same schedule in every directory; round away print noise
    ts["t"] = ts["t_star"].round(6)
    return ts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--from", dest="t_from", type=float, default=0.0)
    ap.add_argument("--quantities", default="n,z,rr")
    a = ap.parse_args()
    if len(a.dirs) < 2:
        ap.error("give a reference and at least one directory to compare")
    qs = a.quantities.split(",")
    data = {d: load(d) for d in a.dirs}
    ref = a.dirs[0]
    names = [d.name for d in a.dirs]
    for point, g_ref in data[ref].groupby("point_id"):
        per = {d: data[d][data[d]["point_id"] == point] for d in a.dirs}
        reps = {d.name: per[d]["run_id"].nunique() for d in a.dirs}
        print(f"\n{point}  replicas {reps}")
        print("t*       " + "  ".join(f"{q}: " + " / ".join(names) for q in qs))
        for t, rows_ref in g_ref[g_ref["t"] >= a.t_from].groupby("t"):
            rows = {d: per[d][per[d]["t"] == t] for d in a.dirs}
            if any(len(r) < 3 for r in rows.values()):
                continue
            cells = []
            for q in qs:
                r0 = rows_ref[q].dropna()
                parts = [f"{r0.mean():.4g}"]
                for d in a.dirs[1:]:
                    r = rows[d][q].dropna()
                    se = np.sqrt(r0.var() / len(r0) + r.var() / len(r))
                    z = (r.mean() - r0.mean()) / se if se > 0 else 0.0
                    parts.append(f"{r.mean():.4g} ({z:+.1f})")
                cells.append(" / ".join(parts))
            print(f"{t:<8.4g} " + "  ".join(cells))
        work = []
        for d in a.dirs:
            p = per[d]
            work.append(f"{d.name}: {p['relax_iterations'].sum() / 1e6:.2f} M iterations, {p['steps_accepted'].sum()} steps")
        print("work     " + "; ".join(work))


if __name__ == "__main__":
    main()

"""Summarise the ε_K convergence study (docs/eps_k-convergence.md).

Usage: python3 analysis/eps_k_study.py [results/eps-k-study]

Reads the results directory of `wetfoam sweep sweeps/eps-k-study.toml` (runs.parquet joined
with timeseries/*.parquet); one table per state (φ, κ).

For each case and ε_K: mean, replica standard deviation and standard error of the mean of
⟨R⟩/⟨R⟩(0) and z at the common output times (those every replica of both ε_K reached).
Each ε_K is compared with the next smaller one by the largest deviation of the means:
- in units of the replica noise sqrt(sd_a² + sd_b²) (the spread of a difference of two
  single replicas): "agrees" when below 2 for both ⟨R⟩ and z;
- in units of the standard error of the difference of the means (shown for reference; it
  shrinks with more replicas and flags systematic shifts smaller than replica noise).
"""
import sys
from pathlib import Path

import numpy as np
import pandas as pd

root = Path(sys.argv[1] if len(sys.argv) > 1 else "results/eps-k-study")


def load(root: Path) -> pd.DataFrame:
    runs = pd.read_parquet(root / "runs.parquet")
    runs = runs[runs["status"] == "done"][["run_id", "phi", "kappa", "eps_k", "replica"]]
    ts = pd.concat([pd.read_parquet(p) for p in sorted((root / "timeseries").glob("*.parquet"))], ignore_index=True)
    # the inner join keeps the replicas of the current manifest only
    df = ts.merge(runs, on="run_id", validate="many_to_one").sort_values(["run_id", "t_star"])
    df["seed"] = df["replica"]
    df["r_rel"] = df["mean_r"] / df.groupby("run_id")["mean_r"].transform("first")
    return df


def stats(df: pd.DataFrame, col: str) -> pd.DataFrame:
    g = df.groupby(["eps_k", "t_star"])[col]
    out = pd.DataFrame({"mean": g.mean(), "sd": g.std(ddof=1), "se": g.std(ddof=1) / np.sqrt(g.count()), "k": g.count()})
    return out.reset_index()


everything = load(root)
for (phi, kappa), df in everything.groupby(["phi", "kappa"]):
    nrep = df.groupby("eps_k")["seed"].nunique()
    epss = sorted(df["eps_k"].unique(), reverse=True)
    print(f"\n## phi{phi:g}_kappa{kappa:g}\n")
    print("| ε_K | replicas | t* compared | ⟨R⟩/⟨R⟩0 at t*max | z at t*max | median mean residual / mean force | max dev ⟨R⟩ (replica sd) | max dev z (replica sd) | max dev ⟨R⟩, z (se of means) | agrees with ε_K/2 |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    sr, sz = stats(df, "r_rel"), stats(df, "z")
    for a, b in zip(epss, epss[1:] + [None]):
        ra = sr[sr.eps_k == a]
        za = sz[sz.eps_k == a]
        res = df[(df.eps_k == a) & (df.t_star > 0)]["mean_residual_rel"].median()
        if b is None:
            full = ra[ra.k == nrep[a]]
            tmax = full.t_star.max()
            print(f"| {a:g} | {nrep[a]} | – | {full[full.t_star == tmax]['mean'].iloc[0]:.4f} | {za[za.t_star == tmax]['mean'].iloc[0]:.4f} | {res:.3f} | – | – | – | (smallest) |")
            continue
        rb, zb = sr[sr.eps_k == b], sz[sz.eps_k == b]
        m = ra.merge(rb, on="t_star", suffixes=("_a", "_b"))
        m = m[(m.k_a == nrep[a]) & (m.k_b == nrep[b]) & (m.t_star > 0)]
        mz = za.merge(zb, on="t_star", suffixes=("_a", "_b"))
        mz = mz[mz.t_star.isin(m.t_star)]
        dev_r = (abs(m.mean_a - m.mean_b) / np.sqrt(m.sd_a**2 + m.sd_b**2)).max()
        dev_z = (abs(mz.mean_a - mz.mean_b) / np.sqrt(mz.sd_a**2 + mz.sd_b**2)).max()
        se_r = (abs(m.mean_a - m.mean_b) / np.sqrt(m.se_a**2 + m.se_b**2)).max()
        se_z = (abs(mz.mean_a - mz.mean_b) / np.sqrt(mz.se_a**2 + mz.se_b**2)).max()
        tmax = m.t_star.max()
        ok = dev_r < 2 and dev_z < 2
        print(
            f"| {a:g} | {nrep[a]} | {m.t_star.min():.2g}–{tmax:.3g} ({len(m)}) | {m[m.t_star == tmax]['mean_a'].iloc[0]:.4f} | "
            f"{mz[mz.t_star == tmax]['mean_a'].iloc[0]:.4f} | {res:.3f} | {dev_r:.2f} | {dev_z:.2f} | {se_r:.1f}, {se_z:.1f} | {'yes' if ok else 'no'} |"
        )

"""Summarise the quasistatic studies (docs/quasistatic.md).

Usage: python3 analysis/quasistatic_study.py [results/quasistatic]

Per case (state) and variant (quasistatic at a force tolerance, or overdamped at an ε_K),
seeds 1–4 start from the same four prepared packings. Compared: ⟨R⟩/⟨R⟩(0) and z at every
output time all replicas of both variants reached. A deviation is the largest difference of
the replica means in units of the replica noise sqrt(sd_a² + sd_b²) (the spread of the
difference of two single replicas); *agrees* means below 2 for both ⟨R⟩ and z.

1. Force tolerance: each quasistatic tolerance against the next tighter one.
2. Modes: each overdamped ε_K against the quasistatic mode at the default tolerance, with
   the mean over t* of |Δ⟨R⟩/⟨R⟩(0)| and |Δz| (same packings: replica noise cancels in part).
"""
import sys
from pathlib import Path

import numpy as np
import pandas as pd

root = Path(sys.argv[1] if len(sys.argv) > 1 else "results/quasistatic")
# the overdamped mode is compared with the tightest tolerance that agrees with its neighbours
REFERENCE_TOL = "qs-ftol1e-4"


def load(variant_dir: Path) -> pd.DataFrame:
    frames = []
    # each seed*/ directory is one `wetfoam run`: a one-point dataset (timeseries/<run_id>.parquet)
    for run in sorted(variant_dir.glob("seed*/runs.parquet")):
        df = pd.read_parquet(run.parent / "timeseries")
        runs = pd.read_parquet(run)
        df["seed"] = int(run.parent.name[4:])
        df["r_rel"] = df["mean_r"] / df["mean_r"].iloc[0]
        df["n_rel"] = df["n"] / df["n"].iloc[0]
        df["seconds"] = runs["wall_seconds"].iloc[0]
        frames.append(df)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def compare(a: pd.DataFrame, b: pd.DataFrame):
    """Largest deviations (replica-sd units) of r_rel and z, mean |Δ|, the t* range."""
    ka, kb = a.seed.nunique(), b.seed.nunique()
    out = {}
    for col in ["r_rel", "z", "n_rel"]:
        ga = a.groupby("t_star")[col].agg(["mean", "std", "count"])
        gb = b.groupby("t_star")[col].agg(["mean", "std", "count"])
        m = ga.add_suffix("_a").join(gb.add_suffix("_b"), how="inner")
        m = m[(m.count_a == ka) & (m.count_b == kb) & (m.index > 0)]
        noise = np.sqrt(m.std_a**2 + m.std_b**2)
        out[col] = ((m.mean_a - m.mean_b).abs() / noise).max()
        out[col + "_abs"] = (m.mean_a - m.mean_b).abs().mean()
        out["t"] = (m.index.min(), m.index.max(), len(m))
    return out


for case_dir in sorted(p for p in root.iterdir() if p.is_dir()):
    variants = {v.name: load(v) for v in sorted(case_dir.iterdir()) if v.is_dir()}
    variants = {k: v for k, v in variants.items() if not v.empty}
    print(f"\n## {case_dir.name}\n")
    tols = sorted((k for k in variants if k.startswith("qs-")), key=lambda k: -float(k.split("ftol")[1]))
    print("Force tolerance (quasistatic):\n")
    print("| force_tol | replicas | t* compared | ⟨R⟩/⟨R⟩0 at t*max | z at t*max | wall s per replica | max dev ⟨R⟩ | max dev z | agrees with the next tighter |")
    print("|---|---|---|---|---|---|---|---|---|")
    for a, b in zip(tols, tols[1:] + [None]):
        da = variants[a]
        tmax = da.groupby("seed").t_star.max().min()
        end = da[da.t_star == tmax]
        tol = a.split("ftol")[1]
        if b is None:
            print(f"| {tol} | {da.seed.nunique()} | – | {end.r_rel.mean():.4f} | {end.z.mean():.4f} | {da.groupby('seed').seconds.first().mean():.0f} | – | – | (tightest) |")
            continue
        c = compare(da, variants[b])
        ok = c["r_rel"] < 2 and c["z"] < 2
        print(f"| {tol} | {da.seed.nunique()} | {c['t'][0]:.2g}–{c['t'][1]:.3g} ({c['t'][2]}) | {end.r_rel.mean():.4f} | {end.z.mean():.4f} | {da.groupby('seed').seconds.first().mean():.0f} | {c['r_rel']:.2f} | {c['z']:.2f} | {'yes' if ok else 'no'} |")
    if REFERENCE_TOL not in variants:
        continue
    q = variants[REFERENCE_TOL]
    ods = sorted((k for k in variants if k.startswith("od-")), key=lambda k: -float(k.split("eps")[1]))
    print(f"\nOverdamped against quasistatic ({REFERENCE_TOL.split('ftol')[1]}), same packings:\n")
    print("| ε_K | replicas | t* compared | max dev ⟨R⟩ | max dev z | max dev N | mean abs Δ⟨R⟩/⟨R⟩0 | mean abs Δz | wall s per replica | agrees (⟨R⟩, z, N) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for k in ods:
        c = compare(variants[k], q)
        yn = lambda x: "yes" if x < 2 else "no"
        print(f"| {k.split('eps')[1]} | {variants[k].seed.nunique()} | {c['t'][0]:.2g}–{c['t'][1]:.3g} ({c['t'][2]}) | {c['r_rel']:.2f} | {c['z']:.2f} | {c['n_rel']:.2f} | {c['r_rel_abs']:.4f} | {c['z_abs']:.4f} | {variants[k].groupby('seed').seconds.first().mean():.0f} | {yn(c['r_rel'])}, {yn(c['z'])}, {yn(c['n_rel'])} |")

"""⟨R⟩/⟨R⟩(0) against t* per grid point at one κ, with the fitted α: the report's growth
figure rebuilt from the tables with the `wetfoam` package.

    python3 examples/growth.py results/smoke --kappa 0.1 [--png growth.png] [--json curves.json]

The mean at each output time is over the replicas that reached it (as the report draws
it); α comes from fits.parquet (run `wetfoam fit DIR` first). With matplotlib installed,
--png draws the figure; --json writes the curves, so they can be compared with the
report's figure data.
"""

import argparse
import json
from collections import defaultdict

import wetfoam


def curves(d, kappa):
    r = wetfoam.open(d, backend="arrow")
    ts = r.timeseries().to_pylist()
    start = {}
    for row in ts:
        start.setdefault(row["run_id"], row["mean_r"])  # the first output time, t* = 0
    by_point = defaultdict(lambda: defaultdict(list))
    for row in ts:
        if row["kappa"] != kappa or row["t_star"] <= 0 or row["mean_r"] is None:
            continue
        by_point[row["phi"]][row["t_star"]].append(row["mean_r"] / start[row["run_id"]])
    alpha = {}
    try:
        for f in r.fits().to_pylist():
            if f["quantity"] == "alpha" and f["run_id"] is None and f["kappa"] == kappa and f["value"] is not None:
                alpha[f["phi"]] = f["value"]
    except FileNotFoundError:
        pass
    out = {}
    for phi in sorted(by_point):
        pts = sorted((t, sum(v) / len(v)) for t, v in by_point[phi].items())
        out[f"φ = {phi}"] = {"points": pts, "alpha": alpha.get(phi)}
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("dir")
    p.add_argument("--kappa", type=float, default=0.0)
    p.add_argument("--png")
    p.add_argument("--json")
    a = p.parse_args()
    c = curves(a.dir, a.kappa)
    for label, v in c.items():
        last = v["points"][-1] if v["points"] else (None, None)
        print(f"{label}: {len(v['points'])} times, <R>/<R>(0) = {last[1]:.3f} at t* = {last[0]}, alpha = {v['alpha']}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(c, f)
    if a.png:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.2, 4.2))
        for label, v in c.items():
            t, y = zip(*v["points"])
            ax.loglog(t, y, label=label + (f", α = {v['alpha']:.3f}" if v["alpha"] is not None else ""))
        ax.axhline(1.5, color="grey", lw=1)
        ax.set_xlabel("t* (coarsening time)")
        ax.set_ylabel("⟨R⟩/⟨R⟩(0)")
        ax.set_title(f"⟨R⟩/⟨R⟩(0) against t*, κ = {a.kappa:g}")
        ax.legend(loc="best")
        fig.savefig(a.png, dpi=120, bbox_inches="tight")


if __name__ == "__main__":
    main()

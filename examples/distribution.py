"""P(R/⟨R⟩) at the last distribution time per grid point, pooled over replicas: the
report's size-distribution panels rebuilt from the histograms table with the `wetfoam`
package, with Poisson errors of the counts.

    python3 examples/distribution.py results/smoke [--png distribution.png] [--json p.json]
"""

import argparse
import json
import math
from collections import defaultdict

import wetfoam


def distributions(d):
    h = wetfoam.open(d, backend="arrow").histograms().to_pylist()
    last = defaultdict(float)
    for row in h:
        key = row["point_id"]
        last[key] = max(last[key], row["t_star"])
    bins = defaultdict(dict)
    for row in h:
        key = row["point_id"]
        if row["t_star"] == last[key]:
            b = (row["bin_lo"], row["bin_hi"])
            bins[key][b] = bins[key].get(b, 0.0) + row["count"]
    out = {}
    for key, b in bins.items():
        total = sum(b.values())
        rows = []
        for (lo, hi), c in sorted(b.items()):
            if math.isfinite(hi):  # the overflow bin counts in the total only
                w = hi - lo
                rows.append([lo, hi, c / (total * w), math.sqrt(c) / (total * w)])
        out[key] = {"t_star": last[key], "bubbles": total, "bins": rows}
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("dir")
    p.add_argument("--png")
    p.add_argument("--json")
    a = p.parse_args()
    d = distributions(a.dir)
    for key, v in d.items():
        peak = max(v["bins"], key=lambda b: b[2])
        print(f"{key}: t* = {v['t_star']}, {v['bubbles']:.0f} bubbles, peak {peak[2]:.3f} at R/<R> in [{peak[0]}, {peak[1]})")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(d, f)
    if a.png:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, len(d), figsize=(3.3 * len(d), 2.6), squeeze=False)
        for ax, (key, v) in zip(axes[0], d.items()):
            lo = [b[0] for b in v["bins"]]
            ax.stairs([b[2] for b in v["bins"]], lo + [v["bins"][-1][1]])
            ax.errorbar([(b[0] + b[1]) / 2 for b in v["bins"]], [b[2] for b in v["bins"]], yerr=[b[3] for b in v["bins"]], fmt="none")
            ax.set_title(f"{key}, t* = {v['t_star']:g}", fontsize=9)
            ax.set_xlabel("R/⟨R⟩")
        axes[0][0].set_ylabel("probability density")
        fig.savefig(a.png, dpi=120, bbox_inches="tight")


if __name__ == "__main__":
    main()

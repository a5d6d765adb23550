"""The examples rebuild two report figures from the tables: their numbers must be the
report's (the figure data embedded in index.html), which draws from the same tables in
Rust. Usage (after `wetfoam fit` and `wetfoam report` on the directory):

    python3 python/tests/check_examples.py results/smoke
"""

import json
import subprocess
import sys
import tempfile
from pathlib import Path


def figure_data(html: str, fid: str) -> dict:
    chunk = html.split(f'<figure id="{fid}"', 1)[1]
    start = chunk.index('class="figure-data">') + len('class="figure-data">')
    return json.loads(chunk[start : chunk.index("</script>", start)].replace("<\\/", "</"))


def run(script: str, *args: str) -> dict:
    with tempfile.TemporaryDirectory() as t:
        out = Path(t) / "out.json"
        subprocess.run([sys.executable, f"examples/{script}", *args, "--json", str(out)], check=True)
        return json.loads(out.read_text())


def close(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-9 * max(abs(a), abs(b), 1e-300)


def main(d: str):
    html = (Path(d) / "report" / "index.html").read_text()
    # ⟨R⟩/⟨R⟩(0) at κ = 0.1 (the report's second κ): every curve, point for point
    mine = run("growth.py", d, "--kappa", "0.1")
    fig = figure_data(html, "growth-kappa1")
    lines = {s["label"]: s["points"] for s in fig["series"] if s["kind"] == "Line"}
    assert set(lines) == set(mine), (sorted(lines), sorted(mine))
    for label, v in mine.items():
        assert len(v["points"]) == len(lines[label]), label
        for (t, y), (tr, yr) in zip(v["points"], lines[label]):
            assert close(t, tr) and close(y, yr), (label, t, y, tr, yr)
    fits = {s["label"] for s in fig["series"] if s["kind"] == "Fit"}
    for label, v in mine.items():
        if v["alpha"] is not None:
            assert f"α = {v['alpha']:.3f} ({label})" in fits, (label, fits)
    # P(R/⟨R⟩) at the last time, φ = 0.9: the report's density per κ, bin for bin
    mine = run("distribution.py", d)
    fig = figure_data(html, "distribution-last")
    checked = 0
    for s in fig["series"]:
        kappa = s["label"].split(" ")[2]
        v = mine[f"kappa={kappa} phi=0.9"]
        centres = [[(b[0] + b[1]) / 2, b[2]] for b in v["bins"]]
        assert len(centres) == len(s["points"]), kappa
        for (x, y), (xr, yr) in zip(centres, s["points"]):
            assert close(x, xr) and close(y, yr), (kappa, x, y, xr, yr)
        checked += 1
    assert checked == 2, checked
    print(f"examples agree with the report of {d}: growth curves and last-time distributions")


if __name__ == "__main__":
    main(sys.argv[1])
